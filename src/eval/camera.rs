//! One camera's hypotheses (tracklets, or trajectories seen through their tracklets) against its ground
//! truth: CLEAR-MOT and identity counts with IoU matching and with ground-plane matching, every pairing
//! (for coverage timelines), and each hypothesis' matched frames per ground-truth target (for giving a
//! tracklet the identity it covers most).

use crate::eval::scene::TruthBox;
use crate::eval::{distance, evaluate_with_matches, frames_from, hota_boxes, Counts, EvalError, Frame, HotaCounts};
use crate::scene::BoxPx;
use crate::tracklets::TrackletPoint;
use std::collections::BTreeMap;

/// How pairs may be matched.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MatchParams {
    /// Largest IoU distance 1 − IoU of a pair (MOTChallenge: 0.5).
    pub max_iou_distance: f64,
    /// Largest ground distance of a pair, metres.
    pub max_ground_distance_m: f64,
}

/// A hypothesis of one camera: its id (unique in the camera) and its detections in time order.
#[derive(Clone, Copy, Debug)]
pub struct Hypothesis<'a> {
    pub id: u64,
    pub points: &'a [TrackletPoint],
}

/// A pairing in time: at `t_ns`, target `truth_id` was matched to hypothesis `hypothesis_id`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct TimedMatch {
    pub t_ns: u64,
    pub truth_id: u64,
    pub hypothesis_id: u64,
}

/// One camera's evaluation.
#[derive(Clone, Debug, PartialEq)]
pub struct CameraEval {
    /// IoU matching.
    pub iou: Counts,
    /// HOTA of the image boxes (IoU similarity).
    pub hota: HotaCounts,
    /// Ground-plane matching, when both the truth and the hypotheses have ground positions (boxes and
    /// detections without one are left out of it).
    pub ground: Option<Counts>,
    /// The IoU matching's pairings, in time order.
    pub matches: Vec<TimedMatch>,
    /// The times of the camera's frames (truth or hypotheses present), increasing.
    pub frame_times_ns: Vec<u64>,
    /// Per target, the times it is in the truth, increasing.
    pub truth_times_ns: BTreeMap<u64, Vec<u64>>,
}

/// Evaluates one camera. The frames are the distinct times of the truth and the hypotheses.
pub fn evaluate_camera(
    truth: &[TruthBox],
    hypotheses: &[Hypothesis],
    params: &MatchParams,
) -> Result<CameraEval, EvalError> {
    let box_frames: Vec<Frame<BoxPx>> = frames_from(
        truth.iter().map(|t| (t.t_ns, t.target_id, t.box_in_image)),
        hypotheses
            .iter()
            .flat_map(|h| h.points.iter().map(move |p| (p.t_ns, h.id, p.box_in_image))),
    );
    let (iou, pairings) =
        evaluate_with_matches(&box_frames, |a, b| distance::iou_within(a, b, params.max_iou_distance))?;
    let matches = pairings
        .iter()
        .map(|m| TimedMatch {
            t_ns: box_frames[m.frame].frame,
            truth_id: m.truth_id,
            hypothesis_id: m.hypothesis_id,
        })
        .collect();

    let truth_points = truth
        .iter()
        .filter_map(|t| t.point_in_world_m.map(|p| (t.t_ns, t.target_id, p)));
    let hypothesis_points = hypotheses.iter().flat_map(|h| {
        h.points
            .iter()
            .filter_map(move |p| p.point_in_world_m.map(|q| (p.t_ns, h.id, q)))
    });
    let has_points = truth.iter().any(|t| t.point_in_world_m.is_some())
        && hypotheses
            .iter()
            .any(|h| h.points.iter().any(|p| p.point_in_world_m.is_some()));
    let ground = if has_points {
        let frames = frames_from(truth_points, hypothesis_points);
        Some(crate::eval::evaluate_ground(&frames, params.max_ground_distance_m)?)
    } else {
        None
    };

    let mut truth_times_ns: BTreeMap<u64, Vec<u64>> = BTreeMap::new();
    for t in truth {
        truth_times_ns.entry(t.target_id).or_default().push(t.t_ns);
    }
    Ok(CameraEval {
        iou,
        hota: hota_boxes(&box_frames),
        ground,
        matches,
        frame_times_ns: box_frames.iter().map(|f| f.frame).collect(),
        truth_times_ns,
    })
}

