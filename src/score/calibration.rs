//! `--similarity paper`: the paper's product of same-target densities made a link probability on the same
//! footing as P_entry and P_exit.
//!
//! The min-cost flow (Zhang, Li & Nevatia 2008) links tracklet i to j when −ln P_link(i, j) is below
//! −ln P_exit(i) − ln P_entry(j). P_entry and P_exit are probabilities learned from the training tracklets
//! (shares of first and last sightings), but the paper's product Π_f p_f(i, j | same) is not: a product of
//! densities has units (1/s for the transit time, 1/m² for a location) and no scale against the entry and
//! exit terms, and its peak-normalised form (`--similarity paper-product`) makes even a right link cost
//! more than ending one track and starting another (a median of 2.9 nats against 1.95 on the town), so the
//! flow links almost nothing. The paper does not say how its product meets the entry and exit terms. Here
//! it is calibrated on the same training tracklets: P_link = σ(a + b · Σ_f ln p_f), with a and b the
//! maximum-likelihood logistic fit to the training candidates of a kind (network links: of a number of hops)
//! labelled right or wrong by the GPS probes. Within a group the order of links by the paper's product is
//! kept; only its scale becomes a probability. A weak Gaussian prior (sd 10 on a, on b around 1) keeps the
//! fit finite when the training links separate perfectly (or are all wrong, as skips of a camera mostly are).

use super::record::{LinkKind, PaperFit};

/// Fewest training candidates for a group's own fit (a group of only wrong ones, such as skips, is fitted
/// too: the prior keeps its intercept finite and very negative).
pub const MIN_FIT_LINKS: u64 = 20;
/// Standard deviation of the prior on the intercept and on the slope (around 1).
const PRIOR_SD: f64 = 10.0;

/// One training candidate: its group (kind, hops for network links), Σ ln s, and whether it is right.
pub struct Sample {
    pub kind: LinkKind,
    pub hops: Option<u32>,
    pub log_similarity: f64,
    pub right: bool,
}

/// Fits per kind (`hops: None`, all its candidates) and, for network links, per number of hops, in (kind,
/// hops) order; a group of fewer than [`MIN_FIT_LINKS`] candidates gets no fit.
pub fn fit(samples: &[Sample]) -> Vec<PaperFit> {
    type Group = (LinkKind, Option<u32>);
    let mut groups: std::collections::BTreeMap<Group, Vec<(f64, bool)>> = Default::default();
    for s in samples {
        groups
            .entry((s.kind, None))
            .or_default()
            .push((s.log_similarity, s.right));
        if s.hops.is_some() {
            groups
                .entry((s.kind, s.hops))
                .or_default()
                .push((s.log_similarity, s.right));
        }
    }
    groups
        .into_iter()
        .filter_map(|((kind, hops), xs)| {
            let right = xs.iter().filter(|x| x.1).count() as u64;
            let n = xs.len() as u64;
            (n >= MIN_FIT_LINKS).then(|| {
                let (intercept, slope) = logistic(&xs);
                PaperFit {
                    kind,
                    hops,
                    intercept,
                    slope,
                    training_links: n,
                    right_links: right,
                }
            })
        })
        .collect()
}

/// The fit for a link of `kind` spanning `hops`: the group's own, else the kind's.
pub fn find(fits: &[PaperFit], kind: LinkKind, hops: Option<u32>) -> Option<&PaperFit> {
    let own = hops.and_then(|h| fits.iter().find(|f| f.kind == kind && f.hops == Some(h)));
    own.or_else(|| fits.iter().find(|f| f.kind == kind && f.hops.is_none()))
}

