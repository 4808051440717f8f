//! `argus synth detections`: a scene's ground-truth boxes through a simulated detector (misses, box noise,
//! false alarms), written as the scene's copy with /scene/detections.

use crate::cli::ingest::report_diagnostics;
use crate::cli::input::{expect_kind, read_config, records, Kind};
use crate::cli::{Outcome, Ui};
use argus::config;
use argus::log::{LogReader, LogWriter, Provenance, Record};
use argus::scene::traffic::{AreaLink, CrossCameraIdentity, GeoArea, GpsFix, ImageArea, TransitEvent};
use argus::scene::{Camera, GroundTruth, ImageTruth};
use argus::synth::detections::{self, DetectorParams};
use argus::viz::{FrameTransforms, Grid, LocationFix, Log, SceneUpdate};
use std::path::{Path, PathBuf};

const DETECTIONS: &str = "/scene/detections";

#[derive(Debug, clap::Args)]
#[command(after_help = "\
Every frame (a time at which some camera has a ground-truth box) and every camera: each box of \
/scene/image_truth is missed with chance --miss-rate, or detected with Gaussian noise of --box-noise-px on \
each edge (kept inside the image); then a Poisson number (mean --false-alarms-per-frame) of false alarms, each \
the size of a random true box of the camera, anywhere in the image. A detection's class is its target's class \
in /scene/identities when the scene gives one, else --default-class; detections carry no track id, size, \
ground position or colour histogram (the scene has no images). Each (camera, frame) has its own random stream \
from --seed: the same inputs and parameters give the same bytes.

Copies every channel of SCENE (argus scene records and Foxglove viz) and adds /scene/detections \
(argus.Detection); detections already in SCENE are replaced (counted in the provenance). With zero misses, \
noise and false alarms the detections are the truth boxes.")]
pub struct Args {
    /// Scene file with /scene/image_truth (what `argus ingest` writes).
    scene: PathBuf,
    /// Output scene file: the input's channels plus /scene/detections.
    #[arg(short, long, value_name = "FILE")]
    out: PathBuf,
    /// TOML file of parameters (the flags' names with underscores); flags override it.
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Random seed [default: 1].
    #[arg(long)]
    seed: Option<u64>,
    /// Chance that a ground-truth box is not detected, 0..1 [default: 0.1].
    #[arg(long, value_name = "P")]
    miss_rate: Option<f64>,
    /// Standard deviation of the noise on each edge of a detected box, pixels [default: 2].
    #[arg(long, value_name = "PX")]
    box_noise_px: Option<f64>,
    /// Mean number of false alarms per frame and camera (Poisson) [default: 0.2].
    #[arg(long, value_name = "N")]
    false_alarms_per_frame: Option<f64>,
    /// Class of detections whose target has no class in /scene/identities [default: human].
    #[arg(long, value_name = "CLASS")]
    default_class: Option<String>,
    /// Score of detections of true boxes, 0..1 [default: 0.9].
    #[arg(long, value_name = "P")]
    true_score: Option<f64>,
    /// Score of false alarms, 0..1 [default: 0.5].
    #[arg(long, value_name = "P")]
    false_alarm_score: Option<f64>,
    /// `sequence`: detections number the frames the detector looked at 0, 1, 2, ... (a tracker counts
    /// misses in these); `source`: the scene's own frame numbers (WILDTRACK's step by 5) [default: sequence].
    #[arg(long, value_parser = ["sequence", "source"])]
    frame_numbers: Option<String>,
}

