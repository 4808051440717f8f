//! The CityFlow / AI City Challenge multi-camera layout: a scenario folder (`S01`) of camera folders (`c001`),
//! each with `calibration.txt` (the GPS → pixel homography, [`cityflow_calibration_from_text`]), detector
//! output `det/*.txt` and ground truth `gt/gt.txt` in MOTChallenge text (parsed by [`crate::ingest::mot`]),
//! and per scenario the cameras' start times (`cam_timestamp/S01.txt`, lines `c001 0.000`, seconds) and,
//! where present, their frame counts (`cam_framenum/S01.txt`, lines `c001 2110`).
//!
//! Each camera becomes an `argus.Camera` whose homography maps metres on a local tangent plane (x east,
//! y north) to pixels; its detections and truth boxes get data times `offset + (frame − 1) / rate`, so the
//! cameras share one clock. Truth ids are global across the scenario's cameras, as CityFlow's are. Pixels are
//! 0-based, as the AI City Challenge states for its data, unless [`CityflowParams::one_based_pixels`].
//!
//! [`cityflow_calibration_from_text`]: crate::geometry::cityflow_calibration_from_text

use crate::geometry::{CameraModel, CityFlowCalibration};
use crate::ingest::error::ParseError;
use crate::ingest::mot::{self, MotParams};
use crate::ingest::outside::{self, OutsideCounts, OutsideImage};
use crate::log::Provenance;
use crate::scene::{BoxPx, Camera, Detection, ImageTruth};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Parameters of a CityFlow ingest.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct CityflowParams {
    /// Frames per second of cameras that give no rate of their own (a `seqinfo.ini`, or
    /// `camera_frame_rates_hz`); CityFlow's videos are 10 fps.
    pub frame_rate_hz: f64,
    /// Frames per second of single cameras, by camera id (CityFlow's S02 has one 8 fps camera).
    pub camera_frame_rates_hz: BTreeMap<String, f64>,
    /// Image size of cameras whose folder gives none (`seqinfo.ini`, `roi.jpg`), pixels; 0 when unknown.
    pub image_width_px: u32,
    pub image_height_px: u32,
    /// The files' pixels are 1-based (MOTChallenge's convention) rather than 0-based (the AI City
    /// Challenge's).
    pub one_based_pixels: bool,
    /// Where the ground plane's origin lies, latitude and longitude in degrees; `None`: the mean of the
    /// GPS positions that the cameras' bottom-centre pixels see.
    pub origin_deg: Option<[f64; 2]>,
    /// Boxes reaching outside their image (where its size is known): clip, reject or keep (counted).
    pub outside_image: OutsideImage,
    /// The detector's file: a name in each camera's `det/` (with or without `.txt`), or a path relative to
    /// the camera folder (`mtsc/mtsc_tc_mask_rcnn.txt`); `None`: the one file in `det/`.
    pub detector: Option<String>,
}

impl Default for CityflowParams {
    fn default() -> Self {
        CityflowParams {
            frame_rate_hz: 10.0,
            camera_frame_rates_hz: BTreeMap::new(),
            image_width_px: 0,
            image_height_px: 0,
            one_based_pixels: false,
            origin_deg: None,
            outside_image: OutsideImage::Keep,
            detector: None,
        }
    }
}

fn positive(v: f64) -> bool {
    v.is_finite() && v > 0.0
}

impl CityflowParams {
    pub fn validate(&self) -> Result<(), String> {
        if !positive(self.frame_rate_hz) {
            return Err(format!(
                "frame_rate_hz must be a positive number, got {}",
                self.frame_rate_hz
            ));
        }
        if let Some((camera, hz)) = self.camera_frame_rates_hz.iter().find(|(_, hz)| !positive(**hz)) {
            return Err(format!(
                "camera_frame_rates_hz.{camera} must be a positive number, got {hz}"
            ));
        }
        if let Some([lat, lon]) = self.origin_deg {
            if !((-90.0..=90.0).contains(&lat) && (-180.0..=180.0).contains(&lon)) {
                return Err(format!(
                    "origin_deg must be [latitude in [-90, 90], longitude in [-180, 180]], got [{lat}, {lon}]"
                ));
            }
        }
        Ok(())
    }
}

