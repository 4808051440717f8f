//! `argus tracklets`: a scene's detections into conservative single-camera tracklets (`tracklets.mcap`).

use crate::cli::ingest::{report_diagnostics, write_all};
use crate::cli::input::{expect_kind, read_config, records, Kind};
use crate::cli::{Outcome, Ui};
use argus::config;
use argus::log::{LogReader, LogWriter, Provenance, Record, Stamped};
use argus::scene::traffic::ImageArea;
use argus::scene::{Camera, Detection};
use argus::tracklets::{self, compact, CompactDetection, TrackletParams};
use rayon::prelude::*;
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
    /// Where a track's position and velocity live: `image` (the box centre in px, any source) or `ground`
    /// (the ground plane in metres through each camera's calibration, for low frame rates and strong
    /// perspective; the box size stays in px). `ground` is also chosen by a `[ground]` table in --config or
    /// by any --ground-* flag [default: image].
    #[arg(long, value_enum, value_name = "SPACE")]
    motion: Option<MotionSpace>,
    /// Ground motion: white acceleration of the ground position, m²/s³ [default: 1, a walking person].
    #[arg(long, value_name = "M2_PER_S3")]
    ground_process_noise_m2_per_s3: Option<f64>,
    /// Ground motion: standard deviation of a new track's ground velocity per axis, m/s [default: 1].
    #[arg(long, value_name = "M_PER_S")]
    ground_initial_velocity_sd_mps: Option<f64>,
    /// Ground motion: standard deviation of the ground point beyond the edges' pixel noise carried
    /// through the calibration, m [default: 0.15].
    #[arg(long, value_name = "M")]
    ground_measurement_noise_m: Option<f64>,
}

/// The tracker's motion space (`--motion`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum MotionSpace {
    Image,
    Ground,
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
    }?;
    let ground_flags = argus::flags! {
        "process_noise_m2_per_s3" => args.ground_process_noise_m2_per_s3,
        "initial_velocity_sd_mps" => args.ground_initial_velocity_sd_mps,
        "measurement_noise_m" => args.ground_measurement_noise_m,
    }?;
    let flags = with_ground_flags(flags, ground_flags, args.motion)?;
    let mut params: TrackletParams = config::resolve(file.as_ref().map(|(n, t)| (n.as_str(), t.as_str())), flags)?;
    if args.motion == Some(MotionSpace::Image) {
        params.ground = None;
    }
    params.validate().map_err(|e| anyhow::anyhow!("tracklets: {e}"))?;

    let mut provenance = Provenance::new("tracklets", &params);
    if let Some((name, text)) = &file {
        provenance.add_input(Path::new(name), text.as_bytes());
    }
    let reader = LogReader::open(&args.scene)?;
    expect_kind(&reader, "tracklets", Kind::Scene)?;
    // A shard of `argus split` stands for its scene: the tracklets say so (see `argus merge`).
    if let Some(input) = reader.provenance()? {
        provenance.carry_sources(&input);
    }
    // The input's digest is computed while its detections are decoded.
    let (sha256, read) = rayon::join(
        || reader.sha256_hex(),
        || -> anyhow::Result<_> {
            let cameras: Vec<Camera> = records(&reader, "/scene/cameras")?;
            let areas: Vec<ImageArea> = records(&reader, "/scene/areas")?;
            let detections = compact_detections(&reader, &cameras)?;
            Ok((cameras, areas, detections))
        },
    );
    let (cameras, areas, detections) = read?;
    drop(reader);
    provenance.add_input_digest(&args.scene, sha256?);
    if cameras.is_empty() {
        anyhow::bail!(
            "tracklets: {}: topic /scene/cameras has no argus.Camera records; expected the scene's cameras",
            args.scene.display()
        );
    }

    let plan = tracklets::plan(&cameras, &areas, detections.iter().map(|s| &s.record), &params)
        .map_err(|e| anyhow::anyhow!("tracklets: {e}"))?;
    let bar = ui.progress(Some(plan.cameras() as u64), "tracklets", "cameras");
    let results: Vec<_> = (0..plan.cameras())
        .into_par_iter()
        .map(|c| {
            let tracks = plan.track(c, &params);
            bar.inc(1);
            tracks
        })
        .collect();
    ui.done(bar);
    let out = plan.finish(results, &params);
    drop(detections);
    for d in &out.diagnostics {
        provenance.add_diagnostic(&d.code, d.count, d.detail.clone());
    }

    let path = write_output(&args.out, &out, &provenance)?;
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

/// The command line's parameters with the ground model's (`ground`, an object of the --ground-* flags) when
/// `--motion ground` or a --ground-* flag asks for it; `--motion image` with a --ground-* flag is refused.
fn with_ground_flags(
    mut flags: serde_json::Value,
    ground: serde_json::Value,
    motion: Option<MotionSpace>,
) -> anyhow::Result<serde_json::Value> {
    let any_ground_flag = ground.as_object().is_some_and(|g| !g.is_empty());
    if motion == Some(MotionSpace::Image) && any_ground_flag {
        anyhow::bail!(
            "tracklets: the --ground-* flags set the ground motion model; they cannot go with --motion image"
        );
    }
    if motion == Some(MotionSpace::Ground) || any_ground_flag {
        if let Some(map) = flags.as_object_mut() {
            map.insert("ground".into(), ground);
        }
    }
    Ok(flags)
}

/// Writes the stage's output file: tracklets, summaries, viz, provenance.
pub(crate) fn write_output(
    path: &Path,
    out: &tracklets::TrackletOutput,
    provenance: &Provenance,
) -> anyhow::Result<PathBuf> {
    // The tracklets of a shard are merged by the next job: written as a shard.
    let mut w = if provenance.sources.is_empty() {
        LogWriter::create(path)?
    } else {
        LogWriter::create_shard(path)?
    };
    let tracklets: Vec<_> = out.tracklets.iter().map(|t| (t.start_ns, t)).collect();
    write_par(&mut w, "/tracklets", &tracklets)?;
    write_all(&mut w, "/tracklets/summary", out.summaries.iter().map(|s| (0, s)))?;
    let viz: Vec<_> = out.viz.iter().map(|(t, u)| (*t, u)).collect();
    write_par(&mut w, "/viz/tracklets", &viz)?;
    Ok(w.finish(provenance)?)
}

/// As `write_all` (a channel only when there are records), encoding in parallel ([`LogWriter::write_par`]).
fn write_par<T: Record + Sync>(w: &mut LogWriter, topic: &str, records: &[(u64, &T)]) -> anyhow::Result<()> {
    if !records.is_empty() {
        let mut channel = w.channel::<T>(topic)?;
        w.write_par(&mut channel, records)?;
    }
    Ok(())
}

/// The scene's detections in the tracker's form, decoded chunk-parallel straight from the messages' bytes
/// (no owned `Detection` per message), in log-time order.
pub(crate) fn compact_detections(
    reader: &LogReader,
    cameras: &[Camera],
) -> anyhow::Result<Vec<Stamped<CompactDetection>>> {
    let index = tracklets::camera_index(cameras);
    Ok(reader.read_all_as::<Detection, _>("/scene/detections", |data| compact::decode_compact(data, &index))?)
}
