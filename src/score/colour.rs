//! Colour normalisation per camera and the Bhattacharyya coefficient of normalised histograms.
//!
//! A histogram has 24 bins: 8 of hue (45° each from 0°, circular), 8 of saturation and 8 of value (1/8
//! each on [0, 1]); each group sums to 1. Two normalisations:
//!
//! - *Brightness* (the paper's): each camera's mean value and saturation, over all its tracklets, are
//!   scaled to the network's mean of camera means, and its hue is rotated so that the hue histogram of its
//!   grey pixels (tracklets weighted by their mass in the two lowest saturation bins: asphalt, glass, grey
//!   paint) matches the network's. Needs no labels.
//! - *Transfer*: brightness first, then per camera and group an 8 × 8 matrix with non-negative columns
//!   summing to 1, fitted to the probe vehicles of the training set by least squares (ridge towards the
//!   identity) so that the camera's histogram of a vehicle maps onto the vehicle's mean over all its
//!   cameras (after their own transfer: three rounds). It learns what a gain and a shift cannot: bins that
//!   spread or merge.

use super::record::{ColourModel, ColourNormalisation};
use super::{Diagnostics, ScoreParams};
use crate::scene::Camera;
use crate::tracklets::Tracklet;
use std::collections::BTreeMap;

pub const BINS: usize = 24;
const GROUP: usize = 8;
/// A camera needs this many probe vehicles (also seen elsewhere) for a transfer; else brightness is used.
const MIN_TRANSFER_VEHICLES: u64 = 8;
/// Weight of the ridge pulling a transfer towards the identity, in units of one vehicle's histogram.
const TRANSFER_RIDGE: f64 = 1.0;
const TRANSFER_ITERATIONS: usize = 300;
const TRANSFER_ROUNDS: usize = 3;

/// One camera's normalisation.
#[derive(Clone, Debug)]
struct CameraColour {
    camera_id: String,
    method: ColourNormalisation,
    value_gain: f64,
    saturation_scale: f64,
    hue_shift_deg: f64,
    /// Hue, saturation, value matrices (output bin, input bin).
    transfer: Option<[[[f64; GROUP]; GROUP]; 3]>,
    vehicles: u64,
}

/// Every camera's normalisation, in the scene's camera order.
pub struct ColourModels {
    cameras: Vec<CameraColour>,
    index: BTreeMap<String, usize>,
}

impl ColourModels {
    /// The normalised histogram of `camera`'s `histogram`; `None` when it is not a 24-bin histogram.
    pub fn normalise(&self, camera: &str, histogram: &[f64]) -> Option<[f64; BINS]> {
        if histogram.len() != BINS {
            return None;
        }
        let mut h = [0.0; BINS];
        h.copy_from_slice(histogram);
        let Some(&c) = self.index.get(camera) else {
            return Some(h);
        };
        Some(apply(&self.cameras[c], &h))
    }

    pub fn records(&self) -> Vec<ColourModel> {
        let mut r: Vec<ColourModel> = self
            .cameras
            .iter()
            .map(|c| ColourModel {
                camera_id: c.camera_id.clone(),
                method: c.method,
                value_gain: c.value_gain,
                saturation_scale: c.saturation_scale,
                hue_shift_deg: c.hue_shift_deg,
                transfer: c
                    .transfer
                    .map(|m| m.iter().flatten().flatten().copied().collect())
                    .unwrap_or_default(),
                vehicles: c.vehicles,
            })
            .collect();
        r.sort_by(|a, b| a.camera_id.cmp(&b.camera_id));
        r
    }

