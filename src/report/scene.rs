//! The reports of tracklets and trajectories against a scene's ground truth (`argus eval tracklets`,
//! `argus eval trajectories`): the readable text, its Markdown, the JSON `--json` prints, the per-camera
//! rows, the camera pairs' links (the max-flow paper's Table 4), coverage timelines and bars.

use crate::associate::Trajectory;
use crate::eval::camera::CameraEval;
use crate::eval::cross::{seen_by_all, CrossEval, LinkCounts};
use crate::eval::scene::TruthSource;
use crate::eval::tracklets::{CameraTracklets, SceneEvalParams};
use crate::eval::{Counts, HotaCounts, TrackletTruth};
use crate::report::metrics::{
    ground_table, hota_table, json_number, metrics_json, metrics_with_hota_json, overall_hota, percent, table, OVERALL,
};
use crate::report::{BarChart, BarSeries, Span, Timeline, TimelineRow};
use crate::tracklets::Tracklet;
use std::collections::BTreeMap;
use std::fmt::Write;

/// Where the ground truth came from, in words.
pub fn source_note(source: TruthSource) -> &'static str {
    match source {
        TruthSource::ImageTruth => "ground truth: the scene's annotated image boxes (argus.ImageTruth)",
        TruthSource::LabelledDetections => {
            "ground truth: the scene's detections labelled by argus.CrossCameraIdentity (targets the detector \
             missed are not in it)"
        }
    }
}

/// Rows (per camera, then OVERALL) of one matching; `None` when no camera has it.
pub fn rows_of(cameras: &[(String, &CameraEval)], ground: bool) -> Option<Vec<(String, Counts)>> {
    let mut rows: Vec<(String, Counts)> = cameras
        .iter()
        .filter_map(|(c, e)| if ground { e.ground } else { Some(e.iou) }.map(|k| (c.clone(), k)))
        .collect();
    if rows.is_empty() {
        return None;
    }
    let overall = Counts::overall(&rows.iter().map(|(_, c)| *c).collect::<Vec<_>>());
    rows.push((OVERALL.to_string(), overall));
    Some(rows)
}

/// Rows by name, py-motmetrics' metrics each.
pub fn rows_json(rows: &[(String, Counts)]) -> serde_json::Value {
    serde_json::Value::Object(rows.iter().map(|(n, c)| (n.clone(), metrics_json(c))).collect())
}

/// HOTA per camera, then OVERALL (TrackEval's combination of the cameras).
pub fn hota_rows(cameras: &[(String, &CameraEval)]) -> Vec<(String, HotaCounts)> {
    let mut rows: Vec<(String, HotaCounts)> = cameras.iter().map(|(c, e)| (c.clone(), e.hota)).collect();
    rows.push((OVERALL.to_string(), overall_hota(&rows)));
    rows
}

/// The IoU rows with HOTA's figures beside py-motmetrics' (both lists per camera, then OVERALL).
pub fn iou_rows_json(rows: &[(String, Counts)], hota: &[(String, HotaCounts)]) -> serde_json::Value {
    serde_json::Value::Object(
        rows.iter()
            .zip(hota)
            .map(|((n, c), (_, h))| (n.clone(), metrics_with_hota_json(c, h)))
            .collect(),
    )
}

/// How the tracklets' identities came out: labelled tracklets, false alarms, mean share.
pub fn identity_summary(truth: &[TrackletTruth]) -> serde_json::Value {
    let labelled: Vec<&TrackletTruth> = truth.iter().filter(|t| t.target_id.is_some()).collect();
    let detections: u64 = labelled.iter().map(|t| t.detections).sum();
    let matched: u64 = labelled.iter().map(|t| t.matched_detections).sum();
    serde_json::json!({
        "tracklets": truth.len(),
        "labelled": labelled.len(),
        "false_alarms": truth.len() - labelled.len(),
        "pure": labelled.iter().filter(|t| t.matched_detections == t.detections).count(),
        "detection_share": json_number(matched as f64 / detections as f64),
    })
}

