//! A coverage timeline: one row per target, a grey bar where it exists, and coloured spans where it was
//! tracked, one colour per identity or hypothesis (the key).

use crate::report::axis::{axis, draw_x_axis, finite_range, format_tick, nice_ticks};
use crate::report::svg::{colour, legend, text_width, Anchor, Doc};
use std::collections::BTreeMap;

/// An interval `[start, end]` of a row covered by the hypothesis (or identity) `key`.
#[derive(Clone, Debug, PartialEq)]
pub struct Span {
    pub start: f64,
    pub end: f64,
    pub key: String,
}

/// One target: its label, where it exists (drawn grey, under the spans) and the spans that cover it.
#[derive(Clone, Debug, PartialEq)]
pub struct TimelineRow {
    pub label: String,
    /// Intervals in which the target exists (is in the ground truth).
    pub present: Vec<(f64, f64)>,
    pub spans: Vec<Span>,
}

/// Rows top to bottom on a shared horizontal axis. Keys get colours in the order they first appear
/// (row by row, span by span), cycling through the palette; with at most ten keys a legend names them,
/// otherwise the tooltips do.
#[derive(Clone, Debug, PartialEq)]
pub struct Timeline {
    pub title: String,
    pub x_label: String,
    pub rows: Vec<TimelineRow>,
}

const WIDTH: f64 = 860.0;
const RIGHT: f64 = 20.0;
const TOP: f64 = 40.0;
const ROW_HEIGHT: f64 = 14.0;
const MAX_LABEL_PX: f64 = 180.0;
/// Rows per page of [`Timeline::render_pages`]: with the axis and legend, a page stays under a screen's height.
pub const ROWS_PER_PAGE: usize = 50;

impl Timeline {
    /// Each key's colour index, in order of first appearance.
    pub fn key_colours(&self) -> BTreeMap<&str, usize> {
        let mut keys = BTreeMap::new();
        for span in self.rows.iter().flat_map(|r| &r.spans) {
            let next = keys.len();
            keys.entry(span.key.as_str()).or_insert(next);
        }
        keys
    }

    /// The chart as one SVG document, however many rows it has.
    pub fn render(&self) -> String {
        self.render_rows(&self.title, &self.rows, self.range(), &self.key_colours())
    }

    /// The chart as pages of at most [`ROWS_PER_PAGE`] rows (about 800 px each), on the same time axis and
    /// with the same colours, titled "(rows a–b of n)" when there is more than one.
    pub fn render_pages(&self) -> Vec<String> {
        let range = self.range();
        let chunks: Vec<&[TimelineRow]> = self.rows.chunks(ROWS_PER_PAGE).collect();
        if chunks.len() <= 1 {
            return vec![self.render()];
        }
        let n = self.rows.len();
        // Every page's colours and legend are the whole chart's: computed once, not per page.
        let colours = self.key_colours();
        chunks
            .iter()
            .enumerate()
            .map(|(k, rows)| {
                let first = k * ROWS_PER_PAGE + 1;
                let title = format!("{} (rows {first}–{} of {n})", self.title, first + rows.len() - 1);
                self.render_rows(&title, rows, range, &colours)
            })
            .collect()
    }

    /// The pages as report files: `<stem>.svg` alone, or `<stem>-1.svg`, `<stem>-2.svg`, ... (`-01` from ten pages)
    pub fn page_files(&self, stem: &str) -> Vec<(String, String)> {
        let pages = self.render_pages();
        if pages.len() == 1 {
            return vec![(format!("{stem}.svg"), pages.into_iter().next().unwrap_or_default())];
        }
        // Numbers of one width, so that the files also sort in page order.
        let width = pages.len().to_string().len();
        pages
            .into_iter()
            .enumerate()
            .map(|(k, svg)| (format!("{stem}-{:0width$}.svg", k + 1), svg))
            .collect()
    }

    /// The time range every row spans.
    fn range(&self) -> (f64, f64) {
        let ends = self.rows.iter().flat_map(|r| {
            r.present
                .iter()
                .flat_map(|p| [p.0, p.1])
                .chain(r.spans.iter().flat_map(|s| [s.start, s.end]))
        });
        finite_range(ends).unwrap_or((0.0, 1.0))
    }

