//! `argus tracklets`: a scene's detections into conservative single-camera tracklets (`tracklets.mcap`).

use crate::cli::ingest::{report_diagnostics, write_all};
use crate::cli::input::{file_name, read_config, records};
use crate::cli::{Outcome, Ui};
use argus::config;
use argus::log::provenance::{sha256_hex, Input};
use argus::log::{LogReader, LogWriter, Provenance};
use argus::scene::traffic::ImageArea;
use argus::scene::{Camera, Detection};
use argus::tracklets::{self, TrackletInput, TrackletParams};
use std::path::{Path, PathBuf};

#[derive(Debug, clap::Args)]
#[command(after_help = "\
Per camera (cameras in parallel), each track is a constant-velocity Kalman filter on the image box (centre, \
width, height). A detection is a candidate for a track when it lies in the track's chi-square gate and its \
colour histogram is close enough to the track's mean; candidates cost their negative log-likelihood (box \
plus colour) and are paired by an optimal assignment. A pair is linked only when every other candidate of \
the track and of the detection costs at least --margin-nats more; otherwise the track ends and the \
detection starts a new tracklet (fragments are cheap, wrong merges are not). Detections' own track ids are \
not used.

Reads /scene/cameras, /scene/detections and /scene/areas (when present). Writes /tracklets \
(argus.Tracklet, at each tracklet's start), /tracklets/summary (argus.TrackletSummary per camera, at time \
0) and /viz/tracklets (foxglove.SceneUpdate: ground paths and ids, at each tracklet's end).")]
pub struct Args {
    /// Scene file (what `argus ingest` writes).
    scene: PathBuf,
    /// Output tracklets file.
    #[arg(short, long, value_name = "FILE")]
    out: PathBuf,
    /// TOML file of parameters (the flags' names with underscores); flags override it.
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// White acceleration of box centre and size, px²/s³: larger follows faster changes of image velocity
    /// but widens every gate [default: 1000].
    #[arg(long, value_name = "PX2_PER_S3")]
    process_noise_px2_per_s3: Option<f64>,
    /// Standard deviation of each edge of a detected box, px [default: 3].
    #[arg(long, value_name = "PX")]
    measurement_noise_px: Option<f64>,
    /// Standard deviation of a box edge on the image border (where the image may have cut the box off),
    /// px: large, so that a box leaving the image shrinks without pulling its track along [default: 200].
    #[arg(long, value_name = "PX")]
    border_edge_noise_px: Option<f64>,
    /// Standard deviation of a new track's velocity, px/s: how far a tracklet's second detection may be from
    /// its first [default: 200].
    #[arg(long, value_name = "PX_PER_S")]
    initial_velocity_sd_px_per_s: Option<f64>,
    /// Standard deviation of a new track's rate of change of box width and height, px/s [default: 50].
    #[arg(long, value_name = "PX_PER_S")]
    initial_size_rate_sd_px_per_s: Option<f64>,
    /// Chance that a right detection falls in its track's gate, in (0, 1); the gate is the chi-square
    /// quantile with 4 degrees of freedom. Larger: fewer fragments, more candidates [default: 0.99].
    #[arg(long, value_name = "P")]
    gate_probability: Option<f64>,
    /// Largest Bhattacharyya distance between a detection's HSV histogram and its track's mean, in [0, 1]
    /// [default: 0.4].
    #[arg(long, value_name = "D")]
    max_colour_distance: Option<f64>,
    /// Scale of the colour term in a pair's cost (same-target Bhattacharyya distance as a standard
    /// deviation) [default: 0.1].
    #[arg(long, value_name = "D")]
    colour_distance_sd: Option<f64>,
    /// Smallest cost gap, nats, between a pair and every other candidate of its track and its detection for
    /// the link to be made. Larger: more fragments, fewer wrong merges [default: 2].
    #[arg(long, value_name = "NATS")]
    margin_nats: Option<f64>,
    /// A track ends after this many consecutive frames without a detection, frames [default: 3].
    #[arg(long, value_name = "FRAMES")]
    max_missed_frames: Option<u64>,
    /// How long a finished tracklet stays drawn on /viz/tracklets, seconds [default: 10].
    #[arg(long, value_name = "S")]
    viz_lifetime_s: Option<f64>,
}

