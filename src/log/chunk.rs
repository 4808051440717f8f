//! Fast decoding of one MCAP chunk straight from the file's bytes: one bulk decompression into a buffer of the
//! size the chunk declares, a CRC check, then the message records walked in place without copying.
//!
//! This is the inner loop of [`LogReader::read_all`](crate::log::LogReader::read_all); mcap's own chunk
//! stream copies every record and was three times slower here. Only the record layout of the MCAP
//! specification is read (chunk: start, end, uncompressed size, CRC, compression, records; message: channel,
//! sequence, log time, publish time, data); compressions other than zstd and none are left to mcap.

use std::collections::BTreeSet;

const OP_CHUNK: u8 = 0x06;
const OP_MESSAGE: u8 = 0x05;

/// A message inside a decoded chunk.
pub struct ChunkMessage<'a> {
    pub sequence: u32,
    pub log_time_ns: u64,
    pub data: &'a [u8],
}

/// Why a chunk could not be decoded here.
#[derive(Debug)]
pub enum ChunkError {
    /// The chunk uses a compression this decoder leaves to mcap.
    Unsupported,
    /// The chunk is damaged; the text says how.
    Corrupt(String),
}

struct Cursor<'a> {
    bytes: &'a [u8],
}

impl<'a> Cursor<'a> {
    fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8], ChunkError> {
        if self.bytes.len() < n {
            return Err(ChunkError::Corrupt(format!("chunk ends inside {what}")));
        }
        let (head, tail) = self.bytes.split_at(n);
        self.bytes = tail;
        Ok(head)
    }
    fn u64(&mut self, what: &str) -> Result<u64, ChunkError> {
        Ok(u64::from_le_bytes(self.take(8, what)?.try_into().expect("8 bytes")))
    }
    fn u32(&mut self, what: &str) -> Result<u32, ChunkError> {
        Ok(u32::from_le_bytes(self.take(4, what)?.try_into().expect("4 bytes")))
    }
    fn u16(&mut self, what: &str) -> Result<u16, ChunkError> {
        Ok(u16::from_le_bytes(self.take(2, what)?.try_into().expect("2 bytes")))
    }
    fn len(&mut self, what: &str) -> Result<usize, ChunkError> {
        let n = self.u64(what)?;
        usize::try_from(n).map_err(|_| ChunkError::Corrupt(format!("{what} of {n} bytes")))
    }
}

/// Decodes the chunk record at `record` (opcode, length, body) and calls `f` for each message on a channel in
/// `wanted`, in chunk order.
pub fn for_each_message<E>(
    record: &[u8],
    wanted: &BTreeSet<u16>,
    f: impl FnMut(ChunkMessage<'_>) -> Result<(), E>,
) -> Result<Result<(), E>, ChunkError> {
    let mut c = Cursor { bytes: record };
    let op = c.take(1, "the opcode")?[0];
    if op != OP_CHUNK {
        return Err(ChunkError::Corrupt(format!(
            "the chunk index points at a record of opcode {op:#04x}"
        )));
    }
    let body_len = c.len("the record length")?;
    let mut body = Cursor {
        bytes: c.take(body_len, "the chunk body")?,
    };
    body.u64("the start time")?;
    body.u64("the end time")?;
    let uncompressed_size = body.len("the uncompressed size")?;
    let crc = body.u32("the CRC")?;
    let name_len = body.u32("the compression name")? as usize;
    let compression = String::from_utf8_lossy(body.take(name_len, "the compression name")?).into_owned();
    let compressed_len = body.len("the records length")?;
    let compressed = body.take(compressed_len, "the records")?;

    match compression.as_str() {
        "" => walk(compressed, uncompressed_size, crc, wanted, f),
        "zstd" => DECOMPRESSING.with(|cell| {
            // A chunk's messages are handed out while its buffer is borrowed; `f` never reads another chunk
            // on this thread, but if it did it gets fresh buffers rather than a panic.
            let Ok(mut held) = cell.try_borrow_mut() else {
                let records = zstd::bulk::decompress(compressed, uncompressed_size)
                    .map_err(|e| ChunkError::Corrupt(format!("zstd: {e}")))?;
                return walk(&records, uncompressed_size, crc, wanted, f);
            };
            let Decompressing { context, buffer } = &mut *held;
            if context.is_none() {
                *context =
                    Some(zstd::bulk::Decompressor::new().map_err(|e| ChunkError::Corrupt(format!("zstd: {e}")))?);
            }
            let context = context.as_mut().expect("just made");
            buffer.clear();
            buffer
                .try_reserve(uncompressed_size)
                .map_err(|_| ChunkError::Corrupt(format!("uncompressed size of {uncompressed_size} bytes")))?;
            context
                .decompress_to_buffer(compressed, buffer)
                .map_err(|e| ChunkError::Corrupt(format!("zstd: {e}")))?;
            walk(buffer, uncompressed_size, crc, wanted, f)
        }),
        _ => Err(ChunkError::Unsupported),
    }
}

/// A thread's zstd context and output buffer, reused from chunk to chunk: a fresh half-megabyte buffer per
/// chunk costs its page faults and zeroing, more than the decompression itself on large files.
#[derive(Default)]
struct Decompressing {
    context: Option<zstd::bulk::Decompressor<'static>>,
    buffer: Vec<u8>,
}

thread_local! {
    static DECOMPRESSING: std::cell::RefCell<Decompressing> = std::cell::RefCell::default();
}

/// Checks a chunk's decompressed records against its header and calls `f` for each wanted message.
fn walk<E>(
    records: &[u8],
    uncompressed_size: usize,
    crc: u32,
    wanted: &BTreeSet<u16>,
    mut f: impl FnMut(ChunkMessage<'_>) -> Result<(), E>,
) -> Result<Result<(), E>, ChunkError> {
    if records.len() != uncompressed_size {
        return Err(ChunkError::Corrupt(format!(
            "chunk decompresses to {} bytes, its header says {uncompressed_size}",
            records.len()
        )));
    }
    if crc != 0 && crc32fast::hash(records) != crc {
        return Err(ChunkError::Corrupt("chunk CRC mismatch".into()));
    }

    let mut r = Cursor { bytes: records };
    while !r.bytes.is_empty() {
        let op = r.take(1, "a record opcode")?[0];
        let len = r.len("a record length")?;
        let mut rec = Cursor {
            bytes: r.take(len, "a record")?,
        };
        if op != OP_MESSAGE {
            continue;
        }
        let channel_id = rec.u16("a message's channel")?;
        if !wanted.contains(&channel_id) {
            continue;
        }
        let sequence = rec.u32("a message's sequence")?;
        let log_time_ns = rec.u64("a message's log time")?;
        rec.u64("a message's publish time")?;
        if let Err(e) = f(ChunkMessage {
            sequence,
            log_time_ns,
            data: rec.bytes,
        }) {
            return Ok(Err(e));
        }
    }
    Ok(Ok(()))
}
