//! The factors of a candidate link, each a log-likelihood ratio ln p(· | same) / p(· | different), and
//! what the training links teach about them.
//!
//! - *Time*: for network links, the gap is Gaussian around the area pair's transit time (σ² = sd² + slack²)
//!   for the same vehicle, uniform over the candidate window for a different one:
//!   ln W − ½ ln(2πσ²) − ½ z². For rejoins, the gap is exponential with the right links' mean, truncated
//!   to [0, G], against uniform on [0, G] (G = `rejoin_max_gap_s`).
//! - *Location* (overlaps, rejoins): the 2-D offset between where the two tracklets put the target is
//!   Gaussian (σ learned from right links, growing with the gap for rejoins) for the same target, uniform
//!   over the candidate disc of radius R for a different one: ln(R² / 2σ²) − d² / 2σ². A fragment too
//!   short for a velocity predicts its end point, with the spread of all tracklets' velocities times the
//!   gap added to σ.
//! - *Size*: per axis, d = ln s_B − ln s_A is N(b_B − b_A, v_A + v_B) for the same vehicle (camera biases;
//!   v = (π/2)·σ²/n, the variance of a median of n detections with the camera's noise σ) and has the population's spread added, 2σ_pop², for different ones.
//! - *Class*: Σ_k P(o_A|k) P(o_B|k) P(k) against P(o_A) P(o_B), each P(o|k) the tracklet's vote shares
//!   through its camera's confusion matrix.
//! - *Colour*: z = −ln(1 − BC) of the normalised histograms, Gaussian for right training links and for pairs of
//!   training tracklets of different vehicles (in one camera for rejoins, in two otherwise).
//!
//! The continuous factors (time, location, size, colour) are made robust: the same-target density keeps
//! a share ε of the different-target one, so a term is never below ln ε.
//!
//! P_link = σ(Σ terms + logit prior), the prior being the share of right links among the training
//! candidates of the kind; for network links, of the candidates spanning as many hops (a skip is right
//! only when the vehicle was not seen in the skipped camera), the kind's share when too few. Every term is clamped to ±`max_term_nats`.
//!
//! With `Similarity::Paper` each term is instead the same-target density alone, the numerator of the ratio
//! (the paper's product of densities): ln N(gap; transit), the truncated exponential of a rejoin's gap, the
//! 2-D Gaussian of the location offset, the Gaussians of the log sizes, Σ_k P(o_A|k) P(o_B|k) P(k) and the
//! right links' Gaussian of the colour statistic z; their sum is calibrated into P_link on the training
//! candidates ([`super::calibration`]). With `PaperProduct` each is the same-target similarity normalised
//! to its peak, in (0, 1] (the Gaussians' exponents, BC itself, the class sum), and P_link is their
//! product. Neither has an alternative hypothesis, so factors that are always high (class on a road of
//! sedans) pull every link alike.
//!
//! Only the factors of `ScoreParams::factors` enter a link (`--factors`).

use super::candidates::{end_velocity, Candidate};
use super::colour::{bhattacharyya_coefficient, ColourModels, BINS};
use super::models::{gaussian, median_variance, ClassModels, SizeModels};
use super::record::{Gaussian, HopPrior, LinkKind, LinkModel, LinkScore, LinkTerms, TransitModel};
use super::{calibration, Diagnostics, Factor, ScoreParams, Similarity};
use crate::scene::Camera;
use crate::tracklets::Tracklet;
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::f64::consts::PI;

/// Fewest samples for a same or different distribution, or a location fit.
const MIN_SAMPLES: usize = 5;
/// Pairs of different vehicles sampled per training tracklet for the colour's different distribution.
const DIFFERENT_PER_TRACKLET: usize = 8;
/// Fewest samples for a colour distribution (its tails decide the term).
const MIN_COLOUR_SAMPLES: usize = 20;
/// Smallest standard deviation of the colour statistic z (of −ln(1 − BC)): a small training sample of
/// near-identical histograms must not make the factor sharper than the data can show.
const MIN_COLOUR_SD: f64 = 0.5;
/// Fewest training candidates of a number of hops for a prior of its own (else the kind's prior).
const MIN_HOP_LINKS: u64 = 20;
/// Smallest mean gap of the rejoin time factor, seconds (a frame at 30 fps).
const MIN_GAP_MEAN_S: f64 = 0.033;
/// Location defaults without training links: σ at gap 0 (m) and its growth (m/s), per kind.
const REJOIN_DEFAULT: (f64, f64) = (1.0, 2.0);
const OVERLAP_DEFAULT: (f64, f64) = (0.5, 0.0);

