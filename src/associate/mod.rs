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
pub mod stitch;
mod viz;
pub mod window;

pub use record::{AssociateWindow, AssociationStats, Trajectory, TrajectoryLink};

use crate::flow::{self, GraphError, TrackletCosts, TrackletGraph, TrackletGraphBuilder};
use crate::hash::FastMap;
use crate::log::record::RecordKind;
use crate::score::{LinkScore, TrackletScore};
use crate::viz::SceneUpdate;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Every record type of this module (the crate's registry calls it).
pub fn record_kinds() -> Vec<RecordKind> {
    vec![
        RecordKind::of::<Trajectory>(),
        RecordKind::of::<AssociationStats>(),
        RecordKind::of::<AssociateWindow>(),
    ]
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

/// A candidate link as the network needs it: its ends, as indices into the stage's tracklets, and its arc
/// cost (−ln P_link). What associate holds of each of millions of links, where a [`LinkScore`] would hold
/// four ids and the terms.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinkArc {
    pub from: u32,
    pub to: u32,
    pub cost: f64,
}

/// The tracklets of a network by id, checked: each once, with finite costs. It makes the links' arcs
/// ([`TrackletIndex::arc`]).
pub struct TrackletIndex<'a> {
    index: FastMap<&'a str, u32>,
}

impl<'a> TrackletIndex<'a> {
    /// The index of `tracklets`, refusing a tracklet that appears again or has a cost that is not finite.
    pub fn new(tracklets: &'a [TrackletScore]) -> Result<Self, AssociateError> {
        let mut index: FastMap<&str, u32> = FastMap::default();
        index.reserve(tracklets.len());
        for (i, t) in tracklets.iter().enumerate() {
            if let Some(&first) = index.get(t.tracklet_id.as_str()) {
                return Err(AssociateError::DuplicateTracklet {
                    index: i,
                    first: first as usize,
                    tracklet_id: t.tracklet_id.clone(),
                });
            }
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
            index.insert(&t.tracklet_id, i as u32);
        }
        Ok(TrackletIndex { index })
    }

    /// Link `index` of the scores as an arc between these tracklets, refusing a link whose end is not one of
    /// them or whose cost is not finite.
    pub fn arc(&self, index: usize, l: &LinkScore) -> Result<LinkArc, AssociateError> {
        let (from, to) = link_ends(index, l, |id| self.index.get(id).copied())?;
        Ok(LinkArc { from, to, cost: l.cost })
    }

    /// Every link of the scores as an arc ([`TrackletIndex::arc`]), in order.
    pub fn arcs(&self, links: &[LinkScore]) -> Result<Vec<LinkArc>, AssociateError> {
        links.iter().enumerate().map(|(k, l)| self.arc(k, l)).collect()
    }
}

/// The flow network of the scores: tracklet `i` of the builder is `tracklets[i]`, link arc `k` is
/// `links[k]`.
pub fn network(tracklets: &[TrackletScore], links: &[LinkScore]) -> Result<TrackletGraph, AssociateError> {
    let arcs = TrackletIndex::new(tracklets)?.arcs(links)?;
    network_of(tracklets, &arcs)
}

/// [`network`] of checked tracklets ([`TrackletIndex`]) and their links' arcs; refuses links on a cycle.
pub fn network_of(tracklets: &[TrackletScore], arcs: &[LinkArc]) -> Result<TrackletGraph, AssociateError> {
    let mut builder = TrackletGraphBuilder::new();
    for t in tracklets {
        builder.add_tracklet(TrackletCosts {
            entry: t.entry_cost,
            detection: t.detection_cost,
            exit: t.exit_cost,
        });
    }
    for a in arcs {
        builder.add_link(a.from, a.to, a.cost);
    }
    builder.build().map_err(|e| match e {
        GraphError::Cycle { .. } => cycle_link(tracklets, arcs),
        other => unreachable!("tracklets and links were checked before building: {other}"),
    })
}

