//! `argus synth cityflow`: the rooftop scene written out in the CityFlow / AI City Challenge layout.

use crate::cli::input::read_config;
use crate::cli::{Outcome, Ui};
use argus::config;
use argus::log::OutputFolder;
use argus::synth::cityflow::{self, CityflowSynthParams};
use argus::synth::rooftop;
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
#[command(after_help = "\
Writes DIR/train/S01/c001/{calibration.txt, seqinfo.ini, det/det_argus.txt, gt/gt.txt}, ... for every \
camera, DIR/cam_timestamp/S01.txt (camera k starts k × start_step_s into the scene) and \
DIR/cam_framenum/S01.txt, and DIR/synth.json (the parameters): what `argus ingest cityflow DIR` reads.")]
pub struct Args {
    /// Output folder; replaced whole if it holds an earlier layout.
    #[arg(long, value_name = "DIR")]
    out_dir: PathBuf,
    /// TOML file of parameters (`scenario`, `origin_deg`, `start_step_s`, `detector`, and the scene's keys
    /// under `[scene]`, as `argus synth rooftop` takes them); flags override it.
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Random seed [default: 1].
    #[arg(long)]
    seed: Option<u64>,
    /// Length of the recording, minutes [default: 5].
    #[arg(long, value_name = "MIN")]
    duration_min: Option<f64>,
    /// Number of cameras on the rooftop [default: 7].
    #[arg(long)]
    cameras: Option<u32>,
}

pub fn run(args: Args, ui: &Ui) -> anyhow::Result<Outcome> {
    let file = read_config(args.config.as_deref())?;
    let scene_flags = argus::flags! {
        "seed" => args.seed,
        "duration_min" => args.duration_min,
        "cameras" => args.cameras,
    }?;
    let flags = serde_json::json!({ "scene": scene_flags });
    let params: CityflowSynthParams = config::resolve(file.as_ref().map(|(n, t)| (n.as_str(), t.as_str())), flags)?;
    params.validate().map_err(|e| anyhow::anyhow!("synth cityflow: {e}"))?;
    let inputs: Vec<PathBuf> = args.config.iter().cloned().collect();
    // The folder is checked (its parent exists, it is no input) before the scene is generated.
    let folder = OutputFolder::create(&args.out_dir, &inputs)?;
    let scene = rooftop::generate(&params.scene).map_err(|e| anyhow::anyhow!("synth cityflow: {e}"))?;
    let (truth, detections, _) = scene.detections();
    let files = cityflow::layout(&params, scene.cameras(), params.scene.frames(), &truth, &detections)
        .map_err(|e| anyhow::anyhow!("synth cityflow: {e}"))?;
    let bar = ui.progress(Some(files.len() as u64), "synth cityflow: writing", "files");
    for (name, text) in &files {
        folder.write(name, text.as_bytes())?;
        bar.inc(1);
    }
    let mut summary =
        serde_json::to_string_pretty(&serde_json::json!({ "params": &params })).expect("parameters serialise to JSON");
    summary.push('\n');
    folder.write("synth.json", summary.as_bytes())?;
    let path = folder.finish()?;
    bar.finish_and_clear();
    drop(bar);
    ui.note(&format!(
        "wrote {}: scenario {}, {} cameras, {} truth boxes, {} detections (before each camera's start time is cut)",
        path.display(),
        params.scenario,
        scene.cameras().len(),
        truth.len(),
        detections.len()
    ));
    Ok(Outcome::Success)
}
