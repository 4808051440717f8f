//! Reading the commands' input files: configs and text inputs, with their digests for the provenance.

use anyhow::Context;
use argus::log::{LogReader, Provenance, Record};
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
