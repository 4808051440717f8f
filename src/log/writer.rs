//! The MCAP writer: typed channels, byte-identical output, atomic placement.
//!
//! Output goes to a hidden temporary file beside the target ([`output::Temp`]) and is renamed into place by
//! [`LogWriter::finish`], after checking that the target is none of the provenance's inputs; a writer dropped
//! unfinished (an error, a panic) deletes its temporary file, so a failed stage leaves nothing behind. The MCAP options are fixed — library and profile strings, zstd on one thread at a fixed
//! level, a fixed chunk size — so that the bytes depend only on the records written.
//!
//! With more than one core, chunking and zstd run on a compressing thread fed with batches of encoded
//! messages while the caller encodes the next ones ([`Compressing`]); the MCAP writer receives the same calls
//! in the same order, so the bytes do not change.

use crate::log::error::LogError;
use crate::log::finite;
use crate::log::output::{self, Temp};
use crate::log::provenance::{Provenance, METADATA_NAME};
use crate::log::record::{schema_text, Record, RecordKind};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::marker::PhantomData;
use std::path::{Path, PathBuf};

/// The `library` string of every file argus writes. Fixed (no version) so that goldens do not churn with
/// releases; the version is in the provenance.
pub const LIBRARY: &str = "argus";
/// The MCAP `profile`: plain JSON messages with JSON Schemas.
pub const PROFILE: &str = "";
/// Target uncompressed chunk size: small enough for Foxglove to seek quickly, large enough to compress well.
pub const CHUNK_SIZE_BYTES: u64 = 512 * 1024;
/// zstd level; compression runs on one thread, whatever the machine.
pub const ZSTD_LEVEL: u32 = 3;
/// zstd level of a shard ([`LogWriter::create_shard`]): a file that stands for part of a whole, read once by
/// the next job and merged, where compressing fast counts more than a smaller file (zstd compression is most
/// of `argus split`'s time at level 3; `argus merge` writes the whole at [`ZSTD_LEVEL`]).
pub const SHARD_ZSTD_LEVEL: u32 = 1;

/// The record type of a channel whose messages come encoded ([`LogWriter::channel_of`]).
pub enum Encoded {}

/// A channel of record type `T` in one file, returned by [`LogWriter::channel`].
pub struct Channel<T> {
    id: u16,
    topic: String,
    sequence: u32,
    _type: PhantomData<fn(&T)>,
}

impl<T> Channel<T> {
    pub fn topic(&self) -> &str {
        &self.topic
    }

    /// The header of the channel's next message at `log_time_ns` (its data time, also its publish time).
    fn next_header(&mut self, log_time_ns: u64) -> mcap::records::MessageHeader {
        let header = mcap::records::MessageHeader {
            channel_id: self.id,
            sequence: self.sequence,
            log_time: log_time_ns,
            publish_time: log_time_ns,
        };
        self.sequence = self.sequence.wrapping_add(1);
        header
    }
}

/// How a writer runs MCAP's chunking and zstd compression. Both give the same bytes: the same calls reach
/// the MCAP writer in the same order, only on another thread.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Compressing {
    /// On the caller's thread.
    Inline,
    /// On a dedicated thread fed with batches of encoded messages, so that encoding (the caller) and
    /// compression overlap.
    Background,
}

impl Compressing {
    /// Background when rayon's pool has more than one thread (`RAYON_NUM_THREADS=1` keeps everything on one
    /// core), inline otherwise.
    pub fn for_pool() -> Self {
        if rayon::current_num_threads() > 1 {
            Compressing::Background
        } else {
            Compressing::Inline
        }
    }
}

type Mcap = mcap::Writer<BufWriter<File>>;

/// Encoded messages waiting for the MCAP writer: their bytes back to back, and each one's header and end.
#[derive(Default)]
struct Batch {
    data: Vec<u8>,
    messages: Vec<(mcap::records::MessageHeader, usize)>,
}

/// A batch is handed over when its bytes pass this size (a fraction of a chunk: the two threads stay busy,
/// memory stays bounded at a few batches).
const BATCH_BYTES: usize = 256 * 1024;
/// Batches in flight between the caller and the compressing thread.
const BATCHES_IN_FLIGHT: usize = 4;

