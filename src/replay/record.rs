//! The replay's records: per frame the decision's value and bound, per frame and camera the chosen
//! setting with its view, visibilities and information terms, and per frame and track the filter's state
//! with its covariance.

use crate::log::record::Record;
use crate::replay::camera::Setting;
use crate::replay::params::{Objective, Search, Strategy};
use crate::scene::BoxPx;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// One frame's decision (`/replay/frames`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ReplayFrame {
    /// Data time, nanoseconds.
    pub t_ns: u64,
    /// Frame index from 0 in the scene's ground truth.
    pub frame: u64,
    pub strategy: Strategy,
    pub objective: Objective,
    pub search: Search,
    /// Expected information about the tracked targets of the chosen joint setting, nats (unweighted).
    pub targets_nats: f64,
    /// Expected information about not-yet-detected targets (the exploration grid, eq. (10)), nats
    /// (unweighted).
    pub exploration_nats: f64,
    /// The objective f(S) = w_t · targets + w_e · exploration, nats.
    pub total_nats: f64,
    /// f(S) + Σ_c max_a Δ((c, a) | S): the bound on the best joint setting's objective, nats.
    pub bound_nats: f64,
    /// How far `total_nats` may lie above the exact objective of the chosen settings where the search
    /// bounded detection subsets rather than enumerating them, nats (absent: 0, the exact path decided).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub loss_bound_nats: f64,
    /// Objective evaluations the search made.
    pub evaluations: u64,
    /// Tracks alive after this frame's observations.
    pub tracks: u64,
    /// Tracks started at this frame.
    pub tracks_started: u64,
    /// Tracks lost at this frame.
    pub tracks_lost: u64,
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

/// One track's visibility w_c(a) in one camera's chosen view.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TrackVisibility {
    pub track_id: u64,
    /// Probability that the track's predicted observation falls in the view, 0..1.
    pub w: f64,
}

/// The best other setting of a camera given the others' choices.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Alternative {
    pub setting: Setting,
    /// The joint objective with this setting instead, nats.
    pub total_nats: f64,
}

/// One camera's setting at one frame (`/replay/cameras`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ReplayCamera {
    /// Data time, nanoseconds.
    pub t_ns: u64,
    pub frame: u64,
    pub camera_id: String,
    /// The chosen setting and its index in the camera's settings grid (0: the wide view).
    pub setting: Setting,
    pub setting_index: u64,
    /// The chosen view: the crop of the full frame, full-frame pixels.
    pub view_in_image: BoxPx,
    /// The view's border cast onto the ground (corners and edge midpoints, clockwise from top-left), metres.
    pub view_on_ground_m: Vec<[f64; 2]>,
    /// What this camera adds to the targets term given the other cameras' choices, nats.
    pub targets_nats: f64,
    /// What this camera adds to the exploration term given the others, nats.
    pub exploration_nats: f64,
    /// max_a Δ((c, a) | S), the most a further look of this camera could add, nats (the bound's share).
    pub best_extra_gain_nats: f64,
    /// The best other setting given the others, when there is one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub runner_up: Option<Alternative>,
    /// Visibility of every track (before this frame's observations) with w > 0, by track id.
    pub visibility: Vec<TrackVisibility>,
    /// Tracks this camera observed at this frame.
    pub observed_track_ids: Vec<u64>,
    /// Tracks this camera's detections started at this frame.
    pub started_track_ids: Vec<u64>,
}

/// Where a track is in its life.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum TrackStatus {
    /// Started at this frame by a detection.
    Started,
    /// Continued (observed or predicted only).
    Tracked,
    /// More than the allowed frames without observation.
    LostUnobserved,
    /// Its target left the scene.
    LostLeftScene,
    /// Its target left every camera's maximal field of view.
    LostLeftView,
    /// An observation's box did not overlap the box expected from the prediction.
    LostNoOverlap,
}

/// One track at one frame, after the frame's observations (`/replay/tracks`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ReplayTrack {
    /// Data time, nanoseconds.
    pub t_ns: u64,
    pub frame: u64,
    /// Track identity: 1, 2, … in the order tracks start.
    pub track_id: u64,
    /// The ground-truth target it follows.
    pub target_id: u64,
    pub status: TrackStatus,
    /// Estimated position on the ground, metres.
    pub point_in_world_m: [f64; 2],
    /// Estimated velocity, m/s.
    pub velocity_mps: [f64; 2],
    /// Covariance of [x, y, vx, vy] (m, m/s), row-major 4 × 4.
    pub covariance: Vec<f64>,
    /// Differential entropy of the estimate, ½·ln((2πe)⁴ |P|), nats.
    pub entropy_nats: f64,
    /// Cameras that observed it at this frame, in camera order.
    pub observed_by: Vec<String>,
    /// Frames since its last observation.
    pub frames_unobserved: u64,
    /// `mi-single`: the camera whose own filter this is (absent: the filter all cameras share).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub camera_id: Option<String>,
}

