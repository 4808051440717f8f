//! `argus experiment active`: the sweep behind the paper's Figure 5 — acquisition delay and relative size
//! increase against the number of actors, per strategy — on any scene (the plaza, PETS 2009, WILDTRACK),
//! as a table (or JSON) and SVG plots.

use crate::cli::input::read_config;
use crate::cli::out::{out, outln};
use crate::cli::{Outcome, Ui};
use anyhow::{bail, Context};
use argus::config;
use argus::log::{LogReader, Record};
use argus::replay::experiment::{self, Row, Sweep};
use argus::replay::{ReplayParams, Strategy};
use argus::report::{LineChart, Series};
use argus::scene::{Camera, GroundTruth, ImageTruth};
use std::path::{Path, PathBuf};

#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    what: What,
}

#[derive(Debug, clap::Subcommand)]
enum What {
    /// Active cameras: for every number of actors and seed, that many of the scene's targets (a seeded
    /// draw) replayed under every strategy; the metrics averaged over seeds.
    Active(ActiveArgs),
}

#[derive(Debug, clap::Args)]
#[command(after_help = "\
Writes into --out-dir: experiment.json (the parameters, every run with its targets and metrics, and the \
means), experiment.md (the table), delay.svg (mean acquisition delay against actors), size.svg (relative \
size increase against actors) and observed.svg (share of target-frames observed against actors).")]
struct ActiveArgs {
    /// The scene (`argus ingest ...` output) with calibrated cameras and ground truth.
    scene: PathBuf,
    /// Numbers of actors: a range `1..8` (inclusive) or a list `1,2,4,8`.
    #[arg(long, default_value = "1..4")]
    actors: String,
    /// Seeds per number of actors (seeds 1..=K): the subset drawn, the detector's draws, `random`.
    #[arg(long, value_name = "K", default_value_t = 3)]
    seeds: u64,
    /// Strategies to compare, comma-separated.
    #[arg(
        long,
        value_enum,
        value_delimiter = ',',
        default_value = "mi,mi-single,mi-zoomout,wide,random"
    )]
    strategy: Vec<Strategy>,
    /// TOML file of the replay's parameters (as `argus replay --config`).
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// JSON file with the scene's occluders (as `argus replay --occluders`).
    #[arg(long, value_name = "FILE")]
    occluders: Option<PathBuf>,
    /// Replay only the first N frames of the scene [default: all].
    #[arg(long, value_name = "N")]
    max_frames: Option<u64>,
    /// Folder for the table, the JSON and the plots.
    #[arg(long, value_name = "DIR")]
    out_dir: PathBuf,
    /// Print the means as JSON (one object per line) instead of the table.
    #[arg(long)]
    json: bool,
}

pub fn run(args: Args, ui: &Ui) -> anyhow::Result<Outcome> {
    match args.what {
        What::Active(a) => active(a, ui),
    }
}

/// `1..8` (inclusive) or `1,2,4`.
fn parse_actors(text: &str) -> anyhow::Result<Vec<usize>> {
    let bad = || anyhow::anyhow!("--actors {text:?}: expected a range like 1..8 or a list like 1,2,4 of counts ≥ 1");
    let mut out: Vec<usize> = if let Some((a, b)) = text.split_once("..") {
        let (a, b): (usize, usize) = (
            a.trim().parse().map_err(|_| bad())?,
            b.trim().parse().map_err(|_| bad())?,
        );
        (a..=b).collect()
    } else {
        text.split(',')
            .map(|p| p.trim().parse::<usize>().map_err(|_| bad()))
            .collect::<Result<_, _>>()?
    };
    out.sort_unstable();
    out.dedup();
    if out.is_empty() || out[0] == 0 {
        return Err(bad());
    }
    Ok(out)
}

fn read<T: Record + Send>(reader: &LogReader, topic: &str) -> anyhow::Result<Vec<T>> {
    Ok(reader
        .read_all::<T>(topic)
        .with_context(|| format!("{}: reading {topic}", reader.path().display()))?
        .into_iter()
        .map(|s| s.record)
        .collect())
}

