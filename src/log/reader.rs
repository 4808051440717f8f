//! The MCAP reader: chosen topics in log-time order, decoded into typed records.
//!
//! A file is read into memory once. Files with a chunk index (all that argus writes) are streamed through
//! mcap's indexed reader in log-time order; others are scanned linearly and sorted (stably, so messages with
//! equal log times keep their file order). [`LogReader::verify`] is the strict pass of the inspection
//! commands: every record parsed, every chunk's CRC checked.

use crate::log::chunk;
use crate::log::error::LogError;
use crate::log::layout::{self, MAGIC};
use crate::log::merge::Merge;
use crate::log::provenance::{Provenance, METADATA_NAME};
use crate::log::record::Record;
use std::collections::{BTreeMap, BTreeSet};
use std::marker::PhantomData;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// One channel of a file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ChannelInfo {
    pub id: u16,
    pub topic: String,
    /// Schema name, empty when the channel has no schema.
    pub schema_name: String,
    pub schema_encoding: String,
    /// The schema's bytes (a JSON Schema for argus files).
    pub schema_data: Arc<[u8]>,
    pub message_encoding: String,
}

/// A message as stored: its channel, times and undecoded bytes.
#[derive(Clone, Debug)]
pub struct RawMessage {
    pub channel: Arc<ChannelInfo>,
    pub sequence: u32,
    pub log_time_ns: u64,
    pub data: Vec<u8>,
}

/// An attachment's header and size, from [`LogReader::attachments`].
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct AttachmentInfo {
    pub name: String,
    pub media_type: String,
    pub log_time_ns: u64,
    pub create_time_ns: u64,
    /// Bytes of data.
    pub size: u64,
}

/// Per-channel figures found by [`LogReader::verify`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ChannelStats {
    pub channel: Arc<ChannelInfo>,
    pub count: u64,
    /// Log time of the earliest and latest message (`None` for a channel without messages).
    pub first_ns: Option<u64>,
    pub last_ns: Option<u64>,
}

pub struct LogReader {
    path: PathBuf,
    bytes: Vec<u8>,
    /// The data section's byte range, its layout checked by [`layout::check`].
    data: Range<usize>,
    summary: Option<mcap::Summary>,
    /// Channels by id, sorted.
    channels: BTreeMap<u16, Arc<ChannelInfo>>,
    /// Told how many messages [`LogReader::read_all_as`] has decoded, chunk by chunk.
    progress: Option<Progress>,
}

/// A progress callback: called with a count of messages done since the last call, from any thread.
pub type Progress = Arc<dyn Fn(u64) + Send + Sync>;

