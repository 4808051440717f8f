//! The town scene: vehicles on a road through far-apart cameras with traffic signals, in the NOCrossCamera
//! set-up of the max-flow paper (4 cameras, 24 minutes at 6 fps, transit times 446 ± 30 s, 177 ± 5 s and
//! 55 ± 3.9 s between consecutive cameras), with GPS probe vehicles, per-camera class confusion, 3-D sizes,
//! colour casts, misses, false alarms and fragmented tracks.
//!
//! The road is a zig-zag of straight pieces that bend at junctions; each piece has one camera beside it,
//! 25 m off the road and 10 m up, looking across so that its image spans `view_length_m` of road. Between two
//! cameras the road runs a length fixed by the transit time; a traffic signal at the junction halfway lets
//! vehicles join from and leave by a side road. A vehicle that goes on draws its transit time (from leaving
//! one camera's exit area to entering the next camera's enter area) from the pair's Gaussian and waits at the
//! signal for whatever its driving does not take, so the drawn time is exact and GPS probes can learn it back.
//!
//! Traffic starts long before the recording (a warm-up as long as the longest trip) so that every camera
//! sees steady flow from the first frame. Everything is drawn from ChaCha8 streams named by what they are
//! for (layout, arrivals per junction, each camera's appearance, each pass of a target through a camera, each
//! probe's GPS), so that the output is a function of the parameters alone, and detections and GPS fixes are
//! produced in time order by sweeps that hold only what is active, however long the scene.

pub(crate) mod appearance;

pub use appearance::{CastSpread, ColourCast, Hsv};

use crate::geometry::{look_at, CameraModel, Pinhole, Projection};
use crate::ingest::nocross::{AreasFile, CamerasFile, GeoAreaFile, CLASSES};
use crate::scene::traffic::{AreaLink, AreaRole, CrossCameraIdentity, GeoOrigin, GpsFix, ImageArea};
use crate::scene::{BoxPx, Camera, Detection};
use appearance::{draw_class, draw_colour, draw_size, histogram, noisy_histogram, normalise_rows, standard};
use nalgebra as na;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

/// Parameters of the town scene. The defaults (preset `easy`) are the paper's NOCrossCamera set-up in its
/// numbers (cameras, transit times) under easier conditions; [`TownParams::nocross_paper`] adds its conditions.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct TownParams {
    /// Seed of every random stream.
    pub seed: u64,
    /// Number of cameras along the road.
    pub cameras: u32,
    /// Length of the recording, minutes.
    pub duration_min: f64,
    /// Frame rate of every camera, frames per second.
    pub frame_rate_hz: f64,
    /// Vehicles per hour through each camera (steady state: joiners replace leavers).
    pub vehicles_per_hour: f64,
    /// Chance that a vehicle leaves the road at a junction between two cameras.
    pub leave_probability: f64,
    /// Chance of leaving at each junction in turn (after camera 1, 2, ...) in place of `leave_probability`;
    /// junctions past the list use `leave_probability`. The side road there brings as many in as leave.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub leave_probability_at: Vec<f64>,
    /// Pedestrians per hour walking through each camera's view.
    pub pedestrians_per_hour: f64,
    /// False alarms per minute per camera (short, static, never a real target).
    pub false_alarms_per_min: f64,
    /// Share of vehicles that are GPS probes.
    pub probe_fraction: f64,
    /// Time between two GPS fixes of a probe, seconds.
    pub gps_period_s: f64,
    /// Standard deviation of GPS position noise, metres, per axis.
    pub gps_noise_m: f64,
    /// Transit time between consecutive cameras, [mean, standard deviation] in seconds, for camera pairs 1→2,
    /// 2→3, ... (repeated cyclically when there are more pairs).
    pub transit_s: Vec<[f64; 2]>,
    /// Road distance between consecutive cameras' view centres, metres, for pairs 1→2, 2→3, ...; pairs past
    /// the list (all of them when it is empty) get the shortest road on which the slowest vehicle still makes
    /// the shortest likely transit (mean − 3 sd), the rest of every transit being spent at the signal.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub camera_spacing_m: Vec<f64>,
    /// Range of vehicle cruising speeds, metres per second.
    pub speed_mps: [f64; 2],
    /// Longest wait at a junction when turning in or out, seconds.
    pub turn_wait_max_s: f64,
    /// Share of vehicle classes sedan, SUV, pickup, other (normalised).
    pub vehicle_mix: [f64; 4],
    /// Every n-th camera (n, 2n, ...) is poorly calibrated; 0 for none.
    pub poor_camera_every: u32,
    /// How far each camera's colour and illumination response strays from the true colours.
    pub colour_cast: CastSpread,
    /// Detector and tracker quality of well-calibrated cameras.
    pub good: CameraQuality,
    /// Detector and tracker quality of poorly calibrated cameras.
    pub poor: CameraQuality,
    /// Image size, pixels.
    pub image_width_px: u32,
    pub image_height_px: u32,
    /// Length of road each camera's image spans, metres.
    pub view_length_m: f64,
    /// A camera's distance from the road's centre line, metres.
    pub camera_offset_m: f64,
    /// A camera's height above the road, metres.
    pub camera_height_m: f64,
    /// Length of road covered by an enter or exit area, metres.
    pub area_length_m: f64,
    /// Geographic position of the world origin, degrees.
    pub origin_latitude_deg: f64,
    pub origin_longitude_deg: f64,
}

/// How well one camera's detector and tracker work.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct CameraQuality {
    /// Class confusion as counts (normalised per row): rows the true class, columns the detected one, both
    /// in the order human, sedan, suv, pickup, other.
    pub confusion: [[f64; 5]; 5],
    /// Chance of missing a visible target in one frame.
    pub miss_probability: f64,
    /// Chance that a target's track through the camera breaks in two (a new track id).
    pub fragment_probability: f64,
    /// Chance that a pass has an occlusion of 4 to 8 frames (which also breaks the track).
    pub occlusion_probability: f64,
    /// Relative standard deviation of a detection's 3-D size.
    pub size_noise: f64,
    /// Largest relative error of the camera's scale (a calibration error, the same for all its detections).
    pub size_bias: f64,
    /// Standard deviation of each box edge, pixels.
    pub box_noise_px: f64,
    /// Mean detection score of real targets.
    pub score_mean: f64,
    /// Relative noise of each histogram bin.
    pub histogram_noise: f64,
}

impl Default for CameraQuality {
    /// A good camera: the paper's Table 1 (true sedan 414 9 5, SUV 1 103 2, pickup 11 4 62 as detected sedan,
    /// SUV, pickup), with humans and other vehicles mostly right.
    fn default() -> Self {
        CameraQuality {
            confusion: [
                [98.0, 0.0, 0.0, 0.0, 2.0],
                [0.0, 414.0, 9.0, 5.0, 0.0],
                [0.0, 1.0, 103.0, 2.0, 0.0],
                [0.0, 11.0, 4.0, 62.0, 0.0],
                [1.0, 4.0, 4.0, 4.0, 87.0],
            ],
            miss_probability: 0.05,
            fragment_probability: 0.1,
            occlusion_probability: 0.05,
            size_noise: 0.04,
            size_bias: 0.03,
            box_noise_px: 1.0,
            score_mean: 0.85,
            histogram_noise: 0.08,
        }
    }
}

impl CameraQuality {
    /// A poorly calibrated camera: classes mixed up, sizes scaled wrong and noisy, more misses.
    pub fn poor() -> Self {
        CameraQuality {
            confusion: [
                [90.0, 2.0, 0.0, 0.0, 8.0],
                [0.0, 300.0, 70.0, 45.0, 13.0],
                [0.0, 25.0, 65.0, 12.0, 4.0],
                [0.0, 20.0, 18.0, 36.0, 3.0],
                [4.0, 10.0, 10.0, 10.0, 66.0],
            ],
            miss_probability: 0.15,
            fragment_probability: 0.25,
            occlusion_probability: 0.1,
            size_noise: 0.12,
            size_bias: 0.15,
            box_noise_px: 2.5,
            score_mean: 0.7,
            histogram_noise: 0.15,
        }
    }
}