pub fn run(args: Args, ui: &Ui) -> anyhow::Result<Outcome> {
    let file = read_config(args.config.as_deref())?;
    let flags = argus::flags! {
        "seed" => args.seed,
        "miss_rate" => args.miss_rate,
        "box_noise_px" => args.box_noise_px,
        "false_alarms_per_frame" => args.false_alarms_per_frame,
        "default_class" => args.default_class,
        "true_score" => args.true_score,
        "false_alarm_score" => args.false_alarm_score,
        "frame_numbers" => args.frame_numbers,
    }?;
    let params: DetectorParams = config::resolve(file.as_ref().map(|(n, t)| (n.as_str(), t.as_str())), flags)?;
    params
        .validate()
        .map_err(|e| anyhow::anyhow!("synth detections: {e}"))?;

    let mut provenance = Provenance::new("synth detections", &params);
    if let Some((name, text)) = &file {
        provenance.add_input(Path::new(name), text.as_bytes());
    }
    let reader = LogReader::open(&args.scene)?;
    expect_kind(&reader, "synth detections", Kind::Scene)?;
    provenance.add_input_digest(&args.scene, reader.sha256_hex()?);
    let cameras: Vec<Camera> = records(&reader, "/scene/cameras")?;
    let truth: Vec<ImageTruth> = records(&reader, "/scene/image_truth")?;
    let identities: Vec<CrossCameraIdentity> = records(&reader, "/scene/identities")?;
    if cameras.is_empty() {
        anyhow::bail!(
            "synth detections: {}: topic /scene/cameras has no argus.Camera records; expected the scene's cameras",
            args.scene.display()
        );
    }
    if truth.is_empty() {
        anyhow::bail!(
            "synth detections: {}: topic /scene/image_truth has no argus.ImageTruth records; expected the \
             ground-truth boxes to detect",
            args.scene.display()
        );
    }
    let out = detections::detect(&cameras, &truth, &identities, &params);
    add_diagnostics(&mut provenance, &out.stats);

    let mut w = LogWriter::create(&args.out)?;
    let mut wrote_detections = false;
    for channel in reader.channels() {
        if channel.topic == DETECTIONS {
            let replaced = reader.raw_messages(Some(&[DETECTIONS]))?.count() as u64;
            provenance.add_diagnostic(
                "detections_replaced",
                replaced,
                format!("{DETECTIONS} of the input replaced by the simulated detector's"),
            );
            continue;
        }
        if !copy_channel(&reader, &mut w, &channel.topic, &channel.schema_name)? {
            let n = reader.raw_messages(Some(&[channel.topic.as_str()]))?.count() as u64;
            provenance.add_diagnostic(
                "topic_not_copied",
                n,
                format!(
                    "{}: schema {:?} is not a scene or viz record",
                    channel.topic, channel.schema_name
                ),
            );
        }
        // The detections go right after the scene's truth, where an ingest puts them.
        if channel.topic == "/scene/truth" || (channel.topic == "/scene/image_truth" && !has(&reader, "/scene/truth")) {
            write_detections(&mut w, &out.detections)?;
            wrote_detections = true;
        }
    }
    if !wrote_detections {
        write_detections(&mut w, &out.detections)?;
    }
    let path = w.finish(&provenance)?;
    report_diagnostics(&provenance, ui);
    let s = &out.stats;
    ui.note(&format!(
        "wrote {}: {} detections ({} of {} truth boxes, {} missed, {} false alarms) in {} cameras",
        path.display(),
        out.detections.len(),
        s.detected,
        s.truth_boxes,
        s.missed,
        s.false_alarms,
        cameras.len(),
    ));
    Ok(Outcome::Success)
}

fn has(reader: &LogReader, topic: &str) -> bool {
    reader.channels().iter().any(|c| c.topic == topic)
}

fn write_detections(w: &mut LogWriter, detections: &[argus::scene::Detection]) -> anyhow::Result<()> {
    let mut channel = w.channel(DETECTIONS)?;
    for d in detections {
        w.write(&mut channel, d.t_ns, d)?;
    }
    Ok(())
}

fn add_diagnostics(provenance: &mut Provenance, s: &detections::DetectorStats) {
    if s.unknown_camera_boxes > 0 {
        provenance.add_diagnostic(
            "truth_of_unknown_camera",
            s.unknown_camera_boxes,
            "ground-truth boxes of cameras not in /scene/cameras, not detected",
        );
    }
    if s.clipped > 0 {
        provenance.add_diagnostic(
            "noisy_box_clipped",
            s.clipped,
            "detected boxes whose noise took them outside the image, clipped to it",
        );
    }
}

/// Copies one channel with its own record type, keeping log times; false when its schema is not one a scene
/// carries.
fn copy_channel(reader: &LogReader, w: &mut LogWriter, topic: &str, schema: &str) -> anyhow::Result<bool> {
    macro_rules! copy_as {
        ($($t:ty),*) => {
            $(if schema == <$t as Record>::SCHEMA_NAME {
                copy::<$t>(reader, w, topic)?;
                return Ok(true);
            })*
        };
    }
    copy_as!(
        Camera,
        ImageTruth,
        GroundTruth,
        ImageArea,
        AreaLink,
        GeoArea,
        GpsFix,
        TransitEvent,
        CrossCameraIdentity,
        SceneUpdate,
        FrameTransforms,
        Grid,
        LocationFix,
        Log
    );
    Ok(false)
}

fn copy<T: Record + Send>(reader: &LogReader, w: &mut LogWriter, topic: &str) -> anyhow::Result<()> {
    let mut channel = w.channel::<T>(topic)?;
    for stamped in reader.read_all::<T>(topic)? {
        w.write(&mut channel, stamped.log_time_ns, &stamped.record)?;
    }
    Ok(())
}
