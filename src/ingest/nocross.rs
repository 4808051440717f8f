//! The NOCrossCamera-style formats (our definition; the dataset itself is not public): `cameras.json`,
//! `areas.json`, `detections.csv`, `gps.csv` and `identities.csv`, documented with examples in
//! `schemas/README.md`. This module parses and validates them into scene records, and formats the CSV rows
//! that `argus synth town` writes, so that reader and writer cannot disagree.
//!
//! Parsers take contents (`&str`) or readers and the file's name (for errors), never paths. The CSV readers
//! are iterators that validate row by row, so that a long recording streams through in constant memory.

use crate::geometry::{CameraModel, Projection};
use crate::ingest::error::{ParseError, Position};
pub use crate::ingest::outside::Tally;
use crate::ingest::outside::{self, Fitted, OutsideCounts, OutsideImage};
use crate::scene::traffic::{AreaLink, AreaRole, CrossCameraIdentity, GeoArea, GeoOrigin, GpsFix, ImageArea};
use crate::scene::{BoxPx, Camera, Detection};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;
use std::io::Read;

/// The class labels of the format, in the order of the confusion matrices.
pub const CLASSES: [&str; 5] = ["human", "sedan", "suv", "pickup", "other"];

/// Number of colour-histogram bins per channel (hue, saturation, value).
pub const BINS_PER_CHANNEL: usize = 8;

/// How far a histogram channel's bins may sum from 1 before the row is rejected (they are renormalised).
pub const HISTOGRAM_SUM_TOLERANCE: f64 = 0.01;

/// The columns of `detections.csv`, in order.
pub const DETECTION_COLUMNS: [&str; 37] = [
    "camera",
    "frame",
    "time_s",
    "track_id",
    "left_px",
    "top_px",
    "width_px",
    "height_px",
    "class",
    "length_m",
    "width_m",
    "height_m",
    "h0",
    "h1",
    "h2",
    "h3",
    "h4",
    "h5",
    "h6",
    "h7",
    "s0",
    "s1",
    "s2",
    "s3",
    "s4",
    "s5",
    "s6",
    "s7",
    "v0",
    "v1",
    "v2",
    "v3",
    "v4",
    "v5",
    "v6",
    "v7",
    "score",
];
const FIRST_BIN: usize = 12;

/// The columns of `gps.csv`.
pub const GPS_COLUMNS: [&str; 4] = ["vehicle", "time_s", "latitude_deg", "longitude_deg"];

/// The columns of `identities.csv`.
pub const IDENTITY_COLUMNS: [&str; 4] = ["camera", "track_id", "global_id", "class"];

/// `cameras.json`: the world frame's geographic origin and every camera as an `argus.Camera` record.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CamerasFile {
    pub world_origin: GeoOrigin,
    pub cameras: Vec<Camera>,
}

/// `areas.json`: image areas per camera, their correspondences, and geographic areas.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AreasFile {
    pub areas: Vec<ImageArea>,
    pub links: Vec<AreaLink>,
    pub geo_areas: Vec<GeoAreaFile>,
}

/// A geographic area as the file gives it (the world-frame polygon is computed on ingest).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GeoAreaFile {
    pub geo_area_id: String,
    /// Vertices as [latitude, longitude], degrees.
    pub polygon_lat_lon_deg: Vec<[f64; 2]>,
}

/// Parameters of `argus ingest nocross`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NocrossParams {
    /// Detection boxes reaching outside their image: clip (default), reject or keep, counted (see
    /// [`crate::ingest::outside`]).
    pub outside_image: OutsideImage,
    /// GPS fixes of one vehicle further apart than this are not interpolated (no transit across the gap),
    /// seconds.
    pub gps_max_gap_s: f64,
    /// How far a camera's field of view is drawn on the ground, metres.
    pub footprint_range_m: f64,
}

impl Default for NocrossParams {
    fn default() -> Self {
        NocrossParams {
            outside_image: OutsideImage::Clip,
            gps_max_gap_s: 5.0,
            footprint_range_m: 100.0,
        }
    }
}

impl NocrossParams {
    pub fn validate(&self) -> Result<(), String> {
        for (name, v) in [
            ("gps_max_gap_s (seconds)", self.gps_max_gap_s),
            ("footprint_range_m (metres)", self.footprint_range_m),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{name} must be a positive number, got {v}"));
            }
        }
        Ok(())
    }
}

/// The validated content of `areas.json`.
#[derive(Clone, Debug, PartialEq)]
pub struct Areas {
    pub areas: Vec<ImageArea>,
    pub links: Vec<AreaLink>,
    pub geo_areas: Vec<GeoArea>,
}

/// The one place that knows how a [`Camera`] holds its model (so that a change there changes one line).
pub fn camera_model(camera: &Camera) -> Option<&CameraModel> {
    camera.model.as_ref()
}

// ---------------------------------------------------------------------------------------------------------
// JSON files

