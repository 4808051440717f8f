//! One camera's tracker: Kalman prediction of image boxes, gating, optimal assignment with an ambiguity
//! margin, and the attributes of each finished tracklet.

use super::record::{Tracklet, TrackletPoint, TrackletSummary};
use super::{CompactDetection, HISTOGRAM_BINS};
use super::{GroundMotion, TrackletParams};
use crate::assignment::assignment_with_forbidden_pairs;
use crate::geometry::Projection;
use crate::kalman::{self, ImageCv, Innovation, LinearMeasurement, LinearPrediction, State};
use crate::scene::traffic::{point_in_polygon, AreaRole, ImageArea};
use crate::scene::Camera;
use nalgebra::{Matrix2, Point3, SMatrix, SVector};
use std::collections::BTreeMap;

/// Standard deviation of the vague prior on a new track's box before its first detection, px.
const INITIAL_BOX_SD_PX: f64 = 1000.0;

/// The Bhattacharyya distance √(1 − BC) of two 24-bin HSV histograms (each group of 8 summing to 1), with
/// BC the Bhattacharyya coefficient averaged over the three groups: 0 for equal histograms, 1 for disjoint
/// ones (OpenCV's `HISTCMP_BHATTACHARYYA` on normalised histograms).
pub fn bhattacharyya_distance(a: &[f64], b: &[f64]) -> f64 {
    let bc: f64 = match (
        <&[f64; HISTOGRAM_BINS]>::try_from(a),
        <&[f64; HISTOGRAM_BINS]>::try_from(b),
    ) {
        // The square roots bin by bin (vectorised), then the same left-to-right sum: the same bits.
        (Ok(a), Ok(b)) => {
            let roots: [f64; HISTOGRAM_BINS] = std::array::from_fn(|k| (a[k] * b[k]).max(0.0).sqrt());
            roots.iter().sum::<f64>()
        }
        _ => a.iter().zip(b).map(|(p, q)| (p * q).max(0.0).sqrt()).sum::<f64>(),
    } / 3.0;
    (1.0 - bc).max(0.0).sqrt()
}

/// What one camera's run gives: tracklets with their sequence number k among those that start in the same
/// frame, the summary, and diagnostics (code, count, first detail).
pub(super) struct CameraResult {
    pub tracklets: Vec<(u64, Tracklet)>,
    pub summary: TrackletSummary,
    pub diagnostics: Vec<(&'static str, u64, String)>,
}

/// A running track.
struct Track {
    /// The estimate after the last detection, at `t_ns`.
    state: State<8>,
    t_ns: u64,
    last_frame: u64,
    /// Indices of its detections (into the camera's sorted detections).
    members: Vec<usize>,
    histogram_sum: [f64; HISTOGRAM_BINS],
    histograms: u32,
}

impl Track {
    fn mean_histogram(&self) -> Option<[f64; HISTOGRAM_BINS]> {
        (self.histograms > 0).then(|| self.histogram_sum.map(|v| v / f64::from(self.histograms)))
    }
}

/// A detection as a measurement of the box state: its four edges (left, top, right, bottom), each a
/// linear function of centre and size. An edge on the image border may be where the image cut the box
/// off, so it says little about where the target's edge is: its noise is `border_edge_noise_px` instead of
/// `measurement_noise_px`, and the filter leans on the other edges (a box leaving the image shrinks
/// without dragging the centre's velocity along).
struct EdgeModel {
    h: SMatrix<f64, 4, 8>,
    interior_var: f64,
    border_var: f64,
    width_px: f64,
    height_px: f64,
}

/// Edges closer than this to the image border count as on it, px (boxes are clipped and rounded to 0.1 px).
const BORDER_TOLERANCE_PX: f64 = 0.5;

impl EdgeModel {
    fn new(camera: &Camera, params: &TrackletParams) -> Self {
        let mut h = SMatrix::<f64, 4, 8>::zeros();
        for (row, (centre, size, sign)) in [(0, 2, -0.5), (1, 3, -0.5), (0, 2, 0.5), (1, 3, 0.5)]
            .into_iter()
            .enumerate()
        {
            h[(row, centre)] = 1.0;
            h[(row, size)] = sign;
        }
        EdgeModel {
            h,
            interior_var: params.measurement_noise_px.powi(2),
            border_var: params.border_edge_noise_px.powi(2),
            width_px: f64::from(camera.image_width_px),
            height_px: f64::from(camera.image_height_px),
        }
    }

