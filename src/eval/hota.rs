//! HOTA, Higher Order Tracking Accuracy (Luiten et al., IJCV 2021), as TrackEval's `HOTA` metric computes it:
//! detection (DetA, DetRe, DetPr), association (AssA, AssRe, AssPr) and localisation (LocA) at each
//! localisation threshold α = 0.05, 0.10, …, 0.95, HOTA = √(DetA·AssA) per α, and each averaged over the α.
//!
//! Per sequence, two passes over the frames:
//! 1. every (object, hypothesis) pair gathers its per-frame similarity normalised by the rows and columns it
//!    competes with; the pair's global alignment is that sum over the union of the two ids' frames;
//! 2. per frame, the assignment maximising alignment × similarity; a pair is a true positive at α when its
//!    similarity is at least α. A true positive's association score is the Jaccard index of its two ids'
//!    frames matched at α.
//!
//! Several sequences (or cameras) combine as TrackEval's `combine_sequences` does: counts add up, AssA, AssRe,
//! AssPr and LocA are averaged weighted by the true positives. The order of operations follows TrackEval's
//! wherever it decides a comparison; sums may differ from numpy's in the last bits.

use crate::eval::assignment::min_cost_assignment;
use crate::eval::Frame;
use crate::hash::FastMap;
use serde::Serialize;

/// The number of localisation thresholds α.
pub const ALPHAS: usize = 19;

/// The α of index `a`: numpy's `arange(0.05, 0.99, 0.05)`, which computes `0.05 + a·0.05`.
pub fn alpha(a: usize) -> f64 {
    0.05 + a as f64 * 0.05
}

/// One sequence's (or several combined) HOTA sub-metrics per α, as TrackEval keeps them between
/// sequences: integer counts and the association and localisation scores that combine weighted by `tp`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct HotaCounts {
    pub tp: [u64; ALPHAS],
    #[serde(rename = "fn")]
    pub fn_: [u64; ALPHAS],
    pub fp: [u64; ALPHAS],
    pub ass_a: [f64; ALPHAS],
    pub ass_re: [f64; ALPHAS],
    pub ass_pr: [f64; ALPHAS],
    pub loc_a: [f64; ALPHAS],
}

impl Default for HotaCounts {
    fn default() -> Self {
        HotaCounts {
            tp: [0; ALPHAS],
            fn_: [0; ALPHAS],
            fp: [0; ALPHAS],
            ass_a: [0.0; ALPHAS],
            ass_re: [0.0; ALPHAS],
            ass_pr: [0.0; ALPHAS],
            loc_a: [0.0; ALPHAS],
        }
    }
}

/// The HOTA figures of one row, each the mean over the α (fractions in [0, 1], as TrackEval's results
/// before it prints them as percentages). Serialised with TrackEval's names.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Hota {
    #[serde(rename = "HOTA")]
    pub hota: f64,
    #[serde(rename = "DetA")]
    pub det_a: f64,
    #[serde(rename = "AssA")]
    pub ass_a: f64,
    #[serde(rename = "LocA")]
    pub loc_a: f64,
    #[serde(rename = "DetRe")]
    pub det_re: f64,
    #[serde(rename = "DetPr")]
    pub det_pr: f64,
    #[serde(rename = "AssRe")]
    pub ass_re: f64,
    #[serde(rename = "AssPr")]
    pub ass_pr: f64,
}

/// TrackEval's names of the figures, in its order (the order of [`Hota::values`]).
pub const NAMES: [&str; 8] = ["HOTA", "DetA", "AssA", "DetRe", "DetPr", "AssRe", "AssPr", "LocA"];

impl Hota {
    /// The figures in the order of [`NAMES`].
    pub fn values(&self) -> [f64; 8] {
        [
            self.hota,
            self.det_a,
            self.ass_a,
            self.det_re,
            self.det_pr,
            self.ass_re,
            self.ass_pr,
            self.loc_a,
        ]
    }
}

/// TrackEval's summary layout: one row per sequence (or camera), the figures in percent with three decimals.
pub fn table(rows: &[(String, Hota)]) -> String {
    let name_width = rows.iter().map(|(n, _)| n.len()).max().unwrap_or(0);
    let mut out = format!("{:name_width$}", "");
    for h in NAMES {
        out += &format!(" {h:>7}");
    }
    out.push('\n');
    for (name, m) in rows {
        out += &format!("{name:name_width$}");
        for v in m.values() {
            out += &format!(" {:>7.3}", 100.0 * v);
        }
        out.push('\n');
    }
    out
}

