//! The tables and plots of `argus experiment active` (the paper's Figure 5): per (actors, strategy) each
//! metric's mean and 95 % interval over seeds, the paired difference of two strategies, and one chart per
//! metric with markers and intervals.

use crate::replay::experiment::{Paired, Row, Summary, Sweep};
use crate::report::{IntervalChart, IntervalPoint, IntervalSeries};

fn cell(v: Option<Summary>) -> String {
    v.map_or("-".into(), |s| {
        if s.n < 2 {
            format!("{:.3}", s.mean)
        } else {
            format!("{:.3} [{:.3}, {:.3}]", s.mean, s.low, s.high)
        }
    })
}

const HEADER: [&str; 9] = [
    "actors",
    "strategy",
    "delay (frames)",
    "delay (s)",
    "size / frame",
    "size / target",
    "size, lifetime max",
    "observed",
    "never acquired",
];

fn cells(r: &Row) -> [String; 9] {
    [
        r.actors.to_string(),
        r.strategy.label().to_string(),
        cell(r.mean_acquisition_delay_frames),
        cell(r.mean_acquisition_delay_s),
        cell(r.size_increase_per_frame),
        cell(r.size_increase_per_target),
        cell(r.lifetime_max_size_increase),
        cell(r.observed_share),
        cell(r.never_acquired),
    ]
}

const PAIRED_HEADER: [&str; 5] = [
    "actors",
    "difference",
    "delay (frames)",
    "size / frame",
    "never acquired",
];

fn paired_cells(p: &Paired) -> [String; 5] {
    [
        p.actors.to_string(),
        format!("{} − {}", p.a.label(), p.b.label()),
        cell(p.mean_acquisition_delay_frames),
        cell(p.size_increase_per_frame),
        cell(p.never_acquired),
    ]
}

/// A table in aligned columns (each column as wide as its widest cell).
fn aligned<const N: usize>(header: [&str; N], rows: &[[String; N]]) -> String {
    let mut widths = header.map(|h| h.chars().count());
    for r in rows {
        for (w, c) in widths.iter_mut().zip(r) {
            *w = (*w).max(c.chars().count());
        }
    }
    let line = |cells: Vec<String>| {
        let padded: Vec<String> = cells
            .iter()
            .zip(&widths)
            .map(|(c, &w)| format!("{c}{}", " ".repeat(w - c.chars().count())))
            .collect();
        padded.join("  ").trim_end().to_string() + "\n"
    };
    let mut s = line(header.iter().map(|h| h.to_string()).collect());
    for r in rows {
        s += &line(r.to_vec());
    }
    s
}

fn markdown_table<const N: usize>(header: [&str; N], rows: &[[String; N]]) -> String {
    let mut s = format!("| {} |\n|{}\n", header.join(" | "), "---|".repeat(N));
    for r in rows {
        s += &format!("| {} |\n", r.join(" | "));
    }
    s
}

/// The means with intervals, then the paired differences, as aligned text for a terminal.
pub fn experiment_table(rows: &[Row], paired: &[Paired]) -> String {
    let mut s = aligned(HEADER, &rows.iter().map(cells).collect::<Vec<_>>());
    if !paired.is_empty() {
        s += "\nPaired differences on the same seeds (mean [95 % interval]):\n";
        s += &aligned(PAIRED_HEADER, &paired.iter().map(paired_cells).collect::<Vec<_>>());
    }
    s
}

/// The same as Markdown (experiment.md).
pub fn experiment_markdown(rows: &[Row], paired: &[Paired]) -> String {
    let mut s = String::from("Means over seeds with 95 % intervals (Student's t).\n\n");
    s += &markdown_table(HEADER, &rows.iter().map(cells).collect::<Vec<_>>());
    if !paired.is_empty() {
        s += "\nPaired differences on the same seeds:\n\n";
        s += &markdown_table(PAIRED_HEADER, &paired.iter().map(paired_cells).collect::<Vec<_>>());
    }
    s
}

fn point(x: usize, s: Option<Summary>) -> IntervalPoint {
    let s = s.unwrap_or(Summary {
        mean: f64::NAN,
        low: f64::NAN,
        high: f64::NAN,
        n: 0,
    });
    IntervalPoint {
        x: x as f64,
        mean: s.mean,
        low: s.low,
        high: s.high,
    }
}

