//! `argus score`: learns the similarity models of a scene and scores candidate links between tracklets
//! (`scores.mcap`); or, past one machine, learns them alone (`--learn`, a model file) and applies a model
//! file to the candidates from a block of cameras (`--model`, an apply shard for `argus merge`).

mod apply;
mod learn;

use crate::cli::ingest::{report_diagnostics, write_all};
use crate::cli::input::{expect_kind, expect_made_from, read_config, reading_done, reading_shown, records, Kind};
use crate::cli::{Outcome, Ui};
use argus::config;
use argus::log::reader::decode;
use argus::log::{LogReader, LogWriter, Provenance};
use argus::scene::traffic::{AreaLink, CrossCameraIdentity, GpsFix, ImageArea, TransitEvent};
use argus::scene::Camera;
use argus::score::{self, PathFacts, ScoreInput, ScoreParams};
use argus::tracklets::Tracklet;
use rayon::prelude::*;
use std::collections::BTreeSet;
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
/score/summary, and /viz/score (foxglove.SceneUpdate: links between cameras).

Past one machine: `--learn` learns the models alone (one pass over every tracklet) and writes a model file: the /score/models/... topics, /score/models/summary (training counts, which cameras' coverages overlap) and the scene's cameras, areas and area links. `--model MODEL --shards N --shard K` (no --scene: the model file has what it needs of the scene) applies it to the candidates from block K of N: the cameras in the order of their tracklets' ids, cut into N blocks of consecutive cameras. It reads only the tracklets of the block's neighbourhood (the block's cameras, those a transit model reaches from them, those whose coverage overlaps theirs) and writes the block's /score/tracklets, /score/links and /score/summary. The parameters (flags, --config) must be the model's. `argus merge MODEL shard-0.mcap ... shard-(N-1).mcap` gives the single run's file: the same messages, byte for byte. `--learn --shards N --shard K` learns block K's part alone (a learn shard: its cameras' probe matching and sums, its training tracklets and the tracklets their candidates reach), reading only its block's and its neighbourhood's tracklets and the GPS fixes on its cameras' ground; `--learn --from-shards learn-0.mcap ... learn-(N-1).mcap` fits the models from the N learn shards and writes the single `--learn`'s model file, byte for byte.")]
pub struct Args {
    /// Tracklets file (what `argus tracklets` writes).
    pub(crate) tracklets: PathBuf,
    /// The scene the tracklets were made from (what `argus ingest` writes).
    #[arg(
        long,
        value_name = "FILE",
        required_unless_present = "model",
        conflicts_with = "model"
    )]
    pub(crate) scene: Option<PathBuf>,
    /// Learn the models only and write them as a model file (for `--model`).
    #[arg(long, conflicts_with = "model")]
    pub(crate) learn: bool,
    /// Apply the models of this model file (what `score --learn` wrote for these tracklets) to the
    /// candidates from a block of cameras (--shards, --shard; all cameras without them).
    #[arg(long, value_name = "FILE")]
    pub(crate) model: Option<PathBuf>,
    /// Number of camera blocks: with --model, the candidates are applied in N blocks; with --learn, the
    /// models are learned in N blocks' parts (learn shards) and then `--learn --from-shards`.
    #[arg(long, value_name = "N", requires = "shard")]
    pub(crate) shards: Option<usize>,
    /// The block of this apply or learn shard, 0 to N − 1 (with --shards).
    #[arg(long, value_name = "K", requires = "shards")]
    pub(crate) shard: Option<usize>,
    /// With --learn: fit the models from these learn shards (what `--learn --shards N --shard K` wrote for
    /// K = 0 to N − 1, in that order) and write the model file the single `--learn` writes.
    #[arg(long, value_name = "FILE", num_args = 1.., requires = "learn", conflicts_with = "shards")]
    pub(crate) from_shards: Vec<PathBuf>,
    /// Output scores file.
    #[arg(short, long, value_name = "FILE")]
    pub(crate) out: PathBuf,
    /// Score tracklets that, by their provenance, were not made from the --scene file (refused otherwise).
    #[arg(long)]
    pub(crate) force_mismatch: bool,
    /// TOML file of parameters (the flags' names with underscores, and [confusion.CAMERA] tables with
    /// `classes` and `rows`); flags override it.
    #[arg(long, value_name = "FILE")]
    pub(crate) config: Option<PathBuf>,
    /// `ratio`: each factor a log-likelihood ratio, P_link from their sum and the learned prior; `paper`:
    /// the paper's product of same-target densities, calibrated into P_link on the training candidates
    /// (a logistic fit per link kind and hops); `paper-product`: the product of peak-normalised
    /// similarities itself as P_link, uncalibrated [default: ratio].
    #[arg(long, value_parser = ["ratio", "paper", "paper-product"])]
    pub(crate) similarity: Option<String>,
    /// The factors links are scored with, comma-separated: time, location, size, class, colour [default:
    /// all]. The max-flow paper's sets: `time,location,class,colour` (far-apart cameras, 7.2),
    /// `time,location,size` (overlapping cameras, 7.1).
    #[arg(long, value_delimiter = ',', value_parser = ["time", "location", "size", "class", "colour"])]
    pub(crate) factors: Option<Vec<String>>,
    /// Colour normalisation per camera: `none`, `brightness` (the paper's: value and saturation scaled,
    /// hue rotated on grey pixels) or `transfer` (8 × 8 bin transfers learned from probe vehicles)
    /// [default: transfer].
    #[arg(long, value_parser = ["none", "brightness", "transfer"])]
    pub(crate) colour_normalisation: Option<String>,
    /// Half width of a transit window, standard deviations [default: 3].
    #[arg(long, value_name = "K")]
    pub(crate) window_sigmas: Option<f64>,
    /// Added to each side of a transit window and (in quadrature) to its standard deviation, seconds
    /// [default: 2].
    #[arg(long, value_name = "S")]
    pub(crate) window_slack_s: Option<f64>,
    /// Largest number of area links a network candidate may span (2: one camera skipped) [default: 2].
    #[arg(long, value_name = "N")]
    pub(crate) max_hops: Option<u32>,
    /// Fewest probe transits for an area pair to get a transit model [default: 5].
    #[arg(long, value_name = "N")]
    pub(crate) min_transit_samples: Option<u64>,
    /// Longest gap between two fragments of one camera for a rejoin candidate, seconds [default: 3].
    #[arg(long, value_name = "S")]
    pub(crate) rejoin_max_gap_s: Option<f64>,
    /// Largest distance between a fragment's start and where the earlier fragment would be, metres
    /// [default: 15].
    #[arg(long, value_name = "M")]
    pub(crate) rejoin_max_distance_m: Option<f64>,
    /// Largest mean ground distance of two cameras' simultaneous tracklets for an overlap candidate, metres
    /// [default: 3].
    #[arg(long, value_name = "M")]
    pub(crate) overlap_max_distance_m: Option<f64>,
    /// Largest mean distance between a tracklet and a probe's GPS track for a training match, metres
    /// [default: 4].
    #[arg(long, value_name = "M")]
    pub(crate) probe_match_distance_m: Option<f64>,
    /// How long a drawn candidate link stays on /viz/score, seconds [default: 10].
    #[arg(long, value_name = "S")]
    pub(crate) viz_lifetime_s: Option<f64>,
}

