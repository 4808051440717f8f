//! The log layer through its public API: typed channels, ordering, errors that name where, atomic output.

use crate::support::scratch;
use argus::log::{LogError, LogReader, LogWriter, Provenance};
use argus::scene::GroundTruth;
use argus::viz::{Log, LogLevel, Time};

fn truth(t_ns: u64, id: u64) -> GroundTruth {
    GroundTruth {
        t_ns,
        target_id: id,
        point_in_world_m: [id as f64, 0.5],
        velocity_mps: Some([0.0, 0.0]),
    }
}

fn provenance() -> Provenance {
    Provenance::new("test", &serde_json::json!({}))
}

#[test]
fn records_come_back_in_log_time_order_per_topic_and_across_topics() {
    let dir = scratch();
    let path = dir.path().join("order.mcap");
    let mut w = LogWriter::create(&path).unwrap();
    let mut a = w.channel::<GroundTruth>("/a").unwrap();
    let mut b = w.channel::<GroundTruth>("/b").unwrap();
    // Written out of order, and interleaved.
    for (t, id) in [(30, 3), (10, 1), (20, 2), (10, 4)] {
        w.write(&mut a, t, &truth(t, id)).unwrap();
    }
    w.write(&mut b, 15, &truth(15, 9)).unwrap();
    w.finish(&provenance()).unwrap();

    let r = LogReader::open(&path).unwrap();
    let ids: Vec<u64> = r
        .read::<GroundTruth>("/a")
        .unwrap()
        .map(|s| s.unwrap().record.target_id)
        .collect();
    assert_eq!(ids, [1, 4, 2, 3], "log-time order, equal times in file order");
    let all: Vec<(String, u64)> = r
        .raw_messages(None)
        .unwrap()
        .map(|m| m.unwrap())
        .map(|m| (m.channel.topic.clone(), m.log_time_ns))
        .collect();
    let times: Vec<u64> = all.iter().map(|(_, t)| *t).collect();
    assert_eq!(times, [10, 10, 15, 20, 30]);
    assert_eq!(all[2].0, "/b");
    assert_eq!(r.read::<GroundTruth>("/nothing").unwrap().count(), 0);
    let streamed: Vec<_> = r.read::<GroundTruth>("/a").unwrap().map(Result::unwrap).collect();
    assert_eq!(
        r.read_all::<GroundTruth>("/a").unwrap(),
        streamed,
        "parallel reading gives the same order"
    );
    assert!(r.read_all::<GroundTruth>("/nothing").unwrap().is_empty());
    assert_eq!(r.provenance().unwrap().unwrap().stage, "test");
}

#[test]
fn reading_a_topic_as_the_wrong_type_names_both_schemas() {
    let dir = scratch();
    let path = dir.path().join("typed.mcap");
    let mut w = LogWriter::create(&path).unwrap();
    let mut a = w.channel::<GroundTruth>("/a").unwrap();
    w.write(&mut a, 0, &truth(0, 1)).unwrap();
    w.finish(&provenance()).unwrap();
    let err = LogReader::open(&path).unwrap().read::<Log>("/a").err().unwrap();
    let text = err.to_string();
    assert!(
        text.contains("typed.mcap: topic /a: schema is \"argus.GroundTruth\", expected \"foxglove.Log\""),
        "{text}"
    );
}

#[test]
fn a_decode_failure_names_file_topic_time_sequence_and_json_path() {
    // A file whose channel claims argus.GroundTruth but whose second message has a string for a number.
    let dir = scratch();
    let path = dir.path().join("bad-message.mcap");
    let good = serde_json::to_vec(&truth(5, 1)).unwrap();
    let bad = br#"{"t_ns": 6, "target_id": 1, "point_in_world_m": [1.0, "north"], "velocity_mps": [0, 0]}"#;
    crate::support::write_raw_mcap(&path, "argus.GroundTruth", b"{}", "/truth", &[(5, &good), (6, bad)]);
    let r = LogReader::open(&path).unwrap();
    let results: Vec<_> = r.read::<GroundTruth>("/truth").unwrap().collect();
    assert!(results[0].is_ok());
    let text = results[1].as_ref().unwrap_err().to_string();
    assert!(
        text.contains("bad-message.mcap: topic /truth, message log_time_ns 6 sequence 1: at point_in_world_m[1]:"),
        "{text}"
    );
    assert!(text.contains("invalid type: string \"north\""), "{text}");
}

