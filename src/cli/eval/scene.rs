//! `argus eval tracklets` and `argus eval trajectories`: a pipeline's outputs against the scene's ground truth,
//! per camera and across cameras.

use super::{write_folder, write_report};
use crate::cli::input::{expect_kind, expect_made_from, read_config, reading_done, reading_shown, records_shown, Kind};
use crate::cli::out::{out, outln};
use crate::cli::{Outcome, Ui};
use anyhow::Context;
use argus::associate::Trajectory;
use argus::config;
use argus::eval::camera::CameraEval;
use argus::eval::cross::{evaluate_cross_camera, CrossEval, CrossParams};
use argus::eval::record::Matching;
use argus::eval::scene::{scene_truth, SceneTruth};
use argus::eval::tracklets::{evaluate_tracklets, SceneEvalParams, TrackletEval};
use argus::eval::{Counts, HotaCounts, MetricsRecord, TrackletTruth};
use argus::log::{LogReader, LogWriter, Provenance, Record};
use argus::report::metrics::metric_bars;
use argus::report::scene::{
    coverage, file_safe, hota_rows, markdown_of, pair_bars, pair_rows, rows_of, target_timeline, tracklets_json,
    tracklets_text, trajectories_json, trajectories_text, MULTI_CAMERA,
};
use argus::scene::{Camera, Detection, LabelledDetection};
use argus::tracklets::compact::decode_labelled;
use argus::tracklets::Tracklet;
use std::collections::BTreeMap;
use std::fmt::Write;
use std::path::{Path, PathBuf};

