//! `argus bench shards`: what shards cost under the stage contract beyond the stage's own work, on one core.
//! Given one set of shards (a split's, or one stage's outputs for the shards of a split), three steps, each
//! alone, after one untimed read: read them (decompress their chunks and walk their messages, decoding no
//! JSON); read them and write every message again through the writer that wrote them (a shard's zstd level
//! for a split's, a whole file's otherwise); read them and write every message once into one file at a whole
//! file's level (what `argus merge` writes, without its log-time order, its checks and its combined scene
//! updates). The second step less the first is the least that writing those shards beside the whole costs
//! (`ingest --shards`); the third is the least a merge of them costs. Both are floors the contract sets: any
//! sharded run of the same records pays them, however its stages are written. `--read-only` times the first
//! step alone: what each further job reading the same files pays.

use super::clock::timed;
use crate::cli::merge::{channels_in_order, kind_of};
use crate::cli::out::outln;
use crate::cli::Outcome;
use argus::log::provenance::SPLIT_STAGE;
use argus::log::writer::{SHARD_ZSTD_LEVEL, ZSTD_LEVEL};
use argus::log::{LogReader, LogWriter, Provenance, RecordKind};
use serde_json::json;
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub(super) struct ShardsBenchArgs {
    /// The shard files, in shard order (as `argus merge` takes them).
    #[arg(required = true, num_args = 1..)]
    shards: Vec<PathBuf>,
    /// Where the files written again go while they are timed (a temporary folder inside it, removed after).
    #[arg(long, value_name = "DIR", default_value = "target/bench-shards")]
    out_dir: PathBuf,
    /// Only the read step: what each further job that reads the same files pays (e.g. the applies of score,
    /// each reading the whole tracklets file).
    #[arg(long)]
    read_only: bool,
    /// Print one JSON object on one line.
    #[arg(long)]
    json: bool,
}

/// One step's figures.
struct Step {
    wall_s: f64,
    cpu_s: f64,
}

/// The messages and bytes of the shards, as the read step counts them.
#[derive(Default)]
struct Counted {
    messages: u64,
    bytes: u64,
}

/// Every message of `reader`, in log-time order, handed to `f` with its topic and kind.
fn each_message(
    reader: &LogReader,
    kinds: &[RecordKind],
    mut f: impl FnMut(&str, &RecordKind, u64, &[u8]) -> anyhow::Result<()>,
) -> anyhow::Result<()> {
    let of_channel = channels_in_order(reader)
        .iter()
        .map(|c| Ok((c.id, kind_of(reader.path(), c, kinds)?)))
        .collect::<anyhow::Result<std::collections::BTreeMap<u16, &RecordKind>>>()?;
    for m in reader.raw_messages(None)? {
        let m = m?;
        f(&m.channel.topic, of_channel[&m.channel.id], m.log_time_ns, &m.data)?;
    }
    Ok(())
}

/// A file being written again from messages (topic, kind, log time, bytes), a channel per topic as they come.
struct Rewrite {
    w: LogWriter,
    channels: Vec<(String, argus::log::Channel<argus::log::Encoded>)>,
}

impl Rewrite {
    fn write(&mut self, topic: &str, kind: &RecordKind, t: u64, data: &[u8]) -> anyhow::Result<()> {
        let i = match self.channels.iter().position(|(name, _)| name == topic) {
            Some(i) => i,
            None => {
                let channel = self.w.channel_of(topic, kind)?;
                self.channels.push((topic.to_string(), channel));
                self.channels.len() - 1
            }
        };
        self.w.write_json(&mut self.channels[i].1, t, data)?;
        Ok(())
    }

    fn finish(self) -> anyhow::Result<u64> {
        let path = self.w.finish(&Provenance::new("bench shards", &()))?;
        let bytes = std::fs::metadata(&path)?.len();
        std::fs::remove_file(&path)?;
        Ok(bytes)
    }
}

fn step(f: impl FnOnce() -> anyhow::Result<u64>) -> anyhow::Result<(u64, Step)> {
    let (value, wall_s, cpu) = timed(f)?;
    let cpu_s = cpu.ok_or_else(|| anyhow::anyhow!("no CPU clock on this system"))?;
    Ok((value, Step { wall_s, cpu_s }))
}

pub(super) fn bench_shards(args: ShardsBenchArgs) -> anyhow::Result<Outcome> {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build()?;
    pool.install(|| run(args))
}