impl Default for TownParams {
    fn default() -> Self {
        TownParams {
            seed: 1,
            cameras: 4,
            duration_min: 24.0,
            frame_rate_hz: 6.0,
            vehicles_per_hour: 500.0,
            leave_probability: 0.25,
            leave_probability_at: Vec::new(),
            camera_spacing_m: Vec::new(),
            pedestrians_per_hour: 30.0,
            false_alarms_per_min: 2.0,
            probe_fraction: 0.3,
            gps_period_s: 1.0,
            gps_noise_m: 2.0,
            transit_s: vec![[446.0, 30.0], [177.0, 5.0], [55.0, 3.9]],
            speed_mps: [8.0, 14.0],
            turn_wait_max_s: 20.0,
            vehicle_mix: [0.6, 0.2, 0.14, 0.06],
            poor_camera_every: 3,
            colour_cast: CastSpread::default(),
            good: CameraQuality::default(),
            poor: CameraQuality::poor(),
            image_width_px: 1920,
            image_height_px: 1080,
            view_length_m: 80.0,
            camera_offset_m: 25.0,
            camera_height_m: 10.0,
            area_length_m: 15.0,
            origin_latitude_deg: 42.4851,
            origin_longitude_deg: -71.1926,
        }
    }
}

/// The names `argus synth town --preset` takes, the first the default.
pub const PRESETS: [&str; 2] = ["easy", "nocross-paper"];

impl TownParams {
    /// The parameters a preset starts from: `easy` (the defaults) or `nocross-paper`.
    pub fn preset(name: &str) -> Option<TownParams> {
        match name {
            "easy" => Some(TownParams::default()),
            "nocross-paper" => Some(TownParams::nocross_paper()),
            _ => None,
        }
    }

    /// The conditions of the max-flow paper's NOCrossCamera data (section 7.2), each setting from one of its
    /// statements (paraphrased); everything else is the `easy` town's.
    /// - 4 cameras, the transit times 446 ± 30 s, 177 ± 5 s, 55 ± 3.9 s, 24 minutes at 6 fps: as `easy`.
    /// - about 750 m between cameras 1 and 2, with traffic signals: `camera_spacing_m = [750]` (view
    ///   centre to view centre; the signal at the junction between them takes what driving does not of the
    ///   446 s). The paper gives no other distance: the other pairs keep the default road.
    /// - more than half of the vehicles at camera 1 never pass camera 2 (they turn off): the junction
    ///   after camera 1 takes 60 % of them off (`leave_probability_at = [0.6]`; the paper gives only the
    ///   bound, 0.6 is the first tenth above it), its side road brings as many others in.
    /// - classification is poor on every camera because the projection matrices are not accurate: every
    ///   camera is poorly calibrated (`poor_camera_every = 1`: the `poor` confusion, 70 / 61 / 47 % of
    ///   sedans / SUVs / pickups right against Table 1's 95 %, and its size scale errors, misses and
    ///   broken tracks, which an inaccurate projection also causes).
    /// - "radical" changes of colour and illumination between cameras: hue shifts of sd 30°, saturation
    ///   scales in [0.5, 1.5] and illumination gains in [0.4, 1.6] per camera (against 8°, [0.85, 1.15],
    ///   [0.75, 1.25]): a camera can see a car 4 times as bright as another does. "Radical" is the paper's
    ///   word; the figures are ours.
    pub fn nocross_paper() -> TownParams {
        TownParams {
            camera_spacing_m: vec![750.0],
            leave_probability_at: vec![0.6],
            poor_camera_every: 1,
            colour_cast: CastSpread {
                hue_shift_sd_deg: 30.0,
                saturation_scale: [0.5, 1.5],
                value_gain: [0.4, 1.6],
            },
            ..TownParams::default()
        }
    }

    /// Checks what the generator cannot work with; the message names the parameter and its unit.
    pub fn validate(&self) -> Result<(), String> {
        let positive = [
            ("duration_min (minutes)", self.duration_min),
            ("frame_rate_hz (frames per second)", self.frame_rate_hz),
            ("gps_period_s (seconds)", self.gps_period_s),
            ("view_length_m (metres)", self.view_length_m),
            ("camera_offset_m (metres)", self.camera_offset_m),
            ("camera_height_m (metres)", self.camera_height_m),
            ("area_length_m (metres)", self.area_length_m),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{name} must be a positive number, got {v}"));
            }
        }
        let non_negative = [
            ("vehicles_per_hour (vehicles per hour)", self.vehicles_per_hour),
            ("pedestrians_per_hour (pedestrians per hour)", self.pedestrians_per_hour),
            ("false_alarms_per_min (per minute)", self.false_alarms_per_min),
            ("gps_noise_m (metres)", self.gps_noise_m),
            ("turn_wait_max_s (seconds)", self.turn_wait_max_s),
        ];
        for (name, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("{name} must be a number ≥ 0, got {v}"));
            }
        }
        let mut probabilities = vec![
            ("leave_probability".to_string(), self.leave_probability),
            ("probe_fraction".to_string(), self.probe_fraction),
        ];
        for (j, &p) in self.leave_probability_at.iter().enumerate() {
            probabilities.push((format!("leave_probability_at[{j}]"), p));
        }
        for (k, &spacing) in self.camera_spacing_m.iter().enumerate() {
            if !(spacing.is_finite() && spacing > self.view_length_m) {
                return Err(format!(
                    "camera_spacing_m[{k}] (metres) must exceed view_length_m ({} m), got {spacing}",
                    self.view_length_m
                ));
            }
        }
        let cast = &self.colour_cast;
        for (name, [lo, hi]) in [
            ("colour_cast.saturation_scale", cast.saturation_scale),
            ("colour_cast.value_gain", cast.value_gain),
        ] {
            if !(lo.is_finite() && hi.is_finite() && 0.0 < lo && lo < hi) {
                return Err(format!(
                    "{name} must be [min, max] with 0 < min < max, got [{lo}, {hi}]"
                ));
            }
        }
        if !(cast.hue_shift_sd_deg.is_finite() && cast.hue_shift_sd_deg >= 0.0) {
            let v = cast.hue_shift_sd_deg;
            return Err(format!(
                "colour_cast.hue_shift_sd_deg (degrees) must be a number ≥ 0, got {v}"
            ));
        }
        for (q, name) in [(&self.good, "good"), (&self.poor, "poor")] {
            probabilities.extend([
                (format!("{name}.miss_probability"), q.miss_probability),
                (format!("{name}.fragment_probability"), q.fragment_probability),
                (format!("{name}.occlusion_probability"), q.occlusion_probability),
                (format!("{name}.score_mean"), q.score_mean),
            ]);
            for (field, v) in [
                ("size_noise", q.size_noise),
                ("size_bias", q.size_bias),
                ("histogram_noise", q.histogram_noise),
            ] {
                if !(v.is_finite() && (0.0..=0.5).contains(&v)) {
                    return Err(format!(
                        "{name}.{field} (relative) must be a number in [0, 0.5], got {v}"
                    ));
                }
            }
            if !(q.box_noise_px.is_finite() && q.box_noise_px >= 0.0) {
                let v = q.box_noise_px;
                return Err(format!("{name}.box_noise_px (pixels) must be a number ≥ 0, got {v}"));
            }
            for (r, row) in q.confusion.iter().enumerate() {
                if row.iter().any(|v| !(v.is_finite() && *v >= 0.0)) || row.iter().sum::<f64>() <= 0.0 {
                    return Err(format!(
                        "{name}.confusion row {r} ({}) must hold counts ≥ 0 with a positive sum, got {row:?}",
                        CLASSES[r]
                    ));
                }
            }
        }
        for (name, p) in probabilities {
            if !(p.is_finite() && (0.0..=1.0).contains(&p)) {
                return Err(format!("{name} must be a probability in [0, 1], got {p}"));
            }
        }
        if self.cameras == 0 || self.cameras > 100_000 {
            return Err(format!("cameras must be between 1 and 100000, got {}", self.cameras));
        }
        if self.transit_s.is_empty() {
            return Err("transit_s must list at least one [mean, sd] pair in seconds".into());
        }
        for (i, &[mean, sd]) in self.transit_s.iter().enumerate() {
            if !(mean.is_finite() && sd.is_finite() && sd >= 0.0 && mean - 3.0 * sd > 0.0) {
                return Err(format!(
                    "transit_s[{i}] = [{mean}, {sd}] s: the mean must exceed three standard deviations (both in seconds)"
                ));
            }
        }
        let [lo, hi] = self.speed_mps;
        if !(lo.is_finite() && hi.is_finite() && lo > 0.0 && lo <= hi) {
            return Err(format!(
                "speed_mps must be [min, max] m/s with 0 < min ≤ max, got {:?}",
                self.speed_mps
            ));
        }
        if self.vehicle_mix.iter().any(|v| !(v.is_finite() && *v >= 0.0)) || self.vehicle_mix.iter().sum::<f64>() <= 0.0
        {
            return Err(format!(
                "vehicle_mix (shares of sedan, suv, pickup, other) must be ≥ 0 with a positive sum, got {:?}",
                self.vehicle_mix
            ));
        }
        if self.image_width_px < 16 || self.image_height_px < 16 {
            return Err("image_width_px and image_height_px must be at least 16 pixels".into());
        }
        if self.area_length_m * 2.0 > self.view_length_m {
            return Err(format!(
                "area_length_m ({} m) must be at most half of view_length_m ({} m)",
                self.area_length_m, self.view_length_m
            ));
        }
        let frames = self.duration_min * 60.0 * self.frame_rate_hz;
        if frames * f64::from(self.cameras) > 1e10 {
            return Err("cameras × duration_min × frame_rate_hz must stay below 10^10 camera frames".into());
        }
        Ok(())
    }

    fn transit(&self, pair: usize) -> [f64; 2] {
        self.transit_s[pair % self.transit_s.len()]
    }

    /// Chance of leaving the road at junction `j` (after camera j + 1).
    fn leave(&self, j: usize) -> f64 {
        self.leave_probability_at
            .get(j)
            .copied()
            .unwrap_or(self.leave_probability)
    }

    /// Road length between the end of camera k's view and the start of camera k + 1's, metres.
    fn road_between_m(&self, k: usize) -> f64 {
        match self.camera_spacing_m.get(k) {
            Some(spacing) => spacing - self.view_length_m,
            None => {
                let [mean, sd] = self.transit(k);
                (mean - 3.0 * sd) * self.speed_mps[0]
            }
        }
    }

    fn duration_s(&self) -> f64 {
        self.duration_min * 60.0
    }

    fn frames(&self) -> u64 {
        (self.duration_s() * self.frame_rate_hz).floor() as u64
    }

    fn frame_ns(&self, frame: u64) -> u64 {
        (frame as f64 * 1e9 / self.frame_rate_hz).round() as u64
    }
}

