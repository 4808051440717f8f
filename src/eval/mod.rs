//! The evaluation stage: tracking results against ground truth, with py-motmetrics 1.4.0's CLEAR-MOT and
//! identity metrics (`mota`, `motp`, `idf1`, `idp`, `idr`, `recall`, `precision`, mostly tracked /
//! partially tracked / mostly lost, false positives, misses, switches, fragmentations).
//!
//! Input is plain: per frame, the ground-truth objects and the hypotheses as `(id, shape)` lists, where
//! the shape is an image box (matched by IoU, [`evaluate_boxes`]), a point on the ground plane (matched
//! by Euclidean distance in metres, [`evaluate_ground`]) or anything with a distance ([`evaluate`]).
//! Nothing here reads a file; `argus eval` does.
//!
//! - [`assignment`]: the minimum-cost assignment (scipy's method and tie rules), `crate::assignment` under
//!   the path eval's modules use (the tracker uses it too);
//! - [`distance`]: IoU and ground-plane distances with their thresholds;
//! - `events`: the frame-by-frame matching and its event counts;
//! - [`hota`]: HOTA and its sub-metrics as TrackEval computes them ([`HotaCounts`], [`Hota`]);
//! - [`metrics`]: [`Counts`] (additive, one per sequence, combined by [`Counts::overall`]) and
//!   [`Metrics`].

pub use crate::assignment;
pub mod camera;
pub mod cross;
pub mod distance;
mod events;
pub mod hota;
pub mod metrics;
pub mod record;
pub mod scene;
pub mod tracklets;

pub use hota::{Hota, HotaCounts};
pub use metrics::{motp_overlap_percent, Counts, Metrics};
pub use record::{MetricGroup, MetricsRecord, TrackletTruth};

use crate::scene::BoxPx;

/// The ground truth and the hypotheses of one frame. Ids are unique per side within a frame; their order
/// is kept (py-motmetrics' matching visits objects in this order, which can decide between two previous
/// correspondences to the same hypothesis).
#[derive(Clone, Debug, PartialEq)]
pub struct Frame<T> {
    pub frame: u64,
    pub truth: Vec<(u64, T)>,
    pub hypotheses: Vec<(u64, T)>,
}

/// What makes a sequence unfit for evaluation.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum EvalError {
    #[error("frame {frame} has {side} id {id} twice")]
    DuplicateId { frame: u64, side: Side, id: u64 },
    #[error("frame {frame} comes after frame {previous}: frames must increase")]
    FramesOutOfOrder { frame: u64, previous: u64 },
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    Truth,
    Hypothesis,
}

impl std::fmt::Display for Side {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Side::Truth => "ground-truth",
            Side::Hypothesis => "hypothesis",
        })
    }
}

/// Groups `(frame, id, shape)` rows into frames, sorted by frame; within a frame rows keep their order.
/// Every frame that has ground truth or hypotheses appears (a frame with hypotheses only gives false
/// positives, one with ground truth only gives misses).
pub fn frames_from<T>(
    truth: impl IntoIterator<Item = (u64, u64, T)>,
    hypotheses: impl IntoIterator<Item = (u64, u64, T)>,
) -> Vec<Frame<T>> {
    // A stable sort keeps the order within a frame; rows already in frame order (as ingest gives them) need
    // none, nor the buffer it would allocate.
    let sorted = |mut rows: Vec<(u64, u64, T)>| {
        if !rows.is_sorted_by_key(|r| r.0) {
            rows.sort_by_key(|r| r.0);
        }
        rows
    };
    let truth = sorted(truth.into_iter().collect());
    let hypotheses = sorted(hypotheses.into_iter().collect());
    // The rows of `frame` at the head of `rest`, taken from it into a vector of their size.
    fn take<T>(rest: &mut std::vec::IntoIter<(u64, u64, T)>, frame: u64) -> Vec<(u64, T)> {
        let n = rest.as_slice().iter().take_while(|r| r.0 == frame).count();
        rest.by_ref().take(n).map(|(_, id, shape)| (id, shape)).collect()
    }
    let (mut truth, mut hypotheses) = (truth.into_iter(), hypotheses.into_iter());
    let mut frames = Vec::new();
    loop {
        let frame = match (truth.as_slice().first(), hypotheses.as_slice().first()) {
            (Some(t), Some(h)) => t.0.min(h.0),
            (Some(t), None) => t.0,
            (None, Some(h)) => h.0,
            (None, None) => return frames,
        };
        frames.push(Frame {
            frame,
            truth: take(&mut truth, frame),
            hypotheses: take(&mut hypotheses, frame),
        });
    }
}