    /// The models [`records`](Self::records) wrote, for `cameras` (the scene's order).
    pub fn from_records(records: &[ColourModel], cameras: &[Camera]) -> Result<Self, String> {
        let mut models = Vec::with_capacity(cameras.len());
        for c in cameras {
            let r = records.iter().find(|r| r.camera_id == c.camera_id).ok_or_else(|| {
                format!(
                    "no argus.ColourModel of camera {:?}; expected one per camera",
                    c.camera_id
                )
            })?;
            let transfer = match r.transfer.len() {
                0 => None,
                n if n == 3 * GROUP * GROUP => {
                    let mut m = [[[0.0; GROUP]; GROUP]; 3];
                    for (k, v) in r.transfer.iter().enumerate() {
                        m[k / (GROUP * GROUP)][(k / GROUP) % GROUP][k % GROUP] = *v;
                    }
                    Some(m)
                }
                n => {
                    return Err(format!(
                        "the argus.ColourModel of camera {:?} has {n} transfer values; expected 0 or {}",
                        r.camera_id,
                        3 * GROUP * GROUP
                    ))
                }
            };
            models.push(CameraColour {
                camera_id: r.camera_id.clone(),
                method: r.method,
                value_gain: r.value_gain,
                saturation_scale: r.saturation_scale,
                hue_shift_deg: r.hue_shift_deg,
                transfer,
                vehicles: r.vehicles,
            });
        }
        Ok(ColourModels {
            index: models
                .iter()
                .enumerate()
                .map(|(i, c)| (c.camera_id.clone(), i))
                .collect(),
            cameras: models,
        })
    }
}

fn apply(c: &CameraColour, h: &[f64; BINS]) -> [f64; BINS] {
    match (c.method, &c.transfer) {
        (ColourNormalisation::None, _) => *h,
        // The transfer refines the brightness normalisation: it is fitted to brightness-normalised
        // histograms.
        (ColourNormalisation::Transfer, Some(m)) => {
            let b = brightness(c, h);
            let mut out = [0.0; BINS];
            for g in 0..3 {
                let mut y = mat_vec(&m[g], &group(&b, g));
                normalise_group(&mut y);
                out[g * GROUP..(g + 1) * GROUP].copy_from_slice(&y);
            }
            out
        }
        _ => brightness(c, h),
    }
}

/// The brightness normalisation: hue rotated, saturation and value scaled.
fn brightness(c: &CameraColour, h: &[f64; BINS]) -> [f64; BINS] {
    let mut out = [0.0; BINS];
    out[..GROUP].copy_from_slice(&shift_hue(&group(h, 0), c.hue_shift_deg));
    out[GROUP..2 * GROUP].copy_from_slice(&scale_unit(&group(h, 1), c.saturation_scale));
    out[2 * GROUP..].copy_from_slice(&scale_unit(&group(h, 2), c.value_gain));
    out
}

/// The Bhattacharyya coefficient of two 24-bin histograms: the mean over the three groups of Σ √(p q),
/// in [0, 1].
pub fn bhattacharyya_coefficient(p: &[f64; BINS], q: &[f64; BINS]) -> f64 {
    let s: f64 = p.iter().zip(q).map(|(a, b)| (a.max(0.0) * b.max(0.0)).sqrt()).sum();
    (s / 3.0).clamp(0.0, 1.0)
}

fn group(h: &[f64; BINS], g: usize) -> [f64; GROUP] {
    let mut out = [0.0; GROUP];
    out.copy_from_slice(&h[g * GROUP..(g + 1) * GROUP]);
    out
}

fn normalise_group(v: &mut [f64; GROUP]) {
    let s: f64 = v.iter().sum();
    if s > 0.0 {
        v.iter_mut().for_each(|x| *x /= s);
    }
}

fn mat_vec(m: &[[f64; GROUP]; GROUP], x: &[f64; GROUP]) -> [f64; GROUP] {
    let mut y = [0.0; GROUP];
    for (i, row) in m.iter().enumerate() {
        y[i] = row.iter().zip(x).map(|(a, b)| a * b).sum();
    }
    y
}

/// The mean of a group over [0, 1] (bin centres).
fn group_mean(h: &[f64; GROUP]) -> f64 {
    h.iter()
        .enumerate()
        .map(|(k, m)| m * (k as f64 + 0.5) / GROUP as f64)
        .sum()
}

