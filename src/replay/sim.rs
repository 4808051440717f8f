//! The closed loop over a recorded scene: each frame the filters predict, the controller chooses every
//! camera's setting, the simulated cameras observe the ground truth through the chosen views, the filters
//! update, tracks start and end, and the exploration grid is updated through the detector model.
//!
//! The world the cameras see: a target is observable by a camera when the scene annotates it in that
//! camera's image at that time (so the scene's occlusion and image borders apply; for a camera without
//! annotations: when it projects into the image and no configured occluder hides it) and the centre of its
//! observation (foot pixel, or box centre) lies in the chosen view. A tracked target so placed is observed:
//! its true observation (the foot pixel, or the bounding box of its projected 3-D box) plus Gaussian noise
//! of σ/z full-frame px per number. A target without a track is detected with the detector's probability
//! in its apparent height (seeded draws); a detection starts a filter at the detected foot point's ground
//! point. Targets are told apart by their ground-truth identity (no data association in the replay).
//! False alarms (a probability per look at a cell) raise the cell's existence probability through the
//! detector model; they start no track.
//!
//! A track is lost after more than `max_frames_unobserved` frames without an observation, when its target
//! leaves every camera's maximal field of view (or the scene), or when an observation's box does not
//! overlap the box expected from the prediction (IoU 0).

use crate::geometry::Projection;
use crate::kalman::{self, combined_update, contribution, Contribution, GroundCv, KalmanError, State};
use crate::replay::camera::{
    detection_probability, iou, ObservationModel, Observed, PtzCamera, Setting, TargetGeometry,
};
use crate::replay::information::{
    cell_information_with_false_alarms, existence_after_detection, existence_after_miss_with_false_alarms,
    existence_predict,
};
use crate::replay::params::{AppearanceModel, ExplorationCombine, ReplayParams, Search, Strategy, TargetModel};
use crate::replay::record::{
    Alternative, ReplayCamera, ReplayFrame, ReplayTarget, ReplayTrack, TrackStatus, TrackVisibility,
};
use crate::replay::search::{self, Decision, Look, Problem, SearchError, TargetLook, Terms};
use crate::scene::{BoxPx, Camera, GroundTruth, ImageTruth};
use crate::synth::plaza::Occluder;
use nalgebra::{Matrix4, SVector, Vector4};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use std::collections::{BTreeMap, BTreeSet};

/// The scene records the replay reads.
#[derive(Clone, Copy, Debug)]
pub struct ReplayInput<'a> {
    pub cameras: &'a [Camera],
    pub truth: &'a [GroundTruth],
    pub image_truth: &'a [ImageTruth],
}

/// The exploration grid's geometry: `columns` × `rows` square cells from the corner `origin_m`, row 0 at
/// the lowest y, cells along x within a row.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridGeometry {
    pub origin_m: [f64; 2],
    pub cell_size_m: f64,
    pub columns: usize,
    pub rows: usize,
}

impl GridGeometry {
    /// The centre of cell `k`.
    pub fn centre(&self, k: usize) -> [f64; 2] {
        let (row, column) = (k / self.columns, k % self.columns);
        [
            self.origin_m[0] + (column as f64 + 0.5) * self.cell_size_m,
            self.origin_m[1] + (row as f64 + 0.5) * self.cell_size_m,
        ]
    }
}

/// Everything the replay produced, in time order.
#[derive(Clone, Debug)]
pub struct ReplayOutput {
    pub frames: Vec<ReplayFrame>,
    pub cameras: Vec<ReplayCamera>,
    pub tracks: Vec<ReplayTrack>,
    /// Every ground-truth target at every frame: whether a camera could see it, who observed it, how large.
    pub targets: Vec<ReplayTarget>,
    pub grid: GridGeometry,
    /// The appearance rate λ of every cell, per second.
    pub cell_rates_per_s: Vec<f64>,
    /// The existence probability of every cell after each frame's observations (with per-camera filters,
    /// the mean of the cameras' own grids).
    pub existence: Vec<(u64, Vec<f64>)>,
    /// What was dropped and why: (code, count, first example), sorted by code.
    pub diagnostics: Vec<(String, u64, String)>,
}

#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    #[error("parameters: {0}")]
    Params(String),
    #[error("no camera of the scene has a calibration (the replay needs calibrated cameras)")]
    NoCalibratedCamera,
    #[error("the scene has no ground truth on the ground plane (/scene/truth)")]
    NoGroundTruth,
    #[error("frame {frame} (t = {t_ns} ns)")]
    Search { frame: u64, t_ns: u64, source: SearchError },
    #[error("frame {frame} (t = {t_ns} ns): prediction")]
    Kalman { frame: u64, t_ns: u64, source: KalmanError },
}

/// A tracked target's filter.
#[derive(Clone, Debug)]
struct Track {
    track_id: u64,
    target_id: u64,
    state: State<4>,
    frames_unobserved: u64,
}

