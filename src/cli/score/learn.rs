//! `argus score --learn` past one machine: `--shards N --shard K` learns a block of cameras' part (a learn
//! shard), `--from-shards` fits the models from every block's part and writes the model file the single
//! `score --learn` writes, byte for byte.

use super::{apply, gps_on, open_inputs, shard_provenance, Args, SCENE_TOPICS};
use crate::cli::ingest::{report_diagnostics, write_all};
use crate::cli::input::{expect_made_from, reading_done, reading_shown, records};
use crate::cli::{Outcome, Ui};
use argus::log::reader::decode;
use argus::log::{json_bytes, LogReader, LogWriter, Provenance};
use argus::scene::traffic::{AreaLink, CrossCameraIdentity, ImageArea, TransitEvent};
use argus::scene::Camera;
use argus::score::{self, LearnCamera, LearnLabel, LearnShardParams, LearnSpeed, PathFacts, ScoreInput, ScoreParams};
use argus::tracklets::Tracklet;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// The scene's geometry and transits, which both a learn shard and the reduce read.
struct Scene {
    cameras: Vec<Camera>,
    areas: Vec<ImageArea>,
    links: Vec<AreaLink>,
    transits: Vec<TransitEvent>,
}

fn read_scene(reader: &LogReader) -> anyhow::Result<Scene> {
    let [cameras, areas, links, transits, ..] = SCENE_TOPICS;
    Ok(Scene {
        cameras: records(reader, cameras)?,
        areas: records(reader, areas)?,
        links: records(reader, links)?,
        transits: records(reader, transits)?,
    })
}

pub fn run_block(
    args: &Args,
    scene: &Path,
    (shards, shard): (usize, usize),
    params: &ScoreParams,
    config: Option<(&Path, &[u8])>,
    ui: &Ui,
) -> anyhow::Result<Outcome> {
    let (mut tracklet_reader, mut scene_reader, tracklets_provenance) = open_inputs(args, scene)?;
    let reading = reading_shown(
        &mut [
            (&mut tracklet_reader, &["/tracklets"]),
            (&mut scene_reader, &SCENE_TOPICS[..5]),
        ],
        "score --learn: reading",
        ui,
    );
    let ((tracklets_sha, scene_sha), read) = rayon::join(
        || rayon::join(|| tracklet_reader.sha256_hex(), || scene_reader.sha256_hex()),
        || -> anyhow::Result<_> {
            let s = read_scene(&scene_reader)?;
            if shards == 0 || shards > s.cameras.len() {
                anyhow::bail!(
                    "score: --shards {shards}: {} has {} cameras; expected 1 to {} blocks, each naming a camera",
                    scene.display(),
                    s.cameras.len(),
                    s.cameras.len()
                );
            }
            if shard >= shards {
                anyhow::bail!(
                    "score: --shard {shard} names no block of --shards {shards}; expected 0 to {}",
                    shards - 1
                );
            }
            let block = score::camera_blocks(&s.cameras, shards).swap_remove(shard);
            let geometry_only = ScoreInput {
                cameras: &s.cameras,
                tracklets: &[],
                areas: &s.areas,
                area_links: &s.links,
                transits: &s.transits,
                gps: &[],
                identities: &[],
            };
            let transits = score::transit_models(&geometry_only, params);
            let block_ids: Vec<&str> = block.iter().map(String::as_str).collect();
            let wanted: BTreeSet<String> = score::learn_neighbourhood(&block_ids, &transits).into_iter().collect();
            let (tracklets, facts) = cut_tracklets(&tracklet_reader, &wanted)?;
            // Only the fixes on the block's cameras' ground are compared with its tracklets.
            let own: Vec<usize> = (0..tracklets.len())
                .filter(|&i| block.contains(&tracklets[i].camera_id))
                .collect();
            let grounds = score::Grounds::new(
                &own.iter().map(|&i| &tracklets[i]).collect::<Vec<_>>(),
                &own.iter().map(|&i| &facts[i]).collect::<Vec<_>>(),
                params,
            );
            let gps = gps_on(&scene_reader, SCENE_TOPICS[4], &grounds)?;
            Ok((s, block, wanted.len(), tracklets, facts, gps))
        },
    );
    reading_done(&mut [&mut tracklet_reader, &mut scene_reader], reading, ui);
    let (s, block, wanted, tracklets, facts, gps) = read?;
    let (tracklets_sha, scene_sha) = (tracklets_sha?, scene_sha?);
    expect_made_from(
        &args.tracklets,
        tracklets_provenance.as_ref(),
        scene,
        &scene_sha,
        args.force_mismatch,
        ui,
    )?;
    let input = ScoreInput {
        cameras: &s.cameras,
        tracklets: &tracklets,
        areas: &s.areas,
        area_links: &s.links,
        transits: &s.transits,
        gps: &gps,
        identities: &[],
    };
    let block_ids: Vec<&str> = block.iter().map(String::as_str).collect();
    let part = score::learn_block(&input, &facts, &block_ids, params).map_err(|e| stage_error(args, scene, e))?;

    let shard_params = LearnShardParams {
        shard,
        shards,
        cameras: block.clone(),
        score: params.clone(),
    };
    let provenance = shard_provenance(
        Provenance::new(score::LEARN_SHARD_STAGE, &shard_params),
        config,
        [(&args.tracklets, tracklets_sha), (scene, scene_sha)],
        tracklets_provenance.as_ref(),
        &part.diagnostics,
    );
    let [tracklet_topic, reached_topic, label_topic, camera_topic, speed_topic] = score::LEARN_SHARD_TOPICS;
    let mut w = LogWriter::create_shard(&args.out)?;
    write_all(&mut w, tracklet_topic, part.tracklets.iter().map(|t| (t.start_ns, t)))?;
    write_all(&mut w, reached_topic, part.reached.iter().map(|t| (t.start_ns, t)))?;
    write_all(&mut w, label_topic, part.labels.iter().map(|l| (0, l)))?;
    write_all(&mut w, camera_topic, part.cameras.iter().map(|c| (0, c)))?;
    write_all(&mut w, speed_topic, part.speeds.iter().map(|s| (s.start_ns, s)))?;
    let path = w.finish(&provenance)?;
    report_diagnostics(&provenance, ui);
    ui.note(&format!(
        "wrote {}: block {shard} of {shards} (cameras {} to {}; the tracklets of {wanted} of {} cameras read): {} training tracklets and {} tracklets their candidates reach, for the reduce",
        path.display(),
        block[0],
        block[block.len() - 1],
        s.cameras.len(),
        part.tracklets.len(),
        part.reached.len(),
    ));
    Ok(Outcome::Success)
}