/// Decodes JSON text as `T`, with errors at line and column naming the JSON path.
fn parse_json<T: DeserializeOwned>(file: &str, text: &str) -> Result<T, ParseError> {
    let mut de = serde_json::Deserializer::from_str(text);
    let located = |path: String, e: serde_json::Error| {
        let message = e.to_string();
        let message = message.split(" at line ").next().unwrap_or(&message).to_string();
        let (value, expected) = match message.split_once(", expected ") {
            Some((found, expected)) => (found.to_string(), expected.to_string()),
            None => (String::new(), format!("valid JSON ({message})")),
        };
        ParseError {
            file: file.into(),
            position: Position::Line {
                line: e.line() as u64,
                column: Some(e.column() as u64),
            },
            field: if path == "." { String::new() } else { path },
            value: crate::ingest::error::shorten(&value),
            expected,
        }
    };
    let value: T = serde_path_to_error::deserialize(&mut de).map_err(|e| {
        let path = e.path().to_string();
        located(path, e.into_inner())
    })?;
    de.end().map_err(|e| located(String::new(), e))?;
    Ok(value)
}

/// Parses and validates `cameras.json`.
pub fn parse_cameras(file: &str, text: &str) -> Result<CamerasFile, ParseError> {
    let parsed: CamerasFile = parse_json(file, text)?;
    check_lat_lon(
        file,
        "/world_origin",
        [parsed.world_origin.latitude_deg, parsed.world_origin.longitude_deg],
    )?;
    let mut seen = BTreeSet::new();
    for (i, c) in parsed.cameras.iter().enumerate() {
        let at = |field: &str| format!("/cameras/{i}/{field}");
        if c.camera_id.is_empty() || c.camera_id.contains([',', '"', '\n']) {
            return Err(ParseError::at_path(
                file,
                at("camera_id"),
                "camera_id",
                &c.camera_id,
                "a non-empty id without commas or quotes",
            ));
        }
        if !seen.insert(c.camera_id.as_str()) {
            return Err(ParseError::at_path(
                file,
                at("camera_id"),
                "camera_id",
                &c.camera_id,
                "an id not used by another camera",
            ));
        }
        for (name, v) in [
            ("image_width_px", c.image_width_px),
            ("image_height_px", c.image_height_px),
        ] {
            if v == 0 {
                return Err(ParseError::at_path(file, at(name), name, "0", "an image size > 0 px"));
            }
        }
        if c.frame_rate_hz <= 0.0 {
            let v = c.frame_rate_hz.to_string();
            return Err(ParseError::at_path(
                file,
                at("frame_rate_hz"),
                "frame_rate_hz",
                &v,
                "a frame rate > 0 Hz",
            ));
        }
        if let Some(model) = camera_model(c) {
            check_model(file, &at("model"), model)?;
        }
    }
    Ok(parsed)
}

/// Rejects calibrations no camera can have. Models this function does not know yet pass unchecked.
#[allow(unreachable_patterns)]
fn check_model(file: &str, at: &str, model: &CameraModel) -> Result<(), ParseError> {
    match model {
        CameraModel::Pinhole(p) => {
            for (name, v) in [("fx_px", p.fx_px), ("fy_px", p.fy_px)] {
                if v <= 0.0 {
                    let path = format!("{at}/{name}");
                    return Err(ParseError::at_path(
                        file,
                        path,
                        name,
                        &v.to_string(),
                        "a focal length > 0 px",
                    ));
                }
            }
            let norm = p.world_from_camera_xyzw.iter().map(|v| v * v).sum::<f64>().sqrt();
            if (norm - 1.0).abs() > 1e-6 {
                return Err(ParseError::at_path(
                    file,
                    format!("{at}/world_from_camera_xyzw"),
                    "world_from_camera_xyzw",
                    &format!("{:?} (norm {norm})", p.world_from_camera_xyzw),
                    "a unit quaternion (norm 1 ± 1e-6): a rotation",
                ));
            }
            Ok(())
        }
        _ => Ok(()),
    }
}

fn check_lat_lon(file: &str, path: &str, [lat, lon]: [f64; 2]) -> Result<(), ParseError> {
    if !(-90.0..=90.0).contains(&lat) {
        return Err(ParseError::at_path(
            file,
            path,
            "latitude",
            &lat.to_string(),
            "a latitude in [-90, 90] degrees",
        ));
    }
    if !(-180.0..=180.0).contains(&lon) {
        let v = lon.to_string();
        return Err(ParseError::at_path(
            file,
            path,
            "longitude",
            &v,
            "a longitude in [-180, 180] degrees",
        ));
    }
    Ok(())
}

