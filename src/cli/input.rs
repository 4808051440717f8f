//! Reading the commands' input files: configs and text inputs, with their digests for the provenance.

use crate::cli::Ui;
use anyhow::Context;
use argus::log::{LogReader, Provenance, Record};
use indicatif::ProgressBar;
use std::path::Path;

/// Reads the optional config file, as (name for errors, text) for [`argus::config::resolve`].
pub fn read_config(path: Option<&Path>) -> anyhow::Result<Option<(String, String)>> {
    path.map(|p| {
        let text = std::fs::read_to_string(p).with_context(|| format!("reading config {}", p.display()))?;
        Ok((p.display().to_string(), text))
    })
    .transpose()
}

/// An input file, read whole. `name` is the file name without its folder, so that errors and diagnostics
/// (which go into the provenance) do not depend on where the command ran.
pub struct Input {
    pub name: String,
    pub text: String,
}

/// Reads an input file as UTF-8 text and records its name and digest in the provenance.
pub fn read_input(path: &Path, provenance: &mut Provenance) -> anyhow::Result<Input> {
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    provenance.add_input(path, &bytes);
    to_input(path, bytes)
}

/// Reads an input file as UTF-8 text without digesting it (for commands that write no output).
pub fn read_input_undigested(path: &Path) -> anyhow::Result<Input> {
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    to_input(path, bytes)
}

fn to_input(path: &Path, bytes: Vec<u8>) -> anyhow::Result<Input> {
    let text = String::from_utf8(bytes).map_err(|e| {
        let offset = e.utf8_error().valid_up_to();
        anyhow::anyhow!("{}: not UTF-8 text (invalid byte at offset {offset})", path.display())
    })?;
    Ok(Input {
        name: file_name(path),
        text,
    })
}

/// The name an input goes by in provenance and messages: its file name, or the whole path when it has none.
pub fn file_name(path: &Path) -> String {
    path.file_name()
        .map_or_else(|| path.display().to_string(), |n| n.to_string_lossy().into_owned())
}

/// Every record of `topic`, decoded chunk-parallel, in log-time order (empty when the topic is absent).
pub fn records<T: Record + Send>(reader: &LogReader, topic: &str) -> anyhow::Result<Vec<T>> {
    Ok(reader.read_all::<T>(topic)?.into_iter().map(|s| s.record).collect())
}

/// The records of one topic, with the messages decoded shown as progress (`command: topic`, in messages);
/// an error names the file and the topic.
pub fn records_shown<T: Record + Send>(
    reader: &mut LogReader,
    topic: &str,
    command: &str,
    ui: &Ui,
) -> anyhow::Result<Vec<T>> {
    let path = reader.path().to_path_buf();
    let read = |reader: &LogReader| -> anyhow::Result<Vec<T>> {
        let records = reader
            .read_all::<T>(topic)
            .with_context(|| format!("{}: topic {topic}", path.display()))?;
        Ok(records.into_iter().map(|s| s.record).collect())
    };
    if reader.topic_message_count(topic) == Some(0) {
        return read(reader);
    }
    let bar = reading_shown(&mut [(reader, &[topic])], &format!("{command}: {topic}"), ui);
    let out = read(reader);
    reading_done(&mut [reader], bar, ui);
    out
}

/// One bar (`what`, in messages) for the records a stage decodes from several readers: out of the counts
/// that each reader's summary gives for its topics, and counted as the readers decode. End it with
/// [`reading_done`].
pub fn reading_shown(readers: &mut [(&mut LogReader, &[&str])], what: &str, ui: &Ui) -> ProgressBar {
    let counts: Option<u64> = readers
        .iter()
        .flat_map(|(reader, topics)| topics.iter().map(|t| reader.topic_message_count(t)))
        .sum();
    let bar = ui.progress(counts, what, "messages");
    for (reader, _) in readers.iter_mut() {
        let counter = bar.clone();
        reader.set_progress(Some(std::sync::Arc::new(move |n| counter.inc(n))));
    }
    bar
}

/// Ends a [`reading_shown`] bar: the readers stop reporting to it, and its last line is drawn now.
pub fn reading_done(readers: &mut [&mut LogReader], bar: ProgressBar, ui: &Ui) {
    for reader in readers.iter_mut() {
        reader.set_progress(None);
    }
    ui.done(bar);
}

/// What an MCAP input is: the output of which stage.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    Scene,
    Tracklets,
    Scores,
    Trajectories,
    Replay,
}

impl Kind {
    const ALL: [Kind; 5] = [
        Kind::Scene,
        Kind::Tracklets,
        Kind::Scores,
        Kind::Trajectories,
        Kind::Replay,
    ];

