//! The record layout of an MCAP file, checked before anything trusts it: every length, count and offset
//! against what remains of the file, the record or the chunk, and the data section's and summary's CRCs.
//!
//! [`check`] runs when a file is opened, so mcap's parsers only ever see records whose fields fit in their
//! record and indexes that point at records of the right kind; `chunk::for_each_record` walks the data
//! section with its chunks opened. Errors say where: the record's offset in the file (and in its chunk).
//! Both read the file front to back a block at a time ([`walk`]), never whole.

use crate::log::source::{Fault, Sequential, Source};
use std::borrow::Cow;
use std::ops::Range;

pub(crate) const MAGIC: &[u8] = b"\x89MCAP0\r\n";

pub(crate) const OP_HEADER: u8 = 0x01;
const OP_FOOTER: u8 = 0x02;
pub(crate) const OP_SCHEMA: u8 = 0x03;
pub(crate) const OP_CHANNEL: u8 = 0x04;
pub(crate) const OP_MESSAGE: u8 = 0x05;
pub(crate) const OP_CHUNK: u8 = 0x06;
const OP_MESSAGE_INDEX: u8 = 0x07;
const OP_CHUNK_INDEX: u8 = 0x08;
pub(crate) const OP_ATTACHMENT: u8 = 0x09;
const OP_ATTACHMENT_INDEX: u8 = 0x0A;
const OP_STATISTICS: u8 = 0x0B;
pub(crate) const OP_METADATA: u8 = 0x0C;
const OP_METADATA_INDEX: u8 = 0x0D;
const OP_SUMMARY_OFFSET: u8 = 0x0E;
const OP_DATA_END: u8 = 0x0F;

/// Opcode and record length before every record's body.
const RECORD_HEAD: usize = 9;
/// The footer record: head, summary start, summary offset start, summary CRC.
const FOOTER_LEN: usize = RECORD_HEAD + 8 + 8 + 4;

/// zstd's largest expansion: a block of at most 128 KiB from a 3-byte header and one byte (an RLE block).
/// A chunk that claims more than this many bytes per compressed byte cannot be telling the truth.
const ZSTD_MAX_RATIO: usize = 128 * 1024 / 4;
/// LZ4's largest expansion: past its first 19 bytes a match grows by 255 bytes per byte of its length.
const LZ4_MAX_RATIO: usize = 256;

/// Bytes read field by field; every read is checked against what remains.
pub(crate) struct Cursor<'a> {
    pub(crate) bytes: &'a [u8],
}

impl<'a> Cursor<'a> {
    pub(crate) fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8], String> {
        if self.bytes.len() < n {
            return Err(format!("{what} needs {n} bytes, {} remain", self.bytes.len()));
        }
        let (head, tail) = self.bytes.split_at(n);
        self.bytes = tail;
        Ok(head)
    }
    pub(crate) fn u64(&mut self, what: &str) -> Result<u64, String> {
        Ok(u64::from_le_bytes(self.take(8, what)?.try_into().expect("8 bytes")))
    }
    pub(crate) fn u32(&mut self, what: &str) -> Result<u32, String> {
        Ok(u32::from_le_bytes(self.take(4, what)?.try_into().expect("4 bytes")))
    }
    pub(crate) fn u16(&mut self, what: &str) -> Result<u16, String> {
        Ok(u16::from_le_bytes(self.take(2, what)?.try_into().expect("2 bytes")))
    }
    /// A length field, checked against what remains before anything uses it.
    fn len<T: Into<u64>>(&mut self, n: T, what: &str) -> Result<usize, String> {
        let n: u64 = n.into();
        match usize::try_from(n) {
            Ok(n) if n <= self.bytes.len() => Ok(n),
            _ => Err(format!("{what} is {n} bytes long, {} remain", self.bytes.len())),
        }
    }
    fn bytes32(&mut self, what: &str) -> Result<&'a [u8], String> {
        let n = self.u32(what)?;
        let n = self.len(n, what)?;
        self.take(n, what)
    }
    pub(crate) fn bytes64(&mut self, what: &str) -> Result<&'a [u8], String> {
        let n = self.u64(what)?;
        let n = self.len(n, what)?;
        self.take(n, what)
    }
    pub(crate) fn string(&mut self, what: &str) -> Result<&'a str, String> {
        std::str::from_utf8(self.bytes32(what)?).map_err(|_| format!("{what} is not UTF-8"))
    }
    /// A map of strings to strings, its byte length first.
    fn string_map(&mut self, what: &str) -> Result<(), String> {
        let mut map = Cursor {
            bytes: self.bytes32(what)?,
        };
        while !map.bytes.is_empty() {
            map.string(what)?;
            map.string(what)?;
        }
        Ok(())
    }
    /// An array of fixed-size entries, its byte length first.
    fn array(&mut self, entry: usize, what: &str) -> Result<(), String> {
        let n = self.bytes32(what)?.len();
        if n % entry != 0 {
            return Err(format!(
                "{what} is {n} bytes long, not a whole number of {entry}-byte entries"
            ));
        }
        Ok(())
    }
}

