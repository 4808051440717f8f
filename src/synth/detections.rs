//! A simulated detector over a scene's ground truth: each camera's annotated boxes become detections with
//! the detector's imperfections as parameters (misses, box noise, false alarms), seeded and deterministic.
//!
//! This is what lets the cross-camera chain (tracklets → score → associate → eval) run on scenes that ship
//! annotations but no detections, such as WILDTRACK. The tracker, not the detector, makes fragments.

use crate::scene::traffic::CrossCameraIdentity;
use crate::scene::{BoxPx, Camera, Detection, ImageTruth};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Poisson, StandardNormal};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet};

/// The simulated detector's imperfections.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct DetectorParams {
    /// Seed of the random generator.
    pub seed: u64,
    /// Chance that a ground-truth box is not detected, 0..1.
    pub miss_rate: f64,
    /// Standard deviation of the noise added to each edge of a detected box, pixels.
    pub box_noise_px: f64,
    /// Mean number of false alarms per frame and camera (Poisson); a false alarm has the size of a random
    /// true box of its camera, anywhere in the image.
    pub false_alarms_per_frame: f64,
    /// Class of detections whose target has no class in the scene's /scene/identities.
    pub default_class: String,
    /// Score of a detection of a true box and of a false alarm, 0..1.
    pub true_score: f64,
    pub false_alarm_score: f64,
    /// How detections number their frames: `sequence` counts the frames the detector looked at (0, 1, 2,
    /// ...; WILDTRACK annotates every fifth video frame, and a tracker counts its misses and spans in the
    /// detector's frames), `source` keeps the scene's frame numbers.
    pub frame_numbers: FrameNumbers,
}

/// See [`DetectorParams::frame_numbers`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum FrameNumbers {
    Sequence,
    Source,
}

impl Default for DetectorParams {
    fn default() -> Self {
        DetectorParams {
            seed: 1,
            miss_rate: 0.1,
            box_noise_px: 2.0,
            false_alarms_per_frame: 0.2,
            default_class: "human".into(),
            true_score: 0.9,
            false_alarm_score: 0.5,
            frame_numbers: FrameNumbers::Sequence,
        }
    }
}

impl DetectorParams {
    /// Checks the parameters the detector cannot work with.
    pub fn validate(&self) -> Result<(), String> {
        let unit = [
            ("miss_rate", self.miss_rate),
            ("true_score", self.true_score),
            ("false_alarm_score", self.false_alarm_score),
        ];
        for (name, v) in unit {
            if !(0.0..=1.0).contains(&v) {
                return Err(format!("{name} must be in [0, 1], got {v}"));
            }
        }
        for (name, v) in [
            ("box_noise_px", self.box_noise_px),
            ("false_alarms_per_frame", self.false_alarms_per_frame),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("{name} must be a non-negative number, got {v}"));
            }
        }
        if self.false_alarms_per_frame > 1000.0 {
            return Err(format!(
                "false_alarms_per_frame must be at most 1000, got {}",
                self.false_alarms_per_frame
            ));
        }
        if self.default_class.is_empty() {
            return Err("default_class must not be empty".into());
        }
        Ok(())
    }
}

/// What the detector made, with counts for the provenance.
#[derive(Debug, Default)]
pub struct DetectorOutput {
    /// Sorted by time, camera, then box (true detections before false alarms of a frame).
    pub detections: Vec<Detection>,
    pub stats: DetectorStats,
}

#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct DetectorStats {
    pub truth_boxes: u64,
    pub detected: u64,
    pub missed: u64,
    pub false_alarms: u64,
    /// Noisy boxes that had to be clipped to their image (or grown to one pixel).
    pub clipped: u64,
    /// Truth boxes of cameras missing from the scene's cameras (no image size; not detected).
    pub unknown_camera_boxes: u64,
    /// Detections whose class came from the scene's identities.
    pub classes_from_identities: u64,
}

