//! `argus bench ingest`: what the stage contract itself costs per detection on one core, beside the whole
//! ingest (`make bench-ingest` times that): parsing `detections.csv` into records, encoding them as the JSON
//! messages the writer writes, and compressing those messages with zstd at the writer's level in chunks of the
//! writer's size. Each step runs alone over data already in memory, timed in CPU time of its thread; their sum is the least time per detection
//! any NOCrossCamera-to-MCAP ingest under the contract (JSON messages, zstd chunks) can take on one core.

use crate::cli::out::outln;
use anyhow::Context;
use argus::ingest::nocross::{parse_cameras, DetectionOptions, DetectionReader};
use argus::log::writer::{CHUNK_SIZE_BYTES, ZSTD_LEVEL};
use argus::scene::Detection;
use serde_json::json;
use std::path::PathBuf;

use super::clock::thread_cpu_s;
use crate::cli::Outcome;

#[derive(Debug, clap::Args)]
pub struct IngestArgs {
    /// A NOCrossCamera-style folder (`cameras.json`, `detections.csv`, ...), as `argus synth town` writes.
    dir: PathBuf,
    /// Passes over the data per step; the figures are medians.
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u32).range(1..))]
    runs: u32,
    /// Print the figures as one JSON object.
    #[arg(long)]
    json: bool,
}

pub fn bench_ingest(args: IngestArgs) -> anyhow::Result<Outcome> {
    let read = |name: &str| {
        let path = args.dir.join(name);
        std::fs::read(&path).with_context(|| format!("reading {}", path.display()))
    };
    let cameras_text = String::from_utf8(read("cameras.json")?).context("cameras.json: not UTF-8")?;
    let cameras = parse_cameras("cameras.json", &cameras_text)?.cameras;
    let csv = read("detections.csv")?;
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    // CPU time of this thread: on a shared machine the wall clock also counts the time other processes held
    // the core.
    let time = |f: &mut dyn FnMut() -> anyhow::Result<()>| -> anyhow::Result<f64> {
        let mut times = Vec::new();
        for _ in 0..args.runs {
            let start = thread_cpu_s().context("the thread's CPU clock is not readable")?;
            f()?;
            times.push(thread_cpu_s().context("the thread's CPU clock is not readable")? - start);
        }
        Ok(median(times))
    };

    let mut detections: Vec<Detection> = Vec::new();
    let parse_s = time(&mut || {
        let reader = DetectionReader::new("detections.csv", &csv[..], &cameras, DetectionOptions::default());
        detections = reader.collect::<Result<_, _>>()?;
        Ok(())
    })?;
    let n = detections.len();
    anyhow::ensure!(n > 0, "{}: no detections", args.dir.join("detections.csv").display());

    // The messages laid end to end, as the writer lays them into a chunk before compressing it.
    let mut json_bytes: Vec<u8> = Vec::new();
    let encode_s = time(&mut || {
        json_bytes.clear();
        for d in &detections {
            serde_json::to_writer(&mut json_bytes, d).expect("records serialise to JSON into memory");
        }
        Ok(())
    })?;

    let mut compressed = 0usize;
    let compress_s = time(&mut || {
        let mut compressor = zstd::bulk::Compressor::new(ZSTD_LEVEL as i32)?;
        compressed = 0;
        for chunk in json_bytes.chunks(CHUNK_SIZE_BYTES as usize) {
            compressed += compressor.compress(chunk)?.len();
        }
        Ok(())
    })?;

    let us = |s: f64| 1e6 * s / n as f64;
    let floor_s = parse_s + encode_s + compress_s;
    let figures = json!({
        "detections": n,
        "csv_bytes": csv.len(),
        "json_bytes": json_bytes.len(),
        "compressed_bytes": compressed,
        "parse_us_per_detection": us(parse_s),
        "encode_us_per_detection": us(encode_s),
        "compress_us_per_detection": us(compress_s),
        "floor_us_per_detection": us(floor_s),
        "floor_detections_per_s": n as f64 / floor_s,
        "runs": args.runs,
    });
    if args.json {
        outln!("{figures}")?;
        return Ok(Outcome::Success);
    }
    outln!(
        "{}: {n} detections, {:.1} MB of CSV -> {:.1} MB of JSON messages -> {:.1} MB zstd (level {ZSTD_LEVEL}, \
         {} KiB chunks)",
        args.dir.display(),
        csv.len() as f64 / 1e6,
        json_bytes.len() as f64 / 1e6,
        compressed as f64 / 1e6,
        CHUNK_SIZE_BYTES / 1024
    )?;
    outln!("  parse CSV into records  {:>7.3} us of CPU per detection", us(parse_s))?;
    outln!(
        "  encode JSON messages    {:>7.3} us of CPU per detection",
        us(encode_s)
    )?;
    outln!(
        "  zstd the messages       {:>7.3} us of CPU per detection",
        us(compress_s)
    )?;
    outln!(
        "  sum (the contract's floor on one core) {:.3} us of CPU per detection = {:.0} detections/s (medians of {} runs)",
        us(floor_s),
        n as f64 / floor_s,
        args.runs
    )?;
    Ok(Outcome::Success)
}
