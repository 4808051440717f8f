//! How targets look to a camera in the town scene: true sizes per class, body colours, each camera's colour
//! and illumination cast, and the 24-bin HSV histogram (8 hue, 8 saturation, 8 value) that results.
//!
//! Histograms are computed, not sampled: a target's pixels are a mixture of Gaussian blobs in HSV (the body
//! colour, dark glass and tyres, grey asphalt showing through the box), and each bin gets the mixture's
//! probability mass over it. Per-detection noise is then multiplicative per bin.

use rand::Rng;
use rand_distr::{Distribution, Normal};
use std::f64::consts::SQRT_2;

/// Class indices, in the order of `nocross::CLASSES`.
pub const HUMAN: usize = 0;

/// Mean and standard deviation of length, width and height per class, metres.
const SIZES_M: [[(f64, f64); 3]; 5] = [
    [(0.5, 0.08), (0.5, 0.08), (1.72, 0.09)],  // human
    [(4.6, 0.25), (1.8, 0.07), (1.45, 0.05)],  // sedan
    [(4.8, 0.25), (1.95, 0.07), (1.75, 0.07)], // suv
    [(5.6, 0.3), (2.0, 0.07), (1.85, 0.08)],   // pickup
    [(7.0, 2.0), (2.3, 0.3), (2.6, 0.5)],      // other: vans, lorries, buses
];

/// A target's true size (length, width, height), metres, at least 0.2 m each.
pub fn draw_size(class: usize, rng: &mut impl Rng) -> [f64; 3] {
    SIZES_M[class].map(|(mean, sd)| (mean + sd * standard(rng)).max(0.2))
}

/// A colour as hue (degrees), saturation and value (0..1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hsv {
    pub h_deg: f64,
    pub s: f64,
    pub v: f64,
}

/// Vehicle paints (and clothes) with their share: mostly white, black and greys, as on real roads.
const PALETTE: [(Hsv, f64); 9] = [
    (hsv(0.0, 0.03, 0.92), 0.25),   // white
    (hsv(0.0, 0.05, 0.10), 0.20),   // black
    (hsv(210.0, 0.05, 0.70), 0.18), // silver
    (hsv(210.0, 0.06, 0.45), 0.12), // grey
    (hsv(355.0, 0.80, 0.60), 0.09), // red
    (hsv(220.0, 0.70, 0.45), 0.08), // blue
    (hsv(140.0, 0.50, 0.35), 0.03), // green
    (hsv(40.0, 0.30, 0.75), 0.03),  // beige
    (hsv(50.0, 0.85, 0.85), 0.02),  // yellow
];

const fn hsv(h_deg: f64, s: f64, v: f64) -> Hsv {
    Hsv { h_deg, s, v }
}

/// A body colour from the palette, jittered a little.
pub fn draw_colour(rng: &mut impl Rng) -> Hsv {
    let total: f64 = PALETTE.iter().map(|(_, w)| w).sum();
    let mut pick = rng.random::<f64>() * total;
    let mut base = PALETTE[0].0;
    for (c, w) in PALETTE {
        base = c;
        if pick < w {
            break;
        }
        pick -= w;
    }
    Hsv {
        h_deg: (base.h_deg + 5.0 * standard(rng)).rem_euclid(360.0),
        s: (base.s + 0.03 * standard(rng)).clamp(0.0, 1.0),
        v: (base.v + 0.04 * standard(rng)).clamp(0.0, 1.0),
    }
}

/// A camera's colour response: a hue shift, a saturation scale and an illumination gain.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct ColourCast {
    pub hue_shift_deg: f64,
    pub saturation_scale: f64,
    pub value_gain: f64,
}

/// How far cameras' colour responses stray: each camera draws its hue shift from N(0, sd²) and its
/// saturation scale and illumination gain uniformly from their ranges.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct CastSpread {
    /// Standard deviation of the hue shift, degrees.
    pub hue_shift_sd_deg: f64,
    /// Range of the saturation scale, [min, max].
    pub saturation_scale: [f64; 2],
    /// Range of the illumination (value) gain, [min, max].
    pub value_gain: [f64; 2],
}

