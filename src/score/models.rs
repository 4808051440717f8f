//! The models learned from the scene and the training tracklets: transit times per area pair (GPS), class
//! confusion per camera, size bias and noise per camera, P_entry / P_exit by where tracklets begin and end.
//! (Colour normalisation lives in [`super::colour`].)

use super::record::{ClassModel, EndKind, EndModel, ModelSource, SizeModel, TrackletScore, TransitModel};
use super::{Diagnostics, ScoreInput, ScoreParams};
use crate::scene::traffic::{AreaRole, ImageArea, TransitKind};
use crate::scene::{BoxPx, Camera};
use crate::tracklets::Tracklet;
use std::collections::{BTreeMap, BTreeSet};
use std::f64::consts::FRAC_PI_2;

/// An area of one camera: (camera id, area id).
type AreaKey<'a> = (&'a str, &'a str);
/// Where a network candidate may go from an exit area: (camera id, enter area id, hops).
type AreaTarget<'a> = (&'a str, &'a str, u32);

/// The scene's areas and links as the later steps look them up.
pub struct Geometry<'a> {
    /// (camera id, area id) → area.
    areas: BTreeMap<(&'a str, &'a str), &'a ImageArea>,
    /// Enter areas some link leads to, exit areas some link leaves from.
    linked_enter: BTreeSet<(&'a str, &'a str)>,
    linked_exit: BTreeSet<(&'a str, &'a str)>,
    /// (from camera, exit area) → (to camera, enter area, hops), for pairs at most `max_hops` links apart.
    pub pairs: BTreeMap<AreaKey<'a>, Vec<AreaTarget<'a>>>,
    /// Camera id → image size, px.
    image_px: BTreeMap<&'a str, [f64; 2]>,
    border_margin_px: f64,
}

impl<'a> Geometry<'a> {
    pub fn new(input: &ScoreInput<'a>, params: &ScoreParams) -> Self {
        let areas: BTreeMap<(&str, &str), &ImageArea> = input
            .areas
            .iter()
            .map(|a| ((a.camera_id.as_str(), a.area_id.as_str()), a))
            .collect();
        let mut linked_enter = BTreeSet::new();
        let mut linked_exit = BTreeSet::new();
        // One hop: each link; more hops: through a camera from its enter area to any of its linked exits.
        let mut hop: BTreeMap<(&str, &str), BTreeSet<(&str, &str)>> = BTreeMap::new();
        for l in input.area_links {
            let from = (l.from_camera_id.as_str(), l.from_area_id.as_str());
            let to = (l.to_camera_id.as_str(), l.to_area_id.as_str());
            linked_exit.insert(from);
            linked_enter.insert(to);
            hop.entry(from).or_default().insert(to);
        }
        let exits_of = |camera: &str| -> Vec<(&'a str, &'a str)> {
            input
                .area_links
                .iter()
                .filter(|l| l.from_camera_id == camera)
                .map(|l| (l.from_camera_id.as_str(), l.from_area_id.as_str()))
                .collect::<BTreeSet<_>>()
                .into_iter()
                .collect()
        };
        let mut pairs: BTreeMap<AreaKey<'a>, Vec<AreaTarget<'a>>> = BTreeMap::new();
        for &from in hop.keys() {
            let mut best: BTreeMap<(&str, &str), u32> = BTreeMap::new();
            let mut frontier: BTreeSet<(&str, &str)> = hop[&from].clone();
            for hops in 1..=params.max_hops {
                let mut next = BTreeSet::new();
                for &to in &frontier {
                    if to.0 == from.0 || best.contains_key(&to) {
                        continue;
                    }
                    best.insert(to, hops);
                    for exit in exits_of(to.0) {
                        if let Some(further) = hop.get(&exit) {
                            next.extend(further.iter().copied());
                        }
                    }
                }
                frontier = next;
            }
            pairs.insert(from, best.into_iter().map(|((c, a), h)| (c, a, h)).collect());
        }
        Geometry {
            areas,
            linked_enter,
            linked_exit,
            pairs,
            image_px: input
                .cameras
                .iter()
                .map(|c| {
                    (
                        c.camera_id.as_str(),
                        [f64::from(c.image_width_px), f64::from(c.image_height_px)],
                    )
                })
                .collect(),
            border_margin_px: params.border_margin_px,
        }
    }

