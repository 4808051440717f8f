//! CVML XML as in PETS 2009 (A. Milan) and CAVIAR ground truth:
//! `<dataset><frame number="N"><objectlist><object id="I"><box xc yc w h/>...`.
//!
//! Box centre and size are in pixels (left = xc − w/2, top = yc − h/2); frames are 0-based in PETS 2009.
//! Other elements (CAVIAR's `body`, `appearance`, `hypothesislist`, ...) are skipped. Frames must come in
//! increasing order, and an object id appears once per frame.

use crate::ingest::error::ParseError;
use crate::ingest::outside::{self, OutsideCounts, OutsideImage};
use crate::scene::BoxPx;
use quick_xml::events::{BytesStart, Event};
use quick_xml::Reader;
use std::collections::BTreeSet;

/// One annotated box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CvmlBox {
    pub frame: u64,
    pub object_id: u64,
    pub box_in_image: BoxPx,
    /// The line of its `<box>` element (for errors).
    pub line: u64,
}

/// Line (1-based) of a byte offset.
fn line_of(text: &str, offset: u64) -> u64 {
    let end = (offset as usize).min(text.len());
    text.as_bytes()[..end].iter().filter(|&&b| b == b'\n').count() as u64 + 1
}

/// Lines of increasing offsets, counted incrementally (the reader only moves forward).
struct LineCounter<'a> {
    text: &'a [u8],
    offset: usize,
    line: u64,
}

impl LineCounter<'_> {
    fn at(&mut self, offset: u64) -> u64 {
        let end = (offset as usize).min(self.text.len());
        if end >= self.offset {
            self.line += self.text[self.offset..end].iter().filter(|&&b| b == b'\n').count() as u64;
            self.offset = end;
        }
        self.line
    }
}

/// The attributes of an element, unescaped, in document order.
fn attributes(file: &str, text: &str, offset: u64, e: &BytesStart<'_>) -> Result<Vec<(String, String)>, ParseError> {
    let name = String::from_utf8_lossy(e.name().as_ref()).into_owned();
    let mut out = Vec::new();
    for a in e.attributes() {
        let a = a.map_err(|err| {
            ParseError::at_line(
                file,
                line_of(text, offset),
                &name,
                &err.to_string(),
                "well-formed attributes",
            )
        })?;
        let key = String::from_utf8_lossy(a.key.as_ref()).into_owned();
        let value = a
            .unescape_value()
            .map_err(|err| ParseError::at_line(file, line_of(text, offset), &key, &err.to_string(), "a valid value"))?;
        out.push((key, value.into_owned()));
    }
    Ok(out)
}

