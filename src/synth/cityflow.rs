//! A scene of ground-homography cameras (the rooftop's) written out in the CityFlow / AI City Challenge layout
//! that `argus ingest cityflow` reads: `train/S01/c001/{calibration.txt, seqinfo.ini, det/det_argus.txt,
//! gt/gt.txt}`, `cam_timestamp/S01.txt` and `cam_framenum/S01.txt`.
//!
//! Camera k (0-based) starts `k · start_step_s` into the scene (rounded to a frame), so the start times of the
//! layout are exercised: its files number frames from 1 at that start, and boxes before it are left out.
//! Pixels are written 0-based, as the challenge's are, each number in the shortest decimal that reads back to
//! the same `f64`. The GPS homography is the camera's ground homography composed with the tangent plane at
//! `origin_deg`. `seqinfo.ini` (MOTChallenge's, not CityFlow's) carries the image size and frame rate, which
//! CityFlow keeps in its videos. Nothing here writes a file; the command does.

use crate::geometry::{gps_from_ground, CameraModel};
use crate::scene::{Camera, Detection, ImageTruth};
use crate::synth::rooftop::RooftopParams;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::fmt::Write;

/// Parameters of `argus synth cityflow`: the rooftop scene and how it is laid out.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct CityflowSynthParams {
    /// The scene (every key of `argus synth rooftop`).
    pub scene: RooftopParams,
    /// The scenario folder's name.
    pub scenario: String,
    /// Latitude and longitude of the scene's ground origin, degrees.
    pub origin_deg: [f64; 2],
    /// Camera k's video starts k times this into the scene, seconds.
    pub start_step_s: f64,
    /// The detector file's name in each camera's `det/` (without `.txt`).
    pub detector: String,
}

impl Default for CityflowSynthParams {
    fn default() -> Self {
        CityflowSynthParams {
            scene: RooftopParams::default(),
            scenario: "S01".into(),
            origin_deg: [42.5, -90.7],
            start_step_s: 1.0,
            detector: "det_argus".into(),
        }
    }
}

impl CityflowSynthParams {
    pub fn validate(&self) -> Result<(), String> {
        self.scene.validate()?;
        let [lat, lon] = self.origin_deg;
        if !((-89.0..=89.0).contains(&lat) && (-180.0..=180.0).contains(&lon)) {
            return Err(format!(
                "origin_deg must be [latitude in [-89, 89], longitude in [-180, 180]], got {:?}",
                self.origin_deg
            ));
        }
        if !(self.start_step_s.is_finite() && self.start_step_s >= 0.0) {
            return Err(format!("start_step_s must be a number ≥ 0, got {}", self.start_step_s));
        }
        for (name, v) in [("scenario", &self.scenario), ("detector", &self.detector)] {
            if v.is_empty() || v.contains(['/', '\\']) || v.starts_with('.') {
                return Err(format!("{name} must be a plain folder or file name, got {v:?}"));
            }
        }
        Ok(())
    }
}

/// CityFlow's camera name of the k-th camera (0-based): `c001`, `c002`, ...
pub fn camera_name(k: usize) -> String {
    format!("c{:03}", k + 1)
}

/// The layout's files (relative path, contents) of a scene whose frames are numbered from 0 at time 0 and
/// that has `frames` frames. `cameras` must carry ground homographies; `truth` and `detections` must be of
/// those cameras.
pub fn layout(
    params: &CityflowSynthParams,
    cameras: &[Camera],
    frames: u64,
    truth: &[ImageTruth],
    detections: &[Detection],
) -> Result<Vec<(String, String)>, String> {
    let scenario = &params.scenario;
    let ground_from_gps = gps_from_ground(params.origin_deg)
        .try_inverse()
        .ok_or("the tangent plane at origin_deg is singular")?;
    let (mut offsets, mut counts) = (String::new(), String::new());
    let mut files = Vec::new();
    let index = |id: &str| cameras.iter().position(|c| c.camera_id == id);
    // Per camera: its first scene frame, and its rows of truth and detections.
    let mut starts = Vec::new();
    for (k, camera) in cameras.iter().enumerate() {
        let Some(CameraModel::Homography(h)) = &camera.model else {
            return Err(format!("camera {}: expected a ground homography", camera.camera_id));
        };
        let start = ((k as f64 * params.start_step_s * camera.frame_rate_hz).round() as u64).min(frames);
        starts.push(start);
        let name = camera_name(k);
        let m = h.image_from_ground() * ground_from_gps;
        let rows: Vec<String> = (0..3)
            .map(|r| format!("{} {} {}", m[(r, 0)], m[(r, 1)], m[(r, 2)]))
            .collect();
        let dir = format!("train/{scenario}/{name}");
        files.push((
            format!("{dir}/calibration.txt"),
            format!("Homography matrix: {}\n", rows.join(";")),
        ));
        files.push((
            format!("{dir}/seqinfo.ini"),
            format!(
                "[Sequence]\nname={name}\nframeRate={}\nseqLength={}\nimWidth={}\nimHeight={}\n",
                camera.frame_rate_hz,
                frames - start,
                camera.image_width_px,
                camera.image_height_px
            ),
        ));
        writeln!(offsets, "{name} {}", start as f64 / camera.frame_rate_hz).expect("writing to a string");
        writeln!(counts, "{name} {}", frames - start).expect("writing to a string");
    }
    let mut gt = vec![String::new(); cameras.len()];
    let mut det = vec![String::new(); cameras.len()];
    let local = |k: usize, frame: u64| (frame >= starts[k]).then(|| frame - starts[k] + 1);
    for g in truth {
        let k = index(&g.camera_id).ok_or_else(|| format!("truth of unknown camera {}", g.camera_id))?;
        if let Some(f) = local(k, g.frame) {
            let b = g.box_in_image;
            writeln!(
                gt[k],
                "{f},{},{},{},{},{},1,-1,-1,-1",
                g.target_id, b.left_px, b.top_px, b.width_px, b.height_px
            )
            .expect("writing to a string");
        }
    }
    for d in detections {
        let k = index(&d.camera_id).ok_or_else(|| format!("detection of unknown camera {}", d.camera_id))?;
        if let Some(f) = local(k, d.frame) {
            let b = d.box_in_image;
            writeln!(
                det[k],
                "{f},-1,{},{},{},{},{},-1,-1,-1",
                b.left_px, b.top_px, b.width_px, b.height_px, d.score
            )
            .expect("writing to a string");
        }
    }
    for (k, (gt, det)) in gt.into_iter().zip(det).enumerate() {
        let dir = format!("train/{scenario}/{}", camera_name(k));
        files.push((format!("{dir}/gt/gt.txt"), gt));
        files.push((format!("{dir}/det/{}.txt", params.detector), det));
    }
    files.push((format!("cam_timestamp/{scenario}.txt"), offsets));
    files.push((format!("cam_framenum/{scenario}.txt"), counts));
    files.sort();
    Ok(files)
}
