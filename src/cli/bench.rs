//! `argus bench`: measurements of argus's own machinery, for docs/benchmarks.md.
//!
//! Benchmarks read the wall clock, which is why they are commands and not tests; their outputs are figures,
//! never pipeline files.

use crate::cli::out::outln;
use crate::cli::{Outcome, Ui};
use anyhow::Context;
use argus::bench::{record, BenchRecord};
use argus::log::{LogReader, LogWriter, Provenance};
use serde_json::json;
use std::path::PathBuf;
use std::time::Instant;

#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    what: What,
}

#[derive(Debug, clap::Subcommand)]
enum What {
    /// Write N small records (about 200 bytes of JSON each) to an MCAP file, then read and decode them.
    Log(LogArgs),
    /// Time `argus associate`'s stages on a scores file: reading, the network and its exact solve with the
    /// links' margins, writing; per run and per frame of the recording.
    Associate(AssociateArgs),
    /// Time `argus tracklets`'s phases on a scene, and the floor the stage contract itself sets (read,
    /// digest, decompress and decode the detections; encode and compress the output), on rayon's pool
    /// (RAYON_NUM_THREADS sets its size).
    Tracklets(TrackletsBenchArgs),
    /// Time per decision of the replay's controller: greedy on (cameras, settings, targets, cells) =
    /// (2, 108, 5, 2500), (8, 144, 50, 10000), (32, 144, 200, 40000) (one component: every camera sees
    /// the whole area) and a 100-camera site (groups of 8 over their own areas, 600 targets, 80000
    /// cells), each beside `greedy-reference` (the search before components and bounded subsets) in the
    /// same run, with the decision's loss bound; exact on (3, 25, 3, 100) beside exhaustive search (the
    /// branch and bound's reference: same choice, fewer evaluations); one core.
    /// As the replay decides: the slot layout (the settings' cells numbered, fixed for a run) built once
    /// outside the timed decision and the decision's buffers kept from the one before (warm); the cold
    /// time (layout numbered and fresh buffers in every decision) is printed beside it, and both must
    /// decide the same bit for bit.
    Replay(ReplayBenchArgs),
    /// What the stage contract costs per detection on one core (parse the CSV, encode the JSON messages, zstd
    /// them), each step alone over a NOCrossCamera-style folder in memory: the floor under `argus ingest nocross`.
    Ingest(crate::cli::bench_ingest::IngestArgs),
}

#[derive(Debug, clap::Args)]
#[command(group(clap::ArgGroup::new("input").required(true).args(["scores", "random"])))]
struct AssociateArgs {
    /// Scores file (what `argus score` writes).
    scores: Option<PathBuf>,
    /// Instead of a file, scores made from a seeded random network in tracklet form with this many tracklets
    /// (`argus flow export --random`'s costs and links, starts spread evenly over --random-span-min): the file is
    /// written to --scores-out first and then read like any other.
    #[arg(long, value_name = "TRACKLETS")]
    random: Option<usize>,
    /// Links out of each tracklet (with --random).
    #[arg(long, value_name = "COUNT", default_value_t = 10)]
    links_per_tracklet: usize,
    /// The recording's length with --random, minutes.
    #[arg(long, value_name = "MIN", default_value_t = 60.0)]
    random_span_min: f64,
    /// Where --random writes its scores file.
    #[arg(long, default_value = "target/bench-associate-scores.mcap")]
    scores_out: PathBuf,
    /// Frame rate of the recording, frames per second: ms per frame = time / (span of the tracklets × fps)
    /// [default: 6, the town scene's].
    #[arg(long, value_name = "HZ", default_value_t = 6.0)]
    fps: f64,
    /// Runs; the figures are medians.
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u32).range(1..))]
    runs: u32,
    /// Where to write the trajectories of each run (overwritten).
    #[arg(long, short, default_value = "target/bench-associate.mcap")]
    out: PathBuf,
    /// Print the figures as one JSON object.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, clap::Args)]
