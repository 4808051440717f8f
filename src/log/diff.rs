//! Semantic comparison of two MCAP files: channels, counts, then messages decoded as JSON, with numeric
//! tolerances. Used by `argus diff` and by the golden-file tests.

use crate::log::error::LogError;
use crate::log::provenance::METADATA_NAME;
use crate::log::reader::{LogReader, RawMessage};
use serde_json::Value;
use std::collections::BTreeMap;

/// How to compare.
#[derive(Clone, Debug)]
pub struct DiffOptions {
    /// Only these topics; all by default.
    pub topics: Vec<String>,
    /// Numbers are equal when |a − b| ≤ abs_tol + rel_tol · max(|a|, |b|).
    pub abs_tol: f64,
    pub rel_tol: f64,
    /// Differing messages reported per topic at the most.
    pub max_per_topic: usize,
    /// Also compare metadata records (the provenance's `argus_version` is always ignored).
    pub metadata: bool,
}

impl Default for DiffOptions {
    fn default() -> Self {
        DiffOptions {
            topics: Vec::new(),
            abs_tol: 0.0,
            rel_tol: 0.0,
            max_per_topic: 5,
            metadata: true,
        }
    }
}

/// The differences found, as readable lines, in a fixed order: metadata, then topics sorted by name.
/// Empty when the files are equal.
pub fn diff(a: &LogReader, b: &LogReader, options: &DiffOptions) -> Result<Vec<String>, LogError> {
    let mut report = Vec::new();
    if options.metadata {
        diff_metadata(a, b, &mut report)?;
    }
    for topic in topics(a, b, options) {
        report.extend(diff_one_topic(a, b, &topic, options)?);
    }
    Ok(report)
}

/// The topics [`diff`] compares, sorted: those of either file, or of `options.topics`.
pub fn topics(a: &LogReader, b: &LogReader, options: &DiffOptions) -> Vec<String> {
    let mut topics: Vec<String> = a
        .channels()
        .iter()
        .chain(&b.channels())
        .map(|c| c.topic.clone())
        .collect();
    topics.sort();
    topics.dedup();
    if !options.topics.is_empty() {
        topics.retain(|t| options.topics.contains(t));
    }
    topics
}

/// The differences of one topic, as [`diff`] reports them: a caller that walks [`topics`] with this (after
/// [`diff_metadata`]) gets [`diff`]'s lines and can count its way through the files.
pub fn diff_one_topic(
    a: &LogReader,
    b: &LogReader,
    topic: &str,
    options: &DiffOptions,
) -> Result<Vec<String>, LogError> {
    // The topic's last channel by id, as a map from topic to schema keeps it.
    let schema_of = |r: &LogReader| {
        r.channels()
            .iter()
            .rev()
            .find(|c| c.topic == topic)
            .map(|c| c.schema_name.clone())
    };
    let mut report = Vec::new();
    match (schema_of(a), schema_of(b)) {
        (Some(_), None) => report.push(format!("{topic}: only in A")),
        (None, Some(_)) => report.push(format!("{topic}: only in B")),
        (Some(sa), Some(sb)) if sa != sb => report.push(format!("{topic}: schema {sa:?} in A, {sb:?} in B")),
        (None, None) => {}
        _ => diff_topic(a, b, topic, options, &mut report)?,
    }
    Ok(report)
}

/// The differences of the metadata records, field by field (the provenance's argus version left out).
pub fn diff_metadata(a: &LogReader, b: &LogReader, report: &mut Vec<String>) -> Result<(), LogError> {
    let strip = |mut m: BTreeMap<String, BTreeMap<String, String>>| {
        if let Some(p) = m.get_mut(METADATA_NAME) {
            p.remove("argus_version");
        }
        m
    };
    let (ma, mb) = (strip(a.metadata()?), strip(b.metadata()?));
    let mut names: Vec<&String> = ma.keys().chain(mb.keys()).collect();
    names.sort();
    names.dedup();
    for name in names {
        let empty = BTreeMap::new();
        let (ra, rb) = (ma.get(name).unwrap_or(&empty), mb.get(name).unwrap_or(&empty));
        let mut keys: Vec<&String> = ra.keys().chain(rb.keys()).collect();
        keys.sort();
        keys.dedup();
        for key in keys {
            match (ra.get(key), rb.get(key)) {
                (Some(va), Some(vb)) if va == vb => {}
                (Some(va), Some(vb)) if json_fields(va, vb).is_some() => {
                    // A JSON value (the provenance's parameters and inputs): the fields that differ.
                    let found = json_fields(va, vb).expect("just checked");
                    const SHOWN: usize = 5;
                    for (path, da, db) in found.iter().take(SHOWN) {
                        report.push(format!(
                            "metadata {name} {key} {}: A {} B {}",
                            display_path(path),
                            cut(da),
                            cut(db)
                        ));
                    }
                    if found.len() > SHOWN {
                        report.push(format!(
                            "metadata {name} {key}: (and {} more fields)",
                            found.len() - SHOWN
                        ));
                    }
                }
                (va, vb) => report.push(format!(
                    "metadata {name} {key}: A {} B {}",
                    va.map_or("(absent)".into(), |v| format!("{v:?}")),
                    vb.map_or("(absent)".into(), |v| format!("{v:?}"))
                )),
            }
        }
    }
    Ok(())
}

