//! `argus score`: learns the similarity models of a scene and scores candidate links between tracklets
//! (`scores.mcap`).

use crate::cli::ingest::{report_diagnostics, write_all};
use crate::cli::input::{expect_kind, expect_made_from, read_config, records, Kind};
use crate::cli::{Outcome, Ui};
use argus::config;
use argus::log::provenance::sha256_hex;
use argus::log::{LogReader, LogWriter, Provenance};
use argus::scene::traffic::{AreaLink, CrossCameraIdentity, GpsFix, ImageArea, TransitEvent};
use argus::scene::Camera;
use argus::score::{self, ScoreInput, ScoreParams};
use argus::tracklets::Tracklet;
use std::path::{Path, PathBuf};

#[derive(Debug, clap::Args)]
#[command(after_help = "\
Training set: tracklets matched to GPS probe vehicles by ground position (the scene's identities give only \
the probes' true classes). Models: transit time per exit → enter area pair from the GPS transit events (also \
for pairs that skip cameras, up to --max-hops links); each camera's class confusion (from the configuration's \
[confusion.CAMERA] tables or the training tracklets); each camera's size bias and noise; each camera's colour \
normalisation; P_entry / P_exit by where tracklets begin and end. Candidates, never all pairs: tracklets \
starting in the next camera's enter area within the transit window (mean ± k·σ + slack) of one ending in an \
exit area; simultaneous tracklets of overlapping cameras close on the ground; fragments of one camera that \
start soon after and near where another ended. Each factor (time, location, size, class, colour) is a \
log-likelihood ratio of same against different targets; P_link = σ(sum + logit prior).

Reads /tracklets from TRACKLETS and /scene/cameras, /scene/areas, /scene/area_links, /scene/transits, \
/scene/gps, /scene/identities from --scene. Writes /score/tracklets (argus.TrackletScore, at each start), \
/score/links (argus.LinkScore, at time 0, sorted by from and to id), the models on /score/models/transits, \
/score/models/classes, /score/models/sizes, /score/models/colour, /score/models/links, /score/models/ends, \
/score/summary, and /viz/score (foxglove.SceneUpdate: links between cameras).")]
pub struct Args {
    /// Tracklets file (what `argus tracklets` writes).
    tracklets: PathBuf,
    /// The scene the tracklets were made from (what `argus ingest` writes).
    #[arg(long, value_name = "FILE")]
    scene: PathBuf,
    /// Output scores file.
    #[arg(short, long, value_name = "FILE")]
    out: PathBuf,
    /// Score tracklets that, by their provenance, were not made from the --scene file (refused otherwise).
    #[arg(long)]
    force_mismatch: bool,
    /// TOML file of parameters (the flags' names with underscores, and [confusion.CAMERA] tables with
    /// `classes` and `rows`); flags override it.
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// `ratio`: each factor a log-likelihood ratio, P_link from their sum and the learned prior; `paper`:
    /// the paper's product of same-target densities, calibrated into P_link on the training candidates
    /// (a logistic fit per link kind and hops); `paper-product`: the product of peak-normalised
    /// similarities itself as P_link, uncalibrated [default: ratio].
    #[arg(long, value_parser = ["ratio", "paper", "paper-product"])]
    similarity: Option<String>,
    /// The factors links are scored with, comma-separated: time, location, size, class, colour [default:
    /// all]. The max-flow paper's sets: `time,location,class,colour` (far-apart cameras, 7.2),
    /// `time,location,size` (overlapping cameras, 7.1).
    #[arg(long, value_delimiter = ',', value_parser = ["time", "location", "size", "class", "colour"])]
    factors: Option<Vec<String>>,
    /// Colour normalisation per camera: `none`, `brightness` (the paper's: value and saturation scaled,
    /// hue rotated on grey pixels) or `transfer` (8 × 8 bin transfers learned from probe vehicles)
    /// [default: transfer].
    #[arg(long, value_parser = ["none", "brightness", "transfer"])]
    colour_normalisation: Option<String>,
    /// Half width of a transit window, standard deviations [default: 3].
    #[arg(long, value_name = "K")]
    window_sigmas: Option<f64>,
    /// Added to each side of a transit window and (in quadrature) to its standard deviation, seconds
    /// [default: 2].
    #[arg(long, value_name = "S")]
    window_slack_s: Option<f64>,
    /// Largest number of area links a network candidate may span (2: one camera skipped) [default: 2].
    #[arg(long, value_name = "N")]
    max_hops: Option<u32>,
    /// Fewest probe transits for an area pair to get a transit model [default: 5].
    #[arg(long, value_name = "N")]
    min_transit_samples: Option<u64>,
    /// Longest gap between two fragments of one camera for a rejoin candidate, seconds [default: 3].
    #[arg(long, value_name = "S")]
    rejoin_max_gap_s: Option<f64>,
    /// Largest distance between a fragment's start and where the earlier fragment would be, metres
    /// [default: 15].
    #[arg(long, value_name = "M")]
    rejoin_max_distance_m: Option<f64>,
    /// Largest mean ground distance of two cameras' simultaneous tracklets for an overlap candidate, metres
    /// [default: 3].
    #[arg(long, value_name = "M")]
    overlap_max_distance_m: Option<f64>,
    /// Largest mean distance between a tracklet and a probe's GPS track for a training match, metres
    /// [default: 4].
    #[arg(long, value_name = "M")]
    probe_match_distance_m: Option<f64>,
    /// How long a drawn candidate link stays on /viz/score, seconds [default: 10].
    #[arg(long, value_name = "S")]
    viz_lifetime_s: Option<f64>,
}