/// The ends of link `index` as `place` finds its tracklets, its cost checked finite: what every network
/// checks of a link, the errors naming the link's index in the scores.
fn link_ends<P: Copy>(
    index: usize,
    l: &LinkScore,
    place: impl Fn(&str) -> Option<P>,
) -> Result<(P, P), AssociateError> {
    let end = |field: &'static str, id: &String| {
        place(id.as_str()).ok_or_else(|| AssociateError::UnknownTracklet {
            index,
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
            index,
            from: l.from_tracklet_id.clone(),
            to: l.to_tracklet_id.clone(),
            value: l.cost,
        });
    }
    Ok((from, to))
}

/// The error naming a link on a cycle: the network's cycle detection, run on the links alone (tracklets as
/// nodes), so that the arc it names is a link.
fn cycle_link(tracklets: &[TrackletScore], arcs: &[LinkArc]) -> AssociateError {
    let links = arcs
        .iter()
        .map(|a| flow::Arc {
            tail: a.from,
            head: a.to,
            cost: 0.0,
        })
        .collect();
    let n = tracklets.len() as u32;
    match flow::Graph::new(tracklets.len() + 2, n, n + 1, links) {
        Err(GraphError::Cycle { arc, .. }) => AssociateError::Cycle {
            index: arc,
            from: tracklets[arcs[arc].from as usize].tracklet_id.clone(),
            to: tracklets[arcs[arc].to as usize].tracklet_id.clone(),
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
///
/// The network is checked whole (the errors name a link's index in `links`), then solved per connected
/// component of the candidate-link graph ([`components`]), in parallel: source and sink are the only nodes
/// that components share, and with the flow amount free an optimum is the union of the components' optima
/// (no path can pass from one component into another), so this is the whole network's optimum, and a link's
/// margin (a cheapest residual cycle, which never needs another component: see [`crate::flow::margins`]) is
/// its margin in the whole. Solving per component is also the canonical order of the work: the same
/// trajectories, costs and margins whether the components are solved here together or elsewhere apart.
pub fn associate(
    tracklets: &[TrackletScore],
    links: &[LinkScore],
    params: &AssociateParams,
) -> Result<AssociateOutput, AssociateError> {
    use rayon::prelude::*;
    let plan = plan(tracklets, TrackletIndex::new(tracklets)?.arcs(links)?)?;
    let solved: Vec<SolvedComponent> = (0..plan.components()).into_par_iter().map(|c| plan.solve(c)).collect();
    Ok(plan.finish(solved, params))
}

/// The work of [`associate`], split by connected component: a caller that solves the components itself
/// ([`Plan::solve`] each, in parallel or not) and counts them, then [`Plan::finish`]es with the results in
/// component order, gets [`associate`]'s output.
pub struct Plan<'a> {
    tracklets: &'a [TrackletScore],
    arcs: Vec<LinkArc>,
    parts: Vec<Component>,
}

/// One component's optimum, for [`Plan::finish`].
pub struct SolvedComponent(Solved);

/// The network of checked tracklets ([`TrackletIndex`]) and their links' arcs, checked for cycles and cut
/// into the connected components of its link graph.
pub fn plan(tracklets: &[TrackletScore], arcs: Vec<LinkArc>) -> Result<Plan<'_>, AssociateError> {
    network_of(tracklets, &arcs)?;
    let parts = components(tracklets.len(), &arcs);
    Ok(Plan { tracklets, arcs, parts })
}

impl Plan<'_> {
    /// How many components there are to solve.
    pub fn components(&self) -> usize {
        self.parts.len()
    }

    /// Solves component `c`, with its links' margins.
    pub fn solve(&self, c: usize) -> SolvedComponent {
        SolvedComponent(solve_component(&self.parts[c], self.tracklets, &self.arcs))
    }

    /// The trajectories and statistics of the whole network from every component's optimum, in component
    /// order.
    pub fn finish(self, solved: Vec<SolvedComponent>, params: &AssociateParams) -> AssociateOutput {
        let (tracklets, links, parts) = (self.tracklets, self.arcs, self.parts);
        let solved = solved.into_iter().map(|SolvedComponent(s)| s);
        let mut trajectories: Vec<Trajectory> = Vec::new();
        let mut stats = AssociationStats {
            tracklets: tracklets.len() as u64,
            candidate_links: links.len() as u64,
            components: parts.len() as u64,
            largest_component_tracklets: parts.iter().map(|c| c.tracklets.len() as u64).max().unwrap_or(0),
            ..AssociationStats::default()
        };
        for part in solved {
            let s = &part.stats;
            stats.links_used += part.links_used;
            stats.solver_paths += s.paths as u64;
            stats.solver_dijkstra_runs += s.dijkstra_runs as u64;
            stats.solver_settled_nodes += s.settled_nodes;
            stats.solver_reset_nodes += s.reset_nodes;
            stats.solver_clipped_arcs += s.clipped_arcs as u64;
            stats.solver_pruned_nodes += s.pruned_nodes as u64;
            trajectories.extend(part.trajectories);
        }
        stats.margin_searches = stats.links_used;
        numbered(trajectories, stats, tracklets, params)
    }
}