    /// The variance of each measured edge (left, top, right, bottom): large on the image border.
    fn edge_variances(&self, z: &SVector<f64, 4>) -> SVector<f64, 4> {
        let on_border = [
            z[0] <= BORDER_TOLERANCE_PX,
            z[1] <= BORDER_TOLERANCE_PX,
            z[2] >= self.width_px - BORDER_TOLERANCE_PX,
            z[3] >= self.height_px - BORDER_TOLERANCE_PX,
        ];
        SVector::<f64, 4>::from(on_border.map(|b| if b { self.border_var } else { self.interior_var }))
    }

    /// The measured edges and the measurement model for them.
    fn of(&self, d: &CompactDetection) -> (SVector<f64, 4>, LinearMeasurement<8, 4>) {
        let z = edges(d);
        let r = SMatrix::<f64, 4, 4>::from_diagonal(&self.edge_variances(&z));
        (z, LinearMeasurement::new(self.h, r))
    }
}

/// A box's edges (left, top, right, bottom), px.
fn edges(d: &CompactDetection) -> SVector<f64, 4> {
    let b = &d.box_in_image;
    SVector::<f64, 4>::new(b.left_px, b.top_px, b.left_px + b.width_px, b.top_px + b.height_px)
}

/// The ground-plane model's measurement of a detection: its ground point (m), box width and height (px),
/// against the state `[x, y, w, h, vx, vy, vw, vh]` (H picks the first four). The noise is the edges'
/// (as in [`EdgeModel`], large on the image border) carried to these four: the foot point is the bottom
/// edge's middle, ((l + r)/2, b), and reaches the ground through the inverse of the calibration's Jacobian
/// at the ground point; `measurement_noise_m` is added on the ground. A box cut off at the bottom of the
/// image thus says little about where the target stands.
struct GroundModel {
    edges: EdgeModel,
    h: SMatrix<f64, 4, 8>,
    floor_var_m2: f64,
}

/// d(fx, fy, w, h)/d(l, t, r, b): the foot point and the box size from the edges.
const FOOT_AND_SIZE_FROM_EDGES: [[f64; 4]; 4] = [
    [0.5, 0.0, 0.5, 0.0],
    [0.0, 0.0, 0.0, 1.0],
    [-1.0, 0.0, 1.0, 0.0],
    [0.0, -1.0, 0.0, 1.0],
];

impl GroundModel {
    fn new(camera: &Camera, params: &TrackletParams, ground: &GroundMotion) -> Self {
        GroundModel {
            edges: EdgeModel::new(camera, params),
            h: ImageCv::position_matrix::<8>(),
            floor_var_m2: ground.measurement_noise_m.powi(2),
        }
    }

