//! A report folder's `index.html`: one self-contained page with every table and every chart inline, readable
//! from the file system without a server or a script.
//!
//! The page is made from the folder's other files, in their order: the Markdown ones become HTML (headings,
//! paragraphs, pipe tables, code blocks; a picture `![…](chart.svg)` puts that chart there), the SVG charts
//! not placed by the Markdown follow under "Charts", each in a figure captioned with its file name, and the
//! other files (metrics.json) are linked. Table cells that say `n/a`, `-` or are empty are set apart in grey
//! italics, so that a missing value never reads as a zero. The output depends on the files only.
//!
//! Charts are inline up to [`INLINE_CHART_BYTES`] of SVG, in page order; the ones past it (the later pages of
//! a timeline of thousands of targets) are linked to their files beside the page instead, and the page says
//! how many and how large. Every table stays inline.

use crate::report::escape;
use std::collections::BTreeSet;

/// The report's files with `index.html` added last: `(relative path, contents)`.
pub fn with_index<N: AsRef<str>>(title: &str, files: Vec<(N, String)>) -> Vec<(String, String)> {
    let mut files: Vec<(String, String)> = files.into_iter().map(|(n, t)| (n.as_ref().to_string(), t)).collect();
    let page = index_page(title, &files);
    files.push(("index.html".into(), page));
    files
}

/// How much SVG a page holds inline: a 100-camera × 1 h town's report has 18 MB of target timelines, more
/// than a browser opens with ease.
pub const INLINE_CHART_BYTES: usize = 8 << 20;

/// The page: `files` are `(relative path, contents)`.
pub fn index_page(title: &str, files: &[(String, String)]) -> String {
    index_page_within(title, files, INLINE_CHART_BYTES)
}

fn index_page_within(title: &str, files: &[(String, String)], budget: usize) -> String {
    let svg = |name: &str| {
        files
            .iter()
            .find(|(n, _)| n == name && n.ends_with(".svg"))
            .map(|(_, t)| t.as_str())
    };
    let mut inline = 0usize;
    let mut fits = |chart: &str| {
        let fits = inline + chart.len() <= budget;
        inline += if fits { chart.len() } else { 0 };
        fits
    };
    let mut placed = BTreeSet::new();
    let mut linked: Vec<(&str, usize)> = Vec::new();
    let mut body = String::new();
    for (_, text) in files.iter().filter(|(n, _)| n.ends_with(".md")) {
        body += &markdown(text, &mut |target| {
            let chart = svg(target)?;
            placed.insert(target.to_string());
            // Past the budget the picture stays a link to its file.
            fits(chart).then(|| figure(target, chart))
        });
    }
    let rest: Vec<&(String, String)> = files
        .iter()
        .filter(|(n, _)| n.ends_with(".svg") && !placed.contains(n))
        .collect();
    if !rest.is_empty() {
        body += "<h2>Charts</h2>\n";
        for (name, text) in rest {
            if fits(text) {
                body += &figure(name, text);
            } else {
                linked.push((name, text.len()));
            }
        }
    }
    if !linked.is_empty() {
        let bytes: usize = linked.iter().map(|(_, b)| b).sum();
        body += &format!(
            "<h2>Charts beside the page</h2>\n<p>The page holds {:.1} MB of charts inline; these {} ({:.1} MB) \
             are files beside it.</p>\n<ul>\n",
            inline as f64 / 1e6,
            linked.len(),
            bytes as f64 / 1e6
        );
        for (name, _) in linked {
            body += &format!("<li><a href=\"{0}\">{0}</a></li>\n", escape(name));
        }
        body += "</ul>\n";
    }
    let others: Vec<&str> = files
        .iter()
        .map(|(n, _)| n.as_str())
        .filter(|n| !n.ends_with(".md") && !n.ends_with(".svg"))
        .collect();
    if !others.is_empty() {
        body += "<h2>Files</h2>\n<ul>\n";
        for name in others {
            body += &format!("<li><a href=\"{0}\">{0}</a></li>\n", escape(name));
        }
        body += "</ul>\n";
    }
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{}</title>\n<style>\n{STYLE}</style>\n\
         </head>\n<body>\n{body}</body>\n</html>\n",
        escape(title)
    )
}

