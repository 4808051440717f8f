//! MOTChallenge text: `frame,id,left,top,width,height,conf,x,y,z` (MOT15, ground truth and tracker results)
//! and `frame,id,left,top,width,height,flag,class,visibility` (MOT16+ ground truth).
//!
//! Frames are 1-based; pixel coordinates are 1-based too ("Matlab convention"), so one pixel is subtracted
//! from left and top, as py-motmetrics does on load. Rows come out sorted by (frame, id) whatever the file's
//! order (MOT16 ground truth is sorted by id).

use crate::ingest::error::ParseError;
use crate::log::Provenance;
use crate::scene::{BoxPx, Detection, ImageTruth};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

pub use crate::ingest::outside::OutsideImage;
use crate::ingest::outside::{self, Fitted};

/// Parameters of a MOTChallenge sequence (the text files do not carry them; seqinfo.ini does).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct MotParams {
    /// The camera id the sequence becomes, e.g. `TUD-Campus`.
    pub sequence: String,
    /// Frames per second.
    pub frame_rate_hz: f64,
    /// Image size in pixels; 0 when unknown (then boxes are not checked against the image).
    pub image_width_px: u32,
    pub image_height_px: u32,
    /// Boxes reaching outside the image: clip, reject or keep (counted; see [`crate::ingest::outside`]).
    /// Only checked when the image size is known. Default keep, as MOTChallenge's evaluation does.
    pub outside_image: OutsideImage,
    /// Accept a ground-truth file without a single row (otherwise an error: an empty file is more often a
    /// failed export than a sequence without targets).
    pub allow_empty: bool,
}

/// What a MOTChallenge `seqinfo.ini` says of its sequence: the `[Sequence]` section's `name`, `frameRate`,
/// `imWidth` and `imHeight` (other keys and sections are ignored; a key absent is `None`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SeqInfo {
    pub name: Option<String>,
    pub frame_rate_hz: Option<f64>,
    pub image_width_px: Option<u32>,
    pub image_height_px: Option<u32>,
}

/// Parses `seqinfo.ini`; a value that is not what its key needs is an error naming the line.
pub fn parse_seqinfo(file: &str, text: &str) -> Result<SeqInfo, ParseError> {
    let mut info = SeqInfo::default();
    let mut in_sequence = false;
    for (k, raw) in text.lines().enumerate() {
        let line = k as u64 + 1;
        let l = raw.trim();
        if l.is_empty() || l.starts_with(';') || l.starts_with('#') {
            continue;
        }
        if l.starts_with('[') {
            in_sequence = l.eq_ignore_ascii_case("[sequence]");
            continue;
        }
        if !in_sequence {
            continue;
        }
        let Some((key, value)) = l.split_once('=') else {
            return Err(ParseError::at_line(file, line, "line", l, "key=value"));
        };
        let (key, value) = (key.trim(), value.trim());
        let size = |v: &str| v.parse::<u32>().ok().filter(|&n| n > 0);
        match key {
            "name" => info.name = Some(value.to_string()),
            "frameRate" => {
                let hz = value.parse::<f64>().ok().filter(|f| f.is_finite() && *f > 0.0);
                info.frame_rate_hz = Some(hz.ok_or_else(|| {
                    ParseError::at_line(file, line, key, value, "frames per second, a finite number > 0")
                })?);
            }
            "imWidth" | "imHeight" => {
                let n = size(value)
                    .ok_or_else(|| ParseError::at_line(file, line, key, value, "pixels, a whole number > 0"))?;
                if key == "imWidth" {
                    info.image_width_px = Some(n);
                } else {
                    info.image_height_px = Some(n);
                }
            }
            _ => {}
        }
    }
    Ok(info)
}

impl Default for MotParams {
    fn default() -> Self {
        MotParams {
            sequence: "sequence".into(),
            frame_rate_hz: 25.0,
            image_width_px: 0,
            image_height_px: 0,
            outside_image: OutsideImage::Keep,
            allow_empty: false,
        }
    }
}

