//! The tracklet stage: each camera's detections into conservative single-camera tracklets with the
//! attributes cross-camera scoring compares (times, areas, ground positions, class votes, size, colour,
//! miss rate).
//!
//! Per camera, independently (in parallel over cameras, collected in camera order, so the output does not
//! depend on the number of threads), frame by frame:
//!
//! 1. *Predict.* Every running track is a Kalman filter on the image box, constant velocity
//!    ([`crate::kalman::ImageCv`]: centre, width, height and their rates, white acceleration), measured
//!    through the box's four edges. An edge on the image border gets a large noise, because the image may
//!    have cut the box off there: a vehicle leaving the view shrinks its box from one side, and only the
//!    other edge says where it is. The image model works for every source, calibrated or not
//!    (MOTChallenge sequences have no calibration), and the box size is part of what is compared; ground
//!    positions, where the calibration or the detections give them, are attributes of the tracklet.
//!    With [`GroundMotion`] (`--motion ground`) the centre and its velocity are on the ground plane in
//!    metres instead (the box size stays in pixels): the foot point reaches the ground through the
//!    calibration, its pixel noise through the inverse of the projection's Jacobian there. At low frame
//!    rates and under strong perspective one velocity prior in metres fits near and far targets alike,
//!    where one in pixels cannot.
//! 2. *Gate.* A detection is a candidate for a track when its box is inside the track's validation gate
//!    (squared Mahalanobis distance ≤ the chi-square quantile of `gate_probability`, 4 degrees of freedom)
//!    and, when both have colour histograms, its Bhattacharyya distance to the track's mean histogram is at
//!    most `max_colour_distance`.
//! 3. *Assign.* Gated pairs cost their negative log-likelihood: ½(d² + ln|S|) for the box (the Kalman
//!    measurement likelihood, constant dropped) plus ½(d_colour / `colour_distance_sd`)². The optimal
//!    assignment of the gated cost matrix ([`crate::assignment::assignment_with_forbidden_pairs`])
//!    pairs tracks with detections.
//! 4. *Refuse what is ambiguous.* An assigned pair is linked only when every other gated choice of the
//!    track and every other gated choice of the detection costs at least `margin_nats` more. Otherwise the
//!    track ends there and the detection begins a new tracklet: fragments are cheap (the cross-camera
//!    association rejoins them), wrong merges are not.
//! 5. *Update or coast.* Linked tracks are updated (Joseph form); a detection no track took begins a
//!    tracklet; a track that goes more than `max_missed_frames` frames without a detection ends.
//!
//! Detections' own `track_id`s (a source tracker's, or a generator's ground truth) are never read.

pub mod compact;
mod record;
mod tracker;
mod viz;

pub use record::{Tracklet, TrackletPoint, TrackletSummary};
pub use tracker::bhattacharyya_distance;

use crate::log::record::RecordKind;
use crate::log::{Diagnostic, Diagnostics};
use crate::scene::traffic::ImageArea;
use crate::scene::{BoxPx, Camera, Detection};
use crate::viz::SceneUpdate;
use rayon::prelude::*;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// Every record type of this module (the crate's registry calls it).
pub fn record_kinds() -> Vec<RecordKind> {
    vec![RecordKind::of::<Tracklet>(), RecordKind::of::<TrackletSummary>()]
}

