//! The rooftop scene: seven overlapping cameras on one rooftop over a signalised intersection, after the
//! max-flow paper's NGSIM Peachtree experiment (section 7.1): cameras with ground homographies, every
//! vehicle's box in every view it is in (`/scene/image_truth`, hidden or not), its ground positions and the
//! detector's detections; no areas, no GPS.
//!
//! A main road runs north–south (two lanes each way) and a cross street east–west (one lane each way);
//! they meet at a fixed-time signal. Vehicles arrive as Poisson streams on every approach, follow the
//! intelligent driver model (Treiber, Hennecke & Helbing 2000) behind the vehicle ahead in their lane, stop
//! at the stop line on red, and some turn right. The seven cameras stand on one rooftop beside the main
//! road and look at successive stretches of it, each overlapping its neighbours, so that a vehicle driving
//! the main road end to end crosses all seven views. Street trees on the sidewalk between the rooftop and
//! the road hide vehicles in the views that look through them: a detection is missed while the ray from
//! the camera to the vehicle's centre passes through a crown. The detector otherwise is the town's good
//! camera (misses, broken tracks, box noise, class confusion of the paper's Table 1, 3-D size with noise
//! and a per-camera scale error, colour histograms under mild casts).

use crate::geometry::{estimate_homography, look_at, CameraModel, Homography, Pinhole, Projection};
use crate::ingest::nocross::CLASSES;
use crate::scene::{BoxPx, Camera, Detection, GroundTruth, ImageTruth};
use crate::synth::town::appearance::{
    draw_class, draw_colour, draw_size, histogram, noisy_histogram, normalise_rows, standard, CastSpread, ColourCast,
    Hsv,
};
use crate::synth::town::{ideal_pinhole, project_body, CameraQuality, TRACK_RESET_MISSES, VISIBLE_SHARE};
use nalgebra as na;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// Parameters of the rooftop scene; every default is traced to the paper or to NGSIM Peachtree in
/// docs/evaluation.md.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct RooftopParams {
    pub seed: u64,
    /// Number of cameras on the rooftop.
    pub cameras: u32,
    /// Length of the recording, minutes.
    pub duration_min: f64,
    /// Frame rate, frames per second.
    pub frame_rate_hz: f64,
    pub image_width_px: u32,
    pub image_height_px: u32,
    /// The rooftop's height above the road, metres.
    pub camera_height_m: f64,
    /// The rooftop's distance west of the main road's centre line, metres.
    pub camera_offset_m: f64,
    /// Distance along the main road between the stretches two neighbouring cameras look at, metres.
    pub aim_spacing_m: f64,
    /// Width of ground each camera's image spans across its centre, metres.
    pub view_width_m: f64,
    /// Length of each approach from its end to the intersection's centre, metres.
    pub approach_m: f64,
    /// Vehicles per hour entering on each main-road approach (both lanes), and on each cross-street one.
    pub main_vehicles_per_hour: f64,
    pub cross_vehicles_per_hour: f64,
    /// Chance that a vehicle turns right at the intersection.
    pub turn_probability: f64,
    /// Signal cycle, seconds, and the share of it that is green for the main road (the cross street gets
    /// the rest, less the all-red).
    pub cycle_s: f64,
    pub main_green_share: f64,
    /// Amber plus all-red at each change, seconds.
    pub clearance_s: f64,
    /// Desired speeds, m/s.
    pub speed_mps: [f64; 2],
    /// Street trees: spacing along the west sidewalk, the stretches of the main road (north coordinate,
    /// metres) that have them, crown radius and crown centre height, metres.
    pub tree_spacing_m: f64,
    pub tree_stretches_m: Vec<[f64; 2]>,
    pub crown_radius_m: f64,
    pub crown_height_m: f64,
    /// Detector quality (the town's good camera without its random occlusions: trees occlude here).
    pub quality: CameraQuality,
    /// Colour casts of the cameras (one make of camera on one roof: mild).
    pub colour_cast: CastSpread,
}

