//! `argus bench ingest`: what the stage contract itself costs per record on one core, the floor under any
//! ingest: parsing the raw text into records, encoding them as the JSON messages the writer writes, and
//! compressing those messages with zstd at the writer's level in chunks of the writer's size. Each step runs
//! alone over data already in memory, timed in CPU time of its thread; their sum is the least time per record
//! any ingest of those files under the contract (JSON messages, zstd chunks) can take on one core.
//!
//! A NOCrossCamera-style folder (`cameras.json`, `detections.csv`) gives the floor of `ingest nocross`
//! (`make bench-ingest` times that command). A CityFlow layout gives the floor of `ingest cityflow` over its
//! detector files and ground truth (the MOTChallenge parser's records), and runs the command itself beside it
//! (its process's CPU time, all threads) for the ratio of the two.

use crate::cli::out::outln;
use anyhow::Context;
use argus::ingest::mot::{self, MotParams};
use argus::ingest::nocross::{parse_cameras, DetectionOptions, DetectionReader};
use argus::log::writer::Compressing;
use argus::log::writer::{CHUNK_SIZE_BYTES, ZSTD_LEVEL};
use argus::log::{LogWriter, Provenance};
use argus::scene::{Detection, ImageTruth};
use serde_json::json;
use std::path::PathBuf;
use std::time::Instant;

use super::clock::{children_cpu_s, thread_cpu_s};
use crate::cli::Outcome;

#[derive(Debug, clap::Args)]
pub struct IngestArgs {
    /// A NOCrossCamera-style folder (`cameras.json`, `detections.csv`, ...), as `argus synth town` writes, or
    /// a CityFlow layout (what `argus ingest cityflow` reads; `argus synth cityflow` writes one).
    dir: PathBuf,
    /// Passes over the data per step; the figures are medians.
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u32).range(1..))]
    runs: u32,
    /// A CityFlow layout's detector file, as `ingest cityflow --det` takes it.
    #[arg(long = "det", value_name = "NAME")]
    detector: Option<String>,
    /// Print the figures as one JSON object.
    #[arg(long)]
    json: bool,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// The median over `runs` of the CPU time of this thread that `f` takes. CPU time: on a shared machine the
/// wall clock also counts the time other processes held the core.
fn time(runs: u32, f: &mut dyn FnMut() -> anyhow::Result<()>) -> anyhow::Result<f64> {
    let mut times = Vec::new();
    for _ in 0..runs {
        let start = thread_cpu_s().context("the thread's CPU clock is not readable")?;
        f()?;
        times.push(thread_cpu_s().context("the thread's CPU clock is not readable")? - start);
    }
    Ok(median(times))
}

/// The encode and compress steps over records already parsed: CPU seconds of each, the JSON bytes and the
/// compressed bytes.
struct Contract {
    encode_s: f64,
    compress_s: f64,
    json_bytes: usize,
    compressed_bytes: usize,
}

fn encode_and_compress(runs: u32, encode: &dyn Fn(&mut Vec<u8>)) -> anyhow::Result<Contract> {
    // The messages laid end to end, as the writer lays them into a chunk before compressing it.
    let mut json_bytes: Vec<u8> = Vec::new();
    let encode_s = time(runs, &mut || {
        json_bytes.clear();
        encode(&mut json_bytes);
        Ok(())
    })?;
    let mut compressed_bytes = 0usize;
    let compress_s = time(runs, &mut || {
        let mut compressor = zstd::bulk::Compressor::new(ZSTD_LEVEL as i32)?;
        compressed_bytes = 0;
        for chunk in json_bytes.chunks(CHUNK_SIZE_BYTES as usize) {
            compressed_bytes += compressor.compress(chunk)?.len();
        }
        Ok(())
    })?;
    Ok(Contract {
        encode_s,
        compress_s,
        json_bytes: json_bytes.len(),
        compressed_bytes,
    })
}

fn encode_all<T: serde::Serialize>(out: &mut Vec<u8>, records: &[T]) {
    for r in records {
        serde_json::to_writer(&mut *out, r).expect("records serialise to JSON into memory");
    }
}

pub fn bench_ingest(args: IngestArgs) -> anyhow::Result<Outcome> {
    if args.dir.join("cameras.json").is_file() {
        bench_nocross(args)
    } else {
        bench_cityflow(args)
    }
}