/// One frame's true observations, per target and camera, each computed when first asked for
/// ([`PtzCamera::observation`] of the target's true point, under the target's model and as a body box).
struct TruthViews<'a> {
    now: &'a BTreeMap<u64, [f64; 2]>,
    geometry: TargetGeometry,
    body: TargetGeometry,
    /// Per target, per camera: the model's observation and the body's (one cell when they are the same
    /// geometry).
    cells: BTreeMap<u64, Vec<[std::cell::OnceCell<Option<Observed>>; 2]>>,
}

impl<'a> TruthViews<'a> {
    fn new(now: &'a BTreeMap<u64, [f64; 2]>, cameras: usize, geometry: TargetGeometry, body: TargetGeometry) -> Self {
        let cells = now
            .keys()
            .map(|&id| (id, (0..cameras).map(|_| Default::default()).collect()))
            .collect();
        TruthViews {
            now,
            geometry,
            body,
            cells,
        }
    }

    fn get(&self, cam: &PtzCamera, c: usize, target: u64, body: bool) -> Option<&Observed> {
        let (geometry, i) = if body && self.body != self.geometry {
            (&self.body, 1)
        } else {
            (&self.geometry, 0)
        };
        let point = self.now[&target];
        self.cells[&target][c][i]
            .get_or_init(|| cam.observation(&Vector4::new(point[0], point[1], 0.0, 0.0), geometry))
            .as_ref()
    }

    /// Camera c's observation of the target under the target's model.
    fn model(&self, cam: &PtzCamera, c: usize, target: u64) -> Option<&Observed> {
        self.get(cam, c, target, false)
    }

    /// Camera c's observation of the target's body box.
    fn body(&self, cam: &PtzCamera, c: usize, target: u64) -> Option<&Observed> {
        self.get(cam, c, target, true)
    }
}

/// Cameras that share a scene model: all of them (every strategy but `mi-single`), or one each.
struct Team {
    cameras: Vec<usize>,
    tracks: Vec<Track>,
    existence: Vec<f64>,
}

#[derive(Default)]
struct Diagnostics(BTreeMap<String, (u64, String)>);

impl Diagnostics {
    fn add(&mut self, code: &str, detail: impl FnOnce() -> String) {
        self.0.entry(code.to_string()).or_insert_with(|| (0, detail())).0 += 1;
    }
}

/// The grid over `extent` [x0, y0, x1, y1], or over the ground truth's extent rounded out to whole cells.
fn grid_geometry(params: &ReplayParams, truth: &[GroundTruth]) -> GridGeometry {
    let s = params.exploration.cell_size_m;
    let [x0, y0, x1, y1] = params.exploration.extent_m.unwrap_or_else(|| {
        let (mut b, mut e) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for g in truth {
            for i in 0..2 {
                b[i] = b[i].min(g.point_in_world_m[i]);
                e[i] = e[i].max(g.point_in_world_m[i]);
            }
        }
        [
            (b[0] / s).floor() * s,
            (b[1] / s).floor() * s,
            (e[0] / s).ceil() * s,
            (e[1] / s).ceil() * s,
        ]
    });
    GridGeometry {
        origin_m: [x0, y0],
        cell_size_m: s,
        columns: (((x1 - x0) / s).round() as usize).max(1),
        rows: (((y1 - y0) / s).round() as usize).max(1),
    }
}

/// The appearance rate λ of every cell, per second: uniform, from the configured map, or learned from
/// where the ground truth's targets first appear (see [`AppearanceModel`]).
fn cell_rates(params: &ReplayParams, grid: &GridGeometry, truth: &[GroundTruth]) -> Vec<f64> {
    let e = &params.exploration;
    let area = grid.cell_size_m * grid.cell_size_m;
    let n = grid.columns * grid.rows;
    let uniform = e.appearance_rate_per_m2_s * area;
    match e.appearance {
        AppearanceModel::Uniform => vec![uniform; n],
        AppearanceModel::Map => (0..n)
            .map(|k| {
                let [x, y] = grid.centre(k);
                e.rate_regions
                    .iter()
                    .find(|r| x >= r.extent_m[0] && x <= r.extent_m[2] && y >= r.extent_m[1] && y <= r.extent_m[3])
                    .map_or(uniform, |r| r.rate_per_m2_s * area)
            })
            .collect(),
        AppearanceModel::Learned => {
            let mut first: BTreeMap<u64, (u64, [f64; 2])> = BTreeMap::new();
            let (mut t0, mut t1) = (u64::MAX, 0u64);
            for g in truth {
                t0 = t0.min(g.t_ns);
                t1 = t1.max(g.t_ns);
                let entry = first.entry(g.target_id).or_insert((g.t_ns, g.point_in_world_m));
                if g.t_ns < entry.0 {
                    *entry = (g.t_ns, g.point_in_world_m);
                }
            }
            let duration_s = ((t1.saturating_sub(t0)) as f64 * 1e-9).max(1.0);
            let mut counts = vec![0.0; n];
            for (_, [x, y]) in first.values() {
                let column = ((x - grid.origin_m[0]) / grid.cell_size_m).floor();
                let row = ((y - grid.origin_m[1]) / grid.cell_size_m).floor();
                if column >= 0.0 && row >= 0.0 && (column as usize) < grid.columns && (row as usize) < grid.rows {
                    counts[row as usize * grid.columns + column as usize] += 1.0;
                }
            }
            counts.iter().map(|c| (c + uniform * duration_s) / duration_s).collect()
        }
    }
}

