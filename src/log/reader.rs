//! The MCAP reader: chosen topics in log-time order, decoded into typed records.
//!
//! A file is never read into memory whole: opening it reads it front to back once for its layout and CRCs
//! (`layout::check`) and keeps its summary; messages are then read a chunk at a time from where the chunk
//! index says (positioned reads), so a reader holds the chunks it is decoding and what it hands out, not the
//! file. Files with a chunk index (all that argus writes) are streamed in log-time order by [`Merge`]; others
//! are scanned front to back and sorted (stably, so messages with equal log times keep their file order).
//! [`LogReader::verify`] is the strict pass of the inspection commands: every record parsed, every chunk's
//! CRC checked. [`LogReader::from_bytes`] reads bytes already in memory the same way.

use crate::log::chunk;
use crate::log::error::LogError;
use crate::log::layout::{self, MAGIC};
use crate::log::merge::{self, Merge};
use crate::log::provenance::{Provenance, METADATA_NAME};
use crate::log::record::Record;
use crate::log::source::{Fault, Source};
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
    source: Source,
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
    /// Opens `path` and reads its summary. Fails on a missing file, a file that is not MCAP, a file cut short
    /// (no footer and closing magic), and a corrupt one: a length, count or offset that does not fit in what
    /// remains, a record that does not fit its kind, or a CRC of the data section or summary that does not
    /// match. A regular file is read a piece at a time, never whole; anything else (a pipe) is read whole.
    pub fn open(path: &Path) -> Result<Self, LogError> {
        let io = |source| LogError::Io {
            path: path.to_path_buf(),
            source,
        };
        let file = std::fs::File::open(path).map_err(io)?;
        let metadata = file.metadata().map_err(io)?;
        if !metadata.is_file() {
            return Self::from_bytes(path, std::fs::read(path).map_err(io)?);
        }
        let len = usize::try_from(metadata.len()).map_err(|_| {
            io(std::io::Error::new(
                std::io::ErrorKind::Unsupported,
                "the file is larger than this machine can address",
            ))
        })?;
        Self::from_source(path, Source::File { file, len })
    }

    /// As [`open`](Self::open), for bytes already in memory; `path` is the name used in errors.
    pub fn from_bytes(path: &Path, bytes: Vec<u8>) -> Result<Self, LogError> {
        Self::from_source(path, Source::Memory(bytes))
    }

    fn from_source(path: &Path, source: Source) -> Result<Self, LogError> {
        let named = |f| fault(path, f);
        let len = source.len();
        let magic = |at: usize| -> Result<bool, LogError> {
            Ok(&source.read(at..at + MAGIC.len()).map_err(|e| named(e.into()))?[..] == MAGIC)
        };
        if len < MAGIC.len() || !magic(0)? {
            return Err(LogError::NotMcap {
                path: path.to_path_buf(),
            });
        }
        if len < 2 * MAGIC.len() || !magic(len - MAGIC.len())? {
            return Err(LogError::Truncated {
                path: path.to_path_buf(),
                detail: format!("{len} bytes, no closing magic"),
            });
        }
        let sections = layout::check(&source).map_err(named)?;
        let data = sections.data;
        let summary = match read_summary(&source).map_err(|e| named(e.into()))? {
            // A summary may repeat channels without their schemas (the schemas are in the data section):
            // its indexes and statistics still hold, and the channels come from the data section.
            Err(mcap::McapError::UnknownSchema(..)) => Some(indexes_only(&source, sections.summary, path)?),
            other => other.map_err(|e| classify(path, e))?,
        };
        let mut reader = LogReader {
            path: path.to_path_buf(),
            source,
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

    /// The lower-case hex SHA-256 of the file's bytes (its content digest in a provenance), read a block at a
    /// time.
    pub fn sha256_hex(&self) -> Result<String, LogError> {
        self.source.sha256_hex().map_err(|e| fault(&self.path, e.into()))
    }

    /// Damage or a failed read of this file, as the error that names it.
    fn fault(&self, f: Fault) -> LogError {
        fault(&self.path, f)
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
        chunk::for_each_record(
            &self.source,
            self.data.clone(),
            |f| self.fault(f),
            |rec, chunk_at| {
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
            },
        )?;
        Ok(channels)
    }

    /// Every metadata record, by name (a later record of the same name wins).
    pub fn metadata(&self) -> Result<BTreeMap<String, BTreeMap<String, String>>, LogError> {
        let mut out = BTreeMap::new();
        match &self.summary {
            Some(s) if !s.metadata_indexes.is_empty() => {
                for index in &s.metadata_indexes {
                    let m = self.metadata_at(index)?;
                    out.insert(m.name, m.metadata);
                }
            }
            _ => {
                chunk::for_each_record(
                    &self.source,
                    self.data.clone(),
                    |f| self.fault(f),
                    |rec, _| {
                        if rec.opcode == layout::OP_METADATA {
                            if let mcap::records::Record::Metadata(m) =
                                mcap::parse_record(rec.opcode, rec.body).map_err(|e| classify(&self.path, e))?
                            {
                                out.insert(m.name, m.metadata);
                            }
                        }
                        Ok(())
                    },
                )?;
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
        layout::walk(
            &self.source,
            self.data.clone(),
            |f| self.fault(f),
            |rec, _| {
                if rec.opcode != layout::OP_ATTACHMENT {
                    return Ok(true);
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
                Ok(true)
            },
        )?;
        Ok(out)
    }

    /// The metadata record that `index` points at, read where it is.
    fn metadata_at(&self, index: &mcap::records::MetadataIndex) -> Result<mcap::records::Metadata, LogError> {
        let bad_index = || classify(&self.path, mcap::McapError::BadIndex);
        let start = usize::try_from(index.offset).map_err(|_| bad_index())?;
        let end = index
            .offset
            .checked_add(index.length)
            .and_then(|e| usize::try_from(e).ok())
            .filter(|&e| e <= self.source.len() && start <= e)
            .ok_or_else(bad_index)?;
        let record = self.source.read(start..end).map_err(|e| self.fault(e.into()))?;
        // mcap reads it as it would in the whole file: the record alone, at offset 0.
        let local = mcap::records::MetadataIndex {
            offset: 0,
            ..index.clone()
        };
        mcap::read::metadata(&record, &local).map_err(|e| classify(&self.path, e))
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
        let stream = match indexed {
            Some(summary) => {
                let ids = wanted.as_ref().map(|w| {
                    self.channels
                        .values()
                        .filter(|c| w.contains(&c.topic))
                        .map(|c| c.id)
                        .collect()
                });
                Stream::Merged(Merge::new(&self.source, &summary.chunk_indexes, ids))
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
                Stream::Sorted(all.into_iter())
            }
        };
        Ok(RawMessages { reader: self, stream })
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
                let mut messages = 0u64;
                let mut decode_one = |m: chunk::ChunkMessage<'_>, out: &mut Vec<Stamped<O>>| {
                    messages += 1;
                    if let Some(record) = decode_as(m.data).map_err(|e| decode_error(m.log_time_ns, m.sequence, e))? {
                        out.push(Stamped {
                            log_time_ns: m.log_time_ns,
                            record,
                        });
                    }
                    Ok::<(), LogError>(())
                };
                let decoded = merge::with_chunk_record(&self.source, ci, |record| {
                    chunk::for_each_message(record, &ids, |m| decode_one(m, &mut out))
                })
                .map_err(|f| match f {
                    Fault::Corrupt(_) => LogError::Corrupt {
                        path: self.path.clone(),
                        detail: format!(
                            "chunk index points past the end of the file (offset {})",
                            ci.chunk_start_offset
                        ),
                    },
                    io => self.fault(io),
                })?;
                decoded.map_err(|detail| LogError::Corrupt {
                    path: self.path.clone(),
                    detail: format!("chunk at offset {}: {detail}", ci.chunk_start_offset),
                })??;
                if let Some(p) = &self.progress {
                    p(messages);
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

enum Stream<'a> {
    Merged(Merge<'a>),
    Sorted(std::vec::IntoIter<RawMessage>),
}

/// Iterator over undecoded messages, from [`LogReader::raw_messages`].
pub struct RawMessages<'a> {
    reader: &'a LogReader,
    stream: Stream<'a>,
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
        match &mut self.stream {
            Stream::Sorted(it) => it.next().map(|m| {
                Ok(f(Borrowed {
                    channel: &m.channel,
                    sequence: m.sequence,
                    log_time_ns: m.log_time_ns,
                    data: &m.data,
                }))
            }),
            Stream::Merged(merge) => Some(match merge.next()? {
                Err(f) => Err(reader.fault(f)),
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

impl<T: Record> Records<'_, T> {
    /// The next message, decoded if `wanted` says so of its bytes (`Ok(None)` when it does not: the message
    /// is passed over undecoded, so what its record would refuse is not seen).
    pub fn next_if(&mut self, wanted: impl FnOnce(&[u8]) -> bool) -> Option<Result<Option<Stamped<T>>, LogError>> {
        let path = &self.raw.reader.path;
        let decoded = self.raw.next_with(|m| {
            if !wanted(m.data) {
                return Ok(None);
            }
            decode::<T>(m.data)
                .map(|record| {
                    Some(Stamped {
                        log_time_ns: m.log_time_ns,
                        record,
                    })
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

impl<T: Record> Iterator for Records<'_, T> {
    type Item = Result<Stamped<T>, LogError>;

    fn next(&mut self) -> Option<Self::Item> {
        self.next_if(|_| true)
            .map(|r| r.map(|kept| kept.expect("every message is wanted")))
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
fn indexes_only(source: &Source, summary: Range<usize>, path: &Path) -> Result<mcap::Summary, LogError> {
    use mcap::records::Record as R;
    let mut out = mcap::Summary::default();
    let parsed = source.with_bytes(summary.clone(), |bytes| {
        for rec in layout::records_from(bytes, 0..bytes.len(), summary.start) {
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
        Ok(())
    });
    parsed.map_err(|e| fault(path, e.into()))??;
    Ok(out)
}

/// The summary as mcap reads it (`mcap::Summary::read`, which wants the whole file in memory), its reads
/// and seeks served by `source`. The outer error is a failed read.
fn read_summary(source: &Source) -> std::io::Result<mcap::McapResult<Option<mcap::Summary>>> {
    use mcap::sans_io::{SummaryReadEvent, SummaryReader, SummaryReaderOptions};
    let len = source.len() as u64;
    let mut reader = SummaryReader::new_with_options(SummaryReaderOptions::default().with_file_size(len));
    let mut at: u64 = 0;
    while let Some(event) = reader.next_event() {
        match event {
            Err(e) => return Ok(Err(e)),
            Ok(SummaryReadEvent::ReadRequest(n)) => {
                let start = at.min(len) as usize;
                let end = at.saturating_add(n as u64).min(len) as usize;
                let read = source.with_bytes(start..end, |bytes| {
                    reader.insert(n)[..bytes.len()].copy_from_slice(bytes);
                    bytes.len()
                })?;
                at += read as u64;
                reader.notify_read(read);
            }
            Ok(SummaryReadEvent::SeekRequest(to)) => {
                // As a cursor over the file seeks: before the start is an error, past the end is allowed.
                let target = match to {
                    std::io::SeekFrom::Start(n) => Some(n),
                    std::io::SeekFrom::End(d) => len.checked_add_signed(d),
                    std::io::SeekFrom::Current(d) => at.checked_add_signed(d),
                };
                let Some(target) = target else {
                    return Err(std::io::Error::new(
                        std::io::ErrorKind::InvalidInput,
                        "invalid seek to a negative or overflowing position",
                    ));
                };
                at = target;
                reader.notify_seeked(at);
            }
        }
    }
    Ok(Ok(reader.finish()))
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

/// Damage in `path` (corrupt) or a failed read of it, as the error that names it.
fn fault(path: &Path, f: Fault) -> LogError {
    match f {
        Fault::Corrupt(detail) => LogError::Corrupt {
            path: path.to_path_buf(),
            detail,
        },
        Fault::Io(source) => LogError::Io {
            path: path.to_path_buf(),
            source,
        },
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
