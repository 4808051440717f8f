//! `argus eval replay`: the metrics of an active-camera replay from its own records — the paper's relative
//! size increase and mean acquisition delay, the share of target-frames observed, tracks lost and mean
//! entropy — as a table or JSON, optionally into `metrics.mcap` and a report folder.

use crate::cli::input::{expect_kind, records_shown, Kind};
use crate::cli::out::{out, outln};
use crate::cli::{Outcome, Ui};
use anyhow::Context;
use argus::log::{LogReader, LogWriter, OutputFolder, Provenance};
use argus::replay::{replay_metrics, ReplayCamera, ReplayFrame, ReplayMetrics, ReplayTarget, ReplayTrack};
use argus::report::{Span, Timeline, TimelineRow};
use std::path::{Path, PathBuf};

#[derive(Debug, clap::Args)]
#[command(after_help = "\
Reads /replay/frames, /replay/cameras, /replay/tracks and /replay/targets (written by `argus replay`). \
Relative size increase (the paper's section 4): per recorded frame, a target's largest observed box area over \
the cameras (zoomed image) over the same box in that camera at zoom 1, averaged over the observed target-frames \
and, apart, per target then over targets; the lifetime maximum (each target's largest ratio, averaged over \
targets) under its own name. Acquisition delay: frames from a target's first frame \
inside some camera's maximal field of view (full frame, not occluded) to its first detection, averaged over \
the targets detected, in frames and in seconds; those never detected are counted apart (never_acquired).")]
pub struct Args {
    /// The replay (`argus replay` output).
    replay: PathBuf,
    /// Print the metrics as one JSON object on one line.
    #[arg(long)]
    json: bool,
    /// Also write the metrics as an `argus.ReplayMetrics` record (topic /metrics/replay) to this MCAP file.
    #[arg(short, long, value_name = "FILE")]
    out: Option<PathBuf>,
    /// Also write a report folder: metrics.json, metrics.md, coverage.svg (per target, the frames it
    /// was in view and observed), likelihood.svg and zoom.svg (per camera over frames: the likelihood of an
    /// observation under the chosen setting, and the zoom; the paper's Figure 3 (e) and (f)).
    #[arg(long, value_name = "DIR")]
    report: Option<PathBuf>,
}

/// The records of a replay file that the metrics read.
pub struct ReplayRecords {
    pub frames: Vec<ReplayFrame>,
    pub cameras: Vec<ReplayCamera>,
    pub tracks: Vec<ReplayTrack>,
    pub targets: Vec<ReplayTarget>,
}

/// Reads a replay's records, the messages decoded shown as progress; a file without `/replay/targets` (an
/// older replay) is an error that says so.
pub fn read_replay(reader: &mut LogReader, ui: &Ui) -> anyhow::Result<ReplayRecords> {
    let command = "eval replay";
    let targets: Vec<ReplayTarget> = records_shown(reader, "/replay/targets", command, ui)?;
    let frames: Vec<ReplayFrame> = records_shown(reader, "/replay/frames", command, ui)?;
    anyhow::ensure!(
        !frames.is_empty(),
        "{}: no /replay/frames messages (expected the output of `argus replay`)",
        reader.path().display()
    );
    Ok(ReplayRecords {
        frames,
        cameras: records_shown(reader, "/replay/cameras", command, ui)?,
        tracks: records_shown(reader, "/replay/tracks", command, ui)?,
        targets,
    })
}

pub fn run(args: Args, ui: &Ui) -> anyhow::Result<Outcome> {
    let bytes = std::fs::read(&args.replay).with_context(|| format!("reading {}", args.replay.display()))?;
    let mut provenance = Provenance::new("eval replay", &serde_json::json!({}));
    provenance.add_input(&args.replay, &bytes);
    let mut reader = LogReader::from_bytes(&args.replay, bytes)?;
    expect_kind(&reader, "eval replay", Kind::Replay)?;
    let r = read_replay(&mut reader, ui)?;
    let metrics = replay_metrics(&r.frames, &r.cameras, &r.tracks, &r.targets);
    if let Some(out) = &args.out {
        let mut w = LogWriter::create(out)?;
        let mut channel = w.channel::<ReplayMetrics>("/metrics/replay")?;
        let t = r.frames.last().map_or(0, |f| f.t_ns);
        w.write(&mut channel, t, &metrics)?;
        let path = w.finish(&provenance)?;
        ui.note(&format!("wrote {}", path.display()));
    }
    if let Some(dir) = &args.report {
        write_report(dir, &provenance.input_paths.0, &metrics, &r.targets, &r.cameras)?;
        ui.note(&format!("wrote the report into {}", dir.display()));
    }
    // The tables last: a stage that fails writing its output prints nothing.
    if args.json {
        outln!("{}", serde_json::to_string(&metrics)?)?;
    } else {
        out!("{}", table(&metrics))?;
    }
    Ok(Outcome::Success)
}

fn number(v: Option<f64>, digits: usize) -> String {
    v.map_or("-".to_string(), |v| format!("{v:.digits$}"))
}

/// The metrics as an aligned two-column table.
pub fn table(m: &ReplayMetrics) -> String {
    let strategy = m.strategy.map_or_else(|| "-".into(), |s| s.label().to_string());
    let lost: Vec<String> = m
        .tracks_lost_by_reason
        .iter()
        .map(|(k, v)| format!("{k} {v}"))
        .collect();
    let rows = [
        ("strategy", strategy),
        ("frames", m.frames.to_string()),
        (
            "targets (in view / acquired)",
            format!("{} ({} / {})", m.targets, m.targets_in_view, m.targets_acquired),
        ),
        (
            "size increase, per frame",
            format!(
                "{} over target-frames, {} over targets",
                number(m.size_increase_per_frame, 3),
                number(m.size_increase_per_target, 3)
            ),
        ),
        ("size increase, lifetime max", number(m.lifetime_max_size_increase, 3)),
        (
            "mean acquisition delay",
            format!(
                "{} frames, {} s",
                number(m.mean_acquisition_delay_frames, 3),
                number(m.mean_acquisition_delay_s, 3)
            ),
        ),
        ("never acquired", m.never_acquired.to_string()),
        (
            "target-frames observed",
            format!(
                "{} of {} ({})",
                m.target_frames_observed,
                m.target_frames_in_view,
                number(m.observed_share, 3)
            ),
        ),
        ("tracks started", m.tracks_started.to_string()),
        ("tracks lost", format!("{} ({})", m.tracks_lost, lost.join(", "))),
        ("mean entropy, nats", number(m.mean_entropy_nats, 3)),
        ("mean zoom", number(m.mean_zoom, 3)),
        (
            "loss bound per decision, nats",
            format!(
                "max {}, mean {}",
                m.max_loss_bound_nats
                    .map_or_else(|| "-".to_string(), |v| format!("{v:.3e}")),
                m.mean_loss_bound_nats
                    .map_or_else(|| "-".to_string(), |v| format!("{v:.3e}"))
            ),
        ),
    ];
    rows.iter().map(|(k, v)| format!("{k:<32} {v}\n")).collect()
}

/// Frames where `flag` holds, as intervals [first, last + 1) of consecutive frames.
fn intervals(frames: impl Iterator<Item = (u64, bool)>) -> Vec<(f64, f64)> {
    let mut out: Vec<(f64, f64)> = Vec::new();
    for (f, _) in frames.filter(|(_, on)| *on) {
        match out.last_mut() {
            Some(last) if last.1 == f as f64 => last.1 = f as f64 + 1.0,
            _ => out.push((f as f64, f as f64 + 1.0)),
        }
    }
    out
}

/// Per target a row of frames: grey where it was in some camera's maximal view, coloured by camera where
/// that camera observed it (argus::report's coverage timeline).
pub fn coverage(targets: &[ReplayTarget]) -> Timeline {
    let mut ids: Vec<u64> = targets.iter().map(|t| t.target_id).collect();
    ids.sort_unstable();
    ids.dedup();
    let mut cameras: Vec<&str> = targets
        .iter()
        .flat_map(|t| t.observed_by.iter().map(String::as_str))
        .collect();
    cameras.sort_unstable();
    cameras.dedup();
    let rows = ids
        .iter()
        .map(|&id| {
            let mine: Vec<&ReplayTarget> = targets.iter().filter(|t| t.target_id == id).collect();
            let spans = cameras
                .iter()
                .flat_map(|&c| {
                    intervals(mine.iter().map(|t| (t.frame, t.observed_by.iter().any(|o| o == c))))
                        .into_iter()
                        .map(move |(start, end)| Span {
                            start,
                            end,
                            key: c.to_string(),
                        })
                })
                .collect();
            TimelineRow {
                label: format!("target {id}"),
                present: intervals(mine.iter().map(|t| (t.frame, !t.visible_in.is_empty()))),
                spans,
            }
        })
        .collect();
    Timeline {
        title: "Targets in some camera's maximal view (grey) and observed, by camera".into(),
        x_label: "frame".into(),
        rows,
    }
}

fn write_report(
    dir: &Path,
    inputs: &[PathBuf],
    m: &ReplayMetrics,
    targets: &[ReplayTarget],
    cameras: &[ReplayCamera],
) -> anyhow::Result<()> {
    let markdown = format!(
        "# Replay metrics\n\n| metric | value |\n|---|---|\n{}",
        table(m)
            .lines()
            .map(|l| format!("| {} | {} |\n", l[..32].trim_end(), l[32..].trim()))
            .collect::<String>()
    );
    let mut files = vec![
        ("metrics.json".to_string(), serde_json::to_string_pretty(m)? + "\n"),
        ("metrics.md".to_string(), markdown),
    ];
    files.extend(coverage(targets).page_files("coverage"));
    files.extend(
        argus::report::active::camera_timelines(cameras)
            .into_iter()
            .map(|(n, t)| (n.to_string(), t)),
    );
    OutputFolder::write_files(dir, inputs, argus::report::html::with_index("argus eval replay", files))?;
    Ok(())
}