    pub fn area(&self, camera: &str, area: &str) -> Option<&'a ImageArea> {
        self.areas.get(&(camera, area)).copied()
    }

    /// Where the tracklet begins (`start`) or ends in its image.
    pub fn end_kind(&self, t: &Tracklet, start: bool) -> EndKind {
        let (area, role, linked, point) = if start {
            (&t.enter_area_id, AreaRole::Enter, &self.linked_enter, t.path.first())
        } else {
            (&t.exit_area_id, AreaRole::Exit, &self.linked_exit, t.path.last())
        };
        if let Some(a) = area.as_deref() {
            if self.area(&t.camera_id, a).is_some_and(|x| x.role == role) {
                return if linked.contains(&(t.camera_id.as_str(), a)) {
                    EndKind::LinkedArea
                } else {
                    EndKind::OpenArea
                };
            }
        }
        match (point, self.image_px.get(t.camera_id.as_str())) {
            (Some(p), Some(&size)) if on_border(&p.box_in_image, size, self.border_margin_px) => EndKind::Border,
            _ => EndKind::Inside,
        }
    }
}

fn on_border(b: &BoxPx, [w, h]: [f64; 2], margin: f64) -> bool {
    b.left_px <= margin
        || b.top_px <= margin
        || b.left_px + b.width_px >= w - margin
        || b.top_px + b.height_px >= h - margin
}

/// Vehicle → its crossings of one geographic area, in time order.
type CrossingsOf = BTreeMap<u64, Vec<(u64, TransitKind)>>;

/// Transit times of every area pair within `max_hops` links, from the probes' transit events: from leaving
/// the exit area's geographic area to the next entry into the enter area's, before the vehicle is back in
/// the exit area. Sorted by (from camera, from area, to camera, to area).
pub fn learn_transits(
    input: &ScoreInput<'_>,
    geometry: &Geometry<'_>,
    params: &ScoreParams,
    diagnostics: &mut Diagnostics,
) -> Vec<TransitModel> {
    // Geographic area → vehicle → the vehicle's crossings of it in time order. A pair of areas reads the
    // vehicles that crossed both, not every vehicle: a city has thousands of area pairs and of probes.
    let mut crossings: BTreeMap<&str, CrossingsOf> = BTreeMap::new();
    for e in input.transits {
        crossings
            .entry(e.geo_area_id.as_str())
            .or_default()
            .entry(e.vehicle_id)
            .or_default()
            .push((e.t_ns, e.event));
    }
    for c in crossings.values_mut().flat_map(|by_vehicle| by_vehicle.values_mut()) {
        c.sort();
    }
    let no_crossings = CrossingsOf::new();
    let mut out = Vec::new();
    for (&(from_camera, from_area), targets) in &geometry.pairs {
        let Some(from_geo) = geometry
            .area(from_camera, from_area)
            .and_then(|a| a.geo_area_id.as_deref())
        else {
            diagnostics.add(
                "area_without_geo_area",
                1,
                format!(
                    "exit area {from_camera}/{from_area} has no geographic area: no transit time is learned from it"
                ),
            );
            continue;
        };
        for &(to_camera, to_area, hops) in targets {
            let Some(to_geo) = geometry.area(to_camera, to_area).and_then(|a| a.geo_area_id.as_deref()) else {
                diagnostics.add(
                    "area_without_geo_area",
                    1,
                    format!(
                        "enter area {to_camera}/{to_area} has no geographic area: no transit time is learned into it"
                    ),
                );
                continue;
            };
            let mut samples = Vec::new();
            let into = crossings.get(to_geo).unwrap_or(&no_crossings);
            // In vehicle order, as every sum over the samples is taken.
            for (v, from) in crossings.get(from_geo).unwrap_or(&no_crossings) {
                let Some(to) = into.get(v) else { continue };
                let leaves: Vec<u64> = from.iter().filter(|e| e.1 == TransitKind::Leave).map(|e| e.0).collect();
                let enters: Vec<u64> = to.iter().filter(|e| e.1 == TransitKind::Enter).map(|e| e.0).collect();
                for (k, &t1) in leaves.iter().enumerate() {
                    let j = enters.partition_point(|&t| t <= t1);
                    let Some(&t2) = enters.get(j) else { continue };
                    let back = from
                        .iter()
                        .any(|&(t, kind)| kind == TransitKind::Enter && t > t1 && t < t2);
                    if !back && leaves.get(k + 1).is_none_or(|&n| n > t2) {
                        samples.push((t2 - t1) as f64 * 1e-9);
                    }
                }
            }
            let (kept, outliers) = without_outliers(&samples, params.transit_outlier_mads);
            if (kept.len() as u64) < params.min_transit_samples.max(2) {
                diagnostics.add(
                    "transit_pair_few_samples",
                    1,
                    format!(
                        "{from_camera}/{from_area} → {to_camera}/{to_area}: {} probe transits, fewer than min_transit_samples; no candidates there",
                        kept.len()
                    ),
                );
                continue;
            }
            let g = gaussian(&kept);
            let half = params.window_sigmas * g.1 + params.window_slack_s;
            out.push(TransitModel {
                from_camera_id: from_camera.to_string(),
                from_area_id: from_area.to_string(),
                to_camera_id: to_camera.to_string(),
                to_area_id: to_area.to_string(),
                hops,
                mean_s: g.0,
                sd_s: g.1,
                count: kept.len() as u64,
                outliers,
                window_s: [g.0 - half, g.0 + half],
            });
        }
    }
    out
}

