//! Cross-camera evaluation of global trajectories (`argus.Trajectory`: chains of single-camera tracklets).
//!
//! **Ground truth.** Each tracklet has the identity it covers most ([`crate::eval::tracklets`]). A target's
//! *visits* are the maximal runs of its truth in one camera, split where it is absent from that camera's
//! truth for more than `visit_gap_s`; its visits in all cameras are ordered by start time (then camera id).
//! A **true cross-camera link** joins two consecutive visits of the same target that are in different
//! cameras; its camera pair is unordered (`cam_1-cam_2` holds links both ways).
//!
//! **Hypotheses.** Each pair of consecutive tracklets of a trajectory that are in different cameras is a
//! *hypothesised link*. It is **correct** when both tracklets have the same identity and lie in consecutive
//! visits of that target (a tracklet lies in the visit holding most of its matched detections); it then
//! *recovers* that true link. Consecutive tracklets in the same camera are within-camera links, not counted.
//! A hypothesised link is **same-target** when both tracklets have the same identity, whichever visits they
//! lie in: where views overlap (WILDTRACK), a target's visits of several cameras interleave, and a trajectory
//! that joins the right person's tracklets in another order than by visit start is wrong by the paper's
//! definition but not by identity; the same-target precision says how much of the shortfall that is.
//!
//! **Metrics** per camera pair and over all pairs (the max-flow paper's Table 4, and Kuo, Huang & Nevatia
//! 2010's crossing measures):
//! - recall = recovered true links / true links; precision = correct links / hypothesised links;
//!   F-measure = 2·P·R / (P + R);
//! - X-Frag = true links not recovered; X-IDS = hypothesised links that are not correct.
//!
//! Alongside: each camera's CLEAR-MOT and identity counts with the trajectory ids as hypotheses (mostly
//! tracked / partially tracked / mostly lost and fragmentations per camera), and the **multi-camera IDF1**
//! as the AI City Challenge computes it: every camera's frames in one sequence (cameras one after another),
//! truth ids global, hypotheses the trajectory ids, one global identity matching.

use crate::associate::Trajectory;
use crate::eval::camera::{evaluate_camera, CameraEval, Hypothesis, MatchParams, TimedMatch};
pub use crate::eval::record::LinkCounts;
use crate::eval::record::TrackletTruth;
use crate::eval::scene::SceneTruth;
use crate::eval::tracklets::{evaluate_tracklets, SceneEvalError, TrackletEval};
use crate::eval::{evaluate_boxes, frames_from, Counts, Frame};
use crate::log::Diagnostic;
use crate::scene::BoxPx;
use crate::tracklets::{Tracklet, TrackletPoint};
use rayon::prelude::*;
use std::collections::{BTreeMap, BTreeSet, HashMap};

/// Parameters of the cross-camera evaluation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CrossParams {
    pub matching: MatchParams,
    /// A target absent from a camera's truth for longer than this starts a new visit there, seconds.
    pub visit_gap_s: f64,
}

/// A hypothesised cross-camera link and its verdict.
#[derive(Clone, Debug, PartialEq)]
pub struct LinkVerdict {
    pub trajectory_id: u64,
    pub from_tracklet_id: String,
    pub to_tracklet_id: String,
    pub correct: bool,
}

/// A target's visit of one camera.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Visit {
    pub camera_id: String,
    pub start_ns: u64,
    pub end_ns: u64,
}