impl LogReader {
    /// Reads `path` and its summary. Fails on a missing file, a file that is not MCAP, a file cut short
    /// (no footer and closing magic), and a corrupt one: a length, count or offset that does not fit in what
    /// remains, a record that does not fit its kind, or a CRC of the data section or summary that does not
    /// match.
    pub fn open(path: &Path) -> Result<Self, LogError> {
        let bytes = std::fs::read(path).map_err(|source| LogError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_bytes(path, bytes)
    }

    /// As [`open`](Self::open), for bytes already in memory; `path` is the name used in errors.
    pub fn from_bytes(path: &Path, bytes: Vec<u8>) -> Result<Self, LogError> {
        let path = path.to_path_buf();
        if bytes.len() < MAGIC.len() || &bytes[..MAGIC.len()] != MAGIC {
            return Err(LogError::NotMcap { path });
        }
        if bytes.len() < 2 * MAGIC.len() || &bytes[bytes.len() - MAGIC.len()..] != MAGIC {
            return Err(LogError::Truncated {
                path,
                detail: format!("{} bytes, no closing magic", bytes.len()),
            });
        }
        let sections = layout::check(&bytes).map_err(|detail| LogError::Corrupt {
            path: path.clone(),
            detail,
        })?;
        let data = sections.data;
        let summary = match mcap::Summary::read(&bytes) {
            // A summary may repeat channels without their schemas (the schemas are in the data section):
            // its indexes and statistics still hold, and the channels come from the data section.
            Err(mcap::McapError::UnknownSchema(..)) => Some(indexes_only(&bytes, sections.summary, &path)?),
            other => other.map_err(|e| classify(&path, e))?,
        };
        let mut reader = LogReader {
            path,
            bytes,
            data,
            summary,
            channels: BTreeMap::new(),
            progress: None,
        };
        reader.channels = match &reader.summary {
            Some(s) if !s.channels.is_empty() || s.stats.as_ref().is_some_and(|st| st.message_count == 0) => {
                s.channels.values().map(|c| (c.id, Arc::new(channel_info(c)))).collect()
            }
            // Without a summary the channels come from a scan of the data section.
            _ => reader.scan_channels()?,
        };
        Ok(reader)
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Reports the messages that [`LogReader::read_all`] and [`LogReader::read_all_as`] decode to `progress`
    /// (`None`: to nobody), as counts since the last call.
    pub fn set_progress(&mut self, progress: Option<Progress>) {
        self.progress = progress;
    }

    /// How many messages the summary's statistics count on `topic`; `None` without statistics.
    pub fn topic_message_count(&self, topic: &str) -> Option<u64> {
        let stats = self.summary.as_ref()?.stats.as_ref()?;
        Some(
            self.channels
                .values()
                .filter(|c| c.topic == topic)
                .map(|c| stats.channel_message_counts.get(&c.id).copied().unwrap_or(0))
                .sum(),
        )
    }

    /// The file's bytes, e.g. for a content digest.
    pub fn bytes(&self) -> &[u8] {
        &self.bytes
    }

    /// All channels, sorted by topic, then id.
    pub fn channels(&self) -> Vec<Arc<ChannelInfo>> {
        let mut v: Vec<_> = self.channels.values().cloned().collect();
        v.sort_by(|a, b| (&a.topic, a.id).cmp(&(&b.topic, b.id)));
        v
    }

    fn scan_channels(&self) -> Result<BTreeMap<u16, Arc<ChannelInfo>>, LogError> {
        self.scan(|_, _| Ok(()))
    }

    /// Walks the data section in file order (chunks opened, their CRCs checked): the channels as they are
    /// defined, each message handed to `on_message` with its channel. Returns every channel defined.
    fn scan(
        &self,
        mut on_message: impl FnMut(&Arc<ChannelInfo>, layout::Message<'_>) -> Result<(), LogError>,
    ) -> Result<BTreeMap<u16, Arc<ChannelInfo>>, LogError> {
        let corrupt = |detail: String| LogError::Corrupt {
            path: self.path.clone(),
            detail,
        };
        let mut schemas: BTreeMap<u16, (String, String, Arc<[u8]>)> = BTreeMap::new();
        let mut channels: BTreeMap<u16, Arc<ChannelInfo>> = BTreeMap::new();
        chunk::for_each_record(&self.bytes, self.data.clone(), corrupt, |rec, chunk_at| {
            // Where the record is, for errors only (formatted when one occurs).
            let at = || match chunk_at {
                Some(chunk) => format!("record at offset {} of the chunk at offset {chunk}", rec.offset),
                None => format!("record at offset {}", rec.offset),
            };
            match rec.opcode {
                layout::OP_SCHEMA | layout::OP_CHANNEL => {
                    match mcap::parse_record(rec.opcode, rec.body).map_err(|e| corrupt(format!("{}: {e}", at())))? {
                        mcap::records::Record::Schema { header, data } => {
                            schemas.insert(header.id, (header.name, header.encoding, Arc::from(&data[..])));
                        }
                        mcap::records::Record::Channel(c) => {
                            let (schema_name, schema_encoding, schema_data) = match c.schema_id {
                                0 => (String::new(), String::new(), Arc::from(&[][..])),
                                id => schemas.get(&id).cloned().ok_or_else(|| {
                                    corrupt(format!(
                                        "{}: channel {} refers to schema {id}, not defined before it",
                                        at(),
                                        c.id
                                    ))
                                })?,
                            };
                            let info = ChannelInfo {
                                id: c.id,
                                topic: c.topic,
                                schema_name,
                                schema_encoding,
                                schema_data,
                                message_encoding: c.message_encoding,
                            };
                            channels.insert(c.id, Arc::new(info));
                        }
                        _ => unreachable!("parse_record gives the record of the opcode it is given"),
                    }
                }
                layout::OP_MESSAGE => {
                    let m = layout::message(rec.body).map_err(|e| corrupt(format!("{}: {e}", at())))?;
                    let channel = channels.get(&m.channel_id).ok_or_else(|| {
                        corrupt(format!(
                            "{}: a message on channel {}, which is not defined before it",
                            at(),
                            m.channel_id
                        ))
                    })?;
                    on_message(channel, m)?;
                }
                _ => {}
            }
            Ok(())
        })?;
        Ok(channels)
    }

    /// Every metadata record, by name (a later record of the same name wins).
    pub fn metadata(&self) -> Result<BTreeMap<String, BTreeMap<String, String>>, LogError> {
        let mut out = BTreeMap::new();
        match &self.summary {
            Some(s) if !s.metadata_indexes.is_empty() => {
                for index in &s.metadata_indexes {
                    let m = mcap::read::metadata(&self.bytes, index).map_err(|e| classify(&self.path, e))?;
                    out.insert(m.name, m.metadata);
                }
            }
            _ => {
                let corrupt = |detail| LogError::Corrupt {
                    path: self.path.clone(),
                    detail,
                };
                chunk::for_each_record(&self.bytes, self.data.clone(), corrupt, |rec, _| {
                    if rec.opcode == layout::OP_METADATA {
                        if let mcap::records::Record::Metadata(m) =
                            mcap::parse_record(rec.opcode, rec.body).map_err(|e| classify(&self.path, e))?
                        {
                            out.insert(m.name, m.metadata);
                        }
                    }
                    Ok(())
                })?;
            }
        }
        Ok(out)
    }

    /// Every attachment of the data section, in file order, its CRC checked where the writer set one.
    pub fn attachments(&self) -> Result<Vec<AttachmentInfo>, LogError> {
        let corrupt = |detail: String| LogError::Corrupt {
            path: self.path.clone(),
            detail,
        };
        let mut out = Vec::new();
        // Attachments are never inside chunks: the top-level records are enough.
        for rec in layout::records(&self.bytes, self.data.clone()) {
            let rec = rec.map_err(corrupt)?;
            if rec.opcode != layout::OP_ATTACHMENT {
                continue;
            }
            let (fields, crc) = rec.body.split_at(rec.body.len() - 4);
            let crc = u32::from_le_bytes(crc.try_into().expect("4 bytes"));
            if crc != 0 && crc32fast::hash(fields) != crc {
                return Err(corrupt(format!("attachment at offset {}: CRC mismatch", rec.offset)));
            }
            if let mcap::records::Record::Attachment { header, data, .. } =
                mcap::parse_record(rec.opcode, rec.body).map_err(|e| classify(&self.path, e))?
            {
                out.push(AttachmentInfo {
                    name: header.name,
                    media_type: header.media_type,
                    log_time_ns: header.log_time,
                    create_time_ns: header.create_time,
                    size: data.len() as u64,
                });
            }
        }
        Ok(out)
    }

    /// The `argus.provenance` record, if the file has one.
    pub fn provenance(&self) -> Result<Option<Provenance>, LogError> {
        let metadata = self.metadata()?;
        let Some(map) = metadata.get(METADATA_NAME) else {
            return Ok(None);
        };
        Provenance::from_metadata(map)
            .map(Some)
            .map_err(|detail| LogError::Corrupt {
                path: self.path.clone(),
                detail: format!("metadata record {METADATA_NAME}: {detail}"),
            })
    }

    /// The strict pass: parses every record, checks every chunk's CRC and decompresses it, and counts the
    /// messages of each channel. Sorted by topic.
    pub fn verify(&self) -> Result<Vec<ChannelStats>, LogError> {
        let mut stats: BTreeMap<u16, ChannelStats> = BTreeMap::new();
        let defined = self.scan(|channel, m| {
            let entry = stats.entry(channel.id).or_insert_with(|| ChannelStats {
                channel: channel.clone(),
                count: 0,
                first_ns: None,
                last_ns: None,
            });
            entry.count += 1;
            let t = m.log_time_ns;
            entry.first_ns = Some(entry.first_ns.map_or(t, |f| f.min(t)));
            entry.last_ns = Some(entry.last_ns.map_or(t, |l| l.max(t)));
            Ok(())
        })?;
        // Channels without messages count too: the summary's, and those the data section defines.
        for c in self.channels.values().chain(defined.values()) {
            stats.entry(c.id).or_insert_with(|| ChannelStats {
                channel: c.clone(),
                count: 0,
                first_ns: None,
                last_ns: None,
            });
        }
        // The summary repeats what the data section says; where the two differ, one of them is damaged.
        let corrupt = |detail| LogError::Corrupt {
            path: self.path.clone(),
            detail,
        };
        for (id, c) in &self.channels {
            if defined.get(id).is_some_and(|d| d != c) {
                return Err(corrupt(format!(
                    "the summary's channel {id} ({}) differs from the data section's",
                    c.topic
                )));
            }
        }
        if let Some(expected) = self.summary.as_ref().and_then(|s| s.stats.as_ref()) {
            let found: u64 = stats.values().map(|s| s.count).sum();
            if found != expected.message_count {
                return Err(corrupt(format!(
                    "statistics say {} messages, the data section holds {found}",
                    expected.message_count
                )));
            }
            for (id, &count) in &expected.channel_message_counts {
                let found = stats.get(id).map_or(0, |s| s.count);
                if found != count {
                    return Err(corrupt(format!(
                        "statistics say {count} messages on channel {id}, the data section holds {found}"
                    )));
                }
            }
        }
        let mut v: Vec<_> = stats.into_values().collect();
        v.sort_by(|a, b| (&a.channel.topic, a.channel.id).cmp(&(&b.channel.topic, b.channel.id)));
        Ok(v)
    }

    /// Messages of the given topics (all topics for `None`) in log-time order; equal log times keep file
    /// order.
    pub fn raw_messages(&self, topics: Option<&[&str]>) -> Result<RawMessages<'_>, LogError> {
        let wanted: Option<BTreeSet<String>> = topics.map(|t| t.iter().map(|s| s.to_string()).collect());
        let indexed = self.summary.as_ref().filter(|s| !s.chunk_indexes.is_empty());
        let source = match indexed {
            Some(summary) => {
                let ids = wanted.as_ref().map(|w| {
                    self.channels
                        .values()
                        .filter(|c| w.contains(&c.topic))
                        .map(|c| c.id)
                        .collect()
                });
                Source::Merged(Merge::new(&self.bytes, &summary.chunk_indexes, ids))
            }
            None => {
                let mut all = Vec::new();
                self.scan(|channel, m| {
                    if wanted.as_ref().is_none_or(|w| w.contains(&channel.topic)) {
                        all.push(RawMessage {
                            channel: channel.clone(),
                            sequence: m.sequence,
                            log_time_ns: m.log_time_ns,
                            data: m.data.to_vec(),
                        });
                    }
                    Ok(())
                })?;
                all.sort_by_key(|m| m.log_time_ns);
                Source::Sorted(all.into_iter())
            }
        };
        Ok(RawMessages { reader: self, source })
    }

    /// Records of type `T` on `topic`, in log-time order, with their log times. The channel must carry
    /// `T`'s schema name; a topic the file does not have yields nothing.
    pub fn read<T: Record>(&self, topic: &str) -> Result<Records<'_, T>, LogError> {
        for c in self.channels.values().filter(|c| c.topic == topic) {
            if c.schema_name != T::SCHEMA_NAME {
                return Err(LogError::WrongSchema {
                    path: self.path.clone(),
                    topic: topic.to_string(),
                    found: c.schema_name.clone(),
                    expected: T::SCHEMA_NAME.to_string(),
                });
            }
        }
        Ok(Records {
            raw: self.raw_messages(Some(&[topic]))?,
            _type: PhantomData,
        })
    }

    /// All records of type `T` on `topic`, in log-time order (equal times in file order), decoded in
    /// parallel chunk by chunk on rayon's thread pool. The result does not depend on the number of threads.
    /// Holds the whole topic in memory; [`read`](Self::read) streams instead.
    pub fn read_all<T: Record + Send>(&self, topic: &str) -> Result<Vec<Stamped<T>>, LogError> {
        self.read_all_as::<T, T>(topic, decode::<T>)
    }

    /// As [`read_all`](Self::read_all), with each message of `topic` (whose channel must carry `S`'s
    /// schema name) decoded by `decode_as` into an `O`: a form of the record that keeps only what a stage
    /// needs. `decode_as` must refuse exactly what [`decode`]`::<S>` refuses; its error is (JSON path,
    /// message).
    pub fn read_all_as<S: Record, O: Send>(
        &self,
        topic: &str,
        decode_as: impl Fn(&[u8]) -> Result<O, (String, String)> + Sync,
    ) -> Result<Vec<Stamped<O>>, LogError> {
        self.read_kept_as::<S, O>(topic, |data| decode_as(data).map(Some))
    }

    /// As [`read_all_as`](Self::read_all_as), keeping only the messages that `decode_as` gives `Some` for:
    /// memory is held for the kept records only, chunk by chunk.
    pub fn read_kept_as<S: Record, O: Send>(
        &self,
        topic: &str,
        decode_as: impl Fn(&[u8]) -> Result<Option<O>, (String, String)> + Sync,
    ) -> Result<Vec<Stamped<O>>, LogError> {
        use rayon::prelude::*;
        let decode_error = |log_time_ns, sequence, (json_path, message)| LogError::Decode {
            path: self.path.clone(),
            topic: topic.to_string(),
            log_time_ns,
            sequence,
            json_path,
            message,
        };
        let Some(summary) = self.summary.as_ref().filter(|s| !s.chunk_indexes.is_empty()) else {
            return self
                .read::<S>(topic)?
                .raw
                .filter_map(|m| {
                    let kept = m.and_then(|m| {
                        let record = decode_as(&m.data).map_err(|e| decode_error(m.log_time_ns, m.sequence, e))?;
                        Ok(record.map(|record| Stamped {
                            log_time_ns: m.log_time_ns,
                            record,
                        }))
                    });
                    if let Some(p) = &self.progress {
                        p(1);
                    }
                    kept.transpose()
                })
                .collect();
        };
        self.read::<S>(topic)?; // checks the schema name
        let ids: BTreeSet<u16> = self
            .channels
            .values()
            .filter(|c| c.topic == topic)
            .map(|c| c.id)
            .collect();
        let chunks: Vec<_> = summary
            .chunk_indexes
            .iter()
            // A chunk without message indexes may hold any channel.
            .filter(|ci| {
                ci.message_index_offsets.is_empty() || ci.message_index_offsets.keys().any(|id| ids.contains(id))
            })
            .collect();
        let decoded: Vec<Result<Vec<Stamped<O>>, LogError>> = chunks
            .par_iter()
            .map(|ci| {
                let mut out = Vec::new();
                let mut decoded = 0u64;
                let mut decode_one = |m: chunk::ChunkMessage<'_>, out: &mut Vec<Stamped<O>>| {
                    decoded += 1;
                    if let Some(record) = decode_as(m.data).map_err(|e| decode_error(m.log_time_ns, m.sequence, e))? {
                        out.push(Stamped {
                            log_time_ns: m.log_time_ns,
                            record,
                        });
                    }
                    Ok::<(), LogError>(())
                };
                let start = usize::try_from(ci.chunk_start_offset).ok();
                let end = start.and_then(|s| s.checked_add(usize::try_from(ci.chunk_length).ok()?));
                let record =
                    start
                        .zip(end)
                        .and_then(|(s, e)| self.bytes.get(s..e))
                        .ok_or_else(|| LogError::Corrupt {
                            path: self.path.clone(),
                            detail: format!(
                                "chunk index points past the end of the file (offset {})",
                                ci.chunk_start_offset
                            ),
                        })?;
                chunk::for_each_message(record, &ids, |m| decode_one(m, &mut out)).map_err(|detail| {
                    LogError::Corrupt {
                        path: self.path.clone(),
                        detail: format!("chunk at offset {}: {detail}", ci.chunk_start_offset),
                    }
                })??;
                if let Some(p) = &self.progress {
                    p(decoded);
                }
                Ok(out)
            })
            .collect();
        let total = decoded.iter().map(|c| c.as_ref().map_or(0, Vec::len)).sum();
        let mut all = Vec::with_capacity(total);
        for chunk in decoded {
            all.extend(chunk?);
        }
        // Chunks are in file order and messages in chunk order, so a stable sort gives file order for ties;
        // on data written in time order it is a linear pass.
        all.sort_by_key(|s| s.log_time_ns);
        Ok(all)
    }

