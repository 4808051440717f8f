//! The training set: tracklets matched to GPS probe vehicles by ground position.
//!
//! A probe's track between two fixes is a straight line at constant speed. A tracklet is compared with every
//! probe that has fixes around it in its camera's part of the ground: at up to [`SAMPLES`] of its detections
//! the probe's interpolated position is looked up, and the mean distance taken. The tracklet is the probe's
//! when that mean is at most `probe_match_distance_m` and every other probe's is at least
//! `probe_match_margin_m` further. Nothing here reads the scene's identities.

use super::{Diagnostics, ScoreParams};
use crate::scene::traffic::GpsFix;
use crate::tracklets::Tracklet;
use rayon::prelude::*;
use std::collections::{BTreeMap, BTreeSet, HashMap};

/// Detections of a tracklet compared with a probe's track, evenly spaced.
const SAMPLES: usize = 8;
/// Fewest detections with ground points for a tracklet to be matched: a single GPS-noisy comparison could
/// pick a neighbour of the probe.
const MIN_POINTS: usize = 3;
/// The longest time between two fixes that a position is interpolated across, nanoseconds.
const MAX_FIX_GAP_NS: u64 = 3_000_000_000;
/// Side of the grid cells that assign fixes to cameras, metres.
const CELL_M: f64 = 100.0;

/// A box `[min x, min y, max x, max y]` that holds nothing yet.
pub(crate) const EMPTY_BOX: [f64; 4] = [f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY];

/// The smallest box `[min x, min y, max x, max y]` that holds both.
pub(crate) fn union(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
    [a[0].min(b[0]), a[1].min(b[1]), a[2].max(b[2]), a[3].max(b[3])]
}

/// What learning reads of a tracklet's whole path, besides the few detections a cut path keeps
/// ([`super::cut_for_learning`]): the detections the probe matching compares and the bounding box of its
/// ground points (the cameras' grounds and coverages are the union of their tracklets' boxes).
#[derive(Clone, Debug, PartialEq)]
pub struct PathFacts {
    /// Up to [`SAMPLES`] ground points, evenly spaced over the path's; `None` with fewer than [`MIN_POINTS`].
    pub(crate) probe_samples: Option<Vec<(u64, [f64; 2])>>,
    /// `[min x, min y, max x, max y]` of the path's ground points, metres; `None` without any.
    pub(crate) ground_box: Option<[f64; 4]>,
    /// Whether the tracklet beside these facts has its whole path (else it was cut for learning).
    pub(crate) whole: bool,
}

impl PathFacts {
    /// The facts of `t`'s path, which `t` keeps whole.
    pub fn of(t: &Tracklet) -> PathFacts {
        let points: Vec<(u64, [f64; 2])> = t
            .path
            .iter()
            .filter_map(|p| p.point_in_world_m.map(|w| (p.t_ns, w)))
            .collect();
        let ground_box = (!points.is_empty()).then(|| {
            points
                .iter()
                .fold(EMPTY_BOX, |b, (_, p)| union(b, [p[0], p[1], p[0], p[1]]))
        });
        let probe_samples = (points.len() >= MIN_POINTS).then(|| {
            let step = points.len().div_ceil(SAMPLES).max(1);
            points.iter().step_by(step).copied().collect()
        });
        PathFacts {
            probe_samples,
            ground_box,
            whole: true,
        }
    }
}

/// Where each camera's tracklets lie on the ground: the only places a GPS fix can match a tracklet. Built
/// from the tracklets alone, so a reader can keep only the fixes that [`Grounds::keeps`] (a city's GPS is
/// mostly between cameras) and [`match_probes`] gives the same training set from those.
pub struct Grounds {
    /// Per camera with ground points (by id, sorted): its tracklets' indices and its ground bounding box,
    /// widened by the match distance and margin.
    cameras: Vec<(Vec<usize>, [f64; 4])>,
    /// Cell → the cameras whose box meets it. Looked up only, never iterated.
    grid: HashMap<(i64, i64), Vec<usize>>,
}