/// Which setting each camera takes: the controller's search (on the settings the slew limits allow),
/// or a fixed or random setting, with the decision's terms and bound.
fn decide(
    params: &ReplayParams,
    problem: &Problem,
    allowed: &[Vec<usize>],
    rng: &mut ChaCha8Rng,
    scratch: &mut search::Scratch,
) -> Result<Decision, SearchError> {
    match params.strategy {
        Strategy::Mi | Strategy::MiSingle | Strategy::MiZoomout | Strategy::AllPerCamera | Strategy::OneShared => {
            match params.search {
                Search::Greedy => search::greedy_bounded_in(problem, 20, params.limits.subset_tolerance_nats, scratch),
                Search::GreedyReference => search::greedy_reference_in(problem, 20, scratch),
                Search::Exact => search::exact_in(problem, params.limits.exact_max_joint_settings, scratch),
            }
        }
        Strategy::Wide => {
            // The widest reachable setting (setting 0 when there are no slew limits).
            let settings: Vec<usize> = allowed.iter().map(|_| 0).collect();
            search::assess_in(problem, &settings, scratch)
        }
        Strategy::Random => {
            let settings: Vec<usize> = allowed.iter().map(|a| rng.random_range(0..a.len())).collect();
            search::assess_in(problem, &settings, scratch)
        }
    }
}

/// A decision's terms under the summed eq. (10): the looks' bonus is the weighted exploration (the
/// zoom-out reward is never combined with it: `zoom-out` has no exploration term).
fn summed_terms(t: Terms, weight_exploration: f64) -> Terms {
    Terms {
        targets_nats: t.targets_nats,
        exploration_nats: t.bonus_nats / weight_exploration,
        bonus_nats: 0.0,
    }
}

/// The observation of a target by a camera under a zoom, with the noise drawn: its true value plus
/// N(0, (σ/z)²) per number.
fn noisy(values: &[f64], sd: f64, rng: &mut ChaCha8Rng) -> Vec<f64> {
    values
        .iter()
        .map(|v| v + sd * rng.sample::<f64, _>(StandardNormal))
        .collect()
}

/// A measurement's information contribution for the filter, through the camera's Jacobian (EKF).
fn observation_contribution(
    model: &ObservationModel<'_>,
    x: &SVector<f64, 4>,
    z: &[f64],
) -> Result<Contribution<4>, KalmanError> {
    match model.target.model {
        TargetModel::Point => contribution::<4, 2>(model, x, &SVector::<f64, 2>::from_column_slice(z)),
        TargetModel::Box => contribution::<4, 4>(model, x, &SVector::<f64, 4>::from_column_slice(z)),
    }
}

/// Runs the closed loop over the scene with the given parameters. Deterministic: the same input and
/// parameters give the same output.
pub fn replay(input: ReplayInput<'_>, params: &ReplayParams) -> Result<ReplayOutput, ReplayError> {
    replay_reporting(input, params, &mut |_, _| {})
}