const STYLE: &str = "\
body { font-family: sans-serif; max-width: 1100px; margin: 1em auto; padding: 0 1em; color: #222; }
table { border-collapse: collapse; margin: 0.5em 0 1em; }
th, td { border: 1px solid #ccc; padding: 2px 8px; text-align: right; }
th:first-child, td:first-child { text-align: left; }
td.na { color: #999; font-style: italic; }
pre { background: #f6f6f6; padding: 0.5em; overflow-x: auto; }
figure { margin: 1em 0; }
figure svg { max-width: 100%; height: auto; }
figcaption { color: #666; font-size: 0.9em; }
";

fn figure(name: &str, svg: &str) -> String {
    format!(
        "<figure id=\"{0}\">\n{svg}<figcaption>{0}</figcaption>\n</figure>\n",
        escape(name)
    )
}

/// Markdown as HTML, for the subset the reports write. `picture` turns `![…](target)` into HTML, or leaves it a
/// link when it returns `None`.
fn markdown(text: &str, picture: &mut impl FnMut(&str) -> Option<String>) -> String {
    let mut out = String::new();
    let mut lines = text.lines().peekable();
    let mut paragraph: Vec<&str> = Vec::new();
    let flush = |paragraph: &mut Vec<&str>, out: &mut String| {
        if !paragraph.is_empty() {
            *out += &format!("<p>{}</p>\n", inline(&paragraph.join(" ")));
            paragraph.clear();
        }
    };
    while let Some(line) = lines.next() {
        let trimmed = line.trim();
        if trimmed.starts_with("```") {
            flush(&mut paragraph, &mut out);
            out += "<pre>";
            for code in lines.by_ref() {
                if code.trim_start().starts_with("```") {
                    break;
                }
                out += &escape(code);
                out.push('\n');
            }
            out += "</pre>\n";
        } else if trimmed.starts_with('|') {
            flush(&mut paragraph, &mut out);
            let mut rows = vec![trimmed];
            while let Some(next) = lines.peek().map(|l| l.trim()).filter(|l| l.starts_with('|')) {
                rows.push(next);
                lines.next();
            }
            out += &table(&rows);
        } else if let Some(level) = heading_level(trimmed) {
            flush(&mut paragraph, &mut out);
            let text = trimmed[level..].trim();
            out += &format!("<h{level}>{}</h{level}>\n", inline(text));
        } else if let Some(target) = lone_picture(trimmed) {
            flush(&mut paragraph, &mut out);
            out += &picture(target).unwrap_or_else(|| format!("<p>{}</p>\n", inline(trimmed)));
        } else if trimmed.is_empty() {
            flush(&mut paragraph, &mut out);
        } else {
            paragraph.push(trimmed);
        }
    }
    flush(&mut paragraph, &mut out);
    out
}

fn heading_level(line: &str) -> Option<usize> {
    let level = line.chars().take_while(|&c| c == '#').count();
    ((1..=4).contains(&level) && line[level..].starts_with(' ')).then_some(level)
}

/// The target of a line that is one picture, `![alt](target)`.
fn lone_picture(line: &str) -> Option<&str> {
    let rest = line.strip_prefix("![")?;
    let (_, rest) = rest.split_once("](")?;
    rest.strip_suffix(')').filter(|t| !t.contains(')'))
}

/// A pipe table; the second row, when it is the `|---|` separator, makes the first the header.
fn table(rows: &[&str]) -> String {
    let cells = |row: &str| -> Vec<String> {
        let inner = row.trim().trim_start_matches('|').trim_end_matches('|');
        inner.split('|').map(|c| c.trim().to_string()).collect()
    };
    let is_separator = |row: &str| {
        cells(row)
            .iter()
            .all(|c| !c.is_empty() && c.chars().all(|ch| "-: ".contains(ch)))
    };
    let mut out = String::from("<table>\n");
    let mut body = rows;
    if rows.len() > 1 && is_separator(rows[1]) {
        out += "<tr>";
        for c in cells(rows[0]) {
            out += &format!("<th>{}</th>", inline(&c));
        }
        out += "</tr>\n";
        body = &rows[2..];
    }
    for row in body {
        out += "<tr>";
        for c in cells(row) {
            let missing = c.is_empty() || c == "-" || c == "n/a" || c == "—";
            let class = if missing { " class=\"na\"" } else { "" };
            out += &format!(
                "<td{class}>{}</td>",
                if c.is_empty() { "n/a".to_string() } else { inline(&c) }
            );
        }
        out += "</tr>\n";
    }
    out + "</table>\n"
}

/// Inline Markdown: `code`, **bold** and [links](target), the rest escaped.
fn inline(text: &str) -> String {
    let mut out = String::new();
    let mut rest = text;
    while let Some(i) = rest.find(['`', '*', '[']) {
        out += &escape(&rest[..i]);
        let tail = &rest[i..];
        if let Some(code) = tail.strip_prefix('`').and_then(|t| t.split_once('`')) {
            out += &format!("<code>{}</code>", escape(code.0));
            rest = code.1;
        } else if let Some(bold) = tail.strip_prefix("**").and_then(|t| t.split_once("**")) {
            out += &format!("<strong>{}</strong>", escape(bold.0));
            rest = bold.1;
        } else if let Some((label, after)) = tail.strip_prefix('[').and_then(|t| t.split_once("](")) {
            match after.split_once(')') {
                Some((target, after)) => {
                    out += &format!("<a href=\"{}\">{}</a>", escape(target), escape(label));
                    rest = after;
                }
                None => {
                    out += &escape(&tail[..1]);
                    rest = &tail[1..];
                }
            }
        } else {
            out += &escape(&tail[..1]);
            rest = &tail[1..];
        }
    }
    out + &escape(rest)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn files() -> Vec<(String, String)> {
        vec![
            ("metrics.json".into(), "{}\n".into()),
            (
                "metrics.md".into(),
                "# Replay metrics\n\nShare of **target-frames** `observed`.\n\n| metric | value |\n|---|---|\n| recall | 0.5 |\n| delay | n/a |\n\n![pairs](pairs.svg)\n\n```\n a  b\n 1  <2\n```\n".into(),
            ),
            ("pairs.svg".into(), "<svg id=\"p\"></svg>\n".into()),
            ("cameras.svg".into(), "<svg id=\"c\"></svg>\n".into()),
        ]
    }

    #[test]
    fn every_table_and_chart_is_inline_once() {
        let page = index_page("Report & co", &files());
        assert!(page.starts_with("<!DOCTYPE html>") && page.contains("<title>Report &amp; co</title>"));
        assert!(page.contains("<h1>Replay metrics</h1>"), "{page}");
        assert!(page.contains("<tr><th>metric</th><th>value</th></tr>"), "{page}");
        assert!(page.contains("<td>recall</td><td>0.5</td>"), "{page}");
        assert!(page.contains("<td class=\"na\">n/a</td>"), "{page}");
        assert!(page.contains("<pre> a  b\n 1  &lt;2\n</pre>"), "{page}");
        assert!(
            page.contains("<strong>target-frames</strong> <code>observed</code>"),
            "{page}"
        );
        assert_eq!(page.matches("<svg id=\"p\">").count(), 1);
        assert_eq!(page.matches("<svg id=\"c\">").count(), 1);
        // The picture is placed where the Markdown puts it, before the charts nobody placed.
        let (p, c) = (
            page.find("<svg id=\"p\">").unwrap(),
            page.find("<svg id=\"c\">").unwrap(),
        );
        assert!(p < page.find("<pre>").unwrap() && c > page.find("<h2>Charts</h2>").unwrap());
        assert!(page.contains("<a href=\"metrics.json\">metrics.json</a>"));
    }

    #[test]
    fn charts_past_the_budget_are_linked_not_inline() {
        let mut files = files();
        for k in 1..=5 {
            files.push((
                format!("targets-{k:03}.svg"),
                format!("<svg id=\"t{k}\">{}</svg>\n", "x".repeat(100)),
            ));
        }
        let everything: usize = files
            .iter()
            .filter(|(n, _)| n.ends_with(".svg"))
            .map(|(_, t)| t.len())
            .sum();
        assert_eq!(index_page_within("t", &files, everything), index_page("t", &files));
        // Room for the two small charts and two timeline pages: the last three are links.
        let size = |name: &str| files.iter().find(|(n, _)| n == name).map_or(0, |(_, t)| t.len());
        let budget = size("pairs.svg") + size("cameras.svg") + 2 * size("targets-001.svg");
        let page = index_page_within("t", &files, budget);
        for k in 1..=5 {
            assert_eq!(
                page.matches(&format!("<svg id=\"t{k}\">")).count(),
                usize::from(k <= 2),
                "{k}"
            );
            assert_eq!(page.contains(&format!("<a href=\"targets-{k:03}.svg\">")), k > 2, "{k}");
        }
        assert!(page.contains("these 3 (0.0 MB) are files beside it"), "{page}");
        // A Markdown picture past the budget stays a link to its file.
        let page = index_page_within("t", &files, 0);
        assert!(!page.contains("<svg id=\"p\">") && page.contains("pairs.svg"), "{page}");
    }

    #[test]
    fn with_index_adds_the_page_last_and_is_deterministic() {
        let a = with_index("t", files());
        assert_eq!(a.last().unwrap().0, "index.html");
        assert_eq!(a, with_index("t", files()));
    }
}