    fn render_rows(
        &self,
        title: &str,
        rows: &[TimelineRow],
        range: (f64, f64),
        colours: &BTreeMap<&str, usize>,
    ) -> String {
        let left = 12.0
            + rows
                .iter()
                .map(|r| text_width(&r.label, 11.0))
                .fold(40.0, f64::max)
                .min(MAX_LABEL_PX);
        let plot_right = WIDTH - RIGHT;
        let plot_bottom = TOP + ROW_HEIGHT * rows.len().max(1) as f64;
        let (ticks, step, x) = axis(range, left, plot_right, 8);
        let (_, fine_step) = nice_ticks(x.lo, x.hi, 1000);

        let mut by_colour: Vec<(&str, usize)> = colours.iter().map(|(k, &c)| (*k, c)).collect();
        by_colour.sort_by_key(|&(_, c)| c);
        let entries: Vec<(String, &str)> = if by_colour.len() <= 10 {
            by_colour.iter().map(|&(k, c)| (k.to_string(), colour(c))).collect()
        } else {
            Vec::new()
        };
        let legend_top = plot_bottom + 44.0;
        let legend_h = legend(&mut Doc::new(0.0, 0.0), left, legend_top, plot_right - left, &entries);
        let mut doc = Doc::new(WIDTH, legend_top + legend_h + 8.0);
        doc.title(left, 22.0, title);
        for &t in &ticks {
            doc.line(x.px(t), TOP, x.px(t), plot_bottom, "#eeeeee", 1.0);
        }
        draw_x_axis(&mut doc, &ticks, step, &x, plot_bottom);
        doc.line(left, plot_bottom, plot_right, plot_bottom, "#333333", 1.0);
        doc.text(
            (left + plot_right) / 2.0,
            plot_bottom + 34.0,
            Anchor::Middle,
            &self.x_label,
            false,
        );
        let fmt = |v: f64| format_tick(v, fine_step);

        for (i, row) in rows.iter().enumerate() {
            let y0 = TOP + ROW_HEIGHT * i as f64;
            let label = shorten(&row.label, MAX_LABEL_PX);
            doc.text(left - 6.0, y0 + ROW_HEIGHT - 3.0, Anchor::End, &label, false);
            for &(a, b) in row.present.iter().filter(|p| p.0.is_finite() && p.1.is_finite()) {
                let tip = format!("{} present {}–{}", row.label, fmt(a), fmt(b));
                doc.rect(
                    x.px(a),
                    y0 + 2.0,
                    (x.px(b) - x.px(a)).max(1.0),
                    ROW_HEIGHT - 4.0,
                    "#e4e4e4",
                    Some(&tip),
                );
            }
            for s in row.spans.iter().filter(|s| s.start.is_finite() && s.end.is_finite()) {
                let tip = format!("{} ← {} {}–{}", row.label, s.key, fmt(s.start), fmt(s.end));
                let fill = colour(colours[s.key.as_str()]);
                let w = (x.px(s.end) - x.px(s.start)).max(1.0);
                doc.rect(x.px(s.start), y0 + 4.0, w, ROW_HEIGHT - 8.0, fill, Some(&tip));
            }
        }
        if entries.is_empty() && !by_colour.is_empty() {
            let note = format!("{} keys; hover a span for its key", by_colour.len());
            doc.text(left, legend_top + 9.0, Anchor::Start, &note, false);
        }
        legend(&mut doc, left, legend_top, plot_right - left, &entries);
        doc.finish()
    }
}