/// The cross-camera evaluation.
#[derive(Clone, Debug)]
pub struct CrossEval {
    /// Every tracklet's identity (camera order, then start).
    pub tracklet_truth: Vec<TrackletTruth>,
    /// Link counts per unordered camera pair `(a, b)`, `a < b`.
    pub pairs: BTreeMap<(String, String), LinkCounts>,
    /// The sum over pairs.
    pub overall: LinkCounts,
    /// Every hypothesised cross-camera link, in trajectory order.
    pub links: Vec<LinkVerdict>,
    /// Per camera (sorted by id), the trajectories as hypotheses.
    pub cameras: Vec<(String, CameraEval)>,
    /// All cameras as one sequence with one global identity matching (AI City Challenge).
    pub multi_camera: Counts,
    /// Per target, its visits in order.
    pub visits: BTreeMap<u64, Vec<Visit>>,
    /// The true links recovered: (target, index of the earlier of the two visits in `visits`).
    pub recovered: BTreeSet<(u64, usize)>,
    /// The true links whose two visits have tracklets on one trajectory, consecutive or not (recall on the
    /// footing of same-target precision: identity, not visit order).
    pub same_target_recovered: BTreeSet<(u64, usize)>,
    pub diagnostics: Vec<Diagnostic>,
    /// Per camera (as `cameras`), each trajectory's detections there, one per time: the hypotheses of the
    /// per-camera and multi-camera evaluations.
    pub trajectory_points: Vec<(String, BTreeMap<u64, Vec<TrackletPoint>>)>,
}

/// Evaluates `trajectories` (over `tracklets`) against the scene's truth.
pub fn evaluate_cross_camera(
    truth: &SceneTruth,
    tracklets: &[Tracklet],
    trajectories: &[Trajectory],
    params: &CrossParams,
) -> Result<CrossEval, SceneEvalError> {
    let by_id: HashMap<&str, &Tracklet> = tracklets.iter().map(|t| (t.tracklet_id.as_str(), t)).collect();
    check_trajectories(trajectories, &by_id)?;
    let per_tracklet = evaluate_tracklets(truth, tracklets, &params.matching)?;
    let visits = visits_of(&per_tracklet, (params.visit_gap_s * 1e9).round() as u64);
    let placed = place_tracklets(&per_tracklet, &visits);

    // True links, by pair; the set of (target, index of the earlier visit) for recovery.
    let mut pairs: BTreeMap<(String, String), LinkCounts> = BTreeMap::new();
    for v in visits.values() {
        for w in v.windows(2).filter(|w| w[0].camera_id != w[1].camera_id) {
            pairs
                .entry(pair(&w[0].camera_id, &w[1].camera_id))
                .or_default()
                .true_links += 1;
        }
    }
    let mut recovered: BTreeSet<(u64, usize)> = BTreeSet::new();
    let mut links = Vec::new();
    for tr in trajectories {
        for (k, w) in tr.tracklet_ids.windows(2).enumerate() {
            if tr.camera_ids[k] == tr.camera_ids[k + 1] {
                continue;
            }
            let (a, b) = (placed.get(w[0].as_str()), placed.get(w[1].as_str()));
            let covers = match (a, b) {
                (Some(&(ga, va)), Some(&(gb, vb))) if ga == gb && va.abs_diff(vb) == 1 => Some((ga, va.min(vb))),
                _ => None,
            };
            let counts = pairs.entry(pair(&tr.camera_ids[k], &tr.camera_ids[k + 1])).or_default();
            counts.hypothesis_links += 1;
            if matches!((a, b), (Some(&(ga, _)), Some(&(gb, _))) if ga == gb) {
                counts.same_target_links += 1;
            }
            if let Some(link) = covers {
                counts.correct_links += 1;
                if recovered.insert(link) {
                    counts.recovered_links += 1;
                }
            }
            links.push(LinkVerdict {
                trajectory_id: tr.trajectory_id,
                from_tracklet_id: w[0].clone(),
                to_tracklet_id: w[1].clone(),
                correct: covers.is_some(),
            });
        }
    }
    let mut same_target_recovered = BTreeSet::new();
    for tr in trajectories {
        let on: BTreeSet<(u64, usize)> = tr
            .tracklet_ids
            .iter()
            .filter_map(|id| placed.get(id.as_str()).copied())
            .collect();
        for &(g, v) in &on {
            let next_is_other_camera = visits
                .get(&g)
                .is_some_and(|vs| vs.get(v + 1).is_some_and(|n| n.camera_id != vs[v].camera_id));
            if next_is_other_camera && on.contains(&(g, v + 1)) {
                same_target_recovered.insert((g, v));
            }
        }
    }
    let mut overall = LinkCounts::default();
    for c in pairs.values() {
        overall.add(c);
    }

    let (cameras, multi_camera, diagnostics, trajectory_points) =
        trajectory_metrics(truth, &per_tracklet, trajectories, &params.matching)?;
    Ok(CrossEval {
        tracklet_truth: per_tracklet.tracklet_truth,
        pairs,
        overall,
        links,
        cameras,
        multi_camera,
        visits,
        recovered,
        same_target_recovered,
        diagnostics,
        trajectory_points,
    })
}