/// A chunk record's header and its compressed records.
pub(crate) struct Chunk<'a> {
    pub(crate) uncompressed_size: usize,
    pub(crate) crc: u32,
    pub(crate) compression: &'a str,
    pub(crate) compressed: &'a [u8],
}

/// Parses a chunk record's body, refusing an uncompressed size that its compressed bytes cannot hold and
/// compressions that argus cannot read (the specification's three: zstd, lz4 and none).
pub(crate) fn chunk(body: &[u8]) -> Result<Chunk<'_>, String> {
    let (head, at) = chunk_head(body, body.len())?;
    Ok(Chunk {
        uncompressed_size: head.uncompressed_size,
        crc: head.crc,
        compression: head.compression,
        compressed: &body[at..at + head.compressed_len],
    })
}

/// A chunk's header without its compressed records: what its index repeats.
pub(crate) struct ChunkHead<'a> {
    /// Log times of the chunk's first and last message.
    pub(crate) times_ns: (u64, u64),
    pub(crate) uncompressed_size: usize,
    pub(crate) crc: u32,
    pub(crate) compression: &'a str,
    pub(crate) compressed_len: usize,
}

/// The most bytes of a chunk's body before its compressed records, with a compression name argus reads.
const CHUNK_HEAD_MAX: usize = 2 * 8 + 8 + 4 + 4 + 4 + 8;

/// Parses the header of a chunk record's body of `body_len` bytes from `prefix`, its first bytes (the whole
/// body, or at least [`CHUNK_HEAD_MAX`] of them): checked as [`chunk`] checks it. Also gives where the
/// compressed records start in the body.
pub(crate) fn chunk_head(prefix: &[u8], body_len: usize) -> Result<(ChunkHead<'_>, usize), String> {
    let mut c = Cursor { bytes: prefix };
    let times_ns = (c.u64("the start time")?, c.u64("the end time")?);
    let uncompressed_size = c.u64("the uncompressed size")?;
    let crc = c.u32("the CRC")?;
    let compression = c.string("the compression name")?;
    let compressed_len = c.u64("the records")?;
    let at = prefix.len() - c.bytes.len();
    let remain = body_len - at;
    let compressed_len = usize::try_from(compressed_len)
        .ok()
        .filter(|&n| n <= remain)
        .ok_or_else(|| format!("the records is {compressed_len} bytes long, {remain} remain"))?;
    let most = match compression {
        "" => compressed_len,
        "zstd" => compressed_len.saturating_mul(ZSTD_MAX_RATIO),
        "lz4" => compressed_len.saturating_mul(LZ4_MAX_RATIO),
        other => return Err(format!("compression {other:?} is not supported (zstd, lz4 or none)")),
    };
    let uncompressed_size = usize::try_from(uncompressed_size)
        .ok()
        .filter(|&n| n == most || (n < most && !compression.is_empty()))
        .ok_or_else(|| {
            format!(
                "its uncompressed size of {uncompressed_size} bytes does not fit its {compressed_len} compressed bytes"
            )
        })?;
    let head = ChunkHead {
        times_ns,
        uncompressed_size,
        crc,
        compression,
        compressed_len,
    };
    Ok((head, at))
}

