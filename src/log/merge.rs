//! The messages of a file with a chunk index, streamed in log-time order, equal times in file order.
//!
//! Chunks open in order of their first log time; a chunk opens before any message is handed out that it
//! could precede (an earlier one, or one at the same time of a later chunk), and pending messages are
//! ordered by (log time, the chunk's offset, the message's offset in it). mcap's indexed reader hands out a message before a chunk
//! that starts at the same time, so on chunks that overlap in time equal times came out in the order their
//! chunks were opened. A chunk's decompressed records are freed once its last message has been handed out.

use crate::log::chunk;
use crate::log::layout::{self, Cursor, OP_CHUNK, OP_MESSAGE};
use crate::log::source::{Fault, Source};
use mcap::records::ChunkIndex;
use std::cmp::Reverse;
use std::collections::{BTreeSet, BinaryHeap};

pub(crate) struct Merge<'a> {
    /// The file, whose chunks are read as they open.
    source: &'a Source,
    /// Chunks by (first log time, offset); `next` is the first one not opened.
    chunks: Vec<&'a ChunkIndex>,
    next: usize,
    /// Only messages of these channels (`None`: all).
    wanted: Option<BTreeSet<u16>>,
    /// Open chunks' records and how many of their messages are pending, by slot.
    open: Vec<Option<(Vec<u8>, usize)>>,
    /// (log time, chunk offset, message offset in the chunk, slot) of every pending message.
    pending: BinaryHeap<Reverse<(u64, u64, usize, usize)>>,
    /// The slot of the message handed out last, freed on the next call when it has no message left.
    last: Option<usize>,
}

impl<'a> Merge<'a> {
    pub(crate) fn new(source: &'a Source, indexes: &'a [ChunkIndex], wanted: Option<BTreeSet<u16>>) -> Self {
        let mut chunks: Vec<&ChunkIndex> = indexes
            .iter()
            .filter(|ci| match &wanted {
                // A chunk without message indexes may hold any channel.
                Some(w) => {
                    ci.message_index_offsets.is_empty() || ci.message_index_offsets.keys().any(|id| w.contains(id))
                }
                None => true,
            })
            .collect();
        chunks.sort_by_key(|ci| (ci.message_start_time, ci.chunk_start_offset));
        Merge {
            source,
            chunks,
            next: 0,
            wanted,
            open: Vec::new(),
            pending: BinaryHeap::new(),
            last: None,
        }
    }

    /// The next message; the error says what is wrong with which chunk, or that reading it failed.
    pub(crate) fn next(&mut self) -> Option<Result<layout::Message<'_>, Fault>> {
        if let Some(slot) = self.last.take() {
            if self.open[slot].as_ref().is_some_and(|(_, left)| *left == 0) {
                self.open[slot] = None;
            }
        }
        while let Some(&ci) = self.chunks.get(self.next) {
            // Due when one of its messages could come before the next pending one: earlier, or at the same
            // time from an earlier chunk (equal times go in chunk order). So a file whose messages share one
            // time (score's links, all at 0) is read a chunk at a time, not opened whole.
            let due = self
                .pending
                .peek()
                .is_none_or(|Reverse((t, offset, ..))| (ci.message_start_time, ci.chunk_start_offset) < (*t, *offset));
            if !due {
                break;
            }
            self.next += 1;
            if let Err(fault) = self.open_chunk(ci) {
                self.chunks.clear();
                self.pending.clear();
                return Some(Err(match fault {
                    Fault::Corrupt(detail) => {
                        Fault::Corrupt(format!("chunk at offset {}: {detail}", ci.chunk_start_offset))
                    }
                    io => io,
                }));
            }
        }
        let Reverse((_, _, at, slot)) = self.pending.pop()?;
        let (records, left) = self.open[slot].as_mut().expect("a pending message's chunk is open");
        *left -= 1;
        self.last = Some(slot);
        let record = layout::records(records, at..records.len())
            .next()
            .expect("a pending message was read from this offset");
        Some(record.and_then(|r| layout::message(r.body)).map_err(Fault::Corrupt))
    }

    fn open_chunk(&mut self, ci: &ChunkIndex) -> Result<(), Fault> {
        let records = with_chunk_record(self.source, ci, |record| {
            let mut c = Cursor { bytes: record };
            let op = c.take(1, "the opcode")?[0];
            if op != OP_CHUNK {
                return Err(format!("the chunk index points at a record of opcode {op:#04x}"));
            }
            let header = layout::chunk(c.bytes64("the chunk body")?)?;
            chunk::with_records(&header, <[u8]>::to_vec)
        })??;
        let slot = self.open.iter().position(Option::is_none).unwrap_or(self.open.len());
        let mut count = 0;
        for rec in layout::records(&records, 0..records.len()) {
            let rec = rec.map_err(|e| format!("{e} of the chunk's records"))?;
            if rec.opcode != OP_MESSAGE {
                continue;
            }
            let m = layout::message(rec.body)?;
            if self.wanted.as_ref().is_none_or(|w| w.contains(&m.channel_id)) {
                self.pending
                    .push(Reverse((m.log_time_ns, ci.chunk_start_offset, rec.offset, slot)));
                count += 1;
            }
        }
        if count > 0 {
            if slot == self.open.len() {
                self.open.push(None);
            }
            self.open[slot] = Some((records, count));
        }
        Ok(())
    }
}

/// Calls `f` with the bytes of the chunk record that `ci` points at, read from the file.
pub(crate) fn with_chunk_record<R>(source: &Source, ci: &ChunkIndex, f: impl FnOnce(&[u8]) -> R) -> Result<R, Fault> {
    let start = usize::try_from(ci.chunk_start_offset).ok();
    let end = start.and_then(|s| s.checked_add(usize::try_from(ci.chunk_length).ok()?));
    match start.zip(end).filter(|&(s, e)| s <= e && e <= source.len()) {
        Some((s, e)) => Ok(source.with_bytes(s..e, f)?),
        None => Err("the chunk index points past the end of the file".into()),
    }
}