    fn name(self) -> &'static str {
        match self {
            Kind::Scene => "scene",
            Kind::Tracklets => "tracklets",
            Kind::Scores => "scores",
            Kind::Trajectories => "trajectories",
            Kind::Replay => "replay",
        }
    }

    fn made_by(self) -> &'static str {
        match self {
            Kind::Scene => "argus ingest's or argus synth's output",
            Kind::Tracklets => "argus tracklets' output",
            Kind::Scores => "argus score's output",
            Kind::Trajectories => "argus associate's output",
            Kind::Replay => "argus replay's output",
        }
    }

    /// The kind of a file written by the stage `stage` (as its provenance names it).
    fn of_stage(stage: &str) -> Option<Kind> {
        match stage {
            "tracklets" => Some(Kind::Tracklets),
            "score" => Some(Kind::Scores),
            "associate" | "associate window" | "stitch" => Some(Kind::Trajectories),
            "replay" => Some(Kind::Replay),
            "synth smoke" | "synth detections" | "synth rooftop" => Some(Kind::Scene),
            s if s.starts_with("ingest ") => Some(Kind::Scene),
            _ => None,
        }
    }

    /// The channel that marks a file of this kind that has no provenance (an older argus, another tool).
    fn topic(self) -> &'static str {
        match self {
            Kind::Scene => "/scene/cameras",
            Kind::Tracklets => "/tracklets",
            Kind::Scores => "/score/tracklets",
            Kind::Trajectories => "/trajectories",
            Kind::Replay => "/replay/frames",
        }
    }
}

/// Refuses `reader`'s file unless it is a `kind` file, for `command`: by the argus stage in its provenance
/// or, in a file without one (an older argus, another tool, a stage name argus does not know), by its
/// channels. Returns the provenance of a file written by the argus stage, for [`expect_made_from`].
pub fn expect_kind(reader: &LogReader, command: &str, kind: Kind) -> anyhow::Result<Option<Provenance>> {
    let path = reader.path().display();
    let wanted = format!("{command} reads {} ({})", kind.name(), kind.made_by());
    let provenance = reader.provenance()?;
    if let Some(p) = &provenance {
        match Kind::of_stage(&p.stage) {
            Some(found) if found == kind => return Ok(provenance),
            Some(found) => anyhow::bail!(
                "{path} is a {} file (written by argus {}); {wanted}",
                found.name(),
                p.stage
            ),
            None => {}
        }
    }
    let topics: Vec<String> = reader.channels().iter().map(|c| c.topic.clone()).collect();
    let has = |k: Kind| topics.iter().any(|t| t == k.topic());
    if !has(kind) {
        match Kind::ALL.into_iter().find(|&k| has(k)) {
            Some(found) => anyhow::bail!(
                "{path} is a {} file (it has {} and no argus stage in its provenance); {wanted}",
                found.name(),
                found.topic()
            ),
            None => anyhow::bail!(
                "{path} has no {} channel and no argus stage in its provenance; {wanted}",
                kind.topic()
            ),
        }
    }
    Ok(None)
}

/// Refuses to use `derived` (with its provenance) together with `source` (with its SHA-256) unless `derived`
/// was made from `source`: `source`'s digest is among the inputs in `derived`'s provenance. `force` lets a
/// mismatch through with a warning; a `derived` without an argus stage's provenance cannot be checked, and
/// a warning says so.
pub fn expect_made_from(
    derived: &Path,
    provenance: Option<&Provenance>,
    source: &Path,
    source_sha256: &str,
    force: bool,
    ui: &crate::cli::Ui,
) -> anyhow::Result<()> {
    let Some(p) = provenance else {
        ui.note(&format!(
            "warning: cannot check that {} was made from {}: no argus stage's provenance says what it was made from",
            derived.display(),
            source.display()
        ));
        return Ok(());
    };
    if p.inputs.iter().chain(&p.sources).any(|i| i.sha256 == source_sha256) {
        return Ok(());
    }
    let inputs: Vec<String> = p.inputs.iter().map(|i| i.name.clone()).collect();
    let problem = format!(
        "{} was not made from {}: its provenance lists the inputs [{}], none with {}'s content (SHA-256 {})",
        derived.display(),
        source.display(),
        inputs.join(", "),
        file_name(source),
        &source_sha256[..source_sha256.len().min(12)],
    );
    if force {
        ui.note(&format!("warning: {problem}; used together anyway (--force-mismatch)"));
        Ok(())
    } else {
        anyhow::bail!("{problem}; pass --force-mismatch to use them together anyway")
    }
}
