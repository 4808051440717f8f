//! Camera shards of a scene, as `argus split --by camera` writes them and `argus ingest --shards` writes them
//! alike: which camera goes to which shard, the shards' channels and their provenance (stage `split`, naming
//! the scene and its digest), so that both commands give the same bytes.

use argus::log::provenance::SPLIT_STAGE;
use argus::log::{json_bytes, Channel, Encoded, LogWriter, OutputFolder, Provenance, RecordKind};
use argus::scene::Camera;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// How a scene is cut (`split --by`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum By {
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

/// The file name of shard `k`.
pub fn shard_name(k: usize) -> String {
    format!("shard-{k}.mcap")
}

/// Whether `dir` holds only what a split writes (so that a later split may replace it).
fn earlier_split(dir: &Path) -> bool {
    std::fs::read_dir(dir).is_ok_and(|entries| {
        entries.flatten().all(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            name.starts_with("shard-") && name.ends_with(".mcap")
        })
    })
}

/// Whether records of `kind` carry a top-level `camera_id` (by its schema): those are routed to their
/// camera's shard; records of other kinds stay in the scene alone.
pub fn has_camera(kind: &RecordKind) -> bool {
    let schema: serde_json::Value = serde_json::from_str(&(kind.schema_text)()).expect("argus's schemas are JSON");
    schema["properties"].get("camera_id").is_some()
}

/// One topic's channels in the shards, each made when the topic's first record of that shard comes (so that
/// a shard without the topic's records has no channel of it).
pub struct TopicShards {
    topic: String,
    kind: RecordKind,
    channels: Vec<Option<Channel<Encoded>>>,
}

/// The shards' folder once in place, and the number of records in each shard.
pub struct Written {
    pub dir: PathBuf,
    pub counts: Vec<u64>,
}

/// The shard files being written into their folder, which appears whole on [`CameraShards::finish`].
pub struct CameraShards {
    folder: OutputFolder,
    shard_of: BTreeMap<String, usize>,
    names: Vec<Vec<String>>,
    writers: Vec<LogWriter>,
    counts: Vec<u64>,
}

impl CameraShards {
    /// Starts `shards` camera shards of a scene with `cameras` (in the order of `/scene/cameras`) in the
    /// folder `out_dir`, which replaces only an earlier split's. Camera i goes to shard i·N/C: blocks of
    /// consecutive cameras whose sizes differ by at most one. `command` names the command in errors.
    pub fn create(
        command: &str,
        out_dir: &Path,
        inputs: &[PathBuf],
        cameras: &[Camera],
        shards: usize,
    ) -> anyhow::Result<Self> {
        if shards == 0 || shards > cameras.len() {
            anyhow::bail!(
                "{command}: --shards {shards}: expected 1 to {} (the scene's cameras)",
                cameras.len()
            );
        }
        let shard_of: BTreeMap<String, usize> = cameras
            .iter()
            .enumerate()
            .map(|(i, c)| (c.camera_id.clone(), i * shards / cameras.len()))
            .collect();
        let mut names: Vec<Vec<String>> = vec![Vec::new(); shards];
        for c in cameras {
            names[shard_of[&c.camera_id]].push(c.camera_id.clone());
        }
        let folder = OutputFolder::replacing(out_dir, inputs, earlier_split)?;
        let writers = (0..shards)
            .map(|k| LogWriter::create_shard(&folder.path().join(shard_name(k))))
            .collect::<Result<_, _>>()?;
        Ok(CameraShards {
            folder,
            shard_of,
            names,
            writers,
            counts: vec![0; shards],
        })
    }

    /// The shards' channels of `topic`, or `None` when records of `kind` have no camera (the topic stays in
    /// the scene alone).
    pub fn topic(&self, topic: &str, kind: RecordKind) -> Option<TopicShards> {
        has_camera(&kind).then(|| TopicShards {
            topic: topic.to_string(),
            kind,
            channels: (0..self.writers.len()).map(|_| None).collect(),
        })
    }

    /// Writes one encoded record of `topic` to its camera's shard, the camera read from its bytes without
    /// decoding the rest; `at` names the record in errors.
    pub fn write_json(
        &mut self,
        topic: &mut TopicShards,
        log_time_ns: u64,
        data: &[u8],
        at: impl Fn() -> String,
    ) -> anyhow::Result<()> {
        let camera = match json_bytes::field(data, "camera_id") {
            Ok(Some(value)) => json_bytes::string(value),
            Ok(None) => Ok(None),
            Err(e) => Err(e),
        }
        .map_err(|e| anyhow::anyhow!("{}: field camera_id: {e}", at()))?;
        let Some(id) = camera else {
            anyhow::bail!(
                "{}: no camera_id; expected the camera of a {} record",
                at(),
                topic.kind.schema_name
            );
        };
        let k = *self
            .shard_of
            .get(id.as_ref())
            .ok_or_else(|| anyhow::anyhow!("{}: camera_id {id:?} is not a camera of /scene/cameras", at()))?;
        let channel = match &mut topic.channels[k] {
            Some(channel) => channel,
            slot => slot.insert(self.writers[k].channel_of(&topic.topic, &topic.kind)?),
        };
        self.writers[k].write_json(channel, log_time_ns, data)?;
        self.counts[k] += 1;
        Ok(())
    }

    /// Completes every shard, each with its provenance (stage `split`: how it was cut, its cameras, and the
    /// scene by name and `sha256` digest), and renames the folder into place.
    pub fn finish(self, scene: &Path, sha256: &str) -> anyhow::Result<Written> {
        let shards = self.writers.len();
        for (k, w) in self.writers.into_iter().enumerate() {
            let params = ShardParams {
                by: By::Camera,
                shards,
                shard: k,
                cameras: &self.names[k],
            };
            let mut provenance = Provenance::new(SPLIT_STAGE, &params);
            provenance.add_input_digest(scene, sha256.to_string());
            w.finish(&provenance)?;
        }
        Ok(Written {
            dir: self.folder.finish()?,
            counts: self.counts,
        })
    }
}