/// What the factors need of each tracklet, computed once.
pub struct Context<'a> {
    camera: Vec<usize>,
    histogram: Vec<Option<[f64; BINS]>>,
    /// P(o | k) for every true class k.
    class_obs: Vec<Option<Vec<f64>>>,
    log_size: Vec<Option<[f64; 3]>>,
    detections: Vec<u64>,
    sizes: &'a SizeModels,
    prior: Vec<f64>,
    params: &'a ScoreParams,
}

impl<'a> Context<'a> {
    pub fn new(
        tracklets: &'a [&'a Tracklet],
        colours: &ColourModels,
        classes: &ClassModels,
        sizes: &'a SizeModels,
        cameras: &[Camera],
        params: &'a ScoreParams,
    ) -> Self {
        let index: BTreeMap<&str, usize> = cameras
            .iter()
            .enumerate()
            .map(|(i, c)| (c.camera_id.as_str(), i))
            .collect();
        let camera: Vec<usize> = tracklets.iter().map(|t| index[t.camera_id.as_str()]).collect();
        let histogram = tracklets
            .par_iter()
            .map(|t| colours.normalise(&t.camera_id, &t.mean_hsv_histogram))
            .collect();
        let class_obs = tracklets
            .iter()
            .zip(&camera)
            .map(|(t, &c)| {
                let votes: Vec<(usize, f64)> = t
                    .class_votes
                    .iter()
                    .filter_map(|(label, n)| classes.index(label).map(|j| (j, *n as f64)))
                    .collect();
                let total: f64 = votes.iter().map(|v| v.1).sum();
                (total > 0.0).then(|| {
                    classes.confusion[c]
                        .iter()
                        .map(|row| votes.iter().map(|&(j, n)| n / total * row[j]).sum())
                        .collect()
                })
            })
            .collect();
        let log_size = tracklets
            .iter()
            .map(|t| t.size_m.filter(|s| s.iter().all(|x| *x > 0.0)).map(|s| s.map(f64::ln)))
            .collect();
        Context {
            detections: tracklets.iter().map(|t| t.detection_count).collect(),
            camera,
            histogram,
            class_obs,
            log_size,
            sizes,
            prior: classes.prior.clone(),
            params,
        }
    }

    fn clamp(&self, x: f64) -> f64 {
        x.clamp(-self.params.max_term_nats, self.params.max_term_nats)
    }

    /// A continuous factor's ratio made robust: the same-target density is a mixture that gives a share ε
    /// (`outlier_probability`) to the different-target one, so ln((1 − ε)·e^raw + ε) ≥ ln ε: one
    /// measurement gone wrong (a box cut by the border, a stop in traffic) cannot veto a link alone.
    /// Only clamped in the paper modes, which have no different-target density to mix in.
    fn robust(&self, raw: f64) -> f64 {
        if self.params.similarity.is_ratio() {
            let e = self.params.outlier_probability;
            self.clamp(if raw > 30.0 {
                raw + (1.0 - e).ln()
            } else {
                ((1.0 - e) * raw.exp() + e).ln()
            })
        } else {
            self.clamp(raw)
        }
    }

    /// z = −ln(1 − BC) of the two normalised histograms.
    fn colour_z(&self, i: usize, j: usize) -> Option<f64> {
        let (Some(p), Some(q)) = (&self.histogram[i], &self.histogram[j]) else {
            return None;
        };
        let bc = bhattacharyya_coefficient(p, q).min(1.0 - 1e-6);
        Some(-(1.0 - bc).ln())
    }

    fn bc(&self, i: usize, j: usize) -> Option<f64> {
        let (Some(p), Some(q)) = (&self.histogram[i], &self.histogram[j]) else {
            return None;
        };
        Some(bhattacharyya_coefficient(p, q).max(1e-6))
    }

    fn class(&self, i: usize, j: usize) -> Option<f64> {
        let (Some(a), Some(b)) = (&self.class_obs[i], &self.class_obs[j]) else {
            return None;
        };
        let same: f64 = a.iter().zip(b).zip(&self.prior).map(|((x, y), p)| x * y * p).sum();
        if self.params.similarity.is_ratio() {
            let pa: f64 = a.iter().zip(&self.prior).map(|(x, p)| x * p).sum();
            let pb: f64 = b.iter().zip(&self.prior).map(|(x, p)| x * p).sum();
            Some(self.clamp((same / (pa * pb)).ln()))
        } else {
            // A probability already (of the two observations, same vehicle): the density and the
            // similarity are one.
            Some(self.clamp(same.max(1e-300).ln()))
        }
    }

    fn size(&self, i: usize, j: usize) -> Option<f64> {
        let (Some(a), Some(b)) = (self.log_size[i], self.log_size[j]) else {
            return None;
        };
        let (ca, cb) = (&self.sizes.cameras[self.camera[i]], &self.sizes.cameras[self.camera[j]]);
        let mut total = 0.0;
        for axis in 0..3 {
            let d = b[axis] - a[axis] - (cb.0[axis] - ca.0[axis]);
            let var_same =
                median_variance(ca.1[axis], self.detections[i]) + median_variance(cb.1[axis], self.detections[j]);
            total += match self.params.similarity {
                Similarity::Ratio => {
                    let var_diff = var_same + 2.0 * self.sizes.population_sd_log[axis].powi(2);
                    log_normal(d, var_same) - log_normal(d, var_diff)
                }
                Similarity::Paper => log_normal(d, var_same),
                Similarity::PaperProduct => -0.5 * d * d / var_same,
            };
        }
        Some(self.robust(total))
    }
}