/// Parses and validates `areas.json` against the cameras: polygons of at least three vertices inside the
/// image, known cameras and geographic areas, unique ids, and links from an exit area to an enter area.
pub fn parse_areas(file: &str, text: &str, cameras: &CamerasFile) -> Result<Areas, ParseError> {
    let parsed: AreasFile = parse_json(file, text)?;
    let by_id: BTreeMap<&str, &Camera> = cameras.cameras.iter().map(|c| (c.camera_id.as_str(), c)).collect();
    let mut geo_areas = Vec::new();
    let mut geo_ids = BTreeSet::new();
    for (i, g) in parsed.geo_areas.iter().enumerate() {
        let at = format!("/geo_areas/{i}");
        if g.geo_area_id.is_empty() || !geo_ids.insert(g.geo_area_id.as_str()) {
            let path = format!("{at}/geo_area_id");
            return Err(ParseError::at_path(
                file,
                path,
                "geo_area_id",
                &g.geo_area_id,
                "a non-empty, unique id",
            ));
        }
        if g.polygon_lat_lon_deg.len() < 3 {
            let n = g.polygon_lat_lon_deg.len().to_string();
            let path = format!("{at}/polygon_lat_lon_deg");
            return Err(ParseError::at_path(
                file,
                path,
                "polygon_lat_lon_deg",
                &n,
                "at least 3 vertices",
            ));
        }
        for (k, &p) in g.polygon_lat_lon_deg.iter().enumerate() {
            check_lat_lon(file, &format!("{at}/polygon_lat_lon_deg/{k}"), p)?;
        }
        geo_areas.push(GeoArea {
            geo_area_id: g.geo_area_id.clone(),
            polygon_lat_lon_deg: g.polygon_lat_lon_deg.clone(),
            polygon_in_world_m: g
                .polygon_lat_lon_deg
                .iter()
                .map(|&p| cameras.world_origin.to_world(p))
                .collect(),
        });
    }
    let mut roles = BTreeMap::new();
    for (i, a) in parsed.areas.iter().enumerate() {
        let at = |field: &str| format!("/areas/{i}/{field}");
        let Some(camera) = by_id.get(a.camera_id.as_str()) else {
            return Err(ParseError::at_path(
                file,
                at("camera_id"),
                "camera_id",
                &a.camera_id,
                "a camera of the cameras file",
            ));
        };
        if a.area_id.is_empty()
            || roles
                .insert((a.camera_id.as_str(), a.area_id.as_str()), a.role)
                .is_some()
        {
            return Err(ParseError::at_path(
                file,
                at("area_id"),
                "area_id",
                &a.area_id,
                "a non-empty id, unique within its camera",
            ));
        }
        if a.polygon_in_image_px.len() < 3 {
            let n = a.polygon_in_image_px.len().to_string();
            let path = at("polygon_in_image_px");
            return Err(ParseError::at_path(
                file,
                path,
                "polygon_in_image_px",
                &n,
                "at least 3 vertices",
            ));
        }
        let (w, h) = (f64::from(camera.image_width_px), f64::from(camera.image_height_px));
        for (k, &[x, y]) in a.polygon_in_image_px.iter().enumerate() {
            if !(0.0..=w).contains(&x) || !(0.0..=h).contains(&y) {
                return Err(ParseError::at_path(
                    file,
                    format!("/areas/{i}/polygon_in_image_px/{k}"),
                    "polygon_in_image_px",
                    &format!("[{x}, {y}]"),
                    format!("a vertex inside the {w} × {h} px image"),
                ));
            }
        }
        if let Some(g) = &a.geo_area_id {
            if !geo_ids.contains(g.as_str()) {
                return Err(ParseError::at_path(
                    file,
                    at("geo_area_id"),
                    "geo_area_id",
                    g,
                    "an id of geo_areas",
                ));
            }
        }
    }
    for (i, l) in parsed.links.iter().enumerate() {
        for (end, camera, area, role) in [
            ("from", &l.from_camera_id, &l.from_area_id, AreaRole::Exit),
            ("to", &l.to_camera_id, &l.to_area_id, AreaRole::Enter),
        ] {
            let found = roles.get(&(camera.as_str(), area.as_str()));
            if found != Some(&role) {
                let what = if role == AreaRole::Exit { "an exit" } else { "an enter" };
                return Err(ParseError::at_path(
                    file,
                    format!("/links/{i}/{end}_area_id"),
                    &format!("{end}_area_id"),
                    &format!("{camera}/{area}"),
                    format!("{what} area of the areas list"),
                ));
            }
        }
    }
    Ok(Areas {
        areas: parsed.areas,
        links: parsed.links,
        geo_areas,
    })
}

// ---------------------------------------------------------------------------------------------------------
// CSV files

/// Rows of a CSV file with a fixed header, as byte records with their line numbers.
struct CsvRows<R> {
    file: String,
    reader: csv::Reader<R>,
    record: csv::ByteRecord,
    columns: &'static [&'static str],
    header_seen: bool,
}

