//! `argus bench associate`: association's stages on a scores file, or on a seeded random one.

use crate::cli::out::outln;
use crate::cli::Outcome;
use anyhow::Context;
use argus::log::{LogWriter, Provenance};
use serde_json::json;
use std::path::PathBuf;
use std::time::Instant;

#[derive(Debug, clap::Args)]
#[command(group(clap::ArgGroup::new("input").required(true).args(["scores", "random"])))]
pub(super) struct AssociateArgs {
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

pub(super) fn bench_associate(args: AssociateArgs) -> anyhow::Result<Outcome> {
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
        let scores = crate::cli::associate::read_scores(&scores_path, "bench associate")?;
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

/// A scores file of [`argus::bench::random_scores`].
fn write_random_scores(
    path: &std::path::Path,
    tracklets: usize,
    links_per_tracklet: usize,
    span_min: f64,
) -> anyhow::Result<()> {
    let (scores, links) = argus::bench::random_scores(tracklets, links_per_tracklet, span_min);
    let mut w = LogWriter::create(path)?;
    crate::cli::ingest::write_all(&mut w, "/score/tracklets", scores.iter().map(|t| (t.start_ns, t)))?;
    crate::cli::ingest::write_all(&mut w, "/score/links", links.iter().map(|l| (0, l)))?;
    w.finish(&Provenance::new(
        "bench associate --random",
        &json!({"tracklets": tracklets, "links_per_tracklet": links_per_tracklet, "span_min": span_min}),
    ))?;
    Ok(())
}