/// ln N(d; 0, var).
fn log_normal(d: f64, var: f64) -> f64 {
    -0.5 * (2.0 * PI * var).ln() - 0.5 * d * d / var
}

/// What the training links of each kind taught, by kind.
pub struct LinkModels(BTreeMap<LinkKind, LinkModel>);

impl LinkModels {
    pub fn records(&self) -> Vec<LinkModel> {
        self.0.values().cloned().collect()
    }

    fn get(&self, kind: LinkKind) -> &LinkModel {
        &self.0[&kind]
    }

    /// The models [`records`](Self::records) wrote: one per link kind.
    pub fn from_records(records: &[LinkModel]) -> Result<Self, String> {
        let mut out = BTreeMap::new();
        for r in records {
            if out.insert(r.kind, r.clone()).is_some() {
                return Err(format!(
                    "two argus.LinkModel records of kind {}; expected one per kind",
                    super::kind_name(r.kind)
                ));
            }
        }
        for kind in [LinkKind::Network, LinkKind::Overlap, LinkKind::Rejoin] {
            if !out.contains_key(&kind) {
                return Err(format!(
                    "no argus.LinkModel of kind {}; expected one per kind",
                    super::kind_name(kind)
                ));
            }
        }
        Ok(LinkModels(out))
    }
}

/// A tracklet's term of [`velocity_sd_mps`]: half its squared end speed, m²/s² (`None` without an end
/// velocity).
pub fn half_squared_end_speed(t: &Tracklet) -> Option<f64> {
    end_velocity(t).map(|v| (v[0] * v[0] + v[1] * v[1]) / 2.0)
}

/// RMS per axis of the tracklets' end velocities, m/s, from every tracklet's
/// [`half_squared_end_speed`] in (start, id) order (a floating sum: the order is the single pass's).
pub fn velocity_sd_mps(terms: &[f64]) -> Option<f64> {
    (!terms.is_empty()).then(|| (terms.iter().sum::<f64>() / terms.len() as f64).sqrt())
}

