//! WILDTRACK: one JSON file per annotated frame (`[{personID, positionID, views: [{viewNum, xmin, ymin, xmax,
//! ymax}]}]`) and seven OpenCV calibrations (tvec in centimetres).
//!
//! `positionID` indexes a 480 × 1440 ground grid, X first, 2.5 cm apart, origin (−3.0 m, −9.0 m). Boxes of
//! −1 mean "not visible in this view". File numbers count frames of the dataset's numbering (its 10 fps
//! video); annotations are every `frame_step`-th frame of it (WILDTRACK: every 5th, so the 400 annotated
//! frames are 2 per second), so a camera's frame rate is `numbering_rate_hz / frame_step` (10 / 5 = 2 Hz).

use crate::ingest::error::ParseError;
use crate::ingest::outside::{self, OutsideCounts, OutsideImage};
use crate::log::Provenance;
use crate::scene::{BoxPx, Camera, GroundTruth, ImageTruth};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::collections::BTreeSet;

/// WILDTRACK's camera names in `viewNum` order (C1..C7 of the paper).
pub const VIEWS: [&str; 7] = ["CVLab1", "CVLab2", "CVLab3", "CVLab4", "IDIAP1", "IDIAP2", "IDIAP3"];

/// Parameters of a WILDTRACK ingest.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct WildtrackParams {
    /// Rate of the dataset's frame numbering, frames per second (file 00000005.json is frame 5): the video's
    /// frame rate (WILDTRACK: 10).
    pub numbering_rate_hz: f64,
    /// Annotations are every `frame_step`-th frame of the numbering (WILDTRACK: 5); the cameras' frame rate
    /// is `numbering_rate_hz / frame_step` (WILDTRACK: 10 / 5 = 2 Hz), and a file whose number is not a
    /// multiple of it is rejected.
    pub frame_step: u64,
    /// Boxes reaching outside the image: clip (default), reject or keep, counted (see
    /// [`crate::ingest::outside`]).
    pub outside_image: OutsideImage,
    /// Image size of every view, pixels.
    pub image_width_px: u32,
    pub image_height_px: u32,
    /// The ground grid that `positionID` indexes, X first: columns, rows, spacing in metres, and the world
    /// position of cell 0 (WILDTRACK's: 480 × 1440 cells, 0.025 m, origin (−3.0, −9.0)).
    pub grid_columns: u32,
    pub grid_rows: u32,
    pub grid_step_m: f64,
    pub grid_origin_m: [f64; 2],
    /// The camera names in `viewNum` order (WILDTRACK's C1..C7 = CVLab1..4, IDIAP1..3); calibration files
    /// are `intr_<name>.xml` and `extr_<name>.xml`.
    pub views: Vec<String>,
}

impl Default for WildtrackParams {
    fn default() -> Self {
        WildtrackParams {
            numbering_rate_hz: 10.0,
            frame_step: 5,
            outside_image: OutsideImage::Clip,
            image_width_px: 1920,
            image_height_px: 1080,
            grid_columns: 480,
            grid_rows: 1440,
            grid_step_m: 0.025,
            grid_origin_m: [-3.0, -9.0],
            views: VIEWS.iter().map(|v| v.to_string()).collect(),
        }
    }
}