fn bench_nocross(args: IngestArgs) -> anyhow::Result<Outcome> {
    let read = |name: &str| {
        let path = args.dir.join(name);
        std::fs::read(&path).with_context(|| format!("reading {}", path.display()))
    };
    let cameras_text = String::from_utf8(read("cameras.json")?).context("cameras.json: not UTF-8")?;
    let cameras = parse_cameras("cameras.json", &cameras_text)?.cameras;
    let csv = read("detections.csv")?;

    let mut detections: Vec<Detection> = Vec::new();
    let parse_s = time(args.runs, &mut || {
        let reader = DetectionReader::new("detections.csv", &csv[..], &cameras, DetectionOptions::default());
        detections = reader.collect::<Result<_, _>>()?;
        Ok(())
    })?;
    let n = detections.len();
    anyhow::ensure!(n > 0, "{}: no detections", args.dir.join("detections.csv").display());
    let c = encode_and_compress(args.runs, &|out| encode_all(out, &detections))?;

    let us = |s: f64| 1e6 * s / n as f64;
    let floor_s = parse_s + c.encode_s + c.compress_s;
    let figures = json!({
        "detections": n,
        "csv_bytes": csv.len(),
        "json_bytes": c.json_bytes,
        "compressed_bytes": c.compressed_bytes,
        "parse_us_per_detection": us(parse_s),
        "encode_us_per_detection": us(c.encode_s),
        "compress_us_per_detection": us(c.compress_s),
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
        c.json_bytes as f64 / 1e6,
        c.compressed_bytes as f64 / 1e6,
        CHUNK_SIZE_BYTES / 1024
    )?;
    outln!("  parse CSV into records  {:>7.3} us of CPU per detection", us(parse_s))?;
    outln!(
        "  encode JSON messages    {:>7.3} us of CPU per detection",
        us(c.encode_s)
    )?;
    outln!(
        "  zstd the messages       {:>7.3} us of CPU per detection",
        us(c.compress_s)
    )?;
    outln!(
        "  sum (the contract's floor on one core) {:.3} us of CPU per detection = {:.0} detections/s (medians of {} runs)",
        us(floor_s),
        n as f64 / floor_s,
        args.runs
    )?;
    Ok(Outcome::Success)
}

fn bench_cityflow(args: IngestArgs) -> anyhow::Result<Outcome> {
    let (scenario, files) = crate::cli::ingest::cityflow::box_files(&args.dir, args.detector.as_deref())?;
    let mut texts = Vec::new();
    for (path, truth) in &files {
        let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        let camera = path
            .ancestors()
            .nth(2)
            .and_then(|c| c.file_name())
            .map(|c| c.to_string_lossy().into_owned())
            .unwrap_or_default();
        texts.push((path.display().to_string(), camera, text, *truth));
    }
    let text_bytes: usize = texts.iter().map(|t| t.2.len()).sum();

    // Parse: the MOTChallenge parser's records, as the ingest gets them.
    let (mut detections, mut truth): (Vec<Detection>, Vec<ImageTruth>) = (Vec::new(), Vec::new());
    let parse_s = time(args.runs, &mut || {
        detections.clear();
        truth.clear();
        let mut provenance = Provenance::new("bench ingest", &json!({}));
        for (name, camera, text, is_truth) in &texts {
            let params = MotParams {
                sequence: camera.clone(),
                frame_rate_hz: 10.0,
                allow_empty: true,
                ..MotParams::default()
            };
            if *is_truth {
                truth.extend(mot::parse_ground_truth(name, text, &params, &mut provenance)?);
            } else {
                detections.extend(mot::parse_results(name, text, &params, &mut provenance)?);
            }
        }
        Ok(())
    })?;
    let n = detections.len() + truth.len();
    anyhow::ensure!(
        n > 0,
        "{}: no boxes in the detector files or gt/gt.txt",
        args.dir.display()
    );
    let c = encode_and_compress(args.runs, &|out| {
        encode_all(out, &truth);
        encode_all(out, &detections);
    })?;
    let floor_s = parse_s + c.encode_s + c.compress_s;
    let scratch = tempfile::Builder::new().prefix("argus-bench-ingest-").tempdir()?;

    // The same records through argus's MCAP writer on this thread (what every stage writes with: the mcap
    // crate's chunks, streaming zstd at the same level, message indexes and CRCs; JSON encoding included).
    let writer_s = time(args.runs, &mut || {
        let mut w = LogWriter::create_with(&scratch.path().join("writer.mcap"), Compressing::Inline)?;
        let mut truth_channel = w.channel::<ImageTruth>("/scene/image_truth")?;
        for r in &truth {
            w.write(&mut truth_channel, r.t_ns, r)?;
        }
        let mut detections_channel = w.channel::<Detection>("/scene/detections")?;
        for r in &detections {
            w.write(&mut detections_channel, r.t_ns, r)?;
        }
        w.finish(&Provenance::new("bench ingest", &()))?;
        Ok(())
    })?;
    let writer_floor_s = parse_s + writer_s;

    // The command itself, on the same files, in a process of its own: CPU time of all its threads.
    let out = scratch.path().join("scene.mcap");
    let exe = std::env::current_exe().context("finding the argus binary")?;
    let (mut cpu, mut wall) = (Vec::new(), Vec::new());
    for _ in 0..args.runs {
        let mut command = std::process::Command::new(&exe);
        command
            .arg("-q")
            .arg("ingest")
            .arg("cityflow")
            .arg(&args.dir)
            .arg("-o")
            .arg(&out);
        if let Some(d) = &args.detector {
            command.arg("--det").arg(d);
        }
        let before = children_cpu_s().context("the children's CPU time is not readable")?;
        let start = Instant::now();
        let status = command.status().context("running argus ingest cityflow")?;
        wall.push(start.elapsed().as_secs_f64());
        anyhow::ensure!(
            status.success(),
            "argus ingest cityflow {} failed ({status})",
            args.dir.display()
        );
        cpu.push(children_cpu_s().context("the children's CPU time is not readable")? - before);
    }
    let (ingest_s, ingest_wall_s) = (median(cpu), median(wall));
    let ratio = ingest_s / floor_s;

    let us = |s: f64| 1e6 * s / n as f64;
    let figures = json!({
        "scenario": scenario,
        "detections": detections.len(),
        "truth_boxes": truth.len(),
        "text_bytes": text_bytes,
        "json_bytes": c.json_bytes,
        "compressed_bytes": c.compressed_bytes,
        "parse_us_per_box": us(parse_s),
        "encode_us_per_box": us(c.encode_s),
        "compress_us_per_box": us(c.compress_s),
        "floor_us_per_box": us(floor_s),
        "floor_boxes_per_s": n as f64 / floor_s,
        "ingest_cpu_us_per_box": us(ingest_s),
        "ingest_wall_s": ingest_wall_s,
        "ingest_over_floor": ratio,
        "writer_us_per_box": us(writer_s),
        "ingest_over_parse_and_writer": ingest_s / writer_floor_s,
        "runs": args.runs,
    });
    if args.json {
        outln!("{figures}")?;
        return Ok(Outcome::Success);
    }
    outln!(
        "{}: scenario {scenario}, {} detections + {} truth boxes, {:.1} MB of text -> {:.1} MB of JSON messages -> \
         {:.1} MB zstd (level {ZSTD_LEVEL}, {} KiB chunks)",
        args.dir.display(),
        detections.len(),
        truth.len(),
        text_bytes as f64 / 1e6,
        c.json_bytes as f64 / 1e6,
        c.compressed_bytes as f64 / 1e6,
        CHUNK_SIZE_BYTES / 1024
    )?;
    outln!("  parse MOT text into records  {:>7.3} us of CPU per box", us(parse_s))?;
    outln!(
        "  encode JSON messages         {:>7.3} us of CPU per box",
        us(c.encode_s)
    )?;
    outln!(
        "  zstd the messages            {:>7.3} us of CPU per box",
        us(c.compress_s)
    )?;
    outln!(
        "  sum (the contract's floor on one core) {:.3} us of CPU per box = {:.0} boxes/s",
        us(floor_s),
        n as f64 / floor_s
    )?;
    outln!(
        "  argus ingest cityflow (the command, its process's CPU) {:.3} us per box = {:.0} boxes/s, {:.2} s wall",
        us(ingest_s),
        n as f64 / ingest_s,
        ingest_wall_s
    )?;
    outln!(
        "  ingest / floor {ratio:.2} (target at most 1.5; medians of {} runs)",
        args.runs
    )?;
    outln!(
        "  the same records through argus's MCAP writer (encode, the mcap crate's chunks and zstd, indexes) \
         {:.3} us of CPU per box: {:.2} x encode + zstd alone",
        us(writer_s),
        writer_s / (c.encode_s + c.compress_s)
    )?;
    outln!("  ingest / (parse + the writer) {:.2}", ingest_s / writer_floor_s)?;
    Ok(Outcome::Success)
}