/// HOTA of one sequence, with a similarity in [0, 1] of every (object, hypothesis) pair (IoU for boxes).
pub fn hota<T>(frames: &[Frame<T>], similarity: impl Fn(&T, &T) -> f64) -> HotaCounts {
    let mut res = HotaCounts::default();
    let num_truth: usize = frames.iter().map(|f| f.truth.len()).sum();
    let num_hypotheses: usize = frames.iter().map(|f| f.hypotheses.len()).sum();
    if num_hypotheses == 0 || num_truth == 0 {
        res.fn_ = [num_truth as u64; ALPHAS];
        res.fp = [num_hypotheses as u64; ALPHAS];
        res.loc_a = [1.0; ALPHAS];
        return res;
    }

    // Dense indices of the ids, and every frame's similarity matrix (row-major, truth × hypotheses).
    let mut truth_index: FastMap<u64, usize> = FastMap::default();
    let mut hypothesis_index: FastMap<u64, usize> = FastMap::default();
    let (mut truth_ids, mut hypothesis_ids) = (Vec::with_capacity(num_truth), Vec::with_capacity(num_hypotheses));
    for f in frames {
        for (id, _) in &f.truth {
            let n = truth_index.len();
            truth_ids.push(*truth_index.entry(*id).or_insert(n));
        }
        for (id, _) in &f.hypotheses {
            let n = hypothesis_index.len();
            hypothesis_ids.push(*hypothesis_index.entry(*id).or_insert(n));
        }
    }
    let mut truth_frames = vec![0u64; truth_index.len()];
    let mut hypothesis_frames = vec![0u64; hypothesis_index.len()];
    let mut sims: Vec<f64> = Vec::with_capacity(frames.iter().map(|f| f.truth.len() * f.hypotheses.len()).sum());
    let mut potential: FastMap<(usize, usize), f64> = FastMap::default();
    let (mut row_sum, mut col_sum) = (Vec::new(), Vec::new());
    let (mut t0, mut h0) = (0, 0);
    for f in frames {
        let (no, nh) = (f.truth.len(), f.hypotheses.len());
        let (tids, hids) = (&truth_ids[t0..t0 + no], &hypothesis_ids[h0..h0 + nh]);
        let s0 = sims.len();
        for (_, t) in &f.truth {
            sims.extend(f.hypotheses.iter().map(|(_, h)| similarity(t, h)));
        }
        let sim = &sims[s0..];
        row_sum.clear();
        row_sum.extend((0..no).map(|i| sim[i * nh..(i + 1) * nh].iter().sum::<f64>()));
        col_sum.clear();
        col_sum.extend((0..nh).map(|j| (0..no).map(|i| sim[i * nh + j]).sum::<f64>()));
        for i in 0..no {
            for j in 0..nh {
                let s = sim[i * nh + j];
                let denominator = col_sum[j] + row_sum[i] - s;
                if s != 0.0 && denominator > f64::EPSILON {
                    *potential.entry((tids[i], hids[j])).or_default() += s / denominator;
                }
            }
        }
        for &i in tids {
            truth_frames[i] += 1;
        }
        for &j in hids {
            hypothesis_frames[j] += 1;
        }
        t0 += no;
        h0 += nh;
    }

    // Per frame, the assignment maximising global alignment × similarity; its pairs count at every α their
    // similarity reaches.
    let alignment = |i: usize, j: usize| {
        potential
            .get(&(i, j))
            .map_or(0.0, |&p| p / (truth_frames[i] as f64 + hypothesis_frames[j] as f64 - p))
    };
    let mut matches: FastMap<(usize, usize), [u64; ALPHAS]> = FastMap::default();
    let mut loc_sum = [0.0; ALPHAS];
    let mut cost = Vec::new();
    let (mut t0, mut h0, mut s0) = (0, 0, 0);
    for f in frames {
        let (no, nh) = (f.truth.len(), f.hypotheses.len());
        let (tids, hids) = (&truth_ids[t0..t0 + no], &hypothesis_ids[h0..h0 + nh]);
        let sim = &sims[s0..s0 + no * nh];
        t0 += no;
        h0 += nh;
        s0 += no * nh;
        if no == 0 || nh == 0 {
            for a in 0..ALPHAS {
                res.fp[a] += nh as u64;
                res.fn_[a] += no as u64;
            }
            continue;
        }
        cost.clear();
        cost.extend((0..no * nh).map(|k| -(alignment(tids[k / nh], hids[k % nh]) * sim[k])));
        let pairs = min_cost_assignment(&cost, no, nh);
        let (mut matched, mut frame_loc) = ([0u64; ALPHAS], [0.0; ALPHAS]);
        for &(i, j) in &pairs {
            let s = sim[i * nh + j];
            // The α a pair's similarity reaches are a prefix of them, as the α increase.
            let reached = (0..ALPHAS).take_while(|&a| s >= alpha(a) - f64::EPSILON).count();
            if reached == 0 {
                continue;
            }
            let counts = matches.entry((tids[i], hids[j])).or_insert([0; ALPHAS]);
            for ((count, m), loc) in counts.iter_mut().zip(&mut matched).zip(&mut frame_loc).take(reached) {
                *count += 1;
                *m += 1;
                *loc += s;
            }
        }
        for (a, (&m, &loc)) in matched.iter().zip(&frame_loc).enumerate() {
            res.tp[a] += m;
            res.fn_[a] += no as u64 - m;
            res.fp[a] += nh as u64 - m;
            loc_sum[a] += loc;
        }
    }

    // Association per α: each matched pair's Jaccard index, weighted by its matches (pairs in id order, so
    // the sums do not depend on a hash map's order).
    let mut pairs: Vec<(&(usize, usize), &[u64; ALPHAS])> = matches.iter().collect();
    pairs.sort_unstable_by_key(|(k, _)| **k);
    for a in 0..ALPHAS {
        let (mut ass_a, mut ass_re, mut ass_pr) = (0.0, 0.0, 0.0);
        for (&(i, j), counts) in &pairs {
            let m = counts[a] as f64;
            if m == 0.0 {
                continue;
            }
            let (gt, tr) = (truth_frames[i] as f64, hypothesis_frames[j] as f64);
            ass_a += m * (m / (gt + tr - m).max(1.0));
            ass_re += m * (m / gt.max(1.0));
            ass_pr += m * (m / tr.max(1.0));
        }
        let tp = (res.tp[a] as f64).max(1.0);
        res.ass_a[a] = ass_a / tp;
        res.ass_re[a] = ass_re / tp;
        res.ass_pr[a] = ass_pr / tp;
        res.loc_a[a] = loc_sum[a].max(1e-10) / (res.tp[a] as f64).max(1e-10);
    }
    res
}