    fn channel(&self, id: u16) -> Result<Arc<ChannelInfo>, LogError> {
        self.channels.get(&id).cloned().ok_or_else(|| LogError::Corrupt {
            path: self.path.clone(),
            detail: format!("a message refers to channel {id}, which the file does not define"),
        })
    }
}

enum Source<'a> {
    Merged(Merge<'a>),
    Sorted(std::vec::IntoIter<RawMessage>),
}

/// Iterator over undecoded messages, from [`LogReader::raw_messages`].
pub struct RawMessages<'a> {
    reader: &'a LogReader,
    source: Source<'a>,
}

/// A message as [`RawMessages::next_with`] hands it out, without copying its bytes.
struct Borrowed<'m> {
    channel: &'m Arc<ChannelInfo>,
    sequence: u32,
    log_time_ns: u64,
    data: &'m [u8],
}

impl RawMessages<'_> {
    /// The next message, handed to `f` without copying.
    fn next_with<R>(&mut self, f: impl FnOnce(Borrowed<'_>) -> R) -> Option<Result<R, LogError>> {
        let reader = self.reader;
        match &mut self.source {
            Source::Sorted(it) => it.next().map(|m| {
                Ok(f(Borrowed {
                    channel: &m.channel,
                    sequence: m.sequence,
                    log_time_ns: m.log_time_ns,
                    data: &m.data,
                }))
            }),
            Source::Merged(merge) => Some(match merge.next()? {
                Err(detail) => Err(LogError::Corrupt {
                    path: reader.path.clone(),
                    detail,
                }),
                Ok(m) => reader.channel(m.channel_id).map(|channel| {
                    f(Borrowed {
                        channel: &channel,
                        sequence: m.sequence,
                        log_time_ns: m.log_time_ns,
                        data: m.data,
                    })
                }),
            }),
        }
    }
}

