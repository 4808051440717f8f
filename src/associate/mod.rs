//! The association stage: scored tracklets and candidate links into global trajectories, by the exact
//! min-cost flow of the network of Zhang, Li and Nevatia (CVPR 2008) with a free number of trajectories.
//!
//! The network ([`network`]): source → each tracklet (entry cost −ln P_entry), the tracklet's own arc
//! (ln(β/(1−β)), β its miss rate), tracklet → sink (−ln P_exit), and an arc per candidate link
//! (−ln P_link); unit capacities; links follow time, so the network is a DAG. [`associate`] solves it
//! exactly ([`crate::flow::solve`]), reads each path of the flow as a trajectory, and gives each link it uses
//! a margin: how much the optimum's cost rises when that link is forbidden ([`crate::flow::margins`]), the
//! link's confidence. Tracklets on no path are false alarms (their detections cost more than they explain).

pub mod record;
mod viz;

pub use record::{AssociationStats, Trajectory, TrajectoryLink};

use crate::flow::{self, GraphError, TrackletCosts, TrackletGraph, TrackletGraphBuilder};
use crate::log::record::RecordKind;
use crate::score::{LinkScore, TrackletScore};
use crate::viz::SceneUpdate;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Every record type of this module (the crate's registry calls it).
pub fn record_kinds() -> Vec<RecordKind> {
    vec![RecordKind::of::<Trajectory>(), RecordKind::of::<AssociationStats>()]
}

/// Parameters of the association stage (units in the names).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct AssociateParams {
    /// How long a finished trajectory stays drawn on `/viz/trajectories`, seconds.
    pub viz_lifetime_s: f64,
}

impl Default for AssociateParams {
    fn default() -> Self {
        AssociateParams { viz_lifetime_s: 30.0 }
    }
}

impl AssociateParams {
    pub fn validate(&self) -> Result<(), String> {
        if !(self.viz_lifetime_s.is_finite() && self.viz_lifetime_s >= 0.0) {
            return Err(format!(
                "viz_lifetime_s = {}: expected a finite number of seconds ≥ 0",
                self.viz_lifetime_s
            ));
        }
        Ok(())
    }
}

/// Why the scores do not make a flow network. Each names the topic, the message index and the ids.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum AssociateError {
    #[error("/score/tracklets message {index}: tracklet_id {tracklet_id:?} appears again (first at message {first}); expected each tracklet once")]
    DuplicateTracklet {
        index: usize,
        first: usize,
        tracklet_id: String,
    },
    #[error("/score/tracklets message {index} (tracklet {tracklet_id:?}): {field} = {value}: expected a finite cost")]
    NonFiniteTrackletCost {
        index: usize,
        tracklet_id: String,
        field: &'static str,
        value: f64,
    },
    #[error("/score/links message {index} ({from:?} → {to:?}): {field} {id:?} is not a tracklet of /score/tracklets")]
    UnknownTracklet {
        index: usize,
        from: String,
        to: String,
        field: &'static str,
        id: String,
    },
    #[error("/score/links message {index} ({from:?} → {to:?}): cost = {value}: expected a finite cost")]
    NonFiniteLinkCost {
        index: usize,
        from: String,
        to: String,
        value: f64,
    },
    #[error("/score/links message {index} ({from:?} → {to:?}) lies on a directed cycle of links; expected links that follow time (to starts after from starts)")]
    Cycle { index: usize, from: String, to: String },
}