/// A message record's header and data.
pub(crate) struct Message<'a> {
    pub(crate) channel_id: u16,
    pub(crate) sequence: u32,
    pub(crate) log_time_ns: u64,
    pub(crate) data: &'a [u8],
}

pub(crate) fn message(body: &[u8]) -> Result<Message<'_>, String> {
    let mut c = Cursor { bytes: body };
    let channel_id = c.u16("the message's channel id")?;
    let sequence = c.u32("the message's sequence")?;
    let log_time_ns = c.u64("the message's log time")?;
    c.u64("the message's publish time")?;
    Ok(Message {
        channel_id,
        sequence,
        log_time_ns,
        data: c.bytes,
    })
}

/// Checks that a record's fields fit in its body (trailing bytes are allowed, as the specification says;
/// unknown opcodes are skipped).
fn fields(opcode: u8, body: &[u8]) -> Result<(), String> {
    let mut c = Cursor { bytes: body };
    match opcode {
        OP_HEADER => {
            c.string("the profile")?;
            c.string("the library")?;
        }
        OP_SCHEMA => {
            c.u16("the schema id")?;
            c.string("the schema name")?;
            c.string("the schema encoding")?;
            c.bytes32("the schema data")?;
        }
        OP_CHANNEL => {
            c.u16("the channel id")?;
            c.u16("the schema id")?;
            c.string("the topic")?;
            c.string("the message encoding")?;
            c.string_map("the channel metadata")?;
        }
        OP_MESSAGE => {
            message(body)?;
        }
        OP_CHUNK => {
            chunk(body)?;
        }
        OP_MESSAGE_INDEX => {
            c.u16("the channel id")?;
            c.array(16, "the message index entries")?;
        }
        OP_CHUNK_INDEX => {
            c.take(4 * 8, "the chunk index's times and offsets")?;
            c.array(2 + 8, "the message index offsets")?;
            c.u64("the message index length")?;
            c.string("the compression name")?;
            c.take(2 * 8, "the chunk sizes")?;
        }
        OP_ATTACHMENT => {
            c.take(2 * 8, "the attachment times")?;
            c.string("the attachment name")?;
            c.string("the media type")?;
            c.bytes64("the attachment data")?;
            c.u32("the attachment CRC")?;
        }
        OP_ATTACHMENT_INDEX => {
            c.take(5 * 8, "the attachment index's offsets, times and size")?;
            c.string("the attachment name")?;
            c.string("the media type")?;
        }
        OP_STATISTICS => {
            c.take(8 + 2 + 4 * 4 + 2 * 8, "the statistics' counts and times")?;
            c.array(2 + 8, "the channel message counts")?;
        }
        OP_METADATA => {
            c.string("the metadata name")?;
            c.string_map("the metadata")?;
        }
        OP_METADATA_INDEX => {
            c.take(2 * 8, "the metadata index's offset and length")?;
            c.string("the metadata name")?;
        }
        OP_SUMMARY_OFFSET => {
            c.take(1 + 2 * 8, "the summary offset")?;
        }
        OP_DATA_END => {
            c.u32("the data section CRC")?;
        }
        _ => {}
    }
    Ok(())
}

/// One record: where it starts (in the file, or in its chunk's records), its opcode and its body.
#[derive(Clone, Copy)]
pub(crate) struct Rec<'a> {
    pub(crate) offset: usize,
    pub(crate) opcode: u8,
    pub(crate) body: &'a [u8],
}

/// The records of `bytes[range]`, each one's length and fields checked before it is handed out.
pub(crate) fn records(bytes: &[u8], range: Range<usize>) -> impl Iterator<Item = Result<Rec<'_>, String>> {
    records_from(bytes, range, 0)
}