impl MotParams {
    pub fn validate(&self) -> Result<(), String> {
        if !(self.frame_rate_hz.is_finite() && self.frame_rate_hz > 0.0) {
            return Err(format!(
                "frame_rate_hz must be a positive number, got {}",
                self.frame_rate_hz
            ));
        }
        if self.sequence.is_empty() {
            return Err("sequence must not be empty".into());
        }
        Ok(())
    }

    fn t_ns(&self, frame: u64) -> u64 {
        ((frame - 1) as f64 * 1e9 / self.frame_rate_hz).round() as u64
    }
}

/// One parsed row, before it becomes a record.
#[derive(Debug)]
struct Row {
    line: u64,
    frame: u64,
    id: i64,
    bbox: BoxPx,
    /// Column 7: confidence (results), or 1/0 "consider" flag (ground truth).
    conf: f64,
    /// MOT16+ ground truth: class and visibility.
    class: Option<u32>,
    visibility: Option<f64>,
}

impl Row {
    /// A result row's track: None for id −1, a plain detection ([`result_rows`] lets no other negative id
    /// through).
    fn track_id(&self) -> Option<u64> {
        u64::try_from(self.id).ok()
    }
}

/// The most columns a MOT row has (MOT15's ten); a longer row keeps its count for the checks but no more fields.
const MAX_COLUMNS: usize = 10;

/// ASCII whitespace as `char::is_whitespace` (and so `str::trim`) has it, the line feed aside (it ends a row).
fn is_blank(b: u8) -> bool {
    matches!(b, b' ' | b'\t' | b'\x0B' | b'\x0C' | b'\r')
}

/// How a row's columns are separated, as [`split_columns`] decides: by commas when the row has one, else by
/// whitespace.
#[derive(Clone, Copy, PartialEq)]
enum Split {
    Unknown,
    Commas,
    Blanks,
}

/// The fast path of [`parse_rows`]: the row starting at `bytes[start]`, read in one pass, when its columns are
/// plain decimals (as [`crate::parse::decimal`] reads them) separated by commas or by ASCII blanks and it
/// passes every check of [`checked_row`], which gives the same row for it; with where the next row starts.
/// `None` for any other row, which `checked_row` then reads or rejects.
fn plain_row(bytes: &[u8], start: usize, line: u64) -> Option<(Row, usize)> {
    let mut at = start;
    let mut split = Split::Unknown;
    // Skips blanks; whether there were any.
    let skip_blanks = |at: &mut usize| {
        let from = *at;
        while bytes.get(*at).copied().is_some_and(is_blank) {
            *at += 1;
        }
        *at > from
    };
    // After a column and the blanks that follow it (`blanks`: there were some): Some(true) when another
    // column follows (past its comma), Some(false) at the row's end (past its '\n').
    let separator = |at: &mut usize, blanks: bool, split: &mut Split| match bytes.get(*at) {
        Some(b'\n') => {
            *at += 1;
            Some(false)
        }
        None => Some(false),
        Some(b',') if *split != Split::Blanks => {
            *split = Split::Commas;
            *at += 1;
            Some(true)
        }
        Some(b',') => None,
        Some(_) if blanks && *split != Split::Commas => {
            *split = Split::Blanks;
            Some(true)
        }
        Some(_) => None,
    };
    // Columns 1-7 (frame to conf) are numbers; of the rest only 8 and 9 of a nine-column row are read.
    let mut values = [1.0; 7];
    let mut count = 0;
    let mut more = true;
    while more && count < values.len() {
        skip_blanks(&mut at);
        let (v, n) = crate::parse::decimal_prefix(&bytes[at..])?;
        at += n;
        values[count] = v;
        count += 1;
        let blanks = skip_blanks(&mut at);
        more = separator(&mut at, blanks, &mut split)?;
    }
    let mut rest = [(0, 0); 2];
    while more {
        let from = at;
        if split == Split::Commas {
            while bytes.get(at).is_some_and(|&b| b != b',' && b != b'\n') {
                at += 1;
            }
        } else {
            // A comma, or whitespace other than ASCII blanks, would split the row otherwise.
            while let Some(&b) = bytes.get(at).filter(|&&b| b != b'\n' && !is_blank(b)) {
                if b == b',' || !b.is_ascii() {
                    return None;
                }
                at += 1;
            }
        }
        if let Some(range) = rest.get_mut(count - values.len()) {
            *range = (from, at);
        }
        count += 1;
        let blanks = split == Split::Blanks && skip_blanks(&mut at);
        more = separator(&mut at, blanks, &mut split)?;
    }
    if count < 6 {
        return None;
    }
    // `checked_row`'s whole numbers: a plain decimal is one when it has no fraction and is within ±9e15.
    let whole = |v: f64| (v.fract() == 0.0 && v.abs() <= 9e15).then_some(v as i64);
    let [frame, id, left, top, width, height, conf] = values;
    let (frame, id) = (whole(frame).filter(|&f| f >= 1)?, whole(id)?);
    if !(width > 0.0 && height > 0.0) {
        return None;
    }
    let (class, visibility) = if count == 9 {
        let column = |(from, to): (usize, usize)| {
            let (mut from, mut to) = (from, to);
            skip_blanks(&mut from);
            while to > from && is_blank(bytes[to - 1]) {
                to -= 1;
            }
            let text = &bytes[from..to];
            crate::parse::decimal_prefix(text).and_then(|(v, n)| (n == text.len()).then_some(v))
        };
        let class = whole(column(rest[0])?)?;
        let visibility = column(rest[1]).filter(|v| (0.0..=1.0).contains(v))?;
        (u32::try_from(class).ok(), Some(visibility))
    } else {
        (None, None)
    };
    let row = Row {
        line,
        frame: frame as u64,
        id,
        bbox: BoxPx {
            left_px: left - 1.0,
            top_px: top - 1.0,
            width_px: width,
            height_px: height,
        },
        conf,
        class,
        visibility,
    };
    Some((row, at))
}