impl Iterator for RawMessages<'_> {
    type Item = Result<RawMessage, LogError>;

    fn next(&mut self) -> Option<Self::Item> {
        self.next_with(|m| RawMessage {
            channel: m.channel.clone(),
            sequence: m.sequence,
            log_time_ns: m.log_time_ns,
            data: m.data.to_vec(),
        })
    }
}

/// A decoded record with its log time.
#[derive(Clone, Debug, PartialEq)]
pub struct Stamped<T> {
    pub log_time_ns: u64,
    pub record: T,
}

/// Iterator over typed records, from [`LogReader::read`].
pub struct Records<'a, T> {
    raw: RawMessages<'a>,
    _type: PhantomData<fn() -> T>,
}

impl<T: Record> Iterator for Records<'_, T> {
    type Item = Result<Stamped<T>, LogError>;

    fn next(&mut self) -> Option<Self::Item> {
        let path = &self.raw.reader.path;
        let decoded = self.raw.next_with(|m| {
            decode::<T>(m.data)
                .map(|record| Stamped {
                    log_time_ns: m.log_time_ns,
                    record,
                })
                .map_err(|(json_path, message)| LogError::Decode {
                    path: path.clone(),
                    topic: m.channel.topic.clone(),
                    log_time_ns: m.log_time_ns,
                    sequence: m.sequence,
                    json_path,
                    message,
                })
        });
        decoded.map(|r| r.and_then(|inner| inner))
    }
}

