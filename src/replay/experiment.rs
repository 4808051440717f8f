//! The sweep behind the paper's Figure 5 (`argus experiment active`): for every number of actors and
//! seed, a subset of the scene's targets (drawn with the seed) is replayed under every strategy, and the
//! replay's metrics are averaged over seeds per (actors, strategy).

use crate::replay::metrics::{replay_metrics, ReplayMetrics};
use crate::replay::params::{ReplayParams, Strategy};
use crate::replay::sim::{replay, ReplayError, ReplayInput};
use crate::scene::{Camera, GroundTruth, ImageTruth};
use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::Serialize;
use std::collections::BTreeSet;

/// What to sweep.
#[derive(Clone, Debug, Serialize)]
pub struct Sweep {
    /// Numbers of actors (targets kept from the scene), ascending.
    pub actors: Vec<usize>,
    /// Seeds 1..=seeds: the subset drawn, the detector's draws, the random strategy.
    pub seeds: u64,
    pub strategies: Vec<Strategy>,
}

/// One (actors, seed, strategy) run.
#[derive(Clone, Debug, Serialize)]
pub struct Run {
    pub actors: usize,
    pub seed: u64,
    pub strategy: Strategy,
    pub target_ids: Vec<u64>,
    pub metrics: ReplayMetrics,
}

/// The mean over seeds of one (actors, strategy).
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Row {
    pub actors: usize,
    pub strategy: Strategy,
    pub runs: u64,
    /// Means over the runs that define them (absent when none does).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mean_acquisition_delay_frames: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub relative_size_increase: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub observed_share: Option<f64>,
    pub never_acquired: f64,
    pub tracks_lost: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mean_entropy_nats: Option<f64>,
}

/// The scene's target ids, sorted, and the `n` of them kept for a seed (a seeded shuffle).
pub fn subset(ids: &[u64], n: usize, seed: u64) -> Vec<u64> {
    let mut ids = ids.to_vec();
    ids.sort_unstable();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(7);
    ids.shuffle(&mut rng);
    let mut kept: Vec<u64> = ids.into_iter().take(n).collect();
    kept.sort_unstable();
    kept
}

#[derive(Debug, thiserror::Error)]
pub enum ExperimentError {
    #[error("the scene has {available} targets; --actors asks for {asked}")]
    TooFewTargets { available: usize, asked: usize },
    #[error("actors {actors}, seed {seed}, strategy {strategy:?}")]
    Replay {
        actors: usize,
        seed: u64,
        strategy: Strategy,
        source: ReplayError,
    },
}

/// Every run of the sweep, in (actors, seed, strategy) order (computed in parallel, collected in order).
pub fn sweep(
    cameras: &[Camera],
    truth: &[GroundTruth],
    image_truth: &[ImageTruth],
    base: &ReplayParams,
    sweep: &Sweep,
) -> Result<Vec<Run>, ExperimentError> {
    let ids: Vec<u64> = truth
        .iter()
        .map(|g| g.target_id)
        .collect::<BTreeSet<_>>()
        .into_iter()
        .collect();
    if let Some(&asked) = sweep.actors.iter().find(|&&n| n > ids.len() || n == 0) {
        return Err(ExperimentError::TooFewTargets {
            available: ids.len(),
            asked,
        });
    }
    let jobs: Vec<(usize, u64, Strategy)> = sweep
        .actors
        .iter()
        .flat_map(|&n| (1..=sweep.seeds).flat_map(move |s| sweep.strategies.iter().map(move |&k| (n, s, k))))
        .collect();
    jobs.par_iter()
        .map(|&(actors, seed, strategy)| {
            let kept = subset(&ids, actors, seed);
            let keep: BTreeSet<u64> = kept.iter().copied().collect();
            let truth: Vec<GroundTruth> = truth.iter().filter(|g| keep.contains(&g.target_id)).cloned().collect();
            let image_truth: Vec<ImageTruth> = image_truth
                .iter()
                .filter(|g| keep.contains(&g.target_id))
                .cloned()
                .collect();
            let params = ReplayParams {
                seed,
                strategy,
                ..base.clone()
            };
            let out = replay(
                ReplayInput {
                    cameras,
                    truth: &truth,
                    image_truth: &image_truth,
                },
                &params,
            )
            .map_err(|source| ExperimentError::Replay {
                actors,
                seed,
                strategy,
                source,
            })?;
            Ok(Run {
                actors,
                seed,
                strategy,
                target_ids: kept,
                metrics: replay_metrics(&out.frames, &out.cameras, &out.tracks, &out.targets),
            })
        })
        .collect()
}

fn mean(values: impl Iterator<Item = Option<f64>>) -> Option<f64> {
    let v: Vec<f64> = values.flatten().collect();
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

/// The means over seeds, one row per (actors, strategy), in the sweep's order.
pub fn rows(runs: &[Run], sweep: &Sweep) -> Vec<Row> {
    let mut out = Vec::new();
    for &actors in &sweep.actors {
        for &strategy in &sweep.strategies {
            let mine: Vec<&Run> = runs
                .iter()
                .filter(|r| r.actors == actors && r.strategy == strategy)
                .collect();
            let n = mine.len().max(1) as f64;
            out.push(Row {
                actors,
                strategy,
                runs: mine.len() as u64,
                mean_acquisition_delay_frames: mean(mine.iter().map(|r| r.metrics.mean_acquisition_delay_frames)),
                relative_size_increase: mean(mine.iter().map(|r| r.metrics.relative_size_increase)),
                observed_share: mean(mine.iter().map(|r| r.metrics.observed_share)),
                never_acquired: mine.iter().map(|r| r.metrics.never_acquired as f64).sum::<f64>() / n,
                tracks_lost: mine.iter().map(|r| r.metrics.tracks_lost as f64).sum::<f64>() / n,
                mean_entropy_nats: mean(mine.iter().map(|r| r.metrics.mean_entropy_nats)),
            });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn subsets_are_seeded_nested_in_size_order_and_sorted() {
        let ids: Vec<u64> = (10..30).collect();
        let a = subset(&ids, 5, 3);
        assert_eq!(a, subset(&ids, 5, 3));
        assert_ne!(a, subset(&ids, 5, 4));
        assert!(a.windows(2).all(|w| w[0] < w[1]));
        // A larger subset of the same seed holds the smaller one.
        let b = subset(&ids, 9, 3);
        assert!(a.iter().all(|id| b.contains(id)));
    }
}