/// The tracklets of the cameras `wanted`, each cut for learning as it is decoded, beside its path's facts;
/// the others' are skipped by their camera, read from the bytes.
fn cut_tracklets(reader: &LogReader, wanted: &BTreeSet<String>) -> anyhow::Result<(Vec<Tracklet>, Vec<PathFacts>)> {
    let decoded = reader.read_kept_as::<Tracklet, (Tracklet, PathFacts)>("/tracklets", |data| {
        let camera = json_bytes::field(data, "camera_id")
            .and_then(|v| v.map_or(Ok(None), json_bytes::string))
            .map_err(|e| ("/camera_id".to_string(), e.to_string()))?;
        match camera {
            Some(c) if !wanted.contains(c.as_ref()) => Ok(None),
            _ => decode::<Tracklet>(data).map(|t| Some(score::cut_for_learning(t))),
        }
    })?;
    Ok(decoded.into_iter().map(|s| s.record).unzip())
}

/// What the reduce reads of one learn shard.
struct Part {
    tracklets: Vec<Tracklet>,
    reached: Vec<Tracklet>,
    labels: Vec<LearnLabel>,
    cameras: Vec<LearnCamera>,
    speeds: Vec<LearnSpeed>,
    diagnostics: Vec<argus::log::Diagnostic>,
}