/// Parameters of the tracklet stage (units in the names).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct TrackletParams {
    /// Power spectral density of the white acceleration driving the box centre and size, px²/s³: how fast
    /// a box may change its image velocity. Larger keeps fast-turning or perspective-accelerating targets
    /// in the gate, but widens the gate for others.
    pub process_noise_px2_per_s3: f64,
    /// Standard deviation of each edge of a detected box, px.
    pub measurement_noise_px: f64,
    /// Standard deviation of a box edge that lies on the image border, px: where the image cut the box
    /// off, the edge says little about the target's, so it is given little weight.
    pub border_edge_noise_px: f64,
    /// Standard deviation of a new track's centre velocity, px/s: how far the second detection of a
    /// tracklet may be from the first.
    pub initial_velocity_sd_px_per_s: f64,
    /// Standard deviation of a new track's rate of change of width and height, px/s.
    pub initial_size_rate_sd_px_per_s: f64,
    /// Probability that a correct detection falls inside its track's gate, in (0, 1); the gate is the
    /// chi-square quantile of it with 4 degrees of freedom (0.99: d² ≤ 13.28).
    pub gate_probability: f64,
    /// Largest Bhattacharyya distance (√(1 − BC), in [0, 1]) between a detection's histogram and its
    /// track's mean histogram for the pair to be considered.
    pub max_colour_distance: f64,
    /// Scale of the colour term of a pair's cost: the Bhattacharyya distance of the same target, as a
    /// standard deviation.
    pub colour_distance_sd: f64,
    /// Smallest margin, in nats of the pair cost, between an assigned pair and every other gated choice of
    /// its track and of its detection for the link to be made. Larger: more fragments, fewer wrong merges.
    pub margin_nats: f64,
    /// A track ends after this many consecutive frames without a detection, frames.
    pub max_missed_frames: u64,
    /// How long a finished tracklet stays on the `/viz` ground plane after its last detection, seconds.
    pub viz_lifetime_s: f64,
    /// The ground-plane motion model (`--motion ground`): when set, a track's position and velocity are on
    /// the ground in metres, measured through the camera's calibration, and only the box size stays in
    /// pixels. Absent (the default): the image-plane model. Left out of the provenance when absent, so
    /// that outputs of the image model keep their bytes.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ground: Option<GroundMotion>,
}

/// Parameters of the ground-plane motion model (units in the names). The defaults are a walking person's:
/// about 1.3 m/s in any direction, turning and stopping within a second or two.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct GroundMotion {
    /// Power spectral density of the white acceleration of the ground position, m²/s³: over a step dt the
    /// velocity's standard deviation grows by √(q·dt) (1 m²/s³: 0.7 m/s over half a second).
    pub process_noise_m2_per_s3: f64,
    /// Standard deviation of a new track's ground velocity per axis, m/s: how far a tracklet's second
    /// detection may be from its first (walkers at 1.3 m/s in any direction: 1.3/√2 ≈ 0.9 per axis).
    pub initial_velocity_sd_mps: f64,
    /// Standard deviation of the ground point beyond what the box edges' pixel noise gives through the
    /// calibration, m: where in its box a target's ground contact lies (feet apart, a vehicle's length).
    pub measurement_noise_m: f64,
}

impl Default for GroundMotion {
    fn default() -> Self {
        GroundMotion {
            process_noise_m2_per_s3: 1.0,
            initial_velocity_sd_mps: 1.0,
            measurement_noise_m: 0.15,
        }
    }
}

impl Default for TrackletParams {
    fn default() -> Self {
        TrackletParams {
            process_noise_px2_per_s3: 1000.0,
            measurement_noise_px: 3.0,
            border_edge_noise_px: 200.0,
            initial_velocity_sd_px_per_s: 200.0,
            initial_size_rate_sd_px_per_s: 50.0,
            gate_probability: 0.99,
            max_colour_distance: 0.4,
            colour_distance_sd: 0.1,
            margin_nats: 2.0,
            max_missed_frames: 3,
            viz_lifetime_s: 10.0,
            ground: None,
        }
    }
}

impl TrackletParams {
    /// Checks what the tracker cannot work with; the message names the parameter and its unit.
    pub fn validate(&self) -> Result<(), String> {
        for (name, v) in [
            ("process_noise_px2_per_s3 (px²/s³)", self.process_noise_px2_per_s3),
            ("measurement_noise_px (px)", self.measurement_noise_px),
            ("border_edge_noise_px (px)", self.border_edge_noise_px),
            ("initial_velocity_sd_px_per_s (px/s)", self.initial_velocity_sd_px_per_s),
            (
                "initial_size_rate_sd_px_per_s (px/s)",
                self.initial_size_rate_sd_px_per_s,
            ),
            ("colour_distance_sd", self.colour_distance_sd),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{name} must be a positive number, got {v}"));
            }
        }
        if !(self.gate_probability > 0.0 && self.gate_probability < 1.0) {
            return Err(format!(
                "gate_probability must lie in (0, 1), got {}",
                self.gate_probability
            ));
        }
        if !(self.max_colour_distance.is_finite() && (0.0..=1.0).contains(&self.max_colour_distance)) {
            return Err(format!(
                "max_colour_distance must lie in [0, 1], got {}",
                self.max_colour_distance
            ));
        }
        if let Some(g) = &self.ground {
            for (name, v) in [
                ("ground.process_noise_m2_per_s3 (m²/s³)", g.process_noise_m2_per_s3),
                ("ground.initial_velocity_sd_mps (m/s)", g.initial_velocity_sd_mps),
                ("ground.measurement_noise_m (m)", g.measurement_noise_m),
            ] {
                if !(v.is_finite() && v > 0.0) {
                    return Err(format!("{name} must be a positive number, got {v}"));
                }
            }
        }
        for (name, v) in [
            ("margin_nats (nats)", self.margin_nats),
            ("viz_lifetime_s (s)", self.viz_lifetime_s),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("{name} must be a number ≥ 0, got {v}"));
            }
        }
        Ok(())
    }
}