/// As [`records`], for bytes that start at offset `base` of the file: offsets are the file's.
pub(crate) fn records_from(
    bytes: &[u8],
    range: Range<usize>,
    base: usize,
) -> impl Iterator<Item = Result<Rec<'_>, String>> {
    let mut at = range.start;
    let end = range.end;
    std::iter::from_fn(move || {
        if at >= end {
            return None;
        }
        let record = (|| -> Result<Rec<'_>, String> {
            let mut c = Cursor { bytes: &bytes[at..end] };
            let opcode = c.take(1, "the opcode")?[0];
            let len = c.u64("the record length")?;
            let len = c.len(len, "the record")?;
            let body = c.take(len, "the record")?;
            fields(opcode, body)?;
            Ok(Rec {
                offset: base + at,
                opcode,
                body,
            })
        })();
        match record {
            Ok(rec) => {
                at += RECORD_HEAD + rec.body.len();
                Some(Ok(rec))
            }
            Err(detail) => {
                let detail = format!("record at offset {}: {detail}", base + at);
                at = end;
                Some(Err(detail))
            }
        }
    })
}

/// The records of `range` of `source` in order, each checked as [`records`] checks it, read front to back
/// (a file a block at a time): `f` gets each record with all its bytes (head and body) and says whether to go
/// on. `fault` turns damage or a failed read into `f`'s error type.
pub(crate) fn walk<E>(
    source: &Source,
    range: Range<usize>,
    fault: impl Fn(Fault) -> E,
    mut f: impl FnMut(Rec<'_>, &[u8]) -> Result<bool, E>,
) -> Result<(), E> {
    let mut reader = source.sequential(range.end);
    let mut at = range.start;
    while at < range.end {
        let (rec, bytes) = next_record(&mut reader, at, range.end).map_err(&fault)?;
        at += bytes.len();
        if !f(rec, bytes)? {
            break;
        }
    }
    Ok(())
}

/// The record at `at` (before `end`) and its bytes, checked as [`records`] checks it.
fn next_record<'r>(reader: &'r mut Sequential<'_>, at: usize, end: usize) -> Result<(Rec<'r>, &'r [u8]), Fault> {
    let within = |detail: String| Fault::Corrupt(format!("record at offset {at}: {detail}"));
    let head = reader.get(at..end.min(at + RECORD_HEAD))?;
    let mut c = Cursor { bytes: head };
    let opcode = c.take(1, "the opcode").map_err(within)?[0];
    let len = c.u64("the record length").map_err(within)?;
    let remain = end - at - RECORD_HEAD;
    let len = usize::try_from(len)
        .ok()
        .filter(|&n| n <= remain)
        .ok_or_else(|| within(format!("the record is {len} bytes long, {remain} remain")))?;
    let bytes = reader.get(at..at + RECORD_HEAD + len)?;
    let body = &bytes[RECORD_HEAD..];
    fields(opcode, body).map_err(within)?;
    let rec = Rec {
        offset: at,
        opcode,
        body,
    };
    Ok((rec, bytes))
}

/// Where the sections of a checked file are.
pub(crate) struct Sections {
    /// From the header record to the end of the data end record.
    pub(crate) data: Range<usize>,
    /// From there to the footer (empty without a summary).
    pub(crate) summary: Range<usize>,
}

