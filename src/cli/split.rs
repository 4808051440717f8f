//! `argus split`: a scene into shards that stages can run on apart (`--by camera`: each shard the records of
//! a block of cameras), for running past one machine; `argus merge` puts the stages' outputs together.

use crate::cli::camera_shards::{By, CameraShards, Written};
use crate::cli::input::{expect_kind, Kind};
use crate::cli::merge::{channels_in_order, kind_of};
use crate::cli::{Outcome, Ui};
use argus::log::LogReader;
use argus::scene::Camera;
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
name on (`sources`), so that `argus merge` of their outputs and `score --scene` know what they stand for. \
`argus ingest nocross --shards N --out-dir DIR` writes the same shards while it writes the scene.")]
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

pub fn run(args: Args, ui: &Ui) -> anyhow::Result<Outcome> {
    // By camera is the one way to cut a scene so far.
    let By::Camera = args.by;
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
    let mut shards = CameraShards::create(
        "split",
        &args.out_dir,
        std::slice::from_ref(&args.scene),
        &cameras,
        args.shards,
    )?;
    let kinds = argus::record_kinds();
    let mut left: Vec<String> = Vec::new();
    for c in channels_in_order(&reader) {
        let kind = kind_of(reader.path(), &c, &kinds)?;
        let Some(mut topic) = shards.topic(&c.topic, *kind) else {
            left.push(c.topic.clone());
            continue;
        };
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
            shards.write_json(&mut topic, m.log_time_ns, &m.data, at)?;
        }
    }
    let Written { dir: path, counts } = shards.finish(&args.scene, &sha256)?;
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
