//! Single-camera tracklets against a scene's per-camera ground truth: each camera evaluated on its own
//! (cameras in parallel, results in camera order), and each tracklet given the ground-truth identity it
//! covers most (the majority of its matched detections, with that share).

use crate::eval::camera::{evaluate_camera, majority_targets, CameraEval, Hypothesis, MatchParams};
use crate::eval::record::TrackletTruth;
use crate::eval::scene::SceneTruth;
use crate::eval::EvalError;
use crate::tracklets::Tracklet;
use rayon::prelude::*;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet};

/// Parameters of `argus eval tracklets` and `argus eval trajectories` (units in the names).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct SceneEvalParams {
    /// Largest IoU distance 1 − IoU of a matched pair (0.5: IoU at least 0.5, as MOTChallenge).
    pub max_iou_distance: f64,
    /// Largest ground-plane distance of a matched pair, metres.
    pub max_ground_distance_m: f64,
    /// A target absent from a camera's truth for longer than this starts a new visit of it, seconds.
    pub visit_gap_s: f64,
}

impl Default for SceneEvalParams {
    fn default() -> Self {
        SceneEvalParams {
            max_iou_distance: 0.5,
            max_ground_distance_m: 1.0,
            visit_gap_s: 10.0,
        }
    }
}

impl SceneEvalParams {
    pub fn validate(&self) -> Result<(), String> {
        if !(self.max_iou_distance.is_finite() && (0.0..=1.0).contains(&self.max_iou_distance)) {
            return Err(format!(
                "max_iou_distance must lie in [0, 1], got {}",
                self.max_iou_distance
            ));
        }
        for (name, v) in [
            ("max_ground_distance_m (metres)", self.max_ground_distance_m),
            ("visit_gap_s (seconds)", self.visit_gap_s),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("{name} must be a number ≥ 0, got {v}"));
            }
        }
        Ok(())
    }

    pub fn matching(&self) -> MatchParams {
        MatchParams {
            max_iou_distance: self.max_iou_distance,
            max_ground_distance_m: self.max_ground_distance_m,
        }
    }
}

/// Why a scene's outputs cannot be evaluated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SceneEvalError {
    #[error("camera {camera_id} (frames are data times, ns)")]
    Camera { camera_id: String, source: EvalError },
    #[error("tracklet {tracklet_id} appears twice")]
    DuplicateTracklet { tracklet_id: String },
    #[error("trajectory {trajectory_id}: tracklet {tracklet_id} is not among the tracklets")]
    UnknownTracklet { trajectory_id: u64, tracklet_id: String },
    #[error("trajectory {trajectory_id}: tracklet {tracklet_id} is already on trajectory {other}")]
    TrackletOnTwoTrajectories {
        trajectory_id: u64,
        tracklet_id: String,
        other: u64,
    },
    #[error(
        "trajectory {trajectory_id}: tracklet {tracklet_id} has camera_id {given:?} but the tracklet is of {actual:?}"
    )]
    CameraMismatch {
        trajectory_id: u64,
        tracklet_id: String,
        given: String,
        actual: String,
    },
    #[error("trajectory {trajectory_id}: {tracklets} tracklet_ids but {cameras} camera_ids; expected one camera per tracklet")]
    LengthMismatch {
        trajectory_id: u64,
        tracklets: usize,
        cameras: usize,
    },
}

/// The tracklets of one camera, in the order (start_ns, tracklet_id); a tracklet's hypothesis id in the
/// camera's evaluation is its index here.
#[derive(Clone, Debug)]
pub struct CameraTracklets<'a> {
    pub camera_id: String,
    pub tracklets: Vec<&'a Tracklet>,
}

/// Groups tracklets by camera (cameras sorted by id, the truth's cameras included even without tracklets).
pub fn tracklets_by_camera<'a>(
    truth: &SceneTruth,
    tracklets: &'a [Tracklet],
) -> Result<Vec<CameraTracklets<'a>>, SceneEvalError> {
    let mut seen = BTreeSet::new();
    let mut by_camera: BTreeMap<&str, Vec<&Tracklet>> =
        truth.cameras.keys().map(|c| (c.as_str(), Vec::new())).collect();
    for t in tracklets {
        if !seen.insert(t.tracklet_id.as_str()) {
            return Err(SceneEvalError::DuplicateTracklet {
                tracklet_id: t.tracklet_id.clone(),
            });
        }
        by_camera.entry(t.camera_id.as_str()).or_default().push(t);
    }
    Ok(by_camera
        .into_iter()
        .map(|(camera_id, mut tracklets)| {
            tracklets.sort_by(|a, b| (a.start_ns, &a.tracklet_id).cmp(&(b.start_ns, &b.tracklet_id)));
            CameraTracklets {
                camera_id: camera_id.to_string(),
                tracklets,
            }
        })
        .collect())
}

/// The evaluation of every camera's tracklets.
#[derive(Clone, Debug)]
pub struct TrackletEval<'a> {
    /// Per camera, sorted by camera id: its tracklets (hypothesis id = index) and their evaluation.
    pub cameras: Vec<(CameraTracklets<'a>, CameraEval)>,
    /// Every tracklet's identity, in camera order, then the camera's tracklet order.
    pub tracklet_truth: Vec<TrackletTruth>,
}

/// Evaluates the tracklets of every camera against its truth.
pub fn evaluate_tracklets<'a>(
    truth: &SceneTruth,
    tracklets: &'a [Tracklet],
    params: &MatchParams,
) -> Result<TrackletEval<'a>, SceneEvalError> {
    let cameras = tracklets_by_camera(truth, tracklets)?;
    let evals: Vec<Result<CameraEval, SceneEvalError>> = cameras
        .par_iter()
        .map(|c| {
            let hypotheses: Vec<Hypothesis> = c
                .tracklets
                .iter()
                .enumerate()
                .map(|(k, t)| Hypothesis {
                    id: k as u64,
                    points: &t.path,
                })
                .collect();
            let truth = truth.cameras.get(&c.camera_id).map_or(&[][..], Vec::as_slice);
            evaluate_camera(truth, &hypotheses, params).map_err(|source| SceneEvalError::Camera {
                camera_id: c.camera_id.clone(),
                source,
            })
        })
        .collect();
    let mut out = TrackletEval {
        cameras: Vec::with_capacity(cameras.len()),
        tracklet_truth: Vec::new(),
    };
    for (c, e) in cameras.into_iter().zip(evals) {
        let e = e?;
        let majority = majority_targets(&e.matches);
        for (k, t) in c.tracklets.iter().enumerate() {
            let best = majority.get(&(k as u64));
            let detections = t.path.len() as u64;
            let matched = best.map_or(0, |b| b.1);
            out.tracklet_truth.push(TrackletTruth {
                tracklet_id: t.tracklet_id.clone(),
                camera_id: t.camera_id.clone(),
                target_id: best.map(|b| b.0),
                matched_detections: matched,
                detections,
                share: if detections == 0 {
                    0.0
                } else {
                    matched as f64 / detections as f64
                },
            });
        }
        out.cameras.push((c, e));
    }
    Ok(out)
}