/// Parses a CVML file into boxes, in file order (frames increasing).
pub fn parse(file: &str, text: &str) -> Result<Vec<CvmlBox>, ParseError> {
    let mut reader = Reader::from_str(text);
    let mut boxes = Vec::new();
    let mut frame: Option<u64> = None;
    let mut object: Option<u64> = None;
    let mut seen_in_frame = BTreeSet::new();
    let mut seen_frames = BTreeSet::new();
    let mut dataset_seen = false;
    let mut dataset_closed = false;
    let mut lines = LineCounter {
        text: text.as_bytes(),
        offset: 0,
        line: 1,
    };
    loop {
        let offset = reader.buffer_position();
        let event = reader.read_event().map_err(|e| {
            ParseError::at_line(
                file,
                line_of(text, reader.error_position()),
                "",
                &e.to_string(),
                "well-formed XML",
            )
        })?;
        let line = lines.at(offset);
        let (element, is_empty) = match &event {
            Event::Start(e) => (e, false),
            Event::Empty(e) => (e, true),
            Event::End(e) => {
                match e.name().as_ref() {
                    b"frame" => frame = None,
                    b"object" => object = None,
                    b"dataset" => dataset_closed = true,
                    _ => {}
                }
                continue;
            }
            Event::Eof => break,
            _ => continue,
        };
        let attrs = attributes(file, text, offset, element)?;
        let get = |key: &str| attrs.iter().find(|(k, _)| k == key).map(|(_, v)| v.as_str());
        match element.name().as_ref() {
            b"dataset" => dataset_seen = true,
            b"frame" => {
                let value = get("number").unwrap_or("");
                let n = whole(value)
                    .ok_or_else(|| ParseError::at_line(file, line, "frame number", value, "a frame number ≥ 0"))?;
                if let Some(&last) = seen_frames.last() {
                    if n <= last {
                        return Err(ParseError::at_line(
                            file,
                            line,
                            "frame number",
                            value,
                            format!("frames in increasing order (after frame {last})"),
                        ));
                    }
                }
                seen_frames.insert(n);
                seen_in_frame.clear();
                frame = (!is_empty).then_some(n);
            }
            b"object" => {
                let Some(f) = frame else {
                    return Err(ParseError::at_line(
                        file,
                        line,
                        "object",
                        "",
                        "an object inside a frame's objectlist",
                    ));
                };
                let value = get("id").unwrap_or("");
                let id = whole(value).ok_or_else(|| {
                    ParseError::at_line(
                        file,
                        line,
                        &format!("frame[number={f}]/objectlist/object id"),
                        value,
                        "an id ≥ 0",
                    )
                })?;
                if !seen_in_frame.insert(id) {
                    return Err(ParseError::at_line(
                        file,
                        line,
                        &format!("frame[number={f}]/objectlist/object id"),
                        value,
                        format!("each object id once per frame (frame {f} has id {id} twice)"),
                    ));
                }
                object = (!is_empty).then_some(id);
            }
            b"box" => {
                let (Some(f), Some(id)) = (frame, object) else {
                    return Err(ParseError::at_line(file, line, "box", "", "a box inside an object"));
                };
                let path = format!("frame[number={f}]/objectlist/object[id={id}]/box");
                let number = |key: &str| -> Result<f64, ParseError> {
                    let value = get(key).unwrap_or("");
                    match value.trim().parse::<f64>() {
                        Ok(v) if v.is_finite() => Ok(v),
                        _ => Err(ParseError::at_line(
                            file,
                            line,
                            &format!("{path} {key}"),
                            value,
                            "a finite number",
                        )),
                    }
                };
                let (xc, yc, w, h) = (number("xc")?, number("yc")?, number("w")?, number("h")?);
                for (key, v) in [("w", w), ("h", h)] {
                    if v <= 0.0 {
                        return Err(ParseError::at_line(
                            file,
                            line,
                            &format!("{path} {key}"),
                            &v.to_string(),
                            "a size > 0",
                        ));
                    }
                }
                let box_in_image = BoxPx {
                    left_px: xc - w / 2.0,
                    top_px: yc - h / 2.0,
                    width_px: w,
                    height_px: h,
                };
                boxes.push(CvmlBox {
                    frame: f,
                    object_id: id,
                    box_in_image,
                    line,
                });
            }
            _ => {}
        }
    }
    if !dataset_seen {
        return Err(ParseError::in_file(
            file,
            "dataset",
            "",
            "a CVML document (<dataset> root element)",
        ));
    }
    // A file cut between two elements is well-formed up to its end; only the missing close tells.
    if !dataset_closed {
        return Err(ParseError::at_line(
            file,
            line_of(text, text.len() as u64),
            "dataset",
            "",
            "</dataset> closing the document (the file ends before it: cut short?)",
        ));
    }
    Ok(boxes)
}