/// The max-flow paper's Table 2 (section 7.1): over the targets that every camera's truth holds, the
/// trajectories' recall of their boxes, mostly tracked / partially tracked / mostly lost (≥ 80 %, 20–80 %,
/// < 20 % of a target's boxes in all cameras matched), fragmentations (summed over cameras, as
/// CLEAR-MOT counts them per camera) and the true cross-camera links of those targets not recovered
/// (X-Frag).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct SeenByAll {
    pub targets: u64,
    pub truth_boxes: u64,
    pub matched_boxes: u64,
    pub mostly_tracked: u64,
    pub partially_tracked: u64,
    pub mostly_lost: u64,
    pub fragmentations: u64,
    pub true_links: u64,
    pub x_frag: u64,
    /// Of `true_links`, those whose two visits have tracklets on one trajectory (consecutive or not).
    pub same_target_recovered_links: u64,
}

impl SeenByAll {
    /// Matched over truth boxes (NaN without boxes).
    pub fn recall(&self) -> f64 {
        self.matched_boxes as f64 / self.truth_boxes as f64
    }
}

/// [`SeenByAll`] of an evaluation.
pub fn seen_by_all(eval: &CrossEval) -> SeenByAll {
    let mut out = SeenByAll::default();
    let Some((_, first)) = eval.cameras.first() else {
        return out;
    };
    let targets: Vec<u64> = first
        .truth_times_ns
        .keys()
        .copied()
        .filter(|t| eval.cameras.iter().all(|(_, e)| e.truth_times_ns.contains_key(t)))
        .collect();
    out.targets = targets.len() as u64;
    let mut tracked_share: BTreeMap<u64, (u64, u64)> = BTreeMap::new();
    for (_, e) in &eval.cameras {
        let matched: BTreeSet<(u64, u64)> = e.matches.iter().map(|m| (m.truth_id, m.t_ns)).collect();
        for &t in &targets {
            let times = &e.truth_times_ns[&t];
            let tracked: Vec<bool> = times.iter().map(|&ns| matched.contains(&(t, ns))).collect();
            let hits = tracked.iter().filter(|&&x| x).count() as u64;
            let share = tracked_share.entry(t).or_default();
            share.0 += hits;
            share.1 += times.len() as u64;
            // Tracked → missed transitions between the first and the last tracked box (py-motmetrics' frag).
            if let (Some(a), Some(b)) = (tracked.iter().position(|&x| x), tracked.iter().rposition(|&x| x)) {
                out.fragmentations += (a + 1..=b).filter(|&k| tracked[k - 1] && !tracked[k]).count() as u64;
            }
        }
    }
    for &(hits, boxes) in tracked_share.values() {
        out.matched_boxes += hits;
        out.truth_boxes += boxes;
        let share = hits as f64 / boxes as f64;
        if share >= 0.8 {
            out.mostly_tracked += 1;
        } else if share >= 0.2 {
            out.partially_tracked += 1;
        } else {
            out.mostly_lost += 1;
        }
    }
    for &t in &targets {
        let Some(v) = eval.visits.get(&t) else { continue };
        for (i, w) in v.windows(2).enumerate() {
            if w[0].camera_id != w[1].camera_id {
                out.true_links += 1;
                out.x_frag += u64::from(!eval.recovered.contains(&(t, i)));
                out.same_target_recovered_links += u64::from(eval.same_target_recovered.contains(&(t, i)));
            }
        }
    }
    out
}