/// The flow network of the scores: tracklet `i` of the builder is `tracklets[i]`, link arc `k` is
/// `links[k]`.
pub fn network(tracklets: &[TrackletScore], links: &[LinkScore]) -> Result<TrackletGraph, AssociateError> {
    let mut index: BTreeMap<&str, usize> = BTreeMap::new();
    let mut builder = TrackletGraphBuilder::new();
    for (i, t) in tracklets.iter().enumerate() {
        if let Some(&first) = index.get(t.tracklet_id.as_str()) {
            return Err(AssociateError::DuplicateTracklet {
                index: i,
                first,
                tracklet_id: t.tracklet_id.clone(),
            });
        }
        index.insert(&t.tracklet_id, i);
        for (field, value) in [
            ("entry_cost", t.entry_cost),
            ("detection_cost", t.detection_cost),
            ("exit_cost", t.exit_cost),
        ] {
            if !value.is_finite() {
                return Err(AssociateError::NonFiniteTrackletCost {
                    index: i,
                    tracklet_id: t.tracklet_id.clone(),
                    field,
                    value,
                });
            }
        }
        builder.add_tracklet(TrackletCosts {
            entry: t.entry_cost,
            detection: t.detection_cost,
            exit: t.exit_cost,
        });
    }
    for (k, l) in links.iter().enumerate() {
        let end = |field: &'static str, id: &String| {
            index
                .get(id.as_str())
                .copied()
                .ok_or_else(|| AssociateError::UnknownTracklet {
                    index: k,
                    from: l.from_tracklet_id.clone(),
                    to: l.to_tracklet_id.clone(),
                    field,
                    id: id.clone(),
                })
        };
        let from = end("from_tracklet_id", &l.from_tracklet_id)?;
        let to = end("to_tracklet_id", &l.to_tracklet_id)?;
        if !l.cost.is_finite() {
            return Err(AssociateError::NonFiniteLinkCost {
                index: k,
                from: l.from_tracklet_id.clone(),
                to: l.to_tracklet_id.clone(),
                value: l.cost,
            });
        }
        builder.add_link(from as u32, to as u32, l.cost);
    }
    let pairs: Vec<(u32, u32)> = links
        .iter()
        .map(|l| {
            (
                index[l.from_tracklet_id.as_str()] as u32,
                index[l.to_tracklet_id.as_str()] as u32,
            )
        })
        .collect();
    builder.build().map_err(|e| match e {
        GraphError::Cycle { .. } => cycle_link(tracklets.len(), &pairs, links),
        other => unreachable!("tracklets and links were checked before building: {other}"),
    })
}

/// The error naming a link on a cycle: the network's cycle detection, run on the links alone (tracklets as
/// nodes), so that the arc it names is a link.
fn cycle_link(tracklet_count: usize, pairs: &[(u32, u32)], links: &[LinkScore]) -> AssociateError {
    let arcs = pairs
        .iter()
        .map(|&(tail, head)| flow::Arc { tail, head, cost: 0.0 })
        .collect();
    let n = tracklet_count as u32;
    match flow::Graph::new(tracklet_count + 2, n, n + 1, arcs) {
        Err(GraphError::Cycle { arc, .. }) => AssociateError::Cycle {
            index: arc,
            from: links[arc].from_tracklet_id.clone(),
            to: links[arc].to_tracklet_id.clone(),
        },
        other => unreachable!("the network has a cycle, so its links do: {other:?}"),
    }
}

/// What the association produced.
#[derive(Clone, Debug, PartialEq)]
pub struct AssociateOutput {
    /// Sorted by trajectory id.
    pub trajectories: Vec<Trajectory>,
    pub stats: AssociationStats,
    /// `/viz/trajectories`: one update per distinct trajectory end time, in time order.
    pub viz: Vec<(u64, SceneUpdate)>,
}

