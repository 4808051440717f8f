//! `argus ingest cityflow`: a CityFlow / AI City Challenge scenario folder (cameras with calibration,
//! detector output and ground truth; start times and frame counts per camera) into a scene.

use crate::cli::ingest::{report_diagnostics, write_all};
use crate::cli::input::{read_config, read_input};
use crate::cli::{Outcome, Ui};
use anyhow::Context;
use argus::config;
use argus::geometry::cityflow_calibration_from_text;
use argus::ingest::cityflow::{self, CameraCounts, CameraSetup, CityflowParams};
use argus::ingest::mot;
use argus::ingest::outside::OutsideImage;
use argus::log::{LogWriter, Provenance};
use argus::scene::viz::camera_entity;
use argus::viz::{SceneUpdate, Time};
use std::path::{Path, PathBuf};

#[derive(Debug, clap::Args)]
#[command(after_help = "\
Layout: DIR is a scenario folder (S01) of camera folders (c001, ...), each with calibration.txt \
(`Homography matrix: a b c;d e f;g h i`, GPS to pixels), det/*.txt (detector output, MOTChallenge text: \
frame,-1,left,top,width,height,conf,...), gt/gt.txt (truth with ids shared by the cameras) and, where present, \
roi.jpg (the image size) or seqinfo.ini (imWidth, imHeight, frameRate); or a folder holding one scenario (as \
train/S01). The start times come from cam_timestamp/S01.txt (lines `c001 0.000`, seconds) and the frame counts \
from cam_framenum/S01.txt, found beside the scenario or up to two folders above it. Writes /scene/cameras \
(homographies from metres east and north of the ground origin), /scene/detections, /scene/image_truth and \
/viz/scene.")]
pub struct Args {
    /// The scenario folder, or a folder with one scenario below it (see --scenario).
    #[arg(value_name = "DIR")]
    dir: PathBuf,
    /// Output scene file.
    #[arg(short, long)]
    out: PathBuf,
    /// The scenario to read when DIR holds several (e.g. S03).
    #[arg(long, value_name = "NAME")]
    scenario: Option<String>,
    /// The detector's file in each camera's det/ folder (`det_mask_rcnn` or `det_mask_rcnn.txt`), or a path
    /// relative to the camera folder (`mtsc/mtsc_tc_mask_rcnn.txt`) [default: the one file in det/; an error
    /// when there are several].
    #[arg(long = "det", value_name = "NAME")]
    detector: Option<String>,
    /// The start times per camera [default: cam_timestamp/SCENARIO.txt beside or above the scenario].
    #[arg(long, value_name = "FILE")]
    timestamps: Option<PathBuf>,
    /// The frame counts per camera [default: cam_framenum/SCENARIO.txt beside or above the scenario, if
    /// present]; rows past a camera's count are dropped and counted.
    #[arg(long, value_name = "FILE")]
    framenum: Option<PathBuf>,
    /// TOML file of parameters (frame_rate_hz, camera_frame_rates_hz, image_width_px, image_height_px,
    /// one_based_pixels, origin_deg, outside_image, detector); flags override it.
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Frames per second of cameras that give no rate of their own [default: 10].
    #[arg(long, value_name = "HZ")]
    frame_rate_hz: Option<f64>,
    /// One camera's frames per second, `CAMERA=HZ` (e.g. `c015=8`); repeatable.
    #[arg(long, value_name = "CAMERA=HZ")]
    camera_frame_rate_hz: Vec<String>,
    /// Image width of cameras with neither roi.jpg nor seqinfo.ini, pixels [default: 0, unknown].
    #[arg(long, value_name = "PX")]
    image_width_px: Option<u32>,
    /// Image height of cameras with neither roi.jpg nor seqinfo.ini, pixels [default: 0, unknown].
    #[arg(long, value_name = "PX")]
    image_height_px: Option<u32>,
    /// The files' pixels are 1-based (MOTChallenge's convention) [default: 0-based, the AI City
    /// Challenge's].
    #[arg(long)]
    one_based_pixels: bool,
    /// The ground plane's origin, `LATITUDE,LONGITUDE` in degrees [default: the mean GPS position of the
    /// cameras' bottom-centre pixels].
    #[arg(long, value_name = "LAT,LON", value_parser = latitude_longitude)]
    origin_deg: Option<[f64; 2]>,
    /// Boxes reaching outside their image (where its size is known): clip them to it (a box wholly outside is
    /// dropped), reject the input, or keep them; counted in the provenance [default: keep].
    #[arg(long, value_enum, value_name = "POLICY")]
    outside_image: Option<OutsideImage>,
}

/// `LAT,LON` in degrees.
fn latitude_longitude(text: &str) -> Result<[f64; 2], String> {
    let parsed = text
        .split_once(',')
        .and_then(|(a, b)| Some([a.trim().parse().ok()?, b.trim().parse().ok()?]));
    parsed.ok_or_else(|| format!("{text:?}: expected LATITUDE,LONGITUDE in degrees, e.g. 42.5,-90.7"))
}

/// Whether a folder is a camera's: it has a calibration, detections or truth.
fn is_camera(dir: &Path) -> bool {
    dir.join("calibration.txt").is_file() || dir.join("det").is_dir() || dir.join("gt").is_dir()
}

/// The sorted subfolders of `dir` that `keep` accepts.
fn subfolders(dir: &Path, keep: impl Fn(&Path) -> bool) -> anyhow::Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir(dir).with_context(|| format!("reading {}", dir.display()))? {
        let path = entry.with_context(|| format!("reading {}", dir.display()))?.path();
        if path.is_dir() && keep(&path) {
            out.push(path);
        }
    }
    out.sort();
    Ok(out)
}

fn name_of(path: &Path) -> String {
    path.file_name()
        .map_or_else(|| path.display().to_string(), |n| n.to_string_lossy().into_owned())
}

/// The scenario folder: DIR itself when it holds cameras, else the one scenario one or two levels below it
/// (named by `--scenario` when there are several).
fn find_scenario(dir: &Path, wanted: Option<&str>) -> anyhow::Result<PathBuf> {
    let has_cameras = |d: &Path| subfolders(d, is_camera).is_ok_and(|c| !c.is_empty());
    if has_cameras(dir) && wanted.is_none_or(|w| name_of(dir) == w) {
        return Ok(dir.to_path_buf());
    }
    let mut found = subfolders(dir, has_cameras)?;
    for d in subfolders(dir, |d| !has_cameras(d))? {
        found.extend(subfolders(&d, has_cameras)?);
    }
    if let Some(w) = wanted {
        found.retain(|d| name_of(d) == w);
    }
    let names: Vec<String> = found.iter().map(|d| d.display().to_string()).collect();
    match found.len() {
        1 => Ok(found.remove(0)),
        0 => anyhow::bail!(
            "{}: no scenario{} (a folder of camera folders, each with calibration.txt, det/ or gt/)",
            dir.display(),
            wanted.map(|w| format!(" named {w}")).unwrap_or_default()
        ),
        _ => anyhow::bail!(
            "{}: several scenarios ({}): name one with --scenario",
            dir.display(),
            names.join(", ")
        ),
    }
}

/// `FOLDER/SCENARIO.txt` beside the scenario or up to two folders above it.
fn find_table(scenario: &Path, folder: &str) -> Option<PathBuf> {
    let file = format!("{}.txt", name_of(scenario));
    scenario
        .ancestors()
        .skip(1)
        .take(3)
        .map(|a| a.join(folder).join(&file))
        .find(|p| p.is_file())
}

/// The detector file of one camera, or `None` when it has no det/ folder (truth only).
fn detector_file(camera: &Path, detector: Option<&str>) -> anyhow::Result<Option<PathBuf>> {
    let det = camera.join("det");
    if let Some(name) = detector {
        let path = if name.contains('/') {
            camera.join(name)
        } else if name.ends_with(".txt") {
            det.join(name)
        } else {
            det.join(format!("{name}.txt"))
        };
        anyhow::ensure!(
            path.is_file(),
            "{}: missing: expected the detector file --det {name} names",
            path.display()
        );
        return Ok(Some(path));
    }
    if !det.is_dir() {
        return Ok(None);
    }
    let mut files: Vec<PathBuf> = std::fs::read_dir(&det)
        .with_context(|| format!("reading {}", det.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file() && p.extension().is_some_and(|x| x == "txt"))
        .collect();
    files.sort();
    match files.len() {
        1 => Ok(files.pop()),
        0 => anyhow::bail!("{}: no .txt file: expected the detector's output", det.display()),
        _ => {
            let names: Vec<String> = files
                .iter()
                .map(|p| {
                    p.file_stem()
                        .map(|s| s.to_string_lossy().into_owned())
                        .unwrap_or_default()
                })
                .collect();
            anyhow::bail!(
                "{}: {} detector files ({}): choose one with --det NAME",
                det.display(),
                files.len(),
                names.join(", ")
            )
        }
    }
}

/// The files of boxes `ingest cityflow DIR` reads, in its order: per camera its detector file (if any), then
/// `gt/gt.txt` (if any), each with whether it is truth; and the scenario's name.
pub(crate) fn box_files(dir: &Path, detector: Option<&str>) -> anyhow::Result<(String, Vec<(PathBuf, bool)>)> {
    let scenario = find_scenario(dir, None)?;
    let mut files = Vec::new();
    for camera in subfolders(&scenario, is_camera)? {
        files.extend(detector_file(&camera, detector)?.map(|p| (p, false)));
        let gt = camera.join("gt").join("gt.txt");
        if gt.is_file() {
            files.push((gt, true));
        }
    }
    Ok((name_of(&scenario), files))
}

/// One camera's files, read: its setup and the texts of its detections and truth.
struct CameraFiles {
    setup: CameraSetup,
    calibration_name: String,
    detections: Option<(String, String)>,
    truth: Option<(String, String)>,
}

/// A file's name in messages: its path below the scenario's parent (`S01/c001/gt/gt.txt`).
fn shown(path: &Path, base: &Path) -> String {
    path.strip_prefix(base).unwrap_or(path).display().to_string()
}

fn read_camera(
    dir: &Path,
    base: &Path,
    params: &CityflowParams,
    offsets: &cityflow::CameraTable<f64>,
    frame_counts: Option<&cityflow::CameraTable<u64>>,
    provenance: &mut Provenance,
) -> anyhow::Result<CameraFiles> {
    let camera_id = name_of(dir);
    let calibration_path = dir.join("calibration.txt");
    let calibration_name = shown(&calibration_path, base);
    anyhow::ensure!(
        calibration_path.is_file(),
        "{calibration_name}: missing: expected the camera's calibration (`Homography matrix: a b c;d e f;g h i`)"
    );
    let input = read_input(&calibration_path, provenance)?;
    let calibration = cityflow_calibration_from_text(&calibration_name, &input.text)?;
    if calibration
        .distortion
        .as_ref()
        .is_some_and(|d| d.iter().any(|&k| k != 0.0))
    {
        provenance.add_diagnostic(
            "cityflow_distortion_ignored",
            1,
            format!(
                "{calibration_name}: distortion coefficients given; the homography is used on the boxes as they are"
            ),
        );
    }
    let seqinfo_path = dir.join("seqinfo.ini");
    let seqinfo = if seqinfo_path.is_file() {
        let input = read_input(&seqinfo_path, provenance)?;
        mot::parse_seqinfo(&shown(&seqinfo_path, base), &input.text)?
    } else {
        mot::SeqInfo::default()
    };
    let roi_path = dir.join("roi.jpg");
    let roi_size = if seqinfo.image_width_px.is_none() && roi_path.is_file() {
        let bytes = std::fs::read(&roi_path).with_context(|| format!("reading {}", roi_path.display()))?;
        provenance.add_input(&roi_path, &bytes);
        let size = cityflow::jpeg_size(&bytes);
        anyhow::ensure!(
            size.is_some(),
            "{}: expected a JPEG image with a frame header",
            shown(&roi_path, base)
        );
        size
    } else {
        None
    };
    let (image_width_px, image_height_px) = match (seqinfo.image_width_px, seqinfo.image_height_px, roi_size) {
        (Some(w), Some(h), _) => (w, h),
        (_, _, Some(size)) => size,
        _ => (params.image_width_px, params.image_height_px),
    };
    let frame_rate_hz = params
        .camera_frame_rates_hz
        .get(&camera_id)
        .copied()
        .or(seqinfo.frame_rate_hz)
        .unwrap_or(params.frame_rate_hz);
    let offset_s = *offsets.require(&camera_id)?;
    let setup = CameraSetup {
        frame_count: frame_counts.and_then(|t| t.get(&camera_id).copied()),
        camera_id,
        calibration,
        image_width_px,
        image_height_px,
        frame_rate_hz,
        offset_ns: (offset_s * 1e9).round() as u64,
    };
    let mut text_of = |path: &Path| -> anyhow::Result<(String, String)> {
        let input = read_input(path, provenance)?;
        Ok((shown(path, base), input.text))
    };
    let detections = detector_file(dir, params.detector.as_deref())?
        .map(|p| text_of(&p))
        .transpose()?;
    let gt = dir.join("gt").join("gt.txt");
    let truth = gt.is_file().then(|| text_of(&gt)).transpose()?;
    Ok(CameraFiles {
        setup,
        calibration_name,
        detections,
        truth,
    })
}

pub fn run(args: Args, ui: &Ui) -> anyhow::Result<Outcome> {
    let file = read_config(args.config.as_deref())?;
    let mut rates = serde_json::Map::new();
    for pair in &args.camera_frame_rate_hz {
        let parsed = pair
            .split_once('=')
            .and_then(|(c, hz)| Some((c, hz.trim().parse::<f64>().ok()?)));
        let Some((camera, hz)) = parsed else {
            anyhow::bail!("--camera-frame-rate-hz {pair:?}: expected CAMERA=HZ, e.g. c015=8");
        };
        rates.insert(camera.trim().to_string(), hz.into());
    }
    let flags = argus::flags! {
        "frame_rate_hz" => args.frame_rate_hz,
        "camera_frame_rates_hz" => (!rates.is_empty()).then_some(serde_json::Value::Object(rates)),
        "image_width_px" => args.image_width_px,
        "image_height_px" => args.image_height_px,
        "one_based_pixels" => args.one_based_pixels.then_some(true),
        "origin_deg" => args.origin_deg,
        "outside_image" => args.outside_image,
        "detector" => args.detector.clone(),
    }?;
    let params: CityflowParams = config::resolve(file.as_ref().map(|(n, t)| (n.as_str(), t.as_str())), flags)?;
    params.validate().map_err(|e| anyhow::anyhow!("ingest cityflow: {e}"))?;

    let scenario = find_scenario(&args.dir, args.scenario.as_deref())?;
    let base = scenario.parent().unwrap_or(&scenario).to_path_buf();
    let cameras = subfolders(&scenario, is_camera)?;
    let camera_ids: Vec<String> = cameras.iter().map(|c| name_of(c)).collect();
    let mut provenance = Provenance::new("ingest cityflow", &params);
    if let Some((name, text)) = &file {
        provenance.add_input(Path::new(name), text.as_bytes());
    }
    let table = |path: &Path, provenance: &mut Provenance| -> anyhow::Result<(String, String)> {
        let input = read_input(path, provenance)?;
        // Named with its folder: `cam_timestamp/S01.txt`.
        let name = match (path.parent().and_then(Path::file_name), path.file_name()) {
            (Some(folder), Some(file)) => Path::new(folder).join(file).display().to_string(),
            _ => path.display().to_string(),
        };
        Ok((name, input.text))
    };
    let timestamps = args
        .timestamps
        .clone()
        .or_else(|| find_table(&scenario, "cam_timestamp"));
    let Some(timestamps) = timestamps else {
        anyhow::bail!(
            "{}: no cam_timestamp/{}.txt beside or above the scenario: expected the cameras' start times (lines \
             `c001 0.000`), or --timestamps FILE",
            scenario.display(),
            name_of(&scenario)
        );
    };
    let (name, text) = table(&timestamps, &mut provenance)?;
    let offsets = cityflow::parse_offsets(&name, &text)?;
    offsets.check_known(camera_ids.iter().map(String::as_str))?;
    let frame_counts = match args.framenum.clone().or_else(|| find_table(&scenario, "cam_framenum")) {
        Some(path) => {
            let (name, text) = table(&path, &mut provenance)?;
            let counts = cityflow::parse_frame_counts(&name, &text)?;
            counts.check_known(camera_ids.iter().map(String::as_str))?;
            Some(counts)
        }
        None => None,
    };

    // Camera by camera: read, parse, and let the text go (the records alone are as large as the files).
    let bar = ui.progress(Some(cameras.len() as u64), "ingest cityflow: reading", "cameras");
    let (mut setups, mut detections, mut truth) = (Vec::new(), Vec::new(), Vec::new());
    let (mut detection_counts, mut truth_counts) = (CameraCounts::default(), CameraCounts::default());
    let mut without: (Vec<String>, Vec<String>) = (Vec::new(), Vec::new());
    for dir in &cameras {
        let f = read_camera(dir, &base, &params, &offsets, frame_counts.as_ref(), &mut provenance)?;
        let setup = &f.setup;
        match &f.detections {
            Some((name, text)) => detections.push(cityflow::parse_detections(
                name,
                text,
                setup,
                &params,
                &mut detection_counts,
                &mut provenance,
            )?),
            None => without.0.push(setup.camera_id.clone()),
        }
        match &f.truth {
            Some((name, text)) => truth.push(cityflow::parse_truth(
                name,
                text,
                setup,
                &params,
                &mut truth_counts,
                &mut provenance,
            )?),
            None => without.1.push(setup.camera_id.clone()),
        }
        setups.push((f.setup, f.calibration_name));
        bar.inc(1);
    }
    bar.finish_and_clear();
    drop(bar);
    detection_counts.report(&mut provenance, "detection boxes");
    truth_counts.report(&mut provenance, "truth boxes");
    let origin_deg = match params.origin_deg {
        Some(o) => o,
        None => {
            cityflow::default_origin(&setups.iter().map(|(s, _)| s.clone()).collect::<Vec<_>>()).ok_or_else(|| {
                anyhow::anyhow!(
                    "{}: no camera's image size is known (roi.jpg, seqinfo.ini), so the ground origin cannot be \
                     placed: give --origin-deg LAT,LON or --image-width-px and --image-height-px",
                    scenario.display()
                )
            })?
        }
    };
    let camera_records = setups
        .iter()
        .map(|(setup, calibration)| cityflow::camera_record(setup, calibration, origin_deg).map_err(Box::new))
        .collect::<Result<Vec<_>, _>>()?;

    let mut scene = SceneUpdate::default();
    // A homography's footprint is where the image border meets the ground: no range to cap.
    scene.entities.extend(
        camera_records
            .iter()
            .map(|c| camera_entity(c, Time::ZERO, f64::INFINITY)),
    );
    let (n_detections, n_truth) = (
        detections.iter().map(Vec::len).sum::<usize>(),
        truth.iter().map(Vec::len).sum::<usize>(),
    );
    let total = (n_detections + n_truth) as u64;
    let bar = ui.progress(Some(total), "ingest cityflow: writing", "boxes");
    let mut w = LogWriter::create(&args.out)?;
    write_all(&mut w, "/scene/cameras", camera_records.iter().map(|c| (0, c)))?;
    write_all(&mut w, "/viz/scene", [(0, &scene)])?;
    let tick = |i: usize| {
        if i % 65_536 == 0 {
            bar.set_position(i as u64);
        }
    };
    write_all(
        &mut w,
        "/scene/image_truth",
        // Each camera's list is in time order; merged, equal times in camera order.
        cityflow::by_time(&truth, |g| g.t_ns).enumerate().map(|(i, g)| {
            tick(i);
            (g.t_ns, g)
        }),
    )?;
    bar.set_position(n_truth as u64);
    write_all(
        &mut w,
        "/scene/detections",
        cityflow::by_time(&detections, |d| d.t_ns).enumerate().map(|(i, d)| {
            tick(n_truth + i);
            (d.t_ns, d)
        }),
    )?;
    bar.set_position(total);
    let path = w.finish(&provenance)?;
    bar.finish_and_clear();
    drop(bar);
    report_diagnostics(&provenance, ui);
    let missing = |what: &str, cams: &[String]| {
        if cams.is_empty() {
            String::new()
        } else {
            format!("; no {what} in {}", cams.join(", "))
        }
    };
    ui.note(&format!(
        "wrote {}: scenario {}, {} cameras, {} detections{}, {} truth boxes{}, ground origin {:.6}, {:.6}",
        path.display(),
        name_of(&scenario),
        camera_records.len(),
        n_detections,
        missing("detector file", &without.0),
        n_truth,
        missing("gt/gt.txt", &without.1),
        origin_deg[0],
        origin_deg[1],
    ));
    Ok(Outcome::Success)
}