    /// The measurement of `d` at its ground point, with `ground_from_foot` the Jacobian d(x, y)/d(u, v) of
    /// the ground point by the foot pixel (`None`: the ground point came with the detection and has no
    /// pixel noise to carry, only the floor).
    fn of(
        &self,
        d: &CompactDetection,
        point_m: [f64; 2],
        ground_from_foot: Option<Matrix2<f64>>,
    ) -> (SVector<f64, 4>, LinearMeasurement<8, 4>) {
        let b = &d.box_in_image;
        let z = SVector::<f64, 4>::new(point_m[0], point_m[1], b.width_px, b.height_px);
        let a = SMatrix::<f64, 4, 4>::from_fn(|i, j| FOOT_AND_SIZE_FROM_EDGES[i][j]);
        let mut b_map = SMatrix::<f64, 4, 4>::identity();
        match ground_from_foot {
            Some(j) => b_map.fixed_view_mut::<2, 2>(0, 0).copy_from(&j),
            None => b_map.fixed_view_mut::<2, 2>(0, 0).fill(0.0),
        }
        let m = b_map * a;
        let mut r = m * SMatrix::<f64, 4, 4>::from_diagonal(&self.edges.edge_variances(&edges(d))) * m.transpose();
        r[(0, 0)] += self.floor_var_m2;
        r[(1, 1)] += self.floor_var_m2;
        (z, LinearMeasurement::new(self.h, crate::kalman::symmetrise(&r)))
    }
}

/// A detection's ground point and the Jacobian of the ground point by its foot pixel (see [`GroundModel::of`]);
/// `None` where it has no ground point.
type GroundPoint = Option<([f64; 2], Option<Matrix2<f64>>)>;

/// The tracker's motion space: the image box (the default) or the ground plane. One lives per camera's
/// tracker, so the variants' sizes do not matter.
#[allow(clippy::large_enum_variant)]
enum Space {
    Image(EdgeModel),
    Ground(GroundModel),
}

impl Space {
    fn h(&self) -> &SMatrix<f64, 4, 8> {
        match self {
            Space::Image(e) => &e.h,
            Space::Ground(g) => &g.h,
        }
    }
}

/// A cheap necessary condition for a pair to pass the gate, checked before its innovation is computed: for
/// every edge k, ν² = ν'S⁻¹ν ≥ ν_k² / S_kk (Cauchy–Schwarz, S positive definite), so a pair with
/// ν_k² > gate · S_kk for some edge is outside the gate whatever the other edges. S_kk = (H P Hᵀ)_kk + R_kk,
/// with H P Hᵀ's diagonal computed once per track and frame. A relative slack keeps rounding from
/// excluding a pair the full test would admit; where the diagonal is not positive the full test decides.
struct GateBound {
    z_hat: SVector<f64, 4>,
    hph_diagonal: SVector<f64, 4>,
    gate: f64,
}

/// Relative slack of [`GateBound`]: far above rounding, far below any gate that matters.
const GATE_BOUND_SLACK: f64 = 1e-9;

impl GateBound {
    fn new(h: &SMatrix<f64, 4, 8>, prior: &State<8>, gate: f64) -> Self {
        let hp = h * prior.p;
        let hph_diagonal = SVector::<f64, 4>::from_fn(|k, _| hp.row(k).dot(&h.row(k)));
        GateBound {
            z_hat: h * prior.x,
            hph_diagonal,
            gate: gate * (1.0 + GATE_BOUND_SLACK),
        }
    }

    /// True when the pair with measured edges `z` and noise `r` is surely outside the gate.
    fn excludes(&self, z: &SVector<f64, 4>, r: &SMatrix<f64, 4, 4>) -> bool {
        (0..4).any(|k| {
            let s_kk = self.hph_diagonal[k] + r[(k, k)];
            let nu = z[k] - self.z_hat[k];
            s_kk > 0.0 && s_kk.is_finite() && nu * nu > self.gate * s_kk
        })
    }
}

/// The camera's tracker: models, gate and the running tracks.
struct Tracker<'a> {
    params: &'a TrackletParams,
    gate: f64,
    motion: ImageCv,
    space: Space,
    detections: &'a [&'a CompactDetection],
    /// Per detection, in the ground space: its ground point and the Jacobian of the ground point by the
    /// foot pixel (see [`GroundModel::of`]); `None` where it has no ground point.
    ground: &'a [GroundPoint],
    /// Detections that could not be tracked (no ground point in the ground space).
    untracked: u64,
    running: Vec<Track>,
    finished: Vec<Vec<usize>>,
    summary: TrackletSummary,
    kalman_errors: u64,
    predicted: Vec<Option<State<8>>>,
    /// The frame's detections as measurements (with their noise), by position in the frame; `None` for
    /// one that cannot be measured in the tracker's space.
    measured: Vec<Option<(SVector<f64, 4>, LinearMeasurement<8, 4>)>>,
    /// The innovations of the gated pairs, by pair index (track × detections of the frame + detection).
    innovations: Vec<(usize, Innovation<8, 4>)>,
    cost: Vec<Option<f64>>,
    ended: Vec<usize>,
    taken: Vec<bool>,
    updates: Vec<(usize, usize)>,
}