impl Default for RooftopParams {
    fn default() -> Self {
        RooftopParams {
            seed: 1,
            cameras: 7,
            duration_min: 5.0,
            frame_rate_hz: 10.0,
            image_width_px: 640,
            image_height_px: 480,
            camera_height_m: 100.0,
            camera_offset_m: 40.0,
            aim_spacing_m: 50.0,
            view_width_m: 60.0,
            approach_m: 250.0,
            main_vehicles_per_hour: 800.0,
            cross_vehicles_per_hour: 400.0,
            turn_probability: 0.15,
            cycle_s: 90.0,
            main_green_share: 0.6,
            clearance_s: 4.0,
            speed_mps: [11.0, 15.0],
            tree_spacing_m: 12.0,
            tree_stretches_m: vec![[-170.0, -60.0], [60.0, 170.0]],
            crown_radius_m: 3.0,
            crown_height_m: 7.0,
            quality: CameraQuality {
                occlusion_probability: 0.0,
                ..CameraQuality::default()
            },
            colour_cast: CastSpread::default(),
        }
    }
}

impl RooftopParams {
    pub fn validate(&self) -> Result<(), String> {
        if self.cameras == 0 {
            return Err("cameras must be at least 1".into());
        }
        for (name, v) in [
            ("duration_min", self.duration_min),
            ("frame_rate_hz", self.frame_rate_hz),
            ("camera_height_m", self.camera_height_m),
            ("view_width_m", self.view_width_m),
            ("approach_m", self.approach_m),
            ("cycle_s", self.cycle_s),
            ("tree_spacing_m", self.tree_spacing_m),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{name} must be a positive number, got {v}"));
            }
        }
        for (name, v) in [
            ("turn_probability", self.turn_probability),
            ("main_green_share", self.main_green_share),
            ("quality.miss_probability", self.quality.miss_probability),
        ] {
            if !(0.0..=1.0).contains(&v) {
                return Err(format!("{name} must lie in [0, 1], got {v}"));
            }
        }
        if !(self.speed_mps[0] > 0.0 && self.speed_mps[0] <= self.speed_mps[1]) {
            return Err(format!(
                "speed_mps must be [low, high] with 0 < low ≤ high, got {:?}",
                self.speed_mps
            ));
        }
        if 2.0 * self.clearance_s >= self.cycle_s {
            return Err(format!(
                "clearance_s ({}) leaves no green in a cycle of {} s",
                self.clearance_s, self.cycle_s
            ));
        }
        Ok(())
    }

    /// Frames in the recording (numbered from 0 at time 0).
    pub fn frames(&self) -> u64 {
        (self.duration_min * 60.0 * self.frame_rate_hz).floor() as u64
    }

    fn frame_ns(&self, frame: u64) -> u64 {
        (frame as f64 * 1e9 / self.frame_rate_hz).round() as u64
    }
}

/// The four approaches: northbound and southbound on the main road, eastbound and westbound on the cross
/// street. A path's direction of travel and its lanes' offsets to the right of the centre line.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Approach {
    North,
    South,
    East,
    West,
}

impl Approach {
    const ALL: [Approach; 4] = [Approach::North, Approach::South, Approach::East, Approach::West];

    /// Unit vector of travel.
    fn direction(self) -> [f64; 2] {
        match self {
            Approach::North => [0.0, 1.0],
            Approach::South => [0.0, -1.0],
            Approach::East => [1.0, 0.0],
            Approach::West => [-1.0, 0.0],
        }
    }

    fn main_road(self) -> bool {
        matches!(self, Approach::North | Approach::South)
    }

    fn lanes(self) -> usize {
        if self.main_road() {
            2
        } else {
            1
        }
    }

    /// The approach a right turn leaves on.
    fn right(self) -> Approach {
        match self {
            Approach::North => Approach::East,
            Approach::East => Approach::South,
            Approach::South => Approach::West,
            Approach::West => Approach::North,
        }
    }
}

const LANE_WIDTH_M: f64 = 3.5;
/// Distance of each approach's stop line from the intersection's centre, metres.
const STOP_LINE_M: f64 = 12.0;

/// A lane's centre-line offset to the right of the road's centre line, metres.
fn lane_offset(lane: usize) -> f64 {
    LANE_WIDTH_M * (lane as f64 + 0.5)
}

/// A point of an approach's lane, `s` metres from its start (s = approach length at the centre).
fn lane_point(a: Approach, lane: usize, s: f64, approach_m: f64) -> [f64; 2] {
    let [dx, dy] = a.direction();
    let along = s - approach_m;
    let right = lane_offset(lane);
    // Right of the direction (dx, dy) is (dy, −dx).
    [along * dx + right * dy, along * dy - right * dx]
}

/// A vehicle's path: a polyline with its cumulative lengths.
#[derive(Clone, Debug)]
struct Path {
    points: Vec<[f64; 2]>,
    lengths: Vec<f64>,
}