/// Evaluates one sequence with a distance that returns `None` for pairs that may not be matched.
pub fn evaluate<T>(frames: &[Frame<T>], distance: impl Fn(&T, &T) -> Option<f64>) -> Result<Counts, EvalError> {
    let mut acc = events::Accumulator::default();
    run(&mut acc, frames, distance)?;
    Ok(Counts::from_accumulator(&acc))
}

/// One pairing of the CLEAR-MOT matching (a MATCH or a SWITCH): in `frames[frame]`, the ground-truth
/// object `truth_id` was matched to the hypothesis `hypothesis_id`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Match {
    pub frame: usize,
    pub truth_id: u64,
    pub hypothesis_id: u64,
}

/// [`evaluate`], also returning every pairing in frame order (for coverage plots and for giving each
/// hypothesis the ground-truth identity it covers most).
pub fn evaluate_with_matches<T>(
    frames: &[Frame<T>],
    distance: impl Fn(&T, &T) -> Option<f64>,
) -> Result<(Counts, Vec<Match>), EvalError> {
    let mut acc = events::Accumulator::default();
    acc.matches = Some(Vec::new());
    run(&mut acc, frames, distance)?;
    let matches = acc
        .matches
        .take()
        .unwrap_or_default()
        .into_iter()
        .map(|(frame, truth_id, hypothesis_id)| Match {
            frame,
            truth_id,
            hypothesis_id,
        })
        .collect();
    Ok((Counts::from_accumulator(&acc), matches))
}

fn run<T>(
    acc: &mut events::Accumulator,
    frames: &[Frame<T>],
    distance: impl Fn(&T, &T) -> Option<f64>,
) -> Result<(), EvalError> {
    let (mut oids, mut hids, mut dist) = (Vec::new(), Vec::new(), Vec::new());
    let mut previous: Option<u64> = None;
    for f in frames {
        if let Some(previous) = previous.filter(|&p| p >= f.frame) {
            return Err(EvalError::FramesOutOfOrder {
                frame: f.frame,
                previous,
            });
        }
        previous = Some(f.frame);
        oids.clear();
        oids.extend(f.truth.iter().map(|(id, _)| *id));
        hids.clear();
        hids.extend(f.hypotheses.iter().map(|(id, _)| *id));
        check_unique(f.frame, Side::Truth, &oids)?;
        check_unique(f.frame, Side::Hypothesis, &hids)?;
        dist.clear();
        for (_, t) in &f.truth {
            dist.extend(f.hypotheses.iter().map(|(_, h)| distance(t, h)));
        }
        acc.update(&oids, &hids, &dist);
    }
    Ok(())
}

/// Image boxes matched by IoU distance `1 − IoU ≤ max_iou_distance` (MOTChallenge: 0.5).
pub fn evaluate_boxes(frames: &[Frame<BoxPx>], max_iou_distance: f64) -> Result<Counts, EvalError> {
    evaluate(frames, |a, b| distance::iou_within(a, b, max_iou_distance))
}

/// HOTA of image boxes, with IoU as the similarity (TrackEval's MotChallenge2DBox).
pub fn hota_boxes(frames: &[Frame<BoxPx>]) -> HotaCounts {
    hota::hota(frames, distance::iou)
}

/// Points on the ground plane (metres) matched by Euclidean distance `≤ max_distance_m`; MOTP is then the
/// mean matched distance in metres.
pub fn evaluate_ground(frames: &[Frame<[f64; 2]>], max_distance_m: f64) -> Result<Counts, EvalError> {
    evaluate(frames, |a, b| distance::ground_within(a, b, max_distance_m))
}

fn check_unique(frame: u64, side: Side, ids: &[u64]) -> Result<(), EvalError> {
    // Frames hold few ids: a quadratic scan beats sorting a copy.
    for (k, id) in ids.iter().enumerate() {
        if ids[..k].contains(id) {
            return Err(EvalError::DuplicateId { frame, side, id: *id });
        }
    }
    Ok(())
}
