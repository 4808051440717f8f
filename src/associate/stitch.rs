//! Overlapping time windows' optima stitched into one set of trajectories ([`stitch`]).
//!
//! Each window ([`super::window`]) owns the tracklets that end in its core, and decides for each of them
//! whether it is on a trajectory and which link (if any) continues it: the link out of a tracklet is
//! decided by the window whose core holds the tracklet's end. The trajectories are rebuilt from the kept
//! links. A tracklet has one link out (one window decides it); two windows may continue two tracklets into
//! the same one, and then the link that the to-tracklet's own window chose is kept, else the cheaper (then
//! the from-tracklet's id): every tracklet is on at most one trajectory, and links follow time, so the
//! trajectories are simple paths. A link's margin is its deciding window's.
//!
//! The result is the whole network's optimum when every window's optimum decides the tracklets it owns as
//! the whole's does; that needs no link of the optimum to reach past its deciding window (its gap under the
//! overlap: a cut link is never kept) and no window's decisions in its core to be changed by what the window
//! leaves out (trajectories cut at its edges enter and leave the window at the cost of a start or an end).
//! Where those fail the stitched trajectories are valid but costlier; docs/scale.md measures the gap.

use super::record::{AssociateWindow, AssociationStats, Trajectory, TrajectoryLink};
use super::{numbered, trajectory_of, AssociateOutput, AssociateParams};
use crate::hash::FastSet;
use crate::score::TrackletScore;
use std::collections::{BTreeMap, BTreeSet};

/// One window's output as `argus associate --windows` wrote it.
#[derive(Clone, Debug, PartialEq)]
pub struct WindowOutput {
    pub window: AssociateWindow,
    /// The tracklets it owns (their ends in its core).
    pub owned: Vec<TrackletScore>,
    pub trajectories: Vec<Trajectory>,
    pub stats: AssociationStats,
}

/// Why windows do not stitch: each names the window by its index in the list given.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum StitchError {
    #[error("window {window} of {windows}; expected window {expected} of {expected_windows} (give every window once, in order)")]
    Order {
        window: u64,
        windows: u64,
        expected: u64,
        expected_windows: u64,
    },
    #[error("window {index}: core [{start_ns}, {end_ns}) ns does not follow the previous window's core, which ends at {previous_end_ns} ns; expected windows of one cut of one scores file")]
    Core {
        index: usize,
        start_ns: u64,
        end_ns: u64,
        previous_end_ns: u64,
    },
    #[error("window {index}: tracklet {tracklet_id:?} is owned by window {first} too; expected each tracklet owned by one window")]
    OwnedTwice {
        index: usize,
        first: usize,
        tracklet_id: String,
    },
    #[error("window {index}: trajectory {trajectory_id}: {problem}")]
    Trajectory {
        index: usize,
        trajectory_id: u64,
        problem: String,
    },
    #[error("{left} tracklets on trajectories lie on a cycle of kept links; expected links that follow time")]
    Cycle { left: u64 },
    #[error("window {index}: the link {from:?} → {to:?} ends in a tracklet that no window owns; expected windows of one cut of one scores file")]
    Unowned { index: usize, from: String, to: String },
}

impl StitchError {
    /// The index of the window the error is about, if one.
    pub fn window(&self) -> Option<usize> {
        match self {
            StitchError::Order { expected, .. } => Some(*expected as usize),
            StitchError::Core { index, .. }
            | StitchError::OwnedTwice { index, .. }
            | StitchError::Trajectory { index, .. }
            | StitchError::Unowned { index, .. } => Some(*index),
            StitchError::Cycle { .. } => None,
        }
    }
}

/// What the stitch produced, and what it had to give up.
#[derive(Clone, Debug, PartialEq)]
pub struct StitchOutput {
    pub output: AssociateOutput,
    /// Links out of owned tracklets that reach past their window (never kept), summed over windows.
    pub cut_links: u64,
    /// Links kept by one window into a tracklet that another's kept link also enters, dropped; with the
    /// first (by from-tracklet id).
    pub conflicts: u64,
    pub first_conflict: Option<(String, String)>,
}