/// `text`, cut with an ellipsis to fit in `max_px` at the label size.
fn shorten(text: &str, max_px: f64) -> String {
    if text_width(text, 11.0) <= max_px {
        return text.to_string();
    }
    let keep = (max_px / (0.6 * 11.0)) as usize - 1;
    text.chars().take(keep).chain(['…']).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn span(start: f64, end: f64, key: &str) -> Span {
        Span {
            start,
            end,
            key: key.into(),
        }
    }

    fn timeline() -> Timeline {
        Timeline {
            title: "coverage".into(),
            x_label: "time (s)".into(),
            rows: vec![
                TimelineRow {
                    label: "target 1".into(),
                    present: vec![(0.0, 100.0)],
                    spans: vec![span(0.0, 40.0, "h7"), span(50.0, 100.0, "h9")],
                },
                TimelineRow {
                    label: "target 2".into(),
                    present: vec![(20.0, 60.0)],
                    spans: vec![span(20.0, 60.0, "h9")],
                },
            ],
        }
    }

    #[test]
    fn keys_keep_their_colour_across_rows() {
        let t = timeline();
        let colours = t.key_colours();
        assert_eq!(colours["h7"], 0);
        assert_eq!(colours["h9"], 1);
        let svg = t.render();
        assert_eq!(svg.matches(&format!("fill=\"{}\"><title>target", colour(1))).count(), 2);
        assert_eq!(svg.matches("fill=\"#e4e4e4\"").count(), 2);
        assert!(svg.contains("<title>target 1 ← h7 0.0–40.0</title>"), "{svg}");
    }

    #[test]
    fn span_widths_are_proportional_to_their_durations() {
        let svg = timeline().render();
        let width_of = |tip: &str| -> f64 {
            let end = svg.find(&format!("<title>{tip}</title>")).expect(tip);
            let r = &svg[svg[..end].rfind("<rect").unwrap()..end];
            let w = &r[r.find("width=\"").unwrap() + 7..];
            w[..w.find('"').unwrap()].parse().unwrap()
        };
        let a = width_of("target 1 ← h7 0.0–40.0");
        let b = width_of("target 2 ← h9 20.0–60.0");
        assert!((a - b).abs() < 0.011, "{a} {b}");
        let c = width_of("target 1 ← h9 50.0–100.0");
        assert!((c / a - 1.25).abs() < 1e-3, "{c} {a}");
    }

    #[test]
    fn many_keys_drop_the_legend_for_a_note() {
        let mut t = timeline();
        t.rows[0].spans = (0..12)
            .map(|k| span(k as f64, k as f64 + 0.5, &format!("k{k}")))
            .collect();
        let svg = t.render();
        assert!(svg.contains("13 keys; hover a span for its key"), "{svg}");
        assert_eq!(t.key_colours()["k10"], 10);
    }

    #[test]
    fn long_timelines_are_paged_on_one_axis() {
        let mut t = timeline();
        t.rows = (0..ROWS_PER_PAGE + 3)
            .map(|k| TimelineRow {
                label: format!("target {k}"),
                present: vec![(k as f64, k as f64 + 10.0)],
                spans: vec![span(k as f64, k as f64 + 5.0, "h1")],
            })
            .collect();
        let files = t.page_files("coverage");
        let names: Vec<&str> = files.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(names, ["coverage-1.svg", "coverage-2.svg"]);
        assert!(files[1].1.contains("(rows 51–53 of 53)"), "{}", files[1].1);
        let height = |svg: &str| -> f64 {
            let h = &svg[svg.find("height=\"").unwrap() + 8..];
            h[..h.find('"').unwrap()].parse().unwrap()
        };
        assert!(height(&files[0].1) < 900.0 && height(&files[1].1) < height(&files[0].1));
        // The same axis on both pages: the same tick labels.
        let ticks = |svg: &str| -> Vec<String> {
            svg.split("text-anchor=\"middle\">")
                .skip(1)
                .map(|t| t[..t.find('<').unwrap()].to_string())
                .collect()
        };
        assert_eq!(ticks(&files[0].1), ticks(&files[1].1));
        assert!(
            ticks(&files[0].1).contains(&"0".to_string()),
            "{:?}",
            ticks(&files[0].1)
        );
        assert_eq!(timeline().page_files("c").len(), 1);
    }

    #[test]
    fn long_labels_are_shortened() {
        assert_eq!(shorten("short", 180.0), "short");
        let s = shorten(&"x".repeat(100), 180.0);
        assert!(s.ends_with('…') && s.chars().count() < 30);
    }
}
