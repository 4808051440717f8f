//! The information terms of the controller, all in nats and all computed before observing: a tracked
//! target's expected mutual information under a joint setting (exact expectation over which cameras
//! detect, or the paper's eqs. (8)–(9) as written), and a cell's expected information about whether an
//! undetected target is there (eq. (10)), with the existence probability's prediction and update.

use crate::kalman::KalmanError;
use nalgebra::Matrix4;

/// One camera's possible observation of a target: the probability `q` that it happens (the visibility
/// w_c(a)) and what it would add to the information matrix, Hᵀ R⁻¹ H.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sensor {
    pub q: f64,
    pub information: Matrix4<f64>,
}

/// A target's expected information under independent observations, in nats:
/// E_D[½·ln(|P⁻|/|P⁺_D|)] = Σ_{D ⊆ C} Π_{c∈D} q_c Π_{c∉D} (1 − q_c) · ½·ln|I + Lᵀ (Σ_{c∈D} J_c) L|,
/// where D is the set of cameras that detect, J_c = H_cᵀ R_c⁻¹ H_c, and P⁻ = L Lᵀ. The cameras of D are
/// combined in one information-form update (their J's add), so two cameras seeing the same target are
/// not counted twice: I(D) ≤ Σ_{c∈D} I({c}).
///
/// Exact enumeration (2^m terms) for the m ≤ `exact_max_cameras` most likely cameras; documented
/// approximation beyond: the remaining, least likely cameras are folded into every term at their expected
/// information matrix Σ q_c J_c (by concavity of ln det this overestimates their share slightly).
pub fn expected_target_information(
    prior_p: &Matrix4<f64>,
    sensors: &[Sensor],
    exact_max_cameras: usize,
) -> Result<f64, KalmanError> {
    Ok(expected_target_information_factored(
        &prior_factor(prior_p)?,
        sensors,
        exact_max_cameras,
    ))
}

/// The lower Cholesky factor L of a prior covariance, P⁻ = L Lᵀ (what [`expected_target_information_factored`]
/// takes, so that a search factors each target's covariance once per decision).
pub fn prior_factor(prior_p: &Matrix4<f64>) -> Result<Matrix4<f64>, KalmanError> {
    nalgebra::Cholesky::new(*prior_p)
        .map(|c| c.l())
        .ok_or(KalmanError::NotPositiveDefinite {
            what: "state covariance",
        })
}

/// ½·ln|I + J| = ½·ln(|P⁻|/|P⁺|) for information J in the prior's whitened coordinates (the prior P⁻ is
/// the identity; the determinant in closed form: the matrix is symmetric with eigenvalues ≥ 1, so its
/// determinant is ≥ 1 and well conditioned).
pub fn whitened_information(j: &Matrix4<f64>) -> f64 {
    let det = spd_determinant(&(Matrix4::identity() + j));
    if det > 1.0 {
        0.5 * det.ln()
    } else {
        0.0
    }
}

/// The determinant of a symmetric positive definite 4 × 4 matrix as the product of its LDLᵀ pivots
/// (no square roots, no pivoting: the pivots of such a matrix are positive); 0 when a pivot is not.
// Rows i and j of the same array are read and written: index loops say it best.
#[allow(clippy::needless_range_loop)]
fn spd_determinant(m: &Matrix4<f64>) -> f64 {
    // The pivots read the lower triangle only.
    let mut a = [[0.0f64; 4]; 4];
    for (r, row) in a.iter_mut().enumerate() {
        for (c, v) in row.iter_mut().enumerate().take(r + 1) {
            *v = 0.5 * (m[(r, c)] + m[(c, r)]);
        }
    }
    let mut det = 1.0;
    for k in 0..4 {
        let pivot = a[k][k];
        if pivot <= 0.0 {
            return 0.0;
        }
        det *= pivot;
        for i in k + 1..4 {
            let f = a[i][k] / pivot;
            for j in k + 1..=i {
                a[i][j] -= f * a[j][k];
            }
        }
    }
    det
}

/// [`expected_target_information`] from the prior's Cholesky factor L ([`prior_factor`]).
pub fn expected_target_information_factored(l: &Matrix4<f64>, sensors: &[Sensor], exact_max_cameras: usize) -> f64 {
    let whitened: smallvec::SmallVec<[Sensor; 12]> = sensors
        .iter()
        .map(|s| Sensor {
            q: s.q,
            information: whiten(l, &s.information),
        })
        .collect();
    expected_target_information_whitened(&whitened, exact_max_cameras)
}

/// Lᵀ J L: a sensor's information in the prior's whitened coordinates, where the prior is the identity.
pub fn whiten(l: &Matrix4<f64>, j: &Matrix4<f64>) -> Matrix4<f64> {
    let k = l.transpose() * j * l;
    (k + k.transpose()) * 0.5
}