/// The output of `trajectories` (ids not yet set) over `tracklets`: sorted and numbered by (start, first
/// tracklet id), their counts and total cost in `stats`, and drawn.
fn numbered(
    mut trajectories: Vec<Trajectory>,
    mut stats: AssociationStats,
    tracklets: &[TrackletScore],
    params: &AssociateParams,
) -> AssociateOutput {
    trajectories.sort_by(|a, b| {
        let key = |t: &Trajectory| (t.start_ns, t.tracklet_ids[0].clone());
        key(a).cmp(&key(b))
    });
    for (id, t) in trajectories.iter_mut().enumerate() {
        t.trajectory_id = id as u64;
    }
    stats.trajectories = trajectories.len() as u64;
    stats.tracklets_used = trajectories.iter().map(|t| t.tracklet_ids.len() as u64).sum();
    stats.total_cost = trajectories.iter().map(|t| t.cost).sum();
    let viz = viz::trajectory_scene(&trajectories, tracklets, params.viz_lifetime_s);
    AssociateOutput {
        trajectories,
        stats,
        viz,
    }
}

/// A connected component of the candidate-link graph: its tracklets and its links, as indices into the
/// stage's lists, ascending.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Component {
    pub tracklets: Vec<usize>,
    pub links: Vec<usize>,
}

/// The connected components of `tracklet_count` tracklets joined by the links `arcs`, ordered by their first
/// tracklet; a tracklet without links is a component of its own.
pub fn components(tracklet_count: usize, arcs: &[LinkArc]) -> Vec<Component> {
    let mut parent: Vec<usize> = (0..tracklet_count).collect();
    fn root(parent: &mut [usize], mut v: usize) -> usize {
        while parent[v] != v {
            parent[v] = parent[parent[v]];
            v = parent[v];
        }
        v
    }
    for a in arcs {
        let (ra, rb) = (root(&mut parent, a.from as usize), root(&mut parent, a.to as usize));
        // The smaller index becomes the root, so that a component's root is its first tracklet.
        if ra != rb {
            parent[ra.max(rb)] = ra.min(rb);
        }
    }
    let mut of_root: Vec<usize> = vec![usize::MAX; tracklet_count];
    let mut parts: Vec<Component> = Vec::new();
    for v in 0..tracklet_count {
        let r = root(&mut parent, v);
        if of_root[r] == usize::MAX {
            of_root[r] = parts.len();
            parts.push(Component {
                tracklets: Vec::new(),
                links: Vec::new(),
            });
        }
        parts[of_root[r]].tracklets.push(v);
    }
    for (k, a) in arcs.iter().enumerate() {
        let r = root(&mut parent, a.from as usize);
        parts[of_root[r]].links.push(k);
    }
    parts
}

/// One component's optimum: its trajectories (ids not yet set), the links it uses, the solver's counts.
struct Solved {
    trajectories: Vec<Trajectory>,
    links_used: u64,
    stats: flow::SolveStats,
}

