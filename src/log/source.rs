//! Where a reader's bytes are: in memory, or in a file read a piece at a time by positioned reads, so that a
//! reader of a file holds what it is decoding, never the file.
//!
//! Walks front to back (the layout check, the linear scan, the digest) go through [`Sequential`], which reads
//! the file in blocks; the indexed reads (a chunk, a metadata record, an index's target) read just their range.
//! No memory map: its pages would count in the job's resident memory as they are touched.

use std::borrow::Cow;
use std::io;
use std::ops::Range;
use std::os::unix::fs::FileExt;

/// What reading a file's bytes found: damage in them (described), or a failed read.
#[derive(Debug)]
pub(crate) enum Fault {
    Corrupt(String),
    Io(io::Error),
}

impl From<String> for Fault {
    fn from(detail: String) -> Self {
        Fault::Corrupt(detail)
    }
}

impl From<&str> for Fault {
    fn from(detail: &str) -> Self {
        Fault::Corrupt(detail.to_string())
    }
}

impl From<io::Error> for Fault {
    fn from(e: io::Error) -> Self {
        Fault::Io(e)
    }
}

/// The bytes of an MCAP file.
pub(crate) enum Source {
    Memory(Vec<u8>),
    /// A regular file and its length when it was opened.
    File {
        file: std::fs::File,
        len: usize,
    },
}

/// Bytes a walk reads at a time: a few chunks' worth, so that small records cost no read each.
const BLOCK: usize = 1 << 20;

impl Source {
    pub(crate) fn len(&self) -> usize {
        match self {
            Source::Memory(bytes) => bytes.len(),
            Source::File { len, .. } => *len,
        }
    }

    /// The bytes of `range`, which must lie within the file: borrowed from memory, or read.
    pub(crate) fn read(&self, range: Range<usize>) -> io::Result<Cow<'_, [u8]>> {
        match self {
            Source::Memory(bytes) => bytes.get(range).map(Cow::Borrowed).ok_or_else(past_the_end),
            Source::File { .. } => {
                let mut buffer = Vec::new();
                self.read_into(range, &mut buffer)?;
                Ok(Cow::Owned(buffer))
            }
        }
    }

    /// Reads `range` of a file into `buffer` (its old contents dropped, its capacity reused).
    fn read_into(&self, range: Range<usize>, buffer: &mut Vec<u8>) -> io::Result<()> {
        let Source::File { file, len } = self else {
            unreachable!("only a file is read into a buffer")
        };
        if range.start > range.end || range.end > *len {
            return Err(past_the_end());
        }
        buffer.clear();
        buffer.try_reserve_exact(range.len()).map_err(|_| {
            io::Error::new(
                io::ErrorKind::OutOfMemory,
                format!("cannot hold {} bytes of the file", range.len()),
            )
        })?;
        buffer.resize(range.len(), 0);
        file.read_exact_at(buffer, range.start as u64)
            .map_err(|e| match e.kind() {
                io::ErrorKind::UnexpectedEof => io::Error::new(
                    e.kind(),
                    format!("the file is shorter than the {len} bytes it had when opened"),
                ),
                _ => e,
            })
    }

    /// A reader of this source front to back, for requests ending at or before `end`.
    pub(crate) fn sequential(&self, end: usize) -> Sequential<'_> {
        Sequential {
            source: self,
            end,
            block: take_buffer(),
            block_at: 0,
        }
    }

    /// Calls `f` with the bytes of `range` (within the file): in place in memory, or read into this thread's
    /// buffer, which outlives the call (see [`take_buffer`]).
    pub(crate) fn with_bytes<R>(&self, range: Range<usize>, f: impl FnOnce(&[u8]) -> R) -> io::Result<R> {
        if let Source::Memory(bytes) = self {
            return Ok(f(bytes.get(range).ok_or_else(past_the_end)?));
        }
        let mut buffer = take_buffer();
        let read = self.read_into(range, &mut buffer);
        let out = read.map(|()| f(&buffer));
        give_back(buffer);
        out
    }

    /// The lower-case hex SHA-256 of the whole file, read a block at a time.
    pub(crate) fn sha256_hex(&self) -> io::Result<String> {
        use sha2::{Digest, Sha256};
        let mut hasher = Sha256::new();
        let len = self.len();
        let mut reader = self.sequential(len);
        let mut at = 0;
        while at < len {
            let end = len.min(at + BLOCK);
            hasher.update(reader.get(at..end)?);
            at = end;
        }
        Ok(hasher.finalize().iter().map(|b| format!("{b:02x}")).collect())
    }
}

thread_local! {
    static BUFFER: std::cell::Cell<Vec<u8>> = const { std::cell::Cell::new(Vec::new()) };
}

/// This thread's read buffer, taken (a fresh one if it is out, as when walks nest). Reads go into buffers
/// kept from read to read, not freed: glibc raises its threshold for serving allocations from fresh pages to
/// the size of a large block freed, after which a stage's large temporary vectors come from the heap and are
/// not given back (freeing a 1 MiB block at open raised `argus tracklets`' peak on a shard from 230 to 311 MB).
fn take_buffer() -> Vec<u8> {
    let mut buffer = BUFFER.with(std::cell::Cell::take);
    buffer.clear();
    buffer
}

/// Gives a buffer from [`take_buffer`] back to this thread, unless it grew past what is worth keeping.
fn give_back(buffer: Vec<u8>) {
    const KEPT: usize = 64 << 20;
    if buffer.capacity() <= KEPT {
        BUFFER.with(|b| b.set(buffer));
    }
}

fn past_the_end() -> io::Error {
    io::Error::new(io::ErrorKind::UnexpectedEof, "a read past the end of the file")
}

/// Serves ranges of a source from a block in hand, reading the next block (at least [`BLOCK`] bytes from the
/// start of a range it does not hold, up to its end) when a range is not in it. Memory is served in place.
pub(crate) struct Sequential<'a> {
    source: &'a Source,
    /// No block reaches past this offset.
    end: usize,
    block: Vec<u8>,
    block_at: usize,
}

impl Drop for Sequential<'_> {
    fn drop(&mut self) {
        give_back(std::mem::take(&mut self.block));
    }
}

impl Sequential<'_> {
    pub(crate) fn get(&mut self, range: Range<usize>) -> io::Result<&[u8]> {
        if let Source::Memory(bytes) = self.source {
            return bytes.get(range).ok_or_else(past_the_end);
        }
        if range.start > range.end {
            return Err(past_the_end());
        }
        let held = self.block_at..self.block_at + self.block.len();
        if !(held.start <= range.start && range.end <= held.end) {
            let until = range.end.max(self.end.min(range.start.saturating_add(BLOCK)));
            self.source.read_into(range.start..until, &mut self.block)?;
            self.block_at = range.start;
        }
        Ok(&self.block[range.start - self.block_at..range.end - self.block_at])
    }
}
