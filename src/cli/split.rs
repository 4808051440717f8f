//! `argus split`: a scene into shards that stages can run on apart (`--by camera`: each shard the records of
//! a block of cameras), for running past one machine; `argus merge` puts the stages' outputs together.

use crate::cli::input::{expect_kind, Kind};
use crate::cli::merge::{channels_in_order, kind_of};
use crate::cli::{Outcome, Ui};
use argus::log::provenance::SPLIT_STAGE;
use argus::log::{json_bytes, Channel, Encoded, LogReader, LogWriter, OutputFolder, Provenance, RecordKind};
use argus::scene::Camera;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
#[command(after_help = "\
--by camera: the scene's cameras (in the order of /scene/cameras) are cut into --shards blocks of \
consecutive cameras, as even as they come. Every record of a topic whose type has a camera_id (cameras, \
areas, detections, image truth, identities) goes to its camera's shard, its bytes copied as they are (the \
camera is read from them without decoding the rest); topics of no camera (GPS fixes and their map, transits, \
area links, ground truth on the ground, the scene's drawing) stay in the scene alone, which the stages that \
need the whole read (`score --scene`, `eval`). Each shard is a scene of its cameras: everything the \
per-camera stages (tracklets) read, written at zstd level 1. Writes the folder OUT_DIR whole, with \
shard-0.mcap, shard-1.mcap, ...; each shard's provenance (stage `split`) names the scene and its digest, and the stages run on a shard carry that \
name on (`sources`), so that `argus merge` of their outputs and `score --scene` know what they stand for.")]
pub struct Args {
    /// Scene file (what `argus ingest` writes).
    scene: PathBuf,
    /// How to cut the scene.
    #[arg(long, value_enum)]
    by: By,
    /// Number of shards (at most the number of cameras).
    #[arg(long, value_name = "N")]
    shards: usize,
    /// Output folder (written whole; replaced only when it is an earlier split's).
    #[arg(long, value_name = "DIR")]
    out_dir: PathBuf,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, Serialize)]
#[serde(rename_all = "lowercase")]
enum By {
    /// Blocks of consecutive cameras.
    Camera,
}

/// What a shard's provenance records as its parameters.
#[derive(Serialize)]
struct ShardParams<'a> {
    by: By,
    shards: usize,
    shard: usize,
    cameras: &'a [String],
}

/// Whether records of `kind` carry a top-level `camera_id` (by its schema): those are routed to their
/// camera's shard; records of other kinds stay in the scene alone.
fn has_camera(kind: &RecordKind) -> bool {
    let schema: serde_json::Value = serde_json::from_str(&(kind.schema_text)()).expect("argus's schemas are JSON");
    schema["properties"].get("camera_id").is_some()
}

/// The camera of a message, read from its bytes without decoding the rest.
fn camera_of<'a>(data: &'a [u8]) -> Result<Option<std::borrow::Cow<'a, str>>, json_bytes::NotJson> {
    match json_bytes::field(data, "camera_id")? {
        Some(value) => json_bytes::string(value),
        None => Ok(None),
    }
}

/// The file name of shard `k`.
pub fn shard_name(k: usize) -> String {
    format!("shard-{k}.mcap")
}

/// Whether `dir` holds only what a split writes (so that a later split may replace it).
fn earlier_split(dir: &std::path::Path) -> bool {
    std::fs::read_dir(dir).is_ok_and(|entries| {
        entries.flatten().all(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            name.starts_with("shard-") && name.ends_with(".mcap")
        })
    })
}

pub fn run(args: Args, ui: &Ui) -> anyhow::Result<Outcome> {
    let reader = LogReader::open(&args.scene)?;
    expect_kind(&reader, "split", Kind::Scene)?;
    let sha256 = reader.sha256_hex()?;
    let cameras: Vec<Camera> = crate::cli::input::records(&reader, "/scene/cameras")?;
    if cameras.is_empty() {
        anyhow::bail!(
            "split: {}: topic /scene/cameras has no argus.Camera records; expected the scene's cameras",
            args.scene.display()
        );
    }
    if args.shards == 0 || args.shards > cameras.len() {
        anyhow::bail!(
            "split: --shards {}: expected 1 to {} (the scene's cameras)",
            args.shards,
            cameras.len()
        );
    }
    // Camera i goes to shard i·N/C: blocks of consecutive cameras whose sizes differ by at most one.
    let shard_of: BTreeMap<&str, usize> = cameras
        .iter()
        .enumerate()
        .map(|(i, c)| (c.camera_id.as_str(), i * args.shards / cameras.len()))
        .collect();
    let mut names: Vec<Vec<String>> = vec![Vec::new(); args.shards];
    for c in &cameras {
        names[shard_of[c.camera_id.as_str()]].push(c.camera_id.clone());
    }

    let folder = OutputFolder::replacing(&args.out_dir, std::slice::from_ref(&args.scene), earlier_split)?;
    let mut writers: Vec<LogWriter> = (0..args.shards)
        .map(|k| LogWriter::create_shard(&folder.path().join(shard_name(k))))
        .collect::<Result<_, _>>()?;
    let kinds = argus::record_kinds();
    let mut counts = vec![0u64; args.shards];
    let mut left: Vec<String> = Vec::new();
    for c in channels_in_order(&reader) {
        let kind = kind_of(reader.path(), &c, &kinds)?;
        if !has_camera(kind) {
            left.push(c.topic.clone());
            continue;
        }
        let mut channels: Vec<Option<Channel<Encoded>>> = (0..args.shards).map(|_| None).collect();
        for m in reader.raw_messages(Some(&[c.topic.as_str()]))? {
            let m = m?;
            let at = || {
                format!(
                    "{}: topic {}, message at {} ns",
                    args.scene.display(),
                    c.topic,
                    m.log_time_ns
                )
            };
            let camera = camera_of(&m.data).map_err(|e| anyhow::anyhow!("{}: field camera_id: {e}", at()))?;
            let Some(id) = camera else {
                anyhow::bail!(
                    "{}: no camera_id; expected the camera of a {} record",
                    at(),
                    c.schema_name
                );
            };
            let k = *shard_of
                .get(id.as_ref())
                .ok_or_else(|| anyhow::anyhow!("{}: camera_id {id:?} is not a camera of /scene/cameras", at()))?;
            let channel = match &mut channels[k] {
                Some(channel) => channel,
                slot => slot.insert(writers[k].channel_of(&c.topic, kind)?),
            };
            writers[k].write_json(channel, m.log_time_ns, &m.data)?;
            counts[k] += 1;
        }
    }
    for (k, w) in writers.into_iter().enumerate() {
        let params = ShardParams {
            by: args.by,
            shards: args.shards,
            shard: k,
            cameras: &names[k],
        };
        let mut provenance = Provenance::new(SPLIT_STAGE, &params);
        provenance.add_input_digest(&args.scene, sha256.clone());
        w.finish(&provenance)?;
    }
    let path = folder.finish()?;
    ui.note(&format!(
        "wrote {}: {} shards of {} cameras by camera, {} to {} messages each; {}",
        path.display(),
        args.shards,
        cameras.len(),
        counts.iter().min().expect("at least one shard"),
        counts.iter().max().expect("at least one shard"),
        if left.is_empty() {
            "every record has a camera".to_string()
        } else {
            format!("topics of no camera stay in the scene ({})", left.join(", "))
        }
    ));
    Ok(Outcome::Success)
}