/// Lateral position of the driving lane (right of the centre line), metres.
const LANE_M: f64 = -1.75;
/// Half width of an enter or exit area across the road, metres.
const AREA_HALF_WIDTH_M: f64 = 10.0;
/// Length of road before the first and after the last camera, and of each side road, metres.
const LEAD_M: f64 = 300.0;
/// A target counts as visible when at least this share of its box is inside the image.
pub(crate) const VISIBLE_SHARE: f64 = 0.4;
/// A tracker gives up a track after this many missed frames in a row; the target then gets a new track id.
pub(crate) const TRACK_RESET_MISSES: u32 = 4;
/// Chance that a detection's class is drawn afresh instead of repeating its track's class.
const CLASS_FLICKER: f64 = 0.1;

/// One straight piece of road.
#[derive(Clone, Debug)]
struct Piece {
    start_s: f64,
    start: [f64; 2],
    heading_rad: f64,
}

/// Where the road and the cameras are.
#[derive(Clone, Debug)]
struct Layout {
    /// Piece k holds camera k.
    pieces: Vec<Piece>,
    /// Road position where each camera's view starts (its enter edge); the view ends `view_length_m` later.
    view_start_s: Vec<f64>,
    /// Road position of the junction (and signal) after each camera but the last.
    junction_s: Vec<f64>,
    /// The far end of each junction's side road.
    side_end: Vec<[f64; 2]>,
    end_s: f64,
}

impl Layout {
    fn new(params: &TownParams) -> Layout {
        let mut rng = stream(params.seed, Stream::Layout, 0);
        let n = params.cameras as usize;
        let mut view_start_s = Vec::with_capacity(n);
        let mut junction_s = Vec::with_capacity(n.saturating_sub(1));
        let mut s = LEAD_M;
        for k in 0..n {
            view_start_s.push(s);
            s += params.view_length_m;
            if k + 1 < n {
                let length = params.road_between_m(k);
                junction_s.push(s + length / 2.0);
                s += length;
            }
        }
        let end_s = s + LEAD_M;
        let mut pieces = Vec::with_capacity(n);
        let mut start = [0.0, 0.0];
        for k in 0..n {
            let turn = rng.random_range(10f64..35.0).to_radians();
            let heading_rad = if k % 2 == 0 { turn } else { -turn };
            let start_s = if k == 0 { 0.0 } else { junction_s[k - 1] };
            if k > 0 {
                let prev: &Piece = &pieces[k - 1];
                let length = start_s - prev.start_s;
                start = [
                    prev.start[0] + length * prev.heading_rad.cos(),
                    prev.start[1] + length * prev.heading_rad.sin(),
                ];
            }
            pieces.push(Piece {
                start_s,
                start,
                heading_rad,
            });
        }
        let mut layout = Layout {
            pieces,
            view_start_s,
            junction_s,
            side_end: Vec::new(),
            end_s,
        };
        // Side roads leave to the left, square to the bisector of the bend.
        layout.side_end = (0..layout.junction_s.len())
            .map(|j| {
                let h = (layout.pieces[j].heading_rad + layout.pieces[j + 1].heading_rad) / 2.0;
                let at = layout.point(layout.junction_s[j], 0.0);
                [at[0] - LEAD_M * h.sin(), at[1] + LEAD_M * h.cos()]
            })
            .collect();
        layout
    }

    fn piece(&self, s: f64) -> &Piece {
        let i = self.pieces.partition_point(|p| p.start_s <= s).max(1) - 1;
        &self.pieces[i]
    }

    /// The point `lateral_m` left of the centre line at road position `s`.
    fn point(&self, s: f64, lateral_m: f64) -> [f64; 2] {
        let p = self.piece(s);
        let (sin, cos) = p.heading_rad.sin_cos();
        let along = s - p.start_s;
        [
            p.start[0] + along * cos - lateral_m * sin,
            p.start[1] + along * sin + lateral_m * cos,
        ]
    }
}

/// What a random stream is for; with an index, it names one ChaCha8 stream of the seed.
#[derive(Clone, Copy)]
enum Stream {
    Layout = 1,
    Appearance = 2,
    Arrivals = 3,
    Pedestrians = 4,
    FalseAlarms = 5,
    Pass = 6,
    Probe = 7,
}

fn stream(seed: u64, kind: Stream, index: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(((kind as u64) << 56) | (index & ((1 << 56) - 1)));
    rng
}

/// A moving target: a vehicle on the road or a pedestrian on a pavement.
#[derive(Clone, Debug)]
struct Target {
    /// Global id, 1-based, in order of first appearance.
    id: u64,
    class: usize,
    size_m: [f64; 3],
    colour: Hsv,
    /// Phase of its GPS fixes within the period, nanoseconds, when it is a probe.
    gps_phase_ns: Option<u64>,
    /// Timed positions (seconds, world metres); straight lines at constant speed between them.
    knots: Vec<(f64, [f64; 2])>,
    /// Cameras it passes: camera index and the times it is on that camera's stretch of road (with a margin).
    passes: Vec<(usize, f64, f64)>,
}

impl Target {
    fn first_s(&self) -> f64 {
        self.knots[0].0
    }

    fn last_s(&self) -> f64 {
        self.knots[self.knots.len() - 1].0
    }