#[test]
fn non_finite_numbers_are_refused_with_their_path() {
    let dir = scratch();
    let path = dir.path().join("nan.mcap");
    let mut w = LogWriter::create(&path).unwrap();
    let mut a = w.channel::<GroundTruth>("/a").unwrap();
    let mut t = truth(3, 1);
    t.velocity_mps = Some([0.0, f64::NAN]);
    let err = w.write(&mut a, 3, &t).unwrap_err();
    assert!(matches!(err, LogError::Encode { .. }));
    assert!(
        err.to_string().contains("non-finite number at /velocity_mps/1"),
        "{err}"
    );
    drop(w);
    assert_no_files(dir.path());
}

#[test]
fn a_writer_dropped_unfinished_leaves_nothing() {
    let dir = scratch();
    let path = dir.path().join("unfinished.mcap");
    let mut w = LogWriter::create(&path).unwrap();
    let mut a = w.channel::<Log>("/log").unwrap();
    let log = Log {
        timestamp: Time::ZERO,
        level: LogLevel::Info,
        message: "x".into(),
        name: "n".into(),
        file: String::new(),
        line: 0,
    };
    w.write(&mut a, 0, &log).unwrap();
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        1,
        "the temporary file exists while writing"
    );
    drop(w);
    assert_no_files(dir.path());
}

#[test]
fn a_finished_writer_replaces_the_target_atomically() {
    let dir = scratch();
    let path = dir.path().join("out.mcap");
    std::fs::write(&path, b"old").unwrap();
    let mut w = LogWriter::create(&path).unwrap();
    let mut a = w.channel::<GroundTruth>("/a").unwrap();
    w.write(&mut a, 0, &truth(0, 1)).unwrap();
    assert_eq!(
        std::fs::read(&path).unwrap(),
        b"old",
        "the target is untouched until finish"
    );
    w.finish(&provenance()).unwrap();
    assert_eq!(
        LogReader::open(&path)
            .unwrap()
            .read::<GroundTruth>("/a")
            .unwrap()
            .count(),
        1
    );
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        1,
        "no temporary file remains"
    );
}

#[test]
fn one_topic_carries_one_type() {
    let dir = scratch();
    let mut w = LogWriter::create(&dir.path().join("x.mcap")).unwrap();
    w.channel::<GroundTruth>("/a").unwrap();
    let err = w.channel::<Log>("/a").err().unwrap();
    assert!(
        err.to_string().contains("topic /a already carries argus.GroundTruth"),
        "{err}"
    );
}

fn assert_no_files(dir: &std::path::Path) {
    let left: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert!(left.is_empty(), "left behind: {left:?}");
}

/// Guards the chunk-parallel reader against order that depends on chunk boundaries or thread count.
#[test]
fn read_all_equals_streaming_across_many_chunks() {
    let dir = scratch();
    let path = dir.path().join("many-chunks.mcap");
    let mut w = LogWriter::create(&path).unwrap();
    let mut a = w.channel::<GroundTruth>("/a").unwrap();
    let mut b = w.channel::<Log>("/b").unwrap();
    let log = Log {
        timestamp: Time::ZERO,
        level: LogLevel::Debug,
        message: "x".repeat(500),
        name: String::new(),
        file: String::new(),
        line: 0,
    };
    // Enough data for several 512 KiB chunks; times go back and forth so that chunks overlap.
    for i in 0..20_000u64 {
        let t = (i % 1000) * 1000 + i / 1000;
        w.write(&mut a, t, &truth(t, i)).unwrap();
        if i % 10 == 0 {
            w.write(&mut b, t, &log).unwrap();
        }
    }
    w.finish(&provenance()).unwrap();
    let r = LogReader::open(&path).unwrap();
    let streamed: Vec<_> = r.read::<GroundTruth>("/a").unwrap().map(Result::unwrap).collect();
    assert_eq!(streamed.len(), 20_000);
    assert!(streamed.windows(2).all(|w| w[0].log_time_ns <= w[1].log_time_ns));
    for threads in [1, 2, 3] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        let all = pool.install(|| r.read_all::<GroundTruth>("/a")).unwrap();
        assert!(
            all == streamed,
            "read_all with {threads} threads differs from streaming"
        );
    }
}

