//! `argus bench tracklets`: the tracklets stage's phases and the floor the stage contract sets under them.

use super::clock::timed;
use crate::cli::out::outln;
use crate::cli::Outcome;
use anyhow::Context;
use argus::log::{LogReader, Provenance};
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub(super) struct TrackletsBenchArgs {
    /// Scene file (what `argus ingest` writes), e.g. make bench-tracklets's target/bench-tracklets/town.mcap.
    scene: PathBuf,
    /// Where to write the tracklets (overwritten).
    #[arg(long, short, default_value = "target/bench-tracklets/bench.mcap")]
    out: PathBuf,
    /// Also time decoding into owned `argus.Detection` records (the generic reader's way), for comparison.
    #[arg(long)]
    owned: bool,
}

pub(super) fn bench_tracklets(args: TrackletsBenchArgs) -> anyhow::Result<Outcome> {
    use crate::cli::input::records;
    use crate::cli::tracklets::{compact_detections, write_output};
    use argus::scene::traffic::ImageArea;
    use argus::scene::{Camera, Detection};
    use argus::tracklets::{track_compact, TrackletParams};
    use rayon::prelude::*;

    let threads = rayon::current_num_threads();
    let mut rows: Vec<(&str, f64, Option<f64>)> = Vec::new();
    let (bytes, wall, cpu) =
        timed(|| std::fs::read(&args.scene).with_context(|| format!("reading {}", args.scene.display())))?;
    rows.push(("read the file", wall, cpu));
    let (_, wall, cpu) = timed(|| Ok(argus::log::provenance::sha256_hex(&bytes)))?;
    rows.push(("SHA-256 of the file", wall, cpu));
    let (reader, wall, cpu) = timed(|| Ok(LogReader::from_bytes(&args.scene, bytes)?))?;
    rows.push(("open (summary)", wall, cpu));
    let cameras: Vec<Camera> = records(&reader, "/scene/cameras")?;
    let areas: Vec<ImageArea> = records(&reader, "/scene/areas")?;
    let (n, wall, cpu) = timed(|| {
        Ok(reader
            .read_all_as::<Detection, ()>("/scene/detections", |_| Ok(()))?
            .len())
    })?;
    rows.push(("decompress detections' chunks", wall, cpu));
    let (detections, wall, cpu) = timed(|| compact_detections(&reader, &cameras))?;
    rows.push(("decompress + decode (compact)", wall, cpu));
    if args.owned {
        let (owned, wall, cpu) = timed(|| Ok(reader.read_all::<Detection>("/scene/detections")?))?;
        rows.push(("decompress + decode (owned)", wall, cpu));
        // The compact decoder must give what the owned one gives, message for message.
        let index = argus::tracklets::camera_index(&cameras);
        let differ = owned
            .iter()
            .zip(&detections)
            .position(|(o, c)| argus::tracklets::CompactDetection::of(&o.record, &index) != c.record);
        if owned.len() != detections.len() || differ.is_some() {
            anyhow::bail!("the compact decoder disagrees with the owned one (at message {differ:?})");
        }
    }
    drop(reader);
    let params = TrackletParams::default();
    let (out, wall, cpu) = timed(|| {
        track_compact(&cameras, &areas, detections.iter().map(|s| &s.record), &params)
            .map_err(|e| anyhow::anyhow!("tracklets: {e}"))
    })?;
    rows.push(("track", wall, cpu));
    drop(detections);
    let (encoded, wall, cpu) = timed(|| {
        let mut messages: Vec<Vec<u8>> = out
            .tracklets
            .par_iter()
            .map(|t| serde_json::to_vec(t).expect("JSON"))
            .collect();
        messages.par_extend(out.viz.par_iter().map(|(_, u)| serde_json::to_vec(u).expect("JSON")));
        Ok(messages)
    })?;
    rows.push(("encode the output (JSON)", wall, cpu));
    let json_bytes: usize = encoded.iter().map(Vec::len).sum();
    // The writer's chunks: messages gathered to 512 KiB, each compressed at zstd level 3 on one thread.
    let (compressed, wall, cpu) = timed(|| {
        let mut compressor = zstd::bulk::Compressor::new(argus::log::writer::ZSTD_LEVEL as i32)?;
        let (mut chunk, mut total) = (Vec::new(), 0usize);
        for m in &encoded {
            chunk.extend_from_slice(m);
            if chunk.len() as u64 >= argus::log::writer::CHUNK_SIZE_BYTES {
                total += compressor.compress(&chunk)?.len();
                chunk.clear();
            }
        }
        total += compressor.compress(&chunk)?.len();
        Ok(total)
    })?;
    rows.push(("zstd of the output (one thread)", wall, cpu));
    drop(encoded);
    let provenance = Provenance::new("tracklets", &params);
    let (_, wall, cpu) = timed(|| write_output(&args.out, &out, &provenance))?;
    rows.push(("write (encode + zstd + MCAP)", wall, cpu));

    outln!(
        "argus tracklets phases on {} ({n} detections, {threads} threads; output {:.0} MB of JSON, {:.0} MB compressed):",
        args.scene.display(),
        json_bytes as f64 / 1e6,
        compressed as f64 / 1e6
    )?;
    outln!(
        "  {:<34} {:>8} {:>8} {:>14}",
        "phase",
        "wall s",
        "CPU s",
        "detections/s"
    )?;
    for (name, wall, cpu) in &rows {
        let cpu = cpu.map_or("-".to_string(), |c| format!("{c:.2}"));
        outln!("  {name:<34} {wall:>8.2} {cpu:>8} {:>14.0}", n as f64 / wall)?;
    }
    // What any tracker pays under the stage contract: the phases above but tracking and the writer's own.
    let floor_phases = [
        "read the file",
        "SHA-256 of the file",
        "open (summary)",
        "decompress + decode (compact)",
        "encode the output (JSON)",
        "zstd of the output (one thread)",
    ];
    let floor: Vec<_> = rows.iter().filter(|r| floor_phases.contains(&r.0)).collect();
    let wall: f64 = floor.iter().map(|r| r.1).sum();
    outln!(
        "  contract floor (read, digest, decompress + decode, encode, compress; no tracking), one after another: \
         {wall:.2} s, {:.0} detections/s",
        n as f64 / wall
    )?;
    if let Some(cpu) = floor.iter().map(|r| r.2).sum::<Option<f64>>() {
        outln!(
            "  the same as CPU: {cpu:.2} s; spread perfectly over {threads} threads: {:.2} s, {:.0} detections/s",
            cpu / threads as f64,
            n as f64 * threads as f64 / cpu
        )?;
    }
    Ok(Outcome::Success)
}