impl Grounds {
    /// From the tracklets and what their whole paths give (`facts[i]` of `tracklets[i]`).
    pub fn new(tracklets: &[&Tracklet], facts: &[&PathFacts], params: &ScoreParams) -> Grounds {
        let mut cameras: BTreeMap<&str, (Vec<usize>, [f64; 4])> = BTreeMap::new();
        for (i, (t, f)) in tracklets.iter().zip(facts).enumerate() {
            let entry = cameras
                .entry(t.camera_id.as_str())
                .or_insert_with(|| (Vec::new(), EMPTY_BOX));
            entry.0.push(i);
            if let Some(g) = f.ground_box {
                entry.1 = union(entry.1, g);
            }
        }
        let pad = params.probe_match_distance_m + params.probe_match_margin_m;
        let cameras: Vec<(Vec<usize>, [f64; 4])> = cameras
            .into_values()
            .filter(|(_, b)| b[0].is_finite())
            .map(|(indices, b)| (indices, [b[0] - pad, b[1] - pad, b[2] + pad, b[3] + pad]))
            .collect();
        let mut grid: HashMap<(i64, i64), Vec<usize>> = HashMap::new();
        for (k, (_, b)) in cameras.iter().enumerate() {
            for cx in cell(b[0])..=cell(b[2]) {
                for cy in cell(b[1])..=cell(b[3]) {
                    grid.entry((cx, cy)).or_default().push(k);
                }
            }
        }
        Grounds { cameras, grid }
    }

    /// The cameras (indices into `cameras`) whose ground holds the fix.
    fn holding(&self, f: &GpsFix) -> impl Iterator<Item = usize> + '_ {
        let [x, y] = f.point_in_world_m;
        self.grid
            .get(&(cell(x), cell(y)))
            .into_iter()
            .flatten()
            .copied()
            .filter(move |&k| {
                let b = self.cameras[k].1;
                x >= b[0] && x <= b[2] && y >= b[1] && y <= b[3]
            })
    }

    /// Whether the fix lies on some camera's ground: a fix that does not is never compared with a
    /// tracklet.
    pub fn keeps(&self, f: &GpsFix) -> bool {
        self.holding(f).next().is_some()
    }
}

/// The training labels: index into `tracklets` → probe vehicle id, for the tracklets matched to one.
/// `gps` may hold every fix of the scene or only those the tracklets' [`Grounds`] keep: the result is the
/// same.
pub fn match_probes(
    tracklets: &[&Tracklet],
    facts: &[&PathFacts],
    gps: &[GpsFix],
    params: &ScoreParams,
    diagnostics: &mut Diagnostics,
) -> BTreeMap<usize, u64> {
    if gps.is_empty() {
        return BTreeMap::new();
    }
    let grounds = Grounds::new(tracklets, facts, params);
    let mut fixes_of: Vec<Vec<&GpsFix>> = vec![Vec::new(); grounds.cameras.len()];
    for f in gps {
        for k in grounds.holding(f) {
            fixes_of[k].push(f);
        }
    }
    let jobs: Vec<(&[usize], Vec<&GpsFix>)> = grounds
        .cameras
        .iter()
        .zip(fixes_of)
        .map(|((indices, _), f)| (indices.as_slice(), f))
        .collect();
    let results: Vec<(Vec<(usize, u64)>, u64)> = jobs
        .into_par_iter()
        .map(|(indices, fixes)| match_camera(tracklets, facts, indices, fixes, params))
        .collect();
    let mut out = BTreeMap::new();
    let mut ambiguous = 0;
    for (matches, a) in results {
        out.extend(matches);
        ambiguous += a;
    }
    diagnostics.add(
        "probe_match_ambiguous",
        ambiguous,
        "tracklets near a probe vehicle's track but as near another's: left out of the training set",
    );
    out
}

fn cell(v: f64) -> i64 {
    (v / CELL_M).floor() as i64
}

