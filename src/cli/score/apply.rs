//! `argus score --model MODEL --shards N --shard K`: a model file applied to the candidates from one block of
//! cameras, reading only the tracklets of the block's neighbourhood (an apply shard for `argus merge`).

use super::{note_written, open_tracklets, shard_provenance, Args};
use crate::cli::ingest::{report_diagnostics, write_all};
use crate::cli::input::{reading_done, reading_shown, records};
use crate::cli::{Outcome, Ui};
use argus::log::{json_bytes, LogReader, LogWriter, Provenance};
use argus::scene::traffic::{AreaLink, ImageArea};
use argus::scene::Camera;
use argus::score::{self, ApplyInput, ApplyParams, Learned, ModelSummary, Models, ScoreParams};
use argus::tracklets::Tracklet;
use std::collections::BTreeSet;
use std::path::Path;

pub fn run(
    args: &Args,
    model: &Path,
    params: &ScoreParams,
    config: Option<(&Path, &[u8])>,
    ui: &Ui,
) -> anyhow::Result<Outcome> {
    let model_reader = LogReader::open(model)?;
    let model_provenance = model_reader
        .provenance()?
        .filter(|p| p.stage == score::LEARN_STAGE)
        .ok_or_else(|| {
            anyhow::anyhow!(
                "score: {}: not a model file; expected what `argus score --learn` writes (stage `{}` in its provenance)",
                model.display(),
                score::LEARN_STAGE
            )
        })?;
    expect_same_params(model, &model_provenance, params)?;

    let (mut tracklet_reader, tracklets_provenance) = open_tracklets(args)?;
    let (tracklets_sha, model_sha) = rayon::join(|| tracklet_reader.sha256_hex(), || model_reader.sha256_hex());
    let (tracklets_sha, model_sha) = (tracklets_sha?, model_sha?);
    if !model_provenance.inputs.iter().any(|i| i.sha256 == tracklets_sha) {
        let inputs: Vec<&str> = model_provenance.inputs.iter().map(|i| i.name.as_str()).collect();
        anyhow::bail!(
            "score: {}: learned from other tracklets (its inputs [{}], none with {}'s content, SHA-256 {}); expected the model file `score --learn` wrote for these tracklets",
            model.display(),
            inputs.join(", "),
            args.tracklets.display(),
            &tracklets_sha[..12]
        );
    }

    let learned = read_model(&model_reader)?;
    let cameras: Vec<Camera> = records(&model_reader, "/scene/cameras")?;
    let areas: Vec<ImageArea> = records(&model_reader, "/scene/areas")?;
    let area_links: Vec<AreaLink> = records(&model_reader, "/scene/area_links")?;
    let (shards, shard) = (args.shards.unwrap_or(1), args.shard.unwrap_or(0));
    if shards == 0 || shards > cameras.len() {
        anyhow::bail!(
            "score: --shards {shards}: {} has {} cameras; expected 1 to {} blocks, each naming a camera",
            model.display(),
            cameras.len(),
            cameras.len()
        );
    }
    if shard >= shards {
        anyhow::bail!(
            "score: --shard {shard} names no block of --shards {shards}; expected 0 to {}",
            shards - 1
        );
    }
    let blocks = score::camera_blocks(&cameras, shards);
    let block: Vec<&str> = blocks[shard].iter().map(String::as_str).collect();
    let wanted: BTreeSet<String> = score::neighbourhood(&block, &learned.models, &learned.summary)
        .into_iter()
        .collect();
    let reading = reading_shown(&mut [(&mut tracklet_reader, &["/tracklets"])], "score: reading", ui);
    let tracklets = cameras_tracklets(&tracklet_reader, &wanted);
    reading_done(&mut [&mut tracklet_reader], reading, ui);
    let tracklets = tracklets?;

    let input = ApplyInput {
        cameras: &cameras,
        tracklets: &tracklets,
        areas: &areas,
        area_links: &area_links,
    };
    let mut steps = ui.steps(score::APPLY_STEPS.len(), "score --model");
    let out = score::apply_reporting(&input, &block, &learned, params, &mut |name| steps.begin(name));
    steps.done(ui);
    let out = out.map_err(|e| anyhow::anyhow!("score: {}: {e}", model.display()))?;

    let apply_params = ApplyParams {
        shard,
        shards,
        cameras: blocks[shard].clone(),
        score: params.clone(),
    };
    let provenance = shard_provenance(
        Provenance::new(score::APPLY_STAGE, &apply_params),
        config,
        [(&args.tracklets, tracklets_sha), (model, model_sha)],
        tracklets_provenance.as_ref(),
        &out.diagnostics,
    );
    // A shard, for merge to read: at the shards' zstd level, as split's and the tracklets of a shard are.
    let mut w = LogWriter::create_shard(&args.out)?;
    write_all(
        &mut w,
        "/score/tracklets",
        out.tracklets.iter().map(|t| (t.start_ns, t)),
    )?;
    write_all(&mut w, "/score/links", out.links.iter().map(|l| (0, l)))?;
    write_all(&mut w, "/score/summary", std::iter::once((0, &out.summary)))?;
    let path = w.finish(&provenance)?;
    report_diagnostics(&provenance, ui);
    ui.note(&format!(
        "block {shard} of {shards}: cameras {} to {}, reading the tracklets of {} of {} cameras ({} tracklets)",
        block[0],
        block[block.len() - 1],
        wanted.len(),
        cameras.len(),
        tracklets.len()
    ));
    note_written(&path, &out.summary, ui);
    Ok(Outcome::Success)
}