/// Simulates the detector on every camera's frames. A frame is a (time, frame number) at which any camera
/// has a truth box, numbered as `frame_numbers` says; every camera is looked at in every frame, so false alarms also fall in empty views.
/// Each (camera, frame) draws from its own generator seeded by (seed, camera, frame), so the result does
/// not depend on the order of the records or on the other cameras.
pub fn detect(
    cameras: &[Camera],
    truth: &[ImageTruth],
    identities: &[CrossCameraIdentity],
    params: &DetectorParams,
) -> DetectorOutput {
    let mut stats = DetectorStats::default();
    let classes: BTreeMap<u64, &str> = identities
        .iter()
        .filter_map(|i| i.class.as_deref().map(|c| (i.global_id, c)))
        .collect();
    let frames: BTreeSet<(u64, u64)> = truth.iter().map(|t| (t.t_ns, t.frame)).collect();
    let mut by_view: BTreeMap<(u64, &str), Vec<&ImageTruth>> = BTreeMap::new();
    let mut sizes: BTreeMap<&str, Vec<[f64; 2]>> = BTreeMap::new();
    for t in truth {
        by_view.entry((t.t_ns, t.camera_id.as_str())).or_default().push(t);
        sizes
            .entry(t.camera_id.as_str())
            .or_default()
            .push([t.box_in_image.width_px, t.box_in_image.height_px]);
    }
    let known: BTreeSet<&str> = cameras.iter().map(|c| c.camera_id.as_str()).collect();
    stats.unknown_camera_boxes = truth.iter().filter(|t| !known.contains(t.camera_id.as_str())).count() as u64;
    stats.truth_boxes = truth.len() as u64 - stats.unknown_camera_boxes;

    let mut detections = Vec::new();
    for (sequence, &(t_ns, source_frame)) in frames.iter().enumerate() {
        let frame = match params.frame_numbers {
            FrameNumbers::Sequence => sequence as u64,
            FrameNumbers::Source => source_frame,
        };
        for (camera_index, camera) in cameras.iter().enumerate() {
            let mut rng = view_rng(params.seed, camera_index as u64, frame);
            let mut boxes: Vec<&ImageTruth> = by_view
                .get(&(t_ns, camera.camera_id.as_str()))
                .cloned()
                .unwrap_or_default();
            boxes.sort_by(|a, b| {
                a.target_id
                    .cmp(&b.target_id)
                    .then(box_order(&a.box_in_image, &b.box_in_image))
            });
            let mut view = Vec::new();
            for t in boxes {
                // Every box draws the same numbers whether or not it is missed, so the miss rate changes which
                // boxes are kept, not the noise of the others.
                let missed = rng.random::<f64>() < params.miss_rate;
                let noise: [f64; 4] = std::array::from_fn(|_| rng.sample::<f64, _>(StandardNormal));
                if missed {
                    stats.missed += 1;
                    continue;
                }
                let (b, clipped) = noisy_box(&t.box_in_image, noise, params.box_noise_px, camera);
                stats.clipped += u64::from(clipped);
                let class = match classes.get(&t.target_id) {
                    Some(c) => {
                        stats.classes_from_identities += 1;
                        c.to_string()
                    }
                    None => params.default_class.clone(),
                };
                view.push(detection(camera, t_ns, frame, b, params.true_score, class));
                stats.detected += 1;
            }
            view.sort_by(|a, b| box_order(&a.box_in_image, &b.box_in_image));
            if params.false_alarms_per_frame > 0.0 {
                let n = Poisson::new(params.false_alarms_per_frame)
                    .expect("validated: the rate is positive and finite")
                    .sample(&mut rng) as u64;
                let camera_sizes = sizes.get(camera.camera_id.as_str()).map_or(&[][..], |s| &s[..]);
                for _ in 0..n {
                    let b = false_alarm_box(&mut rng, camera, camera_sizes);
                    view.push(detection(
                        camera,
                        t_ns,
                        frame,
                        b,
                        params.false_alarm_score,
                        params.default_class.clone(),
                    ));
                    stats.false_alarms += 1;
                }
            }
            detections.extend(view);
        }
    }
    DetectorOutput { detections, stats }
}