/// Matches one camera's tracklets against the fixes in its part of the ground; also counts the ambiguous.
fn match_camera(
    tracklets: &[&Tracklet],
    facts: &[&PathFacts],
    indices: &[usize],
    mut fixes: Vec<&GpsFix>,
    params: &ScoreParams,
) -> (Vec<(usize, u64)>, u64) {
    fixes.sort_by_key(|f| (f.t_ns, f.vehicle_id));
    let mut tracks: BTreeMap<u64, Vec<&GpsFix>> = BTreeMap::new();
    for &f in &fixes {
        tracks.entry(f.vehicle_id).or_default().push(f);
    }
    let mut out: Vec<(usize, u64, f64)> = Vec::new();
    let mut ambiguous = 0;
    for &i in indices {
        let t = tracklets[i];
        let Some(samples) = facts[i].probe_samples.as_deref() else {
            continue;
        };
        let lo = fixes.partition_point(|f| f.t_ns + MAX_FIX_GAP_NS < t.start_ns);
        let hi = fixes.partition_point(|f| f.t_ns <= t.end_ns + MAX_FIX_GAP_NS);
        let vehicles: BTreeSet<u64> = fixes[lo..hi].iter().map(|f| f.vehicle_id).collect();
        let mut distances: Vec<(f64, u64)> = vehicles
            .iter()
            .filter_map(|v| mean_distance(&tracks[v], samples).map(|d| (d, *v)))
            .collect();
        distances.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        match distances.as_slice() {
            [(best, v), rest @ ..] if *best <= params.probe_match_distance_m => {
                if rest
                    .first()
                    .is_some_and(|(second, _)| *second < best + params.probe_match_margin_m)
                {
                    ambiguous += 1;
                } else {
                    out.push((i, *v, *best));
                }
            }
            _ => {}
        }
    }
    // A probe is one vehicle: of its matches chained by overlapping spans, only the nearest is kept (the
    // others are neighbours in traffic).
    out.sort_by(|a, b| (a.1, tracklets[a.0].start_ns, a.0).cmp(&(b.1, tracklets[b.0].start_ns, b.0)));
    let mut kept = Vec::with_capacity(out.len());
    let mut k = 0;
    while k < out.len() {
        // A run of matches of one vehicle chained by overlapping spans.
        let mut end = tracklets[out[k].0].end_ns;
        let mut j = k + 1;
        while j < out.len() && out[j].1 == out[k].1 && tracklets[out[j].0].start_ns <= end {
            end = end.max(tracklets[out[j].0].end_ns);
            j += 1;
        }
        if j == k + 1 {
            kept.push((out[k].0, out[k].1));
        } else {
            let best = out[k..j]
                .iter()
                .min_by(|a, b| a.2.total_cmp(&b.2).then(a.0.cmp(&b.0)))
                .expect("a non-empty run");
            ambiguous += (j - k) as u64 - 1;
            kept.push((best.0, best.1));
        }
        k = j;
    }
    (kept, ambiguous)
}

/// Mean distance between the samples and the probe's interpolated positions at their times, over the samples
/// the probe's fixes bracket; `None` when they bracket fewer than half of them.
fn mean_distance(track: &[&GpsFix], samples: &[(u64, [f64; 2])]) -> Option<f64> {
    let mut sum = 0.0;
    let mut n = 0usize;
    for &(t, p) in samples {
        let k = track.partition_point(|f| f.t_ns <= t);
        if k == 0 || k == track.len() && track[k - 1].t_ns != t {
            continue;
        }
        let a = track[k - 1];
        let q = if a.t_ns == t {
            a.point_in_world_m
        } else {
            let b = track[k];
            if b.t_ns - a.t_ns > MAX_FIX_GAP_NS {
                continue;
            }
            let u = (t - a.t_ns) as f64 / (b.t_ns - a.t_ns) as f64;
            let (pa, pb) = (a.point_in_world_m, b.point_in_world_m);
            [pa[0] + u * (pb[0] - pa[0]), pa[1] + u * (pb[1] - pa[1])]
        };
        sum += (p[0] - q[0]).hypot(p[1] - q[1]);
        n += 1;
    }
    (n > 0 && 2 * n >= samples.len()).then(|| sum / n as f64)
}