struct ReplayBenchArgs {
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

#[derive(Debug, clap::Args)]
struct TrackletsBenchArgs {
    /// Scene file (what `argus ingest` writes), e.g. make bench-tracklets's target/bench-tracklets/town.mcap.
    scene: PathBuf,
    /// Where to write the tracklets (overwritten).
    #[arg(long, short, default_value = "target/bench-tracklets/bench.mcap")]
    out: PathBuf,
    /// Also time decoding into owned `argus.Detection` records (the generic reader's way), for comparison.
    #[arg(long)]
    owned: bool,
}

#[derive(Debug, clap::Args)]
struct LogArgs {
    /// How many records.
    #[arg(long, default_value_t = 1_000_000)]
    records: u64,
    /// Where to write the file (kept afterwards, so that other readers can be timed on it).
    #[arg(long, short, default_value = "target/bench-log.mcap")]
    out: PathBuf,
    /// Print the figures as one JSON object.
    #[arg(long)]
    json: bool,
}

pub fn run(args: Args, ui: &Ui) -> anyhow::Result<Outcome> {
    match args.what {
        What::Log(a) => bench_log(a, ui),
        What::Associate(a) => bench_associate(a),
        What::Replay(a) => bench_replay(a),
        What::Ingest(a) => crate::cli::bench_ingest::bench_ingest(a),
        What::Tracklets(a) => bench_tracklets(a),
    }
}

/// CPU seconds of this process so far, all threads, user + system (`getrusage(RUSAGE_SELF)`).
pub(crate) fn cpu_s() -> Option<f64> {
    // SAFETY: `usage` is a valid rusage for getrusage to fill; RUSAGE_SELF is a constant the C library knows.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    let rc = unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut usage) };
    let seconds = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    (rc == 0).then(|| seconds(usage.ru_utime) + seconds(usage.ru_stime))
}

/// CPU seconds of this process's finished children so far, user + system (`getrusage(RUSAGE_CHILDREN)`):
/// what a command the benchmark ran and waited for cost, all its threads.
pub(crate) fn children_cpu_s() -> Option<f64> {
    // SAFETY: as in `cpu_s`, with the constant RUSAGE_CHILDREN.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    let rc = unsafe { libc::getrusage(libc::RUSAGE_CHILDREN, &mut usage) };
    let seconds = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    (rc == 0).then(|| seconds(usage.ru_utime) + seconds(usage.ru_stime))
}

/// CPU seconds of the calling thread so far (`CLOCK_THREAD_CPUTIME_ID`): what a one-thread step costs, which
/// the machine's load does not stretch as it stretches the wall clock.
pub(crate) fn thread_cpu_s() -> Option<f64> {
    let mut t = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: `t` is a valid timespec for clock_gettime to fill; the clock id is a constant the C library knows.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut t) };
    (rc == 0).then_some(t.tv_sec as f64 + t.tv_nsec as f64 * 1e-9)
}

/// Runs `f`, returning its value with wall and CPU seconds.
fn timed<T>(f: impl FnOnce() -> anyhow::Result<T>) -> anyhow::Result<(T, f64, Option<f64>)> {
    let (start, cpu) = (Instant::now(), cpu_s());
    let value = f()?;
    let cpu = cpu.zip(cpu_s()).map(|(a, b)| b - a);
    Ok((value, start.elapsed().as_secs_f64(), cpu))
}

