//! `argus ingest FORMAT`: raw annotations into `scene.mcap` (with `ingest nocross --shards`, also its camera shards).

pub(crate) mod cityflow;
mod cvml;
mod mot;
mod nocross;
mod wildtrack;

use crate::cli::camera_shards::{CameraShards, TopicShards, Written};
use crate::cli::{Outcome, Ui};
use argus::ingest::Scene;
use argus::log::{Channel, LogWriter, Provenance, Record, RecordKind};
use argus::scene::Camera;
use sha2::{Digest, Sha256};
use std::io::Read;
use std::path::{Path, PathBuf};

#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    format: Format,
}

#[derive(Debug, clap::Subcommand)]
enum Format {
    /// MOTChallenge text files (ground truth and/or tracker results) of one sequence.
    Mot(mot::Args),
    /// NOCrossCamera-style files (detections, areas, GPS, identities; what `argus synth town` writes).
    Nocross(nocross::Args),
    /// CVML XML ground truth (PETS 2009, CAVIAR) with Tsai calibrations.
    Cvml(cvml::Args),
    /// A CityFlow / AI City Challenge scenario: camera folders with calibration.txt, det/*.txt and
    /// gt/gt.txt, and the cameras' start times (cam_timestamp) and frame counts (cam_framenum).
    Cityflow(cityflow::Args),
    /// The WILDTRACK data set: per-frame JSON (ground grid positions, boxes in 7 views) and OpenCV calibrations.
    Wildtrack(wildtrack::Args),
}

pub fn run(args: Args, ui: &Ui) -> anyhow::Result<Outcome> {
    match args.format {
        Format::Mot(a) => mot::run(a, ui),
        Format::Nocross(a) => nocross::run(a, ui),
        Format::Cvml(a) => cvml::run(a, ui),
        Format::Wildtrack(a) => wildtrack::run(a, ui),
        Format::Cityflow(a) => cityflow::run(a, ui),
    }
}

/// Writes a scene's records to their channels, then the provenance; says on stderr what was dropped.
pub fn write_scene(out: &Path, scene: &Scene, provenance: &Provenance, ui: &Ui) -> anyhow::Result<()> {
    let mut w = LogWriter::create(out)?;
    write_all(&mut w, "/scene/cameras", scene.cameras.iter().map(|c| (0, c)))?;
    write_all(
        &mut w,
        "/scene/image_truth",
        scene.image_truth.iter().map(|r| (r.t_ns, r)),
    )?;
    write_all(&mut w, "/scene/truth", scene.ground_truth.iter().map(|r| (r.t_ns, r)))?;
    write_all(
        &mut w,
        "/scene/detections",
        scene.detections.iter().map(|r| (r.t_ns, r)),
    )?;
    write_all(&mut w, "/viz/scene", scene.viz.iter().map(|(t, u)| (*t, u)))?;
    let path = w.finish(provenance)?;
    report_diagnostics(provenance, ui);
    ui.note(&format!(
        "wrote {}: {} cameras, {} image truth boxes, {} ground positions, {} detections",
        path.display(),
        scene.cameras.len(),
        scene.image_truth.len(),
        scene.ground_truth.len(),
        scene.detections.len()
    ));
    Ok(())
}

/// Prints what a stage dropped or repaired (the same counts are in the output's provenance).
pub fn report_diagnostics(provenance: &Provenance, ui: &Ui) {
    for d in &provenance.diagnostics {
        ui.note(&format!("warning: {} × {}: {}", d.count, d.code, d.detail));
    }
}

/// Writes timed records of one type to one topic; an empty list makes no channel.
pub fn write_all<'a, T: Record + 'a>(
    w: &mut LogWriter,
    topic: &str,
    records: impl IntoIterator<Item = (u64, &'a T)>,
) -> anyhow::Result<()> {
    let mut records = records.into_iter().peekable();
    if records.peek().is_none() {
        return Ok(());
    }
    let mut channel = w.channel::<T>(topic)?;
    for (t, r) in records {
        w.write(&mut channel, t, r)?;
    }
    Ok(())
}

/// Where the camera shards of an ingest go (`--shards N --out-dir DIR`).
pub struct ShardsOut<'a> {
    pub shards: usize,
    pub out_dir: &'a Path,
}

/// The scene being written and, with `--shards`, its camera shards beside it: every record goes to the
/// scene, and a record of a type with a camera also to its camera's shard, the same bytes, so that the shards
/// are the files `argus split --by camera` of the scene writes.
pub struct SceneOut {
    out: PathBuf,
    scene: LogWriter,
    shards: Option<CameraShards>,
    buffer: Vec<u8>,
}