impl<'a> Tracker<'a> {
    fn new(
        camera: &Camera,
        params: &'a TrackletParams,
        gate: f64,
        detections: &'a [&'a CompactDetection],
        ground: &'a [GroundPoint],
    ) -> Self {
        let q_px = params.process_noise_px2_per_s3;
        let (motion, space) = match &params.ground {
            None => (ImageCv::new([q_px; 4]), Space::Image(EdgeModel::new(camera, params))),
            Some(g) => (
                ImageCv::new([g.process_noise_m2_per_s3, g.process_noise_m2_per_s3, q_px, q_px]),
                Space::Ground(GroundModel::new(camera, params, g)),
            ),
        };
        Tracker {
            params,
            gate,
            motion,
            space,
            detections,
            ground,
            untracked: 0,
            running: Vec::new(),
            finished: Vec::new(),
            summary: TrackletSummary::default(),
            kalman_errors: 0,
            predicted: Vec::new(),
            measured: Vec::new(),
            innovations: Vec::new(),
            cost: Vec::new(),
            ended: Vec::new(),
            taken: Vec::new(),
            updates: Vec::new(),
        }
    }

    /// The measurement of detection `j` in the tracker's space; `None` when it has none there.
    fn measure(&self, j: usize) -> Option<(SVector<f64, 4>, LinearMeasurement<8, 4>)> {
        let d = self.detections[j];
        match &self.space {
            Space::Image(e) => Some(e.of(d)),
            Space::Ground(g) => {
                let (point, jacobian) = self.ground[j]?;
                Some(g.of(d, point, jacobian))
            }
        }
    }

    /// Begins a track at detection `j`: a vague prior on the position and size (centred on the detection)
    /// updated with the detection, so that edges on the image border stay uncertain. A detection that
    /// cannot be measured becomes a tracklet of its own.
    fn start(&mut self, j: usize) {
        let d = self.detections[j];
        let Some((z, measurement)) = self.measure(j) else {
            self.untracked += 1;
            self.finished.push(vec![j]);
            return;
        };
        let b = &d.box_in_image;
        let mut x = SVector::<f64, 8>::zeros();
        let v = match (&self.space, &self.params.ground) {
            (Space::Ground(_), Some(g)) => {
                (x[0], x[1]) = (z[0], z[1]);
                g.initial_velocity_sd_mps.powi(2)
            }
            _ => {
                x[0] = b.left_px + b.width_px / 2.0;
                x[1] = b.top_px + b.height_px / 2.0;
                self.params.initial_velocity_sd_px_per_s.powi(2)
            }
        };
        x[2] = b.width_px;
        x[3] = b.height_px;
        let (vague, s) = (
            INITIAL_BOX_SD_PX.powi(2),
            self.params.initial_size_rate_sd_px_per_s.powi(2),
        );
        let p = SMatrix::<f64, 8, 8>::from_diagonal(&SVector::<f64, 8>::from([vague, vague, vague, vague, v, v, s, s]));
        let prior = State::new(x, p);
        let state = match kalman::update(&measurement, &prior, &z) {
            Ok(s) => s,
            Err(_) => {
                self.kalman_errors += 1;
                prior
            }
        };
        let mut track = Track {
            state,
            t_ns: d.t_ns,
            last_frame: d.frame,
            members: vec![j],
            histogram_sum: [0.0; HISTOGRAM_BINS],
            histograms: 0,
        };
        add_histogram(&mut track, d);
        self.running.push(track);
    }

    /// Ends the tracks at the positions `ended` (sorted ascending).
    fn end(&mut self, ended: &[usize]) {
        for &i in ended.iter().rev() {
            let track = self.running.swap_remove(i);
            self.finished.push(track.members);
        }
    }

    /// One frame: the detections `frame` (indices into the camera's detections, all of one frame).
    fn step(&mut self, frame_detections: std::ops::Range<usize>) {
        let first = self.detections[frame_detections.start];
        let (frame, t_ns) = (first.frame, first.t_ns);
        // Tracks that have now missed more frames than allowed end before they are offered detections.
        let max_missed = self.params.max_missed_frames;
        let mut ended = std::mem::take(&mut self.ended);
        ended.clear();
        ended.extend(
            (0..self.running.len()).filter(|&i| frame.saturating_sub(self.running[i].last_frame + 1) > max_missed),
        );
        self.summary.ended_by_misses += ended.len() as u64;
        self.end(&ended);
        ended.clear();

        // Predictions, then every pair's innovation and cost; pairs outside the gates are forbidden.
        let (rows, cols) = (self.running.len(), frame_detections.len());
        // Buffers reused from frame to frame (taken here, put back at the end).
        let mut predicted = std::mem::take(&mut self.predicted);
        let mut innovations = std::mem::take(&mut self.innovations);
        let mut cost = std::mem::take(&mut self.cost);
        predicted.clear();
        for track in &self.running {
            let dt_s = t_ns.saturating_sub(track.t_ns) as f64 * 1e-9;
            let prior = kalman::predict(&self.motion, &track.state, dt_s).ok();
            if prior.is_none() {
                self.kalman_errors += 1;
            }
            predicted.push(prior);
        }
        innovations.clear();
        cost.clear();
        cost.resize(rows * cols, None);
        let mut measured = std::mem::take(&mut self.measured);
        measured.clear();
        measured.extend(frame_detections.clone().map(|j| self.measure(j)));
        for (i, track) in self.running.iter().enumerate() {
            let Some(prior) = &predicted[i] else { continue };
            let h = self.space.h();
            let bound = GateBound::new(h, prior, self.gate);
            let mean = track.mean_histogram();
            // H x and H P Hᵀ, shared by the track's candidates; made for the first one.
            let mut prediction = None;
            for (jj, j) in frame_detections.clone().enumerate() {
                let d = self.detections[j];
                let Some((z, measurement)) = &measured[jj] else {
                    continue;
                };
                if bound.excludes(z, &measurement.r) {
                    continue;
                }
                let prediction = prediction.get_or_insert_with(|| LinearPrediction::new(h, prior));
                let Ok(nu) = kalman::innovation_of_linear(prediction, &measurement.r, z) else {
                    self.kalman_errors += 1;
                    continue;
                };
                let d2 = nu.mahalanobis_squared();
                if d2 > self.gate {
                    continue;
                }
                let colour = match (&mean, &d.hsv_histogram) {
                    (Some(m), Some(h)) => {
                        let dc = bhattacharyya_distance(m, h);
                        if dc > self.params.max_colour_distance {
                            continue;
                        }
                        0.5 * (dc / self.params.colour_distance_sd).powi(2)
                    }
                    _ => 0.0,
                };
                cost[i * cols + jj] = Some(0.5 * (d2 + nu.ln_det_s()) + colour);
                // Pushed in increasing pair index: found again by binary search.
                innovations.push((i * cols + jj, nu));
            }
        }

        // The optimal assignment, then the margin test on each pair.
        let pairs = assignment_with_forbidden_pairs(&cost, rows, cols);
        let margin = self.params.margin_nats;
        let mut taken = std::mem::take(&mut self.taken);
        taken.clear();
        taken.resize(cols, false);
        let mut updates = std::mem::take(&mut self.updates);
        updates.clear();
        for &(i, jj) in &pairs {
            let c = cost[i * cols + jj].expect("assigned pairs are allowed");
            let rival_detection = (0..cols)
                .filter(|&k| k != jj)
                .filter_map(|k| cost[i * cols + k])
                .any(|other| other - c < margin);
            let rival_track = (0..rows)
                .filter(|&k| k != i)
                .filter_map(|k| cost[k * cols + jj])
                .any(|other| other - c < margin);
            if rival_detection || rival_track {
                self.summary.ambiguous_links_refused += 1;
                self.summary.ended_by_ambiguity += 1;
                ended.push(i);
            } else {
                taken[jj] = true;
                updates.push((i, jj));
            }
        }
        for &(i, jj) in &updates {
            let j = frame_detections.start + jj;
            let prior = predicted[i].as_ref().expect("a pair has a prediction");
            let at = innovations
                .binary_search_by_key(&(i * cols + jj), |(k, _)| *k)
                .expect("a pair has an innovation");
            let nu = &innovations[at].1;
            let track = &mut self.running[i];
            track.state = kalman::correct(prior, nu);
            track.t_ns = t_ns;
            track.last_frame = frame;
            track.members.push(j);
            add_histogram(track, self.detections[j]);
            self.summary.links += 1;
        }
        ended.sort_unstable();
        self.end(&ended);
        self.predicted = predicted;
        self.measured = measured;
        self.innovations = innovations;
        self.cost = cost;
        for (jj, j) in frame_detections.enumerate() {
            if !taken[jj] {
                self.start(j);
            }
        }
        self.ended = ended;
        self.taken = taken;
        self.updates = updates;
    }
}