/// Decodes JSON bytes as `T`. The fast path is plain serde_json; only on failure is the message decoded
/// again to find the JSON path of the error.
pub fn decode<T: serde::de::DeserializeOwned>(data: &[u8]) -> Result<T, (String, String)> {
    match serde_json::from_slice(data) {
        Ok(v) => Ok(v),
        Err(_) => {
            let mut de = serde_json::Deserializer::from_slice(data);
            match serde_path_to_error::deserialize::<_, T>(&mut de) {
                Ok(v) => Ok(v),
                Err(e) => {
                    let path = e.path().to_string();
                    Err((
                        if path.is_empty() || path == "." {
                            "/".into()
                        } else {
                            path
                        },
                        e.into_inner().to_string(),
                    ))
                }
            }
        }
    }
}

/// The summary's indexes and statistics, without its channels and schemas.
fn indexes_only(bytes: &[u8], summary: Range<usize>, path: &Path) -> Result<mcap::Summary, LogError> {
    use mcap::records::Record as R;
    let mut out = mcap::Summary::default();
    for rec in layout::records(bytes, summary) {
        let rec = rec.map_err(|detail| LogError::Corrupt {
            path: path.to_path_buf(),
            detail,
        })?;
        match mcap::parse_record(rec.opcode, rec.body).map_err(|e| classify(path, e))? {
            R::Statistics(s) => out.stats = Some(s),
            R::ChunkIndex(c) => out.chunk_indexes.push(c),
            R::AttachmentIndex(a) => out.attachment_indexes.push(a),
            R::MetadataIndex(m) => out.metadata_indexes.push(m),
            _ => {}
        }
    }
    Ok(out)
}

fn channel_info(c: &mcap::Channel<'_>) -> ChannelInfo {
    let (schema_name, schema_encoding, schema_data) = match &c.schema {
        Some(s) => (s.name.clone(), s.encoding.clone(), Arc::from(&s.data[..])),
        None => (String::new(), String::new(), Arc::from(&[][..])),
    };
    ChannelInfo {
        id: c.id,
        topic: c.topic.clone(),
        schema_name,
        schema_encoding,
        schema_data,
        message_encoding: c.message_encoding.clone(),
    }
}

/// Maps an mcap error to truncated or corrupt, with mcap's own words.
fn classify(path: &Path, e: mcap::McapError) -> LogError {
    use mcap::McapError as E;
    let path = path.to_path_buf();
    match e {
        E::UnexpectedEof | E::BadFooter => LogError::Truncated {
            path,
            detail: e.to_string(),
        },
        E::BadMagic => LogError::NotMcap { path },
        E::Parse(ref inner) => LogError::Corrupt {
            path,
            detail: format!("record parse failed: {inner}"),
        },
        other => LogError::Corrupt {
            path,
            detail: other.to_string(),
        },
    }
}