impl<R: Read> CsvRows<R> {
    fn new(file: &str, reader: R, columns: &'static [&'static str]) -> Self {
        CsvRows {
            file: file.into(),
            reader: csv::ReaderBuilder::new()
                .has_headers(false)
                .flexible(true)
                .from_reader(reader),
            record: csv::ByteRecord::new(),
            columns,
            header_seen: false,
        }
    }

    /// The next data row and its line, after checking the header; `None` at the end.
    fn next_row(&mut self) -> Option<Result<Row<'_>, ParseError>> {
        loop {
            match self.reader.read_byte_record(&mut self.record) {
                Ok(false) => {
                    if !self.header_seen {
                        self.header_seen = true;
                        return Some(Err(ParseError::in_file(
                            &self.file,
                            "header",
                            "",
                            format!("the header line `{}`", self.columns.join(",")),
                        )));
                    }
                    return None;
                }
                Ok(true) => {}
                Err(e) => {
                    let line = e.position().map_or(0, |p| p.line());
                    return Some(Err(ParseError::at_line(
                        &self.file,
                        line,
                        "",
                        &e.to_string(),
                        "readable CSV",
                    )));
                }
            }
            let line = self.record.position().map_or(0, |p| p.line());
            if !self.header_seen {
                self.header_seen = true;
                let fields: Vec<String> = self
                    .record
                    .iter()
                    .map(|f| String::from_utf8_lossy(f).trim().to_string())
                    .collect();
                if fields != self.columns {
                    return Some(Err(ParseError::at_line(
                        &self.file,
                        line,
                        "header",
                        &fields.join(","),
                        format!("the header `{}`", self.columns.join(",")),
                    )));
                }
                continue;
            }
            let row = Row {
                file: &self.file,
                line,
                record: &self.record,
                columns: self.columns,
            };
            if self.record.len() != self.columns.len() {
                return Some(Err(row.count_error()));
            }
            return Some(Ok(row));
        }
    }
}

/// One data row of a CSV file.
struct Row<'a> {
    file: &'a str,
    line: u64,
    record: &'a csv::ByteRecord,
    columns: &'static [&'static str],
}

impl Row<'_> {
    fn error(&self, i: usize, value: &str, expected: impl Into<String>) -> ParseError {
        ParseError::at_line(self.file, self.line, self.columns[i], value, expected)
    }

    fn count_error(&self) -> ParseError {
        let n = self.columns.len();
        let detail = if self.columns == DETECTION_COLUMNS {
            " (24 histogram bins h0..h7 s0..s7 v0..v7)"
        } else {
            ""
        };
        ParseError::at_line(
            self.file,
            self.line,
            "",
            &format!("{} fields", self.record.len()),
            format!("{n} fields `{}`{detail}", self.columns.join(",")),
        )
    }

    fn text(&self, i: usize) -> Result<&str, ParseError> {
        let bytes = self.record.get(i).unwrap_or_default();
        std::str::from_utf8(bytes)
            .map(str::trim)
            .map_err(|_| self.error(i, &String::from_utf8_lossy(bytes), "UTF-8 text"))
    }

    fn finite(&self, i: usize) -> Result<f64, ParseError> {
        let t = self.text(i)?;
        match t.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(self.error(i, t, "a finite number")),
        }
    }

    fn optional_finite(&self, i: usize) -> Result<Option<f64>, ParseError> {
        if self.text(i)?.is_empty() {
            Ok(None)
        } else {
            self.finite(i).map(Some)
        }
    }

    fn integer(&self, i: usize) -> Result<u64, ParseError> {
        let t = self.text(i)?;
        t.parse::<u64>().map_err(|_| self.error(i, t, "a whole number ≥ 0"))
    }

    fn optional_integer(&self, i: usize) -> Result<Option<u64>, ParseError> {
        if self.text(i)?.is_empty() {
            Ok(None)
        } else {
            self.integer(i).map(Some)
        }
    }

    fn time_ns(&self, i: usize) -> Result<u64, ParseError> {
        let t = self.text(i)?;
        parse_seconds_ns(t).ok_or_else(|| self.error(i, t, "a time ≥ 0 s in decimal notation (at most 9 decimals)"))
    }

    fn camera<'c>(&self, i: usize, cameras: &'c BTreeMap<String, usize>) -> Result<(&'c str, usize), ParseError> {
        let t = self.text(i)?;
        cameras
            .get_key_value(t)
            .map(|(k, &v)| (k.as_str(), v))
            .ok_or_else(|| self.error(i, t, "a camera id of the cameras file"))
    }
}

/// Decimal seconds ("12.5", "0.166666667") as exact nanoseconds; `None` for anything else.
pub fn parse_seconds_ns(text: &str) -> Option<u64> {
    let (whole, fraction) = text.split_once('.').unwrap_or((text, ""));
    let digits = |s: &str| s.bytes().all(|b| b.is_ascii_digit());
    if whole.is_empty() || whole.len() > 10 || fraction.len() > 9 || !digits(whole) || !digits(fraction) {
        return None;
    }
    let mut ns: u64 = whole.parse::<u64>().ok()? * 1_000_000_000;
    let mut scale = 100_000_000;
    for b in fraction.bytes() {
        ns += u64::from(b - b'0') * scale;
        scale /= 10;
    }
    Some(ns)
}

/// Nanoseconds as decimal seconds with nine decimals (what [`parse_seconds_ns`] reads back exactly).
pub fn format_seconds(ns: u64) -> String {
    format!("{}.{:09}", ns / 1_000_000_000, ns % 1_000_000_000)
}