/// A hue histogram rotated by `shift_deg`, each bin's mass spread uniformly over its 45°.
fn shift_hue(h: &[f64; GROUP], shift_deg: f64) -> [f64; GROUP] {
    let bins = shift_deg / (360.0 / GROUP as f64);
    let whole = bins.floor();
    let frac = bins - whole;
    let mut out = [0.0; GROUP];
    for (k, m) in h.iter().enumerate() {
        let j = (k as i64 + whole as i64).rem_euclid(GROUP as i64) as usize;
        out[j] += (1.0 - frac) * m;
        out[(j + 1) % GROUP] += frac * m;
    }
    out
}

/// A histogram on [0, 1] under x → gain·x (clamped to [0, 1]), each bin's mass spread uniformly.
fn scale_unit(h: &[f64; GROUP], gain: f64) -> [f64; GROUP] {
    let w = 1.0 / GROUP as f64;
    let mut out = [0.0; GROUP];
    for (k, m) in h.iter().enumerate() {
        let (lo, hi) = (k as f64 * w * gain, (k as f64 + 1.0) * w * gain);
        let span = hi - lo;
        if span <= 0.0 {
            out[0] += m;
            continue;
        }
        for (j, o) in out.iter_mut().enumerate() {
            let (a, b) = (j as f64 * w, (j as f64 + 1.0) * w);
            let overlap = (hi.min(b) - lo.max(a)).max(0.0);
            *o += m * overlap / span;
        }
        // Mass pushed above 1 stays in the top bin.
        if hi > 1.0 {
            out[GROUP - 1] += m * (hi - lo.max(1.0)) / span;
        }
    }
    out
}

/// One camera's brightness sums over all its tracklets with a histogram, in their (start, id) order: the
/// means of the saturation and value groups, the count, the grey-weighted hue histogram and its weight.
/// Per camera, so a block of cameras gives its cameras' sums exactly as the whole does.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BrightnessSums {
    pub saturation: f64,
    pub value: f64,
    pub count: u64,
    pub grey_hue: [f64; GROUP],
    pub grey: f64,
}

impl BrightnessSums {
    /// Adds one tracklet's histogram.
    fn add(&mut self, h: &[f64; BINS]) {
        self.saturation += group_mean(&group(h, 1));
        self.value += group_mean(&group(h, 2));
        self.count += 1;
        let grey = h[GROUP] + h[GROUP + 1];
        for (acc, x) in self.grey_hue.iter_mut().zip(&h[..GROUP]) {
            *acc += grey * x;
        }
        self.grey += grey;
    }
}

/// A tracklet's histogram, when it has one of [`BINS`] bins.
fn histogram(t: &Tracklet) -> Option<[f64; BINS]> {
    (t.mean_hsv_histogram.len() == BINS).then(|| {
        let mut h = [0.0; BINS];
        h.copy_from_slice(&t.mean_hsv_histogram);
        h
    })
}

/// The [`BrightnessSums`] of each of `cameras` (in their order) over `tracklets`, which are in (start, id)
/// order.
pub fn brightness_sums(tracklets: &[&Tracklet], cameras: &[&str]) -> Vec<BrightnessSums> {
    let index: BTreeMap<&str, usize> = cameras.iter().enumerate().map(|(i, c)| (*c, i)).collect();
    let mut sums = vec![BrightnessSums::default(); cameras.len()];
    for t in tracklets {
        if let (Some(h), Some(&c)) = (histogram(t), index.get(t.camera_id.as_str())) {
            sums[c].add(&h);
        }
    }
    sums
}