#[test]
fn read_all_reports_a_corrupt_chunk() {
    let dir = scratch();
    let path = dir.path().join("good.mcap");
    crate::support::smoke(&path);
    let mut bytes = std::fs::read(&path).unwrap();
    // The first chunk record follows the 8-byte magic and the header record.
    let header_len = u64::from_le_bytes(bytes[9..17].try_into().unwrap()) as usize;
    let chunk = 8 + 9 + header_len;
    assert_eq!(bytes[chunk], 0x06, "a chunk follows the header");
    for b in &mut bytes[chunk + 200..chunk + 208] {
        *b ^= 0xff;
    }
    // Past the data section's CRC, which `open` checks, to the chunk's own checks.
    crate::support::without_file_crcs(&mut bytes);
    let r = LogReader::from_bytes(std::path::Path::new("corrupt.mcap"), bytes).unwrap();
    let err = r.read_all::<GroundTruth>("/scene/truth").unwrap_err().to_string();
    assert!(
        err.starts_with("corrupt.mcap: corrupt MCAP file: chunk at offset"),
        "{err}"
    );
}

/// Writes `n` ground-truth messages on `/a` through the mcap crate's writer with `options` and 4 KiB chunks.
fn foreign_file(path: &std::path::Path, options: mcap::WriteOptions, n: u64) {
    let schema = argus::log::record::schema_text::<GroundTruth>();
    let file = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    let mut w = options.chunk_size(Some(4096)).create(file).unwrap();
    let schema = w
        .add_schema("argus.GroundTruth", "jsonschema", schema.as_bytes())
        .unwrap();
    let channel = w.add_channel(schema, "/a", "json", &Default::default()).unwrap();
    for i in 0..n {
        let header = mcap::records::MessageHeader {
            channel_id: channel,
            sequence: i as u32,
            log_time: i * 10,
            publish_time: i * 10,
        };
        w.write_to_known_channel(&header, &serde_json::to_vec(&truth(i * 10, i)).unwrap())
            .unwrap();
    }
    w.finish().unwrap();
}

/// Guards against LZ4 chunks (the third compression the MCAP specification allows) being refused.
#[test]
fn lz4_chunks_read_as_zstd_and_uncompressed_ones() {
    let dir = scratch();
    let mut read = Vec::new();
    for (name, compression) in [
        ("lz4", Some(mcap::Compression::Lz4)),
        ("zstd", Some(mcap::Compression::Zstd)),
        ("none", None),
    ] {
        let path = dir.path().join(format!("{name}.mcap"));
        foreign_file(&path, mcap::WriteOptions::new().compression(compression), 2000);
        let r = LogReader::open(&path).unwrap();
        let stats = r.verify().unwrap();
        assert_eq!(stats[0].count, 2000, "{name}");
        let streamed: Vec<_> = r.read::<GroundTruth>("/a").unwrap().map(Result::unwrap).collect();
        assert_eq!(r.read_all::<GroundTruth>("/a").unwrap(), streamed, "{name}");
        read.push(streamed);
    }
    assert_eq!(read[0], read[1]);
    assert_eq!(read[0], read[2]);
    assert_eq!(read[0][1999].record, truth(19990, 1999));
}

/// Guards against an LZ4 chunk that decompresses to more than its header declares being trusted.
#[test]
fn an_lz4_chunk_longer_than_declared_is_corrupt() {
    let dir = scratch();
    let path = dir.path().join("lz4.mcap");
    // No summary and no data-section CRC, so that the declared size is the only thing that disagrees.
    let options = mcap::WriteOptions::new()
        .compression(Some(mcap::Compression::Lz4))
        .emit_summary_records(false)
        .emit_summary_offsets(false)
        .calculate_data_section_crc(false);
    foreign_file(&path, options, 10);
    let mut bytes = std::fs::read(&path).unwrap();
    let header_len = u64::from_le_bytes(bytes[9..17].try_into().unwrap()) as usize;
    let chunk = 8 + 9 + header_len;
    assert_eq!(bytes[chunk], 0x06, "a chunk follows the header");
    // The chunk body: start and end times, then the uncompressed size, declared one byte short.
    let size_at = chunk + 9 + 16;
    let size = u64::from_le_bytes(bytes[size_at..size_at + 8].try_into().unwrap());
    bytes[size_at..size_at + 8].copy_from_slice(&(size - 1).to_le_bytes());
    let r = LogReader::from_bytes(std::path::Path::new("lz4.mcap"), bytes);
    let err = match r {
        Err(e) => e.to_string(),
        Ok(r) => r.verify().unwrap_err().to_string(),
    };
    assert!(
        err.contains("corrupt MCAP file") && err.contains("decompresses to"),
        "{err}"
    );
}

