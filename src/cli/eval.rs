//! `argus eval`: tracking results against ground truth. `argus eval mot` reads MOTChallenge text files,
//! one ground-truth and one results file per sequence, and prints py-motmetrics' metrics per sequence and
//! overall; optionally it writes them to `metrics.mcap` and a report folder.

use crate::cli::input::{read_input, read_input_undigested, Input};
use crate::cli::out::{out, outln};
use crate::cli::{Outcome, Ui};
use anyhow::{bail, Context};
use argus::eval::record::Matching;
use argus::eval::{self, Counts, HotaCounts, MetricsRecord};
use argus::ingest::mot::{self, MotParams};
use argus::log::{LogWriter, OutputFolder, Provenance};
use argus::report::metrics::{hota_table, markdown, metric_bars, metrics_map, overall_hota, table, OVERALL};
use argus::scene::BoxPx;
use rayon::prelude::*;
use serde::Serialize;
use std::path::{Path, PathBuf};

#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    command: Command,
}

pub(crate) mod scene;

#[derive(Debug, clap::Subcommand)]
enum Command {
    /// MOTChallenge files: `--gt GT --res RES` per sequence; metrics per sequence and OVERALL.
    Mot(MotArgs),
    /// Single-camera tracklets against the scene's per-camera ground truth: metrics per camera and OVERALL,
    /// with IoU and with ground-plane matching.
    Tracklets(scene::TrackletsArgs),
    /// Global trajectories across cameras: cross-camera link recall, precision and F-measure per camera
    /// pair, X-Frag, per-camera MT/PT/ML and Frag, multi-camera IDF1.
    Trajectories(scene::TrajectoriesArgs),
    /// An active-camera replay (`argus replay` output): relative size increase, acquisition delay, share
    /// of target-frames observed, tracks lost, mean entropy.
    Replay(super::eval_replay::Args),
}

#[derive(Debug, clap::Args)]
#[command(after_help = "\
Matching is py-motmetrics 1.4.0's: per frame, objects keep their previous hypothesis while it stays within \
the threshold, the rest are paired by a minimum-cost assignment. OVERALL adds up the counts of all sequences \
and takes the ratios of the sums. MOTP is py-motmetrics' mean matched distance 1 - IoU (lower is better); the \
table also shows MOTChallenge's MOTP, 100 * (1 - that). HOTA and its sub-metrics are TrackEval's (IoU similarity, \
each averaged over the thresholds 0.05, 0.10, ..., 0.95; OVERALL weights AssA, AssRe, AssPr and LocA by the true \
positives).")]
struct MotArgs {
    /// Ground-truth file of a sequence (`gt.txt`, MOTChallenge text); repeat for more sequences.
    #[arg(long, value_name = "FILE", required = true)]
    gt: Vec<PathBuf>,
    /// Tracker results of the sequence (MOTChallenge text), one per `--gt`, in the same order.
    #[arg(long, value_name = "FILE", required = true)]
    res: Vec<PathBuf>,
    /// Name of a sequence, one per `--gt` [default: the ground truth's folder for `gt.txt` or `gt/gt.txt`,
    /// else the file name without `.txt` and a trailing `_gt`].
    #[arg(long, value_name = "NAME")]
    name: Vec<String>,
    /// Largest IoU distance 1 - IoU at which a pair may be matched (0.5: IoU at least 0.5, as MOTChallenge).
    #[arg(long, value_name = "DISTANCE", default_value_t = 0.5)]
    max_iou_distance: f64,
    /// Print one JSON object on one line, keyed by sequence name and `OVERALL`, with py-motmetrics' metric names and
    /// TrackEval's HOTA names (`HOTA`, `DetA`, ..., fractions);
    /// ratios py-motmetrics leaves NaN (0/0) or infinite (MOTA with errors but no ground truth) are null.
    #[arg(long)]
    json: bool,
    /// Also write the metrics as `argus.Metrics` records to this MCAP file.
    #[arg(short, long, value_name = "FILE")]
    out: Option<PathBuf>,
    /// Also write a report folder: metrics.json, metrics.md and SVG plots.
    #[arg(long, value_name = "DIR")]
    report: Option<PathBuf>,
}

pub fn run(args: Args, ui: &Ui) -> anyhow::Result<Outcome> {
    match args.command {
        Command::Mot(args) => run_mot(args, ui),
        Command::Tracklets(args) => scene::run_tracklets(args, ui),
        Command::Trajectories(args) => scene::run_trajectories(args, ui),
        Command::Replay(args) => super::eval_replay::run(args, ui),
    }
}

/// What goes into the provenance of `metrics.mcap`.
#[derive(Serialize)]
struct MotParamsRecord<'a> {
    max_iou_distance: f64,
    sequences: &'a [String],
}

