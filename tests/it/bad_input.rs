//! The inspection commands on bad files: a one-line error naming the file and the fault, exit 2, no panic,
//! no hang — for a missing file, a non-MCAP file, truncation at every record boundary and a corrupt chunk.

use crate::support::{argus, scratch, smoke, stderr};
use std::path::Path;

/// Runs info, cat, diff (both sides) and validate on `bad` and checks each fails cleanly, naming the file
/// and containing `expect`.
#[track_caller]
fn every_command_fails_cleanly(bad: &Path, good: &Path, expect: &str) {
    let runs: [Vec<&std::ffi::OsStr>; 5] = [
        vec!["info".as_ref(), bad.as_os_str()],
        vec!["info".as_ref(), "--json".as_ref(), bad.as_os_str()],
        vec!["cat".as_ref(), bad.as_os_str()],
        vec!["diff".as_ref(), good.as_os_str(), bad.as_os_str()],
        vec!["validate".as_ref(), bad.as_os_str()],
    ];
    for args in runs {
        let o = argus(&args);
        let err = stderr(&o);
        let shown = format!("argus {args:?}: exit {:?}, stderr:\n{err}", o.status.code());
        assert_eq!(o.status.code(), Some(2), "{shown}");
        assert!(!err.contains("panicked"), "{shown}");
        assert_eq!(err.trim_end().lines().count(), 1, "one line expected: {shown}");
        assert!(err.contains(&bad.display().to_string()), "the file is named: {shown}");
        assert!(err.contains(expect), "expected {expect:?}: {shown}");
    }
}

#[test]
fn a_missing_file() {
    let dir = scratch();
    let good = dir.path().join("good.mcap");
    smoke(&good);
    every_command_fails_cleanly(&dir.path().join("absent.mcap"), &good, "No such file");
}

#[test]
fn a_file_that_is_not_mcap() {
    let dir = scratch();
    let good = dir.path().join("good.mcap");
    smoke(&good);
    for (name, bytes) in [("empty.mcap", &b""[..]), ("text.mcap", b"frame,id,left,top\n1,2,3,4\n")] {
        let bad = dir.path().join(name);
        std::fs::write(&bad, bytes).unwrap();
        every_command_fails_cleanly(&bad, &good, "not an MCAP file");
    }
}

/// Byte offsets where records start (after the leading magic), and the end of the last one.
fn record_boundaries(bytes: &[u8]) -> Vec<usize> {
    let mut at = 8;
    let mut out = vec![at];
    while at + 9 <= bytes.len() {
        let len = u64::from_le_bytes(bytes[at + 1..at + 9].try_into().unwrap()) as usize;
        at += 9 + len;
        out.push(at);
    }
    out
}

#[test]
fn truncation_at_every_record_boundary_and_inside_records() {
    let dir = scratch();
    let good = dir.path().join("good.mcap");
    smoke(&good);
    let bytes = std::fs::read(&good).unwrap();
    let mut cuts = record_boundaries(&bytes);
    assert!(cuts.len() > 10, "the smoke file has many records");
    // Inside records too: the middle of every record, and a cut in the closing magic.
    let middles: Vec<usize> = cuts.windows(2).map(|w| (w[0] + w[1]) / 2).collect();
    cuts.extend(middles);
    cuts.push(bytes.len() - 3);
    cuts.retain(|&c| c < bytes.len());
    cuts.sort_unstable();
    cuts.dedup();
    let bad = dir.path().join("cut.mcap");
    for cut in cuts {
        std::fs::write(&bad, &bytes[..cut]).unwrap();
        every_command_fails_cleanly(&bad, &good, "truncated");
    }
}

#[test]
fn a_corrupt_chunk() {
    let dir = scratch();
    let good = dir.path().join("good.mcap");
    smoke(&good);
    let bytes = std::fs::read(&good).unwrap();
    // Find the first chunk record (opcode 0x06) and flip bytes in the middle of its compressed data.
    let boundaries = record_boundaries(&bytes);
    let chunk = boundaries
        .iter()
        .copied()
        .find(|&at| bytes.get(at) == Some(&0x06))
        .expect("a chunk record");
    let len = u64::from_le_bytes(bytes[chunk + 1..chunk + 9].try_into().unwrap()) as usize;
    let mut corrupt = bytes.clone();
    for b in &mut corrupt[chunk + len / 2..chunk + len / 2 + 16] {
        *b ^= 0x5a;
    }
    let bad = dir.path().join("corrupt.mcap");
    std::fs::write(&bad, &corrupt).unwrap();
    every_command_fails_cleanly(&bad, &good, "corrupt");
}