/// The samples within `mads` scaled median absolute deviations of the median, and how many were left out.
fn without_outliers(samples: &[f64], mads: f64) -> (Vec<f64>, u64) {
    if samples.len() < 3 {
        return (samples.to_vec(), 0);
    }
    let median = median(samples);
    let deviations: Vec<f64> = samples.iter().map(|x| (x - median).abs()).collect();
    let scale = 1.4826 * crate::score::models::median(&deviations);
    if scale <= 0.0 {
        return (samples.to_vec(), 0);
    }
    let kept: Vec<f64> = samples
        .iter()
        .copied()
        .filter(|x| (x - median).abs() <= mads * scale)
        .collect();
    let outliers = (samples.len() - kept.len()) as u64;
    (kept, outliers)
}

pub(crate) fn median(values: &[f64]) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        return 0.0;
    }
    if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    }
}

/// Mean and sample standard deviation (0 for fewer than two values).
pub(crate) fn gaussian(values: &[f64]) -> (f64, f64) {
    let n = values.len() as f64;
    if values.is_empty() {
        return (0.0, 0.0);
    }
    let mean = values.iter().sum::<f64>() / n;
    if values.len() < 2 {
        return (mean, 0.0);
    }
    let var = values.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, var.sqrt())
}

/// Each camera's class model, in the cameras' order, and the shared class list.
pub struct ClassModels {
    pub classes: Vec<String>,
    pub prior: Vec<f64>,
    /// Per camera (the scene's order): rows the true class, columns the detected one.
    pub confusion: Vec<Vec<Vec<f64>>>,
    records: Vec<ClassModel>,
}

impl ClassModels {
    pub fn records(&self) -> Vec<ClassModel> {
        let mut r = self.records.clone();
        r.sort_by(|a, b| a.camera_id.cmp(&b.camera_id));
        r
    }

    pub fn index(&self, class: &str) -> Option<usize> {
        self.classes.binary_search_by(|c| c.as_str().cmp(class)).ok()
    }