fn chart(rows: &[Row], sweep: &Sweep, title: &str, y_label: &str, value: fn(&Row) -> Option<Summary>) -> String {
    IntervalChart {
        title: title.into(),
        x_label: "actors".into(),
        y_label: y_label.into(),
        series: sweep
            .strategies
            .iter()
            .map(|&k| IntervalSeries {
                name: k.label().into(),
                points: rows
                    .iter()
                    .filter(|r| r.strategy == k)
                    .map(|r| point(r.actors, value(r)))
                    .collect(),
            })
            .collect(),
        reference_y: None,
    }
    .render()
}

/// The plots, (file name, SVG): Figure 5 (a) delay.svg and (b) size.svg, observed.svg, and, when the
/// sweep has the pair, paired.svg (the differences with their intervals against 0).
pub fn experiment_plots(rows: &[Row], paired: &[Paired], sweep: &Sweep) -> Vec<(&'static str, String)> {
    let mut out = vec![
        (
            "delay.svg",
            chart(
                rows,
                sweep,
                "(a) Mean delay of first acquisition (95 % intervals)",
                "frames",
                |r| r.mean_acquisition_delay_frames,
            ),
        ),
        (
            "size.svg",
            chart(
                rows,
                sweep,
                "(b) Relative size increase per frame (95 % intervals)",
                "area ratio",
                |r| r.size_increase_per_frame,
            ),
        ),
        (
            "observed.svg",
            chart(rows, sweep, "Share of target-frames observed", "share", |r| {
                r.observed_share
            }),
        ),
    ];
    if let Some(first) = paired.first() {
        let name = format!("{} − {}", first.a.label(), first.b.label());
        let series = |label: &str, value: fn(&Paired) -> Option<Summary>| IntervalSeries {
            name: format!("{label}: {name}"),
            points: paired.iter().map(|p| point(p.actors, value(p))).collect(),
        };
        out.push((
            "paired.svg",
            IntervalChart {
                title: "Paired differences on the same seeds (95 % intervals)".into(),
                x_label: "actors".into(),
                y_label: "difference".into(),
                series: vec![
                    series("delay, frames", |p| p.mean_acquisition_delay_frames),
                    series("size per frame", |p| p.size_increase_per_frame),
                ],
                reference_y: Some(0.0),
            }
            .render(),
        ));
    }
    out
}

/// The paper's Figure 3 (e) and (f) for any replay, (file name, SVG): per camera over frames, the
/// likelihood of an observation (the largest visibility w of the tracks its objective counts under the
/// chosen setting, 0 with none) in likelihood.svg, and its zoom in zoom.svg.
pub fn camera_timelines(cameras: &[crate::replay::ReplayCamera]) -> Vec<(&'static str, String)> {
    let mut ids: Vec<&str> = cameras.iter().map(|c| c.camera_id.as_str()).collect();
    ids.sort_unstable();
    ids.dedup();
    let series = |value: fn(&crate::replay::ReplayCamera) -> f64| -> Vec<crate::report::Series> {
        ids.iter()
            .map(|&id| {
                let mut points: Vec<(f64, f64)> = cameras
                    .iter()
                    .filter(|c| c.camera_id == id)
                    .map(|c| (c.frame as f64, value(c)))
                    .collect();
                points.sort_by(|a, b| a.0.total_cmp(&b.0));
                crate::report::Series {
                    name: id.to_string(),
                    points,
                }
            })
            .collect()
    };
    let chart = |title: &str, y_label: &str, series, y_range| crate::report::LineChart {
        title: title.into(),
        x_label: "frame".into(),
        y_label: y_label.into(),
        series,
        y_range,
    };
    vec![
        (
            "likelihood.svg",
            chart(
                "Likelihood of an observation under the chosen setting, per camera",
                "w",
                series(|c| c.visibility.iter().map(|v| v.w).fold(0.0, f64::max)),
                Some((0.0, 1.0)),
            )
            .render(),
        ),
        (
            "zoom.svg",
            chart("Zoom per camera", "zoom", series(|c| c.setting.zoom), None).render(),
        ),
    ]
}