/// A per-camera table of one value per camera, `c001 0.000` (whitespace-separated), as
/// `cam_timestamp/S01.txt` (start times, seconds) and `cam_framenum/S01.txt` (frame counts) are laid out.
#[derive(Clone, Debug, PartialEq)]
pub struct CameraTable<T> {
    pub file: String,
    /// Camera id → (value, line).
    pub entries: BTreeMap<String, (T, u64)>,
}

impl<T> CameraTable<T> {
    /// `parse` turns a value into what the file holds, or says what was expected.
    fn parse(file: &str, text: &str, parse: impl Fn(&str) -> Result<T, &'static str>) -> Result<Self, ParseError> {
        let mut entries = BTreeMap::new();
        for (k, raw) in text.lines().enumerate() {
            let line = k as u64 + 1;
            let l = raw.trim();
            if l.is_empty() {
                continue;
            }
            let fields: Vec<&str> = l.split_whitespace().collect();
            let [camera, value] = fields[..] else {
                return Err(ParseError::at_line(file, line, "", l, "2 columns: camera value"));
            };
            let v = parse(value).map_err(|expected| ParseError::at_line(file, line, camera, value, expected))?;
            if entries.insert(camera.to_string(), (v, line)).is_some() {
                return Err(ParseError::at_line(file, line, "camera", camera, "one line per camera"));
            }
        }
        Ok(CameraTable {
            file: file.into(),
            entries,
        })
    }

    pub fn get(&self, camera: &str) -> Option<&T> {
        self.entries.get(camera).map(|(v, _)| v)
    }

    /// The value of a camera that must have one.
    pub fn require(&self, camera: &str) -> Result<&T, ParseError> {
        self.get(camera)
            .ok_or_else(|| ParseError::in_file(&self.file, "camera", camera, "a line for every camera folder"))
    }

    /// Refuses a line for a camera that has no folder.
    pub fn check_known<'a>(&self, cameras: impl IntoIterator<Item = &'a str> + Clone) -> Result<(), ParseError> {
        for (camera, (_, line)) in &self.entries {
            if !cameras.clone().into_iter().any(|c| c == camera) {
                let folders: Vec<&str> = cameras.clone().into_iter().collect();
                return Err(ParseError::at_line(
                    &self.file,
                    *line,
                    "camera",
                    camera,
                    format!("a camera folder of the scenario ({})", folders.join(", ")),
                ));
            }
        }
        Ok(())
    }
}

/// `cam_timestamp/S01.txt`: each camera's start time in seconds on the scenario's clock.
pub fn parse_offsets(file: &str, text: &str) -> Result<CameraTable<f64>, ParseError> {
    CameraTable::parse(file, text, |v| {
        v.parse::<f64>()
            .ok()
            .filter(|s| s.is_finite() && *s >= 0.0)
            .ok_or("a start time in seconds, a finite number ≥ 0")
    })
}

/// `cam_framenum/S01.txt`: each camera's number of frames.
pub fn parse_frame_counts(file: &str, text: &str) -> Result<CameraTable<u64>, ParseError> {
    CameraTable::parse(file, text, |v| {
        v.parse::<u64>().map_err(|_| "a frame count, a whole number ≥ 0")
    })
}