/// The readable report of `argus eval tracklets`.
pub fn tracklets_text(
    iou: &[(String, Counts)],
    ground: Option<&[(String, Counts)]>,
    hota: &[(String, HotaCounts)],
    params: &SceneEvalParams,
    source: TruthSource,
    truth: &[TrackletTruth],
) -> String {
    let mut s = format!(
        "{}\n\nIoU matching (1 - IoU <= {}):\n{}",
        source_note(source),
        params.max_iou_distance,
        table(iou)
    );
    let _ = write!(s, "\nHOTA (TrackEval's, percent):\n{}", hota_table(hota));
    match ground {
        Some(g) => {
            let _ = write!(
                s,
                "\nGround-plane matching (<= {} m; MOTP in metres):\n{}",
                params.max_ground_distance_m,
                ground_table(g)
            );
        }
        None => s += "\nGround-plane matching: not possible (no ground positions on one side)\n",
    }
    let summary = identity_summary(truth);
    let _ = writeln!(
        s,
        "\nTracklets: {} ({} labelled, {} pure, {} false alarms); share of labelled tracklets' detections on their target: {}",
        summary["tracklets"],
        summary["labelled"],
        summary["pure"],
        summary["false_alarms"],
        summary["detection_share"].as_f64().map_or("-".into(), |x| format!("{:.1}%", 100.0 * x)),
    );
    s
}

/// The plain-text report as Markdown: tables in code blocks keep their columns.
pub fn markdown_of(text: &str) -> String {
    let mut out = String::new();
    let mut in_table = false;
    for line in text.lines() {
        let is_table = line.starts_with(' ') || line.contains("  ");
        if is_table != in_table {
            out += "```\n";
        }
        in_table = is_table;
        out += line;
        out.push('\n');
    }
    if in_table {
        out += "```\n";
    }
    out
}