fn add_histogram(track: &mut Track, d: &CompactDetection) {
    if let Some(h) = &d.hsv_histogram {
        for (s, v) in track.histogram_sum.iter_mut().zip(h) {
            *s += v;
        }
        track.histograms += 1;
    }
}

/// Tracks one camera's detections (any order; sorted here by time, stably) into tracklets.
pub(super) fn track_camera(
    camera: &Camera,
    mut detections: Vec<&CompactDetection>,
    areas: &[&ImageArea],
    params: &TrackletParams,
    gate: f64,
) -> CameraResult {
    detections.sort_by_key(|d| (d.t_ns, d.frame));
    let ground: Vec<Option<[f64; 2]>> = detections
        .iter()
        .map(|d| {
            d.point_in_world_m.or_else(|| {
                let model = camera.model.as_ref()?;
                model.ground_point(d.box_in_image.foot_point())
            })
        })
        .collect();
    // The ground space measures each ground point with the calibration's Jacobian there.
    let measured_ground: Vec<GroundPoint> = match params.ground {
        None => Vec::new(),
        Some(_) => ground
            .iter()
            .map(|g| g.map(|point| (point, camera.model.as_ref().and_then(|m| ground_from_image(m, point)))))
            .collect(),
    };
    let mut tracker = Tracker::new(camera, params, gate, &detections, &measured_ground);
    let mut start = 0;
    while start < detections.len() {
        let frame = detections[start].frame;
        let t_ns = detections[start].t_ns;
        let end = start
            + detections[start..]
                .iter()
                .take_while(|d| d.frame == frame && d.t_ns == t_ns)
                .count();
        tracker.step(start..end);
        start = end;
    }
    let running: Vec<usize> = (0..tracker.running.len()).collect();
    tracker.summary.ended_by_misses += running.len() as u64;
    tracker.end(&running);

    let mut summary = std::mem::take(&mut tracker.summary);
    let kalman_errors = tracker.kalman_errors;
    let untracked = tracker.untracked;
    let mut finished = std::mem::take(&mut tracker.finished);
    drop(tracker);
    // Members are in time order; tracklets in the order of their first detections.
    finished.sort_unstable_by_key(|members| members[0]);

    let mut diagnostics = Vec::new();
    if untracked > 0 {
        diagnostics.push((
            "detection_not_tracked_on_ground",
            untracked,
            format!(
                "detections without a ground point (no calibration, or above the horizon) under --motion ground, each kept as a tracklet of its own; first camera {}",
                camera.camera_id
            ),
        ));
    }
    let without_ground = ground.iter().filter(|g| g.is_none()).count() as u64;
    if without_ground > 0 && camera.model.is_some() {
        diagnostics.push((
            "detection_without_ground_point",
            without_ground,
            format!(
                "detections whose foot point does not reach the ground (above the horizon), kept without a ground position; first camera {}",
                camera.camera_id
            ),
        ));
    }
    if kalman_errors > 0 {
        diagnostics.push((
            "kalman_step_failed",
            kalman_errors,
            format!(
                "a prediction or innovation failed numerically; the pair was not considered; first camera {}",
                camera.camera_id
            ),
        ));
    }

    let mut tracklets = Vec::with_capacity(finished.len());
    let mut previous_start: Option<(u64, u64)> = None;
    for members in &finished {
        let first = detections[members[0]];
        let k = match previous_start {
            Some((t, k)) if t == first.t_ns => k + 1,
            _ => 0,
        };
        previous_start = Some((first.t_ns, k));
        tracklets.push((k, attributes(camera, &detections, &ground, areas, members, k)));
    }
    summary.camera_id = camera.camera_id.clone();
    summary.detections = detections.len() as u64;
    summary.tracklets = tracklets.len() as u64;
    summary.single_detection_tracklets = finished.iter().filter(|m| m.len() == 1).count() as u64;
    CameraResult {
        tracklets,
        summary,
        diagnostics,
    }
}

