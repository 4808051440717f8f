//! The association stage's records: one `argus.Trajectory` per global trajectory (its tracklets in time
//! order, the links it uses with each link's margin), and one `argus.AssociationStats` for the run.

use crate::log::record::Record;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// One target's trajectory across the camera network: the tracklets the optimal flow chains together.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Trajectory {
    /// Global identity: 0, 1, ... in the order of (first tracklet's start_ns, its tracklet_id).
    pub trajectory_id: u64,
    /// Its tracklets in time order.
    pub tracklet_ids: Vec<String>,
    /// The camera of each tracklet (same length as `tracklet_ids`).
    pub camera_ids: Vec<String>,
    /// Start of the first tracklet and end of the last, nanoseconds.
    pub start_ns: u64,
    pub end_ns: u64,
    /// The links used, in order (one fewer than the tracklets).
    pub links: Vec<TrajectoryLink>,
    /// Total cost of the path (entry + own arcs + links + exit), nats.
    pub cost: f64,
}

/// A link of a trajectory: one tracklet's end continued by another's start.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TrajectoryLink {
    pub from_tracklet_id: String,
    pub to_tracklet_id: String,
    /// The link arc's cost, −ln P_link, nats.
    pub cost: f64,
    /// How much the optimum worsens when this link is forbidden (≥ 0), nats: the link's confidence. 0 when
    /// another optimum of the same cost does without it.
    pub margin: f64,
}

/// What the association did, one record per run (no wall-clock time: that goes to stderr and `argus bench`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct AssociationStats {
    /// Tracklets in the network (every `/score/tracklets` record).
    pub tracklets: u64,
    /// Candidate links in the network (every `/score/links` record).
    pub candidate_links: u64,
    /// Links the optimum uses.
    pub links_used: u64,
    /// Connected components of the candidate-link graph (a tracklet without links is one), each solved
    /// on its own.
    pub components: u64,
    /// Tracklets in the largest component.
    pub largest_component_tracklets: u64,
    /// Trajectories in the optimum (paths of the flow); every tracklet not on one is left out as a false
    /// alarm.
    pub trajectories: u64,
    /// Tracklets on some trajectory.
    pub tracklets_used: u64,
    /// The optimum's total cost, nats (Σ over trajectories).
    pub total_cost: f64,
    /// Solver work: augmenting paths found, Dijkstra runs, nodes settled over the runs, nodes reset by
    /// augmentations, link arcs clipped (dearer than exit + entry), nodes on no source → sink path.
    pub solver_paths: u64,
    pub solver_dijkstra_runs: u64,
    pub solver_settled_nodes: u64,
    pub solver_reset_nodes: u64,
    pub solver_clipped_arcs: u64,
    pub solver_pruned_nodes: u64,
    /// Shortest-path searches run to compute the links' margins (one per used link).
    pub margin_searches: u64,
}

/// One time window of a network cut into overlapping windows (`argus associate --windows N --window K`), for
/// `argus stitch`: where its core lies and what it holds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct AssociateWindow {
    /// How many windows the scores are cut into, and which one this is (0, 1, ...).
    pub windows: u64,
    pub window: u64,
    /// How far the window reaches past its core on each side, seconds.
    pub overlap_s: f64,
    /// The core [core_start_ns, core_end_ns): this window decides, for every tracklet that ends in it, whether
    /// it is on a trajectory and the link that continues it. The cores of the N windows tile the scores' time
    /// span (first start to last end) in N equal parts.
    pub core_start_ns: u64,
    pub core_end_ns: u64,
    /// The window [start_ns, end_ns): the core widened by `overlap_s` each side. Its tracklets are those whose
    /// [start, end] meets it, its links those between two of them.
    pub start_ns: u64,
    pub end_ns: u64,
    /// Tracklets and candidate links in the window.
    pub tracklets: u64,
    pub links: u64,
    /// Tracklets that end in the core (written on `/associate/window/tracklets`), and the links out of them:
    /// in the window, and cut off (their to-tracklet lies past the window, so no window can choose them).
    pub owned_tracklets: u64,
    pub owned_links: u64,
    pub cut_links: u64,
}

impl Record for Trajectory {
    const SCHEMA_NAME: &'static str = "argus.Trajectory";
    fn examples() -> Vec<Self> {
        vec![
            Trajectory {
                trajectory_id: 0,
                tracklet_ids: vec!["cam_1/1500000000/0".into(), "cam_2/180000000000/0".into()],
                camera_ids: vec!["cam_1".into(), "cam_2".into()],
                start_ns: 1_500_000_000,
                end_ns: 186_000_000_000,
                links: vec![TrajectoryLink {
                    from_tracklet_id: "cam_1/1500000000/0".into(),
                    to_tracklet_id: "cam_2/180000000000/0".into(),
                    cost: 0.35,
                    margin: 4.25,
                }],
                cost: -7.5,
            },
            Trajectory {
                trajectory_id: 1,
                tracklet_ids: vec!["cam_3/2000000000/1".into()],
                camera_ids: vec!["cam_3".into()],
                start_ns: 2_000_000_000,
                end_ns: 9_000_000_000,
                links: Vec::new(),
                cost: -1.25,
            },
        ]
    }
}

impl Record for AssociationStats {
    const SCHEMA_NAME: &'static str = "argus.AssociationStats";
    fn examples() -> Vec<Self> {
        vec![AssociationStats {
            tracklets: 3,
            candidate_links: 2,
            links_used: 1,
            components: 2,
            largest_component_tracklets: 2,
            trajectories: 2,
            tracklets_used: 3,
            total_cost: -8.75,
            solver_paths: 2,
            solver_dijkstra_runs: 2,
            solver_settled_nodes: 9,
            solver_reset_nodes: 4,
            solver_clipped_arcs: 1,
            solver_pruned_nodes: 0,
            margin_searches: 1,
        }]
    }
}

impl Record for AssociateWindow {
    const SCHEMA_NAME: &'static str = "argus.AssociateWindow";
    fn examples() -> Vec<Self> {
        vec![AssociateWindow {
            windows: 4,
            window: 1,
            overlap_s: 120.0,
            core_start_ns: 450_000_000_000,
            core_end_ns: 900_000_000_000,
            start_ns: 330_000_000_000,
            end_ns: 1_020_000_000_000,
            tracklets: 812,
            links: 3_904,
            owned_tracklets: 501,
            owned_links: 2_470,
            cut_links: 0,
        }]
    }
}
