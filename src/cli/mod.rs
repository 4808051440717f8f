//! Command-line interface: global options, one module per subcommand, and the exit-code convention.

mod associate;
mod bench;
mod camera_shards;
mod cat;
mod diff;
mod eval;
mod eval_replay;
mod experiment;
mod export;
mod flow;
mod info;
mod ingest;
mod input;
mod layout;
mod merge;
mod out;
mod progress;
mod replay;
mod score;
mod split;
mod stitch;
mod synth;
mod synth_cityflow;
mod synth_detections;
mod synth_plaza;
mod synth_rooftop;
mod synth_town;
mod tracklets;
mod validate;

use clap::{Parser, Subcommand, ValueEnum};
use indicatif::ProgressBar;
use std::io::IsTerminal;

const EXIT_CODES: &str = "\
Exit codes:
  0  success (diff: the files are equal; validate: every message is valid)
  1  the check failed (diff: the files differ; validate: some message is invalid)
  2  error: bad arguments, a missing, unreadable, truncated or corrupt input, or a failed stage";

/// argus: offline active-camera control and cross-camera tracking over MCAP recordings.
#[derive(Debug, Parser)]
#[command(name = "argus", version, about, after_help = EXIT_CODES, max_term_width = 110)]
pub struct Cli {
    #[command(flatten)]
    pub global: Global,
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Clone, clap::Args)]
pub struct Global {
    /// Print nothing but errors and the command's own output (no progress, no diagnostics summary).
    #[arg(short, long, global = true)]
    pub quiet: bool,
    /// When to draw progress on stderr: `auto` draws bars only when stderr is a terminal; `always` also
    /// writes plain lines, one every 2 s, when it is a file or a pipe; `-q` draws nothing.
    #[arg(long, global = true, value_enum, default_value_t = ProgressMode::Auto)]
    pub progress: ProgressMode,
    /// Worker threads of the parallel work (rayon's pool) [default: the RAYON_NUM_THREADS environment
    /// variable where set, else one per core]. Outputs are the same bytes whatever the number.
    #[arg(long, global = true, value_name = "N", value_parser = clap::value_parser!(u32).range(1..))]
    pub threads: Option<u32>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ProgressMode {
    Auto,
    Always,
    Never,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Show channels (topic, schema, count, first and last time), metadata and provenance of MCAP files.
    #[command(after_help = EXIT_CODES)]
    Info(info::Args),
    /// Print messages as JSON lines `{"topic", "log_time_ns", "data"}` in log-time order, ready for jq.
    #[command(after_help = EXIT_CODES)]
    Cat(cat::Args),
    /// Compare two MCAP files by meaning, topic by topic: counts, then the first differing messages.
    #[command(after_help = EXIT_CODES)]
    Diff(diff::Args),
    /// Check every message against the JSON Schema embedded for its channel.
    #[command(after_help = EXIT_CODES)]
    Validate(validate::Args),
    /// A Foxglove layout for MCAP files: their `/viz` topics, the 3D view framed on their scene, a Plot panel
    /// where there is a per-frame series.
    #[command(after_help = EXIT_CODES)]
    Layout(layout::Args),
    /// Parse and validate raw annotations (MOTChallenge, CVML, ...) into a scene MCAP file.
    #[command(after_help = EXIT_CODES)]
    Ingest(ingest::Args),
    /// Generate scenes with known ground truth.
    #[command(after_help = EXIT_CODES)]
    Synth(synth::Args),
    /// Scored tracklets and links into global trajectories: the exact min-cost flow with a free number of
    /// trajectories, each used link with its margin.
    #[command(after_help = EXIT_CODES)]
    Associate(associate::Args),
    /// Benchmarks of argus's own machinery (not timed tests: figures for docs/benchmarks.md).
    #[command(after_help = EXIT_CODES)]
    Bench(bench::Args),
    /// Metrics of tracking results against ground truth (MOTChallenge files), as py-motmetrics computes them.
    #[command(after_help = EXIT_CODES)]
    Eval(eval::Args),
    /// A scene's ground truth and its tracklets as MOTChallenge text or TrackEval's folders.
    #[command(after_help = EXIT_CODES)]
    Export(export::Args),
    /// The min-cost-flow solver on DIMACS-like text: solve a graph, export graphs (for other solvers).
    #[command(after_help = EXIT_CODES)]
    Flow(flow::Args),
    /// Experiments over many replays: `active` sweeps actors × seeds × strategies (the paper's Figure 5).
    #[command(after_help = EXIT_CODES)]
    Experiment(experiment::Args),
    /// Simulated PTZ cameras over a recorded scene, closed loop with a controller (mi, wide, random).
    #[command(after_help = EXIT_CODES)]
    Replay(replay::Args),
    /// Each camera's detections into conservative single-camera tracklets (Kalman filter, gated optimal
    /// assignment, links only where unambiguous).
    #[command(after_help = EXIT_CODES)]
    Tracklets(tracklets::Args),
    /// Learn the similarity models of a scene (transit times, confusion, size, colour) and score candidate
    /// links between tracklets as log-likelihood ratios.
    #[command(after_help = EXIT_CODES)]
    Score(score::Args),
    /// A scene into shards of cameras that stages run on apart (past one machine); see `merge`.
    #[command(after_help = EXIT_CODES)]
    Split(split::Args),
    /// Shards of one stage's output into the file the stage writes for the whole, byte for byte in its
    /// messages.
    #[command(after_help = EXIT_CODES)]
    Merge(merge::Args),
    /// Overlapping time windows of one association (`associate --windows`) into one set of trajectories.
    #[command(after_help = EXIT_CODES)]
    Stitch(stitch::Args),
}

/// How a command ended when it did not fail with an error.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// Exit 0.
    Success,
    /// Exit 1: the command ran and its check failed (diff found differences, validate found invalid messages).
    Failed,
}

