//! Axes: "nice" tick positions (1, 2 or 5 × 10^k), their fixed formatting, and linear scales.

use crate::report::svg::{Anchor, Doc};

/// Ticks covering `[lo, hi]`: about `target` of them (at least 2), at multiples of a step of 1, 2 or 5 ×
/// 10^k, from the last multiple at or below `lo` to the first at or above `hi`, with the step. A degenerate
/// or non-finite range is widened to one unit around its value (or `[0, 1]`).
pub fn nice_ticks(lo: f64, hi: f64, target: usize) -> (Vec<f64>, f64) {
    let (lo, hi) = match (lo.is_finite(), hi.is_finite()) {
        (true, true) if hi > lo => (lo, hi),
        (true, true) => (lo - 0.5, lo + 0.5),
        (true, false) => (lo - 0.5, lo + 0.5),
        (false, true) => (hi - 0.5, hi + 0.5),
        (false, false) => (0.0, 1.0),
    };
    let raw = (hi - lo) / target.max(2) as f64;
    let magnitude = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * magnitude)
        .find(|&s| s >= raw * (1.0 - 1e-9))
        .unwrap_or(10.0 * magnitude);
    let first = (lo / step + 1e-9).floor() as i64;
    let last = (hi / step - 1e-9).ceil() as i64;
    // Multiples computed as k·step (not by repeated addition), so 0.1·3 prints as 0.3.
    let ticks = (first..=last.max(first + 1)).map(|k| k as f64 * step).collect();
    (ticks, step)
}

/// A tick label: as many decimals as `step` needs (none for a step of 1 or more), no negative zero.
pub fn format_tick(value: f64, step: f64) -> String {
    // The fewest decimals that print the step exactly (0.25 needs 2, 0.2 needs 1, 500 none).
    let decimals = (0..=12)
        .find(|&d| {
            let scaled = step * 10f64.powi(d);
            !scaled.is_finite() || (scaled - scaled.round()).abs() <= 1e-6 * scaled.abs().max(1.0)
        })
        .unwrap_or(12) as usize;
    let s = format!("{value:.decimals$}");
    if s.trim_start_matches('-').chars().all(|c| c == '0' || c == '.') {
        s.trim_start_matches('-').to_string()
    } else {
        s
    }
}

/// A linear map from data values to pixels.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Scale {
    pub lo: f64,
    pub hi: f64,
    pub px_lo: f64,
    pub px_hi: f64,
}

impl Scale {
    pub fn px(&self, v: f64) -> f64 {
        self.px_lo + (v - self.lo) / (self.hi - self.lo) * (self.px_hi - self.px_lo)
    }
}

/// The range of finite values in `values`, or `None`.
pub(crate) fn finite_range(values: impl IntoIterator<Item = f64>) -> Option<(f64, f64)> {
    values
        .into_iter()
        .filter(|v| v.is_finite())
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
        })
}

/// Ticks and the scale they span, for a data range mapped onto `[px_lo, px_hi]`.
pub(crate) fn axis(range: (f64, f64), px_lo: f64, px_hi: f64, target: usize) -> (Vec<f64>, f64, Scale) {
    let (ticks, step) = nice_ticks(range.0, range.1, target);
    let scale = Scale {
        lo: ticks[0],
        hi: *ticks.last().expect("at least two ticks"),
        px_lo,
        px_hi,
    };
    (ticks, step, scale)
}

/// Horizontal grid lines with labels at the left of the plot, for a vertical scale.
pub(crate) fn draw_y_axis(doc: &mut Doc, ticks: &[f64], step: f64, y: &Scale, x_left: f64, x_right: f64) {
    for &t in ticks {
        let py = y.px(t);
        doc.line(x_left, py, x_right, py, "#dddddd", 1.0);
        doc.text(x_left - 6.0, py + 4.0, Anchor::End, &format_tick(t, step), false);
    }
}

/// Tick marks and labels under the plot, for a horizontal scale.
pub(crate) fn draw_x_axis(doc: &mut Doc, ticks: &[f64], step: f64, x: &Scale, y_bottom: f64) {
    for &t in ticks {
        let px = x.px(t);
        doc.line(px, y_bottom, px, y_bottom + 4.0, "#333333", 1.0);
        doc.text(px, y_bottom + 16.0, Anchor::Middle, &format_tick(t, step), false);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_nice_and_cover_the_range() {
        let (t, step) = nice_ticks(0.0, 1.0, 5);
        assert_eq!(step, 0.2);
        assert_eq!(t.len(), 6);
        assert_eq!(format_tick(t[3], step), "0.6");
        let (t, step) = nice_ticks(3.0, 1437.0, 6);
        assert_eq!(step, 500.0);
        assert_eq!(t, vec![0.0, 500.0, 1000.0, 1500.0]);
        let (t, step) = nice_ticks(-0.013, 0.042, 5);
        assert_eq!(step, 0.02);
        assert!(t[0] <= -0.013 && *t.last().unwrap() >= 0.042);
        assert_eq!(format_tick(t[0], step), "-0.02");
        assert_eq!(format_tick(t[1], step), "0.00");
    }

    #[test]
    fn degenerate_ranges_are_widened() {
        let (t, _) = nice_ticks(5.0, 5.0, 4);
        assert!(t[0] <= 4.5 && *t.last().unwrap() >= 5.5);
        let (t, _) = nice_ticks(f64::NAN, f64::INFINITY, 4);
        assert!(t[0] <= 0.0 && *t.last().unwrap() >= 1.0);
    }

    #[test]
    fn tick_labels_have_fixed_decimals() {
        assert_eq!(format_tick(1500.0, 500.0), "1500");
        assert_eq!(format_tick(0.25, 0.05), "0.25");
        assert_eq!(format_tick(0.2, 0.2), "0.2");
        assert_eq!(format_tick(0.5, 0.25), "0.50");
        assert_eq!(format_tick(-0.0, 0.1), "0.0");
        assert_eq!(format_tick(-1e-17, 0.1), "0.0");
    }
}
