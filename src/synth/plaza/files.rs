//! The plaza scene as files: a WILDTRACK folder that `argus ingest wildtrack` reads, and `truth.json`.
//!
//! ```text
//! annotations_positions/00000000.json   one file per frame, number = frame × NUMBERING_STEP
//! calibrations/intrinsic_zero/intr_cam_1.xml   OpenCV FileStorage: camera_matrix, distortion (zero)
//! calibrations/extrinsic/extr_cam_1.xml        OpenCV FileStorage: rvec (Rodrigues), tvec (centimetres)
//! wildtrack.toml                        the `argus ingest wildtrack --config` for this folder
//! truth.json                            the full ground truth
//! ```

use super::{Actor, PlazaScene, View};
use crate::ingest::wildtrack::WildtrackParams;
use crate::synth::plaza::PlazaParams;
use serde::Serialize;

/// The generator's name in `truth.json`; the command replaces an existing folder only when its `truth.json`
/// says this.
pub const GENERATOR: &str = "argus synth plaza";
/// The ground truth's file name.
pub const TRUTH_FILE: &str = "truth.json";
/// Annotation files are numbered like WILDTRACK's: frame k is file 5·k of a numbering at 5 × the frame
/// rate (the ingest parameters written beside them say so: `frame_step = 5`, and `argus ingest wildtrack`
/// takes the cameras' frame rate as `numbering_rate_hz / frame_step`).
pub const NUMBERING_STEP: u64 = 5;

/// The `argus ingest wildtrack` parameters of a plaza scene: its numbering, image size, a ground grid of
/// `grid_step_m` covering the plaza (origin at its south-west corner) and the camera names.
pub fn wildtrack_params(params: &PlazaParams) -> WildtrackParams {
    let cells = |extent_m: f64| ((extent_m / params.grid_step_m) - 1e-9).ceil() as u32 + 1;
    WildtrackParams {
        numbering_rate_hz: params.frame_rate_hz * NUMBERING_STEP as f64,
        frame_step: NUMBERING_STEP,
        outside_image: crate::ingest::outside::OutsideImage::Clip,
        image_width_px: params.image_width_px,
        image_height_px: params.image_height_px,
        grid_columns: cells(params.plaza_width_m),
        grid_rows: cells(params.plaza_depth_m),
        grid_step_m: params.grid_step_m,
        grid_origin_m: [-params.plaza_width_m / 2.0, -params.plaza_depth_m / 2.0],
        views: (0..params.camera_count as usize).map(super::camera_name).collect(),
    }
}

/// One entry of a WILDTRACK annotation file (keys in WILDTRACK's order).
#[derive(Serialize)]
struct Person {
    #[serde(rename = "personID")]
    person_id: u64,
    #[serde(rename = "positionID")]
    position_id: i64,
    views: Vec<PersonView>,
}

#[derive(Serialize)]
struct PersonView {
    #[serde(rename = "viewNum")]
    view_num: usize,
    xmax: i64,
    xmin: i64,
    ymax: i64,
    ymin: i64,
}

impl PersonView {
    /// Whole pixels, rounded outwards; −1 × 4 where the view has no box.
    fn new(view_num: usize, view: &View) -> Self {
        match *view {
            View::Visible {
                box_px: [x0, y0, x1, y1],
            } => PersonView {
                view_num,
                xmax: x1.ceil() as i64,
                xmin: x0.floor() as i64,
                ymax: y1.ceil() as i64,
                ymin: y0.floor() as i64,
            },
            View::Occluded | View::OutsideImage => PersonView {
                view_num,
                xmax: -1,
                xmin: -1,
                ymax: -1,
                ymin: -1,
            },
        }
    }
}

/// Every file of the scene: (path relative to the output folder with `/` separators, content), sorted by
/// path.
pub fn files(scene: &PlazaScene) -> Vec<(String, String)> {
    let mut out = Vec::new();
    for camera in &scene.cameras {
        let name = &camera.camera.camera_id;
        out.push((
            format!("calibrations/intrinsic_zero/intr_{name}.xml"),
            camera.intrinsic_xml.clone(),
        ));
        out.push((
            format!("calibrations/extrinsic/extr_{name}.xml"),
            camera.extrinsic_xml.clone(),
        ));
    }
    out.extend(annotation_files(scene));
    let ingest = wildtrack_params(&scene.params);
    let toml = toml::to_string(&ingest).expect("the ingest parameters serialise as TOML");
    out.push((
        "wildtrack.toml".into(),
        format!(
            "# argus ingest wildtrack --dir DIR --config DIR/wildtrack.toml: the parameters of this plaza scene\n\
             # (written by {GENERATOR}, seed {}).\n{toml}",
            scene.params.seed
        ),
    ));
    out.push((TRUTH_FILE.into(), truth_json(scene)));
    out.sort_by(|a, b| a.0.cmp(&b.0));
    out
}