/// Splits a row at commas (each column trimmed) or, without a comma, at whitespace, into `out`; returns how
/// many columns the row has, which may be more than `out` holds.
fn split_columns<'a>(row: &'a str, out: &mut [&'a str; MAX_COLUMNS]) -> usize {
    let mut count = 0;
    let mut keep = |column: &'a str| {
        if count < MAX_COLUMNS {
            out[count] = column;
        }
        count += 1;
    };
    if row.as_bytes().contains(&b',') {
        let mut start = 0;
        for (i, &b) in row.as_bytes().iter().enumerate() {
            if b == b',' {
                keep(row[start..i].trim());
                start = i + 1;
            }
        }
        keep(row[start..].trim());
    } else {
        row.split_whitespace().for_each(keep);
    }
    count
}

/// One row (a line of the file, `raw`) read and checked column by column, for any row [`plain_row`] does not
/// take: `None` for a blank line, or an error naming the line, the column, its value and what was expected.
fn checked_row<'a>(
    file: &str,
    line: u64,
    raw: &'a str,
    columns: &mut [&'a str; MAX_COLUMNS],
) -> Result<Option<Row>, ParseError> {
    let trimmed = raw.trim();
    if trimmed.is_empty() {
        return Ok(None);
    }
    let count = split_columns(trimmed, columns);
    let fields = &*columns;
    if count < 6 {
        return Err(ParseError::at_line(
            file,
            line,
            "",
            trimmed,
            "at least 6 columns: frame,id,left,top,width,height",
        ));
    }
    let number = |k: usize, name: &str| -> Result<f64, ParseError> {
        if let Some(v) = crate::parse::decimal(fields[k]) {
            return Ok(v);
        }
        match fields[k].parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(ParseError::at_line(file, line, name, fields[k], "a finite number")),
        }
    };
    let integer = |k: usize, name: &str| -> Result<i64, ParseError> {
        // Most files write whole numbers as such; "3.0" and "3e0" take the number's path.
        if let Ok(v) = fields[k].parse::<i64>() {
            if v.unsigned_abs() <= 9_000_000_000_000_000 {
                return Ok(v);
            }
        }
        let v = number(k, name)?;
        if v.fract() != 0.0 || v.abs() > 9e15 {
            return Err(ParseError::at_line(file, line, name, fields[k], "a whole number"));
        }
        Ok(v as i64)
    };
    let frame = integer(0, "frame")?;
    if frame < 1 {
        return Err(ParseError::at_line(
            file,
            line,
            "frame",
            fields[0],
            "a frame number ≥ 1",
        ));
    }
    let id = integer(1, "id")?;
    let (left, top, width, height) = (
        number(2, "left")?,
        number(3, "top")?,
        number(4, "width")?,
        number(5, "height")?,
    );
    for (name, v, k) in [("width", width, 4), ("height", height, 5)] {
        if v <= 0.0 {
            return Err(ParseError::at_line(file, line, name, fields[k], "a size > 0"));
        }
    }
    let conf = if count > 6 { number(6, "conf")? } else { 1.0 };
    // Nine columns: MOT16+ ground truth (flag, class, visibility); ten: MOT15 (conf, x, y, z).
    let (class, visibility) = if count == 9 {
        let class = integer(7, "class")?;
        let visibility = number(8, "visibility")?;
        if !(0.0..=1.0).contains(&visibility) {
            return Err(ParseError::at_line(
                file,
                line,
                "visibility",
                fields[8],
                "a fraction in [0, 1]",
            ));
        }
        (u32::try_from(class).ok(), Some(visibility))
    } else {
        (None, None)
    };
    let bbox = BoxPx {
        left_px: left - 1.0,
        top_px: top - 1.0,
        width_px: width,
        height_px: height,
    };
    Ok(Some(Row {
        line,
        frame: frame as u64,
        id,
        bbox,
        conf,
        class,
        visibility,
    }))
}