/// Learns, per link kind, the prior, the colour distributions and the location spread from the candidates
/// whose from-tracklet is in the training set; for network links also the prior per number of hops.
/// `velocity_sd_mps` is every tracklet's ([`velocity_sd_mps`]).
pub fn learn_links(
    found: &[Candidate],
    tracklets: &[&Tracklet],
    transits: &[TransitModel],
    training: &BTreeMap<usize, u64>,
    context: &Context<'_>,
    velocity_sd_mps: Option<f64>,
    diagnostics: &mut Diagnostics,
) -> LinkModels {
    let mut out = BTreeMap::new();
    let hop_priors = learn_hop_priors(found, tracklets, transits, training, context);
    let mut pooled_same = Vec::new();
    for kind in [LinkKind::Network, LinkKind::Overlap, LinkKind::Rejoin] {
        let mut links = 0u64;
        let mut right = 0u64;
        let (mut same_z, mut diff_z) = (Vec::new(), Vec::new());
        let mut located: Vec<(f64, f64)> = Vec::new();
        let mut offsets = Vec::new();
        let mut gaps = Vec::new();
        for c in found.iter().filter(|c| c.kind == kind) {
            let Some(&va) = training.get(&c.from) else { continue };
            links += 1;
            let vb = training.get(&c.to).copied();
            if vb == Some(va) {
                right += 1;
                same_z.extend(context.colour_z(c.from, c.to));
                if let (Some(d), true) = (c.distance_m, c.velocity_known || kind == LinkKind::Overlap) {
                    located.push((d, c.gap_s.max(0.0)));
                }
                gaps.push(c.gap_s.max(0.0));
                offsets.extend(c.offset_s);
            }
        }
        // Different targets: pairs of training tracklets of different vehicles, in one camera for rejoins and
        // in two for the other kinds: each tracklet with the next few such (a fixed, deterministic sample).
        let same_camera = kind == LinkKind::Rejoin;
        let labelled: Vec<(usize, u64)> = training.iter().map(|(&i, &v)| (i, v)).collect();
        for (k, &(i, vi)) in labelled.iter().enumerate() {
            let mut taken = 0;
            for &(j, vj) in &labelled[k + 1..] {
                if taken == DIFFERENT_PER_TRACKLET {
                    break;
                }
                if vi != vj && (context.camera[i] == context.camera[j]) == same_camera {
                    if let Some(z) = context.colour_z(i, j) {
                        diff_z.push(z);
                        taken += 1;
                    }
                }
            }
        }
        let fit = |z: &[f64]| -> Option<Gaussian> {
            (z.len() >= MIN_COLOUR_SAMPLES).then(|| {
                let (mean, sd) = gaussian(z);
                Gaussian {
                    mean,
                    sd: sd.max(MIN_COLOUR_SD),
                    count: z.len() as u64,
                }
            })
        };
        let (colour_same, colour_different) = (fit(&same_z), fit(&diff_z));
        pooled_same.extend(same_z.iter().copied());
        if links > 0 && (colour_same.is_none() || colour_different.is_none()) {
            diagnostics.add(
                "colour_model_untrained",
                1,
                format!(
                    "{} links: {} right training links and {} pairs of different vehicles with histograms, fewer than {MIN_COLOUR_SAMPLES}; colour distribution pooled or left out",
                    super::kind_name(kind),
                    same_z.len(),
                    diff_z.len()
                ),
            );
        }
        let (location_sd_m, location_sd_growth_mps, unknown_velocity_sd_mps, gap_mean_s, time_offset_s) = match kind {
            LinkKind::Network => (None, None, None, None, None),
            LinkKind::Rejoin => {
                let (sd, growth) = fit_location(&located, true).unwrap_or(REJOIN_DEFAULT);
                let gap = (gaps.len() >= MIN_SAMPLES).then(|| gaussian(&gaps).0.max(MIN_GAP_MEAN_S));
                (Some(sd), Some(growth), velocity_sd_mps, gap, None)
            }
            LinkKind::Overlap => {
                let (sd, growth) = fit_location(&located, false).unwrap_or(OVERLAP_DEFAULT);
                let offset = (offsets.len() >= MIN_SAMPLES).then(|| gaussian(&offsets).0);
                (Some(sd), Some(growth), None, None, offset)
            }
        };
        out.insert(
            kind,
            LinkModel {
                kind,
                prior: (right as f64 + 1.0) / (links as f64 + 2.0),
                training_links: links,
                right_links: right,
                colour_same,
                colour_different,
                location_sd_m,
                location_sd_growth_mps,
                unknown_velocity_sd_mps,
                gap_mean_s,
                time_offset_s,
                hop_priors: Vec::new(),
                paper_fits: Vec::new(),
            },
        );
    }
    if let Some(network) = out.get_mut(&LinkKind::Network) {
        for (&hops, &(links, right)) in &hop_priors {
            let from_kind = links < MIN_HOP_LINKS;
            if from_kind {
                diagnostics.add(
                    "hop_prior_untrained",
                    1,
                    format!(
                        "network links of {hops} hops: {links} training candidates, fewer than {MIN_HOP_LINKS}; the network prior {:.3} stands in",
                        network.prior
                    ),
                );
            }
            network.hop_priors.push(HopPrior {
                hops,
                prior: if from_kind {
                    network.prior
                } else {
                    (right as f64 + 1.0) / (links as f64 + 2.0)
                },
                training_links: links,
                right_links: right,
                from_kind,
            });
        }
    }
    // A kind with too few right links of its own takes the same-target colour distribution of all kinds'
    // right links (cross-camera ones are less alike than fragments of one camera: a conservative stand-in).
    let pooled = (pooled_same.len() >= MIN_COLOUR_SAMPLES).then(|| {
        let (mean, sd) = gaussian(&pooled_same);
        Gaussian {
            mean,
            sd: sd.max(MIN_COLOUR_SD),
            count: pooled_same.len() as u64,
        }
    });
    for m in out.values_mut() {
        if m.colour_same.is_none() && m.colour_different.is_some() {
            m.colour_same = pooled;
        }
    }
    LinkModels(out)
}

