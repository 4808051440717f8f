//! A chart of means with their intervals: per series a marker at each mean, a vertical bar from the
//! interval's low to its high end, and a thin line joining the means. Series are shifted apart along x by a
//! few pixels each, so that no marker, bar or line hides under another's.

use crate::report::axis::finite_range;
use crate::report::line::{frame, PLOT_LEFT, PLOT_RIGHT};
use crate::report::svg::{colour, legend};

/// One point: x, the mean and the interval's ends.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IntervalPoint {
    pub x: f64,
    pub mean: f64,
    pub low: f64,
    pub high: f64,
}

/// One named series, in the order of its points (sorted by x).
#[derive(Clone, Debug, PartialEq)]
pub struct IntervalSeries {
    pub name: String,
    pub points: Vec<IntervalPoint>,
}

/// Series of means with intervals on shared axes; the k-th series gets the palette's k-th colour.
#[derive(Clone, Debug, PartialEq)]
pub struct IntervalChart {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<IntervalSeries>,
    /// A dashed horizontal line at this y (0 for a chart of differences), when given.
    pub reference_y: Option<f64>,
}

/// Pixels between neighbouring series' positions at one x.
const DODGE_PX: f64 = 7.0;

impl IntervalChart {
    /// The chart as an SVG document. Points with a non-finite value are left out (a gap in the line).
    pub fn render(&self) -> String {
        let finite =
            |p: &&IntervalPoint| p.x.is_finite() && p.mean.is_finite() && p.low.is_finite() && p.high.is_finite();
        let all = || self.series.iter().flat_map(|s| s.points.iter().filter(finite));
        let x_range = finite_range(all().map(|p| p.x)).unwrap_or((0.0, 1.0));
        let y_range = finite_range(all().flat_map(|p| [p.low, p.high]).chain(self.reference_y)).unwrap_or((0.0, 1.0));
        // Room at both ends for the shifted series.
        let margin = DODGE_PX * self.series.len() as f64;
        let entries: Vec<(String, &str)> = self
            .series
            .iter()
            .enumerate()
            .map(|(k, s)| (s.name.clone(), colour(k)))
            .collect();
        let labels = [self.title.as_str(), self.x_label.as_str(), self.y_label.as_str()];
        let (mut doc, x, y, legend_top) = frame(labels, x_range, y_range, margin, &entries);
        if let Some(r) = self.reference_y {
            let py = y.px(r);
            let mut x0 = PLOT_LEFT;
            while x0 < PLOT_RIGHT {
                doc.line(x0, py, (x0 + 6.0).min(PLOT_RIGHT), py, "#777777", 1.0);
                x0 += 10.0;
            }
        }
        let centre = (self.series.len() as f64 - 1.0) / 2.0;
        for (k, s) in self.series.iter().enumerate() {
            let shift = (k as f64 - centre) * DODGE_PX;
            let c = colour(k);
            for run in s.points.split(|p| !finite(&p)) {
                let px: Vec<(f64, f64)> = run.iter().map(|p| (x.px(p.x) + shift, y.px(p.mean))).collect();
                if px.len() > 1 {
                    doc.polyline(&px, c, &s.name);
                }
            }
            for p in s.points.iter().filter(finite) {
                let (px, lo, hi) = (x.px(p.x) + shift, y.px(p.low), y.px(p.high));
                doc.line(px, lo, px, hi, c, 1.5);
                doc.line(px - 3.0, lo, px + 3.0, lo, c, 1.5);
                doc.line(px - 3.0, hi, px + 3.0, hi, c, 1.5);
                let tip = format!("{} at {}: {:.3} [{:.3}, {:.3}]", s.name, p.x, p.mean, p.low, p.high);
                doc.circle(px, y.px(p.mean), 3.5, c, &tip);
            }
        }
        legend(&mut doc, PLOT_LEFT, legend_top, PLOT_RIGHT - PLOT_LEFT, &entries);
        doc.finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn point(x: f64, mean: f64) -> IntervalPoint {
        IntervalPoint {
            x,
            mean,
            low: mean - 1.0,
            high: mean + 1.0,
        }
    }

    #[test]
    fn equal_series_are_drawn_apart_with_markers_and_bars() {
        let series = |name: &str| IntervalSeries {
            name: name.into(),
            points: vec![point(1.0, 2.0), point(2.0, 3.0), point(3.0, f64::NAN)],
        };
        let chart = IntervalChart {
            title: "t".into(),
            x_label: "x".into(),
            y_label: "y".into(),
            series: vec![series("a"), series("b")],
            reference_y: Some(0.0),
        };
        let svg = chart.render();
        // Two finite points per series: a marker each, and one line per series.
        assert_eq!(svg.matches("<circle").count(), 4);
        assert_eq!(svg.matches("<polyline").count(), 2);
        let cx: Vec<&str> = svg
            .match_indices("<circle cx=\"")
            .map(|(i, m)| svg[i + m.len()..].split('"').next().unwrap())
            .collect();
        assert_ne!(
            cx[0], cx[2],
            "the second series' marker sits beside the first's: {cx:?}"
        );
        assert!(!svg.contains("NaN"));
        assert_eq!(svg, chart.render());
    }
}