/// The rows of a file in its order, blank lines skipped.
fn read_rows(file: &str, text: &str) -> Result<Vec<Row>, ParseError> {
    let bytes = text.as_bytes();
    // A row a line: counted in blocks whose count fits a byte, which the compiler turns into vector code.
    let lines: usize = bytes
        .chunks(255)
        .map(|block| usize::from(block.iter().fold(0u8, |n, &b| n + u8::from(b == b'\n'))))
        .sum();
    let mut rows = Vec::with_capacity(lines + 1);
    let mut columns = [""; MAX_COLUMNS];
    let (mut start, mut line) = (0, 0);
    // Rows as `str::lines` gives them: a row ends at '\n' (a '\r' before it is trimmed with the row).
    while start < bytes.len() {
        line += 1;
        if let Some((row, next)) = plain_row(bytes, start, line) {
            rows.push(row);
            start = next;
            continue;
        }
        let end = bytes[start..]
            .iter()
            .position(|&b| b == b'\n')
            .map_or(bytes.len(), |k| start + k);
        if let Some(row) = checked_row(file, line, &text[start..end], &mut columns)? {
            rows.push(row);
        }
        start = end + 1;
    }
    Ok(rows)
}

/// [`read_rows`] sorted by (frame, id), with no (frame, id) twice.
fn parse_rows(file: &str, text: &str) -> Result<Vec<Row>, ParseError> {
    let mut rows = read_rows(file, text)?;
    rows.sort_unstable_by_key(|r| (r.frame, r.id, r.line));
    // Sorted, a repeated (frame, id) sits next to its first row; the file's first repeat is the earliest line
    // among the rows that follow an equal key.
    let repeat = rows
        .windows(2)
        .filter(|w| w[1].id >= 0 && (w[0].frame, w[0].id) == (w[1].frame, w[1].id))
        .map(|w| &w[1])
        .min_by_key(|r| r.line);
    if let Some(r) = repeat {
        return Err(ParseError::at_line(
            file,
            r.line,
            "id",
            &r.id.to_string(),
            format!("one box per id and frame (frame {} has id {} twice)", r.frame, r.id),
        ));
    }
    Ok(rows)
}