/// What the compressing thread is asked to do, in order.
enum Command {
    Messages(Batch),
    Schema(&'static str, String),
    Channel(u16, String),
    Finish(mcap::records::Metadata),
}

/// What the compressing thread answers: ids of schemas and channels, the writer after `Finish`, or the first
/// error.
enum Reply {
    Id(u16),
    Finished(Box<Mcap>),
    Failed(String),
}

/// The compressing thread's end of the writer.
struct Background {
    commands: std::sync::mpsc::SyncSender<Command>,
    replies: std::sync::mpsc::Receiver<Reply>,
    recycled: std::sync::mpsc::Receiver<Batch>,
    thread: Option<std::thread::JoinHandle<()>>,
    batch: Batch,
}

enum Sink {
    Inline(Box<Mcap>),
    Background(Background),
}

/// The compressing thread: runs commands until the caller hangs up, `Finish` or an error.
fn compress_loop(
    mut mcap: Box<Mcap>,
    commands: std::sync::mpsc::Receiver<Command>,
    replies: std::sync::mpsc::Sender<Reply>,
    recycle: std::sync::mpsc::SyncSender<Batch>,
) {
    while let Ok(command) = commands.recv() {
        let reply = match command {
            Command::Messages(mut batch) => {
                let mut start = 0;
                let mut failed = None;
                for (header, end) in &batch.messages {
                    if let Err(e) = mcap.write_to_known_channel(header, &batch.data[start..*end]) {
                        failed = Some(mcap_detail(&e));
                        break;
                    }
                    start = *end;
                }
                if let Some(e) = failed {
                    let _ = replies.send(Reply::Failed(e));
                    return;
                }
                batch.data.clear();
                batch.messages.clear();
                let _ = recycle.try_send(batch);
                continue;
            }
            Command::Schema(name, text) => mcap
                .add_schema(name, "jsonschema", text.as_bytes())
                .map(Reply::Id)
                .map_err(|e| mcap_detail(&e)),
            Command::Channel(schema_id, topic) => mcap
                .add_channel(schema_id, &topic, "json", &BTreeMap::new())
                .map(Reply::Id)
                .map_err(|e| mcap_detail(&e)),
            Command::Finish(metadata) => {
                let done = mcap.write_metadata(&metadata).and_then(|()| mcap.finish().map(|_| ()));
                let reply = match done {
                    Ok(()) => Reply::Finished(mcap),
                    Err(e) => Reply::Failed(mcap_detail(&e)),
                };
                let _ = replies.send(reply);
                return;
            }
        };
        let failed = reply.is_err();
        let _ = replies.send(reply.unwrap_or_else(Reply::Failed));
        if failed {
            return;
        }
    }
}

/// What went wrong in the MCAP writer, in the operating system's words when it was I/O ("No space left on
/// device"), not the MCAP crate's.
fn mcap_detail(e: &mcap::McapError) -> String {
    match e {
        mcap::McapError::Io(io) => io.to_string(),
        other => other.to_string(),
    }
}

impl Background {
    fn start(mcap: Box<Mcap>) -> Result<Self, String> {
        let (commands, commands_rx) = std::sync::mpsc::sync_channel(BATCHES_IN_FLIGHT);
        let (replies_tx, replies) = std::sync::mpsc::channel();
        let (recycle, recycled) = std::sync::mpsc::sync_channel(BATCHES_IN_FLIGHT + 1);
        let thread = std::thread::Builder::new()
            .name("argus-mcap".into())
            .spawn(move || compress_loop(mcap, commands_rx, replies_tx, recycle))
            .map_err(|e| format!("cannot start the compressing thread: {e}"))?;
        Ok(Background {
            commands,
            replies,
            recycled,
            thread: Some(thread),
            batch: Batch::default(),
        })
    }

    /// The thread's error once it has stopped (it says why on the reply channel).
    fn stopped(&mut self) -> String {
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
        match self.replies.try_recv() {
            Ok(Reply::Failed(e)) => e,
            _ => "the compressing thread stopped".into(),
        }
    }

