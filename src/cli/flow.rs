//! `argus flow`: the min-cost-flow solver on its own, on graphs in the DIMACS-like text other solvers read.
//! `solve` prints the optimum of a file; `export` writes graphs in that format: the association network of a
//! `scores.mcap` (exactly what `argus associate` solves), or seeded random networks in tracklet form (for the
//! OR-tools referee and the benchmark).

use crate::cli::associate::read_scores;
use crate::cli::input::read_input_undigested;
use crate::cli::{Outcome, Ui};
use anyhow::Context;
use argus::associate;
use argus::flow::{self, dimacs, random::RandomParams};
use argus::log::OutputFile;
use serde_json::json;
use std::io::Write;
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, clap::Subcommand)]
enum Command {
    /// Solve a unit-capacity min-cost-flow DAG with a free flow amount and print the optimum.
    #[command(after_help = "\
The file: `p min NODES ARCS`, then `a TAIL HEAD COST` lines (1-based ids, capacity 1; `a TAIL HEAD 0 1 COST` \
too), `c` comments and optional `n ID 0` lines; node 1 is the source, node NODES the sink. The number of paths \
is part of the optimum: as many source-to-sink paths as lower the total cost. solve_s is the wall time of the \
solve alone (not reading or parsing the file).")]
    Solve(SolveArgs),
    /// Write a network in the format `argus flow solve` reads: the association network of a scores file, or a
    /// seeded random one.
    #[command(after_help = "\
From SCORES: node 1 is the source, tracklet i (the i-th /score/tracklets record, from 0) the nodes 2i + 2 \
(start) and 2i + 3 (end), the last node the sink; arcs per tracklet (entry, own, exit), then one per \
/score/links record in file order. Costs are written in the shortest form that reads back to the same \
number.")]
    Export(ExportArgs),
}

#[derive(Debug, clap::Args)]
struct SolveArgs {
    /// The graph, DIMACS-like min-cost-flow text (the format of the muSSP sample).
    file: PathBuf,
    /// Print one JSON object on one line: `{"cost", "paths" (how many), "stats"}`.
    #[arg(long)]
    json: bool,
    /// Also print the paths as node sequences, with the file's 1-based node ids (`"path_nodes"` in JSON).
    #[arg(long)]
    paths: bool,
}

#[derive(Debug, clap::Args)]
#[command(group(clap::ArgGroup::new("network").required(true).args(["scores", "random"])))]
struct ExportArgs {
    /// Scores file (what `argus score` writes): its association network, as `argus associate` builds it.
    scores: Option<PathBuf>,
    /// Instead of a scores file, a seeded random network in tracklet form with this many tracklets: per
    /// tracklet the arcs source → start (entry cost in [0.5, 4)), start → end (own cost in [−6, 1)), end → sink
    /// (exit cost in [0.5, 4)), then links to later tracklets (cost in [0, 6)); costs are multiples of 1e-6.
    #[arg(long, value_name = "TRACKLETS")]
    random: Option<usize>,
    /// Links out of each tracklet (with --random), to distinct tracklets among the next --window.
    #[arg(long, value_name = "COUNT", default_value_t = 4)]
    links_per_tracklet: usize,
    /// How many of the following tracklets a link may reach (with --random).
    #[arg(long, value_name = "TRACKLETS", default_value_t = 20)]
    window: usize,
    /// Seed of the random network: the same seed and sizes give the same file.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// The file to write (replaced only once it is complete).
    #[arg(short, long, value_name = "FILE")]
    out: PathBuf,
}

pub fn run(args: Args, ui: &Ui) -> anyhow::Result<Outcome> {
    match args.command {
        Command::Solve(args) => solve(args),
        Command::Export(args) => export(args, ui),
    }
}

fn solve(args: SolveArgs) -> anyhow::Result<Outcome> {
    let input = read_input_undigested(&args.file)?;
    let graph = dimacs::parse(&input.name, &input.text)?;
    drop(input);
    let solution = flow::solve(&graph);
    // The file's ids are 1-based; parse shifted them by one.
    let path_nodes: Vec<Vec<u32>> = if args.paths {
        solution
            .paths
            .iter()
            .map(|p| p.iter().map(|v| v + 1).collect())
            .collect()
    } else {
        Vec::new()
    };
    let mut out = crate::cli::out::stdout();
    if args.json {
        let mut value = json!({
            "cost": solution.cost,
            "paths": solution.paths.len(),
            "stats": solution.stats,
        });
        if args.paths {
            value["path_nodes"] = json!(path_nodes);
        }
        writeln!(out, "{value}")?;
    } else {
        let s = &solution.stats;
        writeln!(
            out,
            "cost {} over {} paths\n{} nodes, {} arcs: {} arcs clipped, {} nodes on no path; \
             {} Dijkstra runs settled {} nodes, {} nodes reset",
            solution.cost,
            solution.paths.len(),
            graph.node_count(),
            graph.arcs().len(),
            s.clipped_arcs,
            s.pruned_nodes,
            s.dijkstra_runs,
            s.settled_nodes,
            s.reset_nodes,
        )?;
        for path in &path_nodes {
            let text: Vec<String> = path.iter().map(u32::to_string).collect();
            writeln!(out, "{}", text.join(" "))?;
        }
    }
    Ok(Outcome::Success)
}

fn export(args: ExportArgs, ui: &Ui) -> anyhow::Result<Outcome> {
    let (graph, what) = match (&args.scores, args.random) {
        (Some(path), _) => {
            let scores = read_scores(path, "flow export")?;
            let network = associate::network(&scores.tracklets, &scores.links)
                .with_context(|| format!("flow export: {}", path.display()))?;
            let what = format!("{} tracklets, {} links", scores.tracklets.len(), scores.links.len());
            (network.into_graph(), what)
        }
        (None, Some(tracklets)) => {
            let graph = flow::random::tracklet_graph(RandomParams {
                tracklets,
                links_per_tracklet: args.links_per_tracklet,
                window: args.window,
                seed: args.seed,
            })
            .into_graph();
            (graph, format!("{tracklets} random tracklets, seed {}", args.seed))
        }
        (None, None) => unreachable!("clap requires SCORES or --random"),
    };
    let text = dimacs::to_dimacs(&graph);
    let inputs: Vec<PathBuf> = args.scores.iter().cloned().collect();
    OutputFile::write(&args.out, &inputs, text.as_bytes())?;
    ui.note(&format!(
        "wrote {}: {} nodes, {} arcs ({what})",
        args.out.display(),
        graph.node_count(),
        graph.arcs().len(),
    ));
    Ok(Outcome::Success)
}