/// Checks a box against the image, clipping, rejecting or keeping it as the parameters say (counted in the
/// provenance under the codes of [`crate::ingest::outside`]).
fn fit_to_image(
    file: &str,
    row: &Row,
    params: &MotParams,
    provenance: &mut Provenance,
) -> Result<Option<BoxPx>, ParseError> {
    let (w, h) = (f64::from(params.image_width_px), f64::from(params.image_height_px));
    let b = row.bbox;
    if w == 0.0 || h == 0.0 {
        return Ok(Some(b));
    }
    // As the file has it (1-based).
    let shown = || {
        format!(
            "[{}, {}, {}, {}]",
            b.left_px + 1.0,
            b.top_px + 1.0,
            b.width_px,
            b.height_px
        )
    };
    let fitted = outside::fit(b, w, h, params.outside_image)
        .map_err(|r| ParseError::at_line(file, row.line, "box", &shown(), r.expected))?;
    let mut counts = outside::OutsideCounts::default();
    counts.count(&fitted, || format!("{file}:{}: box {}", row.line, shown()));
    counts.report(provenance, "", &format!("boxes of the {w} × {h} px image"));
    Ok(match fitted {
        Fitted::Dropped => None,
        f => f.bbox(),
    })
}

/// The rows of a ground-truth file that count: flag ≠ 0 (rows flagged 0, MOT16+ "ignore" regions and static
/// people, are dropped and counted), ids ≥ 0, boxes fitted to the image.
fn truth_rows(file: &str, text: &str, params: &MotParams, provenance: &mut Provenance) -> Result<Vec<Row>, ParseError> {
    let mut rows = parse_rows(file, text)?;
    if rows.is_empty() && !params.allow_empty {
        return Err(ParseError::in_file(
            file,
            "",
            "",
            "ground-truth rows `frame,id,left,top,width,height,conf,x,y,z` (the file has none; `ingest mot --allow-empty` accepts it)",
        ));
    }
    let mut kept = 0;
    for k in 0..rows.len() {
        let row = &rows[k];
        if row.id < 0 {
            return Err(ParseError::at_line(
                file,
                row.line,
                "id",
                &row.id.to_string(),
                "a target id ≥ 0",
            ));
        }
        if row.class.is_some() && row.conf == 0.0 {
            provenance.add_diagnostic(
                "mot_ground_truth_flag_0_dropped",
                1,
                format!(
                    "{file}:{}: ground truth flagged 0 (not to be considered); dropped",
                    row.line
                ),
            );
            continue;
        }
        let Some(bbox) = fit_to_image(file, row, params, provenance)? else {
            continue;
        };
        rows[k].bbox = bbox;
        rows.swap(kept, k);
        kept += 1;
    }
    rows.truncate(kept);
    Ok(rows)
}

/// The rows of a results file, boxes fitted to the image; ids are ≥ 0 or −1 (a plain detection, see
/// [`Row::track_id`]).
fn result_rows(
    file: &str,
    text: &str,
    params: &MotParams,
    provenance: &mut Provenance,
) -> Result<Vec<Row>, ParseError> {
    let mut rows = parse_rows(file, text)?;
    let mut kept = 0;
    for k in 0..rows.len() {
        let row = &rows[k];
        if row.id < -1 {
            return Err(ParseError::at_line(
                file,
                row.line,
                "id",
                &row.id.to_string(),
                "a track id ≥ 0, or -1",
            ));
        }
        let Some(bbox) = fit_to_image(file, row, params, provenance)? else {
            continue;
        };
        rows[k].bbox = bbox;
        rows.swap(kept, k);
        kept += 1;
    }
    rows.truncate(kept);
    Ok(rows)
}