/// Checks that `path` is block `k` of `n` of this learning (the tracklets, the scene, the parameters)
/// and reads its part.
fn read_part(
    path: &Path,
    (k, n): (usize, usize),
    blocks: &[Vec<String>],
    digests: [(&Path, &str); 2],
    params: &ScoreParams,
) -> anyhow::Result<Part> {
    let reader = LogReader::open(path)?;
    let p = reader
        .provenance()?
        .filter(|p| p.stage == score::LEARN_SHARD_STAGE)
        .ok_or_else(|| {
            anyhow::anyhow!(
                "score: {}: not a learn shard; expected what `argus score --learn --shards N --shard K` writes (stage `{}` in its provenance)",
                path.display(),
                score::LEARN_SHARD_STAGE
            )
        })?;
    let mine = serde_json::to_value(params).expect("parameters serialise");
    let theirs: LearnShardParams = serde_json::from_value(p.params.clone()).map_err(|e| {
        anyhow::anyhow!(
            "score: {}: provenance params: {e}; expected a learn shard's block and parameters",
            path.display()
        )
    })?;
    if serde_json::to_value(&theirs.score).expect("parameters serialise") != mine {
        anyhow::bail!(
            "score: {}: learned with other parameters than this run resolves; expected the same flags and --config as the learn shards'",
            path.display()
        );
    }
    if theirs.shards != n {
        anyhow::bail!(
            "score: {}: block {} of {}, but --from-shards gives {n} files; expected every block of one learning, 0 to {}",
            path.display(),
            theirs.shard,
            theirs.shards,
            theirs.shards.max(1) - 1
        );
    }
    if theirs.shard != k {
        anyhow::bail!(
            "score: {}: block {} of {n} given as file {k} of --from-shards; expected the blocks in order, 0 to {}",
            path.display(),
            theirs.shard,
            n - 1
        );
    }
    if theirs.cameras != blocks[k] {
        anyhow::bail!(
            "score: {}: block {k} has cameras {} to {}, but the scene's block {k} of {n} is {} to {}; expected shards of this scene",
            path.display(),
            theirs.cameras.first().map_or("(none)", String::as_str),
            theirs.cameras.last().map_or("(none)", String::as_str),
            blocks[k][0],
            blocks[k][blocks[k].len() - 1]
        );
    }
    for (input, sha) in digests {
        if !p.inputs.iter().any(|i| i.sha256 == sha) {
            let inputs: Vec<&str> = p.inputs.iter().map(|i| i.name.as_str()).collect();
            anyhow::bail!(
                "score: {}: learned from other inputs (its inputs [{}], none with {}'s content, SHA-256 {}); expected a learn shard of these tracklets and scene",
                path.display(),
                inputs.join(", "),
                input.display(),
                &sha[..12]
            );
        }
    }
    let [tracklets, reached, labels, cameras, speeds] = score::LEARN_SHARD_TOPICS;
    Ok(Part {
        tracklets: records(&reader, tracklets)?,
        reached: records(&reader, reached)?,
        labels: records(&reader, labels)?,
        cameras: records(&reader, cameras)?,
        speeds: records(&reader, speeds)?,
        diagnostics: p.diagnostics.clone(),
    })
}