/// A small file of argus's own layout: header, one chunk (schemas, channels, messages), message indexes,
/// metadata, and a summary with schemas, channels, statistics and indexes.
fn small_file(dir: &Path) -> Vec<u8> {
    use argus::log::{LogWriter, Provenance};
    use argus::scene::GroundTruth;
    use argus::viz::{Log, LogLevel, Time};
    let path = dir.join("small.mcap");
    let mut w = LogWriter::create(&path).unwrap();
    let mut truth = w.channel::<GroundTruth>("/scene/truth").unwrap();
    let mut log = w.channel::<Log>("/viz/log").unwrap();
    for i in 0..8u64 {
        let t_ns = i * 100_000_000;
        let record = GroundTruth {
            t_ns,
            target_id: i % 3,
            point_in_world_m: [i as f64, 0.5],
            velocity_mps: Some([1.0, 0.0]),
        };
        w.write(&mut truth, t_ns, &record).unwrap();
    }
    let line = Log {
        timestamp: Time::ZERO,
        level: LogLevel::Info,
        message: "started".into(),
        name: "test".into(),
        file: String::new(),
        line: 0,
    };
    w.write(&mut log, 0, &line).unwrap();
    w.finish(&Provenance::new("test", &serde_json::json!({"seed": 1})))
        .unwrap();
    std::fs::read(&path).unwrap()
}

/// Everything info, cat, validate, diff and a stage's reading see of a file, through the library.
#[derive(Debug, PartialEq)]
struct Seen {
    stats: Vec<argus::log::ChannelStats>,
    metadata: std::collections::BTreeMap<String, std::collections::BTreeMap<String, String>>,
    provenance: Option<String>,
    cat: Vec<(String, u64, serde_json::Value)>,
    validation: (u64, u64),
    differences: Vec<String>,
    read_all: Vec<argus::log::Stamped<argus::scene::GroundTruth>>,
    streamed: Vec<argus::log::Stamped<argus::scene::GroundTruth>>,
}

fn seen(bytes: Vec<u8>, good: Option<&argus::log::LogReader>) -> Result<Seen, String> {
    seen_by(
        argus::log::LogReader::from_bytes(Path::new("flipped.mcap"), bytes),
        good,
    )
}

/// What [`seen`] sees, through a reader already opened (or the error of opening it).
fn seen_by(
    r: Result<argus::log::LogReader, argus::log::LogError>,
    good: Option<&argus::log::LogReader>,
) -> Result<Seen, String> {
    use argus::log::diff::{diff, DiffOptions};
    use argus::scene::GroundTruth;
    let s = |e: argus::log::LogError| e.to_string();
    let r = r.map_err(s)?;
    let stats = r.verify().map_err(s)?;
    let metadata = r.metadata().map_err(s)?;
    let provenance = r.provenance().map_err(s)?.map(|p| format!("{p:?}"));
    let mut cat = Vec::new();
    for m in r.raw_messages(None).map_err(s)? {
        let m = m.map_err(s)?;
        let data = serde_json::from_slice(&m.data).map_err(|e| format!("flipped.mcap: not JSON: {e}"))?;
        cat.push((m.channel.topic.clone(), m.log_time_ns, data));
    }
    let v = argus::log::validate::validate(&r, 10).map_err(s)?;
    let options = DiffOptions {
        topics: Vec::new(),
        abs_tol: 0.0,
        rel_tol: 0.0,
        max_per_topic: 5,
        metadata: true,
    };
    let differences = match good {
        Some(good) => diff(good, &r, &options).map_err(s)?,
        None => Vec::new(),
    };
    let read_all = r.read_all::<GroundTruth>("/scene/truth").map_err(s)?;
    let streamed = r
        .read::<GroundTruth>("/scene/truth")
        .map_err(s)?
        .collect::<Result<_, _>>()
        .map_err(s)?;
    Ok(Seen {
        stats,
        metadata,
        provenance,
        cat,
        validation: (v.checked, v.invalid_count),
        differences,
        read_all,
        streamed,
    })
}

/// The record (opcode) that byte `at` of a file belongs to, for naming the harmless flips.
fn record_at(bytes: &[u8], at: usize) -> String {
    let boundaries = record_boundaries(bytes);
    match boundaries.windows(2).find(|w| (w[0]..w[1]).contains(&at)) {
        Some(w) if w[1] <= bytes.len() - 8 => format!("record {:#04x}", bytes[w[0]]),
        _ if at < 8 => "leading magic".into(),
        _ => "closing magic".into(),
    }
}