/// The width and height of a JPEG image from its frame header (CityFlow's `roi.jpg` has the video's size);
/// `None` if the bytes are not a JPEG or end before a frame header.
pub fn jpeg_size(bytes: &[u8]) -> Option<(u32, u32)> {
    if bytes.get(..2)? != [0xFF, 0xD8] {
        return None;
    }
    let mut at = 2;
    loop {
        // Markers may be padded with fill bytes 0xFF.
        while *bytes.get(at)? == 0xFF && *bytes.get(at + 1)? == 0xFF {
            at += 1;
        }
        if *bytes.get(at)? != 0xFF {
            return None;
        }
        let marker = *bytes.get(at + 1)?;
        let length = usize::from(u16::from_be_bytes([*bytes.get(at + 2)?, *bytes.get(at + 3)?]));
        // Start-of-frame markers: C0–CF less DHT (C4), JPG (C8) and DAC (CC).
        if (0xC0..=0xCF).contains(&marker) && ![0xC4, 0xC8, 0xCC].contains(&marker) {
            let h = u16::from_be_bytes([*bytes.get(at + 5)?, *bytes.get(at + 6)?]);
            let w = u16::from_be_bytes([*bytes.get(at + 7)?, *bytes.get(at + 8)?]);
            return (w > 0 && h > 0).then_some((u32::from(w), u32::from(h)));
        }
        if marker == 0xD9 || marker == 0xDA || length < 2 {
            return None;
        }
        at += 2 + length;
    }
}

/// One camera of the scenario, as the folder describes it once its files are read.
#[derive(Clone, Debug)]
pub struct CameraSetup {
    pub camera_id: String,
    pub calibration: CityFlowCalibration,
    pub image_width_px: u32,
    pub image_height_px: u32,
    pub frame_rate_hz: f64,
    /// Start time on the scenario's clock, nanoseconds.
    pub offset_ns: u64,
    /// Frames in the camera's video, when `cam_framenum` gives it.
    pub frame_count: Option<u64>,
}

/// The default ground origin: the mean GPS position of the cameras' bottom-centre pixels (the road nearest
/// each camera), over cameras of known image size; `None` when none is known.
pub fn default_origin(cameras: &[CameraSetup]) -> Option<[f64; 2]> {
    let seen: Vec<[f64; 2]> = cameras
        .iter()
        .filter(|c| c.image_width_px > 0 && c.image_height_px > 0)
        .filter_map(|c| {
            let pixel = [f64::from(c.image_width_px) / 2.0, f64::from(c.image_height_px)];
            c.calibration.gps_of_pixel(pixel)
        })
        .collect();
    if seen.is_empty() {
        return None;
    }
    let n = seen.len() as f64;
    Some([
        seen.iter().map(|p| p[0]).sum::<f64>() / n,
        seen.iter().map(|p| p[1]).sum::<f64>() / n,
    ])
}

/// The camera record: its homography from the tangent plane at `origin_deg` to its pixels.
pub fn camera_record(setup: &CameraSetup, calibration_file: &str, origin_deg: [f64; 2]) -> Result<Camera, ParseError> {
    let homography = setup.calibration.to_homography(origin_deg).map_err(|e| {
        ParseError::in_file(
            calibration_file,
            "Homography matrix",
            &format!("{:?}", setup.calibration.image_from_gps),
            format!("a homography usable on the ground around {origin_deg:?} (degrees): {e}"),
        )
    })?;
    Ok(Camera {
        camera_id: setup.camera_id.clone(),
        image_width_px: setup.image_width_px,
        image_height_px: setup.image_height_px,
        frame_rate_hz: setup.frame_rate_hz,
        model: Some(CameraModel::Homography(homography)),
    })
}

/// What one camera's boxes went through: the outside-image policy and the frame count.
#[derive(Debug, Default)]
pub struct CameraCounts {
    pub outside: OutsideCounts,
    /// Rows past the camera's last frame (`cam_framenum`), dropped.
    pub past_last_frame: outside::Tally,
}

impl CameraCounts {
    /// Puts the counts into the provenance; `what` names the records ("detection boxes").
    pub fn report(&self, provenance: &mut Provenance, what: &str) {
        self.outside.report(provenance, "", what);
        if self.past_last_frame.count > 0 {
            provenance.add_diagnostic(
                "cityflow_frame_past_framenum_dropped",
                self.past_last_frame.count,
                format!(
                    "{what} in frames past their camera's frame count (cam_framenum), dropped; first: {}",
                    self.past_last_frame.first
                ),
            );
        }
    }
}

