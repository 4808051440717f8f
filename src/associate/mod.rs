//! The association stage: scored tracklets and candidate links into global trajectories, by the exact
//! min-cost flow of the network of Zhang, Li and Nevatia (CVPR 2008) with a free number of trajectories.

pub mod record;

pub use record::{AssociationStats, Trajectory, TrajectoryLink};

use crate::log::record::RecordKind;

/// Every record type of this module (the crate's registry calls it).
pub fn record_kinds() -> Vec<RecordKind> {
    vec![RecordKind::of::<Trajectory>(), RecordKind::of::<AssociationStats>()]
}