/// Camera ids to their index in the cameras file.
fn camera_index(cameras: &[Camera]) -> BTreeMap<String, usize> {
    cameras
        .iter()
        .enumerate()
        .map(|(i, c)| (c.camera_id.clone(), i))
        .collect()
}

/// Reads `gps.csv` row by row: fixes with their world position, each vehicle's times strictly increasing.
pub struct GpsReader<R> {
    rows: CsvRows<R>,
    origin: GeoOrigin,
    /// Per vehicle: the last time and its line.
    last: BTreeMap<u64, (u64, u64)>,
}

impl<R: Read> GpsReader<R> {
    pub fn new(file: &str, reader: R, origin: GeoOrigin) -> Self {
        GpsReader {
            rows: CsvRows::new(file, reader, &GPS_COLUMNS),
            origin,
            last: BTreeMap::new(),
        }
    }

    /// The number of vehicles seen so far.
    pub fn vehicles(&self) -> usize {
        self.last.len()
    }

    /// The underlying reader (read to its end once the iterator is).
    pub fn into_inner(self) -> R {
        self.rows.reader.into_inner()
    }
}

impl<R: Read> Iterator for GpsReader<R> {
    type Item = Result<GpsFix, ParseError>;

    fn next(&mut self) -> Option<Self::Item> {
        let origin = self.origin;
        let last = &mut self.last;
        let row = match self.rows.next_row()? {
            Ok(row) => row,
            Err(e) => return Some(Err(e)),
        };
        let mut parse = || -> Result<GpsFix, ParseError> {
            let vehicle_id = row.integer(0)?;
            let t_ns = row.time_ns(1)?;
            let latitude_deg = row.finite(2)?;
            if !(-90.0..=90.0).contains(&latitude_deg) {
                return Err(row.error(2, row.text(2)?, "a latitude in [-90, 90] degrees"));
            }
            let longitude_deg = row.finite(3)?;
            if !(-180.0..=180.0).contains(&longitude_deg) {
                return Err(row.error(3, row.text(3)?, "a longitude in [-180, 180] degrees"));
            }
            if let Some(&(t, line)) = last.get(&vehicle_id) {
                if t_ns <= t {
                    let expected = format!(
                        "a time after {} s, vehicle {vehicle_id}'s fix on line {line} (times go forwards per vehicle)",
                        format_seconds(t)
                    );
                    return Err(row.error(1, row.text(1)?, expected));
                }
            }
            last.insert(vehicle_id, (t_ns, row.line));
            Ok(GpsFix {
                t_ns,
                vehicle_id,
                latitude_deg,
                longitude_deg,
                point_in_world_m: origin.to_world([latitude_deg, longitude_deg]),
            })
        };
        Some(parse())
    }
}

/// Parses `identities.csv`: known cameras, one global id per (camera, track_id), classes of the format.
pub fn parse_identities<R: Read>(
    file: &str,
    reader: R,
    cameras: &[Camera],
) -> Result<Vec<CrossCameraIdentity>, ParseError> {
    let index = camera_index(cameras);
    let mut rows = CsvRows::new(file, reader, &IDENTITY_COLUMNS);
    let mut seen: BTreeMap<(String, u64), u64> = BTreeMap::new();
    let mut out = Vec::new();
    while let Some(row) = rows.next_row() {
        let row = row?;
        let (camera_id, _) = row.camera(0, &index)?;
        let track_id = row.integer(1)?;
        let global_id = row.integer(2)?;
        let class = row.text(3)?;
        if !class.is_empty() && !CLASSES.contains(&class) {
            return Err(row.error(3, class, format!("one of {} or empty", CLASSES.join(", "))));
        }
        if let Some(line) = seen.insert((camera_id.to_string(), track_id), row.line) {
            return Err(row.error(
                1,
                row.text(1)?,
                format!("one row per (camera, track_id); line {line} has this one already"),
            ));
        }
        out.push(CrossCameraIdentity {
            camera_id: camera_id.to_string(),
            track_id,
            global_id,
            class: (!class.is_empty()).then(|| class.to_string()),
        });
    }
    out.sort_by(|a, b| (&a.camera_id, a.track_id).cmp(&(&b.camera_id, b.track_id)));
    Ok(out)
}

/// What to do with detection boxes that reach outside their image.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DetectionOptions {
    pub outside_image: OutsideImage,
}

impl Default for DetectionOptions {
    fn default() -> Self {
        DetectionOptions {
            outside_image: OutsideImage::Clip,
        }
    }
}

/// What a pass over `detections.csv` repaired, dropped and saw.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct DetectionStats {
    /// Detections returned, per camera index.
    pub per_camera: Vec<u64>,
    /// Boxes clipped, dropped (wholly outside) or kept outside their image.
    pub outside: OutsideCounts,
    /// Class labels not in [`CLASSES`], removed from the detection.
    pub unknown_class: Tally,
    /// Every (camera index, track id) seen.
    pub tracks: BTreeSet<(usize, u64)>,
}