/// The parameters the MOTChallenge parser reads one camera's files with: no image check there, since the
/// pixel convention is settled here first.
fn mot_params(setup: &CameraSetup) -> MotParams {
    MotParams {
        sequence: setup.camera_id.clone(),
        frame_rate_hz: setup.frame_rate_hz,
        image_width_px: 0,
        image_height_px: 0,
        outside_image: OutsideImage::Keep,
        allow_empty: true,
    }
}

/// The line of `text` whose first two columns are `frame` and `id` (for an error's position; 0 if none).
fn line_of(text: &str, frame: u64, id: Option<u64>) -> u64 {
    let id = id.map_or(-1.0, |i| i as f64);
    text.lines()
        .position(|l| {
            let mut f = l
                .split(|c: char| c == ',' || c.is_whitespace())
                .filter(|w| !w.is_empty());
            let (a, b) = (
                f.next().and_then(|w| w.parse::<f64>().ok()),
                f.next().and_then(|w| w.parse::<f64>().ok()),
            );
            a == Some(frame as f64) && b == Some(id)
        })
        .map_or(0, |k| k as u64 + 1)
}

/// Moves one box onto argus's conventions and the image: the pixel origin, then the outside-image policy.
/// `None`: dropped (and counted).
#[allow(clippy::too_many_arguments)]
fn settle(
    mut b: BoxPx,
    frame: u64,
    id: Option<u64>,
    file: &str,
    text: &str,
    setup: &CameraSetup,
    params: &CityflowParams,
    counts: &mut CameraCounts,
) -> Result<Option<BoxPx>, ParseError> {
    if setup.frame_count.is_some_and(|n| frame > n) {
        counts.past_last_frame.add(|| {
            format!(
                "{file}:{}: frame {frame} of a camera with {} frames",
                line_of(text, frame, id),
                setup.frame_count.unwrap_or(0)
            )
        });
        return Ok(None);
    }
    if !params.one_based_pixels {
        // The MOTChallenge parser took the pixels as 1-based.
        b.left_px += 1.0;
        b.top_px += 1.0;
    }
    let (w, h) = (f64::from(setup.image_width_px), f64::from(setup.image_height_px));
    if w == 0.0 || h == 0.0 {
        return Ok(Some(b));
    }
    let fitted = outside::fit(b, w, h, params.outside_image)
        .map_err(|r| ParseError::at_line(file, line_of(text, frame, id), "box", &r.value, r.expected))?;
    counts
        .outside
        .count(&fitted, || format!("{file}:{}: box {:?}", line_of(text, frame, id), b));
    Ok(fitted.bbox())
}

/// A record's box and time (to be settled) and its frame and id (to name it in errors).
type RecordParts<T> = fn(&mut T) -> (&mut BoxPx, &mut u64, u64, Option<u64>);

/// [`settle`]s every record in place (the records are many, and a second list of them would be as large) and
/// moves it onto the scenario's clock; `parts` gives a record's box, time, frame and id.
#[allow(clippy::too_many_arguments)]
fn settle_all<T>(
    rows: &mut Vec<T>,
    parts: RecordParts<T>,
    file: &str,
    text: &str,
    setup: &CameraSetup,
    params: &CityflowParams,
    counts: &mut CameraCounts,
) -> Result<(), ParseError> {
    let mut error = None;
    rows.retain_mut(|r| {
        if error.is_some() {
            return false;
        }
        let (bbox, t_ns, frame, id) = parts(r);
        match settle(*bbox, frame, id, file, text, setup, params, counts) {
            Ok(Some(b)) => {
                *bbox = b;
                *t_ns += setup.offset_ns;
                true
            }
            Ok(None) => false,
            Err(e) => {
                error = Some(e);
                false
            }
        }
    });
    error.map_or(Ok(()), Err)
}

fn truth_parts(g: &mut ImageTruth) -> (&mut BoxPx, &mut u64, u64, Option<u64>) {
    (&mut g.box_in_image, &mut g.t_ns, g.frame, Some(g.target_id))
}

