//! argus: an offline, log-driven pipeline over MCAP recordings for networks of surveillance cameras.
//!
//! The library holds the stages and what they share; the `argus` binary reads inputs, calls a stage and
//! writes its output. See ARCHITECTURE.md for the map.

// Parse errors carry the file, position, field, value and expectation; they are built once per failed run,
// so their size on the error path costs nothing worth boxing them for.
#![allow(clippy::result_large_err)]

pub mod assignment;
pub mod associate;
pub mod bench;
pub mod config;
pub mod eval;
pub mod export;
pub mod flow;
pub mod geometry;
pub mod hash;
pub mod ingest;
pub mod kalman;
pub mod log;
pub mod parse;
pub mod replay;
pub mod report;
pub mod scene;
pub mod score;
pub mod synth;
pub mod tracklets;
pub mod viz;

use log::record::RecordKind;

/// Every record type argus writes, sorted by schema name. The schema test checks each against
/// `schemas/<name>.json`.
pub fn record_kinds() -> Vec<RecordKind> {
    let mut kinds = vec![
        RecordKind::of::<log::Provenance>(),
        RecordKind::of::<scene::Camera>(),
        RecordKind::of::<scene::GroundTruth>(),
        RecordKind::of::<scene::ImageTruth>(),
        RecordKind::of::<scene::Detection>(),
        RecordKind::of::<bench::BenchRecord>(),
        RecordKind::of::<eval::MetricsRecord>(),
        RecordKind::of::<eval::TrackletTruth>(),
    ];
    kinds.extend(associate::record_kinds());
    kinds.extend(scene::traffic::record_kinds());
    kinds.extend(replay::record_kinds());
    kinds.extend(tracklets::record_kinds());
    kinds.extend(score::record_kinds());
    kinds.extend(viz::record_kinds());
    kinds.sort_by_key(|k| k.schema_name);
    kinds
}
