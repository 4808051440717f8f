//! `argus bench replay`: time per decision of the replay's controller, warm and cold, beside its references.

use crate::cli::out::outln;
use crate::cli::Outcome;
use anyhow::Context;
use serde_json::json;
use std::path::PathBuf;
use std::time::Instant;

#[derive(Debug, clap::Args)]
pub(super) struct ReplayBenchArgs {
    /// Decisions timed per case (the largest case runs at most 3).
    #[arg(long, default_value_t = 20)]
    repeat: u32,
    /// Also write the exact case (the problem, argus's exact and greedy choices and times) as JSON for
    /// tools/stonesoup_referee.py.
    #[arg(long, value_name = "FILE")]
    export: Option<PathBuf>,
    /// Skip the large cases (32 and 100 cameras).
    #[arg(long)]
    small: bool,
    /// Don't time greedy-reference on the large cases (it takes minutes per decision at 32 cameras).
    #[arg(long)]
    no_reference: bool,
    /// The greedy search's subset tolerance, nats (`limits.subset_tolerance_nats`).
    #[arg(long, value_name = "NATS", default_value_t = argus::replay::params::SearchLimits::default().subset_tolerance_nats)]
    tolerance: f64,
    /// Only the exact case (what the Stone Soup referee needs).
    #[arg(long)]
    exact_only: bool,
    /// Print the figures as one JSON object.
    #[arg(long)]
    json: bool,
}

/// The decision's time in ms (median over `repeat` runs) and the decision.
fn time_decision(
    repeat: u32,
    mut decide: impl FnMut() -> anyhow::Result<argus::replay::search::Decision>,
) -> anyhow::Result<(f64, argus::replay::search::Decision)> {
    let mut times = Vec::new();
    let mut last = None;
    for _ in 0..repeat.max(1) {
        let start = Instant::now();
        let d = decide()?;
        times.push(start.elapsed().as_secs_f64() * 1e3);
        last = Some(d);
    }
    times.sort_by(f64::total_cmp);
    Ok((times[times.len() / 2], last.expect("at least one run")))
}

