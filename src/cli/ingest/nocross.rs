//! `argus ingest nocross`: NOCrossCamera-style raw files (cameras, areas, detections, GPS, identities) into a
//! scene. The detections and GPS files are streamed: read, validated and written record by record.

use crate::cli::camera_shards::Written;
use crate::cli::ingest::{report_diagnostics, SceneOut, ShardsOut};
use crate::cli::input::read_config;
use crate::cli::input::read_input;
use crate::cli::{Outcome, Ui};
use anyhow::Context;
use argus::config;
use argus::ingest::nocross::{self, Areas, DetectionOptions, DetectionReader, GpsReader, NocrossParams};
use argus::ingest::outside::OutsideImage;
use argus::log::provenance::Provenance;
use argus::log::Record;
use argus::scene::traffic::{self, TransitTracker};
use argus::scene::viz::camera_entity;
use argus::viz::{SceneUpdate, Time};
use sha2::{Digest, Sha256};
use std::io::Read;
use std::path::{Path, PathBuf};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Folder with cameras.json, detections.csv and, where present, areas.json, gps.csv and identities.csv
    /// (what `argus synth town` writes). The file flags below override single files.
    #[arg(long, value_name = "DIR")]
    dir: Option<PathBuf>,
    /// Calibrations and the world's geographic origin [default: DIR/cameras.json].
    #[arg(long, value_name = "FILE")]
    cameras: Option<PathBuf>,
    /// Detections CSV [default: DIR/detections.csv].
    #[arg(long, value_name = "FILE")]
    detections: Option<PathBuf>,
    /// Enter/exit areas, their correspondences and geographic areas [default: DIR/areas.json, if present].
    #[arg(long, value_name = "FILE")]
    areas: Option<PathBuf>,
    /// GPS fixes of probe vehicles [default: DIR/gps.csv, if present].
    #[arg(long, value_name = "FILE")]
    gps: Option<PathBuf>,
    /// Ground-truth identities across cameras [default: DIR/identities.csv, if present].
    #[arg(long, value_name = "FILE")]
    identities: Option<PathBuf>,
    /// Output scene file.
    #[arg(short, long)]
    out: PathBuf,
    /// TOML file of parameters (outside_image, gps_max_gap_s, footprint_range_m); flags override it.
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Detection boxes reaching outside their image: clip them to it (a box wholly outside is dropped), reject
    /// the input, or keep them as they are; clipped, dropped and kept boxes are counted in the provenance
    /// [default: clip].
    #[arg(long, value_enum, value_name = "POLICY")]
    outside_image: Option<OutsideImage>,
    /// GPS fixes further apart than this are not interpolated, seconds [default: 5].
    #[arg(long, value_name = "S")]
    gps_max_gap_s: Option<f64>,
    /// Also write the scene's camera shards, N blocks of consecutive cameras, into --out-dir while the scene is
    /// written: the files `argus split SCENE --by camera --shards N` would write (see `argus split --help`),
    /// without reading the scene again [default: no shards].
    #[arg(long, value_name = "N", requires = "out_dir")]
    shards: Option<usize>,
    /// Folder of the camera shards (with --shards): shard-0.mcap, shard-1.mcap, ..., written whole, replacing
    /// only an earlier split's.
    #[arg(long, value_name = "DIR", requires = "shards")]
    out_dir: Option<PathBuf>,
}

/// Which file to read for one input: the explicit flag, else the folder's file (if `optional`, only when it
/// exists).
fn pick(
    explicit: &Option<PathBuf>,
    dir: &Option<PathBuf>,
    name: &str,
    optional: bool,
) -> anyhow::Result<Option<PathBuf>> {
    if let Some(p) = explicit {
        return Ok(Some(p.clone()));
    }
    match dir {
        Some(d) if !optional || d.join(name).exists() => Ok(Some(d.join(name))),
        Some(_) => Ok(None),
        None if optional => Ok(None),
        None => anyhow::bail!(
            "ingest nocross: give --dir or --{}",
            name.split('.').next().unwrap_or(name)
        ),
    }
}

/// A reader that digests what passes through it, for the provenance of a streamed input.
struct Digesting<R> {
    inner: R,
    hasher: Sha256,
}

impl<R: Read> Read for Digesting<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        self.hasher.update(&buf[..n]);
        Ok(n)
    }
}