/// A whole number ≥ 0 written as an integer.
fn whole(text: &str) -> Option<u64> {
    text.trim().parse::<u64>().ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = r#"<?xml version="1.0"?>
<dataset>
  <frame number="0"><objectlist>
    <object id="9"><box h="10" w="4" xc="100" yc="50"/></object>
    <object id="3"><box h="8" w="2" xc="10" yc="20"/></object>
  </objectlist></frame>
  <frame number="2"><objectlist/></frame>
  <frame number="3"><objectlist>
    <object id="9"><orientation>90</orientation><box h="10" w="4" xc="101" yc="50"/></object>
  </objectlist></frame>
</dataset>"#;

    #[test]
    fn boxes_come_out_with_corner_coordinates() {
        let b = parse("a.xml", GOOD).unwrap();
        assert_eq!(b.len(), 3);
        assert_eq!(
            b[0],
            CvmlBox {
                frame: 0,
                object_id: 9,
                box_in_image: BoxPx {
                    left_px: 98.0,
                    top_px: 45.0,
                    width_px: 4.0,
                    height_px: 10.0
                },
                line: 4
            }
        );
        assert_eq!((b[2].frame, b[2].object_id), (3, 9));
    }

    #[test]
    fn bad_documents_name_line_element_value_and_expectation() {
        let cases = [
            (
                GOOD.replace(r#"h="8""#, r#"h="NaN""#),
                r#"a.xml:5: frame[number=0]/objectlist/object[id=3]/box h: "NaN": expected a finite number"#,
            ),
            (
                GOOD.replace(r#"w="2""#, r#"w="-2""#),
                r#"a.xml:5: frame[number=0]/objectlist/object[id=3]/box w: "-2": expected a size > 0"#,
            ),
            (
                GOOD.replace(r#"id="3""#, r#"id="9""#),
                "a.xml:5: frame[number=0]/objectlist/object id: \"9\": expected each object id once per frame",
            ),
            (
                GOOD.replace(r#"number="3""#, r#"number="1""#),
                "a.xml:8: frame number: \"1\": expected frames in increasing order (after frame 2)",
            ),
            (
                GOOD.replace(r#"number="2""#, r#"number="x""#),
                "a.xml:7: frame number: \"x\": expected a frame number ≥ 0",
            ),
            (
                GOOD.replace(
                    "</objectlist></frame>\n  <frame number=\"2\">",
                    "</objectlist>\n  <frame number=\"2\">",
                ),
                "a.xml:",
            ),
            ("<other/>".to_string(), "a.xml: dataset: \"\": expected a CVML document"),
        ];
        for (text, expected) in cases {
            let e = parse("a.xml", &text).unwrap_err().to_string();
            assert!(e.starts_with(expected), "expected {expected:?}, got {e:?}");
        }
    }
}

/// Parameters of a CVML ingest.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct CvmlParams {
    /// Frames per second of the annotated sequence (PETS 2009: about 7).
    pub frame_rate_hz: f64,
    /// The camera the annotations belong to; empty for the first calibration given.
    pub view: String,
    /// Also give every other calibrated view boxes, by projecting a person-sized 3-D box at each ground
    /// position (the active-camera replay needs them).
    pub project_views: bool,
    /// The 3-D box of a person: width, depth, height in metres.
    pub person_size_m: [f64; 3],
    /// Annotated boxes reaching outside the image: clip (default), reject or keep, counted (see
    /// [`crate::ingest::outside`]). Boxes projected into other views are their visible part: clipped
    /// (counted) under `clip` and `reject`, as they are under `keep`.
    pub outside_image: OutsideImage,
}

impl Default for CvmlParams {
    fn default() -> Self {
        CvmlParams {
            frame_rate_hz: 7.0,
            view: String::new(),
            project_views: false,
            person_size_m: [0.5, 0.5, 1.8],
            outside_image: OutsideImage::Clip,
        }
    }
}

impl CvmlParams {
    pub fn validate(&self) -> Result<(), String> {
        if !(self.frame_rate_hz.is_finite() && self.frame_rate_hz > 0.0) {
            return Err(format!(
                "frame_rate_hz must be a positive number, got {}",
                self.frame_rate_hz
            ));
        }
        if self.person_size_m.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
            return Err(format!(
                "person_size_m must be three positive numbers, got {:?}",
                self.person_size_m
            ));
        }
        Ok(())
    }
}

/// Builds the scene: the annotated view's boxes as image truth, their foot points on the ground through that
/// view's calibration as ground truth, optionally boxes projected into the other views, and the viz.
/// Foot points whose ray misses the ground are dropped and counted; boxes reaching outside their image
/// follow `outside_image`. `file` is the annotations' name (for errors).
pub fn scene(
    file: &str,
    boxes: &[CvmlBox],
    cameras: Vec<crate::scene::Camera>,
    params: &CvmlParams,
    provenance: &mut crate::log::Provenance,
) -> Result<crate::ingest::Scene, String> {
    use crate::geometry::Projection;
    use crate::scene::{GroundTruth, ImageTruth};
    let view = if params.view.is_empty() {
        cameras
            .first()
            .map(|c| c.camera_id.clone())
            .ok_or("no calibration given")?
    } else {
        params.view.clone()
    };
    let annotated = cameras
        .iter()
        .find(|c| c.camera_id == view)
        .ok_or_else(|| format!("view {view:?} is not among the calibrations ({})", ids(&cameras)))?;
    let model = annotated
        .model
        .as_ref()
        .ok_or_else(|| format!("view {view} has no calibration"))?;
    let t_ns = |frame: u64| (frame as f64 * 1e9 / params.frame_rate_hz).round() as u64;

    let mut out = crate::ingest::Scene::default();
    let mut counts = OutsideCounts::default();
    let (w, h) = (
        f64::from(annotated.image_width_px),
        f64::from(annotated.image_height_px),
    );
    for b in boxes {
        let t = t_ns(b.frame);
        let fitted = outside::fit(b.box_in_image, w, h, params.outside_image).map_err(|r| {
            let field = format!("frame[number={}]/objectlist/object[id={}]/box", b.frame, b.object_id);
            ParseError::at_line(file, b.line, &field, &r.value, r.expected).to_string()
        })?;
        counts.count(&fitted, || {
            format!("{file}:{}: frame {}, object {}", b.line, b.frame, b.object_id)
        });
        let Some(box_in_image) = fitted.bbox() else {
            continue;
        };
        out.image_truth.push(ImageTruth {
            t_ns: t,
            frame: b.frame,
            camera_id: view.clone(),
            target_id: b.object_id,
            box_in_image,
            visibility: None,
        });
        // The foot point as annotated: a clipped box keeps the target's ground position.
        match model.ground_point(b.box_in_image.foot_point()) {
            Some(p) => out.ground_truth.push(GroundTruth {
                t_ns: t,
                target_id: b.object_id,
                point_in_world_m: p,
                velocity_mps: None,
            }),
            None => provenance.add_diagnostic(
                "cvml_foot_point_above_horizon",
                1,
                format!(
                    "frame {}, object {}: the foot point's ray misses the ground; no ground position",
                    b.frame, b.object_id
                ),
            ),
        }
    }
    counts.report(
        provenance,
        "",
        &format!("annotated boxes of view {view} ({w} × {h} px)"),
    );
    if params.project_views {
        let frame_of: std::collections::BTreeMap<u64, u64> = boxes.iter().map(|b| (t_ns(b.frame), b.frame)).collect();
        // Projected boxes are the visible part of the person: never a reason to reject the input.
        let policy = match params.outside_image {
            OutsideImage::Keep => OutsideImage::Keep,
            OutsideImage::Clip | OutsideImage::Reject => OutsideImage::Clip,
        };
        // A person wholly outside a view is not seen there (no record is lost); a box cut by the border is
        // counted under its own codes, apart from the annotated boxes.
        let mut projected = OutsideCounts::default();
        for camera in cameras.iter().filter(|c| c.camera_id != view) {
            let Some(m) = &camera.model else { continue };
            let (w, h) = (f64::from(camera.image_width_px), f64::from(camera.image_height_px));
            for g in &out.ground_truth {
                let Some(whole) = project_person(m, g.point_in_world_m, params.person_size_m) else {
                    continue;
                };
                let fitted = outside::fit(whole, w, h, policy).expect("clip and keep refuse nothing");
                if fitted != outside::Fitted::Dropped {
                    projected.count(&fitted, || {
                        format!("view {}, t {} ns, target {}", camera.camera_id, g.t_ns, g.target_id)
                    });
                }
                if let Some(bbox) = fitted.bbox() {
                    out.image_truth.push(ImageTruth {
                        t_ns: g.t_ns,
                        frame: frame_of[&g.t_ns],
                        camera_id: camera.camera_id.clone(),
                        target_id: g.target_id,
                        box_in_image: bbox,
                        visibility: None,
                    });
                }
            }
        }
        out.image_truth
            .sort_by(|a, b| (a.t_ns, &a.camera_id, a.target_id).cmp(&(b.t_ns, &b.camera_id, b.target_id)));
        projected.report(provenance, "projected_", "boxes projected into the other views");
    }
    out.viz = crate::scene::viz::ground_truth_scene(&cameras, &out.ground_truth, &Default::default());
    out.cameras = cameras;
    Ok(out)
}

/// The image box of a person-sized 3-D box standing at `point` on the ground (its corners' bounding box);
/// `None` when any corner is behind the camera.
fn project_person(model: &crate::geometry::CameraModel, [x, y]: [f64; 2], [w, d, h]: [f64; 3]) -> Option<BoxPx> {
    use crate::geometry::Projection;
    let (mut x0, mut y0, mut x1, mut y1) = (f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY);
    for (dx, dy) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
        for z in [0.0, h] {
            let [u, v] = model.project(nalgebra::Point3::new(x + dx * w / 2.0, y + dy * d / 2.0, z))?;
            (x0, y0, x1, y1) = (x0.min(u), y0.min(v), x1.max(u), y1.max(v));
        }
    }
    Some(BoxPx {
        left_px: x0,
        top_px: y0,
        width_px: x1 - x0,
        height_px: y1 - y0,
    })
}

fn ids(cameras: &[crate::scene::Camera]) -> String {
    cameras
        .iter()
        .map(|c| c.camera_id.as_str())
        .collect::<Vec<_>>()
        .join(", ")
}