/// [`expected_target_information`] of sensors whose information is whitened ([`whiten`]): the prior is
/// the identity, so each term is ½·ln|I + Σ K|.
pub fn expected_target_information_whitened(sensors: &[Sensor], exact_max_cameras: usize) -> f64 {
    expected_target_information_bounded(sensors, exact_max_cameras, 0.0).value
}

/// A target's expected information computed with part of its subsets bounded rather than enumerated
/// ([`expected_target_information_bounded`]): `value` is at least the enumerated expectation and at most
/// `gap` above it (`gap` = 0 where every subset was enumerated).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Bounded {
    pub value: f64,
    pub gap: f64,
}

/// A target's looks as its expectation takes them: the live ones (q > 0) most likely first (the sort is
/// stable, so ties keep the cameras' order), the first `exact_max_cameras` enumerated and the rest folded
/// in at their expected information; of the enumerated, the certain ones (q = 1) are in every term with
/// weight 1, so they are folded in exactly too. Returns the folded information, the enumerated looks and
/// the index of the first uncertain one among them.
fn enumerated_looks(
    sensors: &[Sensor],
    exact_max_cameras: usize,
) -> (Matrix4<f64>, smallvec::SmallVec<[&Sensor; 12]>, usize) {
    let mut live: smallvec::SmallVec<[&Sensor; 12]> = sensors.iter().filter(|s| s.q > 0.0).collect();
    live.sort_by(|a, b| b.q.total_cmp(&a.q));
    let exact = live.len().min(exact_max_cameras);
    let certain = live[..exact].iter().take_while(|s| s.q >= 1.0).count();
    let base: Matrix4<f64> = live[exact..]
        .iter()
        .map(|s| s.information * s.q.min(1.0))
        .chain(live[..certain].iter().map(|s| s.information))
        .sum();
    live.truncate(exact);
    (base, live, certain)
}

/// [`expected_target_information_whitened`], with subtrees of the subsets bounded instead of enumerated
/// when `tolerance_nats` > 0. The subsets are enumerated depth first, one camera's detection decided per
/// level, the miss before the detection; a node of weight w (the probability of the detections decided
/// so far) with information J so far and the cameras R still undecided holds the terms
/// w·E_R[½·ln|I + J + Σ_{r∈D_R} K_r|]. That expectation has a bracket ([`bracket`]: Jensen above, the
/// looks in order below); where w times its width fits in what is left of `tolerance_nats` (the widths
/// taken so far, weighted, subtracted), the node's terms are taken at its upper end and w times the width
/// is added to `gap`. The weight is what makes this pay: with looks that almost surely see (visibilities
/// 1 − 10⁻⁵), every subtree below a miss weighs 10⁻⁵ and is one bracket, so a term costs about n²/2
/// determinants for n looks where the enumeration costs 2ⁿ. A bracket is tried at the root and where w
/// times the width of the last bracket tried above it fits ([`Bounding`]), so that looks near ½, whose
/// brackets are wide, cost no brackets below the root. The value is never below the enumerated one and
/// at most `gap` ≤ `tolerance_nats` above it, and is exactly it, bit for bit, when nothing is bounded
/// (always with a tolerance of 0). Each bounded node is taken at its own Jensen end, so by concavity the
/// value is at most Jensen's bound of the whole, g(B + Σ q K).
pub fn expected_target_information_bounded(
    sensors: &[Sensor],
    exact_max_cameras: usize,
    tolerance_nats: f64,
) -> Bounded {
    let (base, live, first_uncertain) = enumerated_looks(sensors, exact_max_cameras);
    let uncertain = &live[first_uncertain..];
    // Each subset D (bit i of its mask: whether the i-th uncertain camera detects) has the weight
    // Π q_i or (1 − q_i) and the information base + Σ_{i∈D} K_i, both built in the order of i; the
    // subsets' terms are summed in the order of their masks.
    let mut terms: smallvec::SmallVec<[Option<f64>; 16]> = smallvec::smallvec![None; 1 << uncertain.len()];
    let mut bounding = Bounding {
        tolerance_nats,
        gap: 0.0,
    };
    subset_terms(uncertain, 0, 0, 1.0, base, f64::INFINITY, &mut terms, &mut bounding);
    let mut total = 0.0;
    for term in terms.into_iter().flatten() {
        total += term;
    }
    Bounded {
        value: total,
        gap: bounding.gap,
    }
}

/// What [`subset_terms`] needs to bound a subtree: the tolerance and the widths of the brackets taken so
/// far (each weighted by its subtree's probability), which the tolerance bounds.
struct Bounding {
    tolerance_nats: f64,
    gap: f64,
}