impl Path {
    fn new(points: Vec<[f64; 2]>) -> Path {
        let mut lengths = vec![0.0];
        for w in points.windows(2) {
            let l = lengths[lengths.len() - 1] + (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]);
            lengths.push(l);
        }
        Path { points, lengths }
    }

    fn length(&self) -> f64 {
        self.lengths[self.lengths.len() - 1]
    }

    /// Position and heading at arc length `s` (clamped).
    fn at(&self, s: f64) -> ([f64; 2], f64) {
        let i = self
            .lengths
            .partition_point(|&l| l <= s)
            .clamp(1, self.points.len() - 1);
        let (p0, p1) = (self.points[i - 1], self.points[i]);
        let span = self.lengths[i] - self.lengths[i - 1];
        let u = if span > 0.0 {
            ((s - self.lengths[i - 1]) / span).clamp(0.0, 1.0)
        } else {
            0.0
        };
        (
            [p0[0] + u * (p1[0] - p0[0]), p0[1] + u * (p1[1] - p0[1])],
            (p1[1] - p0[1]).atan2(p1[0] - p0[0]),
        )
    }
}

/// A path through the intersection: straight on, or a right turn from the outer lane onto the right-hand
/// approach's outer lane (a quarter circle in 8 steps).
fn path_of(a: Approach, lane: usize, turn: bool, approach_m: f64) -> Path {
    let start = lane_point(a, lane, 0.0, approach_m);
    if !turn {
        return Path::new(vec![start, lane_point(a, lane, 2.0 * approach_m, approach_m)]);
    }
    let out = a.right();
    // The turn starts at the stop line and ends where the exit lane leaves the intersection's box.
    let enter = lane_point(a, lane, approach_m - STOP_LINE_M, approach_m);
    let exit = lane_point(out, out.lanes() - 1, approach_m + STOP_LINE_M, approach_m);
    let [dx, dy] = a.direction();
    // The corner: the circle's centre is right of the entry point by the turn radius.
    let radius = ((exit[0] - enter[0]) * dy - (exit[1] - enter[1]) * dx).abs();
    let centre = [enter[0] + radius * dy, enter[1] - radius * dx];
    let mut points = vec![start];
    for k in 0..=8 {
        let phi = std::f64::consts::FRAC_PI_2 * f64::from(k) / 8.0;
        // From the entry point (−right of the centre) towards the exit point.
        let r = [-dy * phi.cos() + dx * phi.sin(), dx * phi.cos() + dy * phi.sin()];
        points.push([centre[0] + radius * r[0], centre[1] + radius * r[1]]);
    }
    points.push(lane_point(out, out.lanes() - 1, 2.0 * approach_m, approach_m));
    Path::new(points)
}

/// Whether the approach has green at time `t_s` (amber and all-red count as red: vehicles that can still
/// stop do).
fn green(params: &RooftopParams, a: Approach, t_s: f64) -> bool {
    let c = params.cycle_s;
    let main_green = params.main_green_share * c - params.clearance_s;
    let phase = t_s.rem_euclid(c);
    if a.main_road() {
        phase < main_green
    } else {
        phase >= params.main_green_share * c && phase < c - params.clearance_s
    }
}

/// A vehicle of the scene.
#[derive(Clone, Debug)]
struct Vehicle {
    /// Global id, 1-based, in order of entry.
    id: u64,
    class: usize,
    size_m: [f64; 3],
    colour: Hsv,
    path: Path,
    /// Position (m, world) and heading per frame from `first_frame` on.
    first_frame: u64,
    states: Vec<([f64; 2], f64)>,
}

// The intelligent driver model's parameters: maximum acceleration, comfortable deceleration (m/s²), the
// jam distance (m) and the time headway (s) of urban traffic (Treiber & Kesting, "Traffic Flow Dynamics",
// table 11.2, city traffic).
const IDM_ACCELERATION: f64 = 1.0;
const IDM_DECELERATION: f64 = 1.5;
const IDM_JAM_M: f64 = 2.0;
const IDM_HEADWAY_S: f64 = 1.2;