fn run_mot(args: MotArgs, ui: &Ui) -> anyhow::Result<Outcome> {
    if args.gt.len() != args.res.len() {
        bail!(
            "eval mot: {} --gt and {} --res given; give one results file per ground-truth file",
            args.gt.len(),
            args.res.len()
        );
    }
    if !args.name.is_empty() && args.name.len() != args.gt.len() {
        bail!(
            "eval mot: {} --name for {} sequences; give one name per sequence or none",
            args.name.len(),
            args.gt.len()
        );
    }
    if !(args.max_iou_distance.is_finite() && (0.0..=1.0).contains(&args.max_iou_distance)) {
        bail!(
            "eval mot: --max-iou-distance must lie in [0, 1], got {}",
            args.max_iou_distance
        );
    }
    let names: Vec<String> = if args.name.is_empty() {
        args.gt.iter().map(|p| sequence_name(p)).collect()
    } else {
        args.name.clone()
    };
    for (k, n) in names.iter().enumerate() {
        if n == OVERALL || names[..k].contains(n) {
            bail!("eval mot: two sequences are named {n:?} (or one is named OVERALL); name them with --name");
        }
    }

    let params = MotParamsRecord {
        max_iou_distance: args.max_iou_distance,
        sequences: &names,
    };
    let mut provenance = Provenance::new("eval mot", &params);
    // Sequences (and within each, its two files) are read and evaluated in parallel, then collected in the
    // order given, provenance included. Input digests matter only for metrics.mcap.
    let digests = args.out.is_some();
    let sequences: Vec<(&PathBuf, &PathBuf, &String)> = args
        .gt
        .iter()
        .zip(&args.res)
        .zip(&names)
        .map(|((g, r), n)| (g, r, n))
        .collect();
    let parallel = input_bytes(&args.gt, &args.res) >= PARALLEL_FROM_BYTES;
    let bar = ui.progress(Some(sequences.len() as u64), "eval mot", "sequences");
    let evaluate = |&(gt, res, name): &(&PathBuf, &PathBuf, &String)| {
        let (frames, part) = read_sequence(gt, res, name, digests, parallel)?;
        let (counts, hota) = join(
            parallel,
            || eval::evaluate_boxes(&frames, args.max_iou_distance),
            || eval::hota_boxes(&frames),
        );
        let counts =
            counts.with_context(|| format!("eval mot: sequence {name} ({} vs {})", gt.display(), res.display()))?;
        bar.inc(1);
        Ok((counts, hota, part))
    };
    let evaluated: Vec<anyhow::Result<(Counts, HotaCounts, Provenance)>> = if parallel {
        sequences.par_iter().map(evaluate).collect()
    } else {
        sequences.iter().map(evaluate).collect()
    };
    ui.done(bar);
    let mut rows: Vec<(String, Counts)> = Vec::with_capacity(names.len() + 1);
    let mut hota: Vec<(String, HotaCounts)> = Vec::with_capacity(names.len() + 1);
    for (result, name) in evaluated.into_iter().zip(&names) {
        let (counts, h, part) = result?;
        provenance.absorb(part);
        rows.push((name.clone(), counts));
        hota.push((name.clone(), h));
    }
    let overall = Counts::overall(&rows.iter().map(|(_, c)| *c).collect::<Vec<_>>());
    rows.push((OVERALL.to_string(), overall));
    hota.push((OVERALL.to_string(), overall_hota(&hota)));

    if !ui.quiet {
        for d in &provenance.diagnostics {
            eprintln!("eval mot: {}: {} ({}×)", d.code, d.detail, d.count);
        }
    }
    let matching = Matching::Iou {
        max_distance: args.max_iou_distance,
    };
    if let Some(out) = &args.out {
        let mut w = LogWriter::create(out)?;
        let mut channel = w.channel::<MetricsRecord>("/metrics")?;
        for ((name, counts), (_, h)) in rows.iter().zip(&hota) {
            for record in MetricsRecord::groups(name, &matching, counts) {
                w.write(&mut channel, 0, &record)?;
            }
            w.write(&mut channel, 0, &MetricsRecord::hota(name, h))?;
        }
        let path = w.finish(&provenance)?;
        ui.note(&format!("wrote {}: {} metric records", path.display(), rows.len() * 4));
    }
    if let Some(dir) = &args.report {
        let files = vec![
            (
                "metrics.json".to_string(),
                serde_json::to_string_pretty(&metrics_map(&rows, &hota))? + "\n",
            ),
            ("metrics.md".to_string(), markdown(&rows, &hota)),
            (
                "metrics.svg".to_string(),
                metric_bars(&rows, "Tracking metrics per sequence"),
            ),
        ];
        write_report(dir, &provenance.input_paths.0, "argus eval mot", files)?;
        ui.note(&format!(
            "wrote {}: index.html, metrics.json, metrics.md, metrics.svg",
            dir.display()
        ));
    }
    // The tables last: a stage that fails writing its output prints nothing.
    if args.json {
        outln!("{}", serde_json::to_string(&metrics_map(&rows, &hota))?)?;
    } else {
        out!("{}\nHOTA (TrackEval's, percent):\n{}", table(&rows), hota_table(&hota))?;
    }
    Ok(Outcome::Success)
}