fn view_rng(seed: u64, camera_index: u64, frame: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    // One stream per (camera, frame): ChaCha's stream id and word position keep them apart.
    rng.set_stream(camera_index);
    rng.set_word_pos(u128::from(frame) << 20);
    rng
}

fn detection(camera: &Camera, t_ns: u64, frame: u64, b: BoxPx, score: f64, class: String) -> Detection {
    Detection {
        t_ns,
        frame,
        camera_id: camera.camera_id.clone(),
        track_id: None,
        box_in_image: b,
        score,
        class: Some(class),
        size_m: None,
        hsv_histogram: Vec::new(),
        point_in_world_m: None,
    }
}

fn box_order(a: &BoxPx, b: &BoxPx) -> std::cmp::Ordering {
    let key = |b: &BoxPx| [b.left_px, b.top_px, b.width_px, b.height_px];
    key(a)
        .iter()
        .zip(key(b).iter())
        .map(|(x, y)| x.total_cmp(y))
        .find(|o| o.is_ne())
        .unwrap_or(std::cmp::Ordering::Equal)
}

/// The box with noise of `sd_px` on each edge (left, top, right, bottom), kept inside the image and at least
/// one pixel wide and high. Zero noise gives the box back unchanged.
fn noisy_box(b: &BoxPx, noise: [f64; 4], sd_px: f64, camera: &Camera) -> (BoxPx, bool) {
    if sd_px == 0.0 {
        return (*b, false);
    }
    let width = f64::from(camera.image_width_px);
    let height = f64::from(camera.image_height_px);
    let raw = [
        b.left_px + sd_px * noise[0],
        b.top_px + sd_px * noise[1],
        b.left_px + b.width_px + sd_px * noise[2],
        b.top_px + b.height_px + sd_px * noise[3],
    ];
    let left = raw[0].clamp(0.0, width - 1.0);
    let top = raw[1].clamp(0.0, height - 1.0);
    let right = raw[2].clamp(left + 1.0, width);
    let bottom = raw[3].clamp(top + 1.0, height);
    let clipped = [left, top, right, bottom] != raw;
    (
        BoxPx {
            left_px: left,
            top_px: top,
            width_px: right - left,
            height_px: bottom - top,
        },
        clipped,
    )
}

