//! `argus eval replay`: the metrics of an active-camera replay from its own records — the paper's relative
//! size increase and mean acquisition delay, the share of target-frames observed, tracks lost and mean
//! entropy — as a table or JSON, optionally into `metrics.mcap` and a report folder.

use crate::cli::{Outcome, Ui};
use anyhow::Context;
use argus::log::{LogReader, LogWriter, Provenance, Record};
use argus::replay::{replay_metrics, ReplayCamera, ReplayFrame, ReplayMetrics, ReplayTarget, ReplayTrack};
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
    fn read<T: Record + Send>(reader: &LogReader, topic: &str) -> anyhow::Result<Vec<T>> {
        Ok(reader
            .read_all::<T>(topic)
            .with_context(|| format!("{}: reading {topic}", reader.path().display()))?
            .into_iter()
            .map(|s| s.record)
            .collect())
    }
    let targets: Vec<ReplayTarget> = read(reader, "/replay/targets")?;
    let frames: Vec<ReplayFrame> = read(reader, "/replay/frames")?;
    anyhow::ensure!(
        !frames.is_empty(),
        "{}: no /replay/frames messages (expected the output of `argus replay`)",
        reader.path().display()
    );
    Ok(ReplayRecords {
        frames,
        cameras: read(reader, "/replay/cameras")?,
        tracks: read(reader, "/replay/tracks")?,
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
    if args.json {
        println!("{}", serde_json::to_string(&metrics)?);
    } else {
        print!("{}", table(&metrics));
    }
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

/// Per target, one row of frames: grey where it was in some camera's maximal view, blue where observed.
pub fn coverage_svg(targets: &[ReplayTarget]) -> String {
    let frames = targets.iter().map(|t| t.frame + 1).max().unwrap_or(0);
    let ids: Vec<u64> = {
        let mut ids: Vec<u64> = targets.iter().map(|t| t.target_id).collect();
        ids.sort_unstable();
        ids.dedup();
        ids
    };
    let (left, top, cell_w, row_h) = (80.0, 20.0, (600.0 / frames.max(1) as f64), 14.0);
    let height = top + row_h * ids.len() as f64 + 30.0;
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{:.0}\" height=\"{height:.0}\" \
         font-family=\"sans-serif\" font-size=\"10\">\n",
        left + 620.0
    );
    for (row, id) in ids.iter().enumerate() {
        let y = top + row_h * row as f64;
        s += &format!("<text x=\"4\" y=\"{:.1}\">target {id}</text>\n", y + 10.0);
        for t in targets.iter().filter(|t| t.target_id == *id) {
            let colour = if !t.observed_by.is_empty() {
                "#3b7dd8"
            } else if !t.visible_in.is_empty() {
                "#bbbbbb"
            } else {
                continue;
            };
            s += &format!(
                "<rect x=\"{:.2}\" y=\"{y:.1}\" width=\"{cell_w:.2}\" height=\"{:.1}\" fill=\"{colour}\"/>\n",
                left + cell_w * t.frame as f64,
                row_h - 2.0
            );
        }
    }
    s += &format!(
        "<text x=\"{left}\" y=\"{:.1}\">frames 0 to {} (grey: in a maximal view; blue: observed)</text>\n</svg>\n",
        height - 8.0,
        frames.saturating_sub(1)
    );
    s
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