fn run(args: ShardsBenchArgs) -> anyhow::Result<Outcome> {
    let readers: Vec<LogReader> = args
        .shards
        .iter()
        .map(|p| LogReader::open(p))
        .collect::<Result<_, _>>()?;
    let mut split = true;
    for r in &readers {
        split &= r.provenance()?.is_some_and(|p| p.stage == SPLIT_STAGE);
    }
    let kinds = argus::record_kinds();
    let in_bytes: u64 = args
        .shards
        .iter()
        .map(|p| std::fs::metadata(p).map(|m| m.len()))
        .sum::<Result<u64, _>>()?;
    std::fs::create_dir_all(&args.out_dir)?;
    let scratch = tempfile::Builder::new()
        .prefix(".bench-shards-")
        .tempdir_in(&args.out_dir)?;
    let create = |name: &str, shard: bool| -> anyhow::Result<Rewrite> {
        let path = scratch.path().join(name);
        let w = if shard {
            LogWriter::create_shard(&path)?
        } else {
            LogWriter::create(&path)?
        };
        Ok(Rewrite {
            w,
            channels: Vec::new(),
        })
    };

    // Read once untimed first, so that every timed step finds the files where the first left them (the
    // page cache), as the jobs of a chain find their inputs just written.
    let mut counted = Counted::default();
    let read_all = |counted: &mut Counted| -> anyhow::Result<u64> {
        *counted = Counted::default();
        for r in &readers {
            each_message(r, &kinds, |_, _, _, data| {
                counted.messages += 1;
                counted.bytes += data.len() as u64;
                Ok(())
            })?;
        }
        Ok(0)
    };
    read_all(&mut counted)?;
    let (_, read) = step(|| read_all(&mut counted))?;
    let again = (!args.read_only)
        .then(|| {
            step(|| {
                let mut bytes = 0;
                for (k, r) in readers.iter().enumerate() {
                    let mut w = create(&format!("again-{k}.mcap"), split)?;
                    each_message(r, &kinds, |topic, kind, t, data| w.write(topic, kind, t, data))?;
                    bytes += w.finish()?;
                }
                Ok(bytes)
            })
        })
        .transpose()?;
    // A split's shards are a stage's inputs, which nothing merges (`argus merge` refuses them). The merge's
    // floor writes every message once into one file, the shards one after another: a merge's order (log
    // time) is work of its own, and one shard after another compresses a little better (within 20 %).
    let merged = (!args.read_only && !split)
        .then(|| {
            step(|| {
                let mut w = create("merged.mcap", false)?;
                for r in &readers {
                    each_message(r, &kinds, |topic, kind, t, data| w.write(topic, kind, t, data))?;
                }
                w.finish()
            })
        })
        .transpose()?;
    let level = if split { SHARD_ZSTD_LEVEL } else { ZSTD_LEVEL };
    let write_again = again.as_ref().map(|(_, a)| a.cpu_s - read.cpu_s);
    let us = |s: f64| s * 1e6 / counted.messages.max(1) as f64;
    let mb = |b: u64| b as f64 / 1e6;
    if args.json {
        let figures = |s: &Step| json!({"wall_s": s.wall_s, "cpu_s": s.cpu_s});
        outln!(
            "{}",
            json!({
                "shards": args.shards.len(),
                "split": split,
                "messages": counted.messages,
                "message_bytes": counted.bytes,
                "file_bytes": in_bytes,
                "read": figures(&read),
                "again_zstd_level": level,
                "read_and_write_again": again.as_ref().map(|(_, s)| figures(s)),
                "again_bytes": again.as_ref().map(|(b, _)| b),
                "write_again_cpu_s": write_again,
                "read_and_write_merged": merged.as_ref().map(|(_, s)| figures(s)),
                "merged_bytes": merged.as_ref().map(|(b, _)| b),
            })
        )?;
        return Ok(Outcome::Success);
    }
    outln!(
        "{} file{}{}: {} messages, {:.1} MB of JSON in {:.1} MB; one core, CPU s (µs per message)",
        args.shards.len(),
        if args.shards.len() == 1 { "" } else { "s" },
        if split { " of a split" } else { "" },
        counted.messages,
        mb(counted.bytes),
        mb(in_bytes)
    )?;
    let row = |label: String, cpu_s: f64| format!("  {label:<40} {cpu_s:>9.2} s  ({:.3} µs)", us(cpu_s));
    outln!("{}", row("read (decompress, walk the messages)".into(), read.cpu_s))?;
    if let (Some((bytes, again)), Some(write)) = (&again, write_again) {
        outln!(
            "{}: writing them {write:.2} s, {:.1} MB",
            row(format!("read, write again (zstd level {level})"), again.cpu_s),
            mb(*bytes)
        )?;
    }
    if let Some((bytes, merged)) = &merged {
        outln!(
            "{}: the least a merge costs, {:.1} MB",
            row("read, write them into one file".into(), merged.cpu_s),
            mb(*bytes)
        )?;
    }
    Ok(Outcome::Success)
}