/// d(x, y)/d(u, v): how the ground point moves with its pixel, the inverse of the projection's Jacobian in
/// x and y at the ground point; `None` where the projection has none or it is singular (the horizon).
fn ground_from_image(model: &crate::geometry::CameraModel, point: [f64; 2]) -> Option<Matrix2<f64>> {
    let j = model.jacobian(Point3::new(point[0], point[1], 0.0))?;
    let image_from_ground: Matrix2<f64> = j.fixed_view::<2, 2>(0, 0).into_owned();
    image_from_ground
        .try_inverse()
        .filter(|m| m.iter().all(|v| v.is_finite()))
}

/// The area of `areas` containing `point`, preferring one of role `preferred`, then the first by id.
fn area_of(areas: &[&ImageArea], point: [f64; 2], preferred: AreaRole) -> Option<String> {
    let mut containing = areas.iter().filter(|a| point_in_polygon(point, &a.polygon_in_image_px));
    let first = containing.next()?;
    if first.role == preferred {
        return Some(first.area_id.clone());
    }
    Some(
        containing
            .find(|a| a.role == preferred)
            .unwrap_or(first)
            .area_id
            .clone(),
    )
}

/// The median of a non-empty list (the mean of the two middle values for an even count).
fn median(values: &mut [f64]) -> f64 {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    if n % 2 == 1 {
        values[n / 2]
    } else {
        0.5 * (values[n / 2 - 1] + values[n / 2])
    }
}