/// Learns every camera's normalisation (the brightness parameters always, the transfer when asked for):
/// `sums` are every tracklet's ([`brightness_sums`]), the transfers are fitted to the training tracklets.
pub fn learn(
    sums: &[BrightnessSums],
    tracklets: &[&Tracklet],
    training: &BTreeMap<usize, u64>,
    cameras: &[Camera],
    params: &ScoreParams,
    diagnostics: &mut Diagnostics,
) -> ColourModels {
    let index: BTreeMap<String, usize> = cameras
        .iter()
        .enumerate()
        .map(|(i, c)| (c.camera_id.clone(), i))
        .collect();
    let sums: Vec<(f64, f64, u64, [f64; GROUP], f64)> = sums
        .iter()
        .map(|s| (s.saturation, s.value, s.count, s.grey_hue, s.grey))
        .collect();
    let with_data: Vec<usize> = (0..cameras.len()).filter(|&c| sums[c].2 > 0).collect();
    let n = with_data.len().max(1) as f64;
    let ref_s = with_data.iter().map(|&c| sums[c].0 / sums[c].2 as f64).sum::<f64>() / n;
    let ref_v = with_data.iter().map(|&c| sums[c].1 / sums[c].2 as f64).sum::<f64>() / n;
    let grey_hue = |c: usize| -> [f64; GROUP] {
        let mut h = sums[c].3;
        normalise_group(&mut h);
        h
    };
    let mut ref_hue = [0.0; GROUP];
    for &c in &with_data {
        let h = grey_hue(c);
        (0..GROUP).for_each(|k| ref_hue[k] += h[k] / n);
    }
    let mut models: Vec<CameraColour> = cameras
        .iter()
        .enumerate()
        .map(|(c, camera)| {
            let s = &sums[c];
            let (saturation_scale, value_gain, hue_shift_deg) = if s.2 == 0 {
                (1.0, 1.0, 0.0)
            } else {
                let sat = ratio(ref_s, s.0 / s.2 as f64);
                let val = ratio(ref_v, s.1 / s.2 as f64);
                (sat, val, best_hue_shift(&grey_hue(c), &ref_hue))
            };
            CameraColour {
                camera_id: camera.camera_id.clone(),
                method: match params.colour_normalisation {
                    ColourNormalisation::None => ColourNormalisation::None,
                    _ => ColourNormalisation::Brightness,
                },
                value_gain,
                saturation_scale,
                hue_shift_deg,
                transfer: None,
                vehicles: 0,
            }
        })
        .collect();
    if params.colour_normalisation == ColourNormalisation::Transfer {
        learn_transfers(tracklets, training, &index, &mut models, histogram);
        // A camera without any histogram has no colour to normalise (the scene's `colour_factor_neutral` or
        // the camera's missing links say so); only cameras with colours fall back.
        let fallback = (0..cameras.len())
            .filter(|&c| sums[c].2 > 0 && models[c].method != ColourNormalisation::Transfer)
            .count();
        diagnostics.add(
            "colour_transfer_fallback",
            fallback as u64,
            format!("cameras with colour histograms but fewer than {MIN_TRANSFER_VEHICLES} probe vehicles also seen elsewhere: brightness normalisation used instead of a transfer"),
        );
    }
    ColourModels { cameras: models, index }
}

fn ratio(reference: f64, own: f64) -> f64 {
    if own > 1e-6 {
        (reference / own).clamp(0.25, 4.0)
    } else {
        1.0
    }
}

/// The rotation in [−45°, 45°] (steps of 0.5°) that brings `own` closest to `reference` (least squares).
fn best_hue_shift(own: &[f64; GROUP], reference: &[f64; GROUP]) -> f64 {
    let mut best = (f64::INFINITY, 0.0);
    for step in -90..=90 {
        let shift = f64::from(step) * 0.5;
        let h = shift_hue(own, shift);
        let e: f64 = h.iter().zip(reference).map(|(a, b)| (a - b).powi(2)).sum();
        if e < best.0 - 1e-15 {
            best = (e, shift);
        }
    }
    best.1
}