/// A false alarm: the size of a random true box of the camera (a tenth of the image when it has none),
/// uniformly placed inside the image.
fn false_alarm_box(rng: &mut ChaCha8Rng, camera: &Camera, sizes: &[[f64; 2]]) -> BoxPx {
    let width = f64::from(camera.image_width_px);
    let height = f64::from(camera.image_height_px);
    let [w, h] = if sizes.is_empty() {
        [width / 10.0, height / 10.0]
    } else {
        sizes[rng.random_range(0..sizes.len())]
    };
    let (w, h) = (w.min(width), h.min(height));
    BoxPx {
        left_px: rng.random::<f64>() * (width - w),
        top_px: rng.random::<f64>() * (height - h),
        width_px: w,
        height_px: h,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn camera(id: &str) -> Camera {
        Camera {
            camera_id: id.into(),
            image_width_px: 640,
            image_height_px: 480,
            frame_rate_hz: 2.0,
            model: None,
        }
    }

    fn truth(t: u64, camera: &str, id: u64, left: f64) -> ImageTruth {
        ImageTruth {
            t_ns: t * 500_000_000,
            frame: t * 5,
            camera_id: camera.into(),
            target_id: id,
            box_in_image: BoxPx {
                left_px: left,
                top_px: 100.0,
                width_px: 40.0,
                height_px: 100.0,
            },
            visibility: None,
        }
    }

    fn scene() -> (Vec<Camera>, Vec<ImageTruth>) {
        let cameras = vec![camera("a"), camera("b")];
        let mut boxes = Vec::new();
        for t in 0..50 {
            boxes.push(truth(t, "a", 1, 10.0 + t as f64));
            boxes.push(truth(t, "a", 2, 300.0));
            boxes.push(truth(t, "b", 1, 600.0 + t as f64 * 0.1));
        }
        (cameras, boxes)
    }

    #[test]
    fn a_perfect_detector_gives_the_truth_boxes() {
        let (cameras, truth) = scene();
        let params = DetectorParams {
            miss_rate: 0.0,
            box_noise_px: 0.0,
            false_alarms_per_frame: 0.0,
            frame_numbers: FrameNumbers::Source,
            ..DetectorParams::default()
        };
        let out = detect(&cameras, &truth, &[], &params);
        let mut got: Vec<_> = out
            .detections
            .iter()
            .map(|d| (d.t_ns, d.frame, d.camera_id.clone(), format!("{:?}", d.box_in_image)))
            .collect();
        let mut want: Vec<_> = truth
            .iter()
            .map(|t| (t.t_ns, t.frame, t.camera_id.clone(), format!("{:?}", t.box_in_image)))
            .collect();
        got.sort();
        want.sort();
        assert_eq!(got, want);
        assert!(out
            .detections
            .iter()
            .all(|d| d.class.as_deref() == Some("human") && d.hsv_histogram.is_empty()));
        assert_eq!(out.stats.missed + out.stats.false_alarms + out.stats.clipped, 0);
        // Counted in the detector's frames, the same detections are numbered 0, 1, 2, ...
        let sequence = detect(
            &cameras,
            &truth,
            &[],
            &DetectorParams {
                frame_numbers: FrameNumbers::Sequence,
                ..params
            },
        );
        let frames: BTreeSet<u64> = sequence.detections.iter().map(|d| d.frame).collect();
        assert_eq!(frames, (0..50).collect());
        assert!(sequence
            .detections
            .iter()
            .zip(&out.detections)
            .all(|(a, b)| a.box_in_image == b.box_in_image));
    }

    #[test]
    fn imperfections_follow_their_parameters_and_the_seed() {
        let (cameras, truth) = scene();
        let params = DetectorParams {
            miss_rate: 0.2,
            box_noise_px: 2.0,
            false_alarms_per_frame: 0.5,
            ..DetectorParams::default()
        };
        let out = detect(&cameras, &truth, &[], &params);
        let s = &out.stats;
        assert_eq!(s.detected + s.missed, truth.len() as u64);
        let miss = s.missed as f64 / truth.len() as f64;
        assert!((0.1..0.3).contains(&miss), "miss rate {miss}");
        // 50 frames × 2 cameras × 0.5: about 50 false alarms.
        assert!((25..80).contains(&s.false_alarms), "{} false alarms", s.false_alarms);
        assert_eq!(out.detections.len() as u64, s.detected + s.false_alarms);
        let again = detect(&cameras, &truth, &[], &params);
        assert_eq!(out.detections, again.detections);
        let other = detect(
            &cameras,
            &truth,
            &[],
            &DetectorParams {
                seed: 2,
                ..params.clone()
            },
        );
        assert_ne!(out.detections, other.detections);
        // The order of the input records does not matter.
        let mut reversed = truth.clone();
        reversed.reverse();
        assert_eq!(detect(&cameras, &reversed, &[], &params).detections, out.detections);
    }

    #[test]
    fn classes_come_from_the_identities_where_known() {
        let (cameras, truth) = scene();
        let identities = vec![CrossCameraIdentity {
            camera_id: "a".into(),
            track_id: 7,
            global_id: 2,
            class: Some("cyclist".into()),
        }];
        let params = DetectorParams {
            false_alarms_per_frame: 0.0,
            ..DetectorParams::default()
        };
        let out = detect(&cameras, &truth, &identities, &params);
        let cyclists = out
            .detections
            .iter()
            .filter(|d| d.class.as_deref() == Some("cyclist"))
            .count();
        assert_eq!(cyclists as u64, out.stats.classes_from_identities);
        assert!(cyclists > 30, "{cyclists}");
    }
}