/// Maximum a posteriori (a, b) of P(right | x) = σ(a + b·x): Newton's method with step halving on the
/// penalised negative log-likelihood (convex, so it converges from any start).
fn logistic(xs: &[(f64, bool)]) -> (f64, f64) {
    let lambda = 1.0 / (PRIOR_SD * PRIOR_SD);
    let objective = |a: f64, b: f64| -> f64 {
        let nll: f64 = xs
            .iter()
            .map(|&(x, y)| {
                let z = a + b * x;
                // −ln σ(z) for right, −ln(1 − σ(z)) for wrong, both as softplus.
                softplus(if y { -z } else { z })
            })
            .sum();
        nll + 0.5 * lambda * (a * a + (b - 1.0) * (b - 1.0))
    };
    let (mut a, mut b) = (0.0, 1.0);
    let mut current = objective(a, b);
    for _ in 0..100 {
        let (mut ga, mut gb, mut haa, mut hab, mut hbb) = (lambda * a, lambda * (b - 1.0), lambda, 0.0, lambda);
        for &(x, y) in xs {
            let p = sigmoid(a + b * x);
            let r = p - f64::from(u8::from(y));
            let w = p * (1.0 - p);
            ga += r;
            gb += r * x;
            haa += w;
            hab += w * x;
            hbb += w * x * x;
        }
        let det = haa * hbb - hab * hab;
        // NaN or a singular Hessian: stop where we are.
        if det.is_nan() || det <= 0.0 {
            break;
        }
        let (da, db) = ((hbb * ga - hab * gb) / det, (haa * gb - hab * ga) / det);
        let mut step = 1.0;
        let mut improved = false;
        while step > 1e-6 {
            let next = objective(a - step * da, b - step * db);
            if next <= current {
                a -= step * da;
                b -= step * db;
                current = next;
                improved = true;
                break;
            }
            step /= 2.0;
        }
        if !improved || (da.abs() + db.abs()) * step < 1e-12 {
            break;
        }
    }
    (a, b)
}

/// σ(z) = 1 / (1 + e^−z).
pub fn sigmoid(z: f64) -> f64 {
    if z >= 0.0 {
        1.0 / (1.0 + (-z).exp())
    } else {
        let e = z.exp();
        e / (1.0 + e)
    }
}

/// ln(1 + eˣ) without overflow.
pub fn softplus(x: f64) -> f64 {
    if x > 30.0 {
        x + (-x).exp().ln_1p()
    } else {
        x.exp().ln_1p()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Right shares of 1/4, 1/2 and 3/4 at x = −1, 0, 1 are σ(0 + ln 3 · x) exactly: the fit gives a = 0,
    /// b = ln 3 (up to the weak prior's pull, under 10⁻³ here).
    #[test]
    fn the_fit_recovers_a_hand_worked_logistic() {
        let mut xs = Vec::new();
        for (x, right, wrong) in [(-1.0, 1, 3), (0.0, 2, 2), (1.0, 3, 1)] {
            xs.extend(std::iter::repeat_n((x, true), right));
            xs.extend(std::iter::repeat_n((x, false), wrong));
        }
        let (a, b) = logistic(&xs);
        assert!(a.abs() < 1e-3 && (b - 3f64.ln()).abs() < 1e-3, "a = {a}, b = {b}");
    }

    /// A right link two nats below the wrong ones, with P_exit = P_entry = 0.5 (1.39 nats to end one track
    /// and start another), is linked after calibration and not by the raw product.
    #[test]
    fn a_likely_link_is_cheaper_than_ending_and_starting() {
        let mut samples = Vec::new();
        for k in 0..40 {
            let right = k % 2 == 0;
            let x = if right { -2.0 } else { -4.0 } + 0.5 * ((k / 2) % 3) as f64;
            samples.push(Sample {
                kind: LinkKind::Network,
                hops: Some(1),
                log_similarity: x,
                right,
            });
        }
        let fits = fit(&samples);
        let f = find(&fits, LinkKind::Network, Some(1)).expect("40 candidates of both labels are enough");
        let end_and_start = -(0.5f64.ln()) * 2.0;
        let x_right = -1.5;
        let calibrated = softplus(-(f.intercept + f.slope * x_right));
        assert!(calibrated < end_and_start, "{calibrated} ≥ {end_and_start}");
        assert!(-x_right > end_and_start, "the raw product would link it already");
        let x_wrong = -4.0;
        assert!(softplus(-(f.intercept + f.slope * x_wrong)) > end_and_start);
        // Too few candidates: no fit of its own, the kind's (from the same samples) stands in.
        assert_eq!(find(&fits, LinkKind::Network, Some(2)).map(|f| f.hops), Some(None));
    }
}