impl Bounding {
    /// Whether a subtree of weight `weight` whose bracket is `width` wide may be taken at its upper end.
    fn fits(&self, weight: f64, width: f64) -> bool {
        self.gap + weight * width <= self.tolerance_nats
    }
}

/// The bracket of E_D[½·ln|I + J + Σ_{r∈D} K_r|] over independent detections of `rest`, with g = ½·ln|I + ·|:
/// above, Jensen on the concave g, g(J + Σ q_r K_r); below, the looks in order, each adding at least its
/// gain with every look before it detecting (g has diminishing returns):
/// g(J) + Σ_r q_r·[g(J + K_1 + … + K_r) − g(J + K_1 + … + K_{r−1})].
fn bracket(j: &Matrix4<f64>, rest: &[&Sensor]) -> (f64, f64) {
    let mean: Matrix4<f64> = j + rest.iter().map(|s| s.information * s.q).sum::<Matrix4<f64>>();
    let upper = whitened_information(&mean);
    let mut sum = *j;
    let mut before = whitened_information(&sum);
    let mut lower = before;
    for s in rest {
        sum += s.information;
        let now = whitened_information(&sum);
        lower += s.q * (now - before);
        before = now;
    }
    (lower, upper)
}

/// Both sides of a target's expected information without enumerating its subsets, nats: `(lower, upper)`
/// around [`expected_target_information_whitened`] of the same whitened sensors (the same folding of the
/// least likely looks beyond `exact_max_cameras`, the same certain looks), with the enumerated looks
/// bracketed by [`mean_field_bracket`]. The objective is E_D[g(B + Σ_{i∈D} K_i)] over the detections D
/// of the enumerated uncertain looks, B the certain and folded looks' information, so a bracket of that
/// expectation given B is a bracket of the term. Costs 2n + 1 determinants for n enumerated looks, where
/// the enumeration costs 2^n; a bounded term of [`expected_target_information_bounded`] lies in it too (a
/// subtree taken at its Jensen end is below the whole's Jensen end).
///
/// `depth` conditions on the first detections: 0 is the mean-field bracket of every enumerated look,
/// d > 0 splits on which look detects first ([`conditioned_bracket`]).
pub fn expected_target_information_bracket(sensors: &[Sensor], exact_max_cameras: usize, depth: usize) -> (f64, f64) {
    let (base, live, first_uncertain) = enumerated_looks(sensors, exact_max_cameras);
    conditioned_bracket(&base, &live[first_uncertain..], depth)
}

/// The bracket of E_D[g(J + Σ_{r∈D} K_r)] split on the first `depth` detections: with the looks in
/// order (most likely first), E = P(none)·g(J) + Σ_i P(looks before i miss, i detects)·E_i, where E_i is
/// the expectation over the looks after i given J + K_i, bracketed the same way one level down and at
/// the last level by [`mean_field_bracket`]. Both sides are weighted sums of brackets of the parts, so
/// they bracket the whole. Splitting pays where the information is large beside the prior: then the
/// jump from no detection to one is most of the expectation and of Jensen's slack, and the looks after
/// a detection add little and nearly linearly. Costs about n²/2 determinants at depth 1.
pub fn conditioned_bracket(j: &Matrix4<f64>, looks: &[&Sensor], depth: usize) -> (f64, f64) {
    if depth == 0 || looks.len() <= 1 {
        return mean_field_bracket(j, looks);
    }
    let (mut lower, mut upper, mut miss) = (0.0, 0.0, 1.0);
    for (i, s) in looks.iter().enumerate() {
        let first = miss * s.q.min(1.0);
        if first > 0.0 {
            let (l, u) = conditioned_bracket(&(j + s.information), &looks[i + 1..], depth - 1);
            lower += first * l;
            upper += first * u;
        }
        miss *= 1.0 - s.q.min(1.0);
    }
    if miss > 0.0 {
        let none = miss * whitened_information(j);
        lower += none;
        upper += none;
    }
    (lower, upper)
}

