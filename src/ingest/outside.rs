//! One policy for boxes that reach outside their image, the same in every ingest (`--outside-image
//! clip|reject|keep`, parameter `outside_image`).
//!
//! - `clip`: a box reaching outside is cut to the image (counted, `box_clipped_to_image`); a box with nothing
//!   inside the image is dropped (counted, `box_outside_image_dropped`).
//! - `reject`: the first box reaching outside fails the ingest with its file, line or path, and value.
//! - `keep`: the box stays as annotated (counted, `box_outside_image_kept`), as MOTChallenge's own
//!   evaluation does.
//!
//! A box is outside when an edge passes the image border by more than [`SLACK_PX`] (decimal rounding of
//! `left + width` in text files must not count).

use crate::log::Provenance;
use crate::scene::BoxPx;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// How far an edge may pass the image border before the box counts as reaching outside, pixels.
pub const SLACK_PX: f64 = 1e-6;

/// What to do with a box that reaches outside its image.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum OutsideImage {
    /// Cut it to the image and count it; drop (and count) a box with nothing inside the image.
    Clip,
    /// Reject the input.
    Reject,
    /// Keep it as annotated, counted.
    Keep,
}

/// A box checked against its image.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Fitted {
    /// Inside the image (within [`SLACK_PX`]): unchanged.
    Inside(BoxPx),
    /// Reached outside and was cut to the image (`clip`).
    Clipped(BoxPx),
    /// Reached outside and was kept as it is (`keep`).
    Kept(BoxPx),
    /// Nothing of it is inside the image (`clip`): the record is dropped.
    Dropped,
}

impl Fitted {
    /// The box to write, if any.
    pub fn bbox(self) -> Option<BoxPx> {
        match self {
            Fitted::Inside(b) | Fitted::Clipped(b) | Fitted::Kept(b) => Some(b),
            Fitted::Dropped => None,
        }
    }
}

/// Why a box was refused under `reject`: the value as shown and what was expected (the caller adds where).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Refused {
    pub value: String,
    pub expected: String,
}

/// Checks `b` against an image of `width_px` × `height_px` and applies `policy`.
pub fn fit(b: BoxPx, width_px: f64, height_px: f64, policy: OutsideImage) -> Result<Fitted, Refused> {
    let right = b.left_px + b.width_px;
    let bottom = b.top_px + b.height_px;
    let inside = b.left_px >= -SLACK_PX
        && b.top_px >= -SLACK_PX
        && right <= width_px + SLACK_PX
        && bottom <= height_px + SLACK_PX;
    if inside {
        return Ok(Fitted::Inside(b));
    }
    match policy {
        OutsideImage::Keep => Ok(Fitted::Kept(b)),
        OutsideImage::Reject => Err(Refused {
            value: format!("[{}, {}, {}, {}]", b.left_px, b.top_px, b.width_px, b.height_px),
            expected: format!("a box (left, top, width, height) inside the {width_px} × {height_px} px image"),
        }),
        OutsideImage::Clip => {
            let (x0, y0) = (b.left_px.max(0.0), b.top_px.max(0.0));
            let (x1, y1) = (right.min(width_px), bottom.min(height_px));
            if x1 <= x0 || y1 <= y0 {
                return Ok(Fitted::Dropped);
            }
            Ok(Fitted::Clipped(BoxPx {
                left_px: x0,
                top_px: y0,
                width_px: x1 - x0,
                height_px: y1 - y0,
            }))
        }
    }
}

/// A count of repaired or dropped records for one reason, with the first example.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Tally {
    pub count: u64,
    pub first: String,
}

impl Tally {
    pub fn add(&mut self, example: impl FnOnce() -> String) {
        if self.count == 0 {
            self.first = example();
        }
        self.count += 1;
    }
}

/// How many boxes of an ingest were clipped, dropped or kept outside their image.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct OutsideCounts {
    pub clipped: Tally,
    pub dropped: Tally,
    pub kept: Tally,
}