    /// Position and heading at time `t_s` (clamped to the path).
    fn at(&self, t_s: f64) -> ([f64; 2], f64) {
        let k = &self.knots;
        let i = k.partition_point(|(t, _)| *t <= t_s).clamp(1, k.len() - 1);
        let ((t0, p0), (t1, p1)) = (k[i - 1], k[i]);
        let u = if t1 > t0 {
            ((t_s - t0) / (t1 - t0)).clamp(0.0, 1.0)
        } else {
            1.0
        };
        let p = [p0[0] + u * (p1[0] - p0[0]), p0[1] + u * (p1[1] - p0[1])];
        // Heading from the segment, or the next moving one while standing at a signal.
        let heading = k[i - 1..]
            .windows(2)
            .map(|w| [w[1].1[0] - w[0].1[0], w[1].1[1] - w[0].1[1]])
            .find(|d| d[0].hypot(d[1]) > 1e-9)
            .map_or(0.0, |d| d[1].atan2(d[0]));
        (p, heading)
    }
}

/// The generated town: layout, cameras and targets. Detections and GPS fixes are produced on demand, in time
/// order, by [`Town::detections`] and [`Town::gps`].
pub struct Town {
    params: TownParams,
    layout: Layout,
    cameras: Vec<Camera>,
    pinholes: Vec<Pinhole>,
    looks: Vec<CameraLook>,
    targets: Vec<Target>,
    origin: GeoOrigin,
}

/// How one camera renders targets.
#[derive(Clone, Debug)]
struct CameraLook {
    poor: bool,
    confusion: [[f64; 5]; 5],
    cast: ColourCast,
    size_scale: f64,
}

/// A pinhole camera without distortion. Built from its JSON form so that fields the model gains with a
/// `#[serde(default)]` (such as distortion coefficients) take their defaults here without an edit.
pub fn ideal_pinhole(
    focal_px: f64,
    principal_px: [f64; 2],
    position_in_world_m: [f64; 3],
    world_from_camera_xyzw: [f64; 4],
) -> Pinhole {
    serde_json::from_value(serde_json::json!({
        "fx_px": focal_px,
        "fy_px": focal_px,
        "cx_px": principal_px[0],
        "cy_px": principal_px[1],
        "position_in_world_m": position_in_world_m,
        "world_from_camera_xyzw": world_from_camera_xyzw,
    }))
    .expect("a pinhole's fields decode")
}

/// Draws the town. Pure: the same parameters give the same town.
pub fn generate(params: &TownParams) -> Town {
    let layout = Layout::new(params);
    let n = params.cameras as usize;
    let (w, h) = (f64::from(params.image_width_px), f64::from(params.image_height_px));
    let mut cameras = Vec::with_capacity(n);
    let mut pinholes = Vec::with_capacity(n);
    let mut looks = Vec::with_capacity(n);
    for k in 0..n {
        let centre_s = layout.view_start_s[k] + params.view_length_m / 2.0;
        let [ex, ey] = layout.point(centre_s, params.camera_offset_m);
        let [tx, ty] = layout.point(centre_s, 0.0);
        let eye = na::Point3::new(ex, ey, params.camera_height_m);
        let q = look_at(eye, na::Point3::new(tx, ty, 0.0)).expect("the cameras look across the road, not down");
        // The centre line is parallel to the image rows; the view's ends fall on the image's side edges.
        let depth_m = params.camera_offset_m.hypot(params.camera_height_m);
        let focal_px = (w / 2.0) * depth_m / (params.view_length_m / 2.0);
        let pinhole = ideal_pinhole(
            focal_px,
            [w / 2.0, h / 2.0],
            [ex, ey, params.camera_height_m],
            [q.i, q.j, q.k, q.w],
        );
        cameras.push(Camera {
            camera_id: camera_id(k),
            image_width_px: params.image_width_px,
            image_height_px: params.image_height_px,
            frame_rate_hz: params.frame_rate_hz,
            model: CameraModel::Pinhole(pinhole.clone()).into(),
        });
        pinholes.push(pinhole);
        let mut rng = stream(params.seed, Stream::Appearance, k as u64);
        let poor = params.poor_camera_every > 0 && (k as u32 + 1) % params.poor_camera_every == 0;
        let quality = if poor { &params.poor } else { &params.good };
        looks.push(CameraLook {
            poor,
            confusion: normalise_rows(&quality.confusion),
            cast: ColourCast::draw(&params.colour_cast, &mut rng),
            size_scale: 1.0 + quality.size_bias * rng.random_range(-1.0..=1.0),
        });
    }
    let mut targets = vehicles(params, &layout);
    targets.extend(pedestrians(params, &layout));
    // Ids in order of first appearance (ties: generation order, which is fixed).
    targets.retain(|t| t.last_s() >= 0.0 && t.first_s() < params.duration_s());
    targets.sort_by(|a, b| a.first_s().total_cmp(&b.first_s()));
    for (i, t) in targets.iter_mut().enumerate() {
        t.id = i as u64 + 1;
    }
    Town {
        params: params.clone(),
        layout,
        cameras,
        pinholes,
        looks,
        targets,
        origin: GeoOrigin {
            latitude_deg: params.origin_latitude_deg,
            longitude_deg: params.origin_longitude_deg,
        },
    }
}

/// `cam_1`, `cam_2`, ...
pub fn camera_id(index: usize) -> String {
    format!("cam_{}", index + 1)
}

/// Arrival times of a Poisson process of `per_hour` over [from_s, to_s).
fn arrivals(rng: &mut ChaCha8Rng, per_hour: f64, from_s: f64, to_s: f64) -> Vec<f64> {
    let mut out = Vec::new();
    if per_hour <= 0.0 {
        return out;
    }
    let rate_per_s = per_hour / 3600.0;
    let mut t = from_s;
    loop {
        t += -(1.0 - rng.random::<f64>()).ln() / rate_per_s;
        if t >= to_s {
            return out;
        }
        out.push(t);
    }
}

/// Every vehicle: from the road's start and from each side road, since the warm-up.
fn vehicles(params: &TownParams, layout: &Layout) -> Vec<Target> {
    let n = params.cameras as usize;
    // Long enough for the slowest vehicle to reach the last camera: the network is in steady state at t = 0.
    let warm_up_s: f64 = (0..n.saturating_sub(1))
        .map(|k| {
            let [mean, sd] = params.transit(k);
            mean + 5.0 * sd
        })
        .sum::<f64>()
        + (LEAD_M + n as f64 * params.view_length_m) / params.speed_mps[0]
        + 2.0 * params.turn_wait_max_s
        + LEAD_M / params.speed_mps[0];
    let mut out = Vec::new();
    let end_s = params.duration_s();
    // Entry 0 is the road's start; entry j + 1 the side road of junction j. Joiners replace leavers.
    for entry in 0..n {
        let mut rng = stream(params.seed, Stream::Arrivals, entry as u64);
        let per_hour = if entry == 0 {
            params.vehicles_per_hour
        } else {
            params.vehicles_per_hour * params.leave(entry - 1)
        };
        for t0 in arrivals(&mut rng, per_hour, -warm_up_s, end_s) {
            // Every trip is drawn (the stream's draws stay the same), but only those still on the road at
            // the recording's start are kept: the warm-up grows with the road, the town's memory must not.
            let target = drive(params, layout, entry, t0, &mut rng);
            if target.last_s() >= 0.0 {
                out.push(target);
            }
        }
    }
    out
}