fn learn_transfers(
    tracklets: &[&Tracklet],
    training: &BTreeMap<usize, u64>,
    index: &BTreeMap<String, usize>,
    models: &mut [CameraColour],
    histogram: impl Fn(&Tracklet) -> Option<[f64; BINS]>,
) {
    // vehicle → camera → mean histogram of its tracklets there.
    let mut seen: BTreeMap<u64, BTreeMap<usize, ([f64; BINS], u64)>> = BTreeMap::new();
    for (&i, &v) in training {
        let t = tracklets[i];
        let (Some(h), Some(&c)) = (histogram(t), index.get(&t.camera_id)) else {
            continue;
        };
        let h = brightness(&models[c], &h);
        let e = seen.entry(v).or_default().entry(c).or_insert(([0.0; BINS], 0));
        (0..BINS).for_each(|k| e.0[k] += h[k]);
        e.1 += 1;
    }
    let views: Vec<Vec<(usize, [f64; BINS])>> = seen
        .values()
        .filter(|per| per.len() >= 2)
        .map(|per| {
            per.iter()
                .map(|(&c, (sum, n))| (c, sum.map(|x| x / *n as f64)))
                .collect()
        })
        .collect();
    let mut vehicles = vec![0u64; models.len()];
    for v in &views {
        v.iter().for_each(|(c, _)| vehicles[*c] += 1);
    }
    let identity = {
        let mut m = [[0.0; GROUP]; GROUP];
        (0..GROUP).for_each(|k| m[k][k] = 1.0);
        m
    };
    let mut transfer: Vec<[[[f64; GROUP]; GROUP]; 3]> = vec![[identity; 3]; models.len()];
    for _ in 0..TRANSFER_ROUNDS {
        // Each vehicle's reference: the mean of its cameras' histograms under their current transfers.
        let references: Vec<[f64; BINS]> = views
            .iter()
            .map(|v| {
                let mut r = [0.0; BINS];
                for (c, h) in v {
                    for g in 0..3 {
                        let y = mat_vec(&transfer[*c][g], &group(h, g));
                        (0..GROUP).for_each(|k| r[g * GROUP + k] += y[k] / v.len() as f64);
                    }
                }
                r
            })
            .collect();
        for (c, t) in transfer.iter_mut().enumerate() {
            if vehicles[c] < MIN_TRANSFER_VEHICLES {
                continue;
            }
            for (g, matrix) in t.iter_mut().enumerate() {
                let mut a = [[0.0; GROUP]; GROUP];
                let mut b = [[0.0; GROUP]; GROUP];
                for (v, r) in views.iter().zip(&references) {
                    for (_, h) in v.iter().filter(|(cc, _)| *cc == c) {
                        let (x, y) = (group(h, g), group(r, g));
                        for i in 0..GROUP {
                            for j in 0..GROUP {
                                a[i][j] += x[i] * x[j];
                                b[i][j] += y[i] * x[j];
                            }
                        }
                    }
                }
                for k in 0..GROUP {
                    a[k][k] += TRANSFER_RIDGE;
                    b[k][k] += TRANSFER_RIDGE;
                }
                *matrix = fit_transfer(&a, &b, *matrix);
            }
        }
    }
    for (c, m) in models.iter_mut().enumerate() {
        m.vehicles = vehicles[c];
        if vehicles[c] >= MIN_TRANSFER_VEHICLES {
            m.method = ColourNormalisation::Transfer;
            m.transfer = Some(transfer[c]);
        }
    }
}

/// Minimises tr(M A Mᵀ) − 2 tr(M Bᵀ) over matrices whose columns lie on the simplex, by projected gradient
/// from `start` (A symmetric positive definite: Σ x xᵀ + λI; B: Σ y xᵀ + λI).
fn fit_transfer(
    a: &[[f64; GROUP]; GROUP],
    b: &[[f64; GROUP]; GROUP],
    start: [[f64; GROUP]; GROUP],
) -> [[f64; GROUP]; GROUP] {
    // The gradient 2(M A − B) is Lipschitz with constant 2 λ_max(A) ≤ 2 tr(A).
    let trace: f64 = (0..GROUP).map(|k| a[k][k]).sum();
    let step = 1.0 / (2.0 * trace);
    let mut m = start;
    for _ in 0..TRANSFER_ITERATIONS {
        let mut next = m;
        for i in 0..GROUP {
            for j in 0..GROUP {
                let ma: f64 = (0..GROUP).map(|k| m[i][k] * a[k][j]).sum();
                next[i][j] = m[i][j] - step * 2.0 * (ma - b[i][j]);
            }
        }
        for j in 0..GROUP {
            let mut column: [f64; GROUP] = std::array::from_fn(|i| next[i][j]);
            project_to_simplex(&mut column);
            for (row, x) in next.iter_mut().zip(column) {
                row[j] = x;
            }
        }
        m = next;
    }
    m
}