/// Guards the reading order of other writers' files: equal log times in file order where chunks overlap in
/// time (a chunk that starts at a message's time opens before that message is handed out), chunks without
/// message indexes, and a summary that repeats channels without their schemas.
#[test]
fn equal_times_keep_file_order_across_chunks_in_any_index_layout() {
    let dir = scratch();
    let variants = [
        ("default", mcap::WriteOptions::new()),
        (
            "no message indexes",
            mcap::WriteOptions::new().emit_message_indexes(false),
        ),
        (
            "channels without schemas",
            mcap::WriteOptions::new().repeat_schemas(false),
        ),
        (
            "no summary channels",
            mcap::WriteOptions::new().repeat_channels(false).repeat_schemas(false),
        ),
    ];
    for (name, options) in variants {
        let path = dir.path().join("ties.mcap");
        let schema = argus::log::record::schema_text::<GroundTruth>();
        let file = std::io::BufWriter::new(std::fs::File::create(&path).unwrap());
        let mut w = options.create(file).unwrap();
        let schema = w
            .add_schema("argus.GroundTruth", "jsonschema", schema.as_bytes())
            .unwrap();
        let a = w.add_channel(schema, "/a", "json", &Default::default()).unwrap();
        let b = w.add_channel(schema, "/b", "json", &Default::default()).unwrap();
        // Chunk X: id 1 at 20 ns; chunk Y (later in the file, earlier in time): ids 2 at 10 ns and 3 at 20 ns.
        for (i, (channel, t, id)) in [(a, 20, 1), (b, 20, 9), (a, 10, 2), (a, 20, 3)].into_iter().enumerate() {
            if i == 2 {
                w.flush().unwrap();
            }
            let header = mcap::records::MessageHeader {
                channel_id: channel,
                sequence: i as u32,
                log_time: t,
                publish_time: t,
            };
            w.write_to_known_channel(&header, &serde_json::to_vec(&truth(t, id)).unwrap())
                .unwrap();
        }
        w.finish().unwrap();
        let r = LogReader::open(&path).unwrap();
        let ids = |v: Vec<argus::log::Stamped<GroundTruth>>| v.iter().map(|s| s.record.target_id).collect::<Vec<_>>();
        let streamed: Vec<_> = r.read::<GroundTruth>("/a").unwrap().map(Result::unwrap).collect();
        assert_eq!(ids(streamed), [2, 1, 3], "{name}: streaming");
        assert_eq!(
            ids(r.read_all::<GroundTruth>("/a").unwrap()),
            [2, 1, 3],
            "{name}: read_all"
        );
        let all: Vec<_> = r
            .raw_messages(None)
            .unwrap()
            .map(|m| m.unwrap().channel.topic.clone())
            .collect();
        assert_eq!(all, ["/a", "/a", "/b", "/a"], "{name}: every topic");
    }
}

/// Attachments of other writers' files are listed (`argus info`), and a damaged one is corrupt.
#[test]
fn attachments_are_listed_and_their_crc_checked() {
    let dir = scratch();
    let path = dir.path().join("attached.mcap");
    let file = std::io::BufWriter::new(std::fs::File::create(&path).unwrap());
    let mut w = mcap::Writer::new(file).unwrap();
    let data = b"1 0 0\n0 1 0\n0 0 1\n".to_vec();
    w.attach(&mcap::Attachment {
        log_time: 5,
        create_time: 3,
        name: "calibration.txt".into(),
        media_type: "text/plain".into(),
        data: std::borrow::Cow::Borrowed(&data),
    })
    .unwrap();
    w.finish().unwrap();
    let r = LogReader::open(&path).unwrap();
    let a = r.attachments().unwrap();
    assert_eq!(a.len(), 1);
    assert_eq!(
        (
            a[0].name.as_str(),
            a[0].media_type.as_str(),
            a[0].log_time_ns,
            a[0].create_time_ns,
            a[0].size
        ),
        ("calibration.txt", "text/plain", 5, 3, 18)
    );
    let mut bytes = std::fs::read(&path).unwrap();
    let at = bytes.windows(data.len()).position(|w| w == &data[..]).unwrap();
    bytes[at] ^= 1;
    crate::support::without_file_crcs(&mut bytes);
    let e = LogReader::from_bytes(std::path::Path::new("attached.mcap"), bytes)
        .unwrap()
        .attachments()
        .unwrap_err();
    assert!(
        e.to_string().contains("attachment at offset") && e.to_string().contains("CRC mismatch"),
        "{e}"
    );
}