    /// The models [`records`](Self::records) wrote, for `cameras` (the scene's order): one record per camera,
    /// every one with the same classes and prior.
    pub fn from_records(records: &[ClassModel], cameras: &[Camera]) -> Result<Self, String> {
        let first = records
            .first()
            .ok_or("no argus.ClassModel record; expected one per camera")?;
        let mut confusion = Vec::with_capacity(cameras.len());
        for c in cameras {
            let r = records.iter().find(|r| r.camera_id == c.camera_id).ok_or_else(|| {
                format!(
                    "no argus.ClassModel of camera {:?}; expected one per camera",
                    c.camera_id
                )
            })?;
            let n = first.classes.len();
            if r.classes != first.classes || r.prior != first.prior {
                return Err(format!(
                    "the argus.ClassModel of camera {:?} has other classes or another prior than that of {:?}; expected one class list and prior",
                    r.camera_id, first.camera_id
                ));
            }
            if r.confusion.len() != n || r.confusion.iter().any(|row| row.len() != n) {
                return Err(format!(
                    "the argus.ClassModel of camera {:?}: expected {n} rows of {n} values",
                    r.camera_id
                ));
            }
            confusion.push(r.confusion.clone());
        }
        Ok(ClassModels {
            classes: first.classes.clone(),
            prior: first.prior.clone(),
            confusion,
            records: records.to_vec(),
        })
    }
}

/// Class confusion per camera: from the configuration, else from the training tracklets (rows the probe
/// vehicle's true class as the identities give it, each tracklet adding its vote shares), with a
/// pseudo-count in every cell. The prior of the true classes comes from the training vehicles. `labels` are
/// the class labels of every tracklet ([`class_labels`]).
pub fn learn_classes(
    labels: &BTreeSet<String>,
    tracklets: &[&Tracklet],
    training: &BTreeMap<usize, u64>,
    input: &ScoreInput<'_>,
    params: &ScoreParams,
    diagnostics: &mut Diagnostics,
) -> ClassModels {
    let mut classes: BTreeSet<String> = labels.clone();
    classes.extend(input.identities.iter().filter_map(|i| i.class.clone()));
    for c in params.confusion.values() {
        classes.extend(c.classes.iter().cloned());
    }
    let classes: Vec<String> = classes.into_iter().collect();
    let n = classes.len();
    let index = |c: &str| classes.binary_search_by(|x| x.as_str().cmp(c)).ok();
    let mut vehicle_class: BTreeMap<u64, usize> = BTreeMap::new();
    for i in input.identities {
        if let Some(k) = i.class.as_deref().and_then(index) {
            vehicle_class.entry(i.global_id).or_insert(k);
        }
    }
    let pseudo = params.confusion_pseudo_count;
    let mut prior = vec![pseudo.max(1e-3); n];
    let vehicles: BTreeSet<u64> = training.values().copied().collect();
    for v in &vehicles {
        if let Some(&k) = vehicle_class.get(v) {
            prior[k] += 1.0;
        }
    }
    normalise(&mut prior);
    let camera_index: BTreeMap<&str, usize> = input
        .cameras
        .iter()
        .enumerate()
        .map(|(i, c)| (c.camera_id.as_str(), i))
        .collect();
    let mut counts = vec![vec![vec![0.0; n]; n]; input.cameras.len()];
    let mut used = vec![0u64; input.cameras.len()];
    for (&i, v) in training {
        let t = tracklets[i];
        let (Some(&k), Some(&c)) = (vehicle_class.get(v), camera_index.get(t.camera_id.as_str())) else {
            continue;
        };
        let total: u64 = t.class_votes.values().sum();
        if total == 0 {
            continue;
        }
        for (label, votes) in &t.class_votes {
            if let Some(j) = index(label) {
                counts[c][k][j] += *votes as f64 / total as f64;
            }
        }
        used[c] += 1;
    }
    let mut confusion = Vec::with_capacity(input.cameras.len());
    let mut records = Vec::with_capacity(input.cameras.len());
    for (c, camera) in input.cameras.iter().enumerate() {
        let (rows, source, training_tracklets) = match params.confusion.get(&camera.camera_id) {
            Some(given) => {
                let mut rows = vec![vec![1e-3; n]; n];
                for (a, ca) in given.classes.iter().enumerate() {
                    for (b, cb) in given.classes.iter().enumerate() {
                        if let (Some(i), Some(j)) = (index(ca), index(cb)) {
                            rows[i][j] += given.rows[a][b];
                        }
                    }
                }
                (rows, ModelSource::Config, 0)
            }
            None => {
                if used[c] == 0 {
                    diagnostics.add(
                        "class_model_untrained",
                        1,
                        format!("camera {}: no training tracklet with a known class; its confusion is uniform (the class factor is 0)", camera.camera_id),
                    );
                }
                let rows = counts[c]
                    .iter()
                    .map(|r| r.iter().map(|v| v + pseudo.max(1e-3)).collect())
                    .collect();
                (rows, ModelSource::Training, used[c])
            }
        };
        let rows: Vec<Vec<f64>> = rows
            .into_iter()
            .map(|mut r: Vec<f64>| {
                normalise(&mut r);
                r
            })
            .collect();
        records.push(ClassModel {
            camera_id: camera.camera_id.clone(),
            source,
            classes: classes.clone(),
            confusion: rows.clone(),
            prior: prior.clone(),
            training_tracklets,
        });
        confusion.push(rows);
    }
    ClassModels {
        classes,
        prior,
        confusion,
        records,
    }
}