/// Flags both commands share.
#[derive(Debug, clap::Args)]
pub struct SceneFlags {
    /// The scene file (what `argus ingest` or `argus synth` wrote): its ground truth is /scene/image_truth
    /// (with /scene/truth for ground positions) or, when it has none, the detections of /scene/detections
    /// labelled by /scene/identities.
    #[arg(long, value_name = "FILE")]
    scene: PathBuf,
    /// TOML file of parameters (the flags' names with underscores); flags override it.
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Largest IoU distance 1 − IoU at which a box pair may be matched [default: 0.5, IoU at least 0.5 as
    /// MOTChallenge].
    #[arg(long, value_name = "DISTANCE")]
    max_iou_distance: Option<f64>,
    /// Largest ground-plane distance at which a pair may be matched, metres (ground-plane matching of
    /// `eval tracklets`; trajectories are matched by IoU) [default: 1].
    #[arg(long, value_name = "M")]
    max_ground_distance_m: Option<f64>,
    /// Print one JSON object on one line (metric names as py-motmetrics names them; undefined ratios are null).
    #[arg(long)]
    json: bool,
    /// Also write the metrics as `argus.Metrics` records (/metrics; trajectories also /metrics/cross_camera
    /// and /metrics/multi_camera) and every tracklet's ground-truth identity as `argus.TrackletTruth`
    /// (/eval/tracklet_truth) to this MCAP file.
    #[arg(short, long, value_name = "FILE")]
    out: Option<PathBuf>,
    /// Also write a report folder: metrics.json, metrics.md and SVG plots.
    #[arg(long, value_name = "DIR")]
    report: Option<PathBuf>,
    /// Evaluate tracklets that, by their provenance, were not made from the --scene file (refused otherwise).
    #[arg(long)]
    force_mismatch: bool,
}

#[derive(Debug, clap::Args)]
#[command(after_help = "\
Per camera, the tracklets' detections are the hypotheses (one id per tracklet) and the camera's ground truth \
the objects, matched frame by frame as py-motmetrics 1.4.0 does: by IoU (MOTChallenge's 0.5) and, where both \
sides have ground positions (tracklet points' point_in_world_m; /scene/truth or the labelled detections' own \
positions), by Euclidean distance on the ground plane. Frames are the distinct data times. OVERALL adds up \
the cameras' counts. Each tracklet gets the identity it was matched to most (its share of detections is \
recorded). With labelled detections as truth, targets the detector missed are not in the truth.

--json prints {\"iou\": {CAMERA | \"OVERALL\": {idf1, idp, idr, recall, precision, num_unique_objects, \
mostly_tracked, partially_tracked, mostly_lost, num_false_positives, num_misses, num_switches, \
num_fragmentations, mota, motp}}, \"ground\": {...} or null, \"tracklets\": {tracklets, labelled, \
false_alarms, pure, detection_share}, \"params\": {...}}. --export-mot writes, per camera, the MOTChallenge text \
the metrics were computed from (frames numbered 1, 2, ... in time order), so outside tools such as \
py-motmetrics can check them.")]
pub struct TrackletsArgs {
    /// The tracklets file (what `argus tracklets` wrote).
    tracklets: PathBuf,
    #[command(flatten)]
    flags: SceneFlags,
    /// Also write per camera CAMERA/gt.txt and CAMERA/res.txt (frame, id, left, top, width, height, 1,
    /// -1, -1, -1) and CAMERA/gt_ground.txt and CAMERA/res_ground.txt (frame, id, x_m, y_m) to this folder.
    #[arg(long, value_name = "DIR")]
    export_mot: Option<PathBuf>,
}

#[derive(Debug, clap::Args)]
#[command(after_help = "\
Ground truth: each tracklet gets the identity its detections were matched to most (IoU matching against its \
camera's truth). A target's visit of a camera is a run of its truth there, split where it is absent for more \
than --visit-gap-s; its visits in all cameras are ordered by start. A TRUE CROSS-CAMERA LINK joins two \
consecutive visits of the same target in two different cameras. Each pair of consecutive tracklets of a \
trajectory in different cameras is a HYPOTHESISED LINK; it is CORRECT when both tracklets have the same \
identity and lie in consecutive visits of it (a tracklet lies in the visit holding most of its matched \
detections), and it then RECOVERS that true link. Per camera pair (both directions together) and overall: \
recall = recovered / true links, precision = correct / hypothesised links, F = 2PR / (P + R), X-Frag = true \
links not recovered, X-IDS = hypothesised links not correct.

Also: per camera, MT/PT/ML, Frag and the other CLEAR-MOT and identity metrics with the trajectory ids as \
hypotheses (tracklets on no trajectory are left out, as the association rejected them); and the \
multi-camera IDF1 as the AI City Challenge computes it: all cameras' frames as one sequence, global truth \
ids against trajectory ids, one identity matching.

--json prints {\"pairs\": {\"CAM_A-CAM_B\" | \"OVERALL\": {true_links, recovered_links, hypothesis_links, \
correct_links, recall, precision, f_measure, same_target_links, same_target_precision, x_frag, x_ids}}, \"cameras\": {CAMERA | \"OVERALL\": \
{py-motmetrics names}}, \"multi_camera\": {py-motmetrics names}, \"tracklets\": {...}, \"trajectories\": N, \
\"params\": {...}}.")]
pub struct TrajectoriesArgs {
    /// The trajectories file (what `argus associate` wrote).
    trajectories: PathBuf,
    /// The tracklets the trajectories are made of (what `argus tracklets` wrote).
    #[arg(long, value_name = "FILE")]
    tracklets: PathBuf,
    #[command(flatten)]
    flags: SceneFlags,
    /// A target absent from a camera's truth for longer than this starts a new visit, seconds [default: 10].
    #[arg(long, value_name = "S")]
    visit_gap_s: Option<f64>,
    /// Also write, per camera, CAMERA/gt.txt and CAMERA/res.txt (MOTChallenge text, the trajectory ids as
    /// track ids, frames numbered 1, 2, ... in time order), and ALL_CAMERAS/gt.txt and ALL_CAMERAS/res.txt:
    /// the cameras' frames one after another, the multi-camera sequence.
    #[arg(long, value_name = "DIR")]
    export_mot: Option<PathBuf>,
}

/// An input file of `kind`, open, with its digest recorded; with its own provenance.
fn open(
    path: &Path,
    provenance: &mut Provenance,
    command: &str,
    kind: Kind,
) -> anyhow::Result<(LogReader, Option<Provenance>)> {
    let reader = LogReader::open(path)?;
    let own = expect_kind(&reader, command, kind)?;
    provenance.add_input_digest(path, reader.sha256_hex()?);
    Ok((reader, own))
}

/// The tracklets and the truth of their scene, refused when the tracklets were not made from it
/// (`--force-mismatch` lets them through).
fn read_tracklets_and_truth(
    flags: &SceneFlags,
    tracklets_path: &Path,
    provenance: &mut Provenance,
    command: &str,
    ui: &Ui,
) -> anyhow::Result<(Vec<Tracklet>, SceneTruth)> {
    let (tracklets, tracklets_provenance) = read_tracklets(tracklets_path, provenance, command, ui)?;
    let (truth, _) = read_truth(&flags.scene, provenance, command, ui)?;
    let scene_sha256 = &provenance.inputs.last().expect("the scene was read last").sha256;
    expect_made_from(
        tracklets_path,
        tracklets_provenance.as_ref(),
        &flags.scene,
        scene_sha256,
        flags.force_mismatch,
        ui,
    )?;
    Ok((tracklets, truth))
}

pub(crate) fn records<T: Record + Send>(reader: &LogReader, path: &Path, topic: &str) -> anyhow::Result<Vec<T>> {
    let records = reader
        .read_all::<T>(topic)
        .with_context(|| format!("{}: topic {topic}", path.display()))?;
    Ok(records.into_iter().map(|s| s.record).collect())
}

/// The resolved parameters, and a provenance holding them and the config file's digest.
fn params(
    flags: &SceneFlags,
    visit_gap_s: Option<f64>,
    command: &str,
) -> anyhow::Result<(SceneEvalParams, Provenance)> {
    let file = read_config(flags.config.as_deref())?;
    let given = argus::flags! {
        "max_iou_distance" => flags.max_iou_distance,
        "max_ground_distance_m" => flags.max_ground_distance_m,
        "visit_gap_s" => visit_gap_s,
    }?;
    let params: SceneEvalParams = config::resolve(file.as_ref().map(|(n, t)| (n.as_str(), t.as_str())), given)?;
    params.validate().map_err(|e| anyhow::anyhow!("{command}: {e}"))?;
    let mut provenance = Provenance::new(command, &params);
    if let Some((name, text)) = &file {
        provenance.add_input(Path::new(name), text.as_bytes());
    }
    Ok((params, provenance))
}

/// Reads the scene's truth.
pub(crate) fn read_truth(
    path: &Path,
    provenance: &mut Provenance,
    command: &str,
    ui: &Ui,
) -> anyhow::Result<(SceneTruth, Vec<Camera>)> {
    let (mut reader, _) = open(path, provenance, command, Kind::Scene)?;
    let cameras = records(&reader, path, "/scene/cameras")?;
    let image_truth = records_shown(&mut reader, "/scene/image_truth", command, ui)?;
    let ground = records_shown(&mut reader, "/scene/truth", command, ui)?;
    let (detections, identities) = if image_truth.is_empty() {
        (
            labelled_detections(&mut reader, command, ui)?,
            records(&reader, path, "/scene/identities")?,
        )
    } else {
        (Vec::new(), Vec::new())
    };
    let truth = scene_truth(&image_truth, &ground, &detections, &identities).with_context(|| {
        format!(
            "{command}: {}: no ground truth: expected argus.ImageTruth on /scene/image_truth, or argus.Detection \
             on /scene/detections with track ids that argus.CrossCameraIdentity on /scene/identities labels",
            path.display()
        )
    })?;
    for d in &truth.diagnostics {
        provenance.add_diagnostic(&d.code, d.count, d.detail.clone());
    }
    Ok((truth, cameras))
}

/// The scene's detections as ground truth reads them (`decode_labelled`: histograms checked, not
/// converted), the messages decoded shown as progress.
fn labelled_detections(reader: &mut LogReader, command: &str, ui: &Ui) -> anyhow::Result<Vec<LabelledDetection>> {
    const TOPIC: &str = "/scene/detections";
    let bar = reading_shown(&mut [(reader, &[TOPIC])], &format!("{command}: {TOPIC}"), ui);
    let out = reader.read_all_as::<Detection, _>(TOPIC, decode_labelled);
    reading_done(&mut [reader], bar, ui);
    let out = out.with_context(|| format!("{}: topic {TOPIC}", reader.path().display()))?;
    Ok(out.into_iter().map(|s| s.record).collect())
}

/// The tracklets of a tracklets file, with the file's own provenance.
pub(crate) fn read_tracklets(
    path: &Path,
    provenance: &mut Provenance,
    command: &str,
    ui: &Ui,
) -> anyhow::Result<(Vec<Tracklet>, Option<Provenance>)> {
    let (mut reader, own) = open(path, provenance, command, Kind::Tracklets)?;
    Ok((records_shown(&mut reader, "/tracklets", command, ui)?, own))
}

fn report_diagnostics(provenance: &Provenance, ui: &Ui, command: &str) {
    if !ui.quiet {
        for d in &provenance.diagnostics {
            eprintln!("{command}: {}: {} ({}×)", d.code, d.detail, d.count);
        }
    }
}

fn write_metrics(
    w: &mut LogWriter,
    iou: &[(String, Counts)],
    ground: Option<&[(String, Counts)]>,
    hota: &[(String, HotaCounts)],
    params: &SceneEvalParams,
) -> anyhow::Result<u64> {
    let mut channel = w.channel::<MetricsRecord>("/metrics")?;
    let mut n = 0;
    for (name, h) in hota {
        w.write(&mut channel, 0, &MetricsRecord::hota(name, h))?;
        n += 1;
    }
    let sets = [
        (
            Some(iou),
            Matching::Iou {
                max_distance: params.max_iou_distance,
            },
        ),
        (
            ground,
            Matching::Ground {
                max_distance_m: params.max_ground_distance_m,
            },
        ),
    ];
    for (rows, matching) in sets {
        for (name, counts) in rows.into_iter().flatten() {
            for record in MetricsRecord::groups(name, &matching, counts) {
                w.write(&mut channel, 0, &record)?;
                n += 1;
            }
        }
    }
    Ok(n)
}

fn write_tracklet_truth(w: &mut LogWriter, truth: &[TrackletTruth], tracklets: &[Tracklet]) -> anyhow::Result<()> {
    let start: BTreeMap<&str, u64> = tracklets.iter().map(|t| (t.tracklet_id.as_str(), t.start_ns)).collect();
    let mut sorted: Vec<&TrackletTruth> = truth.iter().collect();
    sorted.sort_by(|a, b| {
        (start[a.tracklet_id.as_str()], &a.tracklet_id).cmp(&(start[b.tracklet_id.as_str()], &b.tracklet_id))
    });
    let mut channel = w.channel::<TrackletTruth>("/eval/tracklet_truth")?;
    for t in sorted {
        w.write(&mut channel, start[t.tracklet_id.as_str()], t)?;
    }
    Ok(())
}

pub fn run_tracklets(args: TrackletsArgs, ui: &Ui) -> anyhow::Result<Outcome> {
    const COMMAND: &str = "eval tracklets";
    let (params, mut provenance) = params(&args.flags, None, COMMAND)?;
    let (tracklets, truth) = read_tracklets_and_truth(&args.flags, &args.tracklets, &mut provenance, COMMAND, ui)?;
    let eval = evaluate_tracklets(&truth, &tracklets, &params.matching()).with_context(|| {
        format!(
            "{COMMAND}: {} against {}",
            args.tracklets.display(),
            args.flags.scene.display()
        )
    })?;
    let cameras: Vec<(String, &CameraEval)> = eval.cameras.iter().map(|(c, e)| (c.camera_id.clone(), e)).collect();
    let iou = rows_of(&cameras, false).expect("the truth has a camera");
    let ground = rows_of(&cameras, true);
    let hota = hota_rows(&cameras);
    report_diagnostics(&provenance, ui, COMMAND);

    let json = tracklets_json(&iou, ground.as_deref(), &hota, &eval.tracklet_truth, &params);
    let text = tracklets_text(
        &iou,
        ground.as_deref(),
        &hota,
        &params,
        truth.source,
        &eval.tracklet_truth,
    );
    if let Some(out) = &args.flags.out {
        let mut w = LogWriter::create(out)?;
        let n = write_metrics(&mut w, &iou, ground.as_deref(), &hota, &params)?;
        write_tracklet_truth(&mut w, &eval.tracklet_truth, &tracklets)?;
        let path = w.finish(&provenance)?;
        ui.note(&format!(
            "wrote {}: {n} metric records, {} tracklet identities",
            path.display(),
            eval.tracklet_truth.len()
        ));
    }
    if let Some(dir) = &args.flags.report {
        let mut files = vec![
            (
                "metrics.json".to_string(),
                serde_json::to_string_pretty(&json).expect("plain JSON") + "\n",
            ),
            (
                "metrics.md".to_string(),
                format!("# Tracklets against the scene's ground truth\n\n{}", markdown_of(&text)),
            ),
            (
                "cameras.svg".to_string(),
                metric_bars(&iou, "Tracklets per camera (IoU matching)"),
            ),
        ];
        if let Some(g) = &ground {
            files.push((
                "cameras_ground.svg".into(),
                metric_bars(g, "Tracklets per camera (ground-plane matching)"),
            ));
        }
        for (c, e) in &eval.cameras {
            let gap_ns = (params.visit_gap_s * 1e9).round() as u64;
            files.extend(coverage(c, e, gap_ns).page_files(&format!("coverage_{}", file_safe(&c.camera_id))));
        }
        let count = files.len() + 1;
        write_report(dir, &provenance.input_paths.0, "argus eval tracklets", files)?;
        ui.note(&format!(
            "wrote {}: {count} files (index.html has them all)",
            dir.display()
        ));
    }
    if let Some(dir) = &args.export_mot {
        export_mot(dir, &provenance.input_paths.0, &truth, &eval)?;
        ui.note(&format!("wrote {}: MOTChallenge text per camera", dir.display()));
    }
    // The tables last: a stage that fails writing its output prints nothing.
    if args.flags.json {
        outln!("{}", serde_json::to_string(&json).expect("plain JSON"))?;
    } else {
        out!("{text}")?;
    }
    Ok(Outcome::Success)
}

/// Per camera, the MOTChallenge text the metrics were computed from.
fn export_mot(dir: &Path, inputs: &[PathBuf], truth: &SceneTruth, eval: &TrackletEval) -> anyhow::Result<()> {
    let empty = Vec::new();
    let mut files: Vec<(String, String)> = Vec::new();
    for (c, e) in &eval.cameras {
        let frame_of = |t: u64| e.frame_times_ns.binary_search(&t).map(|k| k + 1);
        let camera_truth = truth.cameras.get(&c.camera_id).unwrap_or(&empty);
        let (mut gt, mut gt_ground, mut res, mut res_ground) =
            (String::new(), String::new(), String::new(), String::new());
        for t in camera_truth {
            let f = frame_of(t.t_ns).expect("truth times are frames");
            let b = &t.box_in_image;
            let _ = writeln!(
                gt,
                "{f},{},{},{},{},{},1,-1,-1,-1",
                t.target_id, b.left_px, b.top_px, b.width_px, b.height_px
            );
            if let Some([x, y]) = t.point_in_world_m {
                let _ = writeln!(gt_ground, "{f},{},{x},{y}", t.target_id);
            }
        }
        for (k, tr) in c.tracklets.iter().enumerate() {
            for p in &tr.path {
                let f = frame_of(p.t_ns).expect("tracklet times are frames");
                let b = &p.box_in_image;
                let _ = writeln!(
                    res,
                    "{f},{k},{},{},{},{},1,-1,-1,-1",
                    b.left_px, b.top_px, b.width_px, b.height_px
                );
                if let Some([x, y]) = p.point_in_world_m {
                    let _ = writeln!(res_ground, "{f},{k},{x},{y}");
                }
            }
        }
        let name = file_safe(&c.camera_id);
        for (file, text) in [
            ("gt.txt", gt),
            ("res.txt", res),
            ("gt_ground.txt", gt_ground),
            ("res_ground.txt", res_ground),
        ] {
            files.push((format!("{name}/{file}"), text));
        }
    }
    write_folder(dir, inputs, &files)
}

pub fn run_trajectories(args: TrajectoriesArgs, ui: &Ui) -> anyhow::Result<Outcome> {
    const COMMAND: &str = "eval trajectories";
    let (params, mut provenance) = params(&args.flags, args.visit_gap_s, COMMAND)?;
    let trajectories: Vec<Trajectory> = {
        let (reader, _) = open(&args.trajectories, &mut provenance, COMMAND, Kind::Trajectories)?;
        records(&reader, &args.trajectories, "/trajectories")?
    };
    let (tracklets, truth) = read_tracklets_and_truth(&args.flags, &args.tracklets, &mut provenance, COMMAND, ui)?;
    let cross = CrossParams {
        matching: params.matching(),
        visit_gap_s: params.visit_gap_s,
    };
    let eval = evaluate_cross_camera(&truth, &tracklets, &trajectories, &cross).with_context(|| {
        format!(
            "{COMMAND}: {} (with {} against {})",
            args.trajectories.display(),
            args.tracklets.display(),
            args.flags.scene.display()
        )
    })?;
    for d in &eval.diagnostics {
        provenance.add_diagnostic(&d.code, d.count, d.detail.clone());
    }
    report_diagnostics(&provenance, ui, COMMAND);
    let cameras: Vec<(String, &CameraEval)> = eval.cameras.iter().map(|(c, e)| (c.clone(), e)).collect();
    let per_camera = rows_of(&cameras, false).expect("the truth has a camera");
    let hota = hota_rows(&cameras);
    let pairs = pair_rows(&eval);
    let json = trajectories_json(&eval, &pairs, &per_camera, &hota, trajectories.len(), &params);
    let text = trajectories_text(&eval, &pairs, &per_camera, &params, truth.source, trajectories.len());
    if let Some(out) = &args.flags.out {
        let mut w = LogWriter::create(out)?;
        let n = write_metrics(&mut w, &per_camera, None, &hota, &params)?;
        let matching = Matching::Iou {
            max_distance: params.max_iou_distance,
        };
        let mut channel = w.channel::<MetricsRecord>("/metrics/cross_camera")?;
        for (name, c) in &pairs {
            w.write(&mut channel, 0, &MetricsRecord::cross_camera(name, &matching, c))?;
        }
        let mut channel = w.channel::<MetricsRecord>("/metrics/multi_camera")?;
        for record in MetricsRecord::groups(MULTI_CAMERA, &matching, &eval.multi_camera) {
            w.write(&mut channel, 0, &record)?;
        }
        write_tracklet_truth(&mut w, &eval.tracklet_truth, &tracklets)?;
        let path = w.finish(&provenance)?;
        ui.note(&format!(
            "wrote {}: {} metric records",
            path.display(),
            n + pairs.len() as u64 + 3
        ));
    }
    if let Some(dir) = &args.flags.report {
        let mut files = vec![
            (
                "metrics.json".to_string(),
                serde_json::to_string_pretty(&json).expect("plain JSON") + "\n",
            ),
            (
                "metrics.md".to_string(),
                format!("# Trajectories across cameras\n\n{}", markdown_of(&text)),
            ),
            ("pairs.svg".to_string(), pair_bars(&pairs)),
            (
                "cameras.svg".to_string(),
                metric_bars(&per_camera, "Trajectories per camera (IoU matching)"),
            ),
        ];
        files.extend(target_timeline(&eval, &trajectories, &tracklets).page_files("targets"));
        let count = files.len() + 1;
        write_report(dir, &provenance.input_paths.0, "argus eval trajectories", files)?;
        ui.note(&format!(
            "wrote {}: {count} files (index.html has them all)",
            dir.display()
        ));
    }
    if let Some(dir) = &args.export_mot {
        export_trajectories_mot(dir, &provenance.input_paths.0, &truth, &eval)?;
        ui.note(&format!(
            "wrote {}: MOTChallenge text per camera and of all cameras",
            dir.display()
        ));
    }
    // The tables last: a stage that fails writing its output prints nothing.
    if args.flags.json {
        outln!("{}", serde_json::to_string(&json).expect("plain JSON"))?;
    } else {
        out!("{text}")?;
    }
    Ok(Outcome::Success)
}

/// The per-camera and the multi-camera sequences of the trajectory evaluation as MOTChallenge text.
fn export_trajectories_mot(dir: &Path, inputs: &[PathBuf], truth: &SceneTruth, eval: &CrossEval) -> anyhow::Result<()> {
    let empty = Vec::new();
    let (mut all_gt, mut all_res, mut offset) = (String::new(), String::new(), 0usize);
    let mut files: Vec<(String, String)> = Vec::new();
    for ((camera_id, e), (_, points)) in eval.cameras.iter().zip(&eval.trajectory_points) {
        let frame_of = |t: u64| {
            e.frame_times_ns
                .binary_search(&t)
                .map(|k| k + 1)
                .expect("times are frames")
        };
        let (mut gt, mut res) = (String::new(), String::new());
        for t in truth.cameras.get(camera_id).unwrap_or(&empty) {
            let b = &t.box_in_image;
            let row = |f: usize| {
                format!(
                    "{f},{},{},{},{},{},1,-1,-1,-1\n",
                    t.target_id, b.left_px, b.top_px, b.width_px, b.height_px
                )
            };
            gt += &row(frame_of(t.t_ns));
            all_gt += &row(offset + frame_of(t.t_ns));
        }
        for (id, ps) in points {
            for p in ps {
                let b = &p.box_in_image;
                let row = |f: usize| {
                    format!(
                        "{f},{id},{},{},{},{},1,-1,-1,-1\n",
                        b.left_px, b.top_px, b.width_px, b.height_px
                    )
                };
                res += &row(frame_of(p.t_ns));
                all_res += &row(offset + frame_of(p.t_ns));
            }
        }
        offset += e.frame_times_ns.len();
        let name = file_safe(camera_id);
        files.push((format!("{name}/gt.txt"), gt));
        files.push((format!("{name}/res.txt"), res));
    }
    files.push(("ALL_CAMERAS/gt.txt".into(), all_gt));
    files.push(("ALL_CAMERAS/res.txt".into(), all_res));
    write_folder(dir, inputs, &files)
}
