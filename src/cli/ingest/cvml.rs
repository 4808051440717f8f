//! `argus ingest cvml`: CVML XML ground truth (PETS 2009, CAVIAR) with Tsai calibrations.

use crate::cli::ingest::write_scene;
use crate::cli::input::read_config;
use crate::cli::input::read_input;
use crate::cli::{Outcome, Ui};
use argus::config;
use argus::geometry::tsai::Tsai;
use argus::geometry::CameraModel;
use argus::ingest::cvml::{self, CvmlParams};
use argus::ingest::outside::OutsideImage;
use argus::log::Provenance;
use argus::scene::Camera;
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The CVML annotation file (e.g. PETS2009-S2L1.xml).
    #[arg(long, value_name = "FILE")]
    annotations: PathBuf,
    /// Tsai calibration files (PETS 2009 View_00N.xml), repeatable; the camera ids are their names.
    #[arg(long = "calibration", value_name = "FILE", required = true)]
    calibrations: Vec<PathBuf>,
    /// Output scene file.
    #[arg(short, long)]
    out: PathBuf,
    /// TOML file of parameters (frame_rate_hz, view, project_views, person_size_m, outside_image).
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Frames per second of the sequence [default: 7, as PETS 2009].
    #[arg(long, value_name = "HZ")]
    frame_rate_hz: Option<f64>,
    /// The camera the annotations belong to [default: the first calibration].
    #[arg(long)]
    view: Option<String>,
    /// Give the other views boxes too, projecting a person-sized 3-D box (person_size_m in the config,
    /// default 0.5 × 0.5 × 1.8 m) through their calibrations.
    #[arg(long)]
    project_views: bool,
    /// Annotated boxes reaching outside their image: clip them to it (a box wholly outside is dropped), reject
    /// the input, or keep them as annotated; clipped, dropped and kept boxes are counted in the provenance
    /// [default: clip]. Boxes projected into other views are always their visible part (clipped, counted as
    /// projected_box_clipped_to_image) unless keep.
    #[arg(long, value_enum, value_name = "POLICY")]
    outside_image: Option<OutsideImage>,
}

pub fn run(args: Args, ui: &Ui) -> anyhow::Result<Outcome> {
    let file = read_config(args.config.as_deref())?;
    let project_views = args.project_views.then_some(true);
    let flags = argus::flags! {
        "frame_rate_hz" => args.frame_rate_hz,
        "view" => args.view,
        "project_views" => project_views,
        "outside_image" => args.outside_image,
    }?;
    let params: CvmlParams = config::resolve(file.as_ref().map(|(n, t)| (n.as_str(), t.as_str())), flags)?;
    params.validate().map_err(|e| anyhow::anyhow!("ingest cvml: {e}"))?;
    let mut provenance = Provenance::new("ingest cvml", &params);
    if let Some((name, text)) = &file {
        provenance.add_input(std::path::Path::new(name), text.as_bytes());
    }

    let mut cameras = Vec::new();
    for path in &args.calibrations {
        let input = read_input(path, &mut provenance)?;
        let calibration = Tsai::calibration_from_xml(&input.name, &input.text)?;
        if cameras.iter().any(|c: &Camera| c.camera_id == calibration.camera_name) {
            anyhow::bail!("{}: camera {} is given twice", input.name, calibration.camera_name);
        }
        cameras.push(Camera {
            camera_id: calibration.camera_name,
            image_width_px: calibration.image_width_px,
            image_height_px: calibration.image_height_px,
            frame_rate_hz: params.frame_rate_hz,
            model: Some(CameraModel::Tsai(calibration.model)),
        });
    }
    let input = read_input(&args.annotations, &mut provenance)?;
    let boxes = cvml::parse(&input.name, &input.text)?;
    let scene = cvml::scene(&input.name, &boxes, cameras, &params, &mut provenance)
        .map_err(|e| anyhow::anyhow!("ingest cvml: {e}"))?;
    write_scene(&args.out, &scene, &provenance, ui)?;
    Ok(Outcome::Success)
}