impl HotaCounts {
    /// Several sequences together, as TrackEval's `combine_sequences`: counts add up; AssA, AssRe, AssPr and
    /// LocA are averaged weighted by each part's true positives.
    pub fn overall(parts: &[HotaCounts]) -> HotaCounts {
        let mut sum = HotaCounts::default();
        for a in 0..ALPHAS {
            sum.tp[a] = parts.iter().map(|p| p.tp[a]).sum();
            sum.fn_[a] = parts.iter().map(|p| p.fn_[a]).sum();
            sum.fp[a] = parts.iter().map(|p| p.fp[a]).sum();
            let tp = sum.tp[a] as f64;
            let weighted =
                |f: fn(&HotaCounts) -> &[f64; ALPHAS]| parts.iter().map(|p| f(p)[a] * p.tp[a] as f64).sum::<f64>();
            sum.ass_a[a] = weighted(|p| &p.ass_a) / tp.max(1e-10);
            sum.ass_re[a] = weighted(|p| &p.ass_re) / tp.max(1e-10);
            sum.ass_pr[a] = weighted(|p| &p.ass_pr) / tp.max(1e-10);
            sum.loc_a[a] = weighted(|p| &p.loc_a).max(1e-10) / tp.max(1e-10);
        }
        sum
    }

    /// DetRe, DetPr, DetA and HOTA at α index `a` (TrackEval's `_compute_final_fields`).
    fn detection(&self, a: usize) -> (f64, f64, f64, f64) {
        let (tp, fn_, fp) = (self.tp[a], self.fn_[a], self.fp[a]);
        let ratio = |n: u64, d: u64| n as f64 / d.max(1) as f64;
        let det_a = ratio(tp, tp + fn_ + fp);
        (
            ratio(tp, tp + fn_),
            ratio(tp, tp + fp),
            det_a,
            (det_a * self.ass_a[a]).sqrt(),
        )
    }

    /// The figures averaged over the α.
    pub fn metrics(&self) -> Hota {
        let per_alpha = |f: &dyn Fn(usize) -> f64| numpy_mean(&std::array::from_fn::<f64, ALPHAS, _>(f));
        Hota {
            hota: per_alpha(&|a| self.detection(a).3),
            det_a: per_alpha(&|a| self.detection(a).2),
            ass_a: per_alpha(&|a| self.ass_a[a]),
            loc_a: per_alpha(&|a| self.loc_a[a]),
            det_re: per_alpha(&|a| self.detection(a).0),
            det_pr: per_alpha(&|a| self.detection(a).1),
            ass_re: per_alpha(&|a| self.ass_re[a]),
            ass_pr: per_alpha(&|a| self.ass_pr[a]),
        }
    }
}