struct CameraState {
    width_px: f64,
    height_px: f64,
    model: Option<CameraModel>,
    /// The last frame, its time, its line, and the track ids seen in it.
    last: Option<(u64, u64, u64)>,
    tracks_in_frame: Vec<(u64, u64)>,
}

/// Reads `detections.csv` row by row into `argus.Detection` records, validating as it goes: known cameras,
/// frames and times going forwards per camera (one time per frame), one row per (camera, frame, track_id),
/// finite numbers, boxes and sizes > 0, scores in [0, 1], histograms of 3 × 8 bins each summing to 1.
/// Boxes reaching outside the image are clipped (or rejected, by option); the foot point of the box is cast
/// onto the ground when the camera is calibrated.
pub struct DetectionReader<R> {
    rows: CsvRows<R>,
    index: BTreeMap<String, usize>,
    cameras: Vec<CameraState>,
    options: DetectionOptions,
    stats: DetectionStats,
}

impl<R: Read> DetectionReader<R> {
    pub fn new(file: &str, reader: R, cameras: &[Camera], options: DetectionOptions) -> Self {
        DetectionReader {
            rows: CsvRows::new(file, reader, &DETECTION_COLUMNS),
            index: camera_index(cameras),
            cameras: cameras
                .iter()
                .map(|c| CameraState {
                    width_px: f64::from(c.image_width_px),
                    height_px: f64::from(c.image_height_px),
                    model: camera_model(c).cloned(),
                    last: None,
                    tracks_in_frame: Vec::new(),
                })
                .collect(),
            options,
            stats: DetectionStats {
                per_camera: vec![0; cameras.len()],
                ..DetectionStats::default()
            },
        }
    }

    pub fn stats(&self) -> &DetectionStats {
        &self.stats
    }

    pub fn into_stats(self) -> DetectionStats {
        self.stats
    }

    /// The statistics and the underlying reader (read to its end once the iterator is).
    pub fn into_parts(self) -> (DetectionStats, R) {
        (self.stats, self.rows.reader.into_inner())
    }
}

impl<R: Read> Iterator for DetectionReader<R> {
    type Item = Result<Detection, ParseError>;

    fn next(&mut self) -> Option<Self::Item> {
        loop {
            let row = match self.rows.next_row()? {
                Ok(row) => row,
                Err(e) => return Some(Err(e)),
            };
            match parse_detection(&row, &self.index, &mut self.cameras, self.options, &mut self.stats) {
                Ok(Some(d)) => return Some(Ok(d)),
                Ok(None) => continue,
                Err(e) => return Some(Err(e)),
            }
        }
    }
}