/// Checks the whole file's layout: the footer, every record of the data and summary sections (chunks' headers
/// included, not their compressed records), both CRCs, and that every index points at a record of its kind.
/// The data section is read front to back once; the summary whole; an index's target where it points.
pub(crate) fn check(source: &Source) -> Result<Sections, Fault> {
    let file_len = source.len();
    let footer_at = file_len
        .checked_sub(MAGIC.len() + FOOTER_LEN)
        .filter(|&at| at >= MAGIC.len())
        .ok_or_else(|| format!("{file_len} bytes are too few for a header and a footer"))?;
    let footer_bytes = source.read(footer_at..file_len - MAGIC.len())?;
    let mut footer = Cursor { bytes: &footer_bytes };
    let (opcode, len) = (footer.take(1, "the footer")?[0], footer.u64("the footer")?);
    if opcode != OP_FOOTER || len != (FOOTER_LEN - RECORD_HEAD) as u64 {
        return Err(format!("no footer record at offset {footer_at} (opcode {opcode:#04x}, length {len})").into());
    }
    let summary_start = footer.u64("the summary start")?;
    let summary_offset_start = footer.u64("the summary offset start")?;
    let summary_crc = footer.u32("the summary CRC")?;

    let mut data_end = None;
    let mut first = true;
    // The data section's CRC covers the bytes before its data end record, the leading magic included.
    let mut crc = crc32fast::Hasher::new();
    crc.update(&source.read(0..MAGIC.len())?);
    walk(
        source,
        MAGIC.len()..footer_at,
        |fault| fault,
        |rec, bytes| {
            if first && rec.opcode != OP_HEADER {
                return Err(format!(
                    "the first record (offset {}) is of opcode {:#04x}, not a header",
                    rec.offset, rec.opcode
                )
                .into());
            }
            first = false;
            if rec.opcode != OP_DATA_END {
                crc.update(bytes);
                return Ok(true);
            }
            let saved = u32::from_le_bytes(rec.body[..4].try_into().expect("checked by fields"));
            let computed = crc.clone().finalize();
            if saved != 0 && saved != computed {
                return Err(format!(
                    "data section CRC mismatch (bytes 0..{}: the data end record says {saved:#010x}, the bytes give {computed:#010x})",
                    rec.offset
                )
                .into());
            }
            data_end = Some(rec.offset + bytes.len());
            Ok(false)
        },
    )?;
    let data_end = data_end.ok_or("the data section has no data end record")?;

    let summary = data_end..footer_at;
    if summary_start != 0 && summary_start != data_end as u64 {
        return Err(format!(
            "the footer says the summary starts at offset {summary_start}, the data section ends at {data_end}"
        )
        .into());
    }
    if summary_start == 0 && !summary.is_empty() {
        return Err(format!(
            "the footer says there is no summary, yet {} bytes lie between the data section and the footer",
            summary.len()
        )
        .into());
    }
    if summary_offset_start != 0 && !(data_end as u64..=footer_at as u64).contains(&summary_offset_start) {
        return Err(format!(
            "the footer's summary offset start {summary_offset_start} is outside the summary (offsets {data_end}..{footer_at})"
        )
        .into());
    }
    // The summary and the footer up to its CRC, which covers them.
    let mut tail_reader = source.sequential(footer_at + FOOTER_LEN - 4);
    let tail = tail_reader.get(data_end..footer_at + FOOTER_LEN - 4)?;
    if summary_crc != 0 {
        let computed = crc32fast::hash(tail);
        if computed != summary_crc {
            return Err(format!(
                "summary CRC mismatch (bytes {data_end}..{}: the footer says {summary_crc:#010x}, the bytes give {computed:#010x})",
                footer_at + FOOTER_LEN - 4
            )
            .into());
        }
    }
    let data = MAGIC.len()..data_end;
    let at_record =
        |offset: u64, length: u64, opcode: u8, what: &str| target(source, &data, offset, length, opcode, what);
    for rec in records_from(&tail[..summary.len()], 0..summary.len(), data_end) {
        let rec = rec?;
        let mut c = Cursor { bytes: rec.body };
        let at = rec.offset;
        match rec.opcode {
            OP_CHUNK_INDEX => {
                let times_ns = (c.u64("start time")?, c.u64("end time")?);
                let (offset, length) = (c.u64("offset")?, c.u64("length")?);
                let mut offsets = Cursor {
                    bytes: c.bytes32("offsets")?,
                };
                let indexes_length = c.u64("length")?;
                let compression = c.string("compression")?;
                let sizes = (c.u64("size")?, c.u64("size")?);
                let what = format!("the chunk index at offset {at}");
                let (prefix, body_len) = at_record(offset, length, OP_CHUNK, &what)?;
                let (chunk, _) = chunk_head(&prefix, body_len)?;
                let in_chunk = (
                    chunk.times_ns,
                    chunk.compression,
                    (chunk.compressed_len as u64, chunk.uncompressed_size as u64),
                );
                if in_chunk != (times_ns, compression, sizes) {
                    return Err(format!(
                        "{what} disagrees with the chunk at offset {offset} on its times, compression or sizes"
                    )
                    .into());
                }
                // Readers pick chunks by the channels of this map, so it must name exactly the message
                // indexes that follow the chunk.
                let indexes = offset
                    .checked_add(length)
                    .zip(offset.checked_add(length).and_then(|s| s.checked_add(indexes_length)))
                    .and_then(|(s, e)| Some(usize::try_from(s).ok()?..usize::try_from(e).ok()?))
                    .filter(|r| r.end <= data.end)
                    .ok_or_else(|| format!("{what}: its message indexes lie outside the data section"))?;
                let mut channels = Vec::new();
                let index_bytes = source.read(indexes.clone())?;
                for rec in records_from(&index_bytes, 0..indexes.len(), indexes.start) {
                    let rec = rec?;
                    if rec.opcode != OP_MESSAGE_INDEX {
                        return Err(format!(
                            "{what}: a record of opcode {:#04x} among its message indexes",
                            rec.opcode
                        )
                        .into());
                    }
                    channels.push((Cursor { bytes: rec.body }.u16("channel")?, rec.offset as u64));
                }
                let mut named = Vec::new();
                while !offsets.bytes.is_empty() {
                    named.push((offsets.u16("channel")?, offsets.u64("offset")?));
                }
                named.sort_unstable();
                channels.sort_unstable();
                if named != channels {
                    return Err(format!(
                        "{what} names message indexes {named:?} (channel, offset); {channels:?} follow the chunk"
                    )
                    .into());
                }
            }
            OP_METADATA_INDEX => {
                let (offset, length) = (c.u64("offset")?, c.u64("length")?);
                let name = c.string("name")?;
                let what = format!("the metadata index at offset {at}");
                let (body, _) = at_record(offset, length, OP_METADATA, &what)?;
                let found = Cursor { bytes: &body }.string("name")?;
                if found != name {
                    return Err(format!("{what} names {name:?}, the record at offset {offset} {found:?}").into());
                }
            }
            OP_ATTACHMENT_INDEX => {
                let (offset, length) = (c.u64("offset")?, c.u64("length")?);
                at_record(
                    offset,
                    length,
                    OP_ATTACHMENT,
                    &format!("the attachment index at offset {at}"),
                )?;
            }
            OP_SUMMARY_OFFSET => {
                c.take(1, "opcode")?;
                let (start, length) = (c.u64("start")?, c.u64("length")?);
                let fits = start
                    .checked_add(length)
                    .is_some_and(|end| start >= summary.start as u64 && end <= summary.end as u64);
                if !fits {
                    return Err(format!(
                        "the summary offset at offset {at} points at {start} ({length} bytes), outside the summary"
                    )
                    .into());
                }
            }
            _ => {}
        }
    }
    Ok(Sections { data, summary })
}