/// [`replay`], telling `frames_done(done, total)` how many of the run's frames are decided: 0 before the
/// first, and `total` at the end (for a progress bar; it does not change what the replay does).
pub fn replay_reporting(
    input: ReplayInput<'_>,
    params: &ReplayParams,
    frames_done: &mut dyn FnMut(u64, u64),
) -> Result<ReplayOutput, ReplayError> {
    params.validate().map_err(ReplayError::Params)?;
    let mut diagnostics = Diagnostics::default();
    let mut cameras = Vec::new();
    for c in input.cameras {
        match PtzCamera::new(c, &params.camera) {
            Some(p) => cameras.push(p),
            None => diagnostics.add("camera_without_calibration", || {
                format!("camera {} has no calibration and takes no part", c.camera_id)
            }),
        }
    }
    if cameras.is_empty() {
        return Err(ReplayError::NoCalibratedCamera);
    }
    if input.truth.is_empty() {
        return Err(ReplayError::NoGroundTruth);
    }
    let camera_index: BTreeMap<&str, usize> = cameras
        .iter()
        .enumerate()
        .map(|(i, c)| (c.camera_id.as_str(), i))
        .collect();
    let occluders: Vec<Occluder> = params.occluders.iter().map(|o| o.occluder()).collect();
    let geometry = TargetGeometry::from_params(&params.detector);
    // The box of a target's body, for the overlap rule and the observed size whatever the target model.
    let body = TargetGeometry {
        model: TargetModel::Box,
        ..geometry
    };

    let mut truth_at: BTreeMap<u64, BTreeMap<u64, [f64; 2]>> = BTreeMap::new();
    for g in input.truth {
        truth_at
            .entry(g.t_ns)
            .or_default()
            .insert(g.target_id, g.point_in_world_m);
    }
    let annotated: BTreeSet<(u64, usize, u64)> = input
        .image_truth
        .iter()
        .filter_map(|r| Some((r.t_ns, *camera_index.get(r.camera_id.as_str())?, r.target_id)))
        .collect();
    // Cameras without any annotation: visibility falls back to "projects into the image and no configured
    // occluder hides it".
    let unannotated: Vec<bool> = (0..cameras.len())
        .map(|c| !annotated.iter().any(|&(_, c2, _)| c2 == c))
        .collect();
    for (cam, _) in cameras.iter().zip(&unannotated).filter(|(_, u)| **u) {
        diagnostics.add("camera_without_image_truth", || {
            format!(
                "camera {} has no /scene/image_truth: its targets count as visible wherever they project into \
                 the image and no configured occluder hides them",
                cam.camera_id
            )
        });
    }
    let limit = params.max_frames.map_or(usize::MAX, |m| m as usize);
    let times: Vec<u64> = truth_at.keys().copied().take(limit).collect();

    // The grid and what each camera's settings would detect in it; these do not change over time.
    let grid = grid_geometry(params, input.truth);
    let cell_count = grid.columns * grid.rows;
    let cell_rates_per_s = cell_rates(params, &grid, input.truth);
    let cell_looks: Vec<Vec<Vec<(usize, f64)>>> = cameras
        .iter()
        .map(|cam| {
            let seen: Vec<Option<crate::replay::camera::Observed>> = (0..cell_count)
                .map(|k| {
                    let centre = grid.centre(k);
                    if cam.occluded(centre, geometry.height_m, &occluders) {
                        return None;
                    }
                    let o = cam.observation(&Vector4::new(centre[0], centre[1], 0.0, 0.0), &geometry)?;
                    Some(o)
                })
                .collect();
            cam.settings
                .iter()
                .map(|s| {
                    let view = cam.view(s);
                    seen.iter()
                        .enumerate()
                        .filter_map(|(k, o)| {
                            let o = o.as_ref()?;
                            o.fits(&view)
                                .then(|| (k, detection_probability(o.height_px * s.zoom, &params.detector)))
                        })
                        .filter(|&(_, pd)| pd > 0.0)
                        .collect()
                })
                .collect()
        })
        .collect();
    // Those cells numbered into slots once for the run, and the decisions' buffers kept from one decision
    // to the next (search::SlotLayout, search::Scratch).
    let slot_layout = std::sync::Arc::new(search::SlotLayout::new(&cell_looks));
    let mut scratch = search::Scratch::default();

    let motion = GroundCv::new([params.tracking.process_noise_m2ps3; 2]);
    let sigma = params.camera.pixel_noise_px;
    let pf = params.detector.false_alarm_per_cell;
    let mut rng_observe = ChaCha8Rng::seed_from_u64(params.seed);
    let mut rng_control = ChaCha8Rng::seed_from_u64(params.seed);
    rng_control.set_stream(1);
    let mut rng_false = ChaCha8Rng::seed_from_u64(params.seed);
    rng_false.set_stream(2);
    let single = params.strategy.per_camera();
    let one_target = params.strategy.one_target();
    // Per camera, the tracks it has observed or started (a one-target camera counts the oldest live one).
    let mut observed_ever: Vec<BTreeSet<u64>> = vec![BTreeSet::new(); cameras.len()];
    let mut teams: Vec<Team> = if single {
        (0..cameras.len()).map(|c| vec![c]).collect::<Vec<_>>()
    } else {
        vec![(0..cameras.len()).collect()]
    }
    .into_iter()
    .map(|cams| Team {
        cameras: cams,
        tracks: Vec::new(),
        existence: vec![params.exploration.initial_existence; cell_count],
    })
    .collect();
    let (weight_exploration, zoom_out_reward) = match params.strategy {
        Strategy::MiZoomout => (0.0, params.zoom_out_reward_nats),
        _ => (params.weights.exploration, 0.0),
    };
    // The paper's eq. (10) summed over cameras: each look's cells are worth their lone information from
    // the same prior whatever the other cameras do, a constant of the look (carried as its bonus, the
    // search's cell term left empty; the logged exploration term is that bonus unweighted).
    let summed = (params.exploration.combine == ExplorationCombine::Sum && weight_exploration != 0.0)
        .then_some(weight_exploration);
    let mut current: Vec<usize> = vec![0; cameras.len()];
    let mut next_track_id = 1u64;
    let mut out = ReplayOutput {
        frames: Vec::new(),
        cameras: Vec::new(),
        tracks: Vec::new(),
        targets: Vec::new(),
        grid,
        cell_rates_per_s: cell_rates_per_s.clone(),
        existence: Vec::new(),
        diagnostics: Vec::new(),
    };
    let mut previous_t: Option<u64> = None;

    let total = times.len() as u64;
    for (frame_index, &t) in times.iter().enumerate() {
        let frame = frame_index as u64;
        frames_done(frame, total);
        let dt_s = previous_t.map_or(0.0, |p| (t - p) as f64 * 1e-9);
        previous_t = Some(t);
        for team in &mut teams {
            for track in &mut team.tracks {
                track.state = kalman::predict(&motion, &track.state, dt_s).map_err(|source| ReplayError::Kalman {
                    frame,
                    t_ns: t,
                    source,
                })?;
            }
            for (p, rate) in team.existence.iter_mut().zip(&cell_rates_per_s) {
                *p = existence_predict(*p, *rate, dt_s);
            }
        }

        // Each team decides its cameras' settings.
        let mut chosen_index = current.clone();
        let mut parts: Vec<Option<(search::CameraPart, Look)>> = vec![None; cameras.len()];
        let mut frame_record = ReplayFrame {
            t_ns: t,
            frame,
            strategy: params.strategy,
            objective: params.objective,
            search: params.search,
            targets_nats: 0.0,
            exploration_nats: 0.0,
            total_nats: 0.0,
            bound_nats: 0.0,
            loss_bound_nats: 0.0,
            evaluations: 0,
            tracks: 0,
            tracks_started: 0,
            tracks_lost: 0,
        };
        let mut visibilities: Vec<Vec<TrackVisibility>> = vec![Vec::new(); cameras.len()];
        for team in &teams {
            let allowed: Vec<Vec<usize>> = team
                .cameras
                .iter()
                .map(|&c| cameras[c].reachable(current[c], &params.camera))
                .collect();
            let looks: Vec<Vec<Look>> = team
                .cameras
                .iter()
                .zip(&allowed)
                .map(|(&c, allowed)| {
                    let cam = &cameras[c];
                    // One target per camera: the oldest live track this camera has observed (in a
                    // per-camera team, its first track).
                    let mine = team
                        .tracks
                        .iter()
                        .map(|tr| tr.track_id)
                        .filter(|id| observed_ever[c].contains(id))
                        .min();
                    let counted: Vec<bool> = team
                        .tracks
                        .iter()
                        .map(|tr| !one_target || Some(tr.track_id) == mine)
                        .collect();
                    let base: Vec<Option<_>> = team
                        .tracks
                        .iter()
                        .zip(&counted)
                        .map(|(tr, &counted)| {
                            let o = cam.observation(&tr.state.x, &geometry).filter(|_| counted)?;
                            let p_xy = tr.state.p.fixed_view::<2, 2>(0, 0).into_owned();
                            let clear = cam.unoccluded_share(
                                [tr.state.x[0], tr.state.x[1]],
                                &p_xy,
                                geometry.height_m,
                                &occluders,
                            );
                            Some((o, clear))
                        })
                        .collect();
                    allowed
                        .iter()
                        .map(|&a| {
                            let s = &cam.settings[a];
                            let view = cam.view(s);
                            let targets = base
                                .iter()
                                .enumerate()
                                .filter_map(|(i, b)| {
                                    let (o, clear) = b.as_ref()?;
                                    let spread = o.centre_spread(&team.tracks[i].state.p, sigma, s.zoom);
                                    let w = o.visibility_in(&view, &spread) * clear;
                                    (w > 1e-12).then(|| TargetLook {
                                        target: i,
                                        w,
                                        information: o.information_matrix(sigma, s.zoom),
                                    })
                                })
                                .collect();
                            let zoom_out = if s.zoom <= 1.0 { zoom_out_reward } else { 0.0 };
                            match summed {
                                None => Look {
                                    targets,
                                    cells: cell_looks[c][a].clone(),
                                    bonus_nats: zoom_out,
                                },
                                Some(w) => Look {
                                    targets,
                                    cells: Vec::new(),
                                    bonus_nats: zoom_out
                                        + w * cell_looks[c][a]
                                            .iter()
                                            .map(|&(k, pd)| {
                                                cell_information_with_false_alarms(team.existence[k], pd, pf)
                                            })
                                            .sum::<f64>(),
                                },
                            }
                        })
                        .collect()
                })
                .collect();
            let problem = Problem {
                targets: team.tracks.iter().map(|tr| tr.state.p).collect(),
                cells: team.existence.clone(),
                looks,
                objective: params.objective,
                weight_targets: params.weights.targets,
                weight_exploration: if summed.is_some() { 0.0 } else { weight_exploration },
                exact_max_cameras: params.limits.exact_max_cameras,
                false_alarm_per_cell: pf,
                layout: summed.is_none().then(|| search::LayoutUse {
                    layout: slot_layout.clone(),
                    cameras: team.cameras.clone(),
                    settings: allowed.clone(),
                }),
            };
            let mut decision = decide(params, &problem, &allowed, &mut rng_control, &mut scratch)
                .map_err(|source| ReplayError::Search { frame, t_ns: t, source })?;
            if let Some(w) = summed {
                decision.terms = summed_terms(decision.terms, w);
                for part in &mut decision.cameras {
                    part.marginal = summed_terms(part.marginal, w);
                }
            }
            frame_record.targets_nats += decision.terms.targets_nats;
            frame_record.exploration_nats += decision.terms.exploration_nats;
            frame_record.total_nats += decision.total_nats;
            frame_record.bound_nats += decision.bound_nats;
            frame_record.loss_bound_nats += decision.loss_bound_nats;
            frame_record.evaluations += decision.evaluations;
            for (i, part) in decision.cameras.iter().enumerate() {
                let c = team.cameras[i];
                let mut part = *part;
                let look = problem.looks[i][part.setting].clone();
                visibilities[c] = look
                    .targets
                    .iter()
                    .map(|l| TrackVisibility {
                        track_id: team.tracks[l.target].track_id,
                        w: l.w,
                    })
                    .collect();
                part.setting = allowed[i][part.setting];
                part.runner_up = part.runner_up.map(|(a, v)| (allowed[i][a], v));
                chosen_index[c] = part.setting;
                parts[c] = Some((part, look));
            }
        }
        current = chosen_index.clone();
        let chosen: Vec<Setting> = (0..cameras.len())
            .map(|c| cameras[c].settings[chosen_index[c]])
            .collect();

        // Who can see whom: annotated in that image (or, without annotations, projecting into the image and
        // not hidden by a configured occluder); and who is inside the chosen view.
        let now = &truth_at[&t];
        // A target's true observation in a camera (its model's, and its body box's), computed the first
        // time this frame asks for it: a function of the camera and the target's point alone, asked for
        // by the visibility, the observation, the overlap rule, the sizes and the loss rule.
        let truth_views = TruthViews::new(now, cameras.len(), geometry, body);
        let truly = |c: usize, target: u64| truth_views.model(&cameras[c], c, target);
        let visible = |c: usize, target: u64, point: [f64; 2]| {
            if unannotated[c] {
                truly(c, target).is_some_and(|o| cameras[c].full_view().contains(o.centre_px))
                    && !cameras[c].occluded(point, geometry.height_m, &occluders)
            } else {
                annotated.contains(&(t, c, target))
            }
        };
        let in_view = |c: usize, target: u64, point: [f64; 2]| {
            visible(c, target, point) && truly(c, target).is_some_and(|o| o.fits(&cameras[c].view(&chosen[c])))
        };
        let mut observed_by_camera: Vec<Vec<u64>> = vec![Vec::new(); cameras.len()];
        let mut started_by_camera: Vec<Vec<u64>> = vec![Vec::new(); cameras.len()];
        let mut observed_by_track: BTreeMap<u64, Vec<String>> = BTreeMap::new();
        let mut statuses: BTreeMap<u64, TrackStatus> = BTreeMap::new();
        // Per target: cameras that observed or detected it, and its largest apparent area (zoomed px²)
        // with its area at zoom 1.
        let mut seen_by: BTreeMap<u64, BTreeSet<usize>> = BTreeMap::new();
        let mut largest: BTreeMap<u64, (f64, f64)> = BTreeMap::new();
        let mut note_seen = |target: u64, c: usize| {
            seen_by.entry(target).or_default().insert(c);
            if let Some(b) = truth_views.body(&cameras[c], c, target).and_then(|o| o.box_px) {
                let area = (b[2] - b[0]) * (b[3] - b[1]);
                let zoomed = area * chosen[c].zoom * chosen[c].zoom;
                let entry = largest.entry(target).or_insert((zoomed, area));
                if zoomed > entry.0 {
                    *entry = (zoomed, area);
                }
            }
        };
        let model = |c: usize| ObservationModel {
            camera: &cameras[c],
            target: geometry,
            zoom: chosen[c].zoom,
            pixel_noise_px: sigma,
        };
        for team in &mut teams {
            let mut failed: Vec<u64> = Vec::new();
            for track in &mut team.tracks {
                let Some(&point) = now.get(&track.target_id) else {
                    track.frames_unobserved += 1;
                    continue;
                };
                let mut contributions = Vec::new();
                for &c in team.cameras.iter().filter(|&&c| in_view(c, track.target_id, point)) {
                    let Some(truth_obs) = truly(c, track.target_id) else {
                        continue;
                    };
                    let z = noisy(&truth_obs.values, sigma / chosen[c].zoom, &mut rng_observe);
                    // The overlap rule: the box expected from the prediction against the observed one.
                    let expected = cameras[c].observation(&track.state.x, &body).and_then(|o| o.box_px);
                    let actual = truly(c, track.target_id)
                        .and_then(|_| truth_views.body(&cameras[c], c, track.target_id))
                        .and_then(|o| o.box_px);
                    if let (Some(e), Some(a)) = (expected, actual) {
                        if iou(e, a) <= 0.0 {
                            statuses.insert(track.track_id, TrackStatus::LostNoOverlap);
                            continue;
                        }
                    }
                    match observation_contribution(&model(c), &track.state.x, &z) {
                        Ok(k) => {
                            contributions.push(k);
                            observed_by_camera[c].push(track.track_id);
                            observed_ever[c].insert(track.track_id);
                            observed_by_track
                                .entry(track.track_id)
                                .or_default()
                                .push(cameras[c].camera_id.clone());
                            note_seen(track.target_id, c);
                        }
                        Err(e) => diagnostics.add("observation_dropped", || {
                            format!("track {} in {}: {e}", track.track_id, cameras[c].camera_id)
                        }),
                    }
                }
                if contributions.is_empty() {
                    track.frames_unobserved += 1;
                    continue;
                }
                match combined_update(&track.state, &contributions) {
                    Ok(s) => {
                        track.state = s;
                        track.frames_unobserved = 0;
                    }
                    Err(e) => {
                        diagnostics.add("track_update_failed", || format!("track {}: {e}", track.track_id));
                        failed.push(track.track_id);
                    }
                }
            }
            team.tracks.retain(|tr| !failed.contains(&tr.track_id));

            // Detect targets without a track of this team.
            let tracked: BTreeSet<u64> = team.tracks.iter().map(|tr| tr.target_id).collect();
            for (&target_id, &point) in now.iter().filter(|(id, _)| !tracked.contains(id)) {
                let mut detections = Vec::new();
                for &c in team.cameras.iter().filter(|&&c| in_view(c, target_id, point)) {
                    let Some(o) = truly(c, target_id) else { continue };
                    let u: f64 = rng_observe.random();
                    if u < detection_probability(o.height_px * chosen[c].zoom, &params.detector) {
                        detections.push((c, o));
                    }
                }
                let Some((first, first_obs)) = detections.first().cloned() else {
                    continue;
                };
                // The detected foot point: the foot pixel, or the bottom centre of the box.
                let foot_px = match first_obs.box_px {
                    Some(b) => [(b[0] + b[2]) / 2.0, b[3]],
                    None => first_obs.centre_px,
                };
                let sd = sigma / chosen[first].zoom;
                let noisy_foot = noisy(&foot_px, sd, &mut rng_observe);
                let Some(ground) = cameras[first].model.ground_point([noisy_foot[0], noisy_foot[1]]) else {
                    diagnostics.add("detection_above_horizon", || {
                        format!(
                            "target {target_id} in {}: the detection's ray misses the ground",
                            cameras[first].camera_id
                        )
                    });
                    continue;
                };
                let (sp, sv) = (
                    params.tracking.initial_position_sd_m,
                    params.tracking.initial_speed_sd_mps,
                );
                let prior = State::new(
                    Vector4::new(ground[0], ground[1], 0.0, 0.0),
                    Matrix4::from_diagonal(&Vector4::new(sp * sp, sp * sp, sv * sv, sv * sv)),
                );
                let contributions: Vec<_> = detections
                    .iter()
                    .filter_map(|(c, o)| {
                        let z = noisy(&o.values, sigma / chosen[*c].zoom, &mut rng_observe);
                        observation_contribution(&model(*c), &prior.x, &z).ok()
                    })
                    .collect();
                let Ok(state) = combined_update(&prior, &contributions) else {
                    diagnostics.add("track_start_failed", || {
                        format!("target {target_id}: the first update failed")
                    });
                    continue;
                };
                let track_id = next_track_id;
                next_track_id += 1;
                for (c, _) in &detections {
                    started_by_camera[*c].push(track_id);
                    observed_ever[*c].insert(track_id);
                    observed_by_track
                        .entry(track_id)
                        .or_default()
                        .push(cameras[*c].camera_id.clone());
                    note_seen(target_id, *c);
                }
                statuses.insert(track_id, TrackStatus::Started);
                team.tracks.push(Track {
                    track_id,
                    target_id,
                    state,
                    frames_unobserved: 0,
                });
            }

            // End tracks.
            for track in &team.tracks {
                let status = match now.get(&track.target_id) {
                    None => TrackStatus::LostLeftScene,
                    Some(_)
                        if !cameras.iter().enumerate().any(|(c, cam)| {
                            truly(c, track.target_id).is_some_and(|o| cam.full_view().contains(o.centre_px))
                        }) =>
                    {
                        TrackStatus::LostLeftView
                    }
                    Some(_) if statuses.get(&track.track_id) == Some(&TrackStatus::LostNoOverlap) => {
                        TrackStatus::LostNoOverlap
                    }
                    Some(_) if track.frames_unobserved > params.tracking.max_frames_unobserved => {
                        TrackStatus::LostUnobserved
                    }
                    Some(_) => *statuses.get(&track.track_id).unwrap_or(&TrackStatus::Tracked),
                };
                statuses.insert(track.track_id, status);
            }

            // The grid learns from every look: nothing new found, or a false alarm.
            let mut miss = vec![1.0; cell_count];
            let mut looked = vec![0u32; cell_count];
            for &c in &team.cameras {
                for &(k, pd) in &cell_looks[c][chosen_index[c]] {
                    miss[k] *= 1.0 - pd;
                    looked[k] += 1;
                }
            }
            for k in 0..cell_count {
                if looked[k] == 0 {
                    continue;
                }
                let quiet = (1.0 - pf).powi(looked[k] as i32);
                let p_detect = 1.0 - miss[k] * quiet;
                let p_false = 1.0 - quiet;
                let alarm = pf > 0.0 && rng_false.random::<f64>() < p_false;
                team.existence[k] = if alarm {
                    existence_after_detection(team.existence[k], p_detect, p_false)
                } else {
                    existence_after_miss_with_false_alarms(team.existence[k], 1.0 - miss[k], p_false)
                };
            }
        }

        // Records.
        let started = statuses.values().filter(|s| **s == TrackStatus::Started).count() as u64;
        let lost = statuses
            .values()
            .filter(|s| !matches!(s, TrackStatus::Started | TrackStatus::Tracked))
            .count() as u64;
        let alive: u64 = teams.iter().map(|team| team.tracks.len() as u64).sum();
        frame_record.targets_nats += 0.0;
        frame_record.exploration_nats += 0.0;
        frame_record.tracks = alive - lost;
        frame_record.tracks_started = started;
        frame_record.tracks_lost = lost;
        out.frames.push(frame_record);
        for (c, part) in parts.into_iter().enumerate() {
            let (part, _) = part.expect("every camera is in a team");
            let cam = &cameras[c];
            let s = chosen[c];
            let view = cam.view(&s);
            out.cameras.push(ReplayCamera {
                t_ns: t,
                frame,
                camera_id: cam.camera_id.clone(),
                setting: s,
                setting_index: part.setting as u64,
                view_in_image: BoxPx {
                    left_px: view.u0,
                    top_px: view.v0,
                    width_px: view.u1 - view.u0,
                    height_px: view.v1 - view.v0,
                },
                view_on_ground_m: cam.view_on_ground(&s, params.camera.max_range_m),
                targets_nats: part.marginal.targets_nats,
                exploration_nats: part.marginal.exploration_nats,
                best_extra_gain_nats: part.best_extra_gain_nats,
                runner_up: part.runner_up.map(|(a, total_nats)| Alternative {
                    setting: cam.settings[a],
                    total_nats,
                }),
                visibility: std::mem::take(&mut visibilities[c]),
                observed_track_ids: observed_by_camera[c].clone(),
                started_track_ids: started_by_camera[c].clone(),
            });
        }
        for team in &teams {
            let owner = single.then(|| cameras[team.cameras[0]].camera_id.clone());
            for track in &team.tracks {
                let p = &track.state.p;
                let ln_det = p.determinant().max(f64::MIN_POSITIVE).ln();
                out.tracks.push(ReplayTrack {
                    t_ns: t,
                    frame,
                    track_id: track.track_id,
                    target_id: track.target_id,
                    status: statuses[&track.track_id],
                    point_in_world_m: [track.state.x[0], track.state.x[1]],
                    velocity_mps: [track.state.x[2], track.state.x[3]],
                    covariance: (0..16).map(|i| p[(i / 4, i % 4)]).collect(),
                    entropy_nats: 0.5 * (4.0 * (std::f64::consts::TAU * std::f64::consts::E).ln() + ln_det),
                    observed_by: observed_by_track.get(&track.track_id).cloned().unwrap_or_default(),
                    frames_unobserved: track.frames_unobserved,
                    camera_id: owner.clone(),
                });
            }
        }
        let this_frame = out.tracks.len() - teams.iter().map(|tm| tm.tracks.len()).sum::<usize>();
        out.tracks[this_frame..].sort_by_key(|r| r.track_id);
        for (&target_id, &point) in now {
            let viewers: Vec<String> = (0..cameras.len())
                .filter(|&c| visible(c, target_id, point))
                .map(|c| cameras[c].camera_id.clone())
                .collect();
            let tracked = teams.iter().any(|team| {
                team.tracks.iter().any(|tr| {
                    tr.target_id == target_id
                        && matches!(statuses[&tr.track_id], TrackStatus::Started | TrackStatus::Tracked)
                })
            });
            let (apparent, at_zoom_1) = largest.get(&target_id).copied().unzip();
            out.targets.push(ReplayTarget {
                t_ns: t,
                frame,
                target_id,
                point_in_world_m: point,
                visible_in: viewers,
                observed_by: seen_by
                    .get(&target_id)
                    .map(|cs| cs.iter().map(|&c| cameras[c].camera_id.clone()).collect())
                    .unwrap_or_default(),
                tracked,
                apparent_area_px2: apparent,
                area_at_zoom_1_px2: at_zoom_1,
            });
        }
        let mean: Vec<f64> = (0..cell_count)
            .map(|k| teams.iter().map(|team| team.existence[k]).sum::<f64>() / teams.len() as f64)
            .collect();
        out.existence.push((t, mean));
        for team in &mut teams {
            team.tracks
                .retain(|tr| matches!(statuses[&tr.track_id], TrackStatus::Started | TrackStatus::Tracked));
        }
    }
    frames_done(total, total);
    out.diagnostics = diagnostics
        .0
        .into_iter()
        .map(|(code, (count, detail))| (code, count, detail))
        .collect();
    Ok(out)
}