pub(crate) fn normalise(v: &mut [f64]) {
    let s: f64 = v.iter().sum();
    if s > 0.0 {
        v.iter_mut().for_each(|x| *x /= s);
    }
}

/// Per-camera size bias and noise (log scale), and the spread of sizes across targets.
pub struct SizeModels {
    /// Per camera (the scene's order): bias and standard deviation per axis, and training vehicles.
    pub cameras: Vec<([f64; 3], [f64; 3], u64)>,
    pub population_sd_log: [f64; 3],
}

impl SizeModels {
    pub fn records(&self, cameras: &[Camera]) -> Vec<SizeModel> {
        let mut r: Vec<SizeModel> = cameras
            .iter()
            .zip(&self.cameras)
            .map(|(c, &(bias_log, sd_log, vehicles))| SizeModel {
                camera_id: c.camera_id.clone(),
                bias_log,
                sd_log,
                population_sd_log: self.population_sd_log,
                vehicles,
            })
            .collect();
        r.sort_by(|a, b| a.camera_id.cmp(&b.camera_id));
        r
    }

    /// The models [`records`](Self::records) wrote, for `cameras` (the scene's order).
    pub fn from_records(records: &[SizeModel], cameras: &[Camera]) -> Result<Self, String> {
        let first = records
            .first()
            .ok_or("no argus.SizeModel record; expected one per camera")?;
        let cameras = cameras
            .iter()
            .map(|c| {
                records
                    .iter()
                    .find(|r| r.camera_id == c.camera_id)
                    .map(|r| (r.bias_log, r.sd_log, r.vehicles))
                    .ok_or_else(|| {
                        format!(
                            "no argus.SizeModel of camera {:?}; expected one per camera",
                            c.camera_id
                        )
                    })
            })
            .collect::<Result<_, _>>()?;
        Ok(SizeModels {
            cameras,
            population_sd_log: first.population_sd_log,
        })
    }
}

/// Smallest standard deviation of a log-size (1%), so that a perfect training sample cannot make the
/// factor infinitely sharp.
const MIN_SD_LOG: f64 = 0.01;
/// A camera's size noise when it has too few training vehicles.
const DEFAULT_SD_LOG: f64 = 0.1;

/// The class labels the tracklets' votes name.
pub fn class_labels<'t>(tracklets: impl IntoIterator<Item = &'t Tracklet>) -> BTreeSet<String> {
    let mut labels = BTreeSet::new();
    for t in tracklets {
        labels.extend(t.class_votes.keys().cloned());
    }
    labels
}