/// One vehicle's trip from `entry` starting at `t0_s`.
fn drive(params: &TownParams, layout: &Layout, entry: usize, t0_s: f64, rng: &mut ChaCha8Rng) -> Target {
    let n = params.cameras as usize;
    let mix = params.vehicle_mix;
    let total: f64 = mix.iter().sum();
    let mut pick = rng.random::<f64>() * total;
    let mut class = 4;
    for (k, share) in mix.iter().enumerate() {
        if pick < *share {
            class = k + 1;
            break;
        }
        pick -= share;
    }
    let size_m = draw_size(class, rng);
    let colour = draw_colour(rng);
    let probe = rng.random_bool(params.probe_fraction);
    let period_ns = (params.gps_period_s * 1e9).round() as u64;
    // Whole milliseconds, as receivers stamp them.
    let gps_phase_ns = probe.then(|| rng.random_range(0..(period_ns / 1_000_000).max(1)) * 1_000_000);
    let v = rng.random_range(params.speed_mps[0]..=params.speed_mps[1]);
    let view = params.view_length_m;

    let mut knots = Vec::new();
    let mut t = t0_s;
    let (mut s, mut camera) = if entry == 0 {
        knots.push((t, layout.point(0.0, LANE_M)));
        (0.0, 0)
    } else {
        let j = entry - 1;
        knots.push((t, layout.side_end[j]));
        let at = layout.point(layout.junction_s[j], LANE_M);
        t += LEAD_M / v;
        knots.push((t, at));
        t += rng.random_range(0.0..=params.turn_wait_max_s);
        knots.push((t, at));
        (layout.junction_s[j], j + 1)
    };
    // To the first camera's view.
    let start = layout.view_start_s[camera];
    t += (start - s) / v;
    s = start;
    knots.push((t, layout.point(s, LANE_M)));
    let mut passes = Vec::new();
    loop {
        let t_in = t;
        t += view / v;
        s += view;
        knots.push((t, layout.point(s, LANE_M)));
        passes.push((camera, t_in - 1.0, t + 1.0));
        if camera + 1 == n {
            t += (layout.end_s - s) / v;
            knots.push((t, layout.point(layout.end_s, LANE_M)));
            break;
        }
        let junction = layout.junction_s[camera];
        let at = layout.point(junction, LANE_M);
        let length = layout.view_start_s[camera + 1] - s;
        if rng.random_bool(params.leave(camera)) {
            t += (junction - s) / v;
            knots.push((t, at));
            t += rng.random_range(0.0..=params.turn_wait_max_s);
            knots.push((t, at));
            t += LEAD_M / v;
            knots.push((t, layout.side_end[camera]));
            break;
        }
        // The transit time is drawn; the signal takes whatever the driving does not.
        let [mean, sd] = params.transit(camera);
        let transit_s = loop {
            let d = mean + sd * standard(rng);
            if d > 0.5 * mean {
                break d;
            }
        };
        let drive_s = length / v;
        if transit_s >= drive_s {
            t += drive_s / 2.0;
            knots.push((t, at));
            t += transit_s - drive_s;
            knots.push((t, at));
            t += drive_s / 2.0;
        } else {
            // Slower than its cruising speed: no stop.
            t += transit_s / 2.0;
            knots.push((t, at));
            t += transit_s / 2.0;
        }
        s = layout.view_start_s[camera + 1];
        knots.push((t, layout.point(s, LANE_M)));
        camera += 1;
    }
    Target {
        id: 0,
        class,
        size_m,
        colour,
        gps_phase_ns,
        knots,
        passes,
    }
}

/// Pedestrians walking along a pavement through each camera's view (never as far as another camera).
fn pedestrians(params: &TownParams, layout: &Layout) -> Vec<Target> {
    let mut out = Vec::new();
    for k in 0..params.cameras as usize {
        let mut rng = stream(params.seed, Stream::Pedestrians, k as u64);
        let walk_m = params.view_length_m + 10.0;
        let (from_s, to_s) = (
            layout.view_start_s[k] - 5.0,
            layout.view_start_s[k] + params.view_length_m + 5.0,
        );
        for t0 in arrivals(&mut rng, params.pedestrians_per_hour, -walk_m, params.duration_s()) {
            let speed = rng.random_range(1.0..1.6);
            let side = if rng.random_bool(0.5) { 7.0 } else { -7.0 };
            let (a, b) = if rng.random_bool(0.5) {
                (from_s, to_s)
            } else {
                (to_s, from_s)
            };
            let t1 = t0 + walk_m / speed;
            out.push(Target {
                id: 0,
                class: appearance::HUMAN,
                size_m: draw_size(appearance::HUMAN, &mut rng),
                colour: draw_colour(&mut rng),
                gps_phase_ns: None,
                knots: vec![(t0, layout.point(a, side)), (t1, layout.point(b, side))],
                passes: vec![(k, t0, t1)],
            });
        }
    }
    out
}

/// What the generator drew, for checking what later stages learn (not an input of ingest).
#[derive(Clone, Debug, Serialize)]
pub struct TownTruth {
    pub classes: Vec<String>,
    pub links: Vec<LinkTruth>,
    pub cameras: Vec<CameraTruth>,
    /// Vehicles (not pedestrians) that pass each camera during the recording, in camera order.
    pub vehicles_per_camera: Vec<u64>,
    /// Vehicles that pass every camera during the recording.
    pub vehicles_through_all: u64,
    /// Per consecutive pair k → k + 1: vehicles that pass camera k during the recording and then pass
    /// camera k + 1 (perhaps after the recording ends); the rest turn off between them.
    pub vehicles_on_to_next: Vec<u64>,
}

/// The transit-time distribution of one area pair.
#[derive(Clone, Debug, Serialize)]
pub struct LinkTruth {
    pub from_camera_id: String,
    pub from_area_id: String,
    pub to_camera_id: String,
    pub to_area_id: String,
    pub transit_mean_s: f64,
    pub transit_sd_s: f64,
}

/// How one camera sees.
#[derive(Clone, Debug, Serialize)]
pub struct CameraTruth {
    pub camera_id: String,
    pub poorly_calibrated: bool,
    /// Rows: true class; columns: detected class; probabilities, in the order of `classes`.
    pub confusion: [[f64; 5]; 5],
    pub colour_cast: ColourCast,
    /// Factor on every size this camera measures.
    pub size_scale: f64,
}

impl Town {
    pub fn params(&self) -> &TownParams {
        &self.params
    }

    /// `cameras.json`.
    pub fn cameras_file(&self) -> CamerasFile {
        CamerasFile {
            world_origin: self.origin,
            cameras: self.cameras.clone(),
        }
    }

    /// `areas.json`: an enter and an exit area per camera, each with its geographic area, and links from each
    /// camera's exit to the next camera's enter.
    pub fn areas_file(&self) -> AreasFile {
        let p = &self.params;
        let mut areas = Vec::new();
        let mut geo_areas = Vec::new();
        for (k, camera) in self.cameras.iter().enumerate() {
            let start = self.layout.view_start_s[k];
            let end = start + p.view_length_m;
            for (area_id, role, s0, s1) in [
                ("enter", AreaRole::Enter, start, start + p.area_length_m),
                ("exit", AreaRole::Exit, end - p.area_length_m, end),
            ] {
                let ground = [
                    self.layout.point(s0, -AREA_HALF_WIDTH_M),
                    self.layout.point(s1, -AREA_HALF_WIDTH_M),
                    self.layout.point(s1, AREA_HALF_WIDTH_M),
                    self.layout.point(s0, AREA_HALF_WIDTH_M),
                ];
                let geo_area_id = format!("{}.{area_id}", camera.camera_id);
                let image: Vec<[f64; 2]> = ground
                    .iter()
                    .filter_map(|&[x, y]| self.pinholes[k].project(na::Point3::new(x, y, 0.0)))
                    .collect();
                let image = clip_polygon(&image, f64::from(p.image_width_px), f64::from(p.image_height_px));
                if image.len() >= 3 {
                    areas.push(ImageArea {
                        camera_id: camera.camera_id.clone(),
                        area_id: area_id.into(),
                        role,
                        polygon_in_image_px: image
                            .iter()
                            .map(|&[x, y]| [round_to(x, 0.1), round_to(y, 0.1)])
                            .collect(),
                        geo_area_id: Some(geo_area_id.clone()),
                    });
                }
                geo_areas.push(GeoAreaFile {
                    geo_area_id,
                    polygon_lat_lon_deg: ground
                        .iter()
                        .map(|&g| self.origin.to_lat_lon(g).map(|v| round_to(v, 1e-7)))
                        .collect(),
                });
            }
        }
        let links = (1..self.cameras.len())
            .map(|k| AreaLink {
                from_camera_id: camera_id(k - 1),
                from_area_id: "exit".into(),
                to_camera_id: camera_id(k),
                to_area_id: "enter".into(),
            })
            .collect();
        AreasFile {
            areas,
            links,
            geo_areas,
        }
    }

