//! `argus bench export`: `argus export mot`'s phases on one core (reading each MCAP file into records,
//! writing the text, writing the folder), beside the generic reader's decode of the same messages (every
//! field of every `argus.Tracklet` and `argus.Detection`), the reference that makes the figure readable on
//! any machine.

use super::clock::timed;
use crate::cli::eval::scene::{read_tracklets, read_truth};
use crate::cli::out::outln;
use crate::cli::{Outcome, Ui};
use argus::log::{LogReader, OutputFolder, Provenance};
use argus::scene::Detection;
use argus::tracklets::Tracklet;
use serde_json::json;
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub(super) struct ExportBenchArgs {
    /// The tracklets (`argus tracklets` output).
    tracklets: PathBuf,
    /// Their scene.
    #[arg(long, value_name = "FILE")]
    scene: PathBuf,
    /// Where the folder is written (replaced), as `export mot --out-dir` would.
    #[arg(long, value_name = "DIR", default_value = "target/bench-export/mot")]
    out_dir: PathBuf,
    /// Runs; each figure is the median.
    #[arg(long, value_name = "RUNS", default_value_t = 3, value_parser = clap::value_parser!(u32).range(1..))]
    repeat: u32,
    /// Print one JSON object on one line.
    #[arg(long)]
    json: bool,
}

/// The median of one phase's CPU seconds over the runs.
fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

pub(super) fn bench_export(args: ExportBenchArgs, ui: &Ui) -> anyhow::Result<Outcome> {
    const COMMAND: &str = "export mot";
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build()?;
    let cpu = |t: Option<f64>| t.ok_or_else(|| anyhow::anyhow!("no CPU clock on this system"));
    let phases = [
        "read the tracklets",
        "read the ground truth",
        "write the text",
        "write the folder",
        "reference: generic decode of both",
    ];
    let mut seconds: Vec<Vec<f64>> = vec![Vec::new(); phases.len()];
    let mut boxes = 0;
    for _ in 0..args.repeat {
        pool.install(|| -> anyhow::Result<()> {
            let mut provenance = Provenance::new(COMMAND, &());
            let ((tracklets, _), _, t0) = timed(|| read_tracklets(&args.tracklets, &mut provenance, COMMAND, ui))?;
            let ((truth, cameras), _, t1) = timed(|| read_truth(&args.scene, &mut provenance, COMMAND, ui))?;
            let (files, _, t2) = timed(|| {
                let sequences = argus::export::mot_sequences(&cameras, &truth, &tracklets)?;
                boxes = sequences.iter().map(|s| s.truth_boxes + s.result_boxes).sum::<u64>();
                Ok(argus::export::mot_layout(&sequences))
            })?;
            let (_, _, t3) = timed(|| {
                let inputs = [args.tracklets.clone(), args.scene.clone()];
                let folder = OutputFolder::replacing(&args.out_dir, &inputs, crate::cli::export::is_mot_export)?;
                for (file, text) in &files {
                    folder.write(file, text.as_bytes())?;
                }
                Ok(folder.finish()?)
            })?;
            let (_, _, t4) = timed(|| {
                let n = LogReader::open(&args.tracklets)?
                    .read_all::<Tracklet>("/tracklets")?
                    .len();
                let m = LogReader::open(&args.scene)?
                    .read_all::<Detection>("/scene/detections")?
                    .len();
                Ok(n + m)
            })?;
            for (s, t) in seconds.iter_mut().zip([t0, t1, t2, t3, t4]) {
                s.push(cpu(t)?);
            }
            Ok(())
        })?;
    }
    let s: Vec<f64> = seconds.into_iter().map(median).collect();
    let to_text = s[0] + s[1] + s[2];
    let rate = |seconds: f64| boxes as f64 / seconds;
    if args.json {
        let phase_s: serde_json::Map<String, serde_json::Value> =
            phases.iter().zip(&s).map(|(p, v)| (p.to_string(), json!(v))).collect();
        outln!(
            "{}",
            json!({
                "boxes": boxes,
                "runs": args.repeat,
                "cpu_s": phase_s,
                "mcap_to_text_boxes_per_s": rate(to_text),
                "command_boxes_per_s": rate(to_text + s[3]),
                "reference_boxes_per_s": rate(s[4]),
                "mcap_to_text_over_reference": to_text / s[4],
            })
        )?;
        return Ok(Outcome::Success);
    }
    outln!(
        "export mot on one core: {boxes} boxes (ground truth and tracklets), CPU s, medians of {} runs",
        args.repeat
    )?;
    for (p, v) in phases.iter().zip(&s) {
        outln!("  {p:<36} {v:>7.3} s  {:>10.0} boxes/s", rate(*v))?;
    }
    outln!(
        "  MCAP to text (the three reading and writing phases) {to_text:.3} s = {:.0} boxes/s (target at least \
         500000); with the folder {:.0} boxes/s",
        rate(to_text),
        rate(to_text + s[3])
    )?;
    outln!(
        "  MCAP to text / the generic decode of the same messages: {:.2}",
        to_text / s[4]
    )?;
    Ok(Outcome::Success)
}
