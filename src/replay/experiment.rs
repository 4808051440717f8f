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

/// A mean over seeds with its 95 % interval (Student's t over the seeds that define the value).
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct Summary {
    pub mean: f64,
    /// The interval's ends (equal to the mean for a single run).
    pub low: f64,
    pub high: f64,
    /// Runs that define the value.
    pub n: u64,
}

/// The two-sided 95 % quantile of Student's t with `df` degrees of freedom (table to 30, then the
/// Cornish-Fisher expansion around 1.96, within 1e-3 of the exact value).
fn t_975(df: u64) -> f64 {
    const TABLE: [f64; 30] = [
        12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160, 2.145, 2.131,
        2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048, 2.045, 2.042,
    ];
    match df {
        0 => f64::NAN,
        1..=30 => TABLE[df as usize - 1],
        _ => {
            let (z, n) = (1.959_964_f64, df as f64);
            z + (z.powi(3) + z) / (4.0 * n) + (5.0 * z.powi(5) + 16.0 * z.powi(3) + 3.0 * z) / (96.0 * n * n)
        }
    }
}

/// The mean and 95 % interval of the defined values (absent when none is).
pub fn summary(values: impl Iterator<Item = Option<f64>>) -> Option<Summary> {
    let v: Vec<f64> = values.flatten().collect();
    let n = v.len();
    if n == 0 {
        return None;
    }
    let mean = v.iter().sum::<f64>() / n as f64;
    let half = if n < 2 {
        0.0
    } else {
        let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
        t_975(n as u64 - 1) * (var / n as f64).sqrt()
    };
    Some(Summary {
        mean,
        low: mean - half,
        high: mean + half,
        n: n as u64,
    })
}

/// One (actors, strategy) over the seeds: each metric's mean and 95 % interval.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Row {
    pub actors: usize,
    pub strategy: Strategy,
    pub runs: u64,
    /// Absent when no run defines the metric.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mean_acquisition_delay_frames: Option<Summary>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mean_acquisition_delay_s: Option<Summary>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub size_increase_per_frame: Option<Summary>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub size_increase_per_target: Option<Summary>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lifetime_max_size_increase: Option<Summary>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub observed_share: Option<Summary>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub never_acquired: Option<Summary>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tracks_lost: Option<Summary>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mean_entropy_nats: Option<Summary>,
}

/// The paired difference of two strategies on the same seeds, per number of actors: `a` − `b` for each
/// seed where both define the metric, its mean and 95 % interval.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Paired {
    pub actors: usize,
    pub a: Strategy,
    pub b: Strategy,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mean_acquisition_delay_frames: Option<Summary>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub size_increase_per_frame: Option<Summary>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub never_acquired: Option<Summary>,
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
    jobs(truth, sweep)?
        .par_iter()
        .map(|job| run(job, cameras, truth, image_truth, base))
        .collect()
}

/// One replay of a sweep: which targets it keeps (`actors` of them, drawn with `seed`) and its strategy.
#[derive(Clone, Debug)]
pub struct Job {
    pub actors: usize,
    pub seed: u64,
    pub strategy: Strategy,
    /// The kept targets' ids, sorted.
    pub target_ids: Vec<u64>,
}

/// The sweep's replays in (actors, seed, strategy) order: what [`sweep`] runs, for a caller that runs
/// them itself ([`run`] each) and counts them.
pub fn jobs(truth: &[GroundTruth], sweep: &Sweep) -> Result<Vec<Job>, ExperimentError> {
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
    Ok(sweep
        .actors
        .iter()
        .flat_map(|&n| (1..=sweep.seeds).flat_map(move |s| sweep.strategies.iter().map(move |&k| (n, s, k))))
        .map(|(actors, seed, strategy)| Job {
            actors,
            seed,
            strategy,
            target_ids: subset(&ids, actors, seed),
        })
        .collect())
}