pub fn run(args: Args, ui: &Ui) -> anyhow::Result<Outcome> {
    let file = read_config(args.config.as_deref())?;
    let flags = argus::flags! {
        "similarity" => args.similarity.map(|s| s.replace('-', "_")),
        "factors" => args.factors,
        "colour_normalisation" => args.colour_normalisation,
        "window_sigmas" => args.window_sigmas,
        "window_slack_s" => args.window_slack_s,
        "max_hops" => args.max_hops,
        "min_transit_samples" => args.min_transit_samples,
        "rejoin_max_gap_s" => args.rejoin_max_gap_s,
        "rejoin_max_distance_m" => args.rejoin_max_distance_m,
        "overlap_max_distance_m" => args.overlap_max_distance_m,
        "probe_match_distance_m" => args.probe_match_distance_m,
        "viz_lifetime_s" => args.viz_lifetime_s,
    }?;
    let params: ScoreParams = config::resolve(file.as_ref().map(|(n, t)| (n.as_str(), t.as_str())), flags)?;
    params.validate().map_err(|e| anyhow::anyhow!("score: {e}"))?;

    let mut provenance = Provenance::new("score", &params);
    if let Some((name, text)) = &file {
        provenance.add_input(Path::new(name), text.as_bytes());
    }
    let tracklet_reader = LogReader::open(&args.tracklets)?;
    let scene_reader = LogReader::open(&args.scene)?;
    require_topic(
        &tracklet_reader,
        &args.tracklets,
        "/tracklets",
        "argus.Tracklet records (what `argus tracklets` writes)",
    )?;
    require_topic(
        &scene_reader,
        &args.scene,
        "/scene/cameras",
        "the scene's argus.Camera records (what `argus ingest` writes)",
    )?;
    let tracklets_provenance = expect_kind(&tracklet_reader, "score", Kind::Tracklets)?;
    expect_kind(&scene_reader, "score --scene", Kind::Scene)?;
    let ((tracklets_sha, scene_sha), read) = rayon::join(
        || {
            rayon::join(
                || sha256_hex(tracklet_reader.bytes()),
                || sha256_hex(scene_reader.bytes()),
            )
        },
        || -> anyhow::Result<_> {
            let tracklets: Vec<Tracklet> = records(&tracklet_reader, "/tracklets")?;
            let cameras: Vec<Camera> = records(&scene_reader, "/scene/cameras")?;
            let areas: Vec<ImageArea> = records(&scene_reader, "/scene/areas")?;
            let links: Vec<AreaLink> = records(&scene_reader, "/scene/area_links")?;
            let transits: Vec<TransitEvent> = records(&scene_reader, "/scene/transits")?;
            let gps: Vec<GpsFix> = records(&scene_reader, "/scene/gps")?;
            let identities: Vec<CrossCameraIdentity> = records(&scene_reader, "/scene/identities")?;
            Ok((tracklets, cameras, areas, links, transits, gps, identities))
        },
    );
    let (tracklets, cameras, areas, links, transits, gps, identities) = read?;
    expect_made_from(
        &args.tracklets,
        tracklets_provenance.as_ref(),
        &args.scene,
        &scene_sha,
        args.force_mismatch,
        ui,
    )?;
    provenance.add_input_digest(&args.tracklets, tracklets_sha);
    provenance.add_input_digest(&args.scene, scene_sha);
    let input = ScoreInput {
        cameras: &cameras,
        tracklets: &tracklets,
        areas: &areas,
        area_links: &links,
        transits: &transits,
        gps: &gps,
        identities: &identities,
    };
    let out = score::score(&input, &params).map_err(|e| match e {
        score::ScoreError::UnknownCamera { .. } | score::ScoreError::DuplicateTracklet { .. } => {
            anyhow::anyhow!("score: {}: topic /tracklets: {e}", args.tracklets.display())
        }
        score::ScoreError::NoTransits { .. } => {
            anyhow::anyhow!("score: {}: topic /scene/transits: {e}", args.scene.display())
        }
        score::ScoreError::Params(_) => anyhow::anyhow!("score: {e}"),
    })?;
    for d in &out.diagnostics {
        provenance.add_diagnostic(&d.code, d.count, d.detail.clone());
    }

    let mut w = LogWriter::create(&args.out)?;
    write_all(
        &mut w,
        "/score/tracklets",
        out.tracklets.iter().map(|t| (t.start_ns, t)),
    )?;
    write_all(&mut w, "/score/links", out.links.iter().map(|l| (0, l)))?;
    write_all(
        &mut w,
        "/score/models/transits",
        out.models.transits.iter().map(|m| (0, m)),
    )?;
    write_all(
        &mut w,
        "/score/models/classes",
        out.models.classes.iter().map(|m| (0, m)),
    )?;
    write_all(&mut w, "/score/models/sizes", out.models.sizes.iter().map(|m| (0, m)))?;
    write_all(
        &mut w,
        "/score/models/colour",
        out.models.colours.iter().map(|m| (0, m)),
    )?;
    write_all(&mut w, "/score/models/links", out.models.links.iter().map(|m| (0, m)))?;
    write_all(&mut w, "/score/models/ends", out.models.ends.iter().map(|m| (0, m)))?;
    write_all(&mut w, "/score/summary", std::iter::once((0, &out.summary)))?;
    write_all(&mut w, "/viz/score", out.viz.iter().map(|(t, u)| (*t, u)))?;
    let path = w.finish(&provenance)?;
    report_diagnostics(&provenance, ui);
    let s = &out.summary;
    let kinds: Vec<String> = s.links_by_kind.iter().map(|(k, n)| format!("{n} {k}")).collect();
    ui.note(&format!(
        "wrote {}: {} tracklets, {} candidate links ({}; {:.2} per tracklet), {} transit models, {} training tracklets of {} probe vehicles",
        path.display(),
        s.tracklets,
        s.links,
        if kinds.is_empty() { "none".to_string() } else { kinds.join(", ") },
        s.links_per_tracklet,
        s.transit_models,
        s.training_tracklets,
        s.training_vehicles,
    ));
    Ok(Outcome::Success)
}

fn require_topic(reader: &LogReader, path: &Path, topic: &str, expected: &str) -> anyhow::Result<()> {
    if reader.channels().iter().any(|c| c.topic == topic) {
        Ok(())
    } else {
        anyhow::bail!(
            "score: {}: topic {topic} is missing; expected {expected}",
            path.display()
        )
    }
}