/// Solves the network of the scores and reads off the trajectories, their links' margins and the stats.
pub fn associate(
    tracklets: &[TrackletScore],
    links: &[LinkScore],
    params: &AssociateParams,
) -> Result<AssociateOutput, AssociateError> {
    let network = network(tracklets, links)?;
    let graph = network.graph();
    let solution = flow::solve(graph);
    let link_arc = |k: usize| (3 * tracklets.len() + k) as u32;
    // The link with flow out of each tracklet (a tracklet's own arc carries at most one unit).
    let mut next_link: Vec<Option<usize>> = vec![None; tracklets.len()];
    let mut used: Vec<usize> = Vec::new();
    for (k, l) in links.iter().enumerate() {
        if solution.arc_flow[link_arc(k) as usize] {
            let from = network
                .tracklet_of(graph.arcs()[link_arc(k) as usize].tail)
                .expect("a link leaves a tracklet's end");
            debug_assert!(
                next_link[from as usize].is_none(),
                "one unit leaves {}",
                l.from_tracklet_id
            );
            next_link[from as usize] = Some(k);
            used.push(k);
        }
    }
    let margins = flow::margins(graph, &solution, &used.iter().map(|&k| link_arc(k)).collect::<Vec<_>>());
    let margin_of: BTreeMap<usize, f64> = used.iter().copied().zip(margins).collect();

    let mut trajectories: Vec<Trajectory> = network
        .trajectories(&solution)
        .iter()
        .map(|path| trajectory(path, tracklets, links, &next_link, &margin_of))
        .collect();
    trajectories.sort_by(|a, b| {
        let key = |t: &Trajectory| (t.start_ns, t.tracklet_ids[0].clone());
        key(a).cmp(&key(b))
    });
    for (id, t) in trajectories.iter_mut().enumerate() {
        t.trajectory_id = id as u64;
    }
    let s = &solution.stats;
    let stats = AssociationStats {
        tracklets: tracklets.len() as u64,
        candidate_links: links.len() as u64,
        links_used: used.len() as u64,
        trajectories: trajectories.len() as u64,
        tracklets_used: trajectories.iter().map(|t| t.tracklet_ids.len() as u64).sum(),
        total_cost: trajectories.iter().map(|t| t.cost).sum(),
        solver_paths: s.paths as u64,
        solver_dijkstra_runs: s.dijkstra_runs as u64,
        solver_settled_nodes: s.settled_nodes,
        solver_reset_nodes: s.reset_nodes,
        solver_clipped_arcs: s.clipped_arcs as u64,
        solver_pruned_nodes: s.pruned_nodes as u64,
        margin_searches: used.len() as u64,
    };
    let viz = viz::trajectory_scene(&trajectories, tracklets, params.viz_lifetime_s);
    Ok(AssociateOutput {
        trajectories,
        stats,
        viz,
    })
}

/// One path of the flow as a trajectory (its id is set once all are sorted).
fn trajectory(
    path: &[u32],
    tracklets: &[TrackletScore],
    links: &[LinkScore],
    next_link: &[Option<usize>],
    margin_of: &BTreeMap<usize, f64>,
) -> Trajectory {
    let first = &tracklets[path[0] as usize];
    let last = &tracklets[path[path.len() - 1] as usize];
    let mut cost = first.entry_cost + last.exit_cost;
    let mut trajectory_links = Vec::with_capacity(path.len() - 1);
    for (k, &i) in path.iter().enumerate() {
        cost += tracklets[i as usize].detection_cost;
        if k + 1 < path.len() {
            let link = next_link[i as usize].expect("consecutive tracklets of a path are joined by a link with flow");
            let l = &links[link];
            cost += l.cost;
            trajectory_links.push(TrajectoryLink {
                from_tracklet_id: l.from_tracklet_id.clone(),
                to_tracklet_id: l.to_tracklet_id.clone(),
                cost: l.cost,
                margin: margin_of[&link],
            });
        }
    }
    Trajectory {
        trajectory_id: 0,
        tracklet_ids: path
            .iter()
            .map(|&i| tracklets[i as usize].tracklet_id.clone())
            .collect(),
        camera_ids: path.iter().map(|&i| tracklets[i as usize].camera_id.clone()).collect(),
        start_ns: first.start_ns,
        end_ns: path
            .iter()
            .map(|&i| tracklets[i as usize].end_ns)
            .max()
            .unwrap_or(first.end_ns),
        links: trajectory_links,
        cost,
    }
}
