//! `argus experiment active`: the sweep behind the paper's Figure 5 — acquisition delay and relative size
//! increase against the number of actors, per strategy — on any scene (the plaza, PETS 2009, WILDTRACK),
//! as a table (or JSON) and SVG plots.

use crate::cli::input::{expect_kind, read_config, Kind};
use crate::cli::out::{out, outln};
use crate::cli::{Outcome, Ui};
use anyhow::{bail, Context};
use argus::log::{LogReader, OutputFolder, Record};
use argus::replay::experiment::{self, Sweep};
use argus::replay::{Protocol, Strategy};
use argus::report::active::{experiment_markdown, experiment_plots, experiment_table};
use argus::scene::{Camera, GroundTruth, ImageTruth};
use rayon::prelude::*;
use std::path::PathBuf;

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
Writes into --out-dir: experiment.json (the parameters, every run with its targets and metrics, the means \
with 95 % intervals over seeds, and the paired differences all-shared − one-per-camera on the same seeds), \
experiment.md (the tables), delay.svg (Figure 5 (a): mean acquisition delay against actors), size.svg \
(Figure 5 (b): relative size increase per frame against actors), observed.svg (share of target-frames \
observed) and paired.svg (the paired differences), every point with its interval.")]
struct ActiveArgs {
    /// The scene (`argus ingest ...` output) with calibrated cameras and ground truth.
    scene: PathBuf,
    /// Numbers of actors: a range `1..8` (inclusive) or a list `1,2,4,8`.
    #[arg(long, default_value = "1..4")]
    actors: String,
    /// Seeds per number of actors (seeds 1..=K): the subset drawn, the detector's draws, `random`.
    #[arg(long, value_name = "K", default_value_t = 3)]
    seeds: u64,
    /// Strategies to compare, comma-separated (names as `argus replay --strategy`).
    #[arg(
        long,
        value_enum,
        value_delimiter = ',',
        default_value = "all-shared,all-per-camera,one-shared,one-per-camera,zoom-out,wide,random"
    )]
    strategy: Vec<Strategy>,
    /// A named protocol under --config (as `argus replay --protocol`): `paper` [default: none].
    #[arg(long, value_enum)]
    protocol: Option<Protocol>,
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
    let mut flags = argus::flags! { "max_frames" => args.max_frames }?;
    if let Some(path) = &args.occluders {
        let text = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
        flags["occluders"] = crate::cli::replay::occluders_from_json(path, &text)?;
    }
    let params =
        crate::cli::replay::resolve_params(args.protocol, config_text.as_ref(), flags).context("experiment active")?;
    let reader = LogReader::open(&args.scene)?;
    expect_kind(&reader, "experiment active", Kind::Scene)?;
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
    // The wall time goes to stderr only (a figure for the user, never into an output file).
    let started = std::time::Instant::now();
    let jobs =
        experiment::jobs(&truth, &sweep).with_context(|| format!("experiment active on {}", args.scene.display()))?;
    let bar = ui.progress(Some(jobs.len() as u64), "experiment active", "replays");
    let runs: Result<Vec<_>, _> = jobs
        .par_iter()
        .map(|job| {
            let run = experiment::run(job, &cameras, &truth, &image_truth, &params);
            bar.inc(1);
            run
        })
        .collect();
    ui.done(bar);
    let runs = runs.with_context(|| format!("experiment active on {}", args.scene.display()))?;
    let elapsed_s = started.elapsed().as_secs_f64();
    ui.note(&format!(
        "experiment active: {} replays in {elapsed_s:.1} s ({:.3} s each on {} threads)",
        runs.len(),
        elapsed_s / runs.len().max(1) as f64,
        rayon::current_num_threads()
    ));
    let rows = experiment::rows(&runs, &sweep);
    let paired = experiment::paired(&runs, &sweep, Strategy::Mi, Strategy::MiSingle);
    let doc = serde_json::json!({
        "scene": args.scene.file_name().map(|n| n.to_string_lossy().to_string()),
        "protocol": args.protocol.map(|p| p.toml().0),
        "sweep": sweep,
        "params": params,
        "rows": rows,
        "paired": paired,
        "runs": runs,
    });
    let inputs: Vec<PathBuf> = [Some(&args.scene), args.config.as_ref(), args.occluders.as_ref()]
        .into_iter()
        .flatten()
        .cloned()
        .collect();
    let mut files = vec![
        ("experiment.json", serde_json::to_string_pretty(&doc)? + "\n"),
        (
            "experiment.md",
            format!("# argus experiment active\n\n{}", experiment_markdown(&rows, &paired)),
        ),
    ];
    files.extend(experiment_plots(&rows, &paired, &sweep));
    let files = argus::report::html::with_index("argus experiment active", files);
    OutputFolder::write_files(&args.out_dir, &inputs, files)?;
    ui.note(&format!("wrote {}", args.out_dir.display()));
    // The tables last: a stage that fails writing its output prints nothing.
    if args.json {
        for r in &rows {
            outln!("{}", serde_json::to_string(r)?)?;
        }
    } else {
        out!("{}", experiment_table(&rows, &paired))?;
    }
    Ok(Outcome::Success)
}