fn detection_parts(d: &mut Detection) -> (&mut BoxPx, &mut u64, u64, Option<u64>) {
    (&mut d.box_in_image, &mut d.t_ns, d.frame, d.track_id)
}

/// One camera's detector output (`det/*.txt`): boxes on the scenario's clock.
pub fn parse_detections(
    file: &str,
    text: &str,
    setup: &CameraSetup,
    params: &CityflowParams,
    counts: &mut CameraCounts,
    provenance: &mut Provenance,
) -> Result<Vec<Detection>, ParseError> {
    let mut rows = mot::parse_results(file, text, &mot_params(setup), provenance)?;
    settle_all(&mut rows, detection_parts, file, text, setup, params, counts)?;
    Ok(rows)
}

/// One camera's ground truth (`gt/gt.txt`): boxes with the scenario's global ids on its clock.
pub fn parse_truth(
    file: &str,
    text: &str,
    setup: &CameraSetup,
    params: &CityflowParams,
    counts: &mut CameraCounts,
    provenance: &mut Provenance,
) -> Result<Vec<ImageTruth>, ParseError> {
    let mut rows = mot::parse_ground_truth(file, text, &mot_params(setup), provenance)?;
    settle_all(&mut rows, truth_parts, file, text, setup, params, counts)?;
    Ok(rows)
}

