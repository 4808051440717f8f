//! Scene records: cameras, ground truth in the image and on the ground, detections — the common input of
//! every stage. `traffic` holds what the cross-camera scenes add (areas, GPS, transits, identities).

pub mod traffic;
pub mod viz;

use crate::geometry::{CameraModel, Pinhole};
use crate::log::record::Record;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// A calibrated camera: image size, frame rate and how it maps the world to its image.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Camera {
    /// Identifier derived from the data, e.g. `cam_1` or `View_001`.
    pub camera_id: String,
    pub image_width_px: u32,
    pub image_height_px: u32,
    pub frame_rate_hz: f64,
    /// The camera model and its calibration; absent for uncalibrated sources (MOTChallenge sequences).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<CameraModel>,
}

/// Where one target is on the ground plane at one time.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct GroundTruth {
    /// Data time, nanoseconds.
    pub t_ns: u64,
    /// Identity, stable over the whole scene.
    pub target_id: u64,
    /// Position on the ground plane (z = 0), metres.
    pub point_in_world_m: [f64; 2],
    /// Velocity on the ground plane, metres per second, where the source gives it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub velocity_mps: Option<[f64; 2]>,
}

/// An axis-aligned box in an image, pixels (origin top-left, y down).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct BoxPx {
    pub left_px: f64,
    pub top_px: f64,
    pub width_px: f64,
    pub height_px: f64,
}

impl BoxPx {
    /// The middle of the bottom edge: where a standing person or a vehicle touches the ground.
    pub fn foot_point(&self) -> [f64; 2] {
        [self.left_px + self.width_px / 2.0, self.top_px + self.height_px]
    }
}

/// Where one target appears in one camera's image at one frame (annotated ground truth).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ImageTruth {
    /// Data time, nanoseconds.
    pub t_ns: u64,
    /// Frame number in the camera's sequence, as the source counts it.
    pub frame: u64,
    pub camera_id: String,
    /// Identity, stable over the scene (the same as in `GroundTruth` where both exist).
    pub target_id: u64,
    pub box_in_image: BoxPx,
    /// Fraction of the target that is visible, 0..1, where the source gives it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub visibility: Option<f64>,
}

/// A detector's (or a tracker's) output in one camera's image at one frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Detection {
    /// Data time, nanoseconds.
    pub t_ns: u64,
    pub frame: u64,
    pub camera_id: String,
    /// Single-camera track id, when the source is a tracker.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub track_id: Option<u64>,
    pub box_in_image: BoxPx,
    /// Confidence in [0, 1] or the source's own scale (MOTChallenge results keep theirs).
    pub score: f64,
    /// Detected class label (e.g. `sedan`), when the detector classifies.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub class: Option<String>,
    /// Estimated 3-D size: length, width, height in metres.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub size_m: Option<[f64; 3]>,
    /// Colour histogram: 24 HSV bins (8 hue, 8 saturation, 8 value), each group summing to 1.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub hsv_histogram: Vec<f64>,
    /// Position on the ground plane, metres, when the source gives it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub point_in_world_m: Option<[f64; 2]>,
}

/// What ground truth reads of a [`Detection`] (`eval::scene::scene_truth`): where and when, and the track
/// an identity may label. `tracklets::compact::decode_labelled` decodes a message straight into it.
#[derive(Clone, Debug, PartialEq)]
pub struct LabelledDetection {
    pub t_ns: u64,
    pub camera_id: String,
    pub track_id: Option<u64>,
    pub box_in_image: BoxPx,
    pub point_in_world_m: Option<[f64; 2]>,
}

impl LabelledDetection {
    pub fn of(d: &Detection) -> Self {
        LabelledDetection {
            t_ns: d.t_ns,
            camera_id: d.camera_id.clone(),
            track_id: d.track_id,
            box_in_image: d.box_in_image,
            point_in_world_m: d.point_in_world_m,
        }
    }
}

impl Record for Camera {
    const SCHEMA_NAME: &'static str = "argus.Camera";
    fn examples() -> Vec<Self> {
        vec![Camera {
            camera_id: "cam_1".into(),
            image_width_px: 1920,
            image_height_px: 1080,
            frame_rate_hz: 25.0,
            model: Some(CameraModel::Pinhole(Pinhole {
                fx_px: 1400.0,
                fy_px: 1400.0,
                cx_px: 960.0,
                cy_px: 540.0,
                position_in_world_m: [-12.0, -12.0, 6.0],
                world_from_camera_xyzw: [0.0, 0.0, 0.0, 1.0],
                distortion: [0.0; 5],
            })),
        }]
    }
}

impl Record for GroundTruth {
    const SCHEMA_NAME: &'static str = "argus.GroundTruth";
    fn examples() -> Vec<Self> {
        vec![
            GroundTruth {
                t_ns: 40_000_000,
                target_id: 3,
                point_in_world_m: [1.5, -2.25],
                velocity_mps: Some([1.2, 0.0]),
            },
            GroundTruth {
                t_ns: 80_000_000,
                target_id: 4,
                point_in_world_m: [0.0, 7.5],
                velocity_mps: None,
            },
        ]
    }
}

const EXAMPLE_BOX: BoxPx = BoxPx {
    left_px: 499.2,
    top_px: 157.7,
    width_px: 31.0,
    height_px: 75.2,
};

impl Record for ImageTruth {
    const SCHEMA_NAME: &'static str = "argus.ImageTruth";
    fn examples() -> Vec<Self> {
        vec![
            ImageTruth {
                t_ns: 142_857_143,
                frame: 1,
                camera_id: "View_001".into(),
                target_id: 9,
                box_in_image: EXAMPLE_BOX,
                visibility: None,
            },
            ImageTruth {
                t_ns: 0,
                frame: 0,
                camera_id: "cam_2".into(),
                target_id: 1,
                box_in_image: EXAMPLE_BOX,
                visibility: Some(0.4),
            },
        ]
    }
}

impl Record for Detection {
    const SCHEMA_NAME: &'static str = "argus.Detection";
    fn examples() -> Vec<Self> {
        vec![
            Detection {
                t_ns: 40_000_000,
                frame: 2,
                camera_id: "TUD-Campus".into(),
                track_id: Some(3),
                box_in_image: EXAMPLE_BOX,
                score: 1.0,
                class: None,
                size_m: None,
                hsv_histogram: Vec::new(),
                point_in_world_m: None,
            },
            Detection {
                t_ns: 1_500_000_000,
                frame: 9,
                camera_id: "cam_3".into(),
                track_id: None,
                box_in_image: EXAMPLE_BOX,
                score: 0.87,
                class: Some("sedan".into()),
                size_m: Some([4.6, 1.8, 1.5]),
                hsv_histogram: [0.125; 24].to_vec(),
                point_in_world_m: Some([12.0, -3.5]),
            },
        ]
    }
}