/// The windows' decisions stitched into trajectories (see the module's doc). `windows` must be the windows
/// 0, 1, ... of one cut, in order.
pub fn stitch(windows: &[WindowOutput], params: &AssociateParams) -> Result<StitchOutput, StitchError> {
    let count = windows.len() as u64;
    for (k, w) in windows.iter().enumerate() {
        let r = &w.window;
        if r.window != k as u64 || r.windows != count {
            return Err(StitchError::Order {
                window: r.window,
                windows: r.windows,
                expected: k as u64,
                expected_windows: count,
            });
        }
        if k > 0 && r.core_start_ns != windows[k - 1].window.core_end_ns {
            return Err(StitchError::Core {
                index: k,
                start_ns: r.core_start_ns,
                end_ns: r.core_end_ns,
                previous_end_ns: windows[k - 1].window.core_end_ns,
            });
        }
    }
    // Every tracklet, by its owner.
    let mut owner: BTreeMap<&str, (usize, &TrackletScore)> = BTreeMap::new();
    for (k, w) in windows.iter().enumerate() {
        for t in &w.owned {
            if let Some(&(first, _)) = owner.get(t.tracklet_id.as_str()) {
                return Err(StitchError::OwnedTwice {
                    index: k,
                    first,
                    tracklet_id: t.tracklet_id.clone(),
                });
            }
            owner.insert(&t.tracklet_id, (k, t));
        }
    }
    // Each window's decisions on its own tracklets: on a trajectory, the link out, the link in.
    let mut used: BTreeSet<&str> = BTreeSet::new();
    let mut next: BTreeMap<&str, &TrajectoryLink> = BTreeMap::new();
    let mut own_previous: BTreeMap<&str, &str> = BTreeMap::new();
    for (k, w) in windows.iter().enumerate() {
        let owned: FastSet<&str> = w.owned.iter().map(|t| t.tracklet_id.as_str()).collect();
        for t in &w.trajectories {
            let bad = |problem: String| StitchError::Trajectory {
                index: k,
                trajectory_id: t.trajectory_id,
                problem,
            };
            if t.tracklet_ids.is_empty() || t.links.len() + 1 != t.tracklet_ids.len() {
                return Err(bad(format!(
                    "{} tracklets and {} links; expected one link fewer than tracklets",
                    t.tracklet_ids.len(),
                    t.links.len()
                )));
            }
            for (i, id) in t.tracklet_ids.iter().enumerate() {
                if !owned.contains(id.as_str()) {
                    continue;
                }
                used.insert(id);
                if let Some(l) = t.links.get(i) {
                    if l.from_tracklet_id != *id || l.to_tracklet_id != t.tracklet_ids[i + 1] {
                        return Err(bad(format!(
                            "link {i} is {:?} → {:?}; expected {id:?} → {:?}",
                            l.from_tracklet_id,
                            l.to_tracklet_id,
                            t.tracklet_ids[i + 1]
                        )));
                    }
                    if !owner.contains_key(l.to_tracklet_id.as_str()) {
                        return Err(StitchError::Unowned {
                            index: k,
                            from: l.from_tracklet_id.clone(),
                            to: l.to_tracklet_id.clone(),
                        });
                    }
                    next.insert(id, l);
                }
                if i > 0 {
                    own_previous.insert(id, &t.tracklet_ids[i - 1]);
                }
            }
        }
    }
    // One link into each tracklet: the one its own window chose, else the cheapest.
    let mut into: BTreeMap<&str, Vec<&TrajectoryLink>> = BTreeMap::new();
    for &l in next.values() {
        into.entry(&l.to_tracklet_id).or_default().push(l);
    }
    let (mut conflicts, mut first_conflict) = (0u64, None);
    let mut previous: BTreeMap<&str, &str> = BTreeMap::new();
    for (to, candidates) in into {
        let kept = candidates
            .iter()
            .find(|l| own_previous.get(to) == Some(&l.from_tracklet_id.as_str()))
            .or_else(|| {
                candidates.iter().min_by(|a, b| {
                    a.cost
                        .total_cmp(&b.cost)
                        .then_with(|| a.from_tracklet_id.cmp(&b.from_tracklet_id))
                })
            })
            .expect("a tracklet entered has a link in");
        for l in &candidates {
            if l.from_tracklet_id != kept.from_tracklet_id {
                conflicts += 1;
                if first_conflict.is_none() {
                    first_conflict = Some((l.from_tracklet_id.clone(), l.to_tracklet_id.clone()));
                }
                next.remove(l.from_tracklet_id.as_str());
            }
        }
        used.insert(to);
        previous.insert(to, &kept.from_tracklet_id);
    }
    // The paths, from each used tracklet that no kept link enters.
    let mut trajectories: Vec<Trajectory> = Vec::new();
    for &start in used.iter().filter(|id| !previous.contains_key(*id)) {
        let mut path = vec![owner[start].1];
        let mut links = Vec::new();
        let mut at = start;
        while let Some(&l) = next.get(at) {
            at = &l.to_tracklet_id;
            path.push(owner[at].1);
            links.push(l.clone());
        }
        trajectories.push(trajectory_of(&path, links));
    }
    let tracklets: Vec<TrackletScore> = windows.iter().flat_map(|w| w.owned.iter().cloned()).collect();
    let mut stats = AssociationStats {
        tracklets: tracklets.len() as u64,
        links_used: next.len() as u64,
        largest_component_tracklets: windows
            .iter()
            .map(|w| w.stats.largest_component_tracklets)
            .max()
            .unwrap_or(0),
        ..AssociationStats::default()
    };
    let mut cut_links = 0;
    for w in windows {
        let s = &w.stats;
        stats.candidate_links += w.window.owned_links + w.window.cut_links;
        cut_links += w.window.cut_links;
        stats.components += s.components;
        stats.solver_paths += s.solver_paths;
        stats.solver_dijkstra_runs += s.solver_dijkstra_runs;
        stats.solver_settled_nodes += s.solver_settled_nodes;
        stats.solver_reset_nodes += s.solver_reset_nodes;
        stats.solver_clipped_arcs += s.solver_clipped_arcs;
        stats.solver_pruned_nodes += s.solver_pruned_nodes;
        stats.margin_searches += s.margin_searches;
    }
    let output = numbered(trajectories, stats, &tracklets, params);
    if output.stats.tracklets_used != used.len() as u64 {
        return Err(StitchError::Cycle {
            left: used.len() as u64 - output.stats.tracklets_used,
        });
    }
    Ok(StitchOutput {
        output,
        cut_links,
        conflicts,
        first_conflict,
    })
}