/// `name` with every character but ASCII letters, digits, `-` and `_` replaced by `_`.
pub fn file_safe(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// Per target of a camera (in order of first appearance): where it is in the truth (runs split at gaps over
/// `gap_ns`), and the runs of consecutive matches to one tracklet, coloured by tracklet (a miss inside a run
/// does not break it; a match to another tracklet does).
pub fn coverage(c: &CameraTracklets, e: &CameraEval, gap_ns: u64) -> Timeline {
    let seconds = |t: u64| t as f64 * 1e-9;
    let mut by_target: BTreeMap<u64, Vec<(u64, u64)>> = BTreeMap::new();
    for m in &e.matches {
        by_target.entry(m.truth_id).or_default().push((m.t_ns, m.hypothesis_id));
    }
    let mut targets: Vec<(&u64, &Vec<u64>)> = e.truth_times_ns.iter().collect();
    targets.sort_by_key(|(id, times)| (times[0], **id));
    let rows = targets
        .into_iter()
        .map(|(id, times)| {
            let mut present: Vec<(f64, f64)> = Vec::new();
            let mut last = times[0];
            for &t in times {
                match present.last_mut() {
                    Some(run) if t - last <= gap_ns => run.1 = seconds(t),
                    _ => present.push((seconds(t), seconds(t))),
                }
                last = t;
            }
            let mut spans: Vec<Span> = Vec::new();
            let mut previous: Option<u64> = None;
            for &(t, h) in by_target.get(id).map_or(&[][..], Vec::as_slice) {
                match spans.last_mut() {
                    Some(s) if previous == Some(h) => s.end = seconds(t),
                    _ => spans.push(Span {
                        start: seconds(t),
                        end: seconds(t),
                        key: c.tracklets[h as usize].tracklet_id.clone(),
                    }),
                }
                previous = Some(h);
            }
            TimelineRow {
                label: format!("target {id}"),
                present,
                spans,
            }
        })
        .collect();
    Timeline {
        title: format!("{}: targets covered by tracklets (IoU matching)", c.camera_id),
        x_label: "time (s)".into(),
        rows,
    }
}

/// True links whose two visits have tracklets on one trajectory, over all true links (NaN without any).
pub fn same_target_recall(eval: &CrossEval) -> f64 {
    eval.same_target_recovered.len() as f64 / eval.overall.true_links as f64
}

/// `v`, or null where it is not finite.
pub fn finite_or_null(v: f64) -> serde_json::Value {
    if v.is_finite() {
        serde_json::json!(v)
    } else {
        serde_json::Value::Null
    }
}

/// [`seen_by_all`] as JSON, with its recall.
pub fn seen_by_all_json(eval: &CrossEval) -> serde_json::Value {
    let all = seen_by_all(eval);
    let mut v = serde_json::to_value(all).expect("plain JSON");
    v["recall"] = finite_or_null(all.recall());
    v
}

/// The row of all cameras as one sequence.
pub const MULTI_CAMERA: &str = "MULTI_CAMERA";

/// Camera pairs as `a-b`, then OVERALL.
pub fn pair_rows(eval: &CrossEval) -> Vec<(String, LinkCounts)> {
    let mut rows: Vec<(String, LinkCounts)> = eval.pairs.iter().map(|((a, b), c)| (format!("{a}-{b}"), *c)).collect();
    rows.push((OVERALL.to_string(), eval.overall));
    rows
}

/// A camera pair's link counts and ratios.
pub fn links_json(c: &LinkCounts) -> serde_json::Value {
    serde_json::json!({
        "true_links": c.true_links,
        "recovered_links": c.recovered_links,
        "hypothesis_links": c.hypothesis_links,
        "correct_links": c.correct_links,
        "recall": json_number(c.recall()),
        "precision": json_number(c.precision()),
        "f_measure": json_number(c.f_measure()),
        "same_target_links": c.same_target_links,
        "same_target_precision": json_number(c.same_target_precision()),
        "x_frag": c.x_frag(),
        "x_ids": c.x_ids(),
    })
}

/// The paper's Table 4 shape: one row per camera pair, then overall.
pub fn pair_table(rows: &[(String, LinkCounts)]) -> String {
    let header = [
        "camera pair",
        "true links",
        "hyp. links",
        "correct",
        "recall",
        "precision",
        "F-measure",
        "same-target prec.",
        "X-Frag",
        "X-IDS",
    ];
    let cells: Vec<[String; 10]> = rows
        .iter()
        .map(|(n, c)| {
            [
                n.clone(),
                c.true_links.to_string(),
                c.hypothesis_links.to_string(),
                c.correct_links.to_string(),
                percent(c.recall()),
                percent(c.precision()),
                percent(c.f_measure()),
                percent(c.same_target_precision()),
                c.x_frag().to_string(),
                c.x_ids().to_string(),
            ]
        })
        .collect();
    let widths: Vec<usize> = (0..10)
        .map(|k| {
            cells
                .iter()
                .map(|r| r[k].len())
                .chain([header[k].len()])
                .max()
                .unwrap_or(0)
        })
        .collect();
    let mut s = String::new();
    for (k, h) in header.iter().enumerate() {
        let _ = if k == 0 {
            write!(s, "{h:<w$}", w = widths[0])
        } else {
            write!(s, "  {h:>w$}", w = widths[k])
        };
    }
    s.push('\n');
    for r in &cells {
        for (k, v) in r.iter().enumerate() {
            let _ = if k == 0 {
                write!(s, "{v:<w$}", w = widths[0])
            } else {
                write!(s, "  {v:>w$}", w = widths[k])
            };
        }
        s.push('\n');
    }
    s
}

/// The readable report of `argus eval trajectories`.
pub fn trajectories_text(
    eval: &CrossEval,
    pairs: &[(String, LinkCounts)],
    per_camera: &[(String, Counts)],
    params: &SceneEvalParams,
    source: TruthSource,
    trajectories: usize,
) -> String {
    let m = eval.multi_camera.metrics();
    let summary = identity_summary(&eval.tracklet_truth);
    let mut s = format!(
        "{}\n{} trajectories over {} tracklets ({} labelled, {} false alarms); visits split at gaps over {} s\n\n",
        source_note(source),
        trajectories,
        summary["tracklets"],
        summary["labelled"],
        summary["false_alarms"],
        params.visit_gap_s
    );
    let _ = write!(s, "Cross-camera links (Table 4):\n{}", pair_table(pairs));
    let _ = write!(
        s,
        "\nMulti-camera identity (AI City Challenge: all cameras as one sequence): IDF1 {}  IDP {}  IDR {}\n",
        percent(m.idf1),
        percent(m.idp),
        percent(m.idr)
    );
    let all = seen_by_all(eval);
    let _ = writeln!(
        s,
        "Same-target recall (true links whose two visits share a trajectory, in any order): {}",
        percent(same_target_recall(eval))
    );
    let _ = writeln!(
        s,
        "Targets seen by all cameras (Table 2): {}; recall {}, MT / PT / ML {} / {} / {}, Frag {}, X-Frag {} of {} true links ({} same-target recovered)",
        all.targets,
        percent(all.recall()),
        all.mostly_tracked,
        all.partially_tracked,
        all.mostly_lost,
        all.fragmentations,
        all.x_frag,
        all.true_links,
        all.same_target_recovered_links
    );
    let _ = write!(
        s,
        "\nPer camera, trajectories as hypotheses (IoU matching, 1 - IoU <= {}):\n{}",
        params.max_iou_distance,
        table(per_camera)
    );
    s
}

/// Bars of the cross-camera link recall, precision and F-measure per camera pair.
pub fn pair_bars(pairs: &[(String, LinkCounts)]) -> String {
    let series = |name: &str, f: fn(&LinkCounts) -> f64| BarSeries {
        name: name.into(),
        values: pairs.iter().map(|(_, c)| f(c)).collect(),
    };
    BarChart {
        title: "Cross-camera links per camera pair".into(),
        y_label: "ratio".into(),
        groups: pairs.iter().map(|(n, _)| n.clone()).collect(),
        series: vec![
            series("Recall", LinkCounts::recall),
            series("Precision", LinkCounts::precision),
            series("F-measure", LinkCounts::f_measure),
        ],
        y_range: Some((0.0, 1.0)),
    }
    .render()
}

/// Per target (in order of first visit): its visits (grey) and the trajectories covering its tracklets,
/// coloured by trajectory — one colour along a row is a target kept under one identity across cameras.
pub fn target_timeline(eval: &CrossEval, trajectories: &[Trajectory], tracklets: &[Tracklet]) -> Timeline {
    let seconds = |t: u64| t as f64 * 1e-9;
    let trajectory_of: BTreeMap<&str, u64> = trajectories
        .iter()
        .flat_map(|tr| tr.tracklet_ids.iter().map(move |id| (id.as_str(), tr.trajectory_id)))
        .collect();
    let span_of: BTreeMap<&str, (u64, u64)> = tracklets
        .iter()
        .map(|t| (t.tracklet_id.as_str(), (t.start_ns, t.end_ns)))
        .collect();
    let mut spans: BTreeMap<u64, Vec<Span>> = BTreeMap::new();
    for t in &eval.tracklet_truth {
        let (Some(target), Some(id)) = (t.target_id, trajectory_of.get(t.tracklet_id.as_str())) else {
            continue;
        };
        let (a, b) = span_of[t.tracklet_id.as_str()];
        spans.entry(target).or_default().push(Span {
            start: seconds(a),
            end: seconds(b),
            key: format!("trajectory {id}"),
        });
    }
    let mut targets: Vec<(&u64, &Vec<crate::eval::cross::Visit>)> = eval.visits.iter().collect();
    targets.sort_by_key(|(id, v)| (v[0].start_ns, **id));
    let rows = targets
        .into_iter()
        .map(|(id, visits)| {
            let mut s = spans.remove(id).unwrap_or_default();
            s.sort_by(|a, b| a.start.total_cmp(&b.start).then(a.key.cmp(&b.key)));
            TimelineRow {
                label: format!("target {id}"),
                present: visits
                    .iter()
                    .map(|v| (seconds(v.start_ns), seconds(v.end_ns)))
                    .collect(),
                spans: s,
            }
        })
        .collect();
    Timeline {
        title: "Targets across cameras: visits (grey) and the trajectories covering them".into(),
        x_label: "time (s)".into(),
        rows,
    }
}

/// What `argus eval tracklets --json` prints (and its report's `metrics.json`).
pub fn tracklets_json(
    iou: &[(String, Counts)],
    ground: Option<&[(String, Counts)]>,
    hota: &[(String, HotaCounts)],
    truth: &[TrackletTruth],
    params: &SceneEvalParams,
) -> serde_json::Value {
    serde_json::json!({
        "iou": iou_rows_json(iou, hota),
        "ground": ground.map_or(serde_json::Value::Null, rows_json),
        "tracklets": identity_summary(truth),
        "params": serde_json::to_value(params).expect("plain JSON"),
    })
}

/// What `argus eval trajectories --json` prints (and its report's `metrics.json`).
pub fn trajectories_json(
    eval: &CrossEval,
    pairs: &[(String, LinkCounts)],
    per_camera: &[(String, Counts)],
    hota: &[(String, HotaCounts)],
    trajectories: usize,
    params: &SceneEvalParams,
) -> serde_json::Value {
    serde_json::json!({
        "pairs": serde_json::Value::Object(pairs.iter().map(|(n, c)| (n.clone(), links_json(c))).collect()),
        "cameras": iou_rows_json(per_camera, hota),
        "multi_camera": metrics_json(&eval.multi_camera),
        "same_target_recall": finite_or_null(same_target_recall(eval)),
        "seen_by_all": seen_by_all_json(eval),
        "tracklets": identity_summary(&eval.tracklet_truth),
        "trajectories": trajectories,
        "params": serde_json::to_value(params).expect("plain JSON"),
    })
}
