//! `argus ingest wildtrack`: the WILDTRACK folder (annotations_positions/ and calibrations/).

use crate::cli::ingest::write_scene;
use crate::cli::input::read_config;
use crate::cli::input::read_input;
use crate::cli::{Outcome, Ui};
use anyhow::Context;
use argus::config;
use argus::ingest::outside::OutsideImage;
use argus::ingest::wildtrack::{self, ViewCalibration, WildtrackParams};
use argus::ingest::Scene;
use argus::log::Provenance;
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The WILDTRACK folder, holding annotations_positions/*.json and calibrations/{intrinsic_zero,
    /// intrinsic_original,extrinsic}/.
    #[arg(long, value_name = "DIR")]
    dir: PathBuf,
    /// Which intrinsics: `zero` (no distortion, for the undistorted frames of the dataset) or `original`
    /// (OpenCV distortion, for the raw videos).
    #[arg(long, value_enum, default_value_t = Intrinsics::Zero)]
    intrinsics: Intrinsics,
    /// Output scene file.
    #[arg(short, long)]
    out: PathBuf,
    /// TOML file of parameters (numbering_rate_hz, frame_step, outside_image, image size, the ground grid, the
    /// view names); defaults are WILDTRACK's. Flags override it.
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Annotations are every N-th frame of the file numbering, frames; the cameras' frame rate is
    /// numbering_rate_hz / N (WILDTRACK: annotations every 5th frame of its 10 fps video, so 2 Hz)
    /// [default: 5].
    #[arg(long, value_name = "N")]
    frame_step: Option<u64>,
    /// Boxes reaching outside their image: clip them to it (a box wholly outside is dropped), reject the input,
    /// or keep them as annotated; clipped, dropped and kept boxes are counted in the provenance [default: clip].
    #[arg(long, value_enum, value_name = "POLICY")]
    outside_image: Option<OutsideImage>,
}

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
enum Intrinsics {
    Zero,
    Original,
}

pub fn run(args: Args, ui: &Ui) -> anyhow::Result<Outcome> {
    let file = read_config(args.config.as_deref())?;
    let flags = argus::flags! {
        "frame_step" => args.frame_step,
        "outside_image" => args.outside_image,
    }?;
    let params: WildtrackParams = config::resolve(file.as_ref().map(|(n, t)| (n.as_str(), t.as_str())), flags)?;
    params
        .validate()
        .map_err(|e| anyhow::anyhow!("ingest wildtrack: {e}"))?;
    let intrinsics = match args.intrinsics {
        Intrinsics::Zero => "intrinsic_zero",
        Intrinsics::Original => "intrinsic_original",
    };
    let mut provenance = Provenance::new(
        "ingest wildtrack",
        &serde_json::json!({"params": &params, "intrinsics": intrinsics}),
    );
    if let Some((name, text)) = &file {
        provenance.add_input(std::path::Path::new(name), text.as_bytes());
    }

    let calibrations = args.dir.join("calibrations");
    let mut texts = Vec::new();
    for view in &params.views {
        let intrinsic = read_input(
            &calibrations.join(intrinsics).join(format!("intr_{view}.xml")),
            &mut provenance,
        )?;
        let extrinsic = read_input(
            &calibrations.join("extrinsic").join(format!("extr_{view}.xml")),
            &mut provenance,
        )?;
        texts.push((view, intrinsic, extrinsic));
    }
    let refs: Vec<_> = texts
        .iter()
        .map(|(v, i, e)| ViewCalibration {
            name: v.as_str(),
            intrinsic: (i.name.as_str(), i.text.as_str()),
            extrinsic: (e.name.as_str(), e.text.as_str()),
        })
        .collect();
    let cameras = wildtrack::cameras(&refs, &params)?;

    let annotations = args.dir.join("annotations_positions");
    let mut names: Vec<PathBuf> = std::fs::read_dir(&annotations)
        .with_context(|| format!("reading {}", annotations.display()))?
        .map(|e| e.map(|e| e.path()))
        .collect::<Result<_, _>>()
        .with_context(|| format!("reading {}", annotations.display()))?;
    names.retain(|p| p.extension().is_some_and(|x| x == "json"));
    names.sort();
    anyhow::ensure!(
        !names.is_empty(),
        "{}: no annotation files (*.json)",
        annotations.display()
    );
    let mut files = Vec::with_capacity(names.len());
    for path in &names {
        let input = read_input(path, &mut provenance)?;
        files.push((input.name, input.text));
    }
    let (image_truth, ground_truth) = wildtrack::parse_annotations(&files, &params, &mut provenance)?;
    let viz = argus::scene::viz::ground_truth_scene(&cameras, &ground_truth, &Default::default());
    let scene = Scene {
        cameras,
        image_truth,
        ground_truth,
        detections: Vec::new(),
        viz,
    };
    write_scene(&args.out, &scene, &provenance, ui)?;
    Ok(Outcome::Success)
}