    fn send(&mut self, command: Command) -> Result<(), String> {
        self.commands.send(command).map_err(|_| self.stopped())
    }

    /// Closes the message whose bytes were just appended to the batch, sending the batch once it is full.
    fn end_message(&mut self, header: mcap::records::MessageHeader) -> Result<(), String> {
        self.batch.messages.push((header, self.batch.data.len()));
        if self.batch.data.len() >= BATCH_BYTES {
            self.flush()
        } else {
            Ok(())
        }
    }

    fn flush(&mut self) -> Result<(), String> {
        if self.batch.messages.is_empty() {
            return Ok(());
        }
        let fresh = self.recycled.try_recv().unwrap_or_default();
        let full = std::mem::replace(&mut self.batch, fresh);
        self.send(Command::Messages(full))
    }

    /// Sends a command that answers (after every message before it) and waits for the answer.
    fn ask(&mut self, command: Command) -> Result<Reply, String> {
        self.flush()?;
        self.send(command)?;
        match self.replies.recv() {
            Ok(Reply::Failed(e)) => Err(e),
            Ok(reply) => Ok(reply),
            Err(_) => Err(self.stopped()),
        }
    }

    fn id(&mut self, command: Command) -> Result<u16, String> {
        match self.ask(command)? {
            Reply::Id(id) => Ok(id),
            _ => Err("the compressing thread answered out of turn".into()),
        }
    }
}

impl Drop for Background {
    fn drop(&mut self) {
        // Hang up and wait, so that nothing writes to the temporary file after the writer is gone.
        let (dead, _) = std::sync::mpsc::sync_channel(0);
        drop(std::mem::replace(&mut self.commands, dead));
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

pub struct LogWriter {
    // Field order matters: the MCAP writer (which finishes itself on drop) goes before the temporary path
    // (which deletes the file on drop).
    sink: Option<Sink>,
    temp: Option<Temp>,
    /// The path as given (for messages) and where it is renamed to (its symlinks followed).
    target: PathBuf,
    destination: PathBuf,
    schemas: BTreeMap<&'static str, u16>,
    topics: BTreeMap<String, &'static str>,
    buffer: Vec<u8>,
}

impl LogWriter {
    /// Starts writing `target` (through a temporary file in the same folder), compressing in the background
    /// when rayon's pool has more than one thread ([`Compressing::for_pool`]).
    pub fn create(target: &Path) -> Result<Self, LogError> {
        Self::create_with(target, Compressing::for_pool())
    }

    /// Starts writing `target`, compressing as `compressing` says (the bytes are the same either way).
    pub fn create_with(target: &Path, compressing: Compressing) -> Result<Self, LogError> {
        Self::create_at_level(target, compressing, ZSTD_LEVEL)
    }

    /// As [`create`](Self::create), for a shard: compressed at [`SHARD_ZSTD_LEVEL`] (same records, same bytes
    /// every run; only the level differs from a whole file's).
    pub fn create_shard(target: &Path) -> Result<Self, LogError> {
        Self::create_at_level(target, Compressing::for_pool(), SHARD_ZSTD_LEVEL)
    }

    fn create_at_level(target: &Path, compressing: Compressing, zstd_level: u32) -> Result<Self, LogError> {
        let destination = output::destination(target, &[], false)?;
        let (temp, file) = Temp::file(&destination).map_err(|source| LogError::Io {
            path: target.to_path_buf(),
            source,
        })?;
        let options = mcap::WriteOptions::new()
            .library(LIBRARY)
            .profile(PROFILE)
            .compression(Some(mcap::Compression::Zstd))
            .compression_level(zstd_level)
            .compression_threads(0)
            .chunk_size(Some(CHUNK_SIZE_BYTES));
        let mcap = options.create(BufWriter::new(file)).map_err(|e| LogError::Write {
            path: target.to_path_buf(),
            detail: mcap_detail(&e),
        })?;
        let mcap = Box::new(mcap);
        let sink = match compressing {
            Compressing::Inline => Sink::Inline(mcap),
            Compressing::Background => Sink::Background(Background::start(mcap).map_err(|detail| LogError::Write {
                path: target.to_path_buf(),
                detail,
            })?),
        };
        Ok(LogWriter {
            sink: Some(sink),
            temp: Some(temp),
            target: target.to_path_buf(),
            destination,
            schemas: BTreeMap::new(),
            topics: BTreeMap::new(),
            buffer: Vec::with_capacity(4096),
        })
    }

    fn write_error(&self, e: impl std::fmt::Display) -> LogError {
        LogError::Write {
            path: self.target.clone(),
            detail: e.to_string(),
        }
    }

    fn sink(&mut self) -> &mut Sink {
        self.sink.as_mut().expect("the MCAP writer lives until finish")
    }

    fn add_schema(&mut self, name: &'static str, text: String) -> Result<u16, LogError> {
        let id = match self.sink() {
            Sink::Inline(m) => m
                .add_schema(name, "jsonschema", text.as_bytes())
                .map_err(|e| mcap_detail(&e)),
            Sink::Background(b) => b.id(Command::Schema(name, text)),
        };
        id.map_err(|e| self.write_error(e))
    }

    fn add_channel(&mut self, schema_id: u16, topic: &str) -> Result<u16, LogError> {
        let id = match self.sink() {
            Sink::Inline(m) => m
                .add_channel(schema_id, topic, "json", &BTreeMap::new())
                .map_err(|e| mcap_detail(&e)),
            Sink::Background(b) => b.id(Command::Channel(schema_id, topic.to_string())),
        };
        id.map_err(|e| self.write_error(e))
    }

    /// Adds a channel on `topic` carrying `T`, with `T`'s JSON Schema embedded. A topic has one type.
    pub fn channel<T: Record>(&mut self, topic: &str) -> Result<Channel<T>, LogError> {
        self.channel_named(topic, T::SCHEMA_NAME, schema_text::<T>)
    }

    /// Adds a channel on `topic` carrying the records of `kind`, whose messages come encoded already
    /// ([`write_json`](Self::write_json)): what `argus merge` copies from its shards.
    pub fn channel_of(&mut self, topic: &str, kind: &RecordKind) -> Result<Channel<Encoded>, LogError> {
        self.channel_named(topic, kind.schema_name, kind.schema_text)
    }

    fn channel_named<T>(
        &mut self,
        topic: &str,
        schema_name: &'static str,
        schema: fn() -> String,
    ) -> Result<Channel<T>, LogError> {
        if let Some(existing) = self.topics.get(topic) {
            if *existing != schema_name {
                return Err(self.write_error(format!(
                    "topic {topic} already carries {existing}, cannot also carry {schema_name}"
                )));
            }
        }
        let schema_id = match self.schemas.get(schema_name) {
            Some(&id) => id,
            None => {
                let id = self.add_schema(schema_name, schema())?;
                self.schemas.insert(schema_name, id);
                id
            }
        };
        let id = self.add_channel(schema_id, topic)?;
        self.topics.insert(topic.to_string(), schema_name);
        Ok(Channel {
            id,
            topic: topic.to_string(),
            sequence: 0,
            _type: PhantomData,
        })
    }

    /// Writes one message of JSON bytes read from an argus file (so already checked: JSON has no NaN) at
    /// `log_time_ns`: the same bytes as writing the record they encode.
    pub fn write_json(
        &mut self,
        channel: &mut Channel<Encoded>,
        log_time_ns: u64,
        json: &[u8],
    ) -> Result<(), LogError> {
        self.write_encoded(channel, log_time_ns, json)
    }

    /// Writes one record at `log_time_ns` (its data time). Non-finite numbers are refused with their path.
    pub fn write<T: Record>(&mut self, channel: &mut Channel<T>, log_time_ns: u64, record: &T) -> Result<(), LogError> {
        if let Err(json_path) = finite::check(record) {
            return Err(self.non_finite(channel, log_time_ns, &json_path));
        }
        let header = channel.next_header(log_time_ns);
        let result = match self.sink.as_mut().expect("the MCAP writer lives until finish") {
            Sink::Inline(mcap) => {
                self.buffer.clear();
                serde_json::to_writer(&mut self.buffer, record).expect("records serialise to JSON into memory");
                mcap.write_to_known_channel(&header, &self.buffer)
                    .map_err(|e| mcap_detail(&e))
            }
            Sink::Background(b) => {
                serde_json::to_writer(&mut b.batch.data, record).expect("records serialise to JSON into memory");
                b.end_message(header)
            }
        };
        result.map_err(|e| self.write_error(e))
    }

    /// Writes `records` (log time, record) on `channel` in order: the same bytes as [`write`](Self::write)
    /// called on each in turn, but the records are checked and encoded to JSON in parallel on rayon's pool
    /// (a window at a time, collected in order), so that with more than one core encoding stops being the
    /// serial part of a large output. The first record that cannot be written stops it, with its error.
    pub fn write_par<T: Record + Sync>(
        &mut self,
        channel: &mut Channel<T>,
        records: &[(u64, &T)],
    ) -> Result<(), LogError> {
        use rayon::prelude::*;
        /// Records encoded into one buffer by one task.
        const GROUP: usize = 32;
        /// Records encoded before they are handed to the MCAP writer (bounds the memory held).
        const WINDOW: usize = GROUP * 256;
        for window in records.chunks(WINDOW) {
            // Per group: its records' JSON back to back and each one's end, or the first non-finite one.
            type Encoded = Result<(Vec<u8>, Vec<usize>), (u64, String)>;
            let groups: Vec<Encoded> = window
                .par_chunks(GROUP)
                .map(|group| {
                    let mut data = Vec::with_capacity(4096);
                    let mut ends = Vec::with_capacity(group.len());
                    for &(log_time_ns, record) in group {
                        finite::check(record).map_err(|json_path| (log_time_ns, json_path))?;
                        serde_json::to_writer(&mut data, record).expect("records serialise to JSON into memory");
                        ends.push(data.len());
                    }
                    Ok((data, ends))
                })
                .collect();
            for (group, encoded) in window.chunks(GROUP).zip(groups) {
                let (data, ends) =
                    encoded.map_err(|(log_time_ns, json_path)| self.non_finite(channel, log_time_ns, &json_path))?;
                let mut start = 0;
                for (&(log_time_ns, _), &end) in group.iter().zip(&ends) {
                    self.write_encoded(channel, log_time_ns, &data[start..end])?;
                    start = end;
                }
            }
        }
        Ok(())
    }

    /// Writes one message already checked and encoded.
    fn write_encoded<T>(&mut self, channel: &mut Channel<T>, log_time_ns: u64, data: &[u8]) -> Result<(), LogError> {
        let header = channel.next_header(log_time_ns);
        let result = match self.sink.as_mut().expect("the MCAP writer lives until finish") {
            Sink::Inline(mcap) => mcap.write_to_known_channel(&header, data).map_err(|e| mcap_detail(&e)),
            Sink::Background(b) => {
                b.batch.data.extend_from_slice(data);
                b.end_message(header)
            }
        };
        result.map_err(|e| self.write_error(e))
    }

    /// The error of a record with a non-finite number at `json_path`.
    fn non_finite<T>(&self, channel: &Channel<T>, log_time_ns: u64, json_path: &str) -> LogError {
        LogError::Encode {
            path: self.target.clone(),
            topic: channel.topic.clone(),
            log_time_ns,
            message: format!("non-finite number at /{json_path} (NaN and infinity are not JSON)"),
        }
    }

    /// Writes the provenance, completes the file and renames it into place, unless the target is one of the
    /// provenance's inputs (then nothing is written and the input stays as it was).
    pub fn finish(mut self, provenance: &Provenance) -> Result<PathBuf, LogError> {
        self.destination = output::destination(&self.target, &provenance.input_paths.0, false)?;
        let metadata = mcap::records::Metadata {
            name: METADATA_NAME.into(),
            metadata: provenance.to_metadata(),
        };
        let mcap = match self.sink.take().expect("the MCAP writer lives until finish") {
            Sink::Inline(mut mcap) => {
                mcap.write_metadata(&metadata)
                    .map_err(|e| self.write_error(mcap_detail(&e)))?;
                mcap.finish().map_err(|e| self.write_error(mcap_detail(&e)))?;
                mcap
            }
            Sink::Background(mut b) => match b.ask(Command::Finish(metadata)) {
                Ok(Reply::Finished(mcap)) => mcap,
                Ok(_) => return Err(self.write_error("the compressing thread answered out of turn")),
                Err(e) => return Err(self.write_error(e)),
            },
        };
        let file = mcap
            .into_inner()
            .into_inner()
            .map_err(|e| self.write_error(e.error()))?;
        file.sync_all().map_err(|e| self.write_error(e))?;
        drop(file);
        let temp = self.temp.take().expect("the temporary path lives until finish");
        temp.persist(&self.destination).map_err(|source| LogError::Io {
            path: self.target.clone(),
            source,
        })?;
        Ok(self.target.clone())
    }
}

#[cfg(test)]
mod tests {
    use super::{Compressing, LogWriter};
    use crate::bench::{record, BenchRecord};
    use crate::log::Provenance;

    /// Writes records on two interleaved channels (many chunks), adding the second channel mid-way.
    fn write(path: &std::path::Path, compressing: Compressing) -> Vec<u8> {
        let mut w = LogWriter::create_with(path, compressing).unwrap();
        let mut a = w.channel::<BenchRecord>("/a").unwrap();
        for i in 0..5_000 {
            w.write(&mut a, i, &record(i)).unwrap();
        }
        let mut b = w.channel::<BenchRecord>("/b").unwrap();
        for i in 5_000..20_000 {
            let channel = if i % 3 == 0 { &mut b } else { &mut a };
            w.write(channel, i, &record(i)).unwrap();
        }
        w.finish(&Provenance::new("test", &())).unwrap();
        std::fs::read(path).unwrap()
    }

    #[test]
    fn background_compression_gives_the_inline_bytes() {
        let dir = tempfile::tempdir().unwrap();
        let inline = write(&dir.path().join("inline.mcap"), Compressing::Inline);
        let background = write(&dir.path().join("background.mcap"), Compressing::Background);
        let summary = mcap::Summary::read(&inline).unwrap().expect("a summary");
        assert!(
            summary.chunk_indexes.len() > 4,
            "{} chunks",
            summary.chunk_indexes.len()
        );
        assert!(inline == background, "the two writers' files differ");
    }

    /// Guards the parallel encoder: `write_par` gives the bytes of `write` one record at a time.
    #[test]
    fn parallel_encoding_gives_the_same_bytes() {
        let dir = tempfile::tempdir().unwrap();
        let records: Vec<BenchRecord> = (0..20_000u64).map(record).collect();
        let one_by_one = write(&dir.path().join("one.mcap"), Compressing::Inline);
        for compressing in [Compressing::Inline, Compressing::Background] {
            let path = dir.path().join("par.mcap");
            let mut w = LogWriter::create_with(&path, compressing).unwrap();
            let mut a = w.channel::<BenchRecord>("/a").unwrap();
            let first: Vec<(u64, &BenchRecord)> = (0..5_000).map(|i| (i as u64, &records[i])).collect();
            w.write_par(&mut a, &first).unwrap();
            let mut b = w.channel::<BenchRecord>("/b").unwrap();
            for i in 5_000..20_000u64 {
                // Runs of one channel through write_par, the other record by record.
                if i % 3 == 0 {
                    w.write(&mut b, i, &records[i as usize]).unwrap();
                } else {
                    w.write_par(&mut a, &[(i, &records[i as usize])]).unwrap();
                }
            }
            w.finish(&Provenance::new("test", &())).unwrap();
            assert!(std::fs::read(&path).unwrap() == one_by_one, "{compressing:?}");
        }
    }

    #[test]
    fn a_dropped_background_writer_leaves_no_file() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("out.mcap");
        let mut w = LogWriter::create_with(&target, Compressing::Background).unwrap();
        let mut a = w.channel::<BenchRecord>("/a").unwrap();
        for i in 0..3_000 {
            w.write(&mut a, i, &record(i)).unwrap();
        }
        drop(w);
        let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert!(left.is_empty(), "{left:?}");
    }
}