/// A finished tracklet's record.
fn attributes(
    camera: &Camera,
    detections: &[&CompactDetection],
    ground: &[Option<[f64; 2]>],
    areas: &[&ImageArea],
    members: &[usize],
    k: u64,
) -> Tracklet {
    let first = detections[members[0]];
    let last = detections[members[members.len() - 1]];
    let path: Vec<TrackletPoint> = members
        .iter()
        .map(|&j| TrackletPoint {
            t_ns: detections[j].t_ns,
            frame: detections[j].frame,
            box_in_image: detections[j].box_in_image,
            point_in_world_m: ground[j],
        })
        .collect();
    let mut class_votes: BTreeMap<String, u64> = BTreeMap::new();
    let mut sizes: [Vec<f64>; 3] = Default::default();
    let mut histogram_sum = [0.0; HISTOGRAM_BINS];
    let mut histograms = 0u32;
    for &j in members {
        let d = detections[j];
        if let Some(class) = d.class() {
            match class_votes.get_mut(class) {
                Some(n) => *n += 1,
                None => {
                    class_votes.insert(class.to_string(), 1);
                }
            }
        }
        if let Some(s) = d.size_m {
            for (axis, v) in sizes.iter_mut().zip(s) {
                axis.push(v);
            }
        }
        if let Some(h) = &d.hsv_histogram {
            for (s, v) in histogram_sum.iter_mut().zip(h) {
                *s += v;
            }
            histograms += 1;
        }
    }
    let size_m = (!sizes[0].is_empty()).then(|| sizes.each_mut().map(|axis| median(axis)));
    let mean_hsv_histogram = if histograms > 0 {
        histogram_sum.iter().map(|s| s / f64::from(histograms)).collect()
    } else {
        Vec::new()
    };
    let span_frames = last.frame - first.frame + 1;
    let detection_count = members.len() as u64;
    Tracklet {
        tracklet_id: format!("{}/{}/{k}", camera.camera_id, first.t_ns),
        camera_id: camera.camera_id.clone(),
        start_ns: first.t_ns,
        end_ns: last.t_ns,
        first_frame: first.frame,
        last_frame: last.frame,
        enter_area_id: area_of(areas, first.box_in_image.foot_point(), AreaRole::Enter),
        exit_area_id: area_of(areas, last.box_in_image.foot_point(), AreaRole::Exit),
        start_point_in_world_m: members.iter().find_map(|&j| ground[j]),
        end_point_in_world_m: members.iter().rev().find_map(|&j| ground[j]),
        path,
        class_votes,
        size_m,
        mean_hsv_histogram,
        detection_count,
        span_frames,
        miss_rate: span_frames.saturating_sub(detection_count) as f64 / span_frames as f64,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bhattacharyya_distance_of_equal_and_disjoint_histograms() {
        let mut a = [0.0; 24];
        let mut b = [0.0; 24];
        for g in 0..3 {
            a[8 * g] = 1.0;
            b[8 * g + 1] = 1.0;
        }
        assert_eq!(bhattacharyya_distance(&a, &a), 0.0);
        assert_eq!(bhattacharyya_distance(&a, &b), 1.0);
        // The 24-bin path gives the bits of the plain sum (tracklet decisions must not move).
        let c: Vec<f64> = (0..24).map(|k| ((k * 37 % 11) as f64 + 0.3) / 47.0).collect();
        let plain = |x: &[f64], y: &[f64]| {
            let bc = x.iter().zip(y).map(|(p, q)| (p * q).max(0.0).sqrt()).sum::<f64>() / 3.0;
            (1.0 - bc).max(0.0).sqrt()
        };
        assert_eq!(bhattacharyya_distance(&c, &a).to_bits(), plain(&c, &a).to_bits());
        assert_eq!(
            bhattacharyya_distance(&c, &c[..23]).to_bits(),
            plain(&c, &c[..23]).to_bits()
        );
        let flat = [0.125; 24];
        // BC of a one-hot group against a flat one is √(1/8) per group.
        assert!((bhattacharyya_distance(&a, &flat) - (1.0 - 0.125f64.sqrt()).sqrt()).abs() < 1e-12);
    }

    /// Guards the pre-gate: it may only exclude pairs that the full Mahalanobis gate excludes too.
    #[test]
    fn the_gate_bound_never_excludes_a_pair_inside_the_gate() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let camera = Camera {
            camera_id: "c".into(),
            image_width_px: 1920,
            image_height_px: 1080,
            frame_rate_hz: 6.0,
            model: None,
        };
        let edges = EdgeModel::new(&camera, &TrackletParams::default());
        let gate = 13.28;
        let (mut excluded, mut inside) = (0, 0);
        for _ in 0..20_000 {
            let a = SMatrix::<f64, 8, 8>::from_fn(|_, _| rng.random_range(-30.0..30.0));
            let p = a * a.transpose() + SMatrix::<f64, 8, 8>::identity();
            let x = SVector::<f64, 8>::from_fn(|k, _| if k < 4 { rng.random_range(50.0..900.0) } else { 0.0 });
            let prior = State::new(x, p);
            let z_hat = edges.h * x;
            let z = SVector::<f64, 4>::from_fn(|k, _| z_hat[k] + rng.random_range(-150.0..150.0));
            let r = SMatrix::<f64, 4, 4>::from_diagonal_element(9.0);
            let nu = kalman::innovation(&LinearMeasurement::new(edges.h, r), &prior, &z).unwrap();
            let bound = GateBound::new(&edges.h, &prior, gate);
            if bound.excludes(&z, &r) {
                excluded += 1;
                assert!(
                    nu.mahalanobis_squared() > gate,
                    "excluded a pair at d² = {}",
                    nu.mahalanobis_squared()
                );
            } else if nu.mahalanobis_squared() <= gate {
                inside += 1;
            }
        }
        // Both branches were exercised.
        assert!(excluded > 1000 && inside > 100, "{excluded} excluded, {inside} inside");
    }

    #[test]
    fn median_of_odd_and_even_counts() {
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&mut [4.0, 1.0, 2.0, 3.0]), 2.5);
    }
}