/// Network candidates from a training tracklet, by hops: (candidates, right ones), right as [`Labels`] says.
fn learn_hop_priors(
    found: &[Candidate],
    tracklets: &[&Tracklet],
    transits: &[TransitModel],
    training: &BTreeMap<usize, u64>,
    context: &Context<'_>,
) -> BTreeMap<u32, (u64, u64)> {
    let labels = Labels::new(training);
    let mut out: BTreeMap<u32, (u64, u64)> = BTreeMap::new();
    for c in found.iter().filter(|c| c.kind == LinkKind::Network) {
        let (Some(right), Some(k)) = (labels.right(c, tracklets, context), c.transit) else {
            continue;
        };
        let entry = out.entry(transits[k].hops).or_default();
        entry.0 += 1;
        entry.1 += u64::from(right);
    }
    out
}

/// Whether a candidate from a training tracklet is right: both ends the same vehicle and, for network
/// links, not seen in a third camera between them (the link is its next sighting: a vehicle seen in cam_1
/// and cam_3 was almost always seen in cam_2, so skips are rarely right).
struct Labels<'a> {
    training: &'a BTreeMap<usize, u64>,
    by_vehicle: BTreeMap<u64, Vec<usize>>,
}

impl<'a> Labels<'a> {
    fn new(training: &'a BTreeMap<usize, u64>) -> Self {
        let mut by_vehicle: BTreeMap<u64, Vec<usize>> = BTreeMap::new();
        for (&i, &v) in training {
            by_vehicle.entry(v).or_default().push(i);
        }
        Labels { training, by_vehicle }
    }

    /// `None` when the candidate's from-tracklet is not a training tracklet.
    fn right(&self, c: &Candidate, tracklets: &[&Tracklet], context: &Context<'_>) -> Option<bool> {
        let va = *self.training.get(&c.from)?;
        if self.training.get(&c.to) != Some(&va) {
            return Some(false);
        }
        if c.kind != LinkKind::Network {
            return Some(true);
        }
        let (a, b) = (tracklets[c.from], tracklets[c.to]);
        let seen_between = self.by_vehicle[&va].iter().any(|&t| {
            let camera = context.camera[t];
            camera != context.camera[c.from]
                && camera != context.camera[c.to]
                && tracklets[t].end_ns > a.end_ns
                && tracklets[t].start_ns < b.start_ns
        });
        Some(!seen_between)
    }
}

/// σ² = a + b·gap² fitted to E[d²/2] (a 2-D Gaussian offset has E[d²] = 2σ²) by least squares, with
/// a ≥ (0.25 m)² and b ≥ 0; without growth, a alone. `None` without enough samples.
fn fit_location(samples: &[(f64, f64)], growth: bool) -> Option<(f64, f64)> {
    if samples.len() < MIN_SAMPLES {
        return None;
    }
    let y: Vec<f64> = samples.iter().map(|(d, _)| d * d / 2.0).collect();
    let x: Vec<f64> = samples.iter().map(|(_, g)| g * g).collect();
    let n = y.len() as f64;
    let (mut a, mut b) = (y.iter().sum::<f64>() / n, 0.0);
    if growth {
        let mx = x.iter().sum::<f64>() / n;
        let sxx: f64 = x.iter().map(|v| (v - mx).powi(2)).sum();
        if sxx > 0.0 {
            let sxy: f64 = x.iter().zip(&y).map(|(u, v)| (u - mx) * (v - a)).sum();
            b = (sxy / sxx).max(0.0);
            a -= b * mx;
        }
    }
    let a = a.max(0.0625);
    Some((a.sqrt(), b.sqrt()))
}