pub fn run(cli: Cli) -> anyhow::Result<Outcome> {
    let ui = Ui::new(&cli.global);
    if let Some(n) = cli.global.threads {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n as usize)
            .build_global()
            .map_err(|e| anyhow::anyhow!("--threads {n}: {e}"))?;
    }
    match cli.command {
        Command::Info(args) => info::run(args, &ui),
        Command::Cat(args) => cat::run(args, &ui),
        Command::Diff(args) => diff::run(args, &ui),
        Command::Validate(args) => validate::run(args, &ui),
        Command::Layout(args) => layout::run(args, &ui),
        Command::Ingest(args) => ingest::run(args, &ui),
        Command::Synth(args) => synth::run(args, &ui),
        Command::Associate(args) => associate::run(args, &ui),
        Command::Bench(args) => bench::run(args, &ui),
        Command::Eval(args) => eval::run(args, &ui),
        Command::Export(args) => export::run(args, &ui),
        Command::Flow(args) => flow::run(args, &ui),
        Command::Experiment(args) => experiment::run(args, &ui),
        Command::Replay(args) => replay::run(args, &ui),
        Command::Tracklets(args) => tracklets::run(args, &ui),
        Command::Score(args) => score::run(args, &ui),
        Command::Split(args) => split::run(args, &ui),
        Command::Merge(args) => merge::run(args, &ui),
        Command::Stitch(args) => stitch::run(args, &ui),
    }
}

/// What the global options decide about talking to the user.
pub struct Ui {
    pub quiet: bool,
    draw: progress::Draw,
}

impl Ui {
    fn new(global: &Global) -> Self {
        use progress::Draw;
        let terminal = std::io::stderr().is_terminal();
        let draw = match (global.quiet, global.progress) {
            (true, _) | (false, ProgressMode::Never) => Draw::Hidden,
            (false, ProgressMode::Auto) if terminal => Draw::Terminal,
            (false, ProgressMode::Auto) => Draw::Hidden,
            (false, ProgressMode::Always) if terminal => Draw::Terminal,
            (false, ProgressMode::Always) => Draw::Plain,
        };
        Ui {
            quiet: global.quiet,
            draw,
        }
    }

    /// Progress of `what` in `unit`s, out of `len` when the total is known: a bar on a terminal, plain
    /// lines with `--progress always` off one, nothing otherwise.
    pub fn progress(&self, len: Option<u64>, what: &str, unit: &str) -> ProgressBar {
        progress::progress(self.draw, len, what, unit)
    }

    /// Progress through `total` named steps of `what` (`what: <step>`, in steps done), begun one by one
    /// with [`Steps::begin`] and ended with [`Steps::done`].
    pub fn steps(&self, total: usize, what: &str) -> Steps {
        Steps {
            bar: self.progress(Some(total as u64), what, "steps"),
            what: what.to_string(),
            begun: false,
        }
    }

    /// Ends a progress started with [`Ui::progress`] at its full length (when it has one): a bar is cleared,
    /// and plain lines get their last line now, before the command's own notes.
    pub fn done(&self, bar: ProgressBar) {
        if let Some(len) = bar.length() {
            bar.set_position(len);
        }
        // Finishing draws the last state whatever the draw rate; a bar on a terminal is then cleared.
        match self.draw {
            progress::Draw::Plain => bar.finish(),
            _ => bar.finish_and_clear(),
        }
    }

    /// A note on stderr, unless quiet.
    pub fn note(&self, text: &str) {
        if !self.quiet {
            eprintln!("{text}");
        }
    }
}

/// Progress through named steps ([`Ui::steps`]).
pub struct Steps {
    bar: ProgressBar,
    what: String,
    begun: bool,
}

impl Steps {
    /// Begins the step `name`: the one before it is done.
    pub fn begin(&mut self, name: &str) {
        if self.begun {
            self.bar.inc(1);
        }
        self.begun = true;
        self.bar.set_message(format!("{}: {name}", self.what));
    }

    /// Ends the last step (`what: total/total steps`).
    pub fn done(self, ui: &Ui) {
        self.bar.set_message(self.what);
        ui.done(self.bar);
    }
}

/// Formats nanoseconds as seconds with all nine decimals.
pub fn seconds(ns: u64) -> String {
    format!("{}.{:09}", ns / 1_000_000_000, ns % 1_000_000_000)
}
