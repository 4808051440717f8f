//! `argus eval replay`: the metrics of an active-camera replay from its own records — the paper's relative
//! size increase and mean acquisition delay, the share of target-frames observed, tracks lost and mean
//! entropy — as a table or JSON, optionally into `metrics.mcap` and a report folder.

use crate::cli::input::records;
use crate::cli::out::{out, outln};
use crate::cli::{Outcome, Ui};
use anyhow::Context;
use argus::log::{LogReader, LogWriter, Provenance};
use argus::replay::{replay_metrics, ReplayCamera, ReplayFrame, ReplayMetrics, ReplayTarget, ReplayTrack};
use argus::report::{Span, Timeline, TimelineRow};
use std::path::{Path, PathBuf};

#[derive(Debug, clap::Args)]
#[command(after_help = "\
Reads /replay/frames, /replay/cameras, /replay/tracks and /replay/targets (written by `argus replay`). \
Relative size increase: per observed target, its largest observed box area in the zoomed image over the same \
box's area at zoom 1, averaged over observed targets. Acquisition delay: frames from a target's first frame \
inside some camera's maximal field of view (full frame, not occluded) to its first detection, averaged over \
the targets detected; those never detected are counted apart (never_acquired).")]
pub struct Args {
    /// The replay (`argus replay` output).
    replay: PathBuf,
    /// Print the metrics as one JSON object.
    #[arg(long)]
    json: bool,
    /// Also write the metrics as an `argus.ReplayMetrics` record (topic /metrics/replay) to this MCAP file.
    #[arg(short, long, value_name = "FILE")]
    out: Option<PathBuf>,
    /// Also write a report folder: metrics.json, metrics.md and coverage.svg (per target, the frames it
    /// was in view and observed).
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

/// Reads a replay's records; a file without `/replay/targets` (an older replay) is an error that says so.
pub fn read_replay(reader: &LogReader) -> anyhow::Result<ReplayRecords> {
    let targets: Vec<ReplayTarget> = records(reader, "/replay/targets")?;
    let frames: Vec<ReplayFrame> = records(reader, "/replay/frames")?;
    anyhow::ensure!(
        !frames.is_empty(),
        "{}: no /replay/frames messages (expected the output of `argus replay`)",
        reader.path().display()
    );
    Ok(ReplayRecords {
        frames,
        cameras: records(reader, "/replay/cameras")?,
        tracks: records(reader, "/replay/tracks")?,
        targets,
    })
}

pub fn run(args: Args, ui: &Ui) -> anyhow::Result<Outcome> {
    let bytes = std::fs::read(&args.replay).with_context(|| format!("reading {}", args.replay.display()))?;
    let mut provenance = Provenance::new("eval replay", &serde_json::json!({}));
    provenance.add_input(&args.replay, &bytes);
    let reader = LogReader::from_bytes(&args.replay, bytes)?;
    let r = read_replay(&reader)?;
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
        write_report(dir, &metrics, &r.targets)?;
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
    let strategy = m
        .strategy
        .and_then(|s| serde_json::to_value(s).ok())
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_else(|| "-".into());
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
        ("relative size increase", number(m.relative_size_increase, 3)),
        (
            "mean acquisition delay, frames",
            number(m.mean_acquisition_delay_frames, 3),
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
pub fn coverage_svg(targets: &[ReplayTarget]) -> String {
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
    .render()
}

fn write_report(dir: &Path, m: &ReplayMetrics, targets: &[ReplayTarget]) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating report folder {}", dir.display()))?;
    let markdown = format!(
        "# Replay metrics\n\n| metric | value |\n|---|---|\n{}",
        table(m)
            .lines()
            .map(|l| format!("| {} | {} |\n", l[..32].trim_end(), l[32..].trim()))
            .collect::<String>()
    );
    for (file, text) in [
        ("metrics.json", serde_json::to_string_pretty(m)? + "\n"),
        ("metrics.md", markdown),
        ("coverage.svg", coverage_svg(targets)),
    ] {
        let path = dir.join(file);
        let tmp = dir.join(format!(".{file}.tmp"));
        std::fs::write(&tmp, text).with_context(|| format!("writing {}", tmp.display()))?;
        std::fs::rename(&tmp, &path).with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(())
}
