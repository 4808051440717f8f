//! `argus ingest FORMAT`: raw annotations into `scene.mcap`.

pub(crate) mod cityflow;
mod cvml;
mod mot;
mod nocross;
mod wildtrack;

use crate::cli::{Outcome, Ui};
use argus::ingest::Scene;
use argus::log::{LogWriter, Provenance, Record};
use std::path::Path;

#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    format: Format,
}

#[derive(Debug, clap::Subcommand)]
enum Format {
    /// MOTChallenge text files (ground truth and/or tracker results) of one sequence.
    Mot(mot::Args),
    /// NOCrossCamera-style files (detections, areas, GPS, identities; what `argus synth town` writes).
    Nocross(nocross::Args),
    /// CVML XML ground truth (PETS 2009, CAVIAR) with Tsai calibrations.
    Cvml(cvml::Args),
    /// A CityFlow / AI City Challenge scenario: camera folders with calibration.txt, det/*.txt and
    /// gt/gt.txt, and the cameras' start times (cam_timestamp) and frame counts (cam_framenum).
    Cityflow(cityflow::Args),
    /// The WILDTRACK data set: per-frame JSON (ground grid positions, boxes in 7 views) and OpenCV calibrations.
    Wildtrack(wildtrack::Args),
}

pub fn run(args: Args, ui: &Ui) -> anyhow::Result<Outcome> {
    match args.format {
        Format::Mot(a) => mot::run(a, ui),
        Format::Nocross(a) => nocross::run(a, ui),
        Format::Cvml(a) => cvml::run(a, ui),
        Format::Wildtrack(a) => wildtrack::run(a, ui),
        Format::Cityflow(a) => cityflow::run(a, ui),
    }
}

/// Writes a scene's records to their channels, then the provenance; says on stderr what was dropped.
pub fn write_scene(out: &Path, scene: &Scene, provenance: &Provenance, ui: &Ui) -> anyhow::Result<()> {
    let mut w = LogWriter::create(out)?;
    write_all(&mut w, "/scene/cameras", scene.cameras.iter().map(|c| (0, c)))?;
    write_all(
        &mut w,
        "/scene/image_truth",
        scene.image_truth.iter().map(|r| (r.t_ns, r)),
    )?;
    write_all(&mut w, "/scene/truth", scene.ground_truth.iter().map(|r| (r.t_ns, r)))?;
    write_all(
        &mut w,
        "/scene/detections",
        scene.detections.iter().map(|r| (r.t_ns, r)),
    )?;
    write_all(&mut w, "/viz/scene", scene.viz.iter().map(|(t, u)| (*t, u)))?;
    let path = w.finish(provenance)?;
    report_diagnostics(provenance, ui);
    ui.note(&format!(
        "wrote {}: {} cameras, {} image truth boxes, {} ground positions, {} detections",
        path.display(),
        scene.cameras.len(),
        scene.image_truth.len(),
        scene.ground_truth.len(),
        scene.detections.len()
    ));
    Ok(())
}

/// Prints what a stage dropped or repaired (the same counts are in the output's provenance).
pub fn report_diagnostics(provenance: &Provenance, ui: &Ui) {
    for d in &provenance.diagnostics {
        ui.note(&format!("warning: {} × {}: {}", d.count, d.code, d.detail));
    }
}

/// Writes timed records of one type to one topic; an empty list makes no channel.
pub fn write_all<'a, T: Record + 'a>(
    w: &mut LogWriter,
    topic: &str,
    records: impl IntoIterator<Item = (u64, &'a T)>,
) -> anyhow::Result<()> {
    let mut records = records.into_iter().peekable();
    if records.peek().is_none() {
        return Ok(());
    }
    let mut channel = w.channel::<T>(topic)?;
    for (t, r) in records {
        w.write(&mut channel, t, r)?;
    }
    Ok(())
}