/// Number of bins of the HSV histograms the tracker compares (8 hue, 8 saturation, 8 value).
pub const HISTOGRAM_BINS: usize = 24;

/// The camera of a [`CompactDetection`]: its position in the scene's cameras, or the id of a camera the
/// scene does not list (such detections are dropped and counted).
#[derive(Clone, Debug, PartialEq)]
pub enum CameraRef {
    Known(usize),
    Unknown(Box<str>),
}

/// What the tracker reads of a [`Detection`], held without a heap allocation: the camera as an index, the
/// class label inline, the histogram as an array (only when it has [`HISTOGRAM_BINS`] bins, the only ones
/// the tracker compares; detections of other histograms count as having none, as before). The tracklets
/// command decodes `/scene/detections` straight into these.
#[derive(Clone, Debug, PartialEq)]
pub struct CompactDetection {
    pub t_ns: u64,
    pub frame: u64,
    pub camera: CameraRef,
    pub box_in_image: BoxPx,
    /// The class label's UTF-8 bytes.
    pub class: Option<smallvec::SmallVec<[u8; 16]>>,
    pub size_m: Option<[f64; 3]>,
    pub hsv_histogram: Option<[f64; HISTOGRAM_BINS]>,
    pub point_in_world_m: Option<[f64; 2]>,
}

impl CompactDetection {
    /// The tracker's view of `d`; `cameras` is [`camera_index`] of the scene's cameras.
    pub fn of(d: &Detection, cameras: &std::collections::HashMap<&str, usize>) -> Self {
        CompactDetection {
            t_ns: d.t_ns,
            frame: d.frame,
            camera: camera_ref(&d.camera_id, cameras),
            box_in_image: d.box_in_image,
            class: d.class.as_deref().map(|c| c.as_bytes().into()),
            size_m: d.size_m,
            hsv_histogram: <[f64; HISTOGRAM_BINS]>::try_from(d.hsv_histogram.as_slice()).ok(),
            point_in_world_m: d.point_in_world_m,
        }
    }

    /// The class label.
    pub fn class(&self) -> Option<&str> {
        self.class
            .as_deref()
            .map(|b| std::str::from_utf8(b).expect("class labels are stored from strings"))
    }
}

/// The scene's cameras by id, for [`CompactDetection::of`] and [`camera_ref`]. Looked up only, never
/// iterated: a hash map decides no order here. Of cameras with the same id the last counts.
pub fn camera_index(cameras: &[Camera]) -> std::collections::HashMap<&str, usize> {
    cameras
        .iter()
        .enumerate()
        .map(|(i, c)| (c.camera_id.as_str(), i))
        .collect()
}

/// The camera named `camera_id` among [`camera_index`]'s.
pub fn camera_ref(camera_id: &str, cameras: &std::collections::HashMap<&str, usize>) -> CameraRef {
    match cameras.get(camera_id) {
        Some(&c) => CameraRef::Known(c),
        None => CameraRef::Unknown(camera_id.into()),
    }
}

/// What the stage reads: the scene's cameras, their image areas (may be empty) and detections.
pub struct TrackletInput<'a> {
    pub cameras: &'a [Camera],
    pub areas: &'a [ImageArea],
    /// Detections of all cameras, any order (they are ordered by time per camera).
    pub detections: &'a [Detection],
}

/// What the stage makes.
#[derive(Clone, Debug, Default)]
pub struct TrackletOutput {
    /// Every tracklet, sorted by start time, camera (in the scene's order) and id.
    pub tracklets: Vec<Tracklet>,
    /// One per camera, in the scene's order.
    pub summaries: Vec<TrackletSummary>,
    /// The tracklets on the ground plane, one update per distinct end time, in time order.
    pub viz: Vec<(u64, SceneUpdate)>,
    /// What was dropped or could not be computed, sorted by code.
    pub diagnostics: Vec<Diagnostic>,
}