/// The size model from the training vehicles seen by at least two cameras: per vehicle and camera, its
/// longest tracklet's median log-size; a vehicle's log-size is their mean over its cameras, and a camera's
/// residuals from those means give its bias and noise. A median of n detections has variance (π/2)·σ²/n,
/// σ one detection's noise: the residuals are scaled by √(2n/π) to estimate σ.
pub fn learn_sizes(tracklets: &[&Tracklet], training: &BTreeMap<usize, u64>, cameras: &[Camera]) -> SizeModels {
    let camera_index: BTreeMap<&str, usize> = cameras
        .iter()
        .enumerate()
        .map(|(i, c)| (c.camera_id.as_str(), i))
        .collect();
    // vehicle → camera → (detections, log-size) of its longest tracklet there.
    let mut seen: BTreeMap<u64, BTreeMap<usize, (u64, [f64; 3])>> = BTreeMap::new();
    for (&i, &v) in training {
        let t = tracklets[i];
        if let (Some(s), Some(&c)) = (t.size_m, camera_index.get(t.camera_id.as_str())) {
            if s.iter().all(|x| *x > 0.0) {
                let e = seen.entry(v).or_default().entry(c).or_insert((0, [0.0; 3]));
                if t.detection_count > e.0 {
                    *e = (t.detection_count, s.map(f64::ln));
                }
            }
        }
    }
    // Per camera: residuals and their detection counts.
    let mut residuals: Vec<Vec<([f64; 3], f64)>> = vec![Vec::new(); cameras.len()];
    let mut means: [Vec<f64>; 3] = Default::default();
    for per_camera in seen.values() {
        let m = per_camera.len() as f64;
        let mean = [0, 1, 2].map(|a| per_camera.values().map(|(_, s)| s[a]).sum::<f64>() / m);
        (0..3).for_each(|a| means[a].push(mean[a]));
        if per_camera.len() < 2 {
            continue;
        }
        // The residual about the mean of m values has variance σ²(1 − 1/m): scaled back.
        let scale = (m / (m - 1.0)).sqrt();
        for (&c, &(n, s)) in per_camera {
            residuals[c].push(([0, 1, 2].map(|a| (s[a] - mean[a]) * scale), n as f64));
        }
    }
    let population_sd_log = [0, 1, 2].map(|a| gaussian(&means[a]).1.max(0.05));
    let cameras = residuals
        .iter()
        .map(|r| {
            let n = r.len() as u64;
            if n < 3 {
                return ([0.0; 3], [DEFAULT_SD_LOG; 3], n);
            }
            let bias = [0, 1, 2].map(|a| r.iter().map(|(x, _)| x[a]).sum::<f64>() / n as f64);
            let sd = [0, 1, 2].map(|a| {
                let var = r
                    .iter()
                    .map(|(x, count)| (x[a] - bias[a]).powi(2) * count / FRAC_PI_2)
                    .sum::<f64>()
                    / (n as f64 - 1.0);
                var.sqrt().max(MIN_SD_LOG)
            });
            (bias, sd, n)
        })
        .collect();
    SizeModels {
        cameras,
        population_sd_log,
    }
}

/// The variance of the median log-size of `detections` detections with per-detection noise `sd`.
pub fn median_variance(sd: f64, detections: u64) -> f64 {
    FRAC_PI_2 * sd * sd / detections.max(1) as f64
}

/// P_entry and P_exit per kind of place.
pub struct EndModels {
    pub entry: BTreeMap<EndKind, (u64, u64)>,
    pub exit: BTreeMap<EndKind, (u64, u64)>,
}

const END_KINDS: [EndKind; 4] = [EndKind::LinkedArea, EndKind::OpenArea, EndKind::Border, EndKind::Inside];

impl EndModels {
    /// Beta(1, 1)-smoothed share of firsts (lasts).
    pub fn probability(&self, start: bool, kind: EndKind) -> f64 {
        let (k, n) = if start { &self.entry } else { &self.exit }
            .get(&kind)
            .copied()
            .unwrap_or((0, 0));
        (k as f64 + 1.0) / (n as f64 + 2.0)
    }