/// The identity a hypothesis covers most: the target it was matched to in the most frames (the smaller id
/// on a tie), with that number of frames; `None` for a hypothesis never matched.
pub fn majority_targets(matches: &[TimedMatch]) -> BTreeMap<u64, (u64, u64)> {
    let mut frames: BTreeMap<(u64, u64), u64> = BTreeMap::new();
    for m in matches {
        *frames.entry((m.hypothesis_id, m.truth_id)).or_default() += 1;
    }
    let mut best: BTreeMap<u64, (u64, u64)> = BTreeMap::new();
    for ((h, t), n) in frames {
        let e = best.entry(h).or_insert((t, n));
        if n > e.1 {
            *e = (t, n);
        }
    }
    best
}

/// Runs of consecutive camera frames: the frame times at indices in `times` (a sub-sequence of `frames`)
/// grouped into maximal runs of consecutive frames, as `(first, last)` times.
pub fn runs_in_frames(frames: &[u64], times: &[u64]) -> Vec<(u64, u64)> {
    let mut runs: Vec<(u64, u64)> = Vec::new();
    let mut last_index: Option<usize> = None;
    for &t in times {
        let Ok(k) = frames.binary_search(&t) else {
            continue;
        };
        match (runs.last_mut(), last_index) {
            (Some(run), Some(j)) if k == j + 1 => run.1 = t,
            _ => runs.push((t, t)),
        }
        last_index = Some(k);
    }
    runs
}

#[cfg(test)]
mod tests {
    use super::*;

    fn b(left_px: f64) -> BoxPx {
        BoxPx {
            left_px,
            top_px: 0.0,
            width_px: 10.0,
            height_px: 10.0,
        }
    }

    fn point(t_ns: u64, left: f64) -> TrackletPoint {
        TrackletPoint {
            t_ns,
            frame: t_ns,
            box_in_image: b(left),
            point_in_world_m: Some([left, 0.0]),
        }
    }

    fn truth(t_ns: u64, target_id: u64, left: f64) -> TruthBox {
        TruthBox {
            t_ns,
            target_id,
            box_in_image: b(left),
            point_in_world_m: Some([left, 0.0]),
        }
    }

    #[test]
    fn pairings_and_majorities() {
        // Target 1 at x = 0 for t = 1..=4, target 2 at x = 100 for t = 1..=2. Hypothesis 10 follows target 1
        // for t = 1..=3, then jumps onto target 2's place at t = 4 (no truth there: a false positive).
        let truth = vec![
            truth(1, 1, 0.0),
            truth(1, 2, 100.0),
            truth(2, 1, 0.0),
            truth(2, 2, 100.0),
            truth(3, 1, 0.0),
            truth(4, 1, 0.0),
        ];
        let h10 = vec![point(1, 0.0), point(2, 0.0), point(3, 1.0), point(4, 100.0)];
        let h11 = vec![point(2, 100.0)];
        let hyps = [Hypothesis { id: 10, points: &h10 }, Hypothesis { id: 11, points: &h11 }];
        let params = MatchParams {
            max_iou_distance: 0.5,
            max_ground_distance_m: 2.0,
        };
        let e = evaluate_camera(&truth, &hyps, &params).unwrap();
        assert_eq!(e.iou.num_matches, 4);
        assert_eq!(e.iou.num_false_positives, 1);
        assert_eq!(e.iou.num_misses, 2);
        assert_eq!(e.ground.unwrap().num_matches, 4);
        assert_eq!(e.frame_times_ns, vec![1, 2, 3, 4]);
        let majority = majority_targets(&e.matches);
        assert_eq!(majority[&10], (1, 3));
        assert_eq!(majority[&11], (2, 1));
        assert_eq!(runs_in_frames(&e.frame_times_ns, &[1, 2, 4]), vec![(1, 2), (4, 4)]);
    }
}