/// Below this much text the sequences are read and evaluated on the calling thread: starting rayon's pool
/// (threads, their allocator arenas) costs more CPU than the work it would share (measured on the three
/// sequences of `make bench`'s HOTA line, 0.6 MB: about 1.7 ms of 16 ms CPU).
const PARALLEL_FROM_BYTES: u64 = 4 << 20;

/// The summed sizes of the files (a file that cannot be stat'ed counts 0: reading it reports the error).
fn input_bytes(gt: &[PathBuf], res: &[PathBuf]) -> u64 {
    gt.iter()
        .chain(res)
        .filter_map(|p| std::fs::metadata(p).ok())
        .map(|m| m.len())
        .sum()
}

/// `rayon::join(a, b)` when `parallel`, else `a` then `b` on this thread (which never starts the pool).
fn join<A: Send, B: Send>(parallel: bool, a: impl FnOnce() -> A + Send, b: impl FnOnce() -> B + Send) -> (A, B) {
    if parallel {
        rayon::join(a, b)
    } else {
        (a(), b())
    }
}

/// `…/TUD-Campus/gt.txt` and `…/TUD-Campus/gt/gt.txt` are `TUD-Campus`; `PETS09-S2L1_gt.txt` is
/// `PETS09-S2L1`.
fn sequence_name(gt: &Path) -> String {
    let stem = gt
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    if stem == "gt" {
        let dirs: Vec<String> = gt
            .parent()
            .into_iter()
            .flat_map(Path::ancestors)
            .filter_map(|a| a.file_name())
            .map(|n| n.to_string_lossy().into_owned())
            .take(2)
            .collect();
        if let Some(dir) = dirs.iter().find(|d| d.as_str() != "gt") {
            return dir.clone();
        }
    }
    stem.strip_suffix("_gt").map(str::to_string).unwrap_or(stem)
}

/// Reads an input, recording its digest in `provenance` when `digest` is set.
fn read_text(path: &Path, provenance: &mut Provenance, digest: bool) -> anyhow::Result<Input> {
    if digest {
        read_input(path, provenance)
    } else {
        // Not digested, but still an input that no output may replace.
        provenance.input_paths.0.push(path.to_path_buf());
        read_input_undigested(path)
    }
}

/// Reads and parses a sequence's ground truth and results (the two files in parallel when `parallel`) into frames, with a
/// provenance of their own (inputs in the order ground truth, results; diagnostics of both).
fn read_sequence(
    gt: &Path,
    res: &Path,
    name: &str,
    digest: bool,
    parallel: bool,
) -> anyhow::Result<(Vec<eval::Frame<BoxPx>>, Provenance)> {
    let params = MotParams {
        sequence: name.to_string(),
        ..MotParams::default()
    };
    let empty = || Provenance::new("eval mot", &());
    let (truth, results) = join(
        parallel,
        || -> anyhow::Result<_> {
            let mut p = empty();
            let input = read_text(gt, &mut p, digest)?;
            Ok((mot::ground_truth_boxes(&input.name, &input.text, &params, &mut p)?, p))
        },
        || -> anyhow::Result<_> {
            let mut p = empty();
            let input = read_text(res, &mut p, digest)?;
            Ok((mot::track_boxes(&input.name, &input.text, &params, &mut p)?, p))
        },
    );
    let ((truth, mut provenance), (hypotheses, res_provenance)) = (truth?, results?);
    provenance.absorb(res_provenance);
    let frames = eval::frames_from(truth, hypotheses);
    Ok((frames, provenance))
}

/// Writes `(relative path, text)` files as the folder `dir`, whole or not at all (`OutputFolder`).
/// A report folder: `files` and the `index.html` that holds them all (titled `title`).
fn write_report(dir: &Path, inputs: &[PathBuf], title: &str, files: Vec<(String, String)>) -> anyhow::Result<()> {
    write_folder(dir, inputs, &argus::report::html::with_index(title, files))
}

/// A folder of `files` (relative path, text), written whole.
fn write_folder(dir: &Path, inputs: &[PathBuf], files: &[(String, String)]) -> anyhow::Result<()> {
    OutputFolder::write_files(dir, inputs, files.iter().map(|(name, text)| (name, text)))?;
    Ok(())
}