/// The IDM acceleration at speed `v` towards desired speed `v0`, with a leader `gap` metres ahead closing
/// at `dv` m/s (none: free road).
fn idm(v: f64, v0: f64, leader: Option<(f64, f64)>) -> f64 {
    let free = 1.0 - (v / v0).powi(4);
    let interaction = leader.map_or(0.0, |(gap, dv)| {
        let desired =
            IDM_JAM_M + (v * IDM_HEADWAY_S + v * dv / (2.0 * (IDM_ACCELERATION * IDM_DECELERATION).sqrt())).max(0.0);
        (desired / gap.max(0.1)).powi(2)
    });
    IDM_ACCELERATION * (free - interaction)
}

/// Simulates the traffic over the recording, one frame per step; vehicles that enter before the end.
fn traffic(params: &RooftopParams) -> Vec<Vehicle> {
    let frames = params.frames();
    let dt = 1.0 / params.frame_rate_hz;
    let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
    rng.set_stream(1);
    // Arrivals per approach (Poisson), each with its lane, turn, class and speed.
    struct Pending {
        t_s: f64,
        approach: Approach,
        lane: usize,
        turn: bool,
        v0: f64,
    }
    let mut pending = Vec::new();
    // Vehicles are already on the road when the recording starts: arrivals from a minute before.
    let warm_up_s = 60.0;
    for a in Approach::ALL {
        let per_hour = if a.main_road() {
            params.main_vehicles_per_hour
        } else {
            params.cross_vehicles_per_hour
        };
        let rate = per_hour / 3600.0;
        let mut t = -warm_up_s;
        loop {
            t += -(1.0 - rng.random::<f64>()).ln() / rate;
            if t >= params.duration_min * 60.0 {
                break;
            }
            let lane = rng.random_range(0..a.lanes());
            let turn = lane + 1 == a.lanes() && rng.random_bool(params.turn_probability);
            let v0 = rng.random_range(params.speed_mps[0]..=params.speed_mps[1]);
            pending.push(Pending {
                t_s: t,
                approach: a,
                lane,
                turn,
                v0,
            });
        }
    }
    pending.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));

    struct Moving {
        vehicle: usize,
        approach: Approach,
        lane: usize,
        s: f64,
        v: f64,
        v0: f64,
        done: bool,
    }
    let mut vehicles: Vec<Vehicle> = Vec::new();
    let mut moving: Vec<Moving> = Vec::new();
    let mut next = 0;
    let warm_up_steps = (warm_up_s / dt).round() as i64;
    let stop_s = params.approach_m - STOP_LINE_M;
    for step in -warm_up_steps..frames as i64 {
        let t_s = step as f64 * dt;
        // Entries: a vehicle enters when its lane's start is clear (else it waits at the edge).
        while next < pending.len() && pending[next].t_s <= t_s {
            let p = &pending[next];
            let blocked = moving
                .iter()
                .any(|m| !m.done && m.approach == p.approach && m.lane == p.lane && m.s < 10.0);
            if blocked {
                break;
            }
            let class = {
                // Sedans 55 %, SUVs 25 %, pickups 15 %, other 5 % (ours; the town's is 60 / 20 / 14 / 6).
                let pick: f64 = rng.random();
                1 + [0.55, 0.8, 0.95].iter().filter(|&&edge| pick >= edge).count()
            };
            let size_m = draw_size(class, &mut rng);
            vehicles.push(Vehicle {
                id: vehicles.len() as u64 + 1,
                class,
                size_m,
                colour: draw_colour(&mut rng),
                path: path_of(p.approach, p.lane, p.turn, params.approach_m),
                first_frame: step.max(0) as u64,
                states: Vec::new(),
            });
            moving.push(Moving {
                vehicle: vehicles.len() - 1,
                approach: p.approach,
                lane: p.lane,
                s: 0.0,
                v: p.v0,
                v0: p.v0,
                done: false,
            });
            next += 1;
        }
        // Accelerations: the leader is the nearest vehicle ahead in the same lane before the stop line
        // (vehicles past it are out of the queue); a red signal is a standing leader at the stop line.
        let accelerations: Vec<f64> = moving
            .iter()
            .map(|m| {
                if m.done {
                    return 0.0;
                }
                let mut leader: Option<(f64, f64)> = None;
                for o in moving
                    .iter()
                    .filter(|o| !o.done && o.approach == m.approach && o.lane == m.lane)
                {
                    if o.s > m.s {
                        let gap = o.s - m.s - vehicles[o.vehicle].size_m[0];
                        if leader.is_none_or(|(g, _)| gap < g) {
                            leader = Some((gap, m.v - o.v));
                        }
                    }
                }
                let length = vehicles[m.vehicle].size_m[0];
                let front = m.s + length / 2.0;
                // A vehicle stops for red unless it cannot stop comfortably before the line.
                let braking_m = m.v * m.v / (2.0 * IDM_DECELERATION);
                if !green(params, m.approach, t_s) && front < stop_s && stop_s - front > 0.5 * braking_m {
                    let gap = stop_s - front;
                    if leader.is_none_or(|(g, _)| gap < g) {
                        leader = Some((gap, m.v));
                    }
                }
                idm(m.v, m.v0, leader)
            })
            .collect();
        for (m, acc) in moving.iter_mut().zip(accelerations) {
            if m.done {
                continue;
            }
            let v = (m.v + acc * dt).max(0.0);
            m.s += 0.5 * (m.v + v) * dt;
            m.v = v;
            let vehicle = &mut vehicles[m.vehicle];
            if m.s >= vehicle.path.length() {
                m.done = true;
            } else if step >= 0 {
                if vehicle.states.is_empty() {
                    vehicle.first_frame = step as u64;
                }
                vehicle.states.push(vehicle.path.at(m.s));
            }
        }
        moving.retain(|m| !m.done);
    }
    vehicles.retain(|v| !v.states.is_empty());
    for (i, v) in vehicles.iter_mut().enumerate() {
        v.id = i as u64 + 1;
    }
    vehicles
}

