//! Active camera control replayed over a recorded scene: virtual PTZ cameras (crops of calibrated
//! full frames) chosen every frame to maximise the expected mutual information between the scene model
//! and the next observations (Sommerlade & Reid, "Cooperative surveillance of multiple targets using
//! mutual information"; docs/active.md says where argus departs from the paper, and gives the paper's
//! protocol as `--protocol paper`).
//!
//! The scene model: one constant-velocity Kalman filter per tracked target on the ground plane, shared by
//! all cameras, and a ground grid of cells where a not-yet-detected target may exist (Poisson appearance
//! rate per cell). Every frame, before observing, a joint setting S of all cameras is scored as
//! f(S) = w_t · Σ_targets E[I(x; z | S)] + w_e · Σ_cells I(e; d | S), both in nats:
//!
//! - targets ([`information::expected_target_information`]): ½·ln(|P⁻|/|P⁺|) in exact expectation over
//!   which cameras observe, each with probability w_c(a) ([`camera::visibility`]), the observing cameras
//!   combined in one information-form update; or, with `Objective::Paper`, the paper's eqs. (8)–(9);
//! - exploration ([`information::cell_information`], eq. (10)): H(e) − E_d[H(e | d)] per cell, the
//!   detection chance combined over cameras as 1 − Π(1 − p_d,c); or, with `ExplorationCombine::Sum`, the
//!   paper's sum of each camera's eq. (10) over cameras.
//!
//! Module map: [`params`] (configuration), [`camera`] (settings grid, views, visibility, detector),
//! [`information`] (the information terms), [`search`] (exact and greedy search with the bound), [`sim`]
//! (the closed loop), [`record`] (output records), [`metrics`] (`argus eval replay`), [`viz`] (Foxglove views). No module here does I/O.

pub mod camera;
pub mod experiment;
pub mod information;
pub mod metrics;
pub mod params;
pub mod record;
pub mod search;
pub mod sim;
pub mod viz;

pub use metrics::{replay_metrics, ReplayMetrics};
pub use params::{
    AppearanceModel, ExplorationCombine, Objective, OccluderParams, Protocol, ReplayParams, Search, Strategy,
    TargetModel,
};
pub use record::{ReplayCamera, ReplayFrame, ReplayTarget, ReplayTrack, TrackStatus};
pub use sim::{replay, replay_reporting, ReplayError, ReplayInput, ReplayOutput};

use crate::log::record::RecordKind;

/// The replay's record types, sorted by schema name.
pub fn record_kinds() -> Vec<RecordKind> {
    vec![
        RecordKind::of::<ReplayCamera>(),
        RecordKind::of::<ReplayFrame>(),
        RecordKind::of::<ReplayMetrics>(),
        RecordKind::of::<ReplayTarget>(),
        RecordKind::of::<ReplayTrack>(),
    ]
}