/// A channel of the scene and, for a type with a camera, its channels in the shards.
pub struct SceneChannel<T> {
    scene: Channel<T>,
    shards: Option<TopicShards>,
}

impl SceneOut {
    /// Starts the scene file `out`, and the shards of `cameras` (the scene's `/scene/cameras`, in order)
    /// when `shards` is given; `inputs` are the raw files, which the shards' folder must not replace.
    pub fn create(
        command: &str,
        out: &Path,
        shards: Option<ShardsOut>,
        cameras: &[Camera],
        inputs: &[PathBuf],
    ) -> anyhow::Result<Self> {
        let shards = match shards {
            None => None,
            Some(s) => {
                let inside = |dir: &Path| {
                    let parent = out
                        .parent()
                        .filter(|p| !p.as_os_str().is_empty())
                        .unwrap_or(Path::new("."));
                    match (parent.canonicalize(), dir.canonicalize()) {
                        (Ok(p), Ok(d)) => p.starts_with(d),
                        _ => out.starts_with(dir),
                    }
                };
                if inside(s.out_dir) {
                    anyhow::bail!(
                        "{command}: -o {} is inside --out-dir {}; expected the scene beside the shards' folder, \
                         which is written whole",
                        out.display(),
                        s.out_dir.display()
                    );
                }
                Some(CameraShards::create(command, s.out_dir, inputs, cameras, s.shards)?)
            }
        };
        Ok(SceneOut {
            out: out.to_path_buf(),
            scene: LogWriter::create(out)?,
            shards,
            buffer: Vec::new(),
        })
    }

    /// Adds the channel `topic` carrying `T` to the scene (and to the shards, as their records come).
    pub fn channel<T: Record>(&mut self, topic: &str) -> anyhow::Result<SceneChannel<T>> {
        Ok(SceneChannel {
            scene: self.scene.channel(topic)?,
            shards: self.shards.as_ref().and_then(|s| s.topic(topic, RecordKind::of::<T>())),
        })
    }

    /// Writes one record at `log_time_ns` to the scene and, if its type has a camera, to its camera's shard.
    pub fn write<T: Record>(
        &mut self,
        channel: &mut SceneChannel<T>,
        log_time_ns: u64,
        record: &T,
    ) -> anyhow::Result<()> {
        // The scene's writer checks the record (no NaN or infinity) and encodes it; the shard gets the same
        // encoding.
        self.scene.write(&mut channel.scene, log_time_ns, record)?;
        if let (Some(shards), Some(topic)) = (&mut self.shards, &mut channel.shards) {
            self.buffer.clear();
            serde_json::to_writer(&mut self.buffer, record).expect("records serialise to JSON into memory");
            let at = || {
                format!(
                    "{}: topic {}, record at {log_time_ns} ns",
                    self.out.display(),
                    channel.scene.topic()
                )
            };
            shards.write_json(topic, log_time_ns, &self.buffer, at)?;
        }
        Ok(())
    }

    /// Completes the scene with its provenance and renames it into place; then the shards, whose provenance
    /// names the scene and its digest, and their folder. Returns the scene's path and, with shards, their
    /// folder and counts. A failure of the shards removes the scene, so that the
    /// command leaves neither.
    pub fn finish(self, provenance: &Provenance) -> anyhow::Result<(PathBuf, Option<Written>)> {
        let path = self.scene.finish(provenance)?;
        let Some(shards) = self.shards else {
            return Ok((path, None));
        };
        let done = file_sha256(&path).and_then(|sha256| shards.finish(&path, &sha256));
        match done {
            Ok(shards) => Ok((path, Some(shards))),
            Err(e) => {
                let _ = std::fs::remove_file(&path);
                Err(e)
            }
        }
    }
}

/// The SHA-256 of a file, read a block at a time (a scene may not fit in memory).
fn file_sha256(path: &Path) -> anyhow::Result<String> {
    use anyhow::Context;
    let mut file = std::fs::File::open(path).with_context(|| format!("reading {}", path.display()))?;
    let mut hasher = Sha256::new();
    let mut block = vec![0u8; 1 << 20];
    loop {
        let n = file
            .read(&mut block)
            .with_context(|| format!("reading {}", path.display()))?;
        if n == 0 {
            break;
        }
        hasher.update(&block[..n]);
    }
    Ok(hasher.finalize().iter().map(|b| format!("{b:02x}")).collect())
}