/// One JSON array per frame, one person per line, in `personID` order; every frame has a file, empty
/// frames `[]`.
fn annotation_files(scene: &PlazaScene) -> Vec<(String, String)> {
    let mut people: Vec<Vec<String>> = vec![Vec::new(); scene.frames as usize];
    for actor in &scene.actors {
        for s in &actor.track {
            let person = Person {
                person_id: actor.person_id,
                position_id: s.position_id,
                views: s.views.iter().enumerate().map(|(i, v)| PersonView::new(i, v)).collect(),
            };
            people[s.frame as usize].push(serde_json::to_string(&person).expect("annotations serialise"));
        }
    }
    people
        .into_iter()
        .enumerate()
        .map(|(frame, lines)| {
            let name = format!("annotations_positions/{:08}.json", frame as u64 * NUMBERING_STEP);
            let text = if lines.is_empty() {
                "[]\n".to_string()
            } else {
                format!("[\n{}\n]\n", lines.join(",\n"))
            };
            (name, text)
        })
        .collect()
}

/// The first part of `truth.json`: everything but the actors.
#[derive(Serialize)]
struct TruthHead<'a> {
    generator: &'static str,
    params: &'a PlazaParams,
    plaza_min_m: [f64; 2],
    plaza_max_m: [f64; 2],
    frames: u64,
    frame_rate_hz: f64,
    numbering_step: u64,
    person_size_m: [f64; 3],
    occluder: &'a Option<super::Occluder>,
    cameras: Vec<&'a crate::scene::Camera>,
}

/// `truth.json`: one JSON object laid out for reading and diffing (each camera, actor and track sample on a
/// line of its own). Its shape is documented in `schemas/README.md`.
fn truth_json(scene: &PlazaScene) -> String {
    let p = &scene.params;
    let (hx, hy) = (p.plaza_width_m / 2.0, p.plaza_depth_m / 2.0);
    let head = TruthHead {
        generator: GENERATOR,
        params: p,
        plaza_min_m: [-hx, -hy],
        plaza_max_m: [hx, hy],
        frames: scene.frames,
        frame_rate_hz: p.frame_rate_hz,
        numbering_step: NUMBERING_STEP,
        person_size_m: p.person_size_m,
        occluder: &scene.occluder,
        cameras: scene.cameras.iter().map(|c| &c.camera).collect(),
    };
    let value = serde_json::to_value(&head).expect("the truth serialises");
    let serde_json::Value::Object(fields) = value else {
        unreachable!("a struct serialises as an object")
    };
    let mut out = String::from("{\n");
    for (key, value) in &fields {
        let text = match value {
            serde_json::Value::Array(items) if key == "cameras" => {
                let lines: Vec<String> = items.iter().map(compact).collect();
                format!("[\n{}\n]", lines.join(",\n"))
            }
            other => compact(other),
        };
        out.push_str(&format!(
            "{}: {text},\n",
            compact(&serde_json::Value::from(key.as_str()))
        ));
    }
    out.push_str("\"actors\": [\n");
    let actors: Vec<String> = scene.actors.iter().map(actor_json).collect();
    out.push_str(&actors.join(",\n"));
    out.push_str("\n]\n}\n");
    out
}

/// An actor on one line, then its track one sample a line.
fn actor_json(actor: &Actor) -> String {
    let head = serde_json::to_string(actor).expect("the actor serialises");
    let head = head.strip_suffix('}').expect("an object ends with a brace");
    let samples: Vec<String> = actor
        .track
        .iter()
        .map(|s| serde_json::to_string(s).expect("samples serialise"))
        .collect();
    format!("{head},\"track\":[\n{}\n]}}", samples.join(",\n"))
}

fn compact(value: &serde_json::Value) -> String {
    serde_json::to_string(value).expect("JSON values serialise")
}