/// The record an index points at (`offset`, `length` bytes with its head, of kind `opcode`, in the data
/// section), checked as [`records`] would check it there: its body, or for a chunk the body's first bytes
/// (up to [`CHUNK_HEAD_MAX`], enough for its header), and the body's length.
fn target<'s>(
    source: &'s Source,
    data: &Range<usize>,
    offset: u64,
    length: u64,
    opcode: u8,
    what: &str,
) -> Result<(Cow<'s, [u8]>, usize), Fault> {
    let none = || {
        Fault::Corrupt(format!(
            "{what} points at offset {offset} ({length} bytes), where no such record is"
        ))
    };
    let Some(at) = usize::try_from(offset).ok().filter(|o| data.contains(o)) else {
        return Err(none());
    };
    let head = source.read(at..data.end.min(at + RECORD_HEAD))?;
    if head.len() < RECORD_HEAD || head[0] != opcode {
        return Err(none());
    }
    let len = u64::from_le_bytes(head[1..].try_into().expect("9 bytes"));
    if len > (data.end - at - RECORD_HEAD) as u64 || (RECORD_HEAD as u64).checked_add(len) != Some(length) {
        return Err(none());
    }
    let len = len as usize;
    let body_at = at + RECORD_HEAD;
    if opcode == OP_CHUNK {
        let prefix = source.read(body_at..body_at + len.min(CHUNK_HEAD_MAX))?;
        chunk_head(&prefix, len).map_err(|_| none())?;
        return Ok((prefix, len));
    }
    let body = source.read(body_at..body_at + len)?;
    fields(opcode, &body).map_err(|_| none())?;
    Ok((body, len))
}
