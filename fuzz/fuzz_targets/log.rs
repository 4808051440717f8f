//! The MCAP log reader: arbitrary bytes must read or give an error, never a panic, an abort or an allocation
//! the file cannot back. Each input is read twice: as it is, and with its data-section, summary and chunk CRCs
//! set to 0 ("not computed") where they can be found, so that mutations get past the CRCs to the parsers.
#![no_main]
use argus::log::validate::validate;
use argus::log::LogReader;
use argus::scene::GroundTruth;
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    read(data.to_vec());
    let mut without = data.to_vec();
    if zero_crcs(&mut without) {
        read(without);
    }
});

/// What info, cat, validate and a stage read of a file.
fn read(bytes: Vec<u8>) {
    let Ok(r) = LogReader::from_bytes(Path::new("fuzz.mcap"), bytes) else { return };
    let _ = r.verify();
    let _ = r.metadata();
    let _ = r.provenance();
    if let Ok(messages) = r.raw_messages(None) {
        messages.take_while(Result::is_ok).for_each(drop);
    }
    let _ = validate(&r, 10);
    // A stage's two ways of reading: chunk-parallel and streamed.
    let _ = r.read_all::<GroundTruth>("/scene/truth");
    if let Ok(records) = r.read::<GroundTruth>("/scene/truth") {
        records.take_while(Result::is_ok).for_each(drop);
    }
}

fn u64_at(b: &[u8], at: usize) -> Option<u64> {
    Some(u64::from_le_bytes(b.get(at..at + 8)?.try_into().ok()?))
}

/// Zeroes the footer's summary CRC, the data end record's CRC and every top-level chunk's CRC. False when the
/// layout is too broken to find them (the input as it is was read anyway).
fn zero_crcs(b: &mut [u8]) -> bool {
    let Some(footer) = b.len().checked_sub(8 + 29).filter(|&f| f >= 8) else { return false };
    b[footer + 25..footer + 29].fill(0);
    let mut at = 8;
    while let Some(len) = u64_at(b, at + 1).and_then(|l| usize::try_from(l).ok()) {
        let Some(end) = at.checked_add(9).and_then(|s| s.checked_add(len)).filter(|&e| e <= footer) else {
            return true;
        };
        match b[at] {
            // Chunk: start, end, uncompressed size, then its CRC.
            0x06 if len >= 28 => b[at + 33..at + 37].fill(0),
            // Data end: its CRC is all it holds.
            0x0f if len >= 4 => {
                b[at + 9..at + 13].fill(0);
                return true;
            }
            _ => {}
        }
        at = end;
    }
    true
}