    /// What was drawn: transit distributions per link, each camera's confusion, cast and scale, counts.
    pub fn truth(&self) -> TownTruth {
        let n = self.cameras.len();
        let d = self.params.duration_s();
        let mut per_camera = vec![0; n];
        let mut through_all = 0;
        let mut on_to_next = vec![0; n.saturating_sub(1)];
        for t in self.targets.iter().filter(|t| t.class != appearance::HUMAN) {
            let seen: Vec<usize> = t
                .passes
                .iter()
                .filter(|(_, t0, t1)| *t1 > 0.0 && *t0 < d)
                .map(|(c, _, _)| *c)
                .collect();
            seen.iter().for_each(|&c| per_camera[c] += 1);
            through_all += u64::from(seen.len() == n);
            // Passes are in camera order: a pass of k followed by one of k + 1 is a vehicle that went on.
            for w in t.passes.windows(2) {
                if seen.contains(&w[0].0) && w[1].0 == w[0].0 + 1 {
                    on_to_next[w[0].0] += 1;
                }
            }
        }
        TownTruth {
            classes: CLASSES.iter().map(|c| c.to_string()).collect(),
            links: (1..n)
                .map(|k| {
                    let [mean, sd] = self.params.transit(k - 1);
                    LinkTruth {
                        from_camera_id: camera_id(k - 1),
                        from_area_id: "exit".into(),
                        to_camera_id: camera_id(k),
                        to_area_id: "enter".into(),
                        transit_mean_s: mean,
                        transit_sd_s: sd,
                    }
                })
                .collect(),
            cameras: self
                .looks
                .iter()
                .enumerate()
                .map(|(k, l)| CameraTruth {
                    camera_id: camera_id(k),
                    poorly_calibrated: l.poor,
                    confusion: l.confusion,
                    colour_cast: l.cast,
                    size_scale: l.size_scale,
                })
                .collect(),
            vehicles_per_camera: per_camera,
            vehicles_through_all: through_all,
            vehicles_on_to_next: on_to_next,
        }
    }

    /// Every detection, in order of frame, then camera, then target; see [`DetectionStream`].
    pub fn detections(&self) -> DetectionStream<'_> {
        DetectionStream::new(self)
    }

    /// Every GPS fix of every probe, in time order; see [`GpsStream`].
    pub fn gps(&self) -> GpsStream<'_> {
        GpsStream::new(self)
    }
}

fn round_to(v: f64, step: f64) -> f64 {
    let r = (v / step).round() * step;
    // Shortest decimal form of the rounded value (0.1 × 3 is 0.30000000000000004 otherwise).
    format!("{r:.9}").parse().unwrap_or(r)
}

/// Bins to multiples of 1e-4 that still sum to exactly 1 per group (largest remainders get the spare units),
/// as a detector writing four decimals would.
pub(crate) fn quantise_histogram(bins: &[f64]) -> Vec<f64> {
    const UNITS: i64 = 10_000;
    let mut out = Vec::with_capacity(bins.len());
    for group in bins.chunks(8) {
        let scaled: Vec<f64> = group.iter().map(|v| v * UNITS as f64).collect();
        let mut units: Vec<i64> = scaled.iter().map(|v| v.floor() as i64).collect();
        let mut order: Vec<usize> = (0..group.len()).collect();
        order.sort_by(|&a, &b| {
            (scaled[b] - scaled[b].floor())
                .total_cmp(&(scaled[a] - scaled[a].floor()))
                .then(a.cmp(&b))
        });
        let spare = UNITS - units.iter().sum::<i64>();
        for &i in order.iter().cycle().take(spare.max(0) as usize) {
            units[i] += 1;
        }
        out.extend(units.iter().map(|&u| u as f64 / UNITS as f64));
    }
    out
}

/// Sutherland–Hodgman clipping of a polygon to the image rectangle [0, w] × [0, h].
fn clip_polygon(polygon: &[[f64; 2]], w: f64, h: f64) -> Vec<[f64; 2]> {
    type Edge = (fn([f64; 2], f64) -> f64, f64);
    // Each edge as a signed distance (inside ≥ 0).
    let edges: [Edge; 4] = [
        (|p, _| p[0], 0.0),
        (|p, w| w - p[0], w),
        (|p, _| p[1], 0.0),
        (|p, h| h - p[1], h),
    ];
    let mut out = polygon.to_vec();
    for (distance, limit) in edges {
        let input = std::mem::take(&mut out);
        for i in 0..input.len() {
            let (a, b) = (input[i], input[(i + 1) % input.len()]);
            let (da, db) = (distance(a, limit), distance(b, limit));
            if da >= 0.0 {
                out.push(a);
            }
            if (da >= 0.0) != (db >= 0.0) {
                let u = da / (da - db);
                out.push([a[0] + u * (b[0] - a[0]), a[1] + u * (b[1] - a[1])]);
            }
        }
    }
    out
}

/// One planned appearance of something in one camera: a target's pass, or a false alarm.
#[derive(Clone, Debug)]
struct Plan {
    first_frame: u64,
    last_frame: u64,
    /// Index into the town's targets, or `None` for a false alarm.
    target: Option<usize>,
    /// Stream index of its random numbers.
    stream: u64,
}

/// A plan in progress.
struct Active {
    plan: Plan,
    rng: ChaCha8Rng,
    track_id: Option<u64>,
    misses_in_a_row: u32,
    split_frame: Option<u64>,
    occluded: (u64, u64),
    track_class: usize,
    base_histogram: [f64; 24],
    /// A false alarm's box, size and class (real targets are projected).
    false_alarm: Option<(BoxPx, [f64; 3], usize)>,
}

struct CameraStream {
    plans: Vec<Plan>,
    next_plan: usize,
    active: Vec<Active>,
    next_track_id: u64,
}

/// Detections of all cameras in order of frame, camera and appearance, generated one frame at a time (the
/// memory held is what is in view). Single-camera track ids start at 1 per camera and count up as tracks
/// begin; [`DetectionStream::into_identities`] gives the true global id of each after the last detection.
pub struct DetectionStream<'a> {
    town: &'a Town,
    frame: u64,
    frames: u64,
    cameras: Vec<CameraStream>,
    buffer: VecDeque<Detection>,
    identities: Vec<CrossCameraIdentity>,
}

impl<'a> DetectionStream<'a> {
    fn new(town: &'a Town) -> Self {
        let p = &town.params;
        let frames = p.frames();
        let fps = p.frame_rate_hz;
        let mut cameras: Vec<CameraStream> = (0..town.cameras.len())
            .map(|_| CameraStream {
                plans: Vec::new(),
                next_plan: 0,
                active: Vec::new(),
                next_track_id: 1,
            })
            .collect();
        for (i, t) in town.targets.iter().enumerate() {
            for &(c, t0, t1) in &t.passes {
                let first = (t0 * fps).ceil().max(0.0) as u64;
                let last = ((t1 * fps).floor().min(frames as f64 - 1.0)).max(-1.0);
                if last >= 0.0 && first <= last as u64 {
                    cameras[c].plans.push(Plan {
                        first_frame: first,
                        last_frame: last as u64,
                        target: Some(i),
                        stream: (c as u64) << 32 | t.id,
                    });
                }
            }
        }
        for (c, camera) in cameras.iter_mut().enumerate() {
            let mut rng = stream(p.seed, Stream::FalseAlarms, c as u64);
            let per_hour = p.false_alarms_per_min * 60.0;
            for (n, t0) in arrivals(&mut rng, per_hour, 0.0, p.duration_s())
                .into_iter()
                .enumerate()
            {
                let first = (t0 * fps).floor() as u64;
                let length = rng.random_range(1..=8u64);
                if first < frames {
                    camera.plans.push(Plan {
                        first_frame: first,
                        last_frame: (first + length - 1).min(frames - 1),
                        target: None,
                        stream: (c as u64) << 32 | (1 << 31) | n as u64,
                    });
                }
            }
            camera.plans.sort_by_key(|p| (p.first_frame, p.stream));
        }
        DetectionStream {
            town,
            frame: 0,
            frames,
            cameras,
            buffer: VecDeque::new(),
            identities: Vec::new(),
        }
    }