/// Runs the tracker on every camera (in parallel on rayon's pool) and collects the results in camera order.
/// Errors only on invalid parameters.
pub fn track(input: &TrackletInput<'_>, params: &TrackletParams) -> Result<TrackletOutput, String> {
    let index = camera_index(input.cameras);
    let detections: Vec<CompactDetection> = input
        .detections
        .iter()
        .map(|d| CompactDetection::of(d, &index))
        .collect();
    track_compact(input.cameras, input.areas, &detections, params)
}

/// [`track`] on detections already in the tracker's form (any order; they are ordered by time per camera).
pub fn track_compact<'a>(
    cameras: &[Camera],
    areas: &[ImageArea],
    detections: impl IntoIterator<Item = &'a CompactDetection>,
    params: &TrackletParams,
) -> Result<TrackletOutput, String> {
    let plan = plan(cameras, areas, detections, params)?;
    let results: Vec<CameraTracks> = (0..plan.cameras())
        .into_par_iter()
        .map(|c| plan.track(c, params))
        .collect();
    Ok(plan.finish(results, params))
}

/// The work of [`track_compact`], split by camera: a caller that runs the cameras itself ([`Plan::track`]
/// each, in parallel or not) and counts them, then [`Plan::finish`]es with the results in camera order, gets
/// [`track_compact`]'s output.
pub struct Plan<'a> {
    jobs: Vec<(&'a Camera, Vec<&'a CompactDetection>, Vec<&'a ImageArea>)>,
    diagnostics: Diagnostics,
    gate: f64,
}

/// One camera's tracklets, for [`Plan::finish`].
pub struct CameraTracks(tracker::CameraResult);

/// The detections and areas of each camera, sorted; detections of cameras the scene does not list are
/// counted and dropped.
pub fn plan<'a, 'd: 'a>(
    cameras: &'a [Camera],
    areas: &'a [ImageArea],
    detections: impl IntoIterator<Item = &'d CompactDetection>,
    params: &TrackletParams,
) -> Result<Plan<'a>, String> {
    params.validate()?;
    let gate = crate::kalman::chi_square_quantile(4, params.gate_probability).map_err(|e| e.to_string())?;
    let index = camera_index(cameras);
    let mut per_camera: Vec<Vec<&'a CompactDetection>> = vec![Vec::new(); cameras.len()];
    let mut diagnostics = Diagnostics::default();
    for d in detections {
        match &d.camera {
            CameraRef::Known(c) if *c < per_camera.len() => per_camera[*c].push(d),
            CameraRef::Known(c) => diagnostics.add(
                "detection_unknown_camera",
                1,
                format!(
                    "detections of a camera the scene does not list, dropped; first: camera #{c}, frame {}",
                    d.frame
                ),
            ),
            CameraRef::Unknown(camera_id) => diagnostics.add(
                "detection_unknown_camera",
                1,
                format!(
                    "detections of a camera the scene does not list, dropped; first: camera {}, frame {}",
                    camera_id, d.frame
                ),
            ),
        }
    }
    let mut by_camera: Vec<Vec<&ImageArea>> = vec![Vec::new(); cameras.len()];
    for a in areas {
        if let Some(&c) = index.get(a.camera_id.as_str()) {
            by_camera[c].push(a);
        }
    }
    for a in &mut by_camera {
        a.sort_by(|x, y| x.area_id.cmp(&y.area_id));
    }
    let jobs = cameras
        .iter()
        .zip(per_camera)
        .zip(by_camera)
        .map(|((c, d), a)| (c, d, a))
        .collect();
    Ok(Plan {
        jobs,
        diagnostics,
        gate,
    })
}