/// `score --learn --from-shards`: the models from every learn shard, written as the single `score --learn`
/// writes them (the same provenance: stage `score learn`, the tracklets and the scene as inputs).
pub fn run_reduce(
    args: &Args,
    scene: &Path,
    shard_files: &[PathBuf],
    params: &ScoreParams,
    config: Option<(&Path, &[u8])>,
    ui: &Ui,
) -> anyhow::Result<Outcome> {
    let mut provenance = Provenance::new(score::LEARN_STAGE, params);
    if let Some((name, text)) = config {
        provenance.add_input(name, text);
    }
    let (tracklet_reader, mut scene_reader, tracklets_provenance) = open_inputs(args, scene)?;
    let reading = reading_shown(
        &mut [(
            &mut scene_reader,
            &[
                SCENE_TOPICS[0],
                SCENE_TOPICS[1],
                SCENE_TOPICS[2],
                SCENE_TOPICS[3],
                SCENE_TOPICS[5],
            ],
        )],
        "score --learn: reading",
        ui,
    );
    let ((tracklets_sha, scene_sha), read) = rayon::join(
        || rayon::join(|| tracklet_reader.sha256_hex(), || scene_reader.sha256_hex()),
        || -> anyhow::Result<_> {
            let s = read_scene(&scene_reader)?;
            let identities: Vec<CrossCameraIdentity> = records(&scene_reader, SCENE_TOPICS[5])?;
            Ok((s, identities))
        },
    );
    reading_done(&mut [&mut scene_reader], reading, ui);
    let (s, identities) = read?;
    let (tracklets_sha, scene_sha) = (tracklets_sha?, scene_sha?);
    expect_made_from(
        &args.tracklets,
        tracklets_provenance.as_ref(),
        scene,
        &scene_sha,
        args.force_mismatch,
        ui,
    )?;
    let n = shard_files.len();
    if n > s.cameras.len() {
        anyhow::bail!(
            "score: --from-shards gives {n} files, but {} has {} cameras; expected at most one block per camera",
            scene.display(),
            s.cameras.len()
        );
    }
    let blocks = score::camera_blocks(&s.cameras, n);
    let (mut tracklets, mut reached, mut labels, mut cameras, mut speeds, mut diagnostics) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for (k, path) in shard_files.iter().enumerate() {
        let digests = [
            (args.tracklets.as_path(), tracklets_sha.as_str()),
            (scene, scene_sha.as_str()),
        ];
        let part = read_part(path, (k, n), &blocks, digests, params)?;
        tracklets.extend(part.tracklets);
        reached.extend(part.reached);
        labels.extend(part.labels);
        cameras.extend(part.cameras);
        speeds.extend(part.speeds);
        diagnostics.extend(part.diagnostics);
    }
    // The cameras whose coverage overlaps another's: their overlap candidates compare whole paths, so all
    // their tracklets are read again, whole.
    let overlapping = score::overlapping_of(&cameras, params);
    let whole = if overlapping.is_empty() {
        Vec::new()
    } else {
        apply::cameras_tracklets(&tracklet_reader, &overlapping.keys().cloned().collect())?
    };
    let tracklets = score::reduce_tracklets(tracklets, reached, &overlapping, whole);
    let input = ScoreInput {
        cameras: &s.cameras,
        tracklets: &tracklets,
        areas: &s.areas,
        area_links: &s.links,
        transits: &s.transits,
        gps: &[],
        identities: &identities,
    };
    let mut steps = ui.steps(score::LEARN_STEPS.len(), "score --learn");
    let learned = score::learn_from_blocks(&input, &cameras, speeds, &labels, &diagnostics, params, &mut |name| {
        steps.begin(name)
    });
    steps.done(ui);
    let learned = learned.map_err(|e| stage_error(args, scene, e))?;
    provenance.add_input_digest(&args.tracklets, tracklets_sha);
    provenance.add_input_digest(scene, scene_sha);
    if let Some(p) = &tracklets_provenance {
        provenance.carry_sources(p);
    }
    write_model_file(&args.out, &learned, (&s.cameras, &s.areas, &s.links), provenance, ui)?;
    Ok(Outcome::Success)
}

/// The one-line error of a learning that cannot run on its input, naming the file.
pub(super) fn stage_error(args: &Args, scene: &Path, e: score::ScoreError) -> anyhow::Error {
    match e {
        score::ScoreError::UnknownCamera { .. } | score::ScoreError::DuplicateTracklet { .. } => {
            anyhow::anyhow!("score: {}: topic /tracklets: {e}", args.tracklets.display())
        }
        score::ScoreError::NoTransits { .. } => {
            anyhow::anyhow!("score: {}: topic /scene/transits: {e}", scene.display())
        }
        score::ScoreError::Params(_) | score::ScoreError::Model(_) => anyhow::anyhow!("score: {e}"),
    }
}

/// Writes a model file: the models, their summary and the scene's cameras, areas and area links, with the
/// learning's diagnostics in `provenance`.
pub(super) fn write_model_file(
    out: &Path,
    learned: &score::Learned,
    (cameras, areas, links): (&[Camera], &[ImageArea], &[AreaLink]),
    mut provenance: Provenance,
    ui: &Ui,
) -> anyhow::Result<()> {
    for d in &learned.diagnostics {
        provenance.add_diagnostic(&d.code, d.count, d.detail.clone());
    }
    let mut w = LogWriter::create(out)?;
    super::write_models(&mut w, &learned.models)?;
    write_all(
        &mut w,
        score::MODEL_SUMMARY_TOPIC,
        std::iter::once((0, &learned.summary)),
    )?;
    write_all(&mut w, "/scene/cameras", cameras.iter().map(|c| (0, c)))?;
    write_all(&mut w, "/scene/areas", areas.iter().map(|a| (0, a)))?;
    write_all(&mut w, "/scene/area_links", links.iter().map(|l| (0, l)))?;
    let path = w.finish(&provenance)?;
    report_diagnostics(&provenance, ui);
    let s = &learned.summary;
    ui.note(&format!(
        "wrote {}: the models of {} tracklets ({} transit models, {} training tracklets of {} probe vehicles, {} cameras with overlapping coverage)",
        path.display(),
        s.tracklets,
        s.transit_models,
        s.training_tracklets,
        s.training_vehicles,
        s.overlapping_cameras.len(),
    ));
    Ok(())
}
