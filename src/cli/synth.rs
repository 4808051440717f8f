//! `argus synth`: generated scenes with known ground truth.

use crate::cli::input::read_config;
use crate::cli::{Outcome, Ui};
use argus::config;
use argus::log::{LogWriter, Provenance, Record};
use argus::synth::smoke::{self, SmokeParams};
use std::path::{Path, PathBuf};

#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    scenario: Scenario,
}

#[derive(Debug, clap::Subcommand)]
enum Scenario {
    /// A tiny scene (two cameras, a few targets on circles, an appearance grid) that exercises the log layer
    /// and every Foxglove message type.
    Smoke(SmokeArgs),
    /// Pedestrians on a plaza with an occluder, seen by calibrated high-resolution cameras (a WILDTRACK folder).
    Plaza(crate::cli::synth_plaza::Args),
    /// Vehicles on a road through far-apart cameras (NOCrossCamera style raw files: detections, areas, GPS).
    Town(crate::cli::synth_town::TownArgs),
    /// Seven overlapping cameras on one rooftop over a signalised intersection (the max-flow paper's 7.1):
    /// a scene file with ground homographies, every box in view, ground positions and detections.
    Rooftop(crate::cli::synth_rooftop::Args),
    /// The rooftop scene in the CityFlow / AI City Challenge layout (calibration.txt, det/, gt/ per camera,
    /// cam_timestamp, cam_framenum): what `argus ingest cityflow` reads.
    Cityflow(crate::cli::synth_cityflow::Args),
    /// A scene's ground-truth boxes through a simulated detector (misses, box noise, false alarms): the
    /// scene's copy with /scene/detections, for scenes that ship annotations only (WILDTRACK).
    Detections(crate::cli::synth_detections::Args),
}

#[derive(Debug, clap::Args)]
struct SmokeArgs {
    /// Output MCAP file.
    #[arg(short, long)]
    out: PathBuf,
    /// TOML file of parameters (keys as the flags below, with underscores); flags override it.
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Random seed [default: 1].
    #[arg(long)]
    seed: Option<u64>,
    /// Number of moving targets [default: 3].
    #[arg(long)]
    targets: Option<u32>,
    /// Length of the scene, seconds [default: 4].
    #[arg(long, value_name = "S")]
    duration_s: Option<f64>,
    /// Frame rate, frames per second [default: 5].
    #[arg(long, value_name = "HZ")]
    frame_rate_hz: Option<f64>,
}

pub fn run(args: Args, ui: &Ui) -> anyhow::Result<Outcome> {
    match args.scenario {
        Scenario::Smoke(a) => run_smoke(a, ui),
        Scenario::Plaza(a) => crate::cli::synth_plaza::run(a, ui),
        Scenario::Town(a) => crate::cli::synth_town::run(a, ui),
        Scenario::Rooftop(a) => crate::cli::synth_rooftop::run(a, ui),
        Scenario::Detections(a) => crate::cli::synth_detections::run(a, ui),
        Scenario::Cityflow(a) => crate::cli::synth_cityflow::run(a, ui),
    }
}

fn run_smoke(args: SmokeArgs, ui: &Ui) -> anyhow::Result<Outcome> {
    let file = read_config(args.config.as_deref())?;
    let flags = argus::flags! {
        "seed" => args.seed,
        "targets" => args.targets,
        "duration_s" => args.duration_s,
        "frame_rate_hz" => args.frame_rate_hz,
    }?;
    let params: SmokeParams = config::resolve(file.as_ref().map(|(n, t)| (n.as_str(), t.as_str())), flags)?;
    params.validate().map_err(|e| anyhow::anyhow!("synth smoke: {e}"))?;
    let scene = smoke::generate(&params);

    let mut w = LogWriter::create(&args.out)?;
    write_all(&mut w, "/scene/cameras", scene.cameras.iter().map(|c| (0, c)))?;
    write_all(&mut w, "/scene/truth", scene.truth.iter().map(|g| (g.t_ns, g)))?;
    write_all(&mut w, "/viz/scene", scene.scene.iter().map(|(t, m)| (*t, m)))?;
    write_all(&mut w, "/viz/tf", [(0, &scene.transforms)])?;
    write_all(&mut w, "/viz/appearance_grid", [(0, &scene.grid)])?;
    write_all(&mut w, "/viz/gps", scene.gps.iter().map(|(t, m)| (*t, m)))?;
    write_all(&mut w, "/viz/log", scene.log.iter().map(|(t, m)| (*t, m)))?;
    let mut provenance = Provenance::new("synth smoke", &params);
    if let Some((name, text)) = &file {
        provenance.add_input(Path::new(name), text.as_bytes());
    }
    let out = w.finish(&provenance)?;
    ui.note(&format!("wrote {}", out.display()));
    Ok(Outcome::Success)
}

/// Writes timed records of one type to one topic.
pub fn write_all<'a, T: Record + 'a>(
    w: &mut LogWriter,
    topic: &str,
    records: impl IntoIterator<Item = (u64, &'a T)>,
) -> anyhow::Result<()> {
    let mut channel = w.channel::<T>(topic)?;
    for (t, r) in records {
        w.write(&mut channel, t, r)?;
    }
    Ok(())
}