/// The scene's topics that score reads: cameras, areas, area links, transits, GPS fixes, identities.
const SCENE_TOPICS: [&str; 6] = [
    "/scene/cameras",
    "/scene/areas",
    "/scene/area_links",
    "/scene/transits",
    "/scene/gps",
    "/scene/identities",
];

pub fn run(args: Args, ui: &Ui) -> anyhow::Result<Outcome> {
    let file = read_config(args.config.as_deref())?;
    let flags = argus::flags! {
        "similarity" => args.similarity.clone().map(|s| s.replace('-', "_")),
        "factors" => args.factors.clone(),
        "colour_normalisation" => args.colour_normalisation.clone(),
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
    let config_input = file.as_ref().map(|(name, text)| (Path::new(name), text.as_bytes()));
    if let Some(model) = &args.model {
        return apply::run(&args, model, &params, config_input, ui);
    }
    let scene = args.scene.as_deref().expect("clap requires --scene without --model");
    if let (Some(shards), Some(shard)) = (args.shards, args.shard) {
        if !args.learn {
            anyhow::bail!("score: --shards {shards} --shard {shard}: expected --model (an apply block) or --learn (a learn shard)");
        }
        return learn::run_block(&args, scene, (shards, shard), &params, config_input, ui);
    }
    if !args.from_shards.is_empty() {
        return learn::run_reduce(&args, scene, &args.from_shards, &params, config_input, ui);
    }

    let mut provenance = Provenance::new(if args.learn { score::LEARN_STAGE } else { "score" }, &params);
    if let Some((name, text)) = config_input {
        provenance.add_input(name, text);
    }
    let (mut tracklet_reader, mut scene_reader, tracklets_provenance) = open_inputs(&args, scene)?;
    let reading = reading_shown(
        &mut [
            (&mut tracklet_reader, &["/tracklets"]),
            (&mut scene_reader, &SCENE_TOPICS),
        ],
        "score: reading",
        ui,
    );
    let ((tracklets_sha, scene_sha), read) = rayon::join(
        || rayon::join(|| tracklet_reader.sha256_hex(), || scene_reader.sha256_hex()),
        || -> anyhow::Result<_> {
            let [cameras, areas, area_links, transits, gps, identities] = SCENE_TOPICS;
            let (tracklets, facts) = if args.learn {
                learned_tracklets(&tracklet_reader, &params)?
            } else {
                let tracklets: Vec<Tracklet> = records(&tracklet_reader, "/tracklets")?;
                let facts: Vec<PathFacts> = tracklets.par_iter().map(PathFacts::of).collect();
                (tracklets, facts)
            };
            let cameras: Vec<Camera> = records(&scene_reader, cameras)?;
            let areas: Vec<ImageArea> = records(&scene_reader, areas)?;
            let links: Vec<AreaLink> = records(&scene_reader, area_links)?;
            let transits: Vec<TransitEvent> = records(&scene_reader, transits)?;
            // Only the fixes on some camera's ground are ever compared with a tracklet: a city's GPS is mostly
            // between cameras, and the others are not held.
            let grounds = score::Grounds::new(
                &tracklets.iter().collect::<Vec<_>>(),
                &facts.iter().collect::<Vec<_>>(),
                &params,
            );
            let gps = gps_on(&scene_reader, gps, &grounds)?;
            let identities: Vec<CrossCameraIdentity> = records(&scene_reader, identities)?;
            Ok((tracklets, facts, cameras, areas, links, transits, gps, identities))
        },
    );
    reading_done(&mut [&mut tracklet_reader, &mut scene_reader], reading, ui);
    let (tracklets, facts, cameras, areas, links, transits, gps, identities) = read?;
    let (tracklets_sha, scene_sha) = (tracklets_sha?, scene_sha?);
    expect_made_from(
        &args.tracklets,
        tracklets_provenance.as_ref(),
        scene,
        &scene_sha,
        args.force_mismatch,
        ui,
    )?;
    provenance.add_input_digest(&args.tracklets, tracklets_sha);
    provenance.add_input_digest(scene, scene_sha);
    if args.learn {
        if let Some(p) = &tracklets_provenance {
            provenance.carry_sources(p);
        }
    }
    let input = ScoreInput {
        cameras: &cameras,
        tracklets: &tracklets,
        areas: &areas,
        area_links: &links,
        transits: &transits,
        gps: &gps,
        identities: &identities,
    };
    let stage_error = |e: score::ScoreError| learn::stage_error(&args, scene, e);
    if args.learn {
        let mut steps = ui.steps(score::LEARN_STEPS.len(), "score --learn");
        let learned = score::learn_cut_reporting(&input, &facts, &params, &mut |name| steps.begin(name));
        steps.done(ui);
        let learned = learned.map_err(stage_error)?;
        learn::write_model_file(&args.out, &learned, (&cameras, &areas, &links), provenance, ui)?;
        return Ok(Outcome::Success);
    }
    drop(facts);
    let mut steps = ui.steps(score::SCORE_STEPS, "score");
    let out = score::score_reporting(&input, &params, &mut |name| steps.begin(name));
    steps.done(ui);
    let out = out.map_err(stage_error)?;
    for d in &out.diagnostics {
        provenance.add_diagnostic(&d.code, d.count, d.detail.clone());
    }

    let mut w = LogWriter::create(&args.out)?;
    let total = out.tracklets.len() + out.links.len() + out.viz.len();
    let writing = ui.progress(Some(total as u64), "score: writing", "messages");
    let shown = |n: usize| writing.inc(n as u64);
    write_all(
        &mut w,
        "/score/tracklets",
        out.tracklets.iter().inspect(|_| shown(1)).map(|t| (t.start_ns, t)),
    )?;
    write_all(
        &mut w,
        "/score/links",
        out.links.iter().inspect(|_| shown(1)).map(|l| (0, l)),
    )?;
    write_models(&mut w, &out.models)?;
    write_all(&mut w, "/score/summary", std::iter::once((0, &out.summary)))?;
    write_all(
        &mut w,
        "/viz/score",
        out.viz.iter().inspect(|_| shown(1)).map(|(t, u)| (*t, u)),
    )?;
    let path = w.finish(&provenance)?;
    ui.done(writing);
    report_diagnostics(&provenance, ui);
    note_written(&path, &out.summary, ui);
    Ok(Outcome::Success)
}

/// A score shard's provenance (a learn shard's or an apply block's): `provenance` (its stage and parameters)
/// with the config file, the two inputs by digest (the tracklets first), the tracklets' sources and the
/// shard's diagnostics.
pub(super) fn shard_provenance(
    mut provenance: Provenance,
    config: Option<(&Path, &[u8])>,
    inputs: [(&Path, String); 2],
    tracklets_provenance: Option<&Provenance>,
    diagnostics: &[argus::log::Diagnostic],
) -> Provenance {
    if let Some((name, text)) = config {
        provenance.add_input(name, text);
    }
    for (path, sha256) in inputs {
        provenance.add_input_digest(path, sha256);
    }
    if let Some(p) = tracklets_provenance {
        provenance.carry_sources(p);
    }
    for d in diagnostics {
        provenance.add_diagnostic(&d.code, d.count, d.detail.clone());
    }
    provenance
}

/// The tracklets file and the scene, opened and checked as `score` checks them.
pub(super) fn open_inputs(args: &Args, scene: &Path) -> anyhow::Result<(LogReader, LogReader, Option<Provenance>)> {
    let (tracklet_reader, tracklets_provenance) = open_tracklets(args)?;
    let scene_reader = LogReader::open(scene)?;
    require_topic(
        &scene_reader,
        scene,
        "/scene/cameras",
        "the scene's argus.Camera records (what `argus ingest` writes)",
    )?;
    expect_kind(&scene_reader, "score --scene", Kind::Scene)?;
    Ok((tracklet_reader, scene_reader, tracklets_provenance))
}

/// The tracklets file, opened and checked as `score` checks it, with its provenance.
pub(super) fn open_tracklets(args: &Args) -> anyhow::Result<(LogReader, Option<Provenance>)> {
    let tracklet_reader = LogReader::open(&args.tracklets)?;
    require_topic(
        &tracklet_reader,
        &args.tracklets,
        "/tracklets",
        "argus.Tracklet records (what `argus tracklets` writes)",
    )?;
    let tracklets_provenance = expect_kind(&tracklet_reader, "score", Kind::Tracklets)?;
    Ok((tracklet_reader, tracklets_provenance))
}

/// `score --learn --shards N --shard K`: block K's part of learning, as a learn shard.
/// The tracklets as `score --learn` holds them, beside their paths' facts: each path cut to the few
/// detections learning reads of it ([`score::cut_for_learning`]) as it is decoded, so that a city's
/// tracklets are never held whole; then the tracklets of the cameras whose coverage overlaps another's (their
/// overlap candidates compare paths) decoded again, whole.
fn learned_tracklets(reader: &LogReader, params: &ScoreParams) -> anyhow::Result<(Vec<Tracklet>, Vec<PathFacts>)> {
    let cut = reader.read_all_as::<Tracklet, (Tracklet, PathFacts)>("/tracklets", |data| {
        decode::<Tracklet>(data).map(score::cut_for_learning)
    })?;
    let (mut tracklets, mut facts): (Vec<Tracklet>, Vec<PathFacts>) = cut.into_iter().map(|s| s.record).unzip();
    let overlapping: BTreeSet<String> = score::overlapping_cameras(&tracklets, &facts, params)
        .into_iter()
        .collect();
    if overlapping.is_empty() {
        return Ok((tracklets, facts));
    }
    let mut whole = apply::cameras_tracklets(reader, &overlapping)?.into_iter();
    for (t, f) in tracklets.iter_mut().zip(&mut facts) {
        if overlapping.contains(&t.camera_id) {
            let w = whole.next().filter(|w| w.tracklet_id == t.tracklet_id).ok_or_else(|| {
                anyhow::anyhow!(
                    "{}: topic /tracklets read twice gave other tracklets; expected the same file",
                    reader.path().display()
                )
            })?;
            *f = PathFacts::of(&w);
            *t = w;
        }
    }
    Ok((tracklets, facts))
}

/// The `/score/models/...` topics, in the order of [`score::OUTPUT_TOPICS`].
fn write_models(w: &mut LogWriter, models: &score::Models) -> anyhow::Result<()> {
    write_all(w, "/score/models/transits", models.transits.iter().map(|m| (0, m)))?;
    write_all(w, "/score/models/classes", models.classes.iter().map(|m| (0, m)))?;
    write_all(w, "/score/models/sizes", models.sizes.iter().map(|m| (0, m)))?;
    write_all(w, "/score/models/colour", models.colours.iter().map(|m| (0, m)))?;
    write_all(w, "/score/models/links", models.links.iter().map(|m| (0, m)))?;
    write_all(w, "/score/models/ends", models.ends.iter().map(|m| (0, m)))
}

/// The line a run of the stage ends with.
pub(crate) fn note_written(path: &Path, s: &score::ScoreSummary, ui: &Ui) {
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
}

pub(crate) fn require_topic(reader: &LogReader, path: &Path, topic: &str, expected: &str) -> anyhow::Result<()> {
    if reader.channels().iter().any(|c| c.topic == topic) {
        Ok(())
    } else {
        anyhow::bail!(
            "score: {}: topic {topic} is missing; expected {expected}",
            path.display()
        )
    }
}

/// The GPS fixes of the scene's `topic` that some camera's ground in `grounds` keeps (only those are ever
/// compared with a tracklet; a city's GPS is mostly between cameras), decoded in parallel.
pub(super) fn gps_on(reader: &LogReader, topic: &str, grounds: &score::Grounds) -> anyhow::Result<Vec<GpsFix>> {
    let kept = reader.read_kept_as::<GpsFix, GpsFix>(topic, |data| {
        decode::<GpsFix>(data).map(|f| grounds.keeps(&f).then_some(f))
    })?;
    Ok(kept.into_iter().map(|s| s.record).collect())
}