/// Regression: one flipped byte made info, cat, validate and diff abort on a 8.6e18-byte allocation.
/// Every byte of a small file is flipped (two ways) and every cut tried: with the file's CRCs every case is an
/// error; with them zeroed, a case is an error or reads exactly as the intact file does (counted by record).
#[test]
fn every_flipped_byte_and_every_cut_is_an_error_never_an_abort() {
    let dir = scratch();
    let bytes = small_file(dir.path());
    let good_reader = argus::log::LogReader::from_bytes(Path::new("small.mcap"), bytes.clone()).unwrap();
    let good = seen(bytes.clone(), Some(&good_reader)).expect("the intact file reads");
    assert!(good.differences.is_empty() && good.read_all.len() == 8 && good.validation == (9, 0));
    let mut no_crcs = bytes.clone();
    crate::support::without_file_crcs(&mut no_crcs);
    assert_eq!(
        seen(no_crcs.clone(), Some(&good_reader)).as_ref(),
        Ok(&good),
        "zeroed CRCs are 'not computed'"
    );

    // Without CRCs a flip in a field's content (a metadata value, a header string) cannot be seen: such a
    // file reads differently, as it must. Those cases are counted by record, not asserted.
    let mut tally = std::collections::BTreeMap::<(bool, &str, String), usize>::new();
    for at in 0..bytes.len() {
        for mask in [0xff, 0x01] {
            for (file, crcs) in [(&bytes, true), (&no_crcs, false)] {
                let mut flipped = file.clone();
                flipped[at] ^= mask;
                let outcome = match seen(flipped, Some(&good_reader)) {
                    Err(e) => {
                        assert!(e.starts_with("flipped.mcap: "), "byte {at} ^ {mask:#x}: {e}");
                        "error"
                    }
                    Ok(_) if crcs => panic!("byte {at} ^ {mask:#x} passed every check of a file with its CRCs"),
                    // Not assert_eq-style comparisons of Seen: they print schemas and all.
                    Ok(s) if s == good => "reads as intact",
                    Ok(_) => "reads differently",
                };
                let record = if outcome == "error" {
                    String::new()
                } else {
                    record_at(&bytes, at)
                };
                *tally.entry((crcs, outcome, record)).or_default() += 1;
            }
        }
    }
    for cut in 0..bytes.len() {
        assert!(seen(bytes[..cut].to_vec(), None).is_err(), "cut at {cut}");
    }
    let with_crcs: usize = tally.iter().filter(|((crcs, ..), _)| *crcs).map(|(_, n)| n).sum();
    assert_eq!(
        with_crcs,
        2 * bytes.len(),
        "every flip of the file with CRCs is an error"
    );
    eprintln!(
        "{} bytes: {} flips with CRCs, all errors; {} cuts, all errors; without the file CRCs: {tally:?}",
        bytes.len(),
        2 * bytes.len(),
        bytes.len()
    );
}

/// Through the real binary: a sample of flipped bytes (fixed seed) in the smoke scene, for info, cat,
/// validate, diff and a stage (replay): exit 2 with the file and what is wrong, never a panic or an abort.
#[test]
fn flipped_bytes_through_the_binary() {
    let dir = scratch();
    let good = dir.path().join("good.mcap");
    smoke(&good);
    let bytes = std::fs::read(&good).unwrap();
    let bad = dir.path().join("flipped.mcap");
    let out = dir.path().join("replay.mcap");
    let mut state = 0x2545_f491_4f6c_dd1d_u64; // xorshift64, fixed seed
    for _ in 0..12 {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        let at = (state % bytes.len() as u64) as usize;
        let mut flipped = bytes.clone();
        flipped[at] ^= 1 + (state >> 56) as u8 % 255;
        std::fs::write(&bad, &flipped).unwrap();
        every_command_fails_cleanly(&bad, &good, "corrupt MCAP file");
        let o = argus(["replay".as_ref(), bad.as_os_str(), "-o".as_ref(), out.as_os_str()]);
        assert_eq!(o.status.code(), Some(2), "replay on byte {at} flipped: {}", stderr(&o));
        assert!(stderr(&o).contains("corrupt MCAP file"), "{}", stderr(&o));
        assert!(!out.exists(), "no output from a corrupt input");
    }
}

/// A file on disk, read a piece at a time, is seen as its bytes in memory are: the intact file, every byte
/// flipped (with and without the file's CRCs) and every cut give the same records or the same error.
#[test]
fn on_disk_every_flipped_byte_and_every_cut_reads_as_in_memory() {
    let dir = scratch();
    let bytes = small_file(dir.path());
    let good_reader = argus::log::LogReader::from_bytes(Path::new("small.mcap"), bytes.clone()).unwrap();
    let path = dir.path().join("flipped.mcap");
    let shown = path.display().to_string();
    let check = |file: &[u8], case: &str| {
        std::fs::write(&path, file).unwrap();
        let on_disk = seen_by(argus::log::LogReader::open(&path), Some(&good_reader))
            .map_err(|e| e.replace(&shown, "flipped.mcap"));
        let in_memory = seen(file.to_vec(), Some(&good_reader));
        assert!(
            on_disk == in_memory,
            "{case}: on disk {on_disk:?}, in memory {in_memory:?}"
        );
    };
    let mut no_crcs = bytes.clone();
    crate::support::without_file_crcs(&mut no_crcs);
    for (file, crcs) in [(&bytes, "with CRCs"), (&no_crcs, "without CRCs")] {
        check(file, crcs);
        for at in 0..file.len() {
            let mut flipped = file.clone();
            flipped[at] ^= 0xff;
            check(&flipped, &format!("byte {at} flipped, {crcs}"));
        }
    }
    for cut in 0..bytes.len() {
        check(&bytes[..cut], &format!("cut at {cut}"));
    }
}