fn active(args: ActiveArgs, ui: &Ui) -> anyhow::Result<Outcome> {
    let actors = parse_actors(&args.actors)?;
    if args.seeds == 0 {
        bail!("--seeds must be at least 1");
    }
    let config_text = read_config(args.config.as_deref())?;
    let mut flags = argus::flags! { "max_frames" => args.max_frames };
    if let Some(path) = &args.occluders {
        let text = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
        flags["occluders"] = crate::cli::replay::occluders_from_json(path, &text)?;
    }
    let params: ReplayParams = config::resolve(config_text.as_ref().map(|(n, t)| (n.as_str(), t.as_str())), flags)?;
    params
        .validate()
        .map_err(|e| anyhow::anyhow!("experiment active: parameter {e}"))?;
    let reader = LogReader::open(&args.scene)?;
    let cameras: Vec<Camera> = read(&reader, "/scene/cameras")?;
    let truth: Vec<GroundTruth> = read(&reader, "/scene/truth")?;
    let image_truth: Vec<ImageTruth> = read(&reader, "/scene/image_truth")?;
    let sweep = Sweep {
        actors,
        seeds: args.seeds,
        strategies: args.strategy.clone(),
    };
    ui.note(&format!(
        "experiment active: {} actor counts × {} seeds × {} strategies on {}",
        sweep.actors.len(),
        sweep.seeds,
        sweep.strategies.len(),
        args.scene.display()
    ));
    let runs = experiment::sweep(&cameras, &truth, &image_truth, &params, &sweep)
        .with_context(|| format!("experiment active on {}", args.scene.display()))?;
    let rows = experiment::rows(&runs, &sweep);
    let doc = serde_json::json!({
        "scene": args.scene.file_name().map(|n| n.to_string_lossy().to_string()),
        "sweep": sweep,
        "params": params,
        "rows": rows,
        "runs": runs,
    });
    write_all(
        &args.out_dir,
        &[
            ("experiment.json", serde_json::to_string_pretty(&doc)? + "\n"),
            (
                "experiment.md",
                format!("# argus experiment active\n\n{}", markdown(&rows)),
            ),
            (
                "delay.svg",
                plot(&rows, &sweep, "Mean delay of first acquisition", "frames", |r| {
                    r.mean_acquisition_delay_frames
                }),
            ),
            (
                "size.svg",
                plot(
                    &rows,
                    &sweep,
                    "Relative size increase of observed targets",
                    "area ratio",
                    |r| r.relative_size_increase,
                ),
            ),
            (
                "observed.svg",
                plot(&rows, &sweep, "Share of target-frames observed", "share", |r| {
                    r.observed_share
                }),
            ),
        ],
    )?;
    ui.note(&format!("wrote {}", args.out_dir.display()));
    // The tables last: a stage that fails writing its output prints nothing.
    if args.json {
        for r in &rows {
            outln!("{}", serde_json::to_string(r)?)?;
        }
    } else {
        out!("{}", table(&rows))?;
    }
    Ok(Outcome::Success)
}

fn name(s: Strategy) -> String {
    serde_json::to_value(s)
        .ok()
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_default()
}

fn cell(v: Option<f64>) -> String {
    v.map_or("-".into(), |v| format!("{v:.3}"))
}

const HEADER: [&str; 7] = [
    "actors",
    "strategy",
    "delay (frames)",
    "size increase",
    "observed",
    "never acquired",
    "lost",
];

fn cells(r: &Row) -> [String; 7] {
    [
        r.actors.to_string(),
        name(r.strategy),
        cell(r.mean_acquisition_delay_frames),
        cell(r.relative_size_increase),
        cell(r.observed_share),
        format!("{:.2}", r.never_acquired),
        format!("{:.2}", r.tracks_lost),
    ]
}

fn table(rows: &[Row]) -> String {
    let mut s = format!(
        "{:>6} {:<11} {:>14} {:>13} {:>9} {:>14} {:>6}\n",
        HEADER[0], HEADER[1], HEADER[2], HEADER[3], HEADER[4], HEADER[5], HEADER[6]
    );
    for r in rows {
        let c = cells(r);
        s += &format!(
            "{:>6} {:<11} {:>14} {:>13} {:>9} {:>14} {:>6}\n",
            c[0], c[1], c[2], c[3], c[4], c[5], c[6]
        );
    }
    s
}

fn markdown(rows: &[Row]) -> String {
    let mut s = format!("| {} |\n|{}\n", HEADER.join(" | "), "---|".repeat(HEADER.len()));
    for r in rows {
        s += &format!("| {} |\n", cells(r).join(" | "));
    }
    s
}

fn plot(rows: &[Row], sweep: &Sweep, title: &str, y_label: &str, value: impl Fn(&Row) -> Option<f64>) -> String {
    let series = sweep
        .strategies
        .iter()
        .map(|&k| Series {
            name: name(k),
            points: rows
                .iter()
                .filter(|r| r.strategy == k)
                .map(|r| (r.actors as f64, value(r).unwrap_or(f64::NAN)))
                .collect(),
        })
        .collect();
    LineChart {
        title: title.into(),
        x_label: "actors".into(),
        y_label: y_label.into(),
        series,
        y_range: None,
    }
    .render()
}

/// Each file beside its target and renamed, so that no half-written file is left behind.
fn write_all(dir: &Path, files: &[(&str, String)]) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    for (file, text) in files {
        let path = dir.join(file);
        let tmp = dir.join(format!(".{file}.tmp"));
        std::fs::write(&tmp, text).with_context(|| format!("writing {}", tmp.display()))?;
        std::fs::rename(&tmp, &path).with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(())
}
