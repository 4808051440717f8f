//! A scene's ground truth per camera, whichever way the scene carries it: annotated image boxes
//! (`argus.ImageTruth`, e.g. WILDTRACK and the plaza) or, where a scene has none, its labelled detections
//! (`argus.Detection` with a single-camera track id that an `argus.CrossCameraIdentity` maps to a global
//! target, as the NOCrossCamera-style town scene has). Identities are global in both: the same target has
//! the same id in every camera. Ground positions come from `argus.GroundTruth` at the same time and target,
//! else from a labelled detection's own `point_in_world_m`.

use crate::log::Diagnostic;
use crate::scene::traffic::CrossCameraIdentity;
use crate::scene::{BoxPx, GroundTruth, ImageTruth, LabelledDetection};
use std::collections::{BTreeMap, HashMap};

/// One appearance of a target in one camera.
#[derive(Clone, Debug, PartialEq)]
pub struct TruthBox {
    pub t_ns: u64,
    /// The global target id.
    pub target_id: u64,
    pub box_in_image: BoxPx,
    /// The target's ground position at `t_ns`, metres, where the scene gives it.
    pub point_in_world_m: Option<[f64; 2]>,
}

/// Where the per-camera ground truth came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TruthSource {
    /// `argus.ImageTruth` boxes.
    ImageTruth,
    /// Detections labelled through `argus.CrossCameraIdentity` (a detection of a track without an identity
    /// is a false alarm, not truth). Targets the detector missed are absent from this truth.
    LabelledDetections,
}

/// Ground truth per camera, each camera's boxes sorted by time (stably: a frame keeps the input's order).
#[derive(Clone, Debug, PartialEq)]
pub struct SceneTruth {
    pub source: TruthSource,
    pub cameras: BTreeMap<String, Vec<TruthBox>>,
    pub diagnostics: Vec<Diagnostic>,
}

/// Builds the per-camera truth: from `image_truth` when there is any, else from the labelled `detections`.
/// `None` when the scene has neither (no ImageTruth, and no detection with an identity).
pub fn scene_truth(
    image_truth: &[ImageTruth],
    ground: &[GroundTruth],
    detections: &[LabelledDetection],
    identities: &[CrossCameraIdentity],
) -> Option<SceneTruth> {
    let ground_at: HashMap<(u64, u64), [f64; 2]> = ground
        .iter()
        .map(|g| ((g.t_ns, g.target_id), g.point_in_world_m))
        .collect();
    let mut cameras: BTreeMap<String, Vec<TruthBox>> = BTreeMap::new();
    let mut diagnostics = Vec::new();
    let source = if !image_truth.is_empty() {
        let mut without_point = 0u64;
        for t in image_truth {
            let point = ground_at.get(&(t.t_ns, t.target_id)).copied();
            without_point += u64::from(point.is_none() && !ground.is_empty());
            cameras.entry(t.camera_id.clone()).or_default().push(TruthBox {
                t_ns: t.t_ns,
                target_id: t.target_id,
                box_in_image: t.box_in_image,
                point_in_world_m: point,
            });
        }
        if without_point > 0 {
            diagnostics.push(Diagnostic {
                code: "image_truth_without_ground_truth".into(),
                count: without_point,
                detail: "image boxes with no argus.GroundTruth of the same target at the same time: left out of \
                         ground-plane matching"
                    .into(),
            });
        }
        TruthSource::ImageTruth
    } else {
        let global: HashMap<(&str, u64), u64> = identities
            .iter()
            .map(|i| ((i.camera_id.as_str(), i.track_id), i.global_id))
            .collect();
        let mut unlabelled = 0u64;
        for d in detections {
            let Some(id) = d.track_id.and_then(|t| global.get(&(d.camera_id.as_str(), t))) else {
                unlabelled += 1;
                continue;
            };
            let point = ground_at.get(&(d.t_ns, *id)).copied().or(d.point_in_world_m);
            let b = TruthBox {
                t_ns: d.t_ns,
                target_id: *id,
                box_in_image: d.box_in_image,
                point_in_world_m: point,
            };
            match cameras.get_mut(&d.camera_id) {
                Some(boxes) => boxes.push(b),
                None => {
                    cameras.insert(d.camera_id.clone(), vec![b]);
                }
            }
        }
        if cameras.is_empty() {
            return None;
        }
        if unlabelled > 0 {
            diagnostics.push(Diagnostic {
                code: "detection_without_identity".into(),
                count: unlabelled,
                detail: "detections whose track has no argus.CrossCameraIdentity (false alarms): not ground truth"
                    .into(),
            });
        }
        TruthSource::LabelledDetections
    };
    for boxes in cameras.values_mut() {
        boxes.sort_by_key(|b| b.t_ns);
    }
    Some(SceneTruth {
        source,
        cameras,
        diagnostics,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const B: BoxPx = BoxPx {
        left_px: 0.0,
        top_px: 0.0,
        width_px: 10.0,
        height_px: 10.0,
    };

    fn detection(camera: &str, t_ns: u64, track_id: Option<u64>) -> LabelledDetection {
        LabelledDetection {
            t_ns,
            camera_id: camera.into(),
            track_id,
            box_in_image: B,
            point_in_world_m: Some([1.0, 2.0]),
        }
    }

    #[test]
    fn labelled_detections_become_truth_with_global_ids() {
        let identities = vec![CrossCameraIdentity {
            camera_id: "cam_2".into(),
            track_id: 5,
            global_id: 40,
            class: None,
        }];
        let detections = vec![
            detection("cam_2", 2, Some(5)),
            detection("cam_2", 1, Some(6)),
            detection("cam_1", 1, Some(5)),
            detection("cam_2", 1, Some(5)),
        ];
        let truth = scene_truth(&[], &[], &detections, &identities).unwrap();
        assert_eq!(truth.source, TruthSource::LabelledDetections);
        assert_eq!(truth.cameras.len(), 1);
        let boxes = &truth.cameras["cam_2"];
        assert_eq!(
            boxes.iter().map(|b| (b.t_ns, b.target_id)).collect::<Vec<_>>(),
            vec![(1, 40), (2, 40)]
        );
        assert_eq!(boxes[0].point_in_world_m, Some([1.0, 2.0]));
        assert_eq!(
            truth.diagnostics[0].count, 2,
            "track 6 in cam_2 and track 5 in cam_1 are unlabelled"
        );
        assert!(scene_truth(&[], &[], &detections[1..2], &identities).is_none());
    }

    #[test]
    fn image_truth_takes_ground_positions_from_ground_truth() {
        let image = |t_ns, target_id| ImageTruth {
            t_ns,
            frame: t_ns,
            camera_id: "View_001".into(),
            target_id,
            box_in_image: B,
            visibility: None,
        };
        let ground = vec![GroundTruth {
            t_ns: 3,
            target_id: 7,
            point_in_world_m: [4.0, 5.0],
            velocity_mps: None,
        }];
        let truth = scene_truth(&[image(3, 7), image(3, 8)], &ground, &[], &[]).unwrap();
        assert_eq!(truth.source, TruthSource::ImageTruth);
        let boxes = &truth.cameras["View_001"];
        assert_eq!(boxes[0].point_in_world_m, Some([4.0, 5.0]));
        assert_eq!(boxes[1].point_in_world_m, None);
        assert_eq!(truth.diagnostics[0].code, "image_truth_without_ground_truth");
    }
}