/// The mean as numpy's `mean` adds up a short array: eight lanes over the whole blocks of eight, the lanes
/// combined pairwise, then the rest one by one.
fn numpy_mean(x: &[f64]) -> f64 {
    let n = x.len();
    if n < 8 {
        return x.iter().sum::<f64>() / n as f64;
    }
    let whole = n - n % 8;
    let mut r = [0.0; 8];
    r.copy_from_slice(&x[..8]);
    for block in x[8..whole].chunks_exact(8) {
        for (lane, v) in r.iter_mut().zip(block) {
            *lane += v;
        }
    }
    let mut sum = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
    for v in &x[whole..] {
        sum += v;
    }
    sum / n as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(frame: u64, truth: &[(u64, f64)], hypotheses: &[(u64, f64)]) -> Frame<f64> {
        Frame {
            frame,
            truth: truth.to_vec(),
            hypotheses: hypotheses.to_vec(),
        }
    }

    /// Similarity of two "positions" on a line: 1 at the same place, falling to 0 at distance 1.
    fn near(a: &f64, b: &f64) -> f64 {
        (1.0 - (a - b).abs()).max(0.0)
    }

    #[test]
    fn perfect_tracking_scores_one_everywhere() {
        let frames: Vec<_> = (1..=5)
            .map(|t| frame(t, &[(1, 0.0), (2, 5.0)], &[(7, 0.0), (8, 5.0)]))
            .collect();
        let m = hota(&frames, near).metrics();
        for v in [
            m.hota, m.det_a, m.ass_a, m.loc_a, m.det_re, m.det_pr, m.ass_re, m.ass_pr,
        ] {
            assert_eq!(v, 1.0, "{m:?}");
        }
    }

    #[test]
    fn an_identity_switch_halves_association() {
        // One object over four frames; the hypothesis changes id half-way. Detection is perfect, each true
        // positive's pair matches 2 of the 4 frames of the union: AssA = 1/2, HOTA = sqrt(1/2).
        let frames: Vec<_> = (1..=4)
            .map(|t| frame(t, &[(1, 0.0)], &[(if t <= 2 { 7 } else { 8 }, 0.0)]))
            .collect();
        let c = hota(&frames, near);
        let m = c.metrics();
        assert_eq!(m.det_a, 1.0);
        assert_eq!(m.ass_a, 0.5);
        assert_eq!(m.ass_pr, 1.0);
        assert_eq!(m.ass_re, 0.5);
        assert!((m.hota - 0.5f64.sqrt()).abs() < 1e-15);
        // Combined with itself, nothing changes.
        assert_eq!(HotaCounts::overall(&[c, c]).metrics(), m);
    }

    #[test]
    fn localisation_thresholds_split_detection() {
        // Similarity 0.5: a true positive for α ≤ 0.5 (10 of 19), a miss and a false positive above.
        let frames = vec![frame(1, &[(1, 0.0)], &[(2, 0.5)])];
        let c = hota(&frames, near);
        assert_eq!(c.tp[9], 1);
        assert_eq!(c.tp[10], 0);
        let m = c.metrics();
        let expected_det_a = (10.0 * 1.0 + 9.0 * 0.0) / 19.0;
        assert!((m.det_a - expected_det_a).abs() < 1e-15, "{m:?}");
        assert!((m.det_re - expected_det_a).abs() < 1e-15);
    }

    #[test]
    fn empty_sides_give_misses_or_false_positives() {
        let only_truth = hota(&[frame(1, &[(1, 0.0), (2, 1.0)], &[])], near);
        assert_eq!(only_truth.fn_, [2; ALPHAS]);
        assert_eq!(only_truth.loc_a, [1.0; ALPHAS]);
        assert_eq!(only_truth.metrics().hota, 0.0);
        let only_hypotheses = hota(&[frame(1, &[], &[(1, 0.0)])], near);
        assert_eq!(only_hypotheses.fp, [1; ALPHAS]);
    }

    #[test]
    fn numpy_mean_adds_in_numpy_order() {
        let x: Vec<f64> = (0..19).map(|k| 0.1 * k as f64 + 1e-3).collect();
        let mut r = [0.0; 8];
        for k in 0..8 {
            r[k] = x[k] + x[k + 8];
        }
        let expected =
            (((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7])) + x[16] + x[17] + x[18]) / 19.0;
        assert_eq!(numpy_mean(&x), expected);
        assert_eq!(numpy_mean(&[1.0, 2.0]), 1.5);
    }
}