fn parse_detection(
    row: &Row<'_>,
    index: &BTreeMap<String, usize>,
    cameras: &mut [CameraState],
    options: DetectionOptions,
    stats: &mut DetectionStats,
) -> Result<Option<Detection>, ParseError> {
    let (camera_id, ci) = row.camera(0, index)?;
    let frame = row.integer(1)?;
    let t_ns = row.time_ns(2)?;
    let track_id = row.optional_integer(3)?;
    let camera = &mut cameras[ci];

    // Order per camera: frames never go back, one time per frame, times go forwards with frames.
    match camera.last {
        Some((last_frame, _, line)) if frame < last_frame => {
            let expected = format!("a frame ≥ {last_frame}, the frame of line {line} (frames go forwards per camera)");
            return Err(row.error(1, row.text(1)?, expected));
        }
        Some((last_frame, last_t, line)) if frame == last_frame && t_ns != last_t => {
            let expected = format!("{} s, the time of frame {frame} on line {line}", format_seconds(last_t));
            return Err(row.error(2, row.text(2)?, expected));
        }
        Some((last_frame, last_t, line)) if frame > last_frame && t_ns <= last_t => {
            let expected = format!(
                "a time after {} s, frame {last_frame}'s on line {line} (times go forwards per camera)",
                format_seconds(last_t)
            );
            return Err(row.error(2, row.text(2)?, expected));
        }
        Some((last_frame, _, _)) if frame == last_frame => {}
        _ => {
            camera.last = Some((frame, t_ns, row.line));
            camera.tracks_in_frame.clear();
        }
    }
    if let Some(track) = track_id {
        if let Some(&(_, line)) = camera.tracks_in_frame.iter().find(|(t, _)| *t == track) {
            let expected =
                format!("one row per (camera, frame, track_id); line {line} has ({camera_id}, {frame}, {track})");
            return Err(row.error(3, row.text(3)?, expected));
        }
        camera.tracks_in_frame.push((track, row.line));
    }

    let left = row.finite(4)?;
    let top = row.finite(5)?;
    let width = row.finite(6)?;
    let height = row.finite(7)?;
    for (i, v) in [(6, width), (7, height)] {
        if v <= 0.0 {
            return Err(row.error(i, row.text(i)?, "a box size > 0 px"));
        }
    }
    let (w, h) = (camera.width_px, camera.height_px);
    let b = BoxPx {
        left_px: left,
        top_px: top,
        width_px: width,
        height_px: height,
    };
    let fitted = outside::fit(b, w, h, options.outside_image).map_err(|r| row.error(4, &r.value, r.expected))?;
    stats.outside.count(&fitted, || {
        format!(
            "{camera_id} frame {frame} (line {}): box [{left}, {top}, {width}, {height}] in the {w} × {h} px image",
            row.line
        )
    });
    let b = match fitted {
        Fitted::Dropped => return Ok(None),
        f => f.bbox().expect("only a dropped box has none"),
    };

    let class_text = row.text(8)?;
    let class = if class_text.is_empty() {
        None
    } else if CLASSES.contains(&class_text) {
        Some(class_text.to_string())
    } else {
        stats.unknown_class.add(|| {
            format!(
                "first: {class_text:?} on line {} (known: {})",
                row.line,
                CLASSES.join(", ")
            )
        });
        None
    };

    let sizes = [
        row.optional_finite(9)?,
        row.optional_finite(10)?,
        row.optional_finite(11)?,
    ];
    let size_m = match sizes {
        [None, None, None] => None,
        [Some(l), Some(wi), Some(he)] => {
            for (i, v) in [(9, l), (10, wi), (11, he)] {
                if v <= 0.0 {
                    return Err(row.error(i, row.text(i)?, "a size > 0 m"));
                }
            }
            Some([l, wi, he])
        }
        _ => {
            let i = 9 + sizes.iter().position(Option::is_none).expect("one size is missing");
            return Err(row.error(i, "", "all three sizes (length_m, width_m, height_m) or none"));
        }
    };

    let mut hsv_histogram = Vec::new();
    let all_empty = (FIRST_BIN..FIRST_BIN + 3 * BINS_PER_CHANNEL).all(|i| row.text(i).is_ok_and(str::is_empty));
    if !all_empty {
        hsv_histogram.reserve(3 * BINS_PER_CHANNEL);
        for channel in 0..3 {
            let first = FIRST_BIN + channel * BINS_PER_CHANNEL;
            let start = hsv_histogram.len();
            for i in first..first + BINS_PER_CHANNEL {
                let v = row.finite(i)?;
                if v < 0.0 {
                    return Err(row.error(i, row.text(i)?, "a bin ≥ 0"));
                }
                hsv_histogram.push(v);
            }
            let sum: f64 = hsv_histogram[start..].iter().sum();
            if (sum - 1.0).abs() > HISTOGRAM_SUM_TOLERANCE {
                let names = format!("{}..{}", row.columns[first], row.columns[first + BINS_PER_CHANNEL - 1]);
                return Err(ParseError::at_line(
                    row.file,
                    row.line,
                    &names,
                    &format!("sum {sum}"),
                    format!("{BINS_PER_CHANNEL} bins summing to 1 (± {HISTOGRAM_SUM_TOLERANCE})"),
                ));
            }
            // Renormalise only what the rounding of the decimals cannot explain, so that bins written
            // exactly stay as written.
            if (sum - 1.0).abs() > 1e-9 {
                hsv_histogram[start..].iter_mut().for_each(|v| *v /= sum);
            }
        }
    }

    let score = row.finite(36)?;
    if !(0.0..=1.0).contains(&score) {
        return Err(row.error(36, row.text(36)?, "a score in [0, 1]"));
    }

    stats.per_camera[ci] += 1;
    if let Some(track) = track_id {
        stats.tracks.insert((ci, track));
    }
    let point_in_world_m = camera.model.as_ref().and_then(|m| m.ground_point(b.foot_point()));
    Ok(Some(Detection {
        t_ns,
        frame,
        camera_id: camera_id.to_string(),
        track_id,
        box_in_image: b,
        score,
        class,
        size_m,
        hsv_histogram,
        point_in_world_m,
    }))
}

// ---------------------------------------------------------------------------------------------------------
// Writing (for `argus synth town`)

/// The header line of a CSV file, with its newline.
pub fn header_line(columns: &[&str]) -> String {
    let mut line = columns.join(",");
    line.push('\n');
    line
}

/// Appends one `detections.csv` row for `d` (boxes to 0.1 px, sizes to 1 mm, bins to 1e-4, scores to 1e-3).
pub fn push_detection_row(out: &mut String, d: &Detection) {
    let b = &d.box_in_image;
    let _ = write!(out, "{},{},{},", d.camera_id, d.frame, format_seconds(d.t_ns));
    if let Some(t) = d.track_id {
        let _ = write!(out, "{t}");
    }
    let _ = write!(
        out,
        ",{:.1},{:.1},{:.1},{:.1},{},",
        b.left_px,
        b.top_px,
        b.width_px,
        b.height_px,
        d.class.as_deref().unwrap_or("")
    );
    match d.size_m {
        Some([l, w, h]) => {
            let _ = write!(out, "{l:.3},{w:.3},{h:.3}");
        }
        None => out.push_str(",,"),
    }
    if d.hsv_histogram.len() == 3 * BINS_PER_CHANNEL {
        for v in &d.hsv_histogram {
            let _ = write!(out, ",{v:.4}");
        }
    } else {
        out.push_str(&",".repeat(3 * BINS_PER_CHANNEL));
    }
    let _ = writeln!(out, ",{:.3}", d.score);
}