/// Refuses a model learned with other parameters than this run resolves (defaults, --config, flags).
fn expect_same_params(model: &Path, provenance: &Provenance, params: &ScoreParams) -> anyhow::Result<()> {
    let mine = serde_json::to_value(params).expect("parameters serialise");
    if mine == provenance.params {
        return Ok(());
    }
    let (empty_a, empty_b) = (serde_json::Map::new(), serde_json::Map::new());
    let theirs = provenance.params.as_object().unwrap_or(&empty_a);
    let ours = mine.as_object().unwrap_or(&empty_b);
    let keys: BTreeSet<&String> = theirs.keys().chain(ours.keys()).collect();
    let show = |v: Option<&serde_json::Value>| v.map_or("(absent)".to_string(), |v| v.to_string());
    let key = keys
        .into_iter()
        .find(|k| theirs.get(*k) != ours.get(*k))
        .map_or_else(|| "params".to_string(), |k| k.clone());
    anyhow::bail!(
        "score: {}: learned with {key} = {}, but this run has {key} = {}; expected the parameters of `score --learn` (the same flags and --config)",
        model.display(),
        show(theirs.get(&key)),
        show(ours.get(&key)),
    )
}

/// The models and their summary of a model file (as `score --learn` wrote them; the training labels and the
/// learning's diagnostics are not in it: an apply needs neither).
pub(crate) fn read_model(reader: &LogReader) -> anyhow::Result<Learned> {
    let path = reader.path().display();
    let summaries: Vec<ModelSummary> = records(reader, score::MODEL_SUMMARY_TOPIC)?;
    let [summary] = <[ModelSummary; 1]>::try_from(summaries).map_err(|s| {
        anyhow::anyhow!(
            "{path}: topic {} has {} records; expected one argus.ModelSummary (a model file of `score --learn`)",
            score::MODEL_SUMMARY_TOPIC,
            s.len()
        )
    })?;
    Ok(Learned {
        models: Models {
            transits: records(reader, "/score/models/transits")?,
            classes: records(reader, "/score/models/classes")?,
            sizes: records(reader, "/score/models/sizes")?,
            colours: records(reader, "/score/models/colour")?,
            links: records(reader, "/score/models/links")?,
            ends: records(reader, "/score/models/ends")?,
        },
        summary,
        training: Default::default(),
        diagnostics: Vec::new(),
    })
}

/// The tracklets of the cameras `wanted`, decoded in parallel; the others' are skipped by their camera,
/// read from the bytes.
pub(super) fn cameras_tracklets(reader: &LogReader, wanted: &BTreeSet<String>) -> anyhow::Result<Vec<Tracklet>> {
    let decoded = reader.read_all_as::<Tracklet, Option<Tracklet>>("/tracklets", |data| {
        let camera = json_bytes::field(data, "camera_id")
            .and_then(|v| v.map_or(Ok(None), json_bytes::string))
            .map_err(|e| ("/camera_id".to_string(), e.to_string()))?;
        match camera {
            Some(c) if !wanted.contains(c.as_ref()) => Ok(None),
            _ => argus::log::reader::decode::<Tracklet>(data).map(Some),
        }
    })?;
    Ok(decoded.into_iter().filter_map(|s| s.record).collect())
}