    /// The true global id and class of every track with a real target, sorted by camera and track id (call
    /// after the last detection).
    pub fn into_identities(self) -> Vec<CrossCameraIdentity> {
        let mut ids = self.identities;
        ids.sort_by_key(|a| (camera_number(&a.camera_id), a.track_id));
        ids
    }

    fn step(&mut self) {
        let town = self.town;
        let p = &town.params;
        let frame = self.frame;
        let t_ns = p.frame_ns(frame);
        let t_s = t_ns as f64 * 1e-9;
        for (c, camera) in self.cameras.iter_mut().enumerate() {
            let look = &town.looks[c];
            let quality = if look.poor { &p.poor } else { &p.good };
            while camera.next_plan < camera.plans.len() && camera.plans[camera.next_plan].first_frame == frame {
                let plan = camera.plans[camera.next_plan].clone();
                camera.next_plan += 1;
                camera.active.push(activate(town, c, plan, quality));
            }
            for a in camera.active.iter_mut() {
                if let Some(d) = render(
                    town,
                    c,
                    a,
                    frame,
                    t_ns,
                    t_s,
                    quality,
                    &mut camera.next_track_id,
                    &mut self.identities,
                ) {
                    self.buffer.push_back(d);
                }
            }
            camera.active.retain(|a| a.plan.last_frame > frame);
        }
        self.frame += 1;
    }
}

/// The number in `cam_N`, for sorting cameras in their order rather than as text.
fn camera_number(id: &str) -> u64 {
    id.strip_prefix("cam_").and_then(|n| n.parse().ok()).unwrap_or(u64::MAX)
}

impl Iterator for DetectionStream<'_> {
    type Item = Detection;

    fn next(&mut self) -> Option<Detection> {
        while self.buffer.is_empty() && self.frame < self.frames {
            self.step();
        }
        self.buffer.pop_front()
    }
}

fn activate(town: &Town, c: usize, plan: Plan, quality: &CameraQuality) -> Active {
    let p = &town.params;
    let look = &town.looks[c];
    let mut rng = stream(p.seed, Stream::Pass, plan.stream);
    let span = plan.last_frame - plan.first_frame;
    let split_frame = (rng.random_bool(quality.fragment_probability) && span >= 8)
        .then(|| rng.random_range(plan.first_frame + 3..=plan.last_frame - 3));
    let occluded = if rng.random_bool(quality.occlusion_probability) && span >= 12 {
        let start = rng.random_range(plan.first_frame + 2..=plan.last_frame - 10);
        (start, start + rng.random_range(4..=8))
    } else {
        (u64::MAX, u64::MAX)
    };
    let (class, colour, false_alarm) = match plan.target {
        Some(i) => (town.targets[i].class, town.targets[i].colour, None),
        None => {
            let class = rng.random_range(0..CLASSES.len());
            let (w, h) = (f64::from(p.image_width_px), f64::from(p.image_height_px));
            let bw = rng.random_range(0.02 * w..0.1 * w);
            let bh = rng.random_range(0.03 * h..0.15 * h);
            let b = BoxPx {
                left_px: rng.random_range(0.0..w - bw),
                top_px: rng.random_range(h / 3.0..h - bh),
                width_px: bw,
                height_px: bh,
            };
            let size = draw_size(class, &mut rng).map(|v| v * rng.random_range(0.6..1.6));
            (class, draw_colour(&mut rng), Some((b, size, class)))
        }
    };
    let track_class = draw_class(&look.confusion[class], &mut rng);
    Active {
        plan,
        rng,
        track_id: None,
        misses_in_a_row: 0,
        split_frame,
        occluded,
        track_class,
        base_histogram: histogram(colour, &look.cast),
        false_alarm,
    }
}

/// The box of a target's 3-D body in the image, [left, top, right, bottom]; `None` when part of it is behind
/// the camera.
pub(crate) fn project_body(
    pinhole: &Pinhole,
    [x, y]: [f64; 2],
    heading_rad: f64,
    [l, w, h]: [f64; 3],
) -> Option<[f64; 4]> {
    let (sin, cos) = heading_rad.sin_cos();
    let mut b = [f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY];
    for (a, s, z) in (0..8).map(|i| {
        let a = if i & 1 == 0 { -l / 2.0 } else { l / 2.0 };
        let s = if i & 2 == 0 { -w / 2.0 } else { w / 2.0 };
        let z = if i & 4 == 0 { 0.0 } else { h };
        (a, s, z)
    }) {
        let p = na::Point3::new(x + a * cos - s * sin, y + a * sin + s * cos, z);
        let [u, v] = pinhole.project(p)?;
        b = [b[0].min(u), b[1].min(v), b[2].max(u), b[3].max(v)];
    }
    Some(b)
}

#[allow(clippy::too_many_arguments)]
fn render(
    town: &Town,
    c: usize,
    a: &mut Active,
    frame: u64,
    t_ns: u64,
    t_s: f64,
    quality: &CameraQuality,
    next_track_id: &mut u64,
    identities: &mut Vec<CrossCameraIdentity>,
) -> Option<Detection> {
    let p = &town.params;
    let look = &town.looks[c];
    let (w, h) = (f64::from(p.image_width_px), f64::from(p.image_height_px));
    let (raw, true_size, true_class) = match (a.plan.target, a.false_alarm) {
        (Some(i), _) => {
            let target = &town.targets[i];
            let (at, heading) = target.at(t_s);
            let b = project_body(&town.pinholes[c], at, heading, target.size_m)?;
            let full = (b[2] - b[0]) * (b[3] - b[1]);
            let clipped = (b[2].min(w) - b[0].max(0.0)).max(0.0) * (b[3].min(h) - b[1].max(0.0)).max(0.0);
            if full <= 0.0 || clipped < VISIBLE_SHARE * full {
                return None; // not (yet, or any more) in view: neither a detection nor a miss
            }
            (b, target.size_m.map(|v| v * look.size_scale), target.class)
        }
        (None, Some((b, size, class))) => {
            let wobble = 2.0;
            let d = [0; 4].map(|_| wobble * standard(&mut a.rng));
            let r = [b.left_px, b.top_px, b.left_px + b.width_px, b.top_px + b.height_px];
            ([r[0] + d[0], r[1] + d[1], r[2] + d[2], r[3] + d[3]], size, class)
        }
        (None, None) => unreachable!("a false alarm has its box"),
    };
    let missed = a.rng.random_bool(quality.miss_probability) || (a.occluded.0..a.occluded.1).contains(&frame);
    if missed && a.plan.target.is_some() {
        a.misses_in_a_row += 1;
        return None;
    }
    // Tracks: a new id at the first detection, after a run of misses and where the track breaks; false
    // alarms get one only when they last long enough for the tracker to confirm them.
    let confirmed = a.plan.target.is_some() || a.plan.last_frame - a.plan.first_frame >= 2;
    let restart = a.track_id.is_none() || a.misses_in_a_row >= TRACK_RESET_MISSES || a.split_frame == Some(frame);
    if confirmed && restart {
        // The first track of a pass keeps the class drawn at activation; a new track classifies afresh.
        if a.track_id.is_some() {
            a.track_class = draw_class(&look.confusion[true_class], &mut a.rng);
        }
        let id = *next_track_id;
        *next_track_id += 1;
        a.track_id = Some(id);
        if let Some(i) = a.plan.target {
            identities.push(CrossCameraIdentity {
                camera_id: camera_id(c),
                track_id: id,
                global_id: town.targets[i].id,
                class: Some(CLASSES[town.targets[i].class].to_string()),
            });
        }
    }
    a.misses_in_a_row = 0;

    let noise = quality.box_noise_px;
    let edges: [f64; 4] = [0, 1, 2, 3].map(|i| raw[i] + noise * standard(&mut a.rng));
    let left = round_to(edges[0].clamp(0.0, w), 0.1);
    let top = round_to(edges[1].clamp(0.0, h), 0.1);
    let right = round_to(edges[2].clamp(0.0, w), 0.1);
    let bottom = round_to(edges[3].clamp(0.0, h), 0.1);
    if right - left < 1.0 || bottom - top < 1.0 {
        return None;
    }
    let class = if a.rng.random_bool(CLASS_FLICKER) {
        draw_class(&look.confusion[true_class], &mut a.rng)
    } else {
        a.track_class
    };
    let size_m = true_size.map(|v| round_to((v * (1.0 + quality.size_noise * standard(&mut a.rng))).max(0.05), 0.001));
    let hsv_histogram = quantise_histogram(&noisy_histogram(&a.base_histogram, quality.histogram_noise, &mut a.rng));
    let score = if a.plan.target.is_some() {
        (quality.score_mean + 0.07 * standard(&mut a.rng)).clamp(0.05, 1.0)
    } else {
        a.rng.random_range(0.2..0.6)
    };
    Some(Detection {
        t_ns,
        frame,
        camera_id: camera_id(c),
        track_id: if confirmed { a.track_id } else { None },
        box_in_image: BoxPx {
            left_px: left,
            top_px: top,
            width_px: round_to(right - left, 0.1),
            height_px: round_to(bottom - top, 0.1),
        },
        score: round_to(score, 0.001),
        class: Some(CLASSES[class].to_string()),
        size_m: Some(size_m),
        hsv_histogram,
        point_in_world_m: None,
    })
}

