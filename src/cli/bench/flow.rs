//! `argus bench flow`: the min-cost-flow solver's time on a file in the format `argus flow solve` reads,
//! the solve alone (not reading or parsing), for the OR-tools referee and docs/benchmarks.md.

use crate::cli::input::read_input_undigested;
use crate::cli::out::outln;
use crate::cli::Outcome;
use argus::flow::{self, dimacs};
use serde_json::json;
use std::path::PathBuf;
use std::time::Instant;

#[derive(Debug, clap::Args)]
pub(super) struct FlowArgs {
    /// The graph, DIMACS-like min-cost-flow text (what `argus flow export` writes).
    file: PathBuf,
    /// Timed solves: solve_s is the median, solve_s_min the fastest. With more than one, one untimed solve
    /// comes first, so that every timed one runs in a warm process (memory already mapped), as the OR-tools
    /// referee warms up its side.
    #[arg(long, value_name = "RUNS", default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..))]
    repeat: u32,
    /// Print one JSON object on one line: `{"cost", "paths" (how many), "stats", "solve_s", "solve_s_min",
    /// "runs"}`.
    #[arg(long)]
    json: bool,
}

pub(super) fn bench_flow(args: FlowArgs) -> anyhow::Result<Outcome> {
    let input = read_input_undigested(&args.file)?;
    let graph = dimacs::parse(&input.name, &input.text)?;
    drop(input);
    if args.repeat > 1 {
        std::hint::black_box(flow::solve(&graph));
    }
    let mut times = Vec::with_capacity(args.repeat as usize);
    let mut solution = None;
    for _ in 0..args.repeat {
        let start = Instant::now();
        let solved = flow::solve(&graph);
        times.push(start.elapsed().as_secs_f64());
        solution = Some(solved);
    }
    let solution = solution.expect("at least one run");
    times.sort_by(f64::total_cmp);
    let (solve_s, solve_s_min) = (times[times.len() / 2], times[0]);
    if args.json {
        let value = json!({
            "cost": solution.cost,
            "paths": solution.paths.len(),
            "stats": solution.stats,
            "solve_s": solve_s,
            "solve_s_min": solve_s_min,
            "runs": args.repeat,
        });
        outln!("{value}")?;
    } else {
        outln!(
            "cost {} over {} paths, solved in {solve_s:.6} s (median of {}; fastest {solve_s_min:.6} s)",
            solution.cost,
            solution.paths.len(),
            args.repeat
        )?;
    }
    Ok(Outcome::Success)
}
