//! `argus bench log`: writing and reading back N small records through the log layer.

use crate::cli::out::outln;
use crate::cli::{Outcome, Ui};
use anyhow::Context;
use argus::bench::{record, BenchRecord};
use argus::log::{LogReader, LogWriter, Provenance};
use serde_json::json;
use std::path::PathBuf;
use std::time::Instant;

#[derive(Debug, clap::Args)]
pub(super) struct LogArgs {
    /// How many records.
    #[arg(long, default_value_t = 1_000_000)]
    records: u64,
    /// Where to write the file (kept afterwards, so that other readers can be timed on it).
    #[arg(long, short, default_value = "target/bench-log.mcap")]
    out: PathBuf,
    /// Print the figures as one JSON object.
    #[arg(long)]
    json: bool,
}

pub(super) fn bench_log(args: LogArgs, ui: &Ui) -> anyhow::Result<Outcome> {
    if let Some(dir) = args.out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let records: Vec<BenchRecord> = (0..args.records).map(record).collect();
    let json_bytes: u64 = records
        .iter()
        .map(|r| serde_json::to_vec(r).map_or(0, |v| v.len() as u64))
        .sum();

    let bar = ui.progress(Some(args.records), "bench log: writing", "records");
    let start = Instant::now();
    let mut writer = LogWriter::create(&args.out)?;
    let mut channel = writer.channel::<BenchRecord>("/bench/records")?;
    for (i, r) in records.iter().enumerate() {
        writer.write(&mut channel, r.t_ns, r)?;
        if i % 65536 == 0 {
            bar.set_position(i as u64);
        }
    }
    writer.finish(&Provenance::new("bench log", &json!({"records": args.records})))?;
    let write_s = start.elapsed().as_secs_f64();
    bar.finish_and_clear();

    // Read + decode three ways: streaming on one thread, and chunk-parallel on one and on two threads.
    let expected: u64 = records.iter().map(|r| r.track_id).fold(0, u64::wrapping_add);
    let check = |count: usize, checksum: u64| -> anyhow::Result<()> {
        anyhow::ensure!(
            count as u64 == args.records,
            "read back {count} records, wrote {}",
            args.records
        );
        anyhow::ensure!(checksum == expected, "records read back differ from those written");
        Ok(())
    };
    let start = Instant::now();
    let reader = LogReader::open(&args.out)?;
    let (mut count, mut checksum) = (0, 0u64);
    for r in reader.read::<BenchRecord>("/bench/records")? {
        count += 1;
        checksum = checksum.wrapping_add(r?.record.track_id);
    }
    check(count, checksum)?;
    let read_s = start.elapsed().as_secs_f64();
    let mut parallel_s = Vec::new();
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build()?;
        let start = Instant::now();
        let reader = LogReader::open(&args.out)?;
        let all = pool.install(|| reader.read_all::<BenchRecord>("/bench/records"))?;
        check(
            all.len(),
            all.iter().map(|s| s.record.track_id).fold(0, u64::wrapping_add),
        )?;
        parallel_s.push(start.elapsed().as_secs_f64());
    }

    let file_bytes = std::fs::metadata(&args.out)?.len();
    let mb = json_bytes as f64 / 1e6;
    let figures = json!({
        "records": args.records,
        "json_mb": mb,
        "file_mb": file_bytes as f64 / 1e6,
        "write_s": write_s,
        "write_records_per_s": args.records as f64 / write_s,
        "write_mb_per_s": mb / write_s,
        "read_decode_s": read_s,
        "read_decode_records_per_s": args.records as f64 / read_s,
        "read_decode_mb_per_s": mb / read_s,
        "read_all_1_thread_records_per_s": args.records as f64 / parallel_s[0],
        "read_all_2_threads_records_per_s": args.records as f64 / parallel_s[1],
    });
    if args.json {
        outln!("{figures}")?;
    } else {
        outln!(
            "{} records, {:.1} MB of JSON, file {:.1} MB ({})",
            args.records,
            mb,
            file_bytes as f64 / 1e6,
            args.out.display()
        )?;
        let rows = [
            ("write", write_s),
            ("read + decode, streaming", read_s),
            ("read_all, 1 thread", parallel_s[0]),
            ("read_all, 2 threads", parallel_s[1]),
        ];
        for (name, seconds) in rows {
            let rate = args.records as f64 / seconds;
            outln!("  {name:<26} {rate:>10.0} records/s {:>8.1} MB/s", mb / seconds)?;
        }
    }
    Ok(Outcome::Success)
}