/// Ground truth: every row with a non-zero "consider" flag becomes an [`ImageTruth`]; rows flagged 0 (MOT16+
/// "ignore" regions, static people) are dropped and counted. Ids must be ≥ 0.
pub fn parse_ground_truth(
    file: &str,
    text: &str,
    params: &MotParams,
    provenance: &mut Provenance,
) -> Result<Vec<ImageTruth>, ParseError> {
    Ok(truth_rows(file, text, params, provenance)?
        .into_iter()
        .map(|row| ImageTruth {
            t_ns: params.t_ns(row.frame),
            frame: row.frame,
            camera_id: params.sequence.clone(),
            target_id: row.id as u64,
            box_in_image: row.bbox,
            visibility: row.visibility,
        })
        .collect())
}

/// Tracker results or detections: every row becomes a [`Detection`]; id −1 (plain detections) gives no track.
pub fn parse_results(
    file: &str,
    text: &str,
    params: &MotParams,
    provenance: &mut Provenance,
) -> Result<Vec<Detection>, ParseError> {
    Ok(result_rows(file, text, params, provenance)?
        .into_iter()
        .map(|row| Detection {
            t_ns: params.t_ns(row.frame),
            frame: row.frame,
            camera_id: params.sequence.clone(),
            track_id: row.track_id(),
            box_in_image: row.bbox,
            score: row.conf,
            class: row.class.map(|c| c.to_string()),
            size_m: None,
            hsv_histogram: Vec::new(),
            point_in_world_m: None,
        })
        .collect())
}

/// One box of a sequence as the evaluation reads it: (frame, id, box); the id a target's (ground truth) or a
/// track's (results).
pub type FrameBox = (u64, u64, BoxPx);

/// [`parse_ground_truth`]'s boxes alone, without the records around them (what `eval mot` needs).
pub fn ground_truth_boxes(
    file: &str,
    text: &str,
    params: &MotParams,
    provenance: &mut Provenance,
) -> Result<Vec<FrameBox>, ParseError> {
    Ok(truth_rows(file, text, params, provenance)?
        .into_iter()
        .map(|row| (row.frame, row.id as u64, row.bbox))
        .collect())
}

