//! `argus validate`: every message against the JSON Schema embedded for its channel.

use crate::cli::out::outln;
use crate::cli::{Outcome, Ui};
use argus::log::validate::Validator;
use argus::log::LogReader;
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// MCAP files to check.
    #[arg(required = true)]
    files: Vec<PathBuf>,
    /// Invalid messages shown per file at the most.
    #[arg(long, value_name = "N", default_value_t = 10)]
    max_reports: usize,
}

pub fn run(args: Args, ui: &Ui) -> anyhow::Result<Outcome> {
    let mut outcome = Outcome::Success;
    for path in &args.files {
        let reader = LogReader::open(path)?;
        let messages: u64 = reader.verify()?.iter().map(|c| c.count).sum();
        let bar = ui.progress(Some(messages), "validate", "messages");
        let mut validator = Validator::new(&reader, args.max_reports)?;
        for (i, message) in reader.raw_messages(None)?.enumerate() {
            validator.check(&message?);
            if i % 4096 == 0 {
                bar.set_position(i as u64);
            }
        }
        ui.done(bar);
        let v = validator.finish();
        for (topic, why) in &v.unchecked {
            ui.note(&format!("{}: {topic}: not checked: {why}", path.display()));
        }
        if v.invalid_count == 0 {
            outln!("{}: ok, {} messages valid", path.display(), v.checked)?;
            continue;
        }
        outcome = Outcome::Failed;
        outln!(
            "{}: {} of {} messages invalid",
            path.display(),
            v.invalid_count,
            v.checked
        )?;
        for m in &v.invalid {
            for (json_path, what) in &m.errors {
                outln!(
                    "  {} message {} (log_time_ns {}): at {json_path}: {what}",
                    m.topic,
                    m.index,
                    m.log_time_ns
                )?;
            }
        }
    }
    Ok(outcome)
}