/// GPS fixes of every probe in time order (then by vehicle), generated one period at a time: the memory held
/// is the probes on the road.
pub struct GpsStream<'a> {
    town: &'a Town,
    /// Probes (target indices) by first possible fix.
    probes: Vec<usize>,
    next_probe: usize,
    active: Vec<(usize, ChaCha8Rng)>,
    period: u64,
    period_ns: u64,
    end_ns: u64,
    buffer: VecDeque<GpsFix>,
}

impl<'a> GpsStream<'a> {
    fn new(town: &'a Town) -> Self {
        let p = &town.params;
        let mut probes: Vec<usize> = (0..town.targets.len())
            .filter(|&i| town.targets[i].gps_phase_ns.is_some())
            .collect();
        probes.sort_by(|&a, &b| town.targets[a].first_s().total_cmp(&town.targets[b].first_s()));
        GpsStream {
            town,
            probes,
            next_probe: 0,
            active: Vec::new(),
            period: 0,
            period_ns: (p.gps_period_s * 1e9).round().max(1.0) as u64,
            end_ns: (p.duration_s() * 1e9).round() as u64,
            buffer: VecDeque::new(),
        }
    }

    fn step(&mut self) {
        let town = self.town;
        let p = &town.params;
        let start_ns = self.period * self.period_ns;
        let end_ns = start_ns + self.period_ns;
        while self.next_probe < self.probes.len()
            && town.targets[self.probes[self.next_probe]].first_s() * 1e9 < end_ns as f64
        {
            let i = self.probes[self.next_probe];
            self.next_probe += 1;
            self.active.push((i, stream(p.seed, Stream::Probe, town.targets[i].id)));
        }
        let mut fixes = Vec::new();
        for (i, rng) in self.active.iter_mut() {
            let target = &town.targets[*i];
            let t_ns = start_ns + target.gps_phase_ns.expect("probes have a phase");
            let t_s = t_ns as f64 * 1e-9;
            if t_ns >= self.end_ns || t_s < target.first_s() || t_s > target.last_s() {
                continue;
            }
            let (at, _) = target.at(t_s);
            let noisy = [
                at[0] + p.gps_noise_m * standard(rng),
                at[1] + p.gps_noise_m * standard(rng),
            ];
            let [lat, lon] = town.origin.to_lat_lon(noisy).map(|v| round_to(v, 1e-7));
            fixes.push(GpsFix {
                t_ns,
                vehicle_id: target.id,
                latitude_deg: lat,
                longitude_deg: lon,
                point_in_world_m: town.origin.to_world([lat, lon]),
            });
        }
        self.active
            .retain(|(i, _)| town.targets[*i].last_s() * 1e9 >= end_ns as f64);
        fixes.sort_by_key(|f| (f.t_ns, f.vehicle_id));
        self.buffer.extend(fixes);
        self.period += 1;
    }
}

impl Iterator for GpsStream<'_> {
    type Item = GpsFix;

    fn next(&mut self) -> Option<GpsFix> {
        while self.buffer.is_empty() && self.period * self.period_ns < self.end_ns {
            self.step();
        }
        self.buffer.pop_front()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn small() -> TownParams {
        TownParams {
            cameras: 3,
            duration_min: 3.0,
            ..TownParams::default()
        }
    }

    #[test]
    fn the_defaults_are_valid_and_bad_values_are_named() {
        assert_eq!(TownParams::default().validate(), Ok(()));
        let bad = TownParams {
            frame_rate_hz: 0.0,
            ..TownParams::default()
        };
        assert!(bad
            .validate()
            .unwrap_err()
            .contains("frame_rate_hz (frames per second)"));
        let bad = TownParams {
            transit_s: vec![[10.0, 5.0]],
            ..TownParams::default()
        };
        assert!(bad.validate().unwrap_err().contains("transit_s[0]"));
    }

    #[test]
    fn the_paper_preset_turns_most_of_camera_1s_vehicles_off() {
        // Section 7.2: more than half of the vehicles at camera 1 never pass camera 2.
        let params = TownParams::nocross_paper();
        assert_eq!(params.validate(), Ok(()));
        let truth = generate(&params).truth();
        let (seen, on) = (truth.vehicles_per_camera[0], truth.vehicles_on_to_next[0]);
        assert!(seen > 100 && (on as f64) < 0.5 * seen as f64, "{on} of {seen}");
        assert!(truth.cameras.iter().all(|c| c.poorly_calibrated));
        // The easy town keeps three of four.
        let truth = generate(&TownParams::default()).truth();
        let (seen, on) = (truth.vehicles_per_camera[0], truth.vehicles_on_to_next[0]);
        assert!((on as f64) > 0.65 * seen as f64, "{on} of {seen}");
    }

    #[test]
    fn generation_is_deterministic() {
        let a: Vec<Detection> = generate(&small()).detections().take(500).collect();
        let b: Vec<Detection> = generate(&small()).detections().take(500).collect();
        assert_eq!(a.len(), 500);
        assert_eq!(a, b);
    }

    #[test]
    fn detections_come_in_time_order_inside_the_image() {
        let town = generate(&small());
        let mut last = (0, 0);
        for d in town.detections() {
            let key = (d.frame, camera_number(&d.camera_id));
            assert!(key >= last, "{key:?} after {last:?}");
            last = key;
            let b = d.box_in_image;
            assert!(b.left_px >= 0.0 && b.top_px >= 0.0 && b.width_px > 0.0);
            assert!(b.left_px + b.width_px <= 1920.0 + 1e-6 && b.top_px + b.height_px <= 1080.0 + 1e-6);
        }
        let gps: Vec<GpsFix> = town.gps().collect();
        assert!(!gps.is_empty());
        assert!(gps
            .windows(2)
            .all(|w| (w[0].t_ns, w[0].vehicle_id) < (w[1].t_ns, w[1].vehicle_id)));
    }

    #[test]
    fn transit_times_are_the_drawn_ones() {
        // Between leaving camera 1's view and entering camera 2's, each vehicle takes its drawn transit.
        let params = TownParams {
            cameras: 2,
            ..TownParams::default()
        };
        let town = generate(&params);
        let durations: Vec<f64> = town
            .targets
            .iter()
            .filter(|t| t.passes.len() == 2)
            .map(|t| (t.passes[1].1 + 1.0) - (t.passes[0].2 - 1.0))
            .collect();
        let n = durations.len() as f64;
        let mean = durations.iter().sum::<f64>() / n;
        assert!(n > 100.0 && (mean - 446.0).abs() < 4.0 * 30.0 / n.sqrt(), "{n} {mean}");
    }

    #[test]
    fn polygons_clip_to_the_image() {
        let square = [[-10.0, -10.0], [50.0, -10.0], [50.0, 50.0], [-10.0, 50.0]];
        let clipped = clip_polygon(&square, 20.0, 30.0);
        assert_eq!(clipped, vec![[20.0, 0.0], [20.0, 30.0], [0.0, 30.0], [0.0, 0.0]]);
    }
}