pub fn run(args: Args, ui: &Ui) -> anyhow::Result<Outcome> {
    let file = read_config(args.config.as_deref())?;
    let flags = argus::flags! {
        "process_noise_px2_per_s3" => args.process_noise_px2_per_s3,
        "measurement_noise_px" => args.measurement_noise_px,
        "border_edge_noise_px" => args.border_edge_noise_px,
        "initial_velocity_sd_px_per_s" => args.initial_velocity_sd_px_per_s,
        "initial_size_rate_sd_px_per_s" => args.initial_size_rate_sd_px_per_s,
        "gate_probability" => args.gate_probability,
        "max_colour_distance" => args.max_colour_distance,
        "colour_distance_sd" => args.colour_distance_sd,
        "margin_nats" => args.margin_nats,
        "max_missed_frames" => args.max_missed_frames,
        "viz_lifetime_s" => args.viz_lifetime_s,
    };
    let params: TrackletParams = config::resolve(file.as_ref().map(|(n, t)| (n.as_str(), t.as_str())), flags)?;
    params.validate().map_err(|e| anyhow::anyhow!("tracklets: {e}"))?;

    let mut provenance = Provenance::new("tracklets", &params);
    if let Some((name, text)) = &file {
        provenance.add_input(Path::new(name), text.as_bytes());
    }
    let reader = LogReader::open(&args.scene)?;
    // The input's digest is computed while its detections are decoded.
    let (sha256, read) = rayon::join(
        || sha256_hex(reader.bytes()),
        || -> anyhow::Result<_> {
            let cameras: Vec<Camera> = records(&reader, "/scene/cameras")?;
            let areas: Vec<ImageArea> = records(&reader, "/scene/areas")?;
            let detections: Vec<Detection> = records(&reader, "/scene/detections")?;
            Ok((cameras, areas, detections))
        },
    );
    let (cameras, areas, detections) = read?;
    // The file's bytes are not needed once decoded (the largest scenes are as large as their detections).
    drop(reader);
    provenance.inputs.push(Input {
        name: file_name(&args.scene),
        sha256,
    });
    if cameras.is_empty() {
        anyhow::bail!(
            "tracklets: {}: topic /scene/cameras has no argus.Camera records; expected the scene's cameras",
            args.scene.display()
        );
    }

    let input = TrackletInput {
        cameras: &cameras,
        areas: &areas,
        detections: &detections,
    };
    let out = tracklets::track(&input, &params).map_err(|e| anyhow::anyhow!("tracklets: {e}"))?;
    drop(detections);
    for d in &out.diagnostics {
        provenance.add_diagnostic(&d.code, d.count, d.detail.clone());
    }

    let mut w = LogWriter::create(&args.out)?;
    write_all(&mut w, "/tracklets", out.tracklets.iter().map(|t| (t.start_ns, t)))?;
    write_all(&mut w, "/tracklets/summary", out.summaries.iter().map(|s| (0, s)))?;
    write_all(&mut w, "/viz/tracklets", out.viz.iter().map(|(t, u)| (*t, u)))?;
    let path = w.finish(&provenance)?;
    report_diagnostics(&provenance, ui);
    let sum = |f: fn(&argus::tracklets::TrackletSummary) -> u64| out.summaries.iter().map(f).sum::<u64>();
    ui.note(&format!(
        "wrote {}: {} tracklets ({} of one detection) from {} detections of {} cameras; {} links made, {} refused as ambiguous",
        path.display(),
        out.tracklets.len(),
        sum(|s| s.single_detection_tracklets),
        sum(|s| s.detections),
        cameras.len(),
        sum(|s| s.links),
        sum(|s| s.ambiguous_links_refused),
    ));
    Ok(Outcome::Success)
}