pub(super) fn bench_replay(args: ReplayBenchArgs) -> anyhow::Result<Outcome> {
    use argus::bench::{replay_problem, replay_site_problem};
    use argus::replay::search;
    // One core, as the targets are stated: the search itself is sequential.
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build()?;
    // (cameras, settings, targets, cells, cameras per group: 0 for one area).
    let mut cases = vec![(2usize, 108usize, 5usize, 2500usize, 0usize), (8, 144, 50, 10_000, 0)];
    if args.exact_only {
        cases.clear();
    } else if !args.small {
        cases.push((32, 144, 200, 40_000, 0));
        cases.push((100, 144, 600, 80_000, 8));
    }
    let chosen = |d: &search::Decision| d.cameras.iter().map(|p| p.setting).collect::<Vec<_>>();
    let mut rows = Vec::new();
    for (i, &(c, a, t, k, group)) in cases.iter().enumerate() {
        let seed = 1 + i as u64;
        let problem = if group == 0 {
            replay_problem(c, a, t, k, seed)
        } else {
            replay_site_problem(c, group, a, t, k, seed)
        };
        let large = c >= 32;
        let repeat = if large { args.repeat.min(3) } else { args.repeat };
        let tolerance = args.tolerance;
        // Cold: every decision numbers its cells into slots and allocates its buffers.
        let (cold_ms, cold) = pool.install(|| {
            time_decision(repeat, || {
                Ok(search::greedy_bounded_in(
                    &problem,
                    20,
                    tolerance,
                    &mut search::Scratch::default(),
                )?)
            })
        })?;
        // Warm, as the replay decides: the layout built once for the run, the scratch kept.
        let layout = std::sync::Arc::new(search::SlotLayout::of_problem(&problem));
        let laid = search::Problem {
            layout: Some(search::LayoutUse {
                cameras: (0..c).collect(),
                settings: layout.settings().iter().map(|&n| (0..n).collect()).collect(),
                layout,
            }),
            ..problem
        };
        let mut scratch = search::Scratch::default();
        let (ms, d) = pool.install(|| {
            time_decision(repeat, || {
                Ok(search::greedy_bounded_in(&laid, 20, tolerance, &mut scratch)?)
            })
        })?;
        if d != cold {
            anyhow::bail!("greedy ({c}, {a}, {t}, {k}) decides differently with the run's layout and kept buffers");
        }
        // The search before components and bounded subsets, warm too, in the same run.
        let reference = if large && args.no_reference {
            None
        } else {
            let mut scratch = search::Scratch::default();
            let repeat = if large { 1 } else { repeat };
            Some(pool.install(|| time_decision(repeat, || Ok(search::greedy_reference_in(&laid, 20, &mut scratch)?)))?)
        };
        let components = search::components(&laid).len();
        rows.push(json!({
            "search": "greedy", "cameras": c, "settings": a, "targets": t, "cells": k,
            "components": components,
            "ms_per_decision": ms, "cold_ms_per_decision": cold_ms, "evaluations": d.evaluations,
            "total_nats": d.total_nats, "bound_nats": d.bound_nats, "loss_bound_nats": d.loss_bound_nats,
            "subset_tolerance_nats": tolerance,
            "reference_ms_per_decision": reference.as_ref().map(|r| r.0),
            "reference_total_nats": reference.as_ref().map(|r| r.1.total_nats),
            "reference_bound_nats": reference.as_ref().map(|r| r.1.bound_nats),
            "same_choice_as_reference": reference.as_ref().map(|r| chosen(&r.1) == chosen(&d)),
            "speedup_over_reference": reference.as_ref().map(|r| r.0 / ms),
        }));
    }
    let (c, a, t, k) = (3usize, 25usize, 3usize, 100usize);
    let problem = replay_problem(c, a, t, k, 7);
    let (exact_ms, exact) = pool.install(|| time_decision(args.repeat, || Ok(search::exact(&problem, u64::MAX)?)))?;
    let (greedy_ms, greedy) = pool.install(|| time_decision(args.repeat, || Ok(search::greedy(&problem, 20)?)))?;
    // The exact search's reference, every joint setting scored: the branch and bound must choose the same.
    let (exhaustive_ms, exhaustive) =
        pool.install(|| time_decision(args.repeat, || Ok(search::exact_exhaustive(&problem, u64::MAX)?)))?;
    let same_choice = chosen(&exact) == chosen(&exhaustive) && exact.total_nats == exhaustive.total_nats;
    rows.push(json!({
        "search": "exact", "cameras": c, "settings": a, "targets": t, "cells": k,
        "ms_per_decision": exact_ms, "evaluations": exact.evaluations,
        "total_nats": exact.total_nats, "bound_nats": exact.bound_nats,
        "exhaustive_ms_per_decision": exhaustive_ms, "exhaustive_evaluations": exhaustive.evaluations,
        "same_choice_as_exhaustive": same_choice,
    }));
    if let Some(path) = &args.export {
        let matrix = |m: &nalgebra::Matrix4<f64>| {
            (0..4)
                .map(|r| (0..4).map(|c| m[(r, c)]).collect::<Vec<_>>())
                .collect::<Vec<_>>()
        };
        let doc = json!({
            "targets": problem.targets.iter().map(matrix).collect::<Vec<_>>(),
            "cells": problem.cells,
            "weight_targets": problem.weight_targets,
            "weight_exploration": problem.weight_exploration,
            "false_alarm_per_cell": problem.false_alarm_per_cell,
            "looks": problem.looks.iter().map(|settings| settings.iter().map(|l| json!({
                "targets": l.targets.iter().map(|t| json!({"target": t.target, "w": t.w, "information": matrix(&t.information)})).collect::<Vec<_>>(),
                "cells": l.cells,
            })).collect::<Vec<_>>()).collect::<Vec<_>>(),
            "argus": {
                "exact_settings": exact.cameras.iter().map(|p| p.setting).collect::<Vec<_>>(),
                "exact_total_nats": exact.total_nats,
                "exact_ms": exact_ms,
                "greedy_settings": greedy.cameras.iter().map(|p| p.setting).collect::<Vec<_>>(),
                "greedy_total_nats": greedy.total_nats,
                "greedy_ms": greedy_ms,
            },
        });
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        }
        std::fs::write(path, serde_json::to_string(&doc)? + "\n")
            .with_context(|| format!("writing {}", path.display()))?;
    }
    if args.json {
        outln!("{}", json!({ "cases": rows }))?;
    } else {
        outln!(
            "{:<7} {:>7} {:>8} {:>7} {:>6} {:>5} {:>12} {:>11} {:>12} {:>8} {:>6} {:>12} {:>10}",
            "search",
            "cameras",
            "settings",
            "targets",
            "cells",
            "comps",
            "ms/decision",
            "loss nats",
            "ref ms",
            "speedup",
            "same",
            "evaluations",
            "cold ms"
        )?;
        let number = |v: &serde_json::Value, digits: usize| {
            v.as_f64().map_or_else(|| "-".to_string(), |v| format!("{v:.digits$}"))
        };
        for r in &rows {
            outln!(
                "{:<7} {:>7} {:>8} {:>7} {:>6} {:>5} {:>12.3} {:>11} {:>12} {:>8} {:>6} {:>12} {:>10}",
                r["search"].as_str().unwrap_or(""),
                r["cameras"],
                r["settings"],
                r["targets"],
                r["cells"],
                r["components"]
                    .as_u64()
                    .map_or_else(|| "-".to_string(), |v| v.to_string()),
                r["ms_per_decision"].as_f64().unwrap_or(f64::NAN),
                r["loss_bound_nats"]
                    .as_f64()
                    .map_or_else(|| "-".to_string(), |v| format!("{v:.2e}")),
                number(&r["reference_ms_per_decision"], 3),
                number(&r["speedup_over_reference"], 1),
                r["same_choice_as_reference"]
                    .as_bool()
                    .map_or("-", |b| if b { "yes" } else { "no" }),
                r["evaluations"],
                number(&r["cold_ms_per_decision"], 3),
            )?;
        }
        outln!(
            "greedy: ms/decision as the replay decides (the run's slot layout built once outside the timed \
             decision, the buffers kept from the decision before); cold ms: layout and fresh buffers in every decision; \
             comps: components searched apart; loss nats: how far the value may lie above the exact objective \
             (bounded subsets); ref ms: greedy-reference on the same problem in this run (one decision for the \
             large cases), speedup = ref ms / ms, same: the same settings chosen"
        )?;
        outln!(
            "exact: branch and bound {} evaluations in {exact_ms:.3} ms, exhaustive search {} in {exhaustive_ms:.3} ms \
             ({}); evaluations count the gains computed, so fewer is less work",
            exact.evaluations,
            exhaustive.evaluations,
            if same_choice { "same choice and value" } else { "DIFFERENT CHOICE" }
        )?;
    }
    if !same_choice {
        anyhow::bail!(
            "exact search's branch and bound chose {:?} ({} nats), exhaustive search {:?} ({} nats)",
            chosen(&exact),
            exact.total_nats,
            chosen(&exhaustive),
            exhaustive.total_nats
        );
    }
    Ok(Outcome::Success)
}