/// The differing fields of two metadata values that are both JSON objects or arrays.
fn json_fields(a: &str, b: &str) -> Option<Vec<(String, String, String)>> {
    let (va, vb): (Value, Value) = (serde_json::from_str(a).ok()?, serde_json::from_str(b).ok()?);
    if !(va.is_object() || va.is_array()) || !(vb.is_object() || vb.is_array()) {
        return None;
    }
    let mut found = Vec::new();
    compare(&va, &vb, &mut String::new(), &DiffOptions::default(), &mut found);
    Some(found)
}

/// A value shown in a report line, cut at 80 characters.
fn cut(text: &str) -> String {
    match text.char_indices().nth(80) {
        Some((at, _)) => format!("{}…", &text[..at]),
        None => text.to_string(),
    }
}

fn diff_topic(
    a: &LogReader,
    b: &LogReader,
    topic: &str,
    options: &DiffOptions,
    report: &mut Vec<String>,
) -> Result<(), LogError> {
    let read = |r: &LogReader| -> Result<Vec<RawMessage>, LogError> { r.raw_messages(Some(&[topic]))?.collect() };
    let (ma, mb) = (read(a)?, read(b)?);
    if ma.len() != mb.len() {
        report.push(format!("{topic}: {} messages in A, {} in B", ma.len(), mb.len()));
    }
    let mut reported = 0;
    for (i, (x, y)) in ma.iter().zip(&mb).enumerate() {
        if reported == options.max_per_topic {
            report.push(format!("{topic}: (further differences not shown)"));
            break;
        }
        let at = format!("{topic} message {i}");
        if x.log_time_ns != y.log_time_ns {
            report.push(format!("{at}: log_time_ns A {} B {}", x.log_time_ns, y.log_time_ns));
            reported += 1;
            continue;
        }
        let (va, vb) = match (decode(x), decode(y)) {
            (Some(va), Some(vb)) => (va, vb),
            _ => {
                if x.data != y.data {
                    report.push(format!("{at} (log_time_ns {}): bytes differ (not JSON)", x.log_time_ns));
                    reported += 1;
                }
                continue;
            }
        };
        let mut found = Vec::new();
        compare(&va, &vb, &mut String::new(), options, &mut found);
        if let Some((path, da, db)) = found.first() {
            let more = if found.len() > 1 {
                format!(" (and {} more fields)", found.len() - 1)
            } else {
                String::new()
            };
            report.push(format!(
                "{at} (log_time_ns {}): {}: A {da} B {db}{more}",
                x.log_time_ns,
                display_path(path)
            ));
            reported += 1;
        }
    }
    Ok(())
}

fn decode(m: &RawMessage) -> Option<Value> {
    (m.channel.message_encoding == "json")
        .then(|| serde_json::from_slice(&m.data).ok())
        .flatten()
}

fn display_path(path: &str) -> &str {
    if path.is_empty() {
        "/"
    } else {
        path
    }
}

/// Collects (JSON path, value in A, value in B) of every leaf that differs.
fn compare(a: &Value, b: &Value, path: &mut String, options: &DiffOptions, out: &mut Vec<(String, String, String)>) {
    let len = path.len();
    match (a, b) {
        (Value::Object(oa), Value::Object(ob)) => {
            let mut keys: Vec<&String> = oa.keys().chain(ob.keys()).collect();
            keys.sort();
            keys.dedup();
            for key in keys {
                path.push('/');
                path.push_str(key);
                match (oa.get(key), ob.get(key)) {
                    (Some(x), Some(y)) => compare(x, y, path, options, out),
                    (x, y) => out.push((path.clone(), show(x), show(y))),
                }
                path.truncate(len);
            }
        }
        (Value::Array(xa), Value::Array(xb)) if xa.len() == xb.len() => {
            for (i, (x, y)) in xa.iter().zip(xb).enumerate() {
                path.push('/');
                path.push_str(&i.to_string());
                compare(x, y, path, options, out);
                path.truncate(len);
            }
        }
        (Value::Array(xa), Value::Array(xb)) => out.push((
            path.clone(),
            format!("array of {}", xa.len()),
            format!("array of {}", xb.len()),
        )),
        (Value::Number(x), Value::Number(y)) => {
            if !numbers_equal(x, y, options) {
                out.push((path.clone(), x.to_string(), y.to_string()));
            }
        }
        _ if a == b => {}
        _ => out.push((path.clone(), a.to_string(), b.to_string())),
    }
}

fn show(v: Option<&Value>) -> String {
    v.map_or("(absent)".into(), Value::to_string)
}

fn numbers_equal(x: &serde_json::Number, y: &serde_json::Number, options: &DiffOptions) -> bool {
    if x == y {
        return true;
    }
    match (x.as_f64(), y.as_f64()) {
        (Some(a), Some(b)) => (a - b).abs() <= options.abs_tol + options.rel_tol * a.abs().max(b.abs()),
        _ => false,
    }
}
