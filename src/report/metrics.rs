//! The text, JSON and charts of CLEAR-MOT, identity and HOTA metrics per sequence or camera: py-motmetrics'
//! summary table, TrackEval's HOTA table, Markdown, the JSON `--json` prints, bars per row. `argus eval mot`
//! reports with them, and [`crate::report::scene`] builds on them.

use crate::eval::{self, Counts, HotaCounts};
use crate::report::{BarChart, BarSeries};
use std::collections::BTreeMap;

/// The row that combines all the others.
pub const OVERALL: &str = "OVERALL";

/// Non-finite ratios (0/0) become null: JSON has no NaN.
pub fn json_number(x: f64) -> serde_json::Value {
    serde_json::Number::from_f64(x).map_or(serde_json::Value::Null, serde_json::Value::Number)
}

/// py-motmetrics' metrics of `counts` under its names; undefined ratios are null.
pub fn metrics_json(counts: &Counts) -> serde_json::Value {
    let m = counts.metrics();
    serde_json::json!({
        "idf1": json_number(m.idf1),
        "idp": json_number(m.idp),
        "idr": json_number(m.idr),
        "recall": json_number(m.recall),
        "precision": json_number(m.precision),
        "num_unique_objects": m.num_unique_objects,
        "mostly_tracked": m.mostly_tracked,
        "partially_tracked": m.partially_tracked,
        "mostly_lost": m.mostly_lost,
        "num_false_positives": m.num_false_positives,
        "num_misses": m.num_misses,
        "num_switches": m.num_switches,
        "num_fragmentations": m.num_fragmentations,
        "mota": json_number(m.mota),
        "motp": json_number(m.motp),
    })
}

/// The OVERALL row of HOTA: TrackEval's combination of the rows given.
pub fn overall_hota(rows: &[(String, HotaCounts)]) -> HotaCounts {
    HotaCounts::overall(&rows.iter().map(|(_, h)| *h).collect::<Vec<_>>())
}

/// py-motmetrics' metrics with TrackEval's HOTA figures beside them (under TrackEval's names).
pub fn metrics_with_hota_json(counts: &Counts, hota: &HotaCounts) -> serde_json::Value {
    let mut v = metrics_json(counts);
    if let (Some(map), serde_json::Value::Object(h)) = (
        v.as_object_mut(),
        serde_json::to_value(hota.metrics()).expect("plain JSON"),
    ) {
        map.extend(h);
    }
    v
}

/// Every row's metrics by its name: `--json` prints it on one line, the report's `metrics.json` indented.
pub fn metrics_map<'a>(
    rows: &'a [(String, Counts)],
    hota: &[(String, HotaCounts)],
) -> BTreeMap<&'a str, serde_json::Value> {
    rows.iter()
        .zip(hota)
        .map(|((n, c), (_, h))| (n.as_str(), metrics_with_hota_json(c, h)))
        .collect()
}

/// TrackEval's HOTA table of the rows.
pub fn hota_table(rows: &[(String, HotaCounts)]) -> String {
    let rows: Vec<(String, eval::Hota)> = rows.iter().map(|(n, h)| (n.clone(), h.metrics())).collect();
    eval::hota::table(&rows)
}