/// Appends one `gps.csv` row (latitude and longitude to 1e-7°, about a centimetre).
pub fn push_gps_row(out: &mut String, fix: &GpsFix) {
    let _ = writeln!(
        out,
        "{},{},{:.7},{:.7}",
        fix.vehicle_id,
        format_seconds(fix.t_ns),
        fix.latitude_deg,
        fix.longitude_deg
    );
}

/// Appends one `identities.csv` row.
pub fn push_identity_row(out: &mut String, id: &CrossCameraIdentity) {
    let _ = writeln!(
        out,
        "{},{},{},{}",
        id.camera_id,
        id.track_id,
        id.global_id,
        id.class.as_deref().unwrap_or("")
    );
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::town::ideal_pinhole;

    fn cameras() -> Vec<Camera> {
        vec![Camera {
            camera_id: "cam_1".into(),
            image_width_px: 1920,
            image_height_px: 1080,
            frame_rate_hz: 6.0,
            model: CameraModel::Pinhole(ideal_pinhole(
                800.0,
                [960.0, 540.0],
                [0.0, 0.0, 10.0],
                [1.0, 0.0, 0.0, 0.0],
            ))
            .into(),
        }]
    }

    fn hist() -> String {
        ["0.125"; 24].join(",")
    }

    fn read(text: &str, options: DetectionOptions) -> (Result<Vec<Detection>, ParseError>, DetectionStats) {
        let mut reader = DetectionReader::new("d.csv", text.as_bytes(), &cameras(), options);
        let result: Result<Vec<Detection>, ParseError> = reader.by_ref().collect();
        (result, reader.into_stats())
    }

    fn header() -> String {
        header_line(&DETECTION_COLUMNS)
    }

    #[test]
    fn seconds_are_exact() {
        assert_eq!(parse_seconds_ns("12.5"), Some(12_500_000_000));
        assert_eq!(parse_seconds_ns("0.166666667"), Some(166_666_667));
        assert_eq!(parse_seconds_ns("3"), Some(3_000_000_000));
        for bad in ["", "-1", "1e3", "NaN", "inf", ".5", "1.0000000001", "1.2.3"] {
            assert_eq!(parse_seconds_ns(bad), None, "{bad}");
        }
        assert_eq!(format_seconds(1_500_000_001), "1.500000001");
    }

    #[test]
    fn a_written_row_reads_back() {
        let d = Detection {
            t_ns: 1_500_000_000,
            frame: 9,
            camera_id: "cam_1".into(),
            track_id: Some(3),
            box_in_image: BoxPx {
                left_px: 100.0,
                top_px: 600.0,
                width_px: 120.5,
                height_px: 80.0,
            },
            score: 0.875,
            class: Some("suv".into()),
            size_m: Some([4.8, 1.95, 1.75]),
            hsv_histogram: [0.125; 24].to_vec(),
            point_in_world_m: None,
        };
        let mut text = header();
        push_detection_row(&mut text, &d);
        let (got, stats) = read(&text, DetectionOptions::default());
        let got = got.unwrap();
        assert_eq!(got.len(), 1);
        let back = &got[0];
        assert_eq!(
            Detection {
                point_in_world_m: None,
                ..back.clone()
            },
            d
        );
        // The camera looks straight down from 10 m: the foot point lies on the ground below.
        assert!(back.point_in_world_m.is_some());
        assert_eq!(stats.per_camera, [1]);
    }

    #[test]
    fn boxes_outside_are_clipped_rejected_or_kept() {
        let text = format!(
            "{}cam_1,0,0.0,,1900.0,10.0,40.0,20.0,sedan,,,,{},0.9\n",
            header(),
            hist()
        );
        let (got, stats) = read(&text, DetectionOptions::default());
        assert_eq!(got.unwrap()[0].box_in_image.width_px, 20.0);
        assert_eq!((stats.outside.clipped.count, stats.outside.kept.count), (1, 0));
        let (got, _) = read(
            &text,
            DetectionOptions {
                outside_image: OutsideImage::Reject,
            },
        );
        assert!(got.unwrap_err().to_string().contains("inside the 1920 × 1080 px image"));
        let (got, stats) = read(
            &text,
            DetectionOptions {
                outside_image: OutsideImage::Keep,
            },
        );
        assert_eq!(got.unwrap()[0].box_in_image.width_px, 40.0);
        assert_eq!((stats.outside.clipped.count, stats.outside.kept.count), (0, 1));
    }

    #[test]
    fn rows_without_optional_fields() {
        let text = format!("{}cam_1,0,0.0,,10,10,40,20,,,,,{},1\n", header(), ",".repeat(23));
        let (got, _) = read(&text, DetectionOptions::default());
        let d = &got.unwrap()[0];
        assert_eq!((d.class.as_ref(), d.size_m, d.hsv_histogram.len()), (None, None, 0));
    }
}
