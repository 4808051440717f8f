//! Fast decoding of one MCAP chunk straight from the file's bytes: one bulk decompression into a buffer of the
//! size the chunk declares (a size [`layout::chunk`] has checked against what its compressed bytes can hold),
//! a CRC check, then the message records walked in place without copying.
//!
//! This is the inner loop of [`LogReader::read_all`](crate::log::LogReader::read_all); mcap's own chunk
//! stream copies every record and was three times slower here. [`for_each_record`] walks the whole data
//! section with its chunks opened (CRC checked before a chunk's records are read), for the strict pass and
//! for files without a chunk index.

use crate::log::layout::{self, Cursor, OP_CHUNK, OP_MESSAGE};
use crate::log::source::{Fault, Source};
use std::collections::BTreeSet;
use std::ops::Range;

/// A message inside a decoded chunk.
pub struct ChunkMessage<'a> {
    pub sequence: u32,
    pub log_time_ns: u64,
    pub data: &'a [u8],
}

/// Decodes the chunk record at `record` (opcode, length, body) and calls `f` for each message on a channel in
/// `wanted`, in chunk order. The outer error says how the chunk is damaged; the inner one is `f`'s.
pub fn for_each_message<E>(
    record: &[u8],
    wanted: &BTreeSet<u16>,
    mut f: impl FnMut(ChunkMessage<'_>) -> Result<(), E>,
) -> Result<Result<(), E>, String> {
    let mut c = Cursor { bytes: record };
    let op = c.take(1, "the opcode")?[0];
    if op != OP_CHUNK {
        return Err(format!("the chunk index points at a record of opcode {op:#04x}"));
    }
    let header = layout::chunk(c.bytes64("the chunk body")?)?;
    with_records(&header, |records| {
        for rec in layout::records(records, 0..records.len()) {
            let rec = rec.map_err(|e| format!("{e} of the chunk's records"))?;
            if rec.opcode != OP_MESSAGE {
                continue;
            }
            let m = layout::message(rec.body)?;
            if !wanted.contains(&m.channel_id) {
                continue;
            }
            if let Err(e) = f(ChunkMessage {
                sequence: m.sequence,
                log_time_ns: m.log_time_ns,
                data: m.data,
            }) {
                return Ok(Err(e));
            }
        }
        Ok(Ok(()))
    })?
}

/// Decompresses a chunk's records, checks their size and CRC against its header, and hands them to `f`.
pub(crate) fn with_records<R>(chunk: &layout::Chunk<'_>, f: impl FnOnce(&[u8]) -> R) -> Result<R, String> {
    let checked = |records: &[u8]| {
        if records.len() != chunk.uncompressed_size {
            return Err(format!(
                "chunk decompresses to {} bytes, its header says {}",
                records.len(),
                chunk.uncompressed_size
            ));
        }
        if chunk.crc != 0 && crc32fast::hash(records) != chunk.crc {
            return Err("chunk CRC mismatch".into());
        }
        Ok(())
    };
    if chunk.compression.is_empty() {
        checked(chunk.compressed)?;
        return Ok(f(chunk.compressed));
    }
    DECOMPRESSING.with(|cell| {
        // A chunk's records are handed out while its buffer is borrowed; `f` never opens another chunk on
        // this thread, but if it did it gets a fresh buffer rather than a panic.
        let mut fresh = Decompressing::default();
        let mut held = cell.try_borrow_mut();
        let Decompressing { context, buffer } = match &mut held {
            Ok(held) => &mut **held,
            Err(_) => &mut fresh,
        };
        buffer.clear();
        buffer
            .try_reserve(chunk.uncompressed_size)
            .map_err(|_| format!("cannot hold the chunk's {} uncompressed bytes", chunk.uncompressed_size))?;
        match chunk.compression {
            "zstd" => {
                if context.is_none() {
                    *context = Some(zstd::bulk::Decompressor::new().map_err(|e| format!("zstd: {e}"))?);
                }
                let context = context.as_mut().expect("just made");
                context
                    .decompress_to_buffer(chunk.compressed, buffer)
                    .map_err(|e| format!("zstd: {e}"))?;
            }
            "lz4" => {
                // An LZ4 frame; reading one byte past the declared size is enough to see that it lies.
                use std::io::Read;
                let limit = chunk.uncompressed_size as u64 + 1;
                lz4::Decoder::new(chunk.compressed)
                    .and_then(|d| d.take(limit).read_to_end(buffer))
                    .map_err(|e| format!("lz4: {e}"))?;
            }
            other => return Err(format!("compression {other:?} is not supported (zstd, lz4 or none)")),
        }
        checked(buffer)?;
        Ok(f(buffer))
    })
}

/// A thread's zstd context and output buffer (LZ4 frames need no context kept), reused from chunk to chunk: a fresh half-megabyte buffer per
/// chunk costs its page faults and zeroing, more than the decompression itself on large files.
#[derive(Default)]
struct Decompressing {
    context: Option<zstd::bulk::Decompressor<'static>>,
    buffer: Vec<u8>,
}

thread_local! {
    static DECOMPRESSING: std::cell::RefCell<Decompressing> = std::cell::RefCell::default();
}

/// Every record of the data section in file order, read front to back, chunks opened in place of chunk
/// records (their CRC checked before their records are read). `f` gets each record and, for one inside a
/// chunk, the chunk's offset. `fault` turns damage or a failed read into `f`'s error type.
pub(crate) fn for_each_record<E>(
    source: &Source,
    data: Range<usize>,
    fault: impl Fn(Fault) -> E,
    mut f: impl FnMut(layout::Rec<'_>, Option<usize>) -> Result<(), E>,
) -> Result<(), E> {
    layout::walk(source, data, &fault, |rec, _| {
        if rec.opcode != OP_CHUNK {
            f(rec, None)?;
            return Ok(true);
        }
        let at = rec.offset;
        let in_chunk = |detail: String| fault(Fault::Corrupt(format!("chunk at offset {at}: {detail}")));
        let header = layout::chunk(rec.body).map_err(in_chunk)?;
        with_records(&header, |records_bytes| {
            for inner in layout::records(records_bytes, 0..records_bytes.len()) {
                f(inner.map_err(in_chunk)?, Some(at))?;
            }
            Ok(())
        })
        .map_err(in_chunk)??;
        Ok(true)
    })
}