impl WildtrackParams {
    pub fn validate(&self) -> Result<(), String> {
        if !(self.numbering_rate_hz.is_finite() && self.numbering_rate_hz > 0.0) {
            return Err(format!(
                "numbering_rate_hz must be a positive number, got {}",
                self.numbering_rate_hz
            ));
        }
        if self.frame_step == 0 {
            return Err("frame_step must be at least 1 (frames of the numbering per annotated frame)".into());
        }
        if self.grid_columns == 0 || self.grid_rows == 0 {
            return Err(format!(
                "the grid must have cells, got {} × {}",
                self.grid_columns, self.grid_rows
            ));
        }
        if !(self.grid_step_m.is_finite() && self.grid_step_m > 0.0)
            || self.grid_origin_m.iter().any(|v| !v.is_finite())
        {
            return Err("grid_step_m must be a positive number and grid_origin_m finite".into());
        }
        if self.views.is_empty() {
            return Err("views must name at least one camera".into());
        }
        Ok(())
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Person {
    #[serde(rename = "personID")]
    person_id: i64,
    #[serde(rename = "positionID")]
    position_id: i64,
    views: Vec<View>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct View {
    #[serde(rename = "viewNum")]
    view_num: i64,
    xmin: f64,
    ymin: f64,
    xmax: f64,
    ymax: f64,
}

impl WildtrackParams {
    /// The cameras' frame rate: one annotated frame every `frame_step` frames of the numbering, Hz.
    pub fn frame_rate_hz(&self) -> f64 {
        self.numbering_rate_hz / self.frame_step as f64
    }

    /// The ground position of a grid cell, metres.
    pub fn position_of(&self, position_id: i64) -> [f64; 2] {
        let columns = i64::from(self.grid_columns);
        [
            self.grid_origin_m[0] + self.grid_step_m * (position_id % columns) as f64,
            self.grid_origin_m[1] + self.grid_step_m * (position_id / columns) as f64,
        ]
    }

    /// The grid cell nearest a ground position, `None` off the grid.
    pub fn position_id(&self, [x, y]: [f64; 2]) -> Option<i64> {
        let column = ((x - self.grid_origin_m[0]) / self.grid_step_m).round();
        let row = ((y - self.grid_origin_m[1]) / self.grid_step_m).round();
        let inside =
            (0.0..f64::from(self.grid_columns)).contains(&column) && (0.0..f64::from(self.grid_rows)).contains(&row);
        inside.then(|| row as i64 * i64::from(self.grid_columns) + column as i64)
    }
}

/// The frame number of an annotation file's name (`00000005.json` → 5).
pub fn frame_of(file: &str) -> Result<u64, ParseError> {
    let stem = file.strip_suffix(".json").unwrap_or(file);
    stem.parse::<u64>()
        .map_err(|_| ParseError::in_file(file, "file name", file, "a frame number such as 00000005.json"))
}

/// Parses the annotation files (name, content), in any order, into image and ground truth sorted by time.
pub fn parse_annotations(
    files: &[(String, String)],
    params: &WildtrackParams,
    provenance: &mut Provenance,
) -> Result<(Vec<ImageTruth>, Vec<GroundTruth>), ParseError> {
    let mut frames: Vec<(u64, &str, &str)> = Vec::with_capacity(files.len());
    for (name, text) in files {
        frames.push((frame_of(name)?, name, text));
    }
    frames.sort_by_key(|(f, _, _)| *f);
    if let Some(w) = frames.windows(2).find(|w| w[0].0 == w[1].0) {
        return Err(ParseError::in_file(
            w[1].1,
            "file name",
            w[1].1,
            format!("one file per frame ({} too)", w[0].1),
        ));
    }
    if let Some((frame, file, _)) = frames.iter().find(|(f, _, _)| f % params.frame_step != 0) {
        return Err(ParseError::in_file(
            file,
            "file name",
            &frame.to_string(),
            format!(
                "a frame number that is a multiple of frame_step = {} (annotations every {}th frame of the numbering)",
                params.frame_step, params.frame_step
            ),
        ));
    }
    let (mut image, mut ground) = (Vec::new(), Vec::new());
    let mut counts = OutsideCounts::default();
    let (w, h) = (f64::from(params.image_width_px), f64::from(params.image_height_px));
    for (frame, file, text) in frames {
        let t_ns = (frame as f64 * 1e9 / params.numbering_rate_hz).round() as u64;
        let mut de = serde_json::Deserializer::from_str(text);
        let people: Vec<Person> = serde_path_to_error::deserialize(&mut de).map_err(|e| {
            let path = e.path().to_string();
            ParseError::at_path(
                file,
                path,
                "",
                "",
                format!("a WILDTRACK annotation array ({})", e.inner()),
            )
        })?;
        let mut seen = BTreeSet::new();
        for (i, p) in people.iter().enumerate() {
            let at = |field: &str| format!("[{i}].{field}");
            if p.person_id < 0 || !seen.insert(p.person_id) {
                return Err(ParseError::at_path(
                    file,
                    at("personID"),
                    "personID",
                    &p.person_id.to_string(),
                    "an id ≥ 0, once per frame",
                ));
            }
            let cells = i64::from(params.grid_columns) * i64::from(params.grid_rows);
            if !(0..cells).contains(&p.position_id) {
                let expected = format!("a grid cell in 0..{cells}");
                return Err(ParseError::at_path(
                    file,
                    at("positionID"),
                    "positionID",
                    &p.position_id.to_string(),
                    expected,
                ));
            }
            ground.push(GroundTruth {
                t_ns,
                target_id: p.person_id as u64,
                point_in_world_m: params.position_of(p.position_id),
                velocity_mps: None,
            });
            for (k, v) in p.views.iter().enumerate() {
                let at = |field: &str| format!("[{i}].views[{k}].{field}");
                let camera = usize::try_from(v.view_num)
                    .ok()
                    .and_then(|n| params.views.get(n))
                    .ok_or_else(|| {
                        let expected = format!("a view number 0..{}", params.views.len() - 1);
                        ParseError::at_path(file, at("viewNum"), "viewNum", &v.view_num.to_string(), expected)
                    })?;
                if [v.xmin, v.ymin, v.xmax, v.ymax] == [-1.0; 4] {
                    continue;
                }
                if v.xmax <= v.xmin || v.ymax <= v.ymin {
                    let value = format!("[{}, {}, {}, {}]", v.xmin, v.ymin, v.xmax, v.ymax);
                    return Err(ParseError::at_path(
                        file,
                        at("xmin"),
                        "box",
                        &value,
                        "xmin < xmax and ymin < ymax",
                    ));
                }
                let annotated = BoxPx {
                    left_px: v.xmin,
                    top_px: v.ymin,
                    width_px: v.xmax - v.xmin,
                    height_px: v.ymax - v.ymin,
                };
                let fitted = outside::fit(annotated, w, h, params.outside_image).map_err(|r| {
                    let value = format!("[{}, {}, {}, {}]", v.xmin, v.ymin, v.xmax, v.ymax);
                    ParseError::at_path(
                        file,
                        at("xmin"),
                        "box",
                        &value,
                        format!("{} (xmin, ymin, xmax, ymax)", r.expected),
                    )
                })?;
                counts.count(&fitted, || format!("{file}: {} (person {})", at("xmin"), p.person_id));
                let Some(box_in_image) = fitted.bbox() else {
                    continue;
                };
                image.push(ImageTruth {
                    t_ns,
                    frame,
                    camera_id: camera.to_string(),
                    target_id: p.person_id as u64,
                    box_in_image,
                    visibility: None,
                });
            }
        }
    }
    counts.report(provenance, "", &format!("boxes of the {w} × {h} px views"));
    image.sort_by(|a, b| (a.t_ns, &a.camera_id, a.target_id).cmp(&(b.t_ns, &b.camera_id, b.target_id)));
    ground.sort_by_key(|g| (g.t_ns, g.target_id));
    Ok((image, ground))
}

/// One view's calibration files, each as (file name, content).
pub struct ViewCalibration<'a> {
    pub name: &'a str,
    pub intrinsic: (&'a str, &'a str),
    pub extrinsic: (&'a str, &'a str),
}

/// The cameras, one per view in `viewNum` order.
pub fn cameras(calibrations: &[ViewCalibration<'_>], params: &WildtrackParams) -> Result<Vec<Camera>, ParseError> {
    calibrations
        .iter()
        .map(|view| {
            // tvec is in centimetres.
            let pinhole = crate::geometry::pinhole::pinhole_from_opencv_xml(view.intrinsic, view.extrinsic, 0.01)?;
            Ok(Camera {
                camera_id: view.name.to_string(),
                image_width_px: params.image_width_px,
                image_height_px: params.image_height_px,
                frame_rate_hz: params.frame_rate_hz(),
                model: Some(crate::geometry::CameraModel::Pinhole(pinhole)),
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn one(text: &str) -> Result<(Vec<ImageTruth>, Vec<GroundTruth>), ParseError> {
        let mut p = Provenance::new("t", &serde_json::json!({}));
        parse_annotations(
            &[("00000005.json".into(), text.into())],
            &WildtrackParams::default(),
            &mut p,
        )
    }

    #[test]
    fn positions_and_boxes() {
        let text = r#"[{"personID": 7, "positionID": 961, "views": [
            {"viewNum": 0, "xmin": 10, "ymin": 20, "xmax": 30, "ymax": 80},
            {"viewNum": 1, "xmin": -1, "ymin": -1, "xmax": -1, "ymax": -1}]}]"#;
        let (image, ground) = one(text).unwrap();
        assert_eq!(ground[0].point_in_world_m, [-3.0 + 0.025, -9.0 + 0.05]);
        assert_eq!(ground[0].t_ns, 500_000_000);
        assert_eq!(image.len(), 1);
        assert_eq!(image[0].camera_id, "CVLab1");
        assert_eq!(
            image[0].box_in_image,
            BoxPx {
                left_px: 10.0,
                top_px: 20.0,
                width_px: 20.0,
                height_px: 60.0
            }
        );
    }

    #[test]
    fn grid_cells_and_positions_round_trip() {
        let p = WildtrackParams::default();
        for id in [0, 1, 479, 480, 456826, 691199] {
            assert_eq!(p.position_id(p.position_of(id)), Some(id));
        }
        assert_eq!(p.position_id([-3.1, 0.0]), None);
        assert_eq!(p.position_id([0.0, 27.0]), None);
    }

    #[test]
    fn bad_annotations_name_the_json_path() {
        let cases = [
            (
                r#"[{"personID": 1, "positionID": 691200, "views": []}]"#,
                "00000005.json: [0].positionID: positionID: \"691200\": expected a grid cell in 0..691200",
            ),
            (
                r#"[{"personID": 1, "positionID": 3, "views": [{"viewNum": 9, "xmin": 1, "ymin": 1, "xmax": 2, "ymax": 2}]}]"#,
                "00000005.json: [0].views[0].viewNum: viewNum: \"9\": expected a view number 0..6",
            ),
            (
                r#"[{"personID": 1, "positionID": 3, "views": [{"viewNum": 0, "xmin": 5, "ymin": 1, "xmax": 2, "ymax": 2}]}]"#,
                "00000005.json: [0].views[0].xmin: box: \"[5, 1, 2, 2]\": expected xmin < xmax",
            ),
            (
                r#"[{"personID": 1, "positionID": 3, "views": []}, {"personID": 1, "positionID": 4, "views": []}]"#,
                "00000005.json: [1].personID: personID: \"1\": expected an id ≥ 0, once per frame",
            ),
            (
                r#"[{"personID": 1, "positionID": "x", "views": []}]"#,
                "00000005.json: [0].positionID: ",
            ),
        ];
        for (text, expected) in cases {
            let e = one(text).unwrap_err().to_string();
            assert!(e.starts_with(expected), "expected {expected:?}, got {e:?}");
        }
    }
}