/// A file larger than the reader's blocks (1 MiB), of many chunks that overlap in time: read from disk a piece
/// at a time it gives what its bytes in memory give (records, order, statistics, metadata), and its digest is
/// the SHA-256 of its bytes.
#[test]
fn a_file_on_disk_reads_as_its_bytes_in_memory() {
    let dir = scratch();
    let path = dir.path().join("large.mcap");
    let mut w = LogWriter::create(&path).unwrap();
    let mut logs = w.channel::<Log>("/viz/log").unwrap();
    let mut a = w.channel::<GroundTruth>("/a").unwrap();
    // Hex of a fixed xorshift sequence: it hardly compresses, so the file spans several blocks.
    let mut state = 0x9e37_79b9_7f4a_7c15_u64;
    for i in 0..6000u64 {
        let mut message = String::new();
        for _ in 0..40 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            message.push_str(&format!("{state:016x}"));
        }
        let t_ns = (i % 1500) * 1_000_000;
        let line = Log {
            timestamp: Time::ZERO,
            level: LogLevel::Info,
            message,
            name: "test".into(),
            file: String::new(),
            line: 0,
        };
        w.write(&mut logs, t_ns, &line).unwrap();
        w.write(&mut a, t_ns, &truth(t_ns, i)).unwrap();
    }
    w.finish(&provenance()).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    assert!(bytes.len() > 2 << 20, "{} bytes", bytes.len());

    let on_disk = LogReader::open(&path).unwrap();
    let in_memory = LogReader::from_bytes(&path, bytes.clone()).unwrap();
    assert_eq!(
        on_disk.sha256_hex().unwrap(),
        argus::log::provenance::sha256_hex(&bytes)
    );
    assert_eq!(on_disk.sha256_hex().unwrap(), in_memory.sha256_hex().unwrap());
    assert_eq!(on_disk.verify().unwrap(), in_memory.verify().unwrap());
    assert_eq!(on_disk.metadata().unwrap(), in_memory.metadata().unwrap());
    let raw = |r: &LogReader, topics: Option<&[&str]>| -> Vec<(String, u32, u64, Vec<u8>)> {
        r.raw_messages(topics)
            .unwrap()
            .map(|m| {
                let m = m.unwrap();
                (m.channel.topic.clone(), m.sequence, m.log_time_ns, m.data)
            })
            .collect()
    };
    let all = raw(&on_disk, None);
    assert_eq!(all.len(), 12_000);
    assert!(all == raw(&in_memory, None), "every message, in the same order");
    assert!(raw(&on_disk, Some(&["/a"])) == raw(&in_memory, Some(&["/a"])));
    let read_all = on_disk.read_all::<GroundTruth>("/a").unwrap();
    assert_eq!(read_all, in_memory.read_all::<GroundTruth>("/a").unwrap());
    let streamed: Vec<_> = on_disk.read::<GroundTruth>("/a").unwrap().map(Result::unwrap).collect();
    assert_eq!(read_all, streamed);
    assert_eq!(on_disk.read_all::<Log>("/viz/log").unwrap().len(), 6000);
}

/// Regression: a file that shrinks after it was opened (another process rewriting it) is a read error naming
/// the file, not a panic or a silent short read.
#[test]
fn a_file_cut_after_it_was_opened_is_an_error_naming_it() {
    let dir = scratch();
    let path = dir.path().join("shrinking.mcap");
    let mut w = LogWriter::create(&path).unwrap();
    let mut a = w.channel::<GroundTruth>("/a").unwrap();
    for i in 0..100 {
        w.write(&mut a, i, &truth(i, i)).unwrap();
    }
    w.finish(&provenance()).unwrap();
    let r = LogReader::open(&path).unwrap();
    std::fs::OpenOptions::new()
        .write(true)
        .open(&path)
        .unwrap()
        .set_len(100)
        .unwrap();
    let e = r.read_all::<GroundTruth>("/a").unwrap_err().to_string();
    assert!(e.starts_with(&path.display().to_string()), "{e}");
    let e = r.sha256_hex().unwrap_err();
    assert!(format!("{:#}", anyhow::Error::from(e)).contains("shorter than"));
}
