//! `argus diff`: are two MCAP files the same by meaning?

use crate::cli::out::outln;
use crate::cli::{Outcome, Ui};
use argus::log::diff::{diff_metadata, diff_one_topic, topics, DiffOptions};
use argus::log::LogReader;
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The reference file (A), e.g. a golden file.
    a: PathBuf,
    /// The file to compare with it (B).
    b: PathBuf,
    /// Only these topics (repeatable), each a topic or a glob (`/viz/*`; `*` any characters, `?` one); all
    /// topics by default. A pattern that matches no topic of either file is an error.
    #[arg(long = "topic", short = 't', value_name = "TOPIC")]
    topics: Vec<String>,
    /// Absolute tolerance for numbers, in the numbers' own units [default: 0, exact].
    #[arg(long, value_name = "X", default_value_t = 0.0)]
    abs_tol: f64,
    /// Relative tolerance for numbers, a fraction of the larger magnitude [default: 0, exact].
    #[arg(long, value_name = "Y", default_value_t = 0.0)]
    rel_tol: f64,
    /// Differing messages shown per topic at the most.
    #[arg(long, value_name = "N", default_value_t = 5)]
    max_per_topic: usize,
    /// Ignore metadata records (provenance included); by default they are compared, except the argus version.
    #[arg(long)]
    ignore_metadata: bool,
}

pub fn run(args: Args, ui: &Ui) -> anyhow::Result<Outcome> {
    for (name, tol) in [("--abs-tol", args.abs_tol), ("--rel-tol", args.rel_tol)] {
        anyhow::ensure!(
            tol.is_finite() && tol >= 0.0,
            "{name} must be a finite number ≥ 0, got {tol}"
        );
    }
    let (a, b) = (LogReader::open(&args.a)?, LogReader::open(&args.b)?);
    let stats_a = a.verify()?;
    b.verify()?;
    let (ca, cb) = (a.channels(), b.channels());
    let selected = argus::log::topics::select(&args.topics, ca.iter().chain(&cb).map(|c| c.topic.as_str()))
        .map_err(|e| anyhow::anyhow!("{} and {}: {e}", args.a.display(), args.b.display()))?;
    let options = DiffOptions {
        topics: selected,
        abs_tol: args.abs_tol,
        rel_tol: args.rel_tol,
        max_per_topic: args.max_per_topic,
        metadata: !args.ignore_metadata,
    };
    // Counted in messages of A on the compared topics, a topic at a time.
    let compared = topics(&a, &b, &options);
    let counts: std::collections::BTreeMap<String, u64> = stats_a.into_iter().fold(Default::default(), |mut m, c| {
        *m.entry(c.channel.topic.clone()).or_insert(0) += c.count;
        m
    });
    let total: u64 = compared.iter().filter_map(|t| counts.get(t)).sum();
    let bar = ui.progress(Some(total), "diff", "messages");
    let mut report = Vec::new();
    if options.metadata {
        diff_metadata(&a, &b, &mut report)?;
    }
    for topic in &compared {
        report.extend(diff_one_topic(&a, &b, topic, &options)?);
        bar.inc(counts.get(topic).copied().unwrap_or(0));
    }
    ui.done(bar);
    if report.is_empty() {
        ui.note(&format!("{} and {} are equal", args.a.display(), args.b.display()));
        return Ok(Outcome::Success);
    }
    outln!("--- A {}\n+++ B {}", args.a.display(), args.b.display())?;
    for line in &report {
        outln!("{line}")?;
    }
    Ok(Outcome::Failed)
}