/// One replay of the sweep on the scene's kept targets, and its metrics.
pub fn run(
    job: &Job,
    cameras: &[Camera],
    truth: &[GroundTruth],
    image_truth: &[ImageTruth],
    base: &ReplayParams,
) -> Result<Run, ExperimentError> {
    let (actors, seed, strategy) = (job.actors, job.seed, job.strategy);
    let keep: BTreeSet<u64> = job.target_ids.iter().copied().collect();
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
        target_ids: job.target_ids.clone(),
        metrics: replay_metrics(&out.frames, &out.cameras, &out.tracks, &out.targets),
    })
}

/// One row per (actors, strategy), in the sweep's order.
pub fn rows(runs: &[Run], sweep: &Sweep) -> Vec<Row> {
    let mut out = Vec::new();
    for &actors in &sweep.actors {
        for &strategy in &sweep.strategies {
            let mine: Vec<&ReplayMetrics> = runs
                .iter()
                .filter(|r| r.actors == actors && r.strategy == strategy)
                .map(|r| &r.metrics)
                .collect();
            let of = |f: fn(&ReplayMetrics) -> Option<f64>| summary(mine.iter().map(|m| f(m)));
            out.push(Row {
                actors,
                strategy,
                runs: mine.len() as u64,
                mean_acquisition_delay_frames: of(|m| m.mean_acquisition_delay_frames),
                mean_acquisition_delay_s: of(|m| m.mean_acquisition_delay_s),
                size_increase_per_frame: of(|m| m.size_increase_per_frame),
                size_increase_per_target: of(|m| m.size_increase_per_target),
                lifetime_max_size_increase: of(|m| m.lifetime_max_size_increase),
                observed_share: of(|m| m.observed_share),
                never_acquired: of(|m| Some(m.never_acquired as f64)),
                tracks_lost: of(|m| Some(m.tracks_lost as f64)),
                mean_entropy_nats: of(|m| m.mean_entropy_nats),
            });
        }
    }
    out
}

/// `a` − `b` per number of actors, paired by seed (absent when the sweep lacks either strategy).
pub fn paired(runs: &[Run], sweep: &Sweep, a: Strategy, b: Strategy) -> Vec<Paired> {
    if !(sweep.strategies.contains(&a) && sweep.strategies.contains(&b)) {
        return Vec::new();
    }
    let find = |actors: usize, seed: u64, k: Strategy| {
        runs.iter()
            .find(|r| r.actors == actors && r.seed == seed && r.strategy == k)
            .map(|r| &r.metrics)
    };
    sweep
        .actors
        .iter()
        .map(|&actors| {
            let pairs: Vec<(&ReplayMetrics, &ReplayMetrics)> = (1..=sweep.seeds)
                .filter_map(|seed| Some((find(actors, seed, a)?, find(actors, seed, b)?)))
                .collect();
            let diff = |f: fn(&ReplayMetrics) -> Option<f64>| summary(pairs.iter().map(|(x, y)| Some(f(x)? - f(y)?)));
            Paired {
                actors,
                a,
                b,
                mean_acquisition_delay_frames: diff(|m| m.mean_acquisition_delay_frames),
                size_increase_per_frame: diff(|m| m.size_increase_per_frame),
                never_acquired: diff(|m| Some(m.never_acquired as f64)),
            }
        })
        .collect()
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

    #[test]
    fn intervals_are_students_t() {
        // 1, 2, 3: mean 2, sd 1, half-width t(2) / sqrt(3) = 4.303 / 1.732.
        let s = summary([Some(1.0), None, Some(2.0), Some(3.0)].into_iter()).unwrap();
        assert_eq!((s.mean, s.n), (2.0, 3));
        assert!((s.high - s.mean - 4.303 / 3f64.sqrt()).abs() < 1e-12);
        assert!((s.mean - s.low - (s.high - s.mean)).abs() < 1e-12);
        let one = summary([Some(5.0)].into_iter()).unwrap();
        assert_eq!((one.low, one.high), (5.0, 5.0));
        assert_eq!(summary([None].into_iter()), None);
        // The expansion beyond the table: t(40) = 2.0211, t(120) = 1.9799.
        assert!((t_975(40) - 2.0211).abs() < 1e-3 && (t_975(120) - 1.9799).abs() < 1e-3);
        assert!((t_975(31) - 2.0395).abs() < 1e-3);
    }
}