/// The bracket of E_D[g(J + Σ_{r∈D} K_r)] over independent detections (look r detects with chance q_r),
/// g(A) = ½·ln|I + A|, in 2n + 1 determinants:
///
/// - above, Jensen on the concave g: g(J + Σ q_r K_r);
/// - below, the mean field: with M_r = J + Σ_{i<r} q_i K_i,
///   g(J) + Σ_r q_r·[g(M_r + K_r) − g(M_r)].
///
/// The lower side: the expectation telescopes over the looks in order,
/// E[g(J + S_n)] = g(J) + Σ_r q_r·E[h_r(J + S_{r−1})] with S_r = Σ_{i≤r, i∈D} K_i and
/// h_r(A) = g(A + K_r) − g(A) (look r detects independently of the looks before it). h_r is convex:
/// h_r(A) = ½·∫₀¹ tr((I + A + t·K_r)⁻¹ K_r) dt, the inverse is operator convex on positive definite
/// matrices and X ↦ tr(X K_r) is linear and monotone for K_r ⪰ 0. So E[h_r(J + S_{r−1})] ≥
/// h_r(J + E S_{r−1}) = h_r(M_r) by Jensen. Each look's slack is the curvature of g along q_r K_r, of
/// order q_r·(1 − q_r): the bracket is tight for looks that almost surely see or almost surely miss, and
/// the looks are taken most certain first (by q·(1 − q)), so that the uncertain ones, last, spread their
/// variance into no later look's increment.
pub fn mean_field_bracket(j: &Matrix4<f64>, looks: &[&Sensor]) -> (f64, f64) {
    let mut order: smallvec::SmallVec<[&Sensor; 12]> = looks.iter().copied().collect();
    order.sort_by(|a, b| (a.q * (1.0 - a.q)).total_cmp(&(b.q * (1.0 - b.q))));
    let mut mean = *j;
    let mut at_mean = whitened_information(&mean);
    let mut lower = at_mean;
    for s in order {
        let q = s.q.min(1.0);
        lower += q * (whitened_information(&(mean + s.information)) - at_mean);
        mean += s.information * q;
        at_mean = whitened_information(&mean);
    }
    (lower, at_mean)
}

/// Both sides of a target's expected information with one more look x, given the term without it
/// (`current`) and the mean information of its looks M = Σ min(q_r, 1)·K_r (the live ones), in two
/// determinants where [`mean_field_bracket`] costs 2n + 1 for n looks; g = ½·ln|I + ·|,
/// h(A) = g(A + K_x) − g(A).
///
/// - Below: current + q_x·h(M). Over the looks' detections D, E_D[g(J_D + K_x)] = current + E_D[h(J_D)],
///   and h is convex (see [`mean_field_bracket`]), so E_D[h(J_D)] ≥ h(E J_D) = h(M). Where x is
///   enumerated beside the looks the term with it is current + q_x·E_D[h(J_D)]; where a look is folded at
///   its mean instead (x, or the look x pushes out of the `exact_max_cameras` enumerated), the term is
///   above the expectation with that look's detection random (Jensen on the concave g), and x folded adds
///   g(J_D + q_x·K_x) − g(J_D) ≥ q_x·h(J_D) (g is concave along K_x). So the bound holds either way.
/// - Above, Jensen on g: g(M + q_x·K_x) in general; where every look and x are enumerated (`enumerated`:
///   the term is q_x·with + (1 − q_x)·current, with = E_D[g(J_D + K_x)] ≤ g(M + K_x)),
///   q_x·g(M + K_x) + (1 − q_x)·current, which is lower.
///
/// The width is about q_x times the term's own Jensen slack, g(M) − current: small where the looks almost
/// surely see, as most of a zoomed-out view's do.
pub fn added_look_bracket(mean: &Matrix4<f64>, current: f64, x: &Sensor, enumerated: bool) -> (f64, f64) {
    let q = x.q.min(1.0);
    let at_mean = whitened_information(mean);
    let certain = whitened_information(&(mean + x.information));
    let lower = current + q * (certain - at_mean);
    let upper = if q >= 1.0 {
        certain
    } else if enumerated {
        q * certain + (1.0 - q) * current
    } else {
        whitened_information(&(mean + x.information * q))
    };
    (lower, upper)
}