/// The records of several lists, each in time order, in time order; equal times in list order (what a stable
/// sort of the lists laid end to end gives, without moving a record).
pub fn by_time<T>(lists: &[Vec<T>], t_ns: impl Fn(&T) -> u64) -> impl Iterator<Item = &T> {
    use std::cmp::Reverse;
    use std::collections::BinaryHeap;
    let mut heads: BinaryHeap<Reverse<(u64, usize, usize)>> = lists
        .iter()
        .enumerate()
        .filter_map(|(k, list)| list.first().map(|r| Reverse((t_ns(r), k, 0))))
        .collect();
    std::iter::from_fn(move || {
        let Reverse((_, k, i)) = heads.pop()?;
        if let Some(next) = lists[k].get(i + 1) {
            heads.push(Reverse((t_ns(next), k, i + 1)));
        }
        Some(&lists[k][i])
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::cityflow_calibration_from_text;

    fn setup() -> CameraSetup {
        CameraSetup {
            camera_id: "c001".into(),
            calibration: cityflow_calibration_from_text("calibration.txt", "Homography matrix: 1 0 0;0 1 0;0 0 1\n")
                .unwrap(),
            image_width_px: 100,
            image_height_px: 50,
            frame_rate_hz: 10.0,
            offset_ns: 2_500_000_000,
            frame_count: Some(3),
        }
    }

    #[test]
    fn offsets_and_frame_counts_parse_and_bad_lines_are_named() {
        let o = parse_offsets("S01.txt", "c001 0\nc002 1.640\n\n").unwrap();
        assert_eq!(o.get("c002"), Some(&1.64));
        assert_eq!(o.check_known(["c001", "c002", "c003"]), Ok(()));
        let e = o.check_known(["c001"]).unwrap_err().to_string();
        assert_eq!(
            e,
            r#"S01.txt:2: camera: "c002": expected a camera folder of the scenario (c001)"#
        );
        let e = o.require("c003").unwrap_err().to_string();
        assert_eq!(e, r#"S01.txt: camera: "c003": expected a line for every camera folder"#);
        let e = parse_offsets("S01.txt", "c001 0\nc002 -1\n").unwrap_err().to_string();
        assert_eq!(
            e,
            r#"S01.txt:2: c002: "-1": expected a start time in seconds, a finite number ≥ 0"#
        );
        let e = parse_offsets("S01.txt", "c001 0 1\n").unwrap_err().to_string();
        assert_eq!(e, r#"S01.txt:1: "c001 0 1": expected 2 columns: camera value"#);
        let e = parse_offsets("S01.txt", "c001 0\nc001 1\n").unwrap_err().to_string();
        assert_eq!(e, r#"S01.txt:2: camera: "c001": expected one line per camera"#);
        let n = parse_frame_counts("S01.txt", "c001 2110\n").unwrap();
        assert_eq!(n.get("c001"), Some(&2110));
        assert!(parse_frame_counts("S01.txt", "c001 2.5\n").is_err());
    }

    #[test]
    fn boxes_get_the_scenario_clock_zero_based_pixels_and_the_frame_count() {
        let mut p = Provenance::new("t", &serde_json::json!({}));
        let mut counts = CameraCounts::default();
        let text = "1,-1,10,20,5,6,0.9,-1,-1,-1\n3,-1,0,0,5,6,0.8,-1,-1,-1\n4,-1,1,1,5,6,0.7,-1,-1,-1\n";
        let params = CityflowParams::default();
        let d = parse_detections("det.txt", text, &setup(), &params, &mut counts, &mut p).unwrap();
        assert_eq!(d.len(), 2);
        assert_eq!(
            (d[0].t_ns, d[0].box_in_image.left_px, d[0].box_in_image.top_px),
            (2_500_000_000, 10.0, 20.0)
        );
        assert_eq!(
            (d[1].t_ns, d[1].frame, d[1].box_in_image.left_px),
            (2_700_000_000, 3, 0.0)
        );
        assert_eq!(counts.past_last_frame.count, 1);
        assert!(
            counts.past_last_frame.first.starts_with("det.txt:3: frame 4"),
            "{}",
            counts.past_last_frame.first
        );
        let one_based = CityflowParams {
            one_based_pixels: true,
            outside_image: OutsideImage::Reject,
            ..CityflowParams::default()
        };
        let e = parse_detections("det.txt", text, &setup(), &one_based, &mut counts, &mut p)
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with(r#"det.txt:2: box: "[-1, -1, 5, 6]": expected a box"#),
            "{e}"
        );
    }

    #[test]
    fn truth_keeps_its_ids_and_the_default_origin_is_where_the_cameras_look() {
        let mut p = Provenance::new("t", &serde_json::json!({}));
        let mut counts = CameraCounts::default();
        let g = parse_truth(
            "gt.txt",
            "2,7,10,20,5,6,1,-1,-1,-1\n",
            &setup(),
            &CityflowParams::default(),
            &mut counts,
            &mut p,
        )
        .unwrap();
        assert_eq!((g[0].target_id, g[0].t_ns, g[0].frame), (7, 2_600_000_000, 2));
        // The identity "homography" puts pixel (50, 50) at latitude 50, longitude 50.
        assert_eq!(default_origin(&[setup()]), Some([50.0, 50.0]));
        let unknown = CameraSetup {
            image_width_px: 0,
            ..setup()
        };
        assert_eq!(default_origin(&[unknown]), None);
    }

    #[test]
    fn lists_in_time_order_merge_as_a_stable_sort_would() {
        let lists = vec![vec![(1, 'a'), (5, 'b')], vec![], vec![(1, 'c'), (2, 'd'), (9, 'e')]];
        let merged: Vec<char> = by_time(&lists, |r| r.0).map(|r| r.1).collect();
        assert_eq!(merged, ['a', 'c', 'd', 'b', 'e']);
    }

    #[test]
    fn jpeg_sizes_come_from_the_frame_header() {
        // SOI, an APP0 segment of 4 bytes, SOF0 with height 480 and width 640.
        let jpeg = [
            0xFF, 0xD8, 0xFF, 0xE0, 0x00, 0x04, 0x00, 0x00, 0xFF, 0xC0, 0x00, 0x0B, 0x08, 0x01, 0xE0, 0x02, 0x80, 0x01,
            0x01, 0x11, 0x00,
        ];
        assert_eq!(jpeg_size(&jpeg), Some((640, 480)));
        assert_eq!(jpeg_size(&jpeg[..10]), None);
        assert_eq!(jpeg_size(b"\x89PNG...."), None);
    }
}