/// [`parse_results`]'s boxes alone, as (frame, track id, box); a row with id −1 is an error here, as tracking
/// metrics need tracks.
pub fn track_boxes(
    file: &str,
    text: &str,
    params: &MotParams,
    provenance: &mut Provenance,
) -> Result<Vec<FrameBox>, ParseError> {
    result_rows(file, text, params, provenance)?
        .into_iter()
        .map(|row| match row.track_id() {
            Some(id) => Ok((row.frame, id, row.bbox)),
            None => Err(ParseError::at_line(
                file,
                row.line,
                "id",
                "-1",
                "a track id ≥ 0 (-1 is a detection without a track id; tracking metrics need tracks)",
            )),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> MotParams {
        MotParams {
            sequence: "S".into(),
            frame_rate_hz: 10.0,
            ..MotParams::default()
        }
    }

    #[test]
    fn rows_are_sorted_and_shifted_to_zero_based_pixels() {
        let text = "2,1,11,21,5,6,1,-1,-1,-1\n1,2,1,1,3,4,1,-1,-1,-1\n\n1,1,2,2,3,4,1,-1,-1,-1\n";
        let mut p = Provenance::new("t", &serde_json::json!({}));
        let gt = parse_ground_truth("gt.txt", text, &params(), &mut p).unwrap();
        let keys: Vec<_> = gt.iter().map(|g| (g.frame, g.target_id)).collect();
        assert_eq!(keys, [(1, 1), (1, 2), (2, 1)]);
        assert_eq!(
            gt[2].box_in_image,
            BoxPx {
                left_px: 10.0,
                top_px: 20.0,
                width_px: 5.0,
                height_px: 6.0
            }
        );
        assert_eq!(gt[2].t_ns, 100_000_000);
    }

    #[test]
    fn whitespace_separated_files_parse_too() {
        let text = "1 9 499.485000 157.830000 31.030000 75.170000 -1 -1 -1 -1\n";
        let mut p = Provenance::new("t", &serde_json::json!({}));
        let d = parse_results("res.txt", text, &params(), &mut p).unwrap();
        assert_eq!(d[0].track_id, Some(9));
        assert_eq!(d[0].score, -1.0);
    }

    #[test]
    fn bad_rows_name_line_field_value_and_expectation() {
        let cases = [
            ("1,1,1,1,3\n", "gt.txt:1: \"1,1,1,1,3\": expected at least 6 columns"),
            (
                "1,1,1,1,3,4\n1,1,1,1,nan,4\n",
                "gt.txt:2: width: \"nan\": expected a finite number",
            ),
            ("1,1,1,1,-3,4\n", "gt.txt:1: width: \"-3\": expected a size > 0"),
            ("0,1,1,1,3,4\n", "gt.txt:1: frame: \"0\": expected a frame number ≥ 1"),
            ("1.5,1,1,1,3,4\n", "gt.txt:1: frame: \"1.5\": expected a whole number"),
            (
                "1,4,1,1,3,4\n1,4,2,2,3,4\n",
                "gt.txt:2: id: \"4\": expected one box per id and frame (frame 1 has id 4 twice)",
            ),
            (
                "2,1,1,1,3,4\n1,4,1,1,3,4\n2,1,2,2,3,4\n1,4,2,2,3,4\n",
                "gt.txt:3: id: \"1\": expected one box per id and frame (frame 2 has id 1 twice)",
            ),
            (
                "1 4 1 1 3 4\n1 4 2 2 3 4\n1 4 3 3 3 4\n",
                "gt.txt:2: id: \"4\": expected one box per id",
            ),
            ("1,-1,1,1,3,4\n", "gt.txt:1: id: \"-1\": expected a target id ≥ 0"),
            (
                "1,1,1,1,3,4,1,1,1.5\n",
                "gt.txt:1: visibility: \"1.5\": expected a fraction in [0, 1]",
            ),
        ];
        for (text, expected) in cases {
            let mut p = Provenance::new("t", &serde_json::json!({}));
            let e = parse_ground_truth("gt.txt", text, &params(), &mut p)
                .unwrap_err()
                .to_string();
            assert!(e.starts_with(expected), "{text:?}: {e}");
        }
    }

    #[test]
    fn boxes_outside_the_image_are_clipped_counted_or_rejected() {
        let text = "1,1,-9,1,20,10,1,-1,-1,-1\n1,2,200,200,5,5,1,-1,-1,-1\n1,3,5,5,5,5,1,-1,-1,-1\n";
        let mut p = Provenance::new("t", &serde_json::json!({}));
        let clip = MotParams {
            image_width_px: 100,
            image_height_px: 100,
            outside_image: OutsideImage::Clip,
            ..params()
        };
        let gt = parse_ground_truth("gt.txt", text, &clip, &mut p).unwrap();
        assert_eq!(gt.len(), 2);
        assert_eq!(
            gt[0].box_in_image,
            BoxPx {
                left_px: 0.0,
                top_px: 0.0,
                width_px: 10.0,
                height_px: 10.0
            }
        );
        let codes: Vec<_> = p.diagnostics.iter().map(|d| (d.code.as_str(), d.count)).collect();
        assert_eq!(codes, [("box_clipped_to_image", 1), ("box_outside_image_dropped", 1)]);
        let reject = MotParams {
            outside_image: OutsideImage::Reject,
            ..clip.clone()
        };
        let e = parse_ground_truth("gt.txt", text, &reject, &mut p)
            .unwrap_err()
            .to_string();
        let keep = MotParams {
            outside_image: OutsideImage::Keep,
            ..clip
        };
        let mut p = Provenance::new("t", &serde_json::json!({}));
        let gt = parse_ground_truth("gt.txt", text, &keep, &mut p).unwrap();
        assert_eq!(gt.len(), 3);
        let codes: Vec<_> = p.diagnostics.iter().map(|d| (d.code.as_str(), d.count)).collect();
        assert_eq!(codes, [("box_outside_image_kept", 2)]);
        assert!(
            e.starts_with(
                "gt.txt:1: box: \"[-9, 1, 20, 10]\": expected a box (left, top, width, height) inside the 100 × 100 px image"
            ),
            "{e}"
        );
    }

    /// The one-pass reader (`plain_row`) gives the rows, and the errors, that reading every row column by
    /// column (`checked_row`) gives, to the bit.
    #[test]
    fn the_fast_path_reads_rows_as_the_checked_path_does() {
        fn checked_rows(text: &str) -> Result<Vec<Row>, ParseError> {
            let mut columns = [""; MAX_COLUMNS];
            let mut rows = Vec::new();
            for (k, raw) in text.lines().enumerate() {
                rows.extend(checked_row("f.txt", k as u64 + 1, raw, &mut columns)?);
            }
            Ok(rows)
        }
        let check = |text: &str| {
            let (fast, checked) = (read_rows("f.txt", text), checked_rows(text));
            assert_eq!(format!("{fast:?}"), format!("{checked:?}"), "{text:?}");
        };
        let values = [
            "1",
            "2",
            "-1",
            "+3",
            "-0",
            "0",
            "007",
            "3.0",
            "3.",
            ".5",
            "1.5",
            "-12.75",
            "0.5",
            "1e3",
            "nan",
            "inf",
            "1234567890123456",
            "999999999999999",
            "99999999999999999",
            "abc",
            "",
            " 4 ",
            "\t5\x0b",
            "\u{a0}6",
            "7\u{a0}",
            "1 2",
            "0.25\r",
            "x",
            "\u{e9}",
            "1\u{a0}2",
        ];
        let separators = [",", ", ", " ,", " ", "\t", "  ", ",,", " , "];
        let ends = ["\n", "\r\n", "", " \n", "\u{a0}\n", "\n\n", "\r", ","];
        let mut state = 0x9E37_79B9_7F4A_7C15_u64;
        let mut next = |n: usize| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state % n as u64) as usize
        };
        for _ in 0..20_000 {
            let columns = 4 + next(8);
            let separator = separators[next(separators.len())];
            let mut text = String::new();
            for _ in 0..1 + next(3) {
                for k in 0..columns {
                    if k > 0 {
                        // Mostly one separator a row; now and then another.
                        text.push_str(if next(10) == 0 {
                            separators[next(separators.len())]
                        } else {
                            separator
                        });
                    }
                    // Mostly plain numbers that pass the checks.
                    text.push_str(if next(4) == 0 {
                        values[next(values.len())]
                    } else {
                        values[next(4)]
                    });
                }
                text.push_str(ends[next(ends.len())]);
            }
            check(&text);
        }
        for text in [
            "1,1,399,182,121,229,1,-1,-1,-1\r\n1,2,282,201,92,184,1,-1,-1,-1\r\n",
            "1 9 499.485000 157.830000 31.030000 75.170000 -1 -1 -1 -1\n",
            "1,1,1,1,3,4,1,1,0.5\n1,2,1,1,3,4,0,7,1.0\n1,3,1,1,3,4,1,-2,1\n1,4,1,1,3,4,1,1,1.5\n",
            "  1,1,1,1,3,4  \n\n\t\n2 1 1 1 3 4\n2 1 1 1 3 4 , 5\n",
            "1,1,1,1,3,4,1,\u{e9},x,\u{a0}\n1 1 1 1 3 4 1 \u{e9} x\n1 1 1 1 3 4 1 1\u{a0}1\n",
            "",
            "\n",
        ] {
            check(text);
        }
    }

    #[test]
    fn mot16_ground_truth_drops_flag_0_rows_with_a_count() {
        let text = "1,1,1,1,3,4,1,1,0.5\n1,2,1,1,3,4,0,7,1.0\n";
        let mut p = Provenance::new("t", &serde_json::json!({}));
        let gt = parse_ground_truth("gt.txt", text, &params(), &mut p).unwrap();
        assert_eq!(gt.len(), 1);
        assert_eq!(gt[0].visibility, Some(0.5));
        assert_eq!(p.diagnostics[0].code, "mot_ground_truth_flag_0_dropped");
    }
}
