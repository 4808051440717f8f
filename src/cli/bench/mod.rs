//! `argus bench`: measurements of argus's own machinery, for docs/benchmarks.md.
//!
//! Benchmarks read the wall clock, which is why they are commands and not tests; their outputs are figures,
//! never pipeline files.

mod associate;
mod clock;
mod export;
mod flow;
mod ingest;
mod log;
mod replay;
mod shards;
mod tracklets;

use crate::cli::{Outcome, Ui};

#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    what: What,
}

#[derive(Debug, clap::Subcommand)]
enum What {
    /// Write N small records (about 200 bytes of JSON each) to an MCAP file, then read and decode them.
    Log(log::LogArgs),
    /// Time `argus associate`'s stages on a scores file: reading, the network and its exact solve with the
    /// links' margins, writing; per run and per frame of the recording.
    Associate(associate::AssociateArgs),
    /// Time `argus tracklets`'s phases on a scene, and the floor the stage contract itself sets (read,
    /// digest, decompress and decode the detections; encode and compress the output), on rayon's pool
    /// (RAYON_NUM_THREADS sets its size).
    Tracklets(tracklets::TrackletsBenchArgs),
    /// Time per decision of the replay's controller: greedy on (cameras, settings, targets, cells) =
    /// (2, 108, 5, 2500), (8, 144, 50, 10000), (32, 144, 200, 40000) (one component: every camera sees
    /// the whole area) and a 100-camera site (groups of 8 over their own areas, 600 targets, 80000
    /// cells), each beside `greedy-reference` (the search before components and bounded subsets) in the
    /// same run, with the decision's loss bound; exact on (3, 25, 3, 100) beside exhaustive search (the
    /// branch and bound's reference: same choice, fewer evaluations); one core.
    /// As the replay decides: the slot layout (the settings' cells numbered, fixed for a run) built once
    /// outside the timed decision and the decision's buffers kept from the one before (warm); the cold
    /// time (layout numbered and fresh buffers in every decision) is printed beside it, and both must
    /// decide the same bit for bit.
    Replay(replay::ReplayBenchArgs),
    /// What the stage contract costs per detection on one core (parse the CSV, encode the JSON messages, zstd
    /// them), each step alone over a NOCrossCamera-style folder in memory: the floor under `argus ingest nocross`.
    Ingest(ingest::IngestArgs),
    /// Time the min-cost-flow solver on a graph file (the format `argus flow solve` reads), the solve alone.
    Flow(flow::FlowArgs),
    /// Time `argus export mot`'s phases on one core (read the tracklets, read the ground truth, write the
    /// text, write the folder), beside the generic reader's decode of the same messages.
    Export(export::ExportBenchArgs),
    /// What shards cost under the stage contract beyond the stage's work, on one core: read them (decompress,
    /// walk the messages), write them again through the writer that wrote them, and write them into one
    /// file (the least `argus merge` costs)
    Shards(shards::ShardsBenchArgs),
}

pub fn run(args: Args, ui: &Ui) -> anyhow::Result<Outcome> {
    match args.what {
        What::Log(a) => log::bench_log(a, ui),
        What::Associate(a) => associate::bench_associate(a),
        What::Replay(a) => replay::bench_replay(a),
        What::Ingest(a) => ingest::bench_ingest(a),
        What::Tracklets(a) => tracklets::bench_tracklets(a),
        What::Flow(a) => flow::bench_flow(a),
        What::Export(a) => export::bench_export(a, ui),
        What::Shards(a) => shards::bench_shards(a),
    }
}