/// A street tree's crown: a sphere.
#[derive(Clone, Copy, Debug)]
struct Crown {
    centre: na::Point3<f64>,
    radius_m: f64,
}

fn trees(params: &RooftopParams) -> Vec<Crown> {
    // The west sidewalk, between the rooftop and the road.
    let x = -(2.0 * LANE_WIDTH_M + 2.5);
    let mut out = Vec::new();
    for &[from, to] in &params.tree_stretches_m {
        let mut y = from;
        while y <= to {
            out.push(Crown {
                centre: na::Point3::new(x, y, params.crown_height_m),
                radius_m: params.crown_radius_m,
            });
            y += params.tree_spacing_m;
        }
    }
    out
}

/// Whether the segment from `eye` to `p` passes through a crown.
fn hidden_by_tree(eye: &na::Point3<f64>, p: &na::Point3<f64>, crowns: &[Crown]) -> bool {
    let d = p - eye;
    let len2 = d.norm_squared();
    crowns.iter().any(|c| {
        let u = ((c.centre - eye).dot(&d) / len2).clamp(0.0, 1.0);
        (eye + d * u - c.centre).norm() < c.radius_m
    })
}

/// The generated rooftop scene.
pub struct Rooftop {
    params: RooftopParams,
    cameras: Vec<Camera>,
    pinholes: Vec<Pinhole>,
    casts: Vec<ColourCast>,
    size_scales: Vec<f64>,
    crowns: Vec<Crown>,
    vehicles: Vec<Vehicle>,
}

/// What the scene's truth says (for `truth.json` and the command's summary).
#[derive(Clone, Debug, Default, Serialize)]
pub struct RooftopTruth {
    pub vehicles: u64,
    /// Vehicles in view of each camera (for at least one frame).
    pub vehicles_per_camera: Vec<u64>,
    /// Vehicles in view of every camera.
    pub vehicles_seen_by_all: u64,
    /// Per camera: vehicle-frames in view, of them hidden by trees, and detected.
    pub in_view_per_camera: Vec<u64>,
    pub hidden_by_trees_per_camera: Vec<u64>,
    pub detected_per_camera: Vec<u64>,
    /// The detector's recall: detected over in view, all cameras.
    pub detection_recall: f64,
}

/// `cam_1`, `cam_2`, ...
fn camera_id(index: usize) -> String {
    format!("cam_{}", index + 1)
}