/// The columns of the readable table: header, and how a row shows the value.
pub type Column = (&'static str, fn(&Counts) -> String);

/// A ratio as a percentage with one decimal; `-` where it is undefined.
pub fn percent(x: f64) -> String {
    if x.is_finite() {
        format!("{:.1}%", 100.0 * x)
    } else {
        "-".into()
    }
}

pub const COLUMNS: [Column; 16] = [
    ("IDF1", |c| percent(c.metrics().idf1)),
    ("IDP", |c| percent(c.metrics().idp)),
    ("IDR", |c| percent(c.metrics().idr)),
    ("Rcll", |c| percent(c.metrics().recall)),
    ("Prcn", |c| percent(c.metrics().precision)),
    ("GT", |c| c.num_unique_objects.to_string()),
    ("MT", |c| c.mostly_tracked.to_string()),
    ("PT", |c| c.partially_tracked.to_string()),
    ("ML", |c| c.mostly_lost.to_string()),
    ("FP", |c| c.num_false_positives.to_string()),
    ("FN", |c| c.num_misses.to_string()),
    ("IDs", |c| c.num_switches.to_string()),
    ("FM", |c| c.num_fragmentations.to_string()),
    ("MOTA", |c| percent(c.metrics().mota)),
    ("MOTP", |c| {
        let m = c.metrics().motp;
        if m.is_finite() {
            format!("{m:.3}")
        } else {
            "-".into()
        }
    }),
    ("MOTP%", |c| {
        let m = eval::motp_overlap_percent(&c.metrics());
        if m.is_finite() {
            format!("{m:.1}")
        } else {
            "-".into()
        }
    }),
];

/// py-motmetrics' MOTChallenge summary layout: one row per sequence, right-aligned columns.
pub fn table(rows: &[(String, Counts)]) -> String {
    table_of(rows, &COLUMNS)
}

/// The same without MOTChallenge's MOTP% (for ground-plane matching, whose MOTP is in metres).
pub fn ground_table(rows: &[(String, Counts)]) -> String {
    table_of(rows, &COLUMNS[..COLUMNS.len() - 1])
}

/// `rows` with `columns`, right-aligned under their headers.
pub fn table_of(rows: &[(String, Counts)], columns: &[Column]) -> String {
    let cells: Vec<Vec<String>> = rows
        .iter()
        .map(|(_, c)| columns.iter().map(|(_, f)| f(c)).collect())
        .collect();
    let name_width = rows.iter().map(|(n, _)| n.len()).max().unwrap_or(0);
    let widths: Vec<usize> = columns
        .iter()
        .enumerate()
        .map(|(k, (h, _))| cells.iter().map(|r| r[k].len()).chain([h.len()]).max().unwrap_or(0))
        .collect();
    let mut out = format!("{:name_width$}", "");
    for ((h, _), w) in columns.iter().zip(&widths) {
        out += &format!(" {h:>w$}");
    }
    out.push('\n');
    for ((name, _), row) in rows.iter().zip(&cells) {
        out += &format!("{name:name_width$}");
        for (cell, w) in row.iter().zip(&widths) {
            out += &format!(" {cell:>w$}");
        }
        out.push('\n');
    }
    out
}

/// The same table in Markdown, and the HOTA table in a code block.
pub fn markdown(rows: &[(String, Counts)], hota: &[(String, HotaCounts)]) -> String {
    let mut out = String::from("# Tracking metrics\n\n| sequence |");
    for (h, _) in &COLUMNS {
        out += &format!(" {h} |");
    }
    out += "\n|---|";
    out += &"---:|".repeat(COLUMNS.len());
    out.push('\n');
    for (name, c) in rows {
        out += &format!("| {name} |");
        for (_, f) in &COLUMNS {
            out += &format!(" {} |", f(c));
        }
        out.push('\n');
    }
    out += "\nMOTP is py-motmetrics' mean matched distance 1 − IoU (lower is better); MOTP% is MOTChallenge's \
            100·(1 − MOTP). OVERALL adds up the counts of all sequences.\n";
    out += &format!(
        "\n## HOTA (TrackEval's, percent)\n\n```\n{}```\n\nOVERALL is TrackEval's combination: counts added \
         up, AssA, AssRe, AssPr and LocA weighted by each sequence's true positives.\n",
        hota_table(hota)
    );
    out
}

/// Bars of the ratio metrics per row (sequence or camera): MOTA, IDF1, recall and precision side by side.
pub fn metric_bars(rows: &[(String, Counts)], title: &str) -> String {
    let metrics: Vec<eval::Metrics> = rows.iter().map(|(_, c)| c.metrics()).collect();
    let series = |name: &str, f: fn(&eval::Metrics) -> f64| BarSeries {
        name: name.into(),
        values: metrics.iter().map(f).collect(),
    };
    BarChart {
        title: title.into(),
        y_label: "ratio".into(),
        groups: rows.iter().map(|(n, _)| n.clone()).collect(),
        series: vec![
            series("MOTA", |m| m.mota),
            series("IDF1", |m| m.idf1),
            series("Recall", |m| m.recall),
            series("Precision", |m| m.precision),
        ],
        // MOTA may be negative; ratios otherwise lie in [0, 1].
        y_range: Some((
            metrics
                .iter()
                .map(|m| m.mota)
                .filter(|v| v.is_finite())
                .fold(0.0, f64::min),
            1.0,
        )),
    }
    .render()
}