/// The candidates in (from id, to id) order, by each tracklet's rank in id order: integers, not millions of
/// string comparisons.
fn in_id_order<'c>(found: &'c [Candidate], tracklets: &[&Tracklet]) -> Vec<&'c Candidate> {
    let mut by_id: Vec<usize> = (0..tracklets.len()).collect();
    by_id.sort_by(|&a, &b| tracklets[a].tracklet_id.cmp(&tracklets[b].tracklet_id));
    let mut rank = vec![0usize; tracklets.len()];
    for (r, &i) in by_id.iter().enumerate() {
        rank[i] = r;
    }
    let mut order: Vec<&Candidate> = found.iter().collect();
    order.par_sort_unstable_by_key(|c| (rank[c.from], rank[c.to]));
    order
}

/// `Similarity::Paper`: the calibration of the paper's product, fitted to the terms of the training
/// candidates (`found` holds at least every candidate from a training tracklet) and kept in `links`.
pub fn fit_paper(
    found: &[Candidate],
    tracklets: &[&Tracklet],
    context: &Context<'_>,
    links: &mut LinkModels,
    transits: &[TransitModel],
    training: &BTreeMap<usize, u64>,
    params: &ScoreParams,
) {
    let labels = Labels::new(training);
    let order = in_id_order(found, tracklets);
    let samples: Vec<calibration::Sample> = order
        .par_iter()
        .filter_map(|c| {
            let right = labels.right(c, tracklets, context)?;
            Some(calibration::Sample {
                kind: c.kind,
                hops: c.transit.map(|k| transits[k].hops),
                log_similarity: link_terms(c, context, links.get(c.kind), transits, params).sum(),
                right,
            })
        })
        .collect();
    let fits = calibration::fit(&samples);
    for (&kind, model) in links.0.iter_mut() {
        model.paper_fits = fits.iter().filter(|f| f.kind == kind).cloned().collect();
    }
}

/// Scores every candidate with the learned `links` (and, with `Similarity::Paper`, their calibration);
/// sorted by (from id, to id).
pub fn score_links(
    found: &[Candidate],
    tracklets: &[&Tracklet],
    context: &Context<'_>,
    links: &LinkModels,
    transits: &[TransitModel],
    params: &ScoreParams,
    diagnostics: &mut Diagnostics,
) -> Vec<LinkScore> {
    let order = in_id_order(found, tracklets);
    let hops = |c: &Candidate| c.transit.map(|k| transits[k].hops);
    if params.similarity == Similarity::Paper {
        for (&kind, model) in &links.0 {
            let candidates = order.iter().filter(|c| c.kind == kind).count() as u64;
            if candidates > 0 && model.paper_fits.is_empty() {
                diagnostics.add(
                    "paper_fit_untrained",
                    candidates,
                    format!(
                        "{} links: fewer than {} training candidates; their P_link is the paper's product, uncalibrated",
                        super::kind_name(kind),
                        calibration::MIN_FIT_LINKS
                    ),
                );
            }
        }
    }
    order
        .par_iter()
        .map(|c| {
            let model = links.get(c.kind);
            let terms = link_terms(c, context, model, transits, params);
            let x = terms.sum();
            // cost = −ln P_link, computed as softplus(−z) for P_link = σ(z): exact where P_link rounds to 1.
            let cost = match params.similarity {
                Similarity::Ratio => {
                    let prior = hops(c)
                        .and_then(|h| model.hop_priors.iter().find(|p| p.hops == h))
                        .map_or(model.prior, |h| h.prior);
                    calibration::softplus(-(x + super::logit(prior)))
                }
                Similarity::Paper => match calibration::find(&model.paper_fits, c.kind, hops(c)) {
                    Some(f) => calibration::softplus(-(f.intercept + f.slope * x)),
                    None => -x,
                },
                Similarity::PaperProduct => -x,
            }
            .max(0.0);
            let (a, b) = (tracklets[c.from], tracklets[c.to]);
            LinkScore {
                from_tracklet_id: a.tracklet_id.clone(),
                to_tracklet_id: b.tracklet_id.clone(),
                from_camera_id: a.camera_id.clone(),
                to_camera_id: b.camera_id.clone(),
                kind: c.kind,
                gap_s: c.gap_s,
                terms,
                log_likelihood_ratio: x,
                p_link: (-cost).exp().max(f64::MIN_POSITIVE),
                cost,
            }
        })
        .collect()
}

