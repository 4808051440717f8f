//! `argus ingest mot`: a MOTChallenge sequence (ground truth and/or tracker results).

use crate::cli::ingest::write_scene;
use crate::cli::input::read_config;
use crate::cli::input::read_input;
use crate::cli::{Outcome, Ui};
use argus::config;
use argus::ingest::mot::{self, MotParams, OutsideImage};
use argus::ingest::Scene;
use argus::log::Provenance;
use argus::scene::Camera;
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Ground truth file (`gt.txt`): becomes /scene/image_truth.
    #[arg(long, value_name = "FILE", required_unless_present = "results")]
    gt: Option<PathBuf>,
    /// Tracker results or detections (`res.txt`, `det.txt`): become /scene/detections.
    #[arg(long, value_name = "FILE")]
    results: Option<PathBuf>,
    /// Output scene file.
    #[arg(short, long)]
    out: PathBuf,
    /// TOML file of parameters (sequence, frame_rate_hz, image_width_px, image_height_px, outside_image,
    /// allow_empty).
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Sequence name, which becomes the camera id [default: the ground truth's (or results') parent folder].
    #[arg(long)]
    sequence: Option<String>,
    /// Frame rate, frames per second [default: 25].
    #[arg(long, value_name = "HZ")]
    frame_rate_hz: Option<f64>,
    /// Image width in pixels [default: 0, unknown: boxes are not checked against the image].
    #[arg(long, value_name = "PX")]
    image_width_px: Option<u32>,
    /// Image height in pixels [default: 0, unknown].
    #[arg(long, value_name = "PX")]
    image_height_px: Option<u32>,
    /// Boxes reaching outside the image (checked only when the image size is given): clip them to it (a box
    /// wholly outside is dropped), reject the input, or keep them as annotated; clipped, dropped and kept
    /// boxes are counted in the provenance [default: keep, as MOTChallenge's evaluation does].
    #[arg(long, value_enum, value_name = "POLICY")]
    outside_image: Option<OutsideImage>,
    /// Accept a ground-truth file without a single row [default: an error, as an empty file is more often a
    /// failed export than a sequence without targets].
    #[arg(long)]
    allow_empty: bool,
}

pub fn run(args: Args, ui: &Ui) -> anyhow::Result<Outcome> {
    let file = read_config(args.config.as_deref())?;
    let default_sequence = args.gt.as_ref().or(args.results.as_ref()).and_then(|p| {
        p.canonicalize()
            .ok()?
            .parent()?
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
    });
    let sequence = args.sequence.clone().or(default_sequence);
    let flags = argus::flags! {
        "sequence" => sequence,
        "frame_rate_hz" => args.frame_rate_hz,
        "image_width_px" => args.image_width_px,
        "image_height_px" => args.image_height_px,
        "outside_image" => args.outside_image,
        "allow_empty" => args.allow_empty.then_some(true),
    }?;
    let params: MotParams = config::resolve(file.as_ref().map(|(n, t)| (n.as_str(), t.as_str())), flags)?;
    params.validate().map_err(|e| anyhow::anyhow!("ingest mot: {e}"))?;

    let mut provenance = Provenance::new("ingest mot", &params);
    if let Some((name, text)) = &file {
        provenance.add_input(std::path::Path::new(name), text.as_bytes());
    }
    let mut scene = Scene::default();
    if let Some(path) = &args.gt {
        let input = read_input(path, &mut provenance)?;
        scene.image_truth = mot::parse_ground_truth(&input.name, &input.text, &params, &mut provenance)?;
    }
    if let Some(path) = &args.results {
        let input = read_input(path, &mut provenance)?;
        scene.detections = mot::parse_results(&input.name, &input.text, &params, &mut provenance)?;
    }
    scene.cameras.push(Camera {
        camera_id: params.sequence.clone(),
        image_width_px: params.image_width_px,
        image_height_px: params.image_height_px,
        frame_rate_hz: params.frame_rate_hz,
        model: None,
    });
    write_scene(&args.out, &scene, &provenance, ui)?;
    Ok(Outcome::Success)
}