impl Plan<'_> {
    /// How many cameras there are to track.
    pub fn cameras(&self) -> usize {
        self.jobs.len()
    }

    /// Tracks camera `c` (its position in the scene's cameras).
    pub fn track(&self, c: usize, params: &TrackletParams) -> CameraTracks {
        let (camera, detections, areas) = &self.jobs[c];
        CameraTracks(tracker::track_camera(
            camera,
            detections.clone(),
            areas,
            params,
            self.gate,
        ))
    }

    /// The output of every camera's tracks, `results` in camera order.
    pub fn finish(self, results: Vec<CameraTracks>, params: &TrackletParams) -> TrackletOutput {
        let mut diagnostics = self.diagnostics;
        let mut out = TrackletOutput::default();
        let mut keyed: Vec<(u64, usize, u64, Tracklet)> = Vec::new();
        for (c, CameraTracks(r)) in results.into_iter().enumerate() {
            for (code, count, detail) in r.diagnostics {
                diagnostics.add(code, count, detail);
            }
            out.summaries.push(r.summary);
            keyed.extend(r.tracklets.into_iter().map(|(k, t)| (t.start_ns, c, k, t)));
        }
        keyed.sort_by_key(|&(start, c, k, _)| (start, c, k));
        out.tracklets = keyed.into_iter().map(|(_, _, _, t)| t).collect();
        out.viz = viz::tracklet_scene(&out.tracklets, params.viz_lifetime_s);
        out.diagnostics = diagnostics.into_sorted();
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{CameraModel, Homography};
    use nalgebra::Matrix3;

    /// A camera whose image is the ground seen from above at 20 px per metre (homography), and two
    /// walkers 1.2 m apart at 2 fps, 0.65 m per frame (1.3 m/s) in opposite directions, passing each other.
    fn walkers(frames: u64) -> (Camera, Vec<Detection>) {
        let image_from_ground = Matrix3::new(20.0, 0.0, 320.0, 0.0, 20.0, 240.0, 0.0, 0.0, 1.0);
        let camera = Camera {
            camera_id: "c".into(),
            image_width_px: 640,
            image_height_px: 480,
            frame_rate_hz: 2.0,
            model: Some(CameraModel::Homography(Homography::new(image_from_ground).unwrap())),
        };
        let mut detections = Vec::new();
        for f in 0..frames {
            for (k, y0) in [(0u64, -0.6), (1, 0.6)] {
                let x = if k == 0 {
                    -4.0 + 0.65 * f as f64
                } else {
                    4.0 - 0.65 * f as f64
                };
                let [u, v] = [320.0 + 20.0 * x, 240.0 + 20.0 * y0];
                detections.push(Detection {
                    t_ns: f * 500_000_000,
                    frame: f,
                    camera_id: "c".into(),
                    track_id: None,
                    box_in_image: BoxPx {
                        left_px: u - 8.0,
                        top_px: v - 30.0,
                        width_px: 16.0,
                        height_px: 30.0,
                    },
                    score: 1.0,
                    class: None,
                    size_m: None,
                    hsv_histogram: Vec::new(),
                    point_in_world_m: None,
                });
            }
        }
        (camera, detections)
    }

    #[test]
    fn the_ground_model_keeps_walkers_at_a_low_frame_rate_whole() {
        let (camera, detections) = walkers(12);
        let input = TrackletInput {
            cameras: std::slice::from_ref(&camera),
            areas: &[],
            detections: &detections,
        };
        let ground = TrackletParams {
            ground: Some(GroundMotion::default()),
            ..TrackletParams::default()
        };
        let out = track(&input, &ground).unwrap();
        let counts: Vec<u64> = out.tracklets.iter().map(|t| t.detection_count).collect();
        assert_eq!(counts, vec![12, 12], "{counts:?}");
        // Each tracklet stays on its own side of the street (y = ∓0.6 m).
        for t in &out.tracklets {
            let ys: Vec<f64> = t.path.iter().map(|p| p.point_in_world_m.unwrap()[1]).collect();
            assert!(ys.iter().all(|y| (y - ys[0]).abs() < 1e-6), "{ys:?}");
        }
    }

    #[test]
    fn the_image_model_leaves_no_trace_of_the_ground_model_in_its_parameters() {
        let json = serde_json::to_value(TrackletParams::default()).unwrap();
        assert!(json.get("ground").is_none(), "{json}");
        let ground = TrackletParams {
            ground: Some(GroundMotion::default()),
            ..TrackletParams::default()
        };
        assert!(serde_json::to_value(ground).unwrap()["ground"]["initial_velocity_sd_mps"].is_number());
    }

    #[test]
    fn detections_without_a_ground_point_are_counted_under_the_ground_model() {
        let (mut camera, detections) = walkers(3);
        camera.model = None;
        let input = TrackletInput {
            cameras: std::slice::from_ref(&camera),
            areas: &[],
            detections: &detections,
        };
        let params = TrackletParams {
            ground: Some(GroundMotion::default()),
            ..TrackletParams::default()
        };
        let out = track(&input, &params).unwrap();
        assert_eq!(out.tracklets.len(), 6);
        let d = out
            .diagnostics
            .iter()
            .find(|d| d.code == "detection_not_tracked_on_ground")
            .unwrap();
        assert_eq!(d.count, 6);
    }
}