/// The terms of the factors in use (`--factors`) of one candidate.
fn link_terms(
    c: &Candidate,
    context: &Context<'_>,
    model: &LinkModel,
    transits: &[TransitModel],
    params: &ScoreParams,
) -> LinkTerms {
    let time = match (c.transit, model.gap_mean_s) {
        _ if !params.uses(Factor::Time) => None,
        (Some(k), _) => Some(transit_term(c, &transits[k], context, params)),
        (None, Some(mean)) if c.kind == LinkKind::Rejoin => {
            // Exponential gap with the learned mean, truncated to [0, G], against uniform on [0, G].
            let g_max = params.rejoin_max_gap_s.max(1e-3);
            let gap = c.gap_s.clamp(0.0, g_max);
            Some(context.robust(match params.similarity {
                Similarity::Ratio => (g_max / mean).ln() - gap / mean - (-(-g_max / mean).exp()).ln_1p(),
                Similarity::Paper => -mean.ln() - gap / mean - (-(-g_max / mean).exp()).ln_1p(),
                Similarity::PaperProduct => -gap / mean,
            }))
        }
        _ => None,
    };
    let location = c.distance_m.filter(|_| params.uses(Factor::Location)).and_then(|d| {
        let (sd, growth) = (model.location_sd_m?, model.location_sd_growth_mps.unwrap_or(0.0));
        let gap = c.gap_s.max(0.0);
        let mut var = sd * sd + (growth * gap).powi(2);
        if c.kind == LinkKind::Rejoin && !c.velocity_known {
            var += (model.unknown_velocity_sd_mps.unwrap_or(0.0) * gap).powi(2);
        }
        let radius = match c.kind {
            LinkKind::Overlap => params.overlap_max_distance_m,
            _ => params.rejoin_max_distance_m,
        };
        Some(context.robust(match params.similarity {
            Similarity::Ratio => (radius * radius / (2.0 * var)).ln() - d * d / (2.0 * var),
            Similarity::Paper => -(2.0 * PI * var).ln() - d * d / (2.0 * var),
            Similarity::PaperProduct => -d * d / (2.0 * var),
        }))
    });
    let colour = match params.similarity {
        _ if !params.uses(Factor::Colour) => None,
        Similarity::Ratio => match (
            &model.colour_same,
            &model.colour_different,
            context.colour_z(c.from, c.to),
        ) {
            (Some(s), Some(d), Some(z)) => {
                Some(context.robust(log_normal(z - s.mean, s.sd * s.sd) - log_normal(z - d.mean, d.sd * d.sd)))
            }
            _ => None,
        },
        Similarity::Paper => match (&model.colour_same, context.colour_z(c.from, c.to)) {
            (Some(s), Some(z)) => Some(context.clamp(log_normal(z - s.mean, s.sd * s.sd))),
            _ => None,
        },
        Similarity::PaperProduct => context.bc(c.from, c.to).map(|bc| context.clamp(bc.ln())),
    };
    LinkTerms {
        time,
        location,
        size: params.uses(Factor::Size).then(|| context.size(c.from, c.to)).flatten(),
        class: params
            .uses(Factor::Class)
            .then(|| context.class(c.from, c.to))
            .flatten(),
        colour,
    }
}

/// The time factor of a network link: the gap under N(mean, sd² + slack²) against uniform over the window.
fn transit_term(c: &Candidate, m: &TransitModel, context: &Context<'_>, params: &ScoreParams) -> f64 {
    let var = m.sd_s.powi(2) + params.window_slack_s.powi(2);
    let z2 = (c.gap_s - m.mean_s).powi(2) / var.max(1e-9);
    let width = (m.window_s[1] - m.window_s[0]).max(1e-9);
    context.robust(match params.similarity {
        Similarity::Ratio => width.ln() - 0.5 * (2.0 * PI * var).ln() - 0.5 * z2,
        Similarity::Paper => -0.5 * (2.0 * PI * var).ln() - 0.5 * z2,
        Similarity::PaperProduct => -0.5 * z2,
    })
}