/// Opens a streamed input; returns its name (without folder) and the digesting reader.
fn open_streamed(path: &Path) -> anyhow::Result<(String, Digesting<std::io::BufReader<std::fs::File>>)> {
    let file = std::fs::File::open(path).with_context(|| format!("reading {}", path.display()))?;
    let name = path
        .file_name()
        .map_or_else(|| path.display().to_string(), |n| n.to_string_lossy().into_owned());
    let reader = Digesting {
        inner: std::io::BufReader::with_capacity(1 << 16, file),
        hasher: Sha256::new(),
    };
    Ok((name, reader))
}

fn finish_streamed<R>(provenance: &mut Provenance, path: &Path, reader: Digesting<R>) {
    let sha256 = reader.hasher.finalize().iter().map(|b| format!("{b:02x}")).collect();
    provenance.add_input_digest(path, sha256);
}

pub fn run(args: Args, ui: &Ui) -> anyhow::Result<Outcome> {
    let file = read_config(args.config.as_deref())?;
    let flags = argus::flags! {
        "outside_image" => args.outside_image,
        "gps_max_gap_s" => args.gps_max_gap_s,
    }?;
    let params: NocrossParams = config::resolve(file.as_ref().map(|(n, t)| (n.as_str(), t.as_str())), flags)?;
    params.validate().map_err(|e| anyhow::anyhow!("ingest nocross: {e}"))?;
    let cameras_path = pick(&args.cameras, &args.dir, "cameras.json", false)?.expect("required");
    let detections_path = pick(&args.detections, &args.dir, "detections.csv", false)?.expect("required");
    let areas_path = pick(&args.areas, &args.dir, "areas.json", true)?;
    let gps_path = pick(&args.gps, &args.dir, "gps.csv", true)?;
    let identities_path = pick(&args.identities, &args.dir, "identities.csv", true)?;

    let mut provenance = Provenance::new("ingest nocross", &params);
    if let Some((name, text)) = &file {
        provenance.add_input(Path::new(name), text.as_bytes());
    }
    let input = read_input(&cameras_path, &mut provenance)?;
    let cameras = nocross::parse_cameras(&input.name, &input.text)?;
    let areas = match &areas_path {
        Some(path) => {
            let input = read_input(path, &mut provenance)?;
            nocross::parse_areas(&input.name, &input.text, &cameras)?
        }
        None => Areas {
            areas: Vec::new(),
            links: Vec::new(),
            geo_areas: Vec::new(),
        },
    };
    let identities = match &identities_path {
        Some(path) => {
            let input = read_input(path, &mut provenance)?;
            nocross::parse_identities(&input.name, input.text.as_bytes(), &cameras.cameras)?
        }
        None => Vec::new(),
    };

    let inputs: Vec<PathBuf> = [Some(&cameras_path), Some(&detections_path)]
        .into_iter()
        .chain([areas_path.as_ref(), gps_path.as_ref(), identities_path.as_ref()])
        .flatten()
        .cloned()
        .collect();
    let shards = args
        .shards
        .zip(args.out_dir.as_deref())
        .map(|(shards, out_dir)| ShardsOut { shards, out_dir });
    let mut w = SceneOut::create("ingest nocross", &args.out, shards, &cameras.cameras, &inputs)?;
    write_static(&mut w, "/scene/cameras", &cameras.cameras)?;
    write_static(&mut w, "/scene/areas", &areas.areas)?;
    write_static(&mut w, "/scene/area_links", &areas.links)?;
    write_static(&mut w, "/scene/geo_areas", &areas.geo_areas)?;
    write_static(&mut w, "/scene/identities", &identities)?;
    let mut scene = SceneUpdate::default();
    scene.entities.extend(
        cameras
            .cameras
            .iter()
            .map(|c| camera_entity(c, Time::ZERO, params.footprint_range_m)),
    );
    scene
        .entities
        .extend(traffic::area_entities(&areas.geo_areas, &areas.areas, Time::ZERO));
    write_static(&mut w, "/viz/scene", &[scene])?;

    // GPS: fixes, their map view and the transit events they give, fix by fix.
    let (mut fixes, mut vehicles, mut transits) = (0u64, 0usize, 0u64);
    if let Some(path) = &gps_path {
        let (name, reader) = open_streamed(path)?;
        let mut gps = GpsReader::new(&name, reader, cameras.world_origin);
        let mut fix_channel = w.channel("/scene/gps")?;
        let mut map_channel = w.channel("/viz/gps")?;
        let mut transit_channel = w.channel("/scene/transits")?;
        let max_gap_ns = (params.gps_max_gap_s * 1e9).round() as u64;
        let mut tracker = TransitTracker::new(areas.geo_areas.clone(), max_gap_ns);
        let mut events = Vec::new();
        for fix in gps.by_ref() {
            let fix = fix?;
            w.write(&mut fix_channel, fix.t_ns, &fix)?;
            w.write(&mut map_channel, fix.t_ns, &traffic::location_fix(&fix))?;
            events.clear();
            tracker.push(&fix, &mut events);
            for e in &events {
                w.write(&mut transit_channel, e.t_ns, e)?;
            }
            fixes += 1;
            transits += events.len() as u64;
        }
        if tracker.gaps() > 0 {
            provenance.add_diagnostic(
                "gps_gap_not_interpolated",
                tracker.gaps(),
                format!(
                    "successive fixes of a vehicle more than {} s apart: no transit events across the gap",
                    params.gps_max_gap_s
                ),
            );
        }
        vehicles = gps.vehicles();
        finish_streamed(&mut provenance, path, gps.into_inner());
    }

    // Detections, row by row.
    let (name, reader) = open_streamed(&detections_path)?;
    let options = DetectionOptions {
        outside_image: params.outside_image,
    };
    let mut detections = DetectionReader::new(&name, reader, &cameras.cameras, options);
    let mut channel = w.channel("/scene/detections")?;
    let bar = ui.progress(None, "ingest nocross", "detections");
    let mut count = 0u64;
    for d in detections.by_ref() {
        let d = d?;
        w.write(&mut channel, d.t_ns, &d)?;
        count += 1;
        if count % 65_536 == 0 {
            bar.set_position(count);
        }
    }
    bar.set_position(count);
    bar.finish_and_clear();
    let (stats, reader) = detections.into_parts();
    finish_streamed(&mut provenance, &detections_path, reader);

    stats.outside.report(&mut provenance, "", "detection boxes");
    if stats.unknown_class.count > 0 {
        let what = "class labels not in the format's list, removed";
        provenance.add_diagnostic(
            "unknown_class",
            stats.unknown_class.count,
            format!("{what}; {}", stats.unknown_class.first),
        );
    }
    let index: std::collections::BTreeMap<&str, usize> = cameras
        .cameras
        .iter()
        .enumerate()
        .map(|(i, c)| (c.camera_id.as_str(), i))
        .collect();
    let orphans: Vec<_> = identities
        .iter()
        .filter(|id| !stats.tracks.contains(&(index[id.camera_id.as_str()], id.track_id)))
        .collect();
    if let Some(first) = orphans.first() {
        provenance.add_diagnostic(
            "identity_without_detections",
            orphans.len() as u64,
            format!(
                "identities of tracks no detection has; first: camera {}, track {}",
                first.camera_id, first.track_id
            ),
        );
    }

    let (path, shards) = w.finish(&provenance)?;
    report_diagnostics(&provenance, ui);
    let per_camera: Vec<String> = if cameras.cameras.len() <= 8 {
        cameras
            .cameras
            .iter()
            .zip(&stats.per_camera)
            .map(|(c, n)| format!("{} {n}", c.camera_id))
            .collect()
    } else {
        let (lo, hi) = (stats.per_camera.iter().min(), stats.per_camera.iter().max());
        vec![format!("{} to {} per camera", lo.unwrap_or(&0), hi.unwrap_or(&0))]
    };
    ui.note(&format!(
        "wrote {}: {} cameras, {count} detections ({}), {} areas, {} links, {fixes} GPS fixes of {vehicles} vehicles, {transits} transit events, {} identities",
        path.display(),
        cameras.cameras.len(),
        per_camera.join(", "),
        areas.areas.len(),
        areas.links.len(),
        identities.len(),
    ));
    if let Some(Written { dir, counts }) = shards {
        ui.note(&format!(
            "wrote {}: {} shards by camera, {} to {} messages each",
            dir.display(),
            counts.len(),
            counts.iter().min().expect("at least one shard"),
            counts.iter().max().expect("at least one shard"),
        ));
    }
    Ok(Outcome::Success)
}

/// Writes records at time 0 on `topic`; an empty list makes no channel.
fn write_static<T: Record>(w: &mut SceneOut, topic: &str, records: &[T]) -> anyhow::Result<()> {
    if records.is_empty() {
        return Ok(());
    }
    let mut channel = w.channel::<T>(topic)?;
    for r in records {
        w.write(&mut channel, 0, r)?;
    }
    Ok(())
}