/// The terms w_D·½·ln|I + J_D| of the subsets that extend `mask` (the choices for cameras before `i`, of
/// weight `weight` and information `j` so far) into `terms[mask]`, depth first, so that the partial
/// weights and sums are shared; None where the weight is 0. A subtree that `bounding` allows is one term
/// at the upper end of its bracket ([`expected_target_information_bounded`]); `width` is the width of
/// the last bracket tried above this node (infinite when none was), what a bracket here is expected to
/// be: one is tried only where the weight times that fits, or at the root.
#[allow(clippy::too_many_arguments)]
fn subset_terms(
    uncertain: &[&Sensor],
    i: usize,
    mask: usize,
    weight: f64,
    j: Matrix4<f64>,
    mut width: f64,
    terms: &mut [Option<f64>],
    bounding: &mut Bounding,
) {
    let Some(s) = uncertain.get(i) else {
        if weight > 0.0 {
            terms[mask] = Some(weight * whitened_information(&j));
        }
        return;
    };
    if weight == 0.0 {
        // Every subset below has weight 0 (the weights are finite products).
        return;
    }
    // Below three looks a bracket costs about what enumerating the subsets does.
    if bounding.tolerance_nats > 0.0 && uncertain.len() - i >= 3 && (i == 0 || bounding.fits(weight, width)) {
        let (lower, upper) = bracket(&j, &uncertain[i..]);
        width = upper - lower;
        // A width of 0 or below is rounding: enumerated, and no bracket tried below, so that a gap of 0
        // means nothing was bounded.
        if width > 0.0 && bounding.fits(weight, width) {
            terms[mask] = Some(weight * upper);
            bounding.gap += weight * width;
            return;
        }
        if width <= 0.0 {
            width = f64::INFINITY;
        }
    }
    subset_terms(uncertain, i + 1, mask, weight * (1.0 - s.q), j, width, terms, bounding);
    subset_terms(
        uncertain,
        i + 1,
        mask | (1 << i),
        weight * s.q,
        j + s.information,
        width,
        terms,
        bounding,
    );
}

/// The paper's eqs. (8)–(9) as written, for comparison: every camera from the same prior, each
/// contributing −(n/2)·ln|I − w_c K_c H_c| with K_c = P⁻ H_cᵀ (H_c P⁻ H_cᵀ + R_c)⁻¹ and n the state's
/// dimension, summed over cameras. Against the exact expectation this (a) scales by n where ½ is right,
/// (b) replaces the expectation over detection by the "probable observation" w·K, and (c) counts
/// overlapping cameras twice.
///
/// K H is computed from the information matrix J = Hᵀ R⁻¹ H alone: P⁺ = (I − K H) P⁻ = (I + P⁻ J)⁻¹ P⁻,
/// so K H = I − (I + P⁻ J)⁻¹ (the matrix inversion lemma), which holds for any measurement dimension.
pub fn paper_target_information(prior_p: &Matrix4<f64>, sensors: &[Sensor]) -> f64 {
    let n = 4.0;
    sensors
        .iter()
        .filter(|s| s.q > 0.0)
        .map(|s| {
            let Some(inv) = (Matrix4::identity() + prior_p * s.information).try_inverse() else {
                return 0.0;
            };
            let kh = Matrix4::identity() - inv;
            let det = (Matrix4::identity() - kh * s.q.min(1.0)).determinant();
            if det > 0.0 {
                -(n / 2.0) * det.ln()
            } else {
                0.0
            }
        })
        .sum()
}

/// The binary entropy h(p) = −p ln p − (1 − p) ln(1 − p), nats (0 at 0 and 1).
pub fn binary_entropy(p: f64) -> f64 {
    let term = |x: f64| if x > 0.0 { -x * x.ln() } else { 0.0 };
    term(p) + term(1.0 - p)
}

/// The probability that at least one camera detects, 1 − Π_c (1 − p_d,c) (independent detectors).
pub fn combined_detection(p_detect: impl IntoIterator<Item = f64>) -> f64 {
    1.0 - p_detect.into_iter().map(|p| 1.0 - p).product::<f64>()
}

/// Eq. (10): the expected information of one cell, I = H(e) − E_d[H(e | d)], between its existence e
/// (probability `p_exist`) and a detection d with probability `p_detect` when a target is there and none
/// when not. Computed as the equal H(d) − H(d | e) = h(p·p_d) − p·h(p_d), which has no division and no
/// 0/0 at p_d = 1.
pub fn cell_information(p_exist: f64, p_detect: f64) -> f64 {
    cell_information_with_false_alarms(p_exist, p_detect, 0.0)
}

/// Eq. (10) with false alarms: a detection happens with probability `p_detect` when a target is there
/// and `p_false` when not, so I = H(d) − H(d | e) = h(p·p_d + (1 − p)·p_f) − p·h(p_d) − (1 − p)·h(p_f).
pub fn cell_information_with_false_alarms(p_exist: f64, p_detect: f64, p_false: f64) -> f64 {
    let d = p_exist * p_detect + (1.0 - p_exist) * p_false;
    (binary_entropy(d) - p_exist * binary_entropy(p_detect) - (1.0 - p_exist) * binary_entropy(p_false)).max(0.0)
}

/// The existence probability after a look that detected something with the given detection and
/// false-alarm probabilities (Bayes): p ← p·p_d / (p·p_d + (1 − p)·p_f).
pub fn existence_after_detection(p_exist: f64, p_detect: f64, p_false: f64) -> f64 {
    let numerator = p_exist * p_detect;
    let denominator = numerator + (1.0 - p_exist) * p_false;
    if denominator <= 0.0 {
        p_exist
    } else {
        numerator / denominator
    }
}