impl OutsideCounts {
    /// Counts `fitted`; `example` names the record (file and line, camera, frame) for the first of a kind.
    pub fn count(&mut self, fitted: &Fitted, example: impl FnOnce() -> String) {
        match fitted {
            Fitted::Inside(_) => {}
            Fitted::Clipped(_) => self.clipped.add(example),
            Fitted::Kept(_) => self.kept.add(example),
            Fitted::Dropped => self.dropped.add(example),
        }
    }

    /// Puts the counts into the provenance's diagnostics, under the codes `{prefix}box_clipped_to_image`,
    /// `{prefix}box_outside_image_dropped` and `{prefix}box_outside_image_kept`; `what` names the records
    /// ("detection boxes").
    pub fn report(&self, provenance: &mut Provenance, prefix: &str, what: &str) {
        for (code, tally, done) in [
            (
                "box_clipped_to_image",
                &self.clipped,
                "reaching outside the image, clipped to it",
            ),
            (
                "box_outside_image_dropped",
                &self.dropped,
                "wholly outside the image, dropped",
            ),
            (
                "box_outside_image_kept",
                &self.kept,
                "reaching outside the image, kept as annotated",
            ),
        ] {
            if tally.count > 0 {
                let detail = format!("{what} {done}; first: {}", tally.first);
                provenance.add_diagnostic(&format!("{prefix}{code}"), tally.count, detail);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn b(left_px: f64, top_px: f64, width_px: f64, height_px: f64) -> BoxPx {
        BoxPx {
            left_px,
            top_px,
            width_px,
            height_px,
        }
    }

    #[test]
    fn each_policy_does_what_it_says() {
        let inside = b(0.0, 0.0, 100.0, 50.0);
        let across = b(-10.0, 40.0, 30.0, 20.0);
        let beyond = b(120.0, 10.0, 5.0, 5.0);
        for policy in [OutsideImage::Clip, OutsideImage::Reject, OutsideImage::Keep] {
            assert_eq!(fit(inside, 100.0, 50.0, policy), Ok(Fitted::Inside(inside)));
            // Decimal rounding of an edge on the border is not outside.
            let rounded = b(99.9999999, 0.0, 0.0000002, 50.0);
            assert_eq!(fit(rounded, 100.0, 50.0, policy), Ok(Fitted::Inside(rounded)));
        }
        assert_eq!(
            fit(across, 100.0, 50.0, OutsideImage::Clip),
            Ok(Fitted::Clipped(b(0.0, 40.0, 20.0, 10.0)))
        );
        assert_eq!(fit(beyond, 100.0, 50.0, OutsideImage::Clip), Ok(Fitted::Dropped));
        assert_eq!(fit(across, 100.0, 50.0, OutsideImage::Keep), Ok(Fitted::Kept(across)));
        let refused = fit(across, 100.0, 50.0, OutsideImage::Reject).unwrap_err();
        assert_eq!(refused.value, "[-10, 40, 30, 20]");
        assert!(refused.expected.contains("100 × 50 px"), "{}", refused.expected);
    }

    #[test]
    fn counts_reach_the_provenance_by_code() {
        let mut counts = OutsideCounts::default();
        for (i, fitted) in [
            Fitted::Clipped(b(0.0, 0.0, 1.0, 1.0)),
            Fitted::Clipped(b(0.0, 0.0, 1.0, 1.0)),
            Fitted::Dropped,
            Fitted::Inside(b(0.0, 0.0, 1.0, 1.0)),
        ]
        .iter()
        .enumerate()
        {
            counts.count(fitted, || format!("line {i}"));
        }
        let mut p = Provenance::new("test", &());
        counts.report(&mut p, "", "boxes");
        let codes: Vec<_> = p.diagnostics.iter().map(|d| (d.code.as_str(), d.count)).collect();
        assert_eq!(codes, [("box_clipped_to_image", 2), ("box_outside_image_dropped", 1)]);
        assert!(
            p.diagnostics[0].detail.ends_with("first: line 0"),
            "{}",
            p.diagnostics[0].detail
        );
    }
}