fn pair(a: &str, b: &str) -> (String, String) {
    if a <= b {
        (a.to_string(), b.to_string())
    } else {
        (b.to_string(), a.to_string())
    }
}

fn check_trajectories(trajectories: &[Trajectory], by_id: &HashMap<&str, &Tracklet>) -> Result<(), SceneEvalError> {
    let mut on: HashMap<&str, u64> = HashMap::new();
    for tr in trajectories {
        if tr.tracklet_ids.len() != tr.camera_ids.len() {
            return Err(SceneEvalError::LengthMismatch {
                trajectory_id: tr.trajectory_id,
                tracklets: tr.tracklet_ids.len(),
                cameras: tr.camera_ids.len(),
            });
        }
        for (id, camera) in tr.tracklet_ids.iter().zip(&tr.camera_ids) {
            let Some(t) = by_id.get(id.as_str()) else {
                return Err(SceneEvalError::UnknownTracklet {
                    trajectory_id: tr.trajectory_id,
                    tracklet_id: id.clone(),
                });
            };
            if &t.camera_id != camera {
                return Err(SceneEvalError::CameraMismatch {
                    trajectory_id: tr.trajectory_id,
                    tracklet_id: id.clone(),
                    given: camera.clone(),
                    actual: t.camera_id.clone(),
                });
            }
            if let Some(other) = on.insert(id.as_str(), tr.trajectory_id) {
                return Err(SceneEvalError::TrackletOnTwoTrajectories {
                    trajectory_id: tr.trajectory_id,
                    tracklet_id: id.clone(),
                    other,
                });
            }
        }
    }
    Ok(())
}

/// Every target's visits: per camera, runs of its truth times split at gaps longer than `gap_ns`; then all
/// cameras' visits ordered by (start, camera).
fn visits_of(eval: &TrackletEval, gap_ns: u64) -> BTreeMap<u64, Vec<Visit>> {
    let mut visits: BTreeMap<u64, Vec<Visit>> = BTreeMap::new();
    for (c, e) in &eval.cameras {
        for (&target, times) in &e.truth_times_ns {
            let mut start = times[0];
            let mut last = times[0];
            for &t in &times[1..] {
                if t - last > gap_ns {
                    visits.entry(target).or_default().push(Visit {
                        camera_id: c.camera_id.clone(),
                        start_ns: start,
                        end_ns: last,
                    });
                    start = t;
                }
                last = t;
            }
            visits.entry(target).or_default().push(Visit {
                camera_id: c.camera_id.clone(),
                start_ns: start,
                end_ns: last,
            });
        }
    }
    for v in visits.values_mut() {
        v.sort_by(|a, b| (a.start_ns, &a.camera_id).cmp(&(b.start_ns, &b.camera_id)));
    }
    visits
}

/// Each labelled tracklet's (target, visit index): the visit of its target, in its camera, holding most of
/// the detections matched to that target (the earlier on a tie).
fn place_tracklets<'a>(eval: &'a TrackletEval, visits: &BTreeMap<u64, Vec<Visit>>) -> HashMap<&'a str, (u64, usize)> {
    let mut placed = HashMap::new();
    let target_of: HashMap<&str, Option<u64>> = eval
        .tracklet_truth
        .iter()
        .map(|x| (x.tracklet_id.as_str(), x.target_id))
        .collect();
    for (c, e) in &eval.cameras {
        let mut matched: BTreeMap<u64, Vec<&TimedMatch>> = BTreeMap::new();
        for m in &e.matches {
            matched.entry(m.hypothesis_id).or_default().push(m);
        }
        for (k, t) in c.tracklets.iter().enumerate() {
            let Some(ms) = matched.get(&(k as u64)) else { continue };
            let Some(&Some(target)) = target_of.get(t.tracklet_id.as_str()) else {
                continue;
            };
            let Some(vs) = visits.get(&target) else { continue };
            let mut per_visit: BTreeMap<usize, u64> = BTreeMap::new();
            for m in ms.iter().filter(|m| m.truth_id == target) {
                if let Some(i) = vs
                    .iter()
                    .position(|v| v.camera_id == c.camera_id && v.start_ns <= m.t_ns && m.t_ns <= v.end_ns)
                {
                    *per_visit.entry(i).or_default() += 1;
                }
            }
            let best = per_visit
                .iter()
                .fold(None, |best: Option<(usize, u64)>, (&i, &n)| match best {
                    Some((_, m)) if m >= n => best,
                    _ => Some((i, n)),
                });
            if let Some((i, _)) = best {
                placed.insert(t.tracklet_id.as_str(), (target, i));
            }
        }
    }
    placed
}