/// Draws the scene. Pure: the same parameters give the same scene.
pub fn generate(params: &RooftopParams) -> Result<Rooftop, String> {
    params.validate()?;
    let (w, h) = (f64::from(params.image_width_px), f64::from(params.image_height_px));
    let eye = na::Point3::new(-params.camera_offset_m, 0.0, params.camera_height_m);
    let n = params.cameras as usize;
    let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
    rng.set_stream(2);
    let (mut cameras, mut pinholes, mut casts, mut size_scales) = (vec![], vec![], vec![], vec![]);
    for k in 0..n {
        // Aim points spread evenly along the main road's centre line, south to north.
        let y = (k as f64 - (n as f64 - 1.0) / 2.0) * params.aim_spacing_m;
        let target = na::Point3::new(0.0, y, 0.0);
        let q = look_at(eye, target).ok_or("a camera looks straight down")?;
        let depth_m = (target - eye).norm();
        let focal_px = (w / 2.0) * depth_m / (params.view_width_m / 2.0);
        let pinhole = ideal_pinhole(
            focal_px,
            [w / 2.0, h / 2.0],
            [eye.x, eye.y, eye.z],
            [q.i, q.j, q.k, q.w],
        );
        // The ground homography of the pinhole, fitted to the projections of a grid of ground points.
        let (mut ground, mut image) = (Vec::new(), Vec::new());
        for i in -2..=2 {
            for j in -2..=2 {
                let g = [f64::from(i) * 10.0, y + f64::from(j) * 10.0];
                if let Some(px) = pinhole.project(na::Point3::new(g[0], g[1], 0.0)) {
                    ground.push(g);
                    image.push(px);
                }
            }
        }
        let fit = estimate_homography(&ground, &image).map_err(|e| format!("camera {}: {e}", camera_id(k)))?;
        let homography = Homography::new(fit.to_from_from).map_err(|e| format!("camera {}: {e}", camera_id(k)))?;
        cameras.push(Camera {
            camera_id: camera_id(k),
            image_width_px: params.image_width_px,
            image_height_px: params.image_height_px,
            frame_rate_hz: params.frame_rate_hz,
            model: Some(CameraModel::Homography(homography)),
        });
        pinholes.push(pinhole);
        casts.push(ColourCast::draw(&params.colour_cast, &mut rng));
        size_scales.push(1.0 + params.quality.size_bias * rng.random_range(-1.0..=1.0));
    }
    Ok(Rooftop {
        params: params.clone(),
        cameras,
        pinholes,
        casts,
        size_scales,
        crowns: trees(params),
        vehicles: traffic(params),
    })
}

fn round_to(v: f64, step: f64) -> f64 {
    (v / step).round() * step
}

impl Rooftop {
    pub fn params(&self) -> &RooftopParams {
        &self.params
    }

    pub fn cameras(&self) -> &[Camera] {
        &self.cameras
    }

    /// Every vehicle's ground position per frame (by time, then id).
    pub fn ground_truth(&self) -> Vec<GroundTruth> {
        let p = &self.params;
        let mut out = Vec::new();
        for frame in 0..p.frames() {
            for v in &self.vehicles {
                if let Some(&(at, _)) = frame.checked_sub(v.first_frame).and_then(|k| v.states.get(k as usize)) {
                    out.push(GroundTruth {
                        t_ns: p.frame_ns(frame),
                        target_id: v.id,
                        point_in_world_m: [round_to(at[0], 0.001), round_to(at[1], 0.001)],
                        velocity_mps: None,
                    });
                }
            }
        }
        out
    }