/// The existence probability after `dt_s` unobserved: new targets arrive as a Poisson process of rate λ
/// (`rate_per_s`, the cell's rate), so p ← 1 − (1 − p)·exp(−λ·Δt).
pub fn existence_predict(p_exist: f64, rate_per_s: f64, dt_s: f64) -> f64 {
    1.0 - (1.0 - p_exist) * (-rate_per_s * dt_s).exp()
}

/// The existence probability after a look that detected nothing new, through the detector model (Bayes):
/// p ← p·(1 − p_d) / (1 − p·p_d).
pub fn existence_after_miss(p_exist: f64, p_detect: f64) -> f64 {
    existence_after_miss_with_false_alarms(p_exist, p_detect, 0.0)
}

/// The same with false alarms: p ← p·(1 − p_d) / (p·(1 − p_d) + (1 − p)·(1 − p_f)).
pub fn existence_after_miss_with_false_alarms(p_exist: f64, p_detect: f64, p_false: f64) -> f64 {
    let numerator = p_exist * (1.0 - p_detect);
    let denominator = numerator + (1.0 - p_exist) * (1.0 - p_false);
    if denominator <= 0.0 {
        0.0
    } else {
        numerator / denominator
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kalman::log_det_ratio;
    use crate::replay::camera::FootMeasurement;
    use nalgebra::{Matrix2, Matrix2x4};

    fn sensor(q: f64, scale: f64) -> Sensor {
        let h = Matrix2x4::new(scale, 0.0, 0.0, 0.0, 0.0, scale * 0.5, 0.0, 0.0);
        Sensor {
            q,
            information: h.transpose() * h,
        }
    }

    #[test]
    fn one_certain_camera_gives_the_gaussian_mutual_information() {
        let p = Matrix4::from_diagonal(&nalgebra::Vector4::new(2.0, 1.0, 0.5, 0.5));
        let s = sensor(1.0, 3.0);
        let posterior = (p.try_inverse().unwrap() + s.information).try_inverse().unwrap();
        let exact = expected_target_information(&p, &[s], 10).unwrap();
        assert!((exact - log_det_ratio(&p, &posterior).unwrap()).abs() < 1e-12);
        // Half a chance of seeing: half the information.
        let half = expected_target_information(&p, &[sensor(0.5, 3.0)], 10).unwrap();
        assert!((half - exact / 2.0).abs() < 1e-12);
    }

    #[test]
    fn overlapping_cameras_are_not_counted_twice() {
        let p = Matrix4::identity() * 4.0;
        let one = expected_target_information(&p, &[sensor(1.0, 2.0)], 10).unwrap();
        let two = expected_target_information(&p, &[sensor(1.0, 2.0), sensor(1.0, 2.0)], 10).unwrap();
        assert!(two > one && two < 2.0 * one, "{one} {two}");
    }

    #[test]
    fn the_paper_formula_is_n_over_2_times_the_exact_one_for_a_certain_camera() {
        let p = Matrix4::identity() * 4.0;
        let m = FootMeasurement {
            z_hat: [0.0, 0.0],
            h: Matrix2x4::new(2.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0),
            r: Matrix2::identity(),
        };
        let exact = expected_target_information(
            &p,
            &[Sensor {
                q: 1.0,
                information: m.information_matrix(),
            }],
            10,
        )
        .unwrap();
        let paper = paper_target_information(
            &p,
            &[Sensor {
                q: 1.0,
                information: m.information_matrix(),
            }],
        );
        assert!((paper - 4.0 * exact).abs() < 1e-12, "{paper} {exact}");
    }

    #[test]
    fn eq_10_is_the_entropy_drop_of_the_existence() {
        let (p, pd) = (0.3, 0.8);
        let d = p * pd;
        let posterior_miss = existence_after_miss(p, pd);
        let direct = binary_entropy(p) - (1.0 - d) * binary_entropy(posterior_miss);
        assert!((cell_information(p, pd) - direct).abs() < 1e-15);
        assert_eq!(cell_information(p, 0.0), 0.0);
        assert!((cell_information(p, 1.0) - binary_entropy(p)).abs() < 1e-15);
        assert!((combined_detection([0.5, 0.5]) - 0.75).abs() < 1e-15);
        assert!((existence_predict(0.0, 1.0, 1.0) - (1.0 - (-1.0f64).exp())).abs() < 1e-15);
    }

    /// Guards the bounded expectation: never below the enumerated one, at most its gap above, the same
    /// bits with a tolerance of 0 or where nothing is bounded, and bounding only with many live looks.
    #[test]
    fn bounded_subsets_bracket_the_enumerated_expectation() {
        let mut bounded_some = 0;
        for case in 0..40u32 {
            let n = 3 + (case % 9) as usize;
            let sensors: Vec<Sensor> = (0..n)
                .map(|i| {
                    let x = (case * 31 + i as u32 * 17) % 97;
                    // Visibilities near 0, near 1 and between.
                    let q = match x % 4 {
                        0 => 1.0 - 1e-7 * (1.0 + x as f64),
                        1 => 1e-6 * (1.0 + x as f64),
                        _ => 0.1 + 0.8 * (x as f64 / 97.0),
                    };
                    sensor(q, 0.5 + (x % 7) as f64)
                })
                .collect();
            let exact = expected_target_information_whitened(&sensors, 10);
            let zero = expected_target_information_bounded(&sensors, 10, 0.0);
            assert_eq!(zero.value.to_bits(), exact.to_bits(), "case {case}");
            assert_eq!(zero.gap, 0.0);
            for tolerance in [1e-9, 1e-6, 1e-3, 1e-1, 1.0] {
                let b = expected_target_information_bounded(&sensors, 10, tolerance);
                let rounding = 1e-12 * (1.0 + exact.abs());
                assert!(b.value >= exact - rounding, "case {case}: {} below {exact}", b.value);
                assert!(
                    b.value <= exact + b.gap + rounding,
                    "case {case}: {} above {exact} + {}",
                    b.value,
                    b.gap
                );
                assert!(
                    b.gap <= tolerance,
                    "case {case}: gap {} above the tolerance {tolerance}",
                    b.gap
                );
                if b.gap == 0.0 {
                    assert_eq!(b.value.to_bits(), exact.to_bits(), "case {case}");
                } else {
                    bounded_some += 1;
                }
            }
        }
        assert!(bounded_some >= 20, "only {bounded_some} expectations bounded");
    }

    /// Guards what the interval search assumes of a bounded term: it lies in every bracket of the
    /// enumerated one (any depth) once the upper end is raised by the tolerance — and not always without
    /// that: a subtree bounded above the depth of a split is at its Jensen end, above the split's.
    #[test]
    fn bounded_terms_lie_in_the_brackets_raised_by_the_tolerance() {
        let mut above_a_split = 0;
        for case in 0..60u32 {
            let n = 4 + (case % 8) as usize;
            let sensors: Vec<Sensor> = (0..n)
                .map(|i| {
                    let x = (case * 41 + i as u32 * 13) % 89;
                    let q = match x % 3 {
                        0 | 1 => 1.0 - 1e-5 * (1.0 + (x % 7) as f64),
                        _ => 0.2 + 0.6 * (x as f64 / 89.0),
                    };
                    sensor(q, 0.2 + (x % 5) as f64 * 0.3)
                })
                .collect();
            for tolerance in [1e-6, 1e-4] {
                let b = expected_target_information_bounded(&sensors, 10, tolerance);
                assert!(b.gap <= tolerance, "case {case}");
                for depth in 0..3 {
                    let (lower, upper) = expected_target_information_bracket(&sensors, 10, depth);
                    let rounding = 1e-12 * (1.0 + upper.abs());
                    assert!(b.value >= lower - rounding, "case {case}, depth {depth}");
                    assert!(b.value <= upper + tolerance + rounding, "case {case}, depth {depth}");
                    above_a_split += usize::from(depth > 0 && b.value > upper + rounding);
                }
            }
        }
        assert!(
            above_a_split > 0,
            "no bounded term above a split bracket: the raise would not be needed"
        );
    }

    /// Look i of test case `case`: visibilities 1, near 1, near 0 and between, information of scales 0.3 to
    /// 10.3.
    fn drawn_sensor(case: u32, i: u32) -> Sensor {
        let x = (case * 37 + i * 23) % 101;
        let q = match x % 5 {
            0 => 1.0,
            1 => 1.0 - 1e-6 * (1.0 + x as f64),
            2 => 1e-4 * (1.0 + x as f64),
            _ => 0.05 + 0.9 * (x as f64 / 101.0),
        };
        sensor(q, 0.3 + (x % 11) as f64)
    }

    /// Guards the mean-field bracket: the enumerated expectation (every subset, or folded beyond the
    /// enumerated looks) lies between its two sides, over visibilities near 0, ½ and 1.
    #[test]
    fn the_mean_field_bracket_holds_the_expectation() {
        let mut tight = 0;
        for case in 0..60u32 {
            let n = 1 + (case % 14) as usize;
            let sensors: Vec<Sensor> = (0..n as u32).map(|i| drawn_sensor(case, i)).collect();
            for max in [4, 10] {
                let exact = expected_target_information_whitened(&sensors, max);
                let mut upper_before = f64::INFINITY;
                for depth in 0..3 {
                    let (lower, upper) = expected_target_information_bracket(&sensors, max, depth);
                    let rounding = 1e-12 * (1.0 + exact.abs());
                    assert!(
                        lower <= exact + rounding,
                        "case {case}, depth {depth}: lower {lower} above {exact}"
                    );
                    assert!(
                        upper >= exact - rounding,
                        "case {case}, depth {depth}: upper {upper} below {exact}"
                    );
                    tight += usize::from(upper - lower < 1e-3 * (1.0 + exact));
                    // Splitting lowers Jensen's side: the parts' means average to the whole's.
                    assert!(upper <= upper_before + rounding, "case {case}, depth {depth}");
                    upper_before = upper;
                }
            }
        }
        assert!(tight >= 10, "only {tight} brackets narrower than 1e-3");
    }

    /// Guards the bracket at the mean of a target's term with one more look: it holds the enumerated
    /// term (folded beyond the enumerated looks or not), and a bounded one once its ends are moved by the
    /// gaps (the term without the look down by its gap, the term with it up by the tolerance).
    #[test]
    fn one_more_look_lies_in_the_bracket_at_the_mean() {
        let mut narrower = 0;
        for case in 0..80u32 {
            let n = 1 + (case % 14) as usize;
            let sensors: Vec<Sensor> = (0..n as u32).map(|i| drawn_sensor(case, i)).collect();
            let x = drawn_sensor(case, n as u32 + 7);
            let mean: Matrix4<f64> = sensors
                .iter()
                .filter(|s| s.q > 0.0)
                .map(|s| s.information * s.q.min(1.0))
                .sum();
            let with: Vec<Sensor> = sensors.iter().copied().chain([x]).collect();
            let live = with.iter().filter(|s| s.q > 0.0).count();
            for max in [4, 10] {
                let current = expected_target_information_whitened(&sensors, max);
                let exact = expected_target_information_whitened(&with, max);
                let rounding = 1e-12 * (1.0 + exact.abs());
                let mut sides = vec![false];
                if live <= max {
                    sides.push(true);
                }
                for enumerated in sides {
                    let (lower, upper) = added_look_bracket(&mean, current, &x, enumerated);
                    assert!(
                        lower <= exact + rounding,
                        "case {case}, max {max}: lower {lower} above {exact}"
                    );
                    assert!(
                        upper >= exact - rounding,
                        "case {case}, max {max}: upper {upper} below {exact}"
                    );
                    let (l, u) = expected_target_information_bracket(&with, max, 0);
                    narrower += usize::from(upper - lower < u - l);
                }
                for tolerance in [1e-6, 1e-4] {
                    let before = expected_target_information_bounded(&sensors, max, tolerance);
                    let after = expected_target_information_bounded(&with, max, tolerance);
                    let (lower, upper) = added_look_bracket(&mean, before.value, &x, false);
                    assert!(
                        after.value >= lower - before.gap - rounding,
                        "case {case}, tolerance {tolerance}"
                    );
                    assert!(
                        after.value <= upper + tolerance + rounding,
                        "case {case}, tolerance {tolerance}"
                    );
                }
            }
        }
        assert!(
            narrower >= 40,
            "only {narrower} brackets narrower than the mean field's"
        );
    }

    #[test]
    fn the_ldl_determinant_is_the_determinant() {
        let a = Matrix4::new(
            2.0, 0.3, -0.1, 0.0, 0.3, 1.5, 0.2, 0.1, -0.1, 0.2, 1.0, -0.3, 0.0, 0.1, -0.3, 0.8,
        );
        let m = a * a.transpose() + Matrix4::identity();
        assert!((spd_determinant(&m) - m.determinant()).abs() < 1e-12 * m.determinant());
    }

    #[test]
    fn false_alarms_lower_the_information_and_the_bayes_updates_agree() {
        let (p, pd, pf) = (0.3, 0.8, 0.1);
        let with = cell_information_with_false_alarms(p, pd, pf);
        assert!(with < cell_information(p, pd) && with > 0.0);
        // I = H(e) − E_d[H(e | d)] through the two posteriors.
        let d = p * pd + (1.0 - p) * pf;
        let direct = binary_entropy(p)
            - d * binary_entropy(existence_after_detection(p, pd, pf))
            - (1.0 - d) * binary_entropy(existence_after_miss_with_false_alarms(p, pd, pf));
        assert!((with - direct).abs() < 1e-15, "{with} {direct}");
        assert_eq!(
            existence_after_miss_with_false_alarms(p, pd, 0.0),
            existence_after_miss(p, pd)
        );
    }
}
