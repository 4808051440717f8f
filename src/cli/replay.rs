//! `argus replay`: virtual PTZ cameras over a recorded scene, closed loop with the chosen controller;
//! every decision and its information terms, the tracks and the exploration grid into `replay.mcap`.

use crate::cli::ingest::report_diagnostics;
use crate::cli::input::{expect_kind, read_config, records, Kind};
use crate::cli::{Outcome, Ui};
use anyhow::Context;
use argus::config;
use argus::log::{LogReader, LogWriter, Provenance};
use argus::replay::{self, viz, ExplorationCombine, Objective, Protocol, ReplayInput, ReplayParams, Search, Strategy};
use argus::scene::viz::{ground_truth_scene, TruthStyle};
use argus::scene::{Camera, GroundTruth, ImageTruth};
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
#[command(after_help = "\
Channels written: /replay/frames (argus.ReplayFrame: the decision's terms and bound), /replay/cameras \
(argus.ReplayCamera: per camera its setting, view, visibilities and terms), /replay/tracks \
(argus.ReplayTrack: state and covariance), /replay/targets (argus.ReplayTarget: per ground-truth target and \
frame who could see it, who observed it and how large; what `argus eval replay` reads), /viz/replay (views and tracks with 2-sigma ellipses), /viz/scene \
(ground truth), /viz/existence_grid (existence probability per cell). Every parameter can also be set in \
--config (keys as in the provenance: camera.zoom_max, detector.height_at_half_px, exploration.cell_size_m, \
weights.targets, ...).")]
pub struct Args {
    /// The scene (`argus ingest ...` output): calibrated cameras, /scene/truth, and /scene/image_truth for
    /// who is visible (not occluded, inside the image) in which camera.
    scene: PathBuf,
    /// Output MCAP file.
    #[arg(short, long, value_name = "FILE")]
    out: PathBuf,
    /// TOML file of parameters; flags override it.
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// A named protocol laid over the defaults, under --config and the flags: `paper` (section 4: zoom
    /// only 1-9, 1 px noise, process noise 0.05; fixtures/active/paper-protocol.toml) [default: none].
    #[arg(long, value_enum)]
    protocol: Option<Protocol>,
    /// Controller: `all-shared` (alias `mi`) maximises expected information over all targets with one
    /// filter per target shared by all cameras; `all-per-camera` counts all targets with filters per
    /// camera; `one-shared` shares the filters but counts one target per camera; `one-per-camera` (alias
    /// `mi-single`) one target and filters per camera; `zoom-out` (alias `mi-zoomout`) counts targets only
    /// plus a constant reward for zoom 1; `wide` keeps zoom 1; `random` draws settings [default: all-shared].
    #[arg(long, value_enum)]
    strategy: Option<Strategy>,
    /// How eq. (10) combines cameras looking at one cell: `union` (one detection chance
    /// 1 - prod(1 - p_d)) or the paper's `sum` of each camera's information [default: union].
    #[arg(long, value_enum)]
    exploration_combine: Option<ExplorationCombine>,
    /// Target information: `exact` expectation over which cameras detect, or the `paper`'s eqs. (8)-(9)
    /// [default: exact].
    #[arg(long, value_enum)]
    objective: Option<Objective>,
    /// Search over joint settings: `greedy` (lazy, then coordinate ascent; cameras that share no target
    /// or cell apart; many-look targets' unlikely subsets bounded, the loss logged), `greedy-reference`
    /// (the greedy search before components and bounds) or `exact` (every joint setting per component;
    /// small cases) [default: greedy].
    #[arg(long, value_enum)]
    search: Option<Search>,
    /// Seed of the detector's noise and draws and of the random strategy [default: 1].
    #[arg(long)]
    seed: Option<u64>,
    /// Replay only the first N frames [default: all].
    #[arg(long, value_name = "N")]
    max_frames: Option<u64>,
    /// Largest zoom factor, 1 = the full frame [default: 12].
    #[arg(long, value_name = "Z")]
    zoom_max: Option<f64>,
    /// JSON file with the scene's occluders: the plaza's `truth.json` (its `occluder`), or an object
    /// `{"occluders": [{"shape": "box", "centre_m": [x, y], "size_m": [sx, sy], "height_m": h}, ...]}`;
    /// replaces `occluders` of --config [default: none].
    #[arg(long, value_name = "FILE")]
    occluders: Option<PathBuf>,
}

pub fn run(args: Args, ui: &Ui) -> anyhow::Result<Outcome> {
    let config_text = read_config(args.config.as_deref())?;
    let mut flags = argus::flags! {
        "strategy" => args.strategy,
        "objective" => args.objective,
        "search" => args.search,
        "seed" => args.seed,
        "max_frames" => args.max_frames,
    }?;
    if let Some(z) = args.zoom_max {
        flags["camera"] = serde_json::json!({ "zoom_max": argus::config::flag_value("zoom_max", &z)? });
    }
    if let Some(c) = args.exploration_combine {
        flags["exploration"] = serde_json::json!({ "combine": c });
    }
    let mut occluder_input = None;
    if let Some(path) = &args.occluders {
        let text = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
        flags["occluders"] = occluders_from_json(path, &text)?;
        occluder_input = Some((path.clone(), text));
    }
    let params = resolve_params(args.protocol, config_text.as_ref(), flags)?;

    let mut provenance = Provenance::new("replay", &params);
    if let Some((path, text)) = &occluder_input {
        provenance.add_input(path, text);
    }
    let bytes = std::fs::read(&args.scene).with_context(|| format!("reading {}", args.scene.display()))?;
    provenance.add_input(&args.scene, &bytes);
    let reader = LogReader::from_bytes(&args.scene, bytes)?;
    expect_kind(&reader, "replay", Kind::Scene)?;
    let cameras: Vec<Camera> = records(&reader, "/scene/cameras")?;
    let truth: Vec<GroundTruth> = records(&reader, "/scene/truth")?;
    let image_truth: Vec<ImageTruth> = records(&reader, "/scene/image_truth")?;
    let input = ReplayInput {
        cameras: &cameras,
        truth: &truth,
        image_truth: &image_truth,
    };
    // The bar starts when the replay knows its frame count.
    let mut bar = None;
    let out = replay::replay_reporting(input, &params, &mut |done, total| {
        bar.get_or_insert_with(|| ui.progress(Some(total), "replay", "frames"))
            .set_position(done);
    })
    .with_context(|| format!("replay of {}", args.scene.display()))?;
    if let Some(bar) = bar {
        ui.done(bar);
    }
    for (code, count, detail) in &out.diagnostics {
        provenance.add_diagnostic(code, *count, detail.clone());
    }

    let mut w = LogWriter::create(&args.out)?;
    let mut frames = w.channel("/replay/frames")?;
    for r in &out.frames {
        w.write(&mut frames, r.t_ns, r)?;
    }
    let mut camera_channel = w.channel("/replay/cameras")?;
    for r in &out.cameras {
        w.write(&mut camera_channel, r.t_ns, r)?;
    }
    let mut tracks = w.channel("/replay/tracks")?;
    for r in &out.tracks {
        w.write(&mut tracks, r.t_ns, r)?;
    }
    let mut targets = w.channel("/replay/targets")?;
    for r in &out.targets {
        w.write(&mut targets, r.t_ns, r)?;
    }
    let mut scene = w.channel("/viz/replay")?;
    for (t, u) in viz::replay_scene(&cameras, &out) {
        w.write(&mut scene, t, &u)?;
    }
    let last_t = out.frames.last().map_or(0, |f| f.t_ns);
    let shown: Vec<GroundTruth> = truth.iter().filter(|g| g.t_ns <= last_t).cloned().collect();
    let mut truth_channel = w.channel("/viz/scene")?;
    for (t, u) in ground_truth_scene(&cameras, &shown, &TruthStyle::default()) {
        w.write(&mut truth_channel, t, &u)?;
    }
    let mut grid = w.channel("/viz/existence_grid")?;
    for (t, g) in viz::existence_grids(&out)? {
        w.write(&mut grid, t, &g)?;
    }
    let path = w.finish(&provenance)?;
    report_diagnostics(&provenance, ui);
    let lost = out.frames.iter().map(|f| f.tracks_lost).sum::<u64>();
    let started = out.frames.iter().map(|f| f.tracks_started).sum::<u64>();
    ui.note(&format!(
        "wrote {}: {} frames, {} cameras, {started} tracks started, {lost} lost",
        path.display(),
        out.frames.len(),
        out.cameras.len() / out.frames.len().max(1),
    ));
    Ok(Outcome::Success)
}

/// The replay's parameters: defaults, the protocol, the config file, the flags; validated.
pub fn resolve_params(
    protocol: Option<Protocol>,
    config: Option<&(String, String)>,
    flags: serde_json::Value,
) -> anyhow::Result<ReplayParams> {
    let layers: Vec<(&str, &str)> = protocol
        .map(Protocol::toml)
        .into_iter()
        .chain(config.map(|(n, t)| (n.as_str(), t.as_str())))
        .collect();
    let params: ReplayParams = config::resolve_over(&ReplayParams::default(), &layers, flags)?;
    params.validate().map_err(|e| anyhow::anyhow!("parameter {e}"))?;
    Ok(params)
}

/// The occluders of a JSON file: `truth.json`'s `occluder` (null: none) or an `occluders` array, as the
/// `occluders` parameter (its keys checked when the parameters are decoded).
pub fn occluders_from_json(path: &std::path::Path, bytes: &[u8]) -> anyhow::Result<serde_json::Value> {
    let doc: serde_json::Value =
        serde_json::from_slice(bytes).with_context(|| format!("{}: not JSON", path.display()))?;
    let strip = |o: &serde_json::Value| {
        let mut o = o.clone();
        if let Some(map) = o.as_object_mut() {
            // The plaza's walking aid, not part of the solid.
            map.remove("navigation_radius_m");
        }
        o
    };
    match (doc.get("occluders"), doc.get("occluder")) {
        (Some(serde_json::Value::Array(list)), _) => Ok(serde_json::Value::Array(list.iter().map(strip).collect())),
        (_, Some(serde_json::Value::Null)) => Ok(serde_json::json!([])),
        (_, Some(o @ serde_json::Value::Object(_))) => Ok(serde_json::json!([strip(o)])),
        _ => anyhow::bail!(
            "{}: expected an `occluders` array or an `occluder` object (as the plaza's truth.json has)",
            path.display()
        ),
    }
}