/// Euclidean projection onto {x ≥ 0, Σ x = 1} (Held, Wolfe and Crowder; Duchi et al. 2008).
fn project_to_simplex(v: &mut [f64; GROUP]) {
    let mut u = *v;
    u.sort_by(|a, b| b.total_cmp(a));
    let mut cumulative = 0.0;
    let mut theta = 0.0;
    for (k, x) in u.iter().enumerate() {
        cumulative += x;
        let t = (cumulative - 1.0) / (k as f64 + 1.0);
        if x - t > 0.0 {
            theta = t;
        }
    }
    v.iter_mut().for_each(|x| *x = (*x - theta).max(0.0));
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hue_shift_moves_mass_between_neighbours_and_wraps() {
        let mut h = [0.0; GROUP];
        h[7] = 1.0;
        let s = shift_hue(&h, 22.5);
        assert!((s[7] - 0.5).abs() < 1e-12 && (s[0] - 0.5).abs() < 1e-12, "{s:?}");
        let back = shift_hue(&shift_hue(&h, 45.0), -45.0);
        assert!((back[7] - 1.0).abs() < 1e-12);
    }

    #[test]
    fn scaling_keeps_mass_and_moves_the_mean() {
        let h = [0.0, 0.1, 0.2, 0.4, 0.2, 0.1, 0.0, 0.0];
        for gain in [0.5, 0.8, 1.0, 1.3, 3.0] {
            let s = scale_unit(&h, gain);
            assert!((s.iter().sum::<f64>() - 1.0).abs() < 1e-12, "gain {gain}: {s:?}");
        }
        assert!(group_mean(&scale_unit(&h, 1.2)) > group_mean(&h));
        // Rebinning moves the mean by less than half a bin.
        assert!((group_mean(&scale_unit(&h, 0.5)) - group_mean(&h) / 2.0).abs() < 0.5 / GROUP as f64);
    }

    #[test]
    fn projection_lands_on_the_simplex() {
        let mut v = [0.5, -0.2, 0.9, 0.0, 0.1, 0.3, -1.0, 0.2];
        project_to_simplex(&mut v);
        assert!(v.iter().all(|x| *x >= 0.0));
        assert!((v.iter().sum::<f64>() - 1.0).abs() < 1e-12, "{v:?}");
    }

    #[test]
    fn transfer_recovers_a_known_bin_shift() {
        // Camera histograms are the references moved one bin up; the fitted matrix moves them back.
        let mut a = [[0.0; GROUP]; GROUP];
        let mut b = [[0.0; GROUP]; GROUP];
        for k in 1..GROUP {
            let mut x = [0.0; GROUP];
            x[k] = 1.0;
            let mut y = [0.0; GROUP];
            y[k - 1] = 1.0;
            for i in 0..GROUP {
                for j in 0..GROUP {
                    a[i][j] += 10.0 * x[i] * x[j];
                    b[i][j] += 10.0 * y[i] * x[j];
                }
            }
        }
        let mut identity = [[0.0; GROUP]; GROUP];
        (0..GROUP).for_each(|k| identity[k][k] = 1.0);
        let m = fit_transfer(&a, &b, identity);
        for k in 1..GROUP {
            assert!(
                m[k - 1][k] > 0.8,
                "column {k}: {:?}",
                (0..GROUP).map(|i| m[i][k]).collect::<Vec<_>>()
            );
        }
    }
}