    pub fn records(&self) -> Vec<EndModel> {
        let mut out = Vec::new();
        for (start, name, map) in [(true, "entry", &self.entry), (false, "exit", &self.exit)] {
            for kind in END_KINDS {
                let (k, n) = map.get(&kind).copied().unwrap_or((0, 0));
                out.push(EndModel {
                    end: name.into(),
                    kind,
                    probability: self.probability(start, kind),
                    firsts_or_lasts: k,
                    count: n,
                });
            }
        }
        out
    }

    /// The models [`records`](Self::records) wrote.
    pub fn from_records(records: &[EndModel]) -> Result<Self, String> {
        let mut models = EndModels {
            entry: BTreeMap::new(),
            exit: BTreeMap::new(),
        };
        for r in records {
            let map = match r.end.as_str() {
                "entry" => &mut models.entry,
                "exit" => &mut models.exit,
                other => return Err(format!("an argus.EndModel of end {other:?}; expected entry or exit")),
            };
            map.insert(r.kind, (r.firsts_or_lasts, r.count));
        }
        Ok(models)
    }
}

/// Per kind of place, how many training tracklets begin (end) there and how many of them are their
/// vehicle's first (last).
pub fn learn_ends(
    tracklets: &[&Tracklet],
    training: &BTreeMap<usize, u64>,
    geometry: &Geometry<'_>,
    _params: &ScoreParams,
) -> EndModels {
    let mut first: BTreeMap<u64, (u64, usize)> = BTreeMap::new();
    let mut last: BTreeMap<u64, (u64, usize)> = BTreeMap::new();
    for (&i, &v) in training {
        let t = tracklets[i];
        let f = first.entry(v).or_insert((t.start_ns, i));
        if (t.start_ns, i) < *f {
            *f = (t.start_ns, i);
        }
        let l = last.entry(v).or_insert((t.end_ns, i));
        if (t.end_ns, i) > *l {
            *l = (t.end_ns, i);
        }
    }
    let mut entry: BTreeMap<EndKind, (u64, u64)> = BTreeMap::new();
    let mut exit: BTreeMap<EndKind, (u64, u64)> = BTreeMap::new();
    for (&i, &v) in training {
        let t = tracklets[i];
        let e = entry.entry(geometry.end_kind(t, true)).or_default();
        e.0 += u64::from(first[&v].1 == i);
        e.1 += 1;
        let x = exit.entry(geometry.end_kind(t, false)).or_default();
        x.0 += u64::from(last[&v].1 == i);
        x.1 += 1;
    }
    EndModels { entry, exit }
}

/// Each tracklet's entry, own and exit arcs, in the order given (start, id).
pub fn tracklet_scores(
    tracklets: &[&Tracklet],
    ends: &EndModels,
    geometry: &Geometry<'_>,
    params: &ScoreParams,
) -> Vec<TrackletScore> {
    tracklets
        .iter()
        .map(|t| {
            let p_entry = ends.probability(true, geometry.end_kind(t, true));
            let p_exit = ends.probability(false, geometry.end_kind(t, false));
            let missed = t.span_frames.saturating_sub(t.detection_count) as f64;
            let miss_rate = (missed + params.miss_prior_missed)
                / (t.span_frames as f64 + params.miss_prior_missed + params.miss_prior_detected);
            TrackletScore {
                tracklet_id: t.tracklet_id.clone(),
                camera_id: t.camera_id.clone(),
                start_ns: t.start_ns,
                end_ns: t.end_ns,
                start_point_in_world_m: t.start_point_in_world_m,
                end_point_in_world_m: t.end_point_in_world_m,
                p_entry,
                p_exit,
                miss_rate,
                entry_cost: -p_entry.ln(),
                detection_cost: (miss_rate / (1.0 - miss_rate)).ln(),
                exit_cost: -p_exit.ln(),
            }
        })
        .collect()
}