/// Solves one component's network exactly and reads its trajectories with their links' margins.
fn solve_component(part: &Component, tracklets: &[TrackletScore], arcs: &[LinkArc]) -> Solved {
    let local = |global: usize| {
        part.tracklets
            .binary_search(&global)
            .expect("a link's ends lie in its component") as u32
    };
    let mut builder = TrackletGraphBuilder::new();
    for &i in &part.tracklets {
        let t = &tracklets[i];
        builder.add_tracklet(TrackletCosts {
            entry: t.entry_cost,
            detection: t.detection_cost,
            exit: t.exit_cost,
        });
    }
    for &k in &part.links {
        let a = arcs[k];
        builder.add_link(local(a.from as usize), local(a.to as usize), a.cost);
    }
    let network = builder
        .build()
        .expect("the whole network was checked: a part of a DAG is a DAG");
    let graph = network.graph();
    let solution = flow::solve(graph);
    let link_arc = |j: usize| (3 * part.tracklets.len() + j) as u32;
    // The link with flow out of each tracklet (a tracklet's own arc carries at most one unit), by global index.
    let mut next_link: BTreeMap<usize, usize> = BTreeMap::new();
    let mut used: Vec<(usize, u32)> = Vec::new();
    for (j, &k) in part.links.iter().enumerate() {
        if solution.arc_flow[link_arc(j) as usize] {
            let previous = next_link.insert(arcs[k].from as usize, k);
            debug_assert!(previous.is_none(), "one unit leaves tracklet {}", arcs[k].from);
            used.push((k, link_arc(j)));
        }
    }
    let margins = flow::margins(graph, &solution, &used.iter().map(|&(_, arc)| arc).collect::<Vec<_>>());
    let margin_of: BTreeMap<usize, f64> = used.iter().map(|&(k, _)| k).zip(margins).collect();
    let trajectories = network
        .trajectories(&solution)
        .iter()
        .map(|path| {
            let path: Vec<usize> = path.iter().map(|&i| part.tracklets[i as usize]).collect();
            trajectory(&path, tracklets, arcs, &next_link, &margin_of)
        })
        .collect();
    Solved {
        trajectories,
        links_used: used.len() as u64,
        stats: solution.stats,
    }
}

/// One path of the flow as a trajectory (its id is set once all are sorted).
fn trajectory(
    path: &[usize],
    tracklets: &[TrackletScore],
    arcs: &[LinkArc],
    next_link: &BTreeMap<usize, usize>,
    margin_of: &BTreeMap<usize, f64>,
) -> Trajectory {
    let trajectory_links = path[..path.len() - 1]
        .iter()
        .map(|i| {
            let link = *next_link
                .get(i)
                .expect("consecutive tracklets of a path are joined by a link with flow");
            let a = arcs[link];
            TrajectoryLink {
                from_tracklet_id: tracklets[a.from as usize].tracklet_id.clone(),
                to_tracklet_id: tracklets[a.to as usize].tracklet_id.clone(),
                cost: a.cost,
                margin: margin_of[&link],
            }
        })
        .collect();
    let path: Vec<&TrackletScore> = path.iter().map(|&i| &tracklets[i]).collect();
    trajectory_of(&path, trajectory_links)
}

/// The trajectory through `path`'s tracklets joined by `links` (one fewer, in order), its cost summed as
/// the flow's path is: entry and exit, then each tracklet's own arc and the link out of it (its id is set
/// once all are sorted).
fn trajectory_of(path: &[&TrackletScore], links: Vec<TrajectoryLink>) -> Trajectory {
    let (first, last) = (path[0], path[path.len() - 1]);
    let mut cost = first.entry_cost + last.exit_cost;
    for (k, t) in path.iter().enumerate() {
        cost += t.detection_cost;
        if let Some(l) = links.get(k) {
            cost += l.cost;
        }
    }
    Trajectory {
        trajectory_id: 0,
        tracklet_ids: path.iter().map(|t| t.tracklet_id.clone()).collect(),
        camera_ids: path.iter().map(|t| t.camera_id.clone()).collect(),
        start_ns: first.start_ns,
        end_ns: path.iter().map(|t| t.end_ns).max().unwrap_or(first.end_ns),
        links,
        cost,
    }
}