/// One ground-truth target at one frame, after the frame's observations (`/replay/targets`): what the
/// metrics of `argus eval replay` need.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ReplayTarget {
    /// Data time, nanoseconds.
    pub t_ns: u64,
    pub frame: u64,
    pub target_id: u64,
    /// Its true position on the ground, metres.
    pub point_in_world_m: [f64; 2],
    /// Cameras whose maximal field of view (the full frame) shows it, not occluded, in camera order.
    pub visible_in: Vec<String>,
    /// Cameras that observed or detected it at this frame, in camera order.
    pub observed_by: Vec<String>,
    /// Whether a live track follows it after this frame.
    pub tracked: bool,
    /// Its largest apparent box area among the cameras that observed it, in the zoomed image, px².
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub apparent_area_px2: Option<f64>,
    /// The same box's area at zoom 1 (the full frame), px².
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub area_at_zoom_1_px2: Option<f64>,
}

impl Record for ReplayFrame {
    const SCHEMA_NAME: &'static str = "argus.ReplayFrame";
    fn examples() -> Vec<Self> {
        vec![ReplayFrame {
            t_ns: 200_000_000,
            frame: 1,
            strategy: Strategy::Mi,
            objective: Objective::Exact,
            search: Search::Greedy,
            targets_nats: 3.2,
            exploration_nats: 0.4,
            total_nats: 3.6,
            bound_nats: 5.1,
            loss_bound_nats: 0.0,
            evaluations: 410,
            tracks: 2,
            tracks_started: 1,
            tracks_lost: 0,
        }]
    }
}

impl Record for ReplayCamera {
    const SCHEMA_NAME: &'static str = "argus.ReplayCamera";
    fn examples() -> Vec<Self> {
        let setting = Setting {
            pan_px: 1280.0,
            tilt_px: 720.0,
            zoom: 3.0,
        };
        vec![
            ReplayCamera {
                t_ns: 200_000_000,
                frame: 1,
                camera_id: "cam_1".into(),
                setting,
                setting_index: 17,
                view_in_image: BoxPx {
                    left_px: 960.0,
                    top_px: 540.0,
                    width_px: 640.0,
                    height_px: 360.0,
                },
                view_on_ground_m: vec![[1.0, 2.0], [3.0, 2.0], [3.0, 4.0]],
                targets_nats: 2.5,
                exploration_nats: 0.1,
                best_extra_gain_nats: 0.7,
                runner_up: Some(Alternative {
                    setting: Setting {
                        pan_px: 960.0,
                        tilt_px: 540.0,
                        zoom: 1.0,
                    },
                    total_nats: 3.1,
                }),
                visibility: vec![TrackVisibility { track_id: 1, w: 0.93 }],
                observed_track_ids: vec![1],
                started_track_ids: vec![2],
            },
            ReplayCamera {
                t_ns: 0,
                frame: 0,
                camera_id: "cam_2".into(),
                setting,
                setting_index: 0,
                view_in_image: BoxPx {
                    left_px: 0.0,
                    top_px: 0.0,
                    width_px: 1920.0,
                    height_px: 1080.0,
                },
                view_on_ground_m: Vec::new(),
                targets_nats: 0.0,
                exploration_nats: 0.0,
                best_extra_gain_nats: 0.0,
                runner_up: None,
                visibility: Vec::new(),
                observed_track_ids: Vec::new(),
                started_track_ids: Vec::new(),
            },
        ]
    }
}

impl Record for ReplayTrack {
    const SCHEMA_NAME: &'static str = "argus.ReplayTrack";
    fn examples() -> Vec<Self> {
        let mut covariance = vec![0.0; 16];
        for i in 0..4 {
            covariance[i * 5] = 0.25;
        }
        vec![ReplayTrack {
            t_ns: 200_000_000,
            frame: 1,
            track_id: 1,
            target_id: 7,
            status: TrackStatus::Tracked,
            point_in_world_m: [1.5, -2.0],
            velocity_mps: [1.1, 0.2],
            covariance,
            entropy_nats: 0.1,
            observed_by: vec!["cam_1".into()],
            frames_unobserved: 0,
            camera_id: None,
        }]
    }
}

impl Record for ReplayTarget {
    const SCHEMA_NAME: &'static str = "argus.ReplayTarget";
    fn examples() -> Vec<Self> {
        vec![
            ReplayTarget {
                t_ns: 200_000_000,
                frame: 1,
                target_id: 7,
                point_in_world_m: [1.5, -2.0],
                visible_in: vec!["cam_1".into(), "cam_2".into()],
                observed_by: vec!["cam_1".into()],
                tracked: true,
                apparent_area_px2: Some(72_000.0),
                area_at_zoom_1_px2: Some(8_000.0),
            },
            ReplayTarget {
                t_ns: 0,
                frame: 0,
                target_id: 8,
                point_in_world_m: [4.0, 1.0],
                visible_in: Vec::new(),
                observed_by: Vec::new(),
                tracked: false,
                apparent_area_px2: None,
                area_at_zoom_1_px2: None,
            },
        ]
    }
}