/// Per camera, the trajectories as hypotheses (a trajectory's detections in the camera, one per time: where
/// two of its tracklets overlap, the earlier tracklet's detection is kept), and all cameras as one sequence.
#[allow(clippy::type_complexity)]
fn trajectory_metrics(
    truth: &SceneTruth,
    eval: &TrackletEval,
    trajectories: &[Trajectory],
    params: &MatchParams,
) -> Result<
    (
        Vec<(String, CameraEval)>,
        Counts,
        Vec<Diagnostic>,
        Vec<(String, BTreeMap<u64, Vec<TrackletPoint>>)>,
    ),
    SceneEvalError,
> {
    let trajectory_of: HashMap<&str, u64> = trajectories
        .iter()
        .flat_map(|tr| tr.tracklet_ids.iter().map(move |id| (id.as_str(), tr.trajectory_id)))
        .collect();
    let mut overlaps = 0u64;
    let per_camera: Vec<(String, BTreeMap<u64, Vec<TrackletPoint>>)> = eval
        .cameras
        .iter()
        .map(|(c, _)| {
            let mut points: BTreeMap<u64, Vec<TrackletPoint>> = BTreeMap::new();
            for t in &c.tracklets {
                if let Some(&id) = trajectory_of.get(t.tracklet_id.as_str()) {
                    points.entry(id).or_default().extend(t.path.iter().cloned());
                }
            }
            for p in points.values_mut() {
                let before = p.len();
                p.sort_by_key(|q| q.t_ns);
                p.dedup_by_key(|q| q.t_ns);
                overlaps += (before - p.len()) as u64;
            }
            (c.camera_id.clone(), points)
        })
        .collect();
    let empty = Vec::new();
    let cameras: Vec<Result<(String, CameraEval), SceneEvalError>> = per_camera
        .par_iter()
        .map(|(camera_id, points)| {
            let hypotheses: Vec<Hypothesis> = points.iter().map(|(&id, p)| Hypothesis { id, points: p }).collect();
            let truth = truth.cameras.get(camera_id).unwrap_or(&empty);
            let e = evaluate_camera(truth, &hypotheses, params).map_err(|source| SceneEvalError::Camera {
                camera_id: camera_id.clone(),
                source,
            })?;
            Ok((camera_id.clone(), e))
        })
        .collect();
    let cameras = cameras.into_iter().collect::<Result<Vec<_>, _>>()?;

    // AI City Challenge: the cameras' frames one after another, renumbered 0, 1, ...
    let mut frames: Vec<Frame<BoxPx>> = Vec::new();
    for (camera_id, points) in &per_camera {
        let truth = truth.cameras.get(camera_id).unwrap_or(&empty);
        let camera_frames = frames_from(
            truth.iter().map(|t| (t.t_ns, t.target_id, t.box_in_image)),
            points
                .iter()
                .flat_map(|(&id, p)| p.iter().map(move |q| (q.t_ns, id, q.box_in_image))),
        );
        for mut f in camera_frames {
            f.frame = frames.len() as u64;
            frames.push(f);
        }
    }
    let multi_camera = evaluate_boxes(&frames, params.max_iou_distance).map_err(|source| SceneEvalError::Camera {
        camera_id: "all cameras".into(),
        source,
    })?;
    let mut diagnostics = Vec::new();
    if overlaps > 0 {
        diagnostics.push(Diagnostic {
            code: "trajectory_overlaps_itself".into(),
            count: overlaps,
            detail: "detections of a trajectory at a time its earlier tracklet in the same camera already covers: \
                     left out of the trajectory's per-camera evaluation"
                .into(),
        });
    }
    Ok((cameras, multi_camera, diagnostics, per_camera))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eval::scene::{TruthBox, TruthSource};

    const SECOND: u64 = 1_000_000_000;

    fn b(left_px: f64) -> BoxPx {
        BoxPx {
            left_px,
            top_px: 0.0,
            width_px: 10.0,
            height_px: 10.0,
        }
    }

    /// A target at `left` in `camera` for seconds `from..=to`, one frame a second.
    fn truth(
        cameras: &mut BTreeMap<String, Vec<TruthBox>>,
        camera: &str,
        target_id: u64,
        left: f64,
        from: u64,
        to: u64,
    ) {
        let boxes = cameras.entry(camera.into()).or_default();
        boxes.extend((from..=to).map(|s| TruthBox {
            t_ns: s * SECOND,
            target_id,
            box_in_image: b(left),
            point_in_world_m: None,
        }));
        boxes.sort_by_key(|t| t.t_ns);
    }

    fn tracklet(id: &str, camera: &str, left: f64, from: u64, to: u64) -> Tracklet {
        Tracklet {
            tracklet_id: id.into(),
            camera_id: camera.into(),
            start_ns: from * SECOND,
            end_ns: to * SECOND,
            first_frame: from,
            last_frame: to,
            enter_area_id: None,
            exit_area_id: None,
            start_point_in_world_m: None,
            end_point_in_world_m: None,
            path: (from..=to)
                .map(|s| TrackletPoint {
                    t_ns: s * SECOND,
                    frame: s,
                    box_in_image: b(left),
                    point_in_world_m: None,
                })
                .collect(),
            class_votes: BTreeMap::new(),
            size_m: None,
            mean_hsv_histogram: Vec::new(),
            detection_count: to - from + 1,
            span_frames: to - from + 1,
            miss_rate: 0.0,
        }
    }

    fn trajectory(trajectory_id: u64, tracklets: &[&Tracklet]) -> Trajectory {
        Trajectory {
            trajectory_id,
            tracklet_ids: tracklets.iter().map(|t| t.tracklet_id.clone()).collect(),
            camera_ids: tracklets.iter().map(|t| t.camera_id.clone()).collect(),
            start_ns: tracklets[0].start_ns,
            end_ns: tracklets.last().unwrap().end_ns,
            links: Vec::new(),
            cost: 0.0,
        }
    }

    fn image_truth(cameras: BTreeMap<String, Vec<TruthBox>>) -> SceneTruth {
        SceneTruth {
            source: TruthSource::ImageTruth,
            cameras,
            diagnostics: Vec::new(),
        }
    }

    const PARAMS: CrossParams = CrossParams {
        matching: MatchParams {
            max_iou_distance: 0.5,
            max_ground_distance_m: 1.0,
        },
        visit_gap_s: 10.0,
    };

    /// Target 1: A 0–3 s, B 10–12 s, A 40–41 s (three visits, two true links A-B). Target 2: A 20–22 s,
    /// B 30–31 s (one true link). Tracklets: one per visit, target 1's B visit in two fragments.
    fn scene() -> (SceneTruth, Vec<Tracklet>) {
        let mut cameras = BTreeMap::new();
        truth(&mut cameras, "A", 1, 0.0, 0, 3);
        truth(&mut cameras, "B", 1, 0.0, 10, 12);
        truth(&mut cameras, "A", 1, 0.0, 40, 41);
        truth(&mut cameras, "A", 2, 100.0, 20, 22);
        truth(&mut cameras, "B", 2, 100.0, 30, 31);
        let tracklets = vec![
            tracklet("a1", "A", 0.0, 0, 3),
            tracklet("b1", "B", 0.0, 10, 11),
            tracklet("b1'", "B", 0.0, 12, 12),
            tracklet("a1'", "A", 0.0, 40, 41),
            tracklet("a2", "A", 100.0, 20, 22),
            tracklet("b2", "B", 100.0, 30, 31),
            tracklet("fa", "B", 500.0, 5, 6),
        ];
        let truth = image_truth(cameras);
        (truth, tracklets)
    }

    #[test]
    fn the_oracle_association_recovers_every_link() {
        let (truth, t) = scene();
        let oracle = vec![
            trajectory(0, &[&t[0], &t[1], &t[2], &t[3]]),
            trajectory(1, &[&t[4], &t[5]]),
        ];
        let e = evaluate_cross_camera(&truth, &t, &oracle, &PARAMS).unwrap();
        assert_eq!(e.visits[&1].len(), 3);
        let want = LinkCounts {
            true_links: 3,
            recovered_links: 3,
            hypothesis_links: 3,
            correct_links: 3,
            same_target_links: 3,
        };
        assert_eq!(e.overall, want);
        assert_eq!(e.pairs[&("A".to_string(), "B".to_string())], want);
        assert_eq!(e.multi_camera.metrics().idf1, 1.0);
        let fa = e.tracklet_truth.iter().find(|x| x.tracklet_id == "fa").unwrap();
        assert_eq!(fa.target_id, None);
    }

    #[test]
    fn a_wrong_merge_costs_precision_and_a_missing_link_costs_recall() {
        let (truth, t) = scene();
        // Target 2's tracklets appended to target 1's first visit: a1 → a2 is a wrong merge but within camera
        // A, so not a cross-camera link; target 1's first link a1 → b1 is lost.
        let merged = vec![
            trajectory(0, &[&t[0], &t[4], &t[5]]),
            trajectory(1, &[&t[1], &t[2], &t[3]]),
        ];
        let e = evaluate_cross_camera(&truth, &t, &merged, &PARAMS).unwrap();
        // Links: a2 → b2 (correct, target 2), b1' → a1' (correct: target 1's visits 2 and 3).
        assert_eq!(e.overall.hypothesis_links, 2);
        assert_eq!(e.overall.correct_links, 2);
        assert_eq!(e.overall.recovered_links, 2);
        assert_eq!(e.overall.x_frag(), 1, "a1 → b1 was not made");
        // Now a wrong cross link: target 2's B tracklet continued by target 1's last A visit.
        let wrong = vec![
            trajectory(0, &[&t[0], &t[1], &t[2]]),
            trajectory(1, &[&t[4], &t[5], &t[3]]),
        ];
        let e = evaluate_cross_camera(&truth, &t, &wrong, &PARAMS).unwrap();
        assert_eq!(e.overall.hypothesis_links, 3);
        assert_eq!(e.overall.correct_links, 2);
        assert_eq!(e.overall.precision(), 2.0 / 3.0);
        assert_eq!(e.overall.recall(), 2.0 / 3.0);
        assert_eq!(e.overall.x_ids(), 1);
        assert_eq!(e.overall.same_target_links, 2, "b2 → a1' joins two targets");
    }

    #[test]
    fn overlapping_views_joined_out_of_visit_order_are_same_target_but_not_correct() {
        // Target 3 in three overlapping views: A 0–3 s, C 2–5 s, B 4–8 s; visits by start A, C, B, true
        // links A-C and C-B. The trajectory a → b → c joins the right person, but a → b skips C's visit.
        let mut cameras = BTreeMap::new();
        truth(&mut cameras, "A", 3, 0.0, 0, 3);
        truth(&mut cameras, "C", 3, 0.0, 2, 5);
        truth(&mut cameras, "B", 3, 0.0, 4, 8);
        let truth = image_truth(cameras);
        let t = vec![
            tracklet("a", "A", 0.0, 0, 3),
            tracklet("c", "C", 0.0, 2, 5),
            tracklet("b", "B", 0.0, 4, 8),
        ];
        let e = evaluate_cross_camera(&truth, &t, &[trajectory(0, &[&t[0], &t[2], &t[1]])], &PARAMS).unwrap();
        assert_eq!(e.overall.true_links, 2);
        assert_eq!(e.overall.hypothesis_links, 2);
        assert_eq!(e.overall.correct_links, 1, "only b → c joins consecutive visits");
        assert_eq!(e.overall.same_target_links, 2);
        assert_eq!(e.overall.same_target_precision(), 1.0);
        assert_eq!(e.overall.precision(), 0.5);
    }

    #[test]
    fn multi_camera_idf1_of_a_split_identity() {
        // Target 1 only: A 0–3 s (4 frames), B 10–12 s (3 frames). Two trajectories, one per camera: the
        // global matching gives target 1 the A trajectory: IDTP 4 of 7 truth and 7 predicted boxes,
        // IDF1 = 2·4 / 14.
        let mut cameras = BTreeMap::new();
        truth(&mut cameras, "A", 1, 0.0, 0, 3);
        truth(&mut cameras, "B", 1, 0.0, 10, 12);
        let truth = image_truth(cameras);
        let t = vec![tracklet("a", "A", 0.0, 0, 3), tracklet("b", "B", 0.0, 10, 12)];
        let split = vec![trajectory(0, &[&t[0]]), trajectory(1, &[&t[1]])];
        let e = evaluate_cross_camera(&truth, &t, &split, &PARAMS).unwrap();
        assert_eq!(
            (e.multi_camera.idtp, e.multi_camera.idfp, e.multi_camera.idfn),
            (4, 3, 3)
        );
        assert_eq!(e.multi_camera.metrics().idf1, 8.0 / 14.0);
        // Per camera each trajectory is perfect.
        assert!(e.cameras.iter().all(|(_, c)| c.iou.metrics().idf1 == 1.0));
        let joined = vec![trajectory(0, &[&t[0], &t[1]])];
        let e = evaluate_cross_camera(&truth, &t, &joined, &PARAMS).unwrap();
        assert_eq!(e.multi_camera.metrics().idf1, 1.0);
        assert_eq!(e.overall.recall(), 1.0);
    }

    #[test]
    fn trajectories_must_name_known_tracklets_once() {
        let (truth, t) = scene();
        let mut bad = trajectory(0, &[&t[0]]);
        bad.tracklet_ids[0] = "nope".into();
        let err = evaluate_cross_camera(&truth, &t, &[bad], &PARAMS).unwrap_err();
        assert_eq!(
            err.to_string(),
            "trajectory 0: tracklet nope is not among the tracklets"
        );
        let twice = vec![trajectory(0, &[&t[0]]), trajectory(1, &[&t[0]])];
        let err = evaluate_cross_camera(&truth, &t, &twice, &PARAMS).unwrap_err();
        assert_eq!(err.to_string(), "trajectory 1: tracklet a1 is already on trajectory 0");
    }

    #[test]
    fn link_ratios() {
        let c = LinkCounts {
            true_links: 10,
            recovered_links: 8,
            hypothesis_links: 9,
            correct_links: 8,
            same_target_links: 9,
        };
        assert_eq!(c.recall(), 0.8);
        assert!((c.precision() - 8.0 / 9.0).abs() < 1e-15);
        assert!((c.f_measure() - 2.0 * 0.8 * (8.0 / 9.0) / (0.8 + 8.0 / 9.0)).abs() < 1e-15);
        assert_eq!((c.x_frag(), c.x_ids()), (2, 1));
        assert_eq!(c.same_target_precision(), 1.0);
        assert!(LinkCounts::default().recall().is_nan());
    }
}