    /// Every in-view box (visibility 0 where a tree hides it) and every detection, both in order of
    /// frame, camera and vehicle; and the summary.
    pub fn detections(&self) -> (Vec<ImageTruth>, Vec<Detection>, RooftopTruth) {
        let p = &self.params;
        let q = &p.quality;
        let confusion = normalise_rows(&q.confusion);
        let (w, h) = (f64::from(p.image_width_px), f64::from(p.image_height_px));
        let n = self.cameras.len();
        let mut truth = RooftopTruth {
            vehicles: self.vehicles.len() as u64,
            vehicles_per_camera: vec![0; n],
            in_view_per_camera: vec![0; n],
            hidden_by_trees_per_camera: vec![0; n],
            detected_per_camera: vec![0; n],
            ..RooftopTruth::default()
        };
        // Per camera and vehicle: (track id, misses in a row, track class); each pair has its own stream.
        let mut tracks: Vec<Vec<Option<(u64, u32, usize)>>> = vec![vec![None; self.vehicles.len()]; n];
        let mut rngs: Vec<Vec<ChaCha8Rng>> = (0..n)
            .map(|c| {
                self.vehicles
                    .iter()
                    .map(|v| {
                        let mut r = ChaCha8Rng::seed_from_u64(p.seed);
                        r.set_stream((3 << 56) | ((c as u64) << 32) | v.id);
                        r
                    })
                    .collect()
            })
            .collect();
        let mut next_track = vec![1u64; n];
        let mut seen = vec![vec![false; self.vehicles.len()]; n];
        let base: Vec<Vec<[f64; 24]>> = self
            .casts
            .iter()
            .map(|cast| self.vehicles.iter().map(|v| histogram(v.colour, cast)).collect())
            .collect();
        let (mut image_truth, mut detections) = (Vec::new(), Vec::new());
        for frame in 0..p.frames() {
            let t_ns = p.frame_ns(frame);
            for c in 0..n {
                let pinhole = &self.pinholes[c];
                let eye = na::Point3::from(pinhole.position_in_world().expect("a pinhole has a centre").coords);
                for (i, v) in self.vehicles.iter().enumerate() {
                    let Some(&(at, heading)) = frame.checked_sub(v.first_frame).and_then(|k| v.states.get(k as usize))
                    else {
                        continue;
                    };
                    let Some(b) = project_body(pinhole, at, heading, v.size_m) else {
                        continue;
                    };
                    let full = (b[2] - b[0]) * (b[3] - b[1]);
                    let clipped = (b[2].min(w) - b[0].max(0.0)).max(0.0) * (b[3].min(h) - b[1].max(0.0)).max(0.0);
                    if full <= 0.0 || clipped < VISIBLE_SHARE * full {
                        continue;
                    }
                    truth.in_view_per_camera[c] += 1;
                    seen[c][i] = true;
                    let rng = &mut rngs[c][i];
                    let centre = na::Point3::new(at[0], at[1], v.size_m[2] / 2.0);
                    let hidden = hidden_by_tree(&eye, &centre, &self.crowns);
                    truth.hidden_by_trees_per_camera[c] += u64::from(hidden);
                    let clip = |v: f64, hi: f64| round_to(v.clamp(0.0, hi), 0.1);
                    let (l, t, r, btm) = (clip(b[0], w), clip(b[1], h), clip(b[2], w), clip(b[3], h));
                    image_truth.push(ImageTruth {
                        t_ns,
                        frame,
                        camera_id: camera_id(c),
                        target_id: v.id,
                        box_in_image: BoxPx {
                            left_px: l,
                            top_px: t,
                            width_px: round_to(r - l, 0.1),
                            height_px: round_to(btm - t, 0.1),
                        },
                        visibility: Some(if hidden { 0.0 } else { 1.0 }),
                    });
                    let missed = rng.random_bool(q.miss_probability) || hidden;
                    let track = &mut tracks[c][i];
                    if missed {
                        if let Some(t) = track {
                            t.1 += 1;
                        }
                        continue;
                    }
                    let restart = track.is_none_or(|t| t.1 >= TRACK_RESET_MISSES);
                    if restart {
                        let id = next_track[c];
                        next_track[c] += 1;
                        *track = Some((id, 0, draw_class(&confusion[v.class], rng)));
                    }
                    let (track_id, misses, class) = track.as_mut().expect("set above");
                    *misses = 0;
                    let edges = [0, 1, 2, 3].map(|k| b[k] + q.box_noise_px * standard(rng));
                    let (left, top) = (
                        round_to(edges[0].clamp(0.0, w), 0.1),
                        round_to(edges[1].clamp(0.0, h), 0.1),
                    );
                    let (right, bottom) = (
                        round_to(edges[2].clamp(0.0, w), 0.1),
                        round_to(edges[3].clamp(0.0, h), 0.1),
                    );
                    if right - left < 1.0 || bottom - top < 1.0 {
                        continue;
                    }
                    truth.detected_per_camera[c] += 1;
                    let scale = self.size_scales[c];
                    let size_m = v
                        .size_m
                        .map(|s| round_to((s * scale * (1.0 + q.size_noise * standard(rng))).max(0.05), 0.001));
                    detections.push(Detection {
                        t_ns,
                        frame,
                        camera_id: camera_id(c),
                        track_id: Some(*track_id),
                        box_in_image: BoxPx {
                            left_px: left,
                            top_px: top,
                            width_px: round_to(right - left, 0.1),
                            height_px: round_to(bottom - top, 0.1),
                        },
                        score: round_to((q.score_mean + 0.07 * standard(rng)).clamp(0.05, 1.0), 0.001),
                        class: Some(CLASSES[*class].to_string()),
                        size_m: Some(size_m),
                        hsv_histogram: crate::synth::town::quantise_histogram(&noisy_histogram(
                            &base[c][i],
                            q.histogram_noise,
                            rng,
                        )),
                        point_in_world_m: None,
                    });
                }
            }
        }
        truth.vehicles_per_camera = seen.iter().map(|s| s.iter().filter(|&&x| x).count() as u64).collect();
        truth.vehicles_seen_by_all = (0..self.vehicles.len()).filter(|&i| seen.iter().all(|s| s[i])).count() as u64;
        let (in_view, detected): (u64, u64) = (
            truth.in_view_per_camera.iter().sum(),
            truth.detected_per_camera.iter().sum(),
        );
        truth.detection_recall = if in_view > 0 {
            detected as f64 / in_view as f64
        } else {
            0.0
        };
        (image_truth, detections, truth)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn short() -> RooftopParams {
        RooftopParams {
            duration_min: 2.0,
            ..RooftopParams::default()
        }
    }

    #[test]
    fn the_same_parameters_give_the_same_scene() {
        let (a, b) = (generate(&short()).unwrap(), generate(&short()).unwrap());
        let ((ta, da, sa), (tb, db, sb)) = (a.detections(), b.detections());
        assert_eq!((ta, da), (tb, db));
        assert_eq!(sa.detected_per_camera, sb.detected_per_camera);
    }

    #[test]
    fn vehicles_stop_at_the_red_signal_and_queue_behind_each_other() {
        let p = short();
        let scene = generate(&p).unwrap();
        // Standing (under 0.1 m per frame) somewhere before the stop line on the main road.
        let standing = scene.vehicles.iter().filter(|v| {
            v.states.windows(2).any(|w| {
                let moved = (w[1].0[0] - w[0].0[0]).hypot(w[1].0[1] - w[0].0[1]);
                moved < 0.01 && w[0].0[1].abs() > STOP_LINE_M - 1.0 && w[0].0[0].abs() < 2.0 * LANE_WIDTH_M
            })
        });
        assert!(standing.count() >= 5);
        // Queues keep their gaps: two vehicles driving straight in one main-road lane, before or after the
        // intersection, are never closer than a car length.
        let straight: Vec<&Vehicle> = scene.vehicles.iter().filter(|v| v.path.points.len() == 2).collect();
        for v in &straight {
            for (k, &(at, _)) in v.states.iter().enumerate() {
                let frame = v.first_frame + k as u64;
                for o in straight.iter().filter(|o| o.id != v.id) {
                    let Some(&(bt, _)) = frame.checked_sub(o.first_frame).and_then(|j| o.states.get(j as usize)) else {
                        continue;
                    };
                    let same_lane = (at[0] - bt[0]).abs() < 1.0 && at[0].abs() < 2.0 * LANE_WIDTH_M;
                    let outside = at[1].abs() > STOP_LINE_M && bt[1].abs() > STOP_LINE_M;
                    if same_lane && outside {
                        let d = (at[1] - bt[1]).abs();
                        assert!(d > 3.0, "vehicles {} and {} {d} m apart at frame {frame}", v.id, o.id);
                    }
                }
            }
        }
    }

    #[test]
    fn trees_hide_vehicles_in_some_views_only_and_the_views_overlap() {
        let scene = generate(&short()).unwrap();
        let (truth_boxes, _, truth) = scene.detections();
        let hidden = &truth.hidden_by_trees_per_camera;
        assert!(hidden.iter().filter(|&&h| h > 0).count() >= 2, "{hidden:?}");
        assert!(hidden.contains(&0), "{hidden:?}");
        assert!(truth.vehicles_seen_by_all > 0);
        assert_eq!(truth_boxes.len() as u64, truth.in_view_per_camera.iter().sum::<u64>());
        assert!(
            truth.detection_recall > 0.7 && truth.detection_recall < 0.99,
            "{}",
            truth.detection_recall
        );
    }

    #[test]
    fn the_homographies_agree_with_the_cameras_that_drew_the_boxes() {
        let scene = generate(&short()).unwrap();
        for (camera, pinhole) in scene.cameras.iter().zip(&scene.pinholes) {
            let model = camera.model.as_ref().unwrap();
            for px in [[320.0, 240.0], [40.0, 440.0], [600.0, 30.0]] {
                let g = pinhole.ground_point(px).unwrap();
                let back = model.ground_point(px).unwrap();
                assert!(
                    (back[0] - g[0]).hypot(back[1] - g[1]) < 1e-3,
                    "{px:?}: {g:?} against {back:?}"
                );
            }
        }
    }
}