impl Default for CastSpread {
    /// Mild casts: cameras of one make under similar light.
    fn default() -> Self {
        CastSpread {
            hue_shift_sd_deg: 8.0,
            saturation_scale: [0.85, 1.15],
            value_gain: [0.75, 1.25],
        }
    }
}

impl ColourCast {
    pub fn draw(spread: &CastSpread, rng: &mut impl Rng) -> ColourCast {
        let [s0, s1] = spread.saturation_scale;
        let [v0, v1] = spread.value_gain;
        ColourCast {
            hue_shift_deg: spread.hue_shift_sd_deg * standard(rng),
            saturation_scale: rng.random_range(s0..s1),
            value_gain: rng.random_range(v0..v1),
        }
    }

    fn apply(&self, c: Hsv) -> Hsv {
        Hsv {
            h_deg: (c.h_deg + self.hue_shift_deg).rem_euclid(360.0),
            s: (c.s * self.saturation_scale).clamp(0.0, 1.0),
            v: (c.v * self.value_gain).clamp(0.0, 1.0),
        }
    }
}

/// One Gaussian blob of pixels in HSV: centre, spreads and weight.
struct Blob {
    centre: Hsv,
    sd: [f64; 3],
    weight: f64,
}

/// The expected histogram of a target of colour `body` seen through `cast`: 8 hue bins of 45° from 0°, then
/// 8 saturation and 8 value bins of 1/8 from 0; each group sums to 1.
pub fn histogram(body: Hsv, cast: &ColourCast) -> [f64; 24] {
    // Hue is ill-defined for greys: their body hue spreads widely.
    let hue_sd = if body.s < 0.15 { 90.0 } else { 10.0 };
    let blobs = [
        Blob {
            centre: body,
            sd: [hue_sd, 0.06, 0.07],
            weight: 0.6,
        },
        Blob {
            centre: hsv(220.0, 0.10, 0.15), // glass, tyres, shadow
            sd: [60.0, 0.05, 0.07],
            weight: 0.25,
        },
        Blob {
            centre: hsv(30.0, 0.06, 0.42), // asphalt
            sd: [40.0, 0.04, 0.08],
            weight: 0.15,
        },
    ];
    let mut out = [0.0; 24];
    for blob in &blobs {
        let c = cast.apply(blob.centre);
        for k in 0..8 {
            let (lo, hi) = (45.0 * k as f64, 45.0 * (k + 1) as f64);
            // Hue wraps: the blob's mass over the bin and its copies one turn away.
            let mass: f64 = [-360.0, 0.0, 360.0]
                .iter()
                .map(|turn| gaussian_mass(c.h_deg + turn, blob.sd[0], lo, hi))
                .sum();
            out[k] += blob.weight * mass;
            out[8 + k] += blob.weight * clamped_mass(c.s, blob.sd[1], k);
            out[16 + k] += blob.weight * clamped_mass(c.v, blob.sd[2], k);
        }
    }
    for group in out.chunks_mut(8) {
        let sum: f64 = group.iter().sum();
        group.iter_mut().for_each(|v| *v /= sum);
    }
    out
}

/// A detection's histogram: `base` with multiplicative noise of relative size `noise` on each bin,
/// renormalised per group.
pub fn noisy_histogram(base: &[f64; 24], noise: f64, rng: &mut impl Rng) -> Vec<f64> {
    let mut out: Vec<f64> = base.iter().map(|v| v * (noise * standard(rng)).exp()).collect();
    for group in out.chunks_mut(8) {
        let sum: f64 = group.iter().sum();
        group.iter_mut().for_each(|v| *v /= sum);
    }
    out
}

/// Mass of N(mean, sd) over [lo, hi).
fn gaussian_mass(mean: f64, sd: f64, lo: f64, hi: f64) -> f64 {
    phi((hi - mean) / sd) - phi((lo - mean) / sd)
}