fn bench_tracklets(args: TrackletsBenchArgs) -> anyhow::Result<Outcome> {
    use crate::cli::input::records;
    use crate::cli::tracklets::{compact_detections, write_output};
    use argus::scene::traffic::ImageArea;
    use argus::scene::{Camera, Detection};
    use argus::tracklets::{track_compact, TrackletParams};
    use rayon::prelude::*;

    let threads = rayon::current_num_threads();
    let mut rows: Vec<(&str, f64, Option<f64>)> = Vec::new();
    let (bytes, wall, cpu) =
        timed(|| std::fs::read(&args.scene).with_context(|| format!("reading {}", args.scene.display())))?;
    rows.push(("read the file", wall, cpu));
    let (_, wall, cpu) = timed(|| Ok(argus::log::provenance::sha256_hex(&bytes)))?;
    rows.push(("SHA-256 of the file", wall, cpu));
    let (reader, wall, cpu) = timed(|| Ok(LogReader::from_bytes(&args.scene, bytes)?))?;
    rows.push(("open (summary)", wall, cpu));
    let cameras: Vec<Camera> = records(&reader, "/scene/cameras")?;
    let areas: Vec<ImageArea> = records(&reader, "/scene/areas")?;
    let (n, wall, cpu) = timed(|| {
        Ok(reader
            .read_all_as::<Detection, ()>("/scene/detections", |_| Ok(()))?
            .len())
    })?;
    rows.push(("decompress detections' chunks", wall, cpu));
    let (detections, wall, cpu) = timed(|| compact_detections(&reader, &cameras))?;
    rows.push(("decompress + decode (compact)", wall, cpu));
    if args.owned {
        let (owned, wall, cpu) = timed(|| Ok(reader.read_all::<Detection>("/scene/detections")?))?;
        rows.push(("decompress + decode (owned)", wall, cpu));
        // The compact decoder must give what the owned one gives, message for message.
        let index = argus::tracklets::camera_index(&cameras);
        let differ = owned
            .iter()
            .zip(&detections)
            .position(|(o, c)| argus::tracklets::CompactDetection::of(&o.record, &index) != c.record);
        if owned.len() != detections.len() || differ.is_some() {
            anyhow::bail!("the compact decoder disagrees with the owned one (at message {differ:?})");
        }
    }
    drop(reader);
    let params = TrackletParams::default();
    let (out, wall, cpu) = timed(|| {
        track_compact(&cameras, &areas, detections.iter().map(|s| &s.record), &params)
            .map_err(|e| anyhow::anyhow!("tracklets: {e}"))
    })?;
    rows.push(("track", wall, cpu));
    drop(detections);
    let (encoded, wall, cpu) = timed(|| {
        let mut messages: Vec<Vec<u8>> = out
            .tracklets
            .par_iter()
            .map(|t| serde_json::to_vec(t).expect("JSON"))
            .collect();
        messages.par_extend(out.viz.par_iter().map(|(_, u)| serde_json::to_vec(u).expect("JSON")));
        Ok(messages)
    })?;
    rows.push(("encode the output (JSON)", wall, cpu));
    let json_bytes: usize = encoded.iter().map(Vec::len).sum();
    // The writer's chunks: messages gathered to 512 KiB, each compressed at zstd level 3 on one thread.
    let (compressed, wall, cpu) = timed(|| {
        let mut compressor = zstd::bulk::Compressor::new(argus::log::writer::ZSTD_LEVEL as i32)?;
        let (mut chunk, mut total) = (Vec::new(), 0usize);
        for m in &encoded {
            chunk.extend_from_slice(m);
            if chunk.len() as u64 >= argus::log::writer::CHUNK_SIZE_BYTES {
                total += compressor.compress(&chunk)?.len();
                chunk.clear();
            }
        }
        total += compressor.compress(&chunk)?.len();
        Ok(total)
    })?;
    rows.push(("zstd of the output (one thread)", wall, cpu));
    drop(encoded);
    let provenance = Provenance::new("tracklets", &params);
    let (_, wall, cpu) = timed(|| write_output(&args.out, &out, &provenance))?;
    rows.push(("write (encode + zstd + MCAP)", wall, cpu));

    outln!(
        "argus tracklets phases on {} ({n} detections, {threads} threads; output {:.0} MB of JSON, {:.0} MB compressed):",
        args.scene.display(),
        json_bytes as f64 / 1e6,
        compressed as f64 / 1e6
    )?;
    outln!(
        "  {:<34} {:>8} {:>8} {:>14}",
        "phase",
        "wall s",
        "CPU s",
        "detections/s"
    )?;
    for (name, wall, cpu) in &rows {
        let cpu = cpu.map_or("-".to_string(), |c| format!("{c:.2}"));
        outln!("  {name:<34} {wall:>8.2} {cpu:>8} {:>14.0}", n as f64 / wall)?;
    }
    // What any tracker pays under the stage contract: the phases above but tracking and the writer's own.
    let floor_phases = [
        "read the file",
        "SHA-256 of the file",
        "open (summary)",
        "decompress + decode (compact)",
        "encode the output (JSON)",
        "zstd of the output (one thread)",
    ];
    let floor: Vec<_> = rows.iter().filter(|r| floor_phases.contains(&r.0)).collect();
    let wall: f64 = floor.iter().map(|r| r.1).sum();
    outln!(
        "  contract floor (read, digest, decompress + decode, encode, compress; no tracking), one after another: \
         {wall:.2} s, {:.0} detections/s",
        n as f64 / wall
    )?;
    if let Some(cpu) = floor.iter().map(|r| r.2).sum::<Option<f64>>() {
        outln!(
            "  the same as CPU: {cpu:.2} s; spread perfectly over {threads} threads: {:.2} s, {:.0} detections/s",
            cpu / threads as f64,
            n as f64 * threads as f64 / cpu
        )?;
    }
    Ok(Outcome::Success)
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

fn bench_replay(args: ReplayBenchArgs) -> anyhow::Result<Outcome> {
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

fn bench_log(args: LogArgs, ui: &Ui) -> anyhow::Result<Outcome> {
    if let Some(dir) = args.out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let records: Vec<BenchRecord> = (0..args.records).map(record).collect();
    let json_bytes: u64 = records
        .iter()
        .map(|r| serde_json::to_vec(r).map_or(0, |v| v.len() as u64))
        .sum();

    let bar = ui.progress(Some(args.records), "bench log: writing", "records");
    let start = Instant::now();
    let mut writer = LogWriter::create(&args.out)?;
    let mut channel = writer.channel::<BenchRecord>("/bench/records")?;
    for (i, r) in records.iter().enumerate() {
        writer.write(&mut channel, r.t_ns, r)?;
        if i % 65536 == 0 {
            bar.set_position(i as u64);
        }
    }
    writer.finish(&Provenance::new("bench log", &json!({"records": args.records})))?;
    let write_s = start.elapsed().as_secs_f64();
    bar.finish_and_clear();

    // Read + decode three ways: streaming on one thread, and chunk-parallel on one and on two threads.
    let expected: u64 = records.iter().map(|r| r.track_id).fold(0, u64::wrapping_add);
    let check = |count: usize, checksum: u64| -> anyhow::Result<()> {
        anyhow::ensure!(
            count as u64 == args.records,
            "read back {count} records, wrote {}",
            args.records
        );
        anyhow::ensure!(checksum == expected, "records read back differ from those written");
        Ok(())
    };
    let start = Instant::now();
    let reader = LogReader::open(&args.out)?;
    let (mut count, mut checksum) = (0, 0u64);
    for r in reader.read::<BenchRecord>("/bench/records")? {
        count += 1;
        checksum = checksum.wrapping_add(r?.record.track_id);
    }
    check(count, checksum)?;
    let read_s = start.elapsed().as_secs_f64();
    let mut parallel_s = Vec::new();
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build()?;
        let start = Instant::now();
        let reader = LogReader::open(&args.out)?;
        let all = pool.install(|| reader.read_all::<BenchRecord>("/bench/records"))?;
        check(
            all.len(),
            all.iter().map(|s| s.record.track_id).fold(0, u64::wrapping_add),
        )?;
        parallel_s.push(start.elapsed().as_secs_f64());
    }

    let file_bytes = std::fs::metadata(&args.out)?.len();
    let mb = json_bytes as f64 / 1e6;
    let figures = json!({
        "records": args.records,
        "json_mb": mb,
        "file_mb": file_bytes as f64 / 1e6,
        "write_s": write_s,
        "write_records_per_s": args.records as f64 / write_s,
        "write_mb_per_s": mb / write_s,
        "read_decode_s": read_s,
        "read_decode_records_per_s": args.records as f64 / read_s,
        "read_decode_mb_per_s": mb / read_s,
        "read_all_1_thread_records_per_s": args.records as f64 / parallel_s[0],
        "read_all_2_threads_records_per_s": args.records as f64 / parallel_s[1],
    });
    if args.json {
        outln!("{figures}")?;
    } else {
        outln!(
            "{} records, {:.1} MB of JSON, file {:.1} MB ({})",
            args.records,
            mb,
            file_bytes as f64 / 1e6,
            args.out.display()
        )?;
        let rows = [
            ("write", write_s),
            ("read + decode, streaming", read_s),
            ("read_all, 1 thread", parallel_s[0]),
            ("read_all, 2 threads", parallel_s[1]),
        ];
        for (name, seconds) in rows {
            let rate = args.records as f64 / seconds;
            outln!("  {name:<26} {rate:>10.0} records/s {:>8.1} MB/s", mb / seconds)?;
        }
    }
    Ok(Outcome::Success)
}

fn bench_associate(args: AssociateArgs) -> anyhow::Result<Outcome> {
    use argus::associate::{associate, AssociateParams};
    if let Some(dir) = args.out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let params = AssociateParams::default();
    let scores_path = match (&args.scores, args.random) {
        (Some(path), _) => path.clone(),
        (None, Some(n)) => {
            write_random_scores(&args.scores_out, n, args.links_per_tracklet, args.random_span_min)?;
            args.scores_out.clone()
        }
        (None, None) => unreachable!("clap requires SCORES or --random"),
    };
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let (mut read, mut solve, mut write) = (Vec::new(), Vec::new(), Vec::new());
    let mut last = None;
    for _ in 0..args.runs {
        let start = Instant::now();
        let (scores, _) = crate::cli::associate::read_scores(&scores_path, "bench associate", false)?;
        read.push(start.elapsed().as_secs_f64());
        let start = Instant::now();
        let out = associate(&scores.tracklets, &scores.links, &params)
            .with_context(|| format!("associate: {}", scores_path.display()))?;
        solve.push(start.elapsed().as_secs_f64());
        let start = Instant::now();
        let mut w = LogWriter::create(&args.out)?;
        crate::cli::ingest::write_all(
            &mut w,
            "/trajectories",
            out.trajectories.iter().map(|t| (t.start_ns, t)),
        )?;
        crate::cli::ingest::write_all(&mut w, "/associate/stats", [(0, &out.stats)])?;
        crate::cli::ingest::write_all(&mut w, "/viz/trajectories", out.viz.iter().map(|(t, u)| (*t, u)))?;
        w.finish(&Provenance::new("bench associate", &params))?;
        write.push(start.elapsed().as_secs_f64());
        last = Some((scores, out));
    }
    let (scores, out) = last.expect("at least one run");
    let span_s = match (
        scores.tracklets.iter().map(|t| t.start_ns).min(),
        scores.tracklets.iter().map(|t| t.end_ns).max(),
    ) {
        (Some(a), Some(b)) => (b - a) as f64 / 1e9,
        _ => 0.0,
    };
    let frames = (span_s * args.fps).max(1.0);
    let (read_s, solve_s, write_s) = (median(read), median(solve), median(write));
    let total_s = read_s + solve_s + write_s;
    let figures = json!({
        "tracklets": out.stats.tracklets,
        "candidate_links": out.stats.candidate_links,
        "trajectories": out.stats.trajectories,
        "links_used": out.stats.links_used,
        "span_s": span_s,
        "frames": frames,
        "read_s": read_s,
        "associate_s": solve_s,
        "write_s": write_s,
        "total_s": total_s,
        "associate_ms_per_frame": 1e3 * solve_s / frames,
        "total_ms_per_frame": 1e3 * total_s / frames,
        "runs": args.runs,
    });
    if args.json {
        outln!("{figures}")?;
    } else {
        outln!(
            "{}: {} tracklets, {} candidate links -> {} trajectories ({} links used), {:.0} s at {} fps = {:.0} frames",
            scores_path.display(),
            out.stats.tracklets,
            out.stats.candidate_links,
            out.stats.trajectories,
            out.stats.links_used,
            span_s,
            args.fps,
            frames
        )?;
        outln!("  read scores           {:>9.4} s", read_s)?;
        outln!(
            "  network, solve, margins {:>7.4} s  ({:.4} ms per frame)",
            solve_s,
            1e3 * solve_s / frames
        )?;
        outln!("  write trajectories    {:>9.4} s", write_s)?;
        outln!(
            "  total                 {:>9.4} s  ({:.4} ms per frame; medians of {} runs)",
            total_s,
            1e3 * total_s / frames,
            args.runs
        )?;
    }
    Ok(Outcome::Success)
}

/// A scores file from `flow::random::tracklet_graph` (window 50): tracklet i starts at i/n of `span_min` and
/// lasts a second, its costs and links those of the random network.
fn write_random_scores(
    path: &std::path::Path,
    tracklets: usize,
    links_per_tracklet: usize,
    span_min: f64,
) -> anyhow::Result<()> {
    use argus::flow::random::{tracklet_graph, RandomParams};
    use argus::score::{LinkKind, LinkScore, LinkTerms, TrackletScore};
    let network = tracklet_graph(RandomParams {
        tracklets,
        links_per_tracklet,
        window: 50,
        seed: 1,
    });
    let arcs = network.graph().arcs();
    let step_ns = ((span_min * 60e9) / tracklets.max(1) as f64).round().max(1.0) as u64;
    let scores: Vec<TrackletScore> = (0..tracklets)
        .map(|i| {
            let (entry, detection, exit) = (arcs[3 * i].cost, arcs[3 * i + 1].cost, arcs[3 * i + 2].cost);
            let beta = 1.0 / (1.0 + (-detection).exp());
            TrackletScore {
                tracklet_id: format!("cam_{}/{}/0", i % 100, i as u64 * step_ns),
                camera_id: format!("cam_{}", i % 100),
                start_ns: i as u64 * step_ns,
                end_ns: i as u64 * step_ns + 1_000_000_000,
                start_point_in_world_m: Some([i as f64, 0.0]),
                end_point_in_world_m: Some([i as f64 + 10.0, 0.0]),
                p_entry: (-entry).exp(),
                p_exit: (-exit).exp(),
                miss_rate: beta,
                entry_cost: entry,
                detection_cost: detection,
                exit_cost: exit,
            }
        })
        .collect();
    let mut w = LogWriter::create(path)?;
    crate::cli::ingest::write_all(&mut w, "/score/tracklets", scores.iter().map(|t| (t.start_ns, t)))?;
    let links: Vec<LinkScore> = arcs[3 * tracklets..]
        .iter()
        .map(|a| {
            let from = &scores[network.tracklet_of(a.tail).expect("a link leaves a tracklet") as usize];
            let to = &scores[network.tracklet_of(a.head).expect("a link enters a tracklet") as usize];
            LinkScore {
                from_tracklet_id: from.tracklet_id.clone(),
                to_tracklet_id: to.tracklet_id.clone(),
                from_camera_id: from.camera_id.clone(),
                to_camera_id: to.camera_id.clone(),
                kind: LinkKind::Network,
                gap_s: (to.start_ns as f64 - from.end_ns as f64) / 1e9,
                terms: LinkTerms {
                    time: Some(-a.cost),
                    ..LinkTerms::default()
                },
                log_likelihood_ratio: -a.cost,
                p_link: (-a.cost).exp(),
                cost: a.cost,
            }
        })
        .collect();
    crate::cli::ingest::write_all(&mut w, "/score/links", links.iter().map(|l| (0, l)))?;
    w.finish(&Provenance::new(
        "bench associate --random",
        &json!({"tracklets": tracklets, "links_per_tracklet": links_per_tracklet, "span_min": span_min}),
    ))?;
    Ok(())
}