/// Mass of N(mean, sd) over bin `k` of [0, 1] in eighths, with what falls outside [0, 1] in the end bins.
fn clamped_mass(mean: f64, sd: f64, k: usize) -> f64 {
    let lo = if k == 0 { f64::NEG_INFINITY } else { k as f64 / 8.0 };
    let hi = if k == 7 { f64::INFINITY } else { (k + 1) as f64 / 8.0 };
    gaussian_mass(mean, sd, lo, hi)
}

/// The standard normal distribution function.
fn phi(x: f64) -> f64 {
    if x.is_infinite() {
        return if x > 0.0 { 1.0 } else { 0.0 };
    }
    0.5 * (1.0 + erf(x / SQRT_2))
}

/// The error function, Abramowitz & Stegun 7.1.26 (absolute error below 1.5e-7, ample for histograms).
fn erf(x: f64) -> f64 {
    let t = 1.0 / (1.0 + 0.327_591_1 * x.abs());
    let poly =
        t * (0.254_829_592 + t * (-0.284_496_736 + t * (1.421_413_741 + t * (-1.453_152_027 + t * 1.061_405_429))));
    let y = 1.0 - poly * (-x * x).exp();
    if x < 0.0 {
        -y
    } else {
        y
    }
}

/// A standard normal draw.
pub fn standard(rng: &mut impl Rng) -> f64 {
    Normal::new(0.0, 1.0).expect("unit normal").sample(rng)
}

/// A class drawn from one row of a (normalised) confusion matrix.
pub fn draw_class(row: &[f64; 5], rng: &mut impl Rng) -> usize {
    let mut pick = rng.random::<f64>();
    for (k, p) in row.iter().enumerate() {
        if pick < *p {
            return k;
        }
        pick -= p;
    }
    row.iter().rposition(|p| *p > 0.0).unwrap_or(0)
}

/// Rows scaled to sum to 1 (rows of counts, as the paper's Table 1 gives them).
pub fn normalise_rows(counts: &[[f64; 5]; 5]) -> [[f64; 5]; 5] {
    counts.map(|row| {
        let sum: f64 = row.iter().sum();
        row.map(|v| v / sum)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn erf_matches_known_values() {
        for (x, want) in [
            (0.0, 0.0),
            (0.5, 0.520_499_877_8),
            (1.0, 0.842_700_792_9),
            (-2.0, -0.995_322_265),
        ] {
            assert!((erf(x) - want).abs() < 2e-7, "erf({x}) = {}", erf(x));
        }
    }

    #[test]
    fn histograms_are_normalised_and_follow_the_cast() {
        let red = hsv(0.0, 0.8, 0.6);
        let plain = ColourCast {
            hue_shift_deg: 0.0,
            saturation_scale: 1.0,
            value_gain: 1.0,
        };
        let h = histogram(red, &plain);
        for group in h.chunks(8) {
            assert!((group.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        }
        // Red straddles 0°: the first and last hue bins carry most of the body.
        assert!(h[0] > 0.25 && h[7] > 0.25, "{h:?}");
        // A darker camera moves value mass down.
        let dark = ColourCast {
            value_gain: 0.5,
            ..plain
        };
        let mean_v = |h: &[f64; 24]| (0..8).map(|k| k as f64 * h[16 + k]).sum::<f64>();
        assert!(mean_v(&histogram(red, &dark)) < mean_v(&h) - 0.5);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let noisy = noisy_histogram(&h, 0.1, &mut rng);
        assert!((noisy[8..16].iter().sum::<f64>() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn confusion_rows_draw_their_probabilities() {
        let row = normalise_rows(&[[0.0, 414.0, 9.0, 5.0, 0.0]; 5])[1];
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        let n = 20_000;
        let sedans = (0..n).filter(|_| draw_class(&row, &mut rng) == 1).count();
        let p = sedans as f64 / n as f64;
        assert!((p - 414.0 / 428.0).abs() < 0.006, "{p}");
    }
}
