//! `argus tracklets`: a scene's detections into conservative single-camera tracklets (`tracklets.mcap`).

use crate::cli::ingest::{report_diagnostics, write_all};
use crate::cli::input::{expect_kind, read_config, records, Kind};
use crate::cli::{Outcome, Ui};
use argus::config;
use argus::log::provenance::sha256_hex;
use argus::log::{LogReader, LogWriter, Provenance, Record, Stamped};
use argus::scene::traffic::ImageArea;
use argus::scene::{BoxPx, Camera, Detection};
use argus::tracklets::{self, CompactDetection, TrackletParams, HISTOGRAM_BINS};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

#[derive(Debug, clap::Args)]
#[command(after_help = "\
Per camera (cameras in parallel), each track is a constant-velocity Kalman filter on the image box (centre, \
width, height). A detection is a candidate for a track when it lies in the track's chi-square gate and its \
colour histogram is close enough to the track's mean; candidates cost their negative log-likelihood (box \
plus colour) and are paired by an optimal assignment. A pair is linked only when every other candidate of \
the track and of the detection costs at least --margin-nats more; otherwise the track ends and the \
detection starts a new tracklet (fragments are cheap, wrong merges are not). Detections' own track ids are \
not used.

Reads /scene/cameras, /scene/detections and /scene/areas (when present). Writes /tracklets \
(argus.Tracklet, at each tracklet's start), /tracklets/summary (argus.TrackletSummary per camera, at time \
0) and /viz/tracklets (foxglove.SceneUpdate: ground paths and ids, at each tracklet's end).")]
pub struct Args {
    /// Scene file (what `argus ingest` writes).
    scene: PathBuf,
    /// Output tracklets file.
    #[arg(short, long, value_name = "FILE")]
    out: PathBuf,
    /// TOML file of parameters (the flags' names with underscores); flags override it.
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// White acceleration of box centre and size, px²/s³: larger follows faster changes of image velocity
    /// but widens every gate [default: 1000].
    #[arg(long, value_name = "PX2_PER_S3")]
    process_noise_px2_per_s3: Option<f64>,
    /// Standard deviation of each edge of a detected box, px [default: 3].
    #[arg(long, value_name = "PX")]
    measurement_noise_px: Option<f64>,
    /// Standard deviation of a box edge on the image border (where the image may have cut the box off),
    /// px: large, so that a box leaving the image shrinks without pulling its track along [default: 200].
    #[arg(long, value_name = "PX")]
    border_edge_noise_px: Option<f64>,
    /// Standard deviation of a new track's velocity, px/s: how far a tracklet's second detection may be from
    /// its first [default: 200].
    #[arg(long, value_name = "PX_PER_S")]
    initial_velocity_sd_px_per_s: Option<f64>,
    /// Standard deviation of a new track's rate of change of box width and height, px/s [default: 50].
    #[arg(long, value_name = "PX_PER_S")]
    initial_size_rate_sd_px_per_s: Option<f64>,
    /// Chance that a right detection falls in its track's gate, in (0, 1); the gate is the chi-square
    /// quantile with 4 degrees of freedom. Larger: fewer fragments, more candidates [default: 0.99].
    #[arg(long, value_name = "P")]
    gate_probability: Option<f64>,
    /// Largest Bhattacharyya distance between a detection's HSV histogram and its track's mean, in [0, 1]
    /// [default: 0.4].
    #[arg(long, value_name = "D")]
    max_colour_distance: Option<f64>,
    /// Scale of the colour term in a pair's cost (same-target Bhattacharyya distance as a standard
    /// deviation) [default: 0.1].
    #[arg(long, value_name = "D")]
    colour_distance_sd: Option<f64>,
    /// Smallest cost gap, nats, between a pair and every other candidate of its track and its detection for
    /// the link to be made. Larger: more fragments, fewer wrong merges [default: 2].
    #[arg(long, value_name = "NATS")]
    margin_nats: Option<f64>,
    /// A track ends after this many consecutive frames without a detection, frames [default: 3].
    #[arg(long, value_name = "FRAMES")]
    max_missed_frames: Option<u64>,
    /// How long a finished tracklet stays drawn on /viz/tracklets, seconds [default: 10].
    #[arg(long, value_name = "S")]
    viz_lifetime_s: Option<f64>,
    /// Where a track's position and velocity live: `image` (the box centre in px, any source) or `ground`
    /// (the ground plane in metres through each camera's calibration, for low frame rates and strong
    /// perspective; the box size stays in px). `ground` is also chosen by a `[ground]` table in --config or
    /// by any --ground-* flag [default: image].
    #[arg(long, value_enum, value_name = "SPACE")]
    motion: Option<MotionSpace>,
    /// Ground motion: white acceleration of the ground position, m²/s³ [default: 1, a walking person].
    #[arg(long, value_name = "M2_PER_S3")]
    ground_process_noise_m2_per_s3: Option<f64>,
    /// Ground motion: standard deviation of a new track's ground velocity per axis, m/s [default: 1].
    #[arg(long, value_name = "M_PER_S")]
    ground_initial_velocity_sd_mps: Option<f64>,
    /// Ground motion: standard deviation of the ground point beyond the edges' pixel noise carried
    /// through the calibration, m [default: 0.15].
    #[arg(long, value_name = "M")]
    ground_measurement_noise_m: Option<f64>,
}

/// The tracker's motion space (`--motion`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum MotionSpace {
    Image,
    Ground,
}

pub fn run(args: Args, ui: &Ui) -> anyhow::Result<Outcome> {
    let file = read_config(args.config.as_deref())?;
    let flags = argus::flags! {
        "process_noise_px2_per_s3" => args.process_noise_px2_per_s3,
        "measurement_noise_px" => args.measurement_noise_px,
        "border_edge_noise_px" => args.border_edge_noise_px,
        "initial_velocity_sd_px_per_s" => args.initial_velocity_sd_px_per_s,
        "initial_size_rate_sd_px_per_s" => args.initial_size_rate_sd_px_per_s,
        "gate_probability" => args.gate_probability,
        "max_colour_distance" => args.max_colour_distance,
        "colour_distance_sd" => args.colour_distance_sd,
        "margin_nats" => args.margin_nats,
        "max_missed_frames" => args.max_missed_frames,
        "viz_lifetime_s" => args.viz_lifetime_s,
    }?;
    let ground_flags = argus::flags! {
        "process_noise_m2_per_s3" => args.ground_process_noise_m2_per_s3,
        "initial_velocity_sd_mps" => args.ground_initial_velocity_sd_mps,
        "measurement_noise_m" => args.ground_measurement_noise_m,
    }?;
    let flags = with_ground_flags(flags, ground_flags, args.motion)?;
    let mut params: TrackletParams = config::resolve(file.as_ref().map(|(n, t)| (n.as_str(), t.as_str())), flags)?;
    if args.motion == Some(MotionSpace::Image) {
        params.ground = None;
    }
    params.validate().map_err(|e| anyhow::anyhow!("tracklets: {e}"))?;

    let mut provenance = Provenance::new("tracklets", &params);
    if let Some((name, text)) = &file {
        provenance.add_input(Path::new(name), text.as_bytes());
    }
    let reader = LogReader::open(&args.scene)?;
    expect_kind(&reader, "tracklets", Kind::Scene)?;
    // A shard of `argus split` stands for its scene: the tracklets say so (see `argus merge`).
    if let Some(input) = reader.provenance()? {
        provenance.carry_sources(&input);
    }
    // The input's digest is computed while its detections are decoded.
    let (sha256, read) = rayon::join(
        || sha256_hex(reader.bytes()),
        || -> anyhow::Result<_> {
            let cameras: Vec<Camera> = records(&reader, "/scene/cameras")?;
            let areas: Vec<ImageArea> = records(&reader, "/scene/areas")?;
            let detections = compact_detections(&reader, &cameras)?;
            Ok((cameras, areas, detections))
        },
    );
    let (cameras, areas, detections) = read?;
    // The file's bytes are not needed once decoded (the largest scenes are as large as their detections).
    drop(reader);
    provenance.add_input_digest(&args.scene, sha256);
    if cameras.is_empty() {
        anyhow::bail!(
            "tracklets: {}: topic /scene/cameras has no argus.Camera records; expected the scene's cameras",
            args.scene.display()
        );
    }

    let out = tracklets::track_compact(&cameras, &areas, detections.iter().map(|s| &s.record), &params)
        .map_err(|e| anyhow::anyhow!("tracklets: {e}"))?;
    drop(detections);
    for d in &out.diagnostics {
        provenance.add_diagnostic(&d.code, d.count, d.detail.clone());
    }

    let path = write_output(&args.out, &out, &provenance)?;
    report_diagnostics(&provenance, ui);
    let sum = |f: fn(&argus::tracklets::TrackletSummary) -> u64| out.summaries.iter().map(f).sum::<u64>();
    ui.note(&format!(
        "wrote {}: {} tracklets ({} of one detection) from {} detections of {} cameras; {} links made, {} refused as ambiguous",
        path.display(),
        out.tracklets.len(),
        sum(|s| s.single_detection_tracklets),
        sum(|s| s.detections),
        cameras.len(),
        sum(|s| s.links),
        sum(|s| s.ambiguous_links_refused),
    ));
    Ok(Outcome::Success)
}

/// The command line's parameters with the ground model's (`ground`, an object of the --ground-* flags) when
/// `--motion ground` or a --ground-* flag asks for it; `--motion image` with a --ground-* flag is refused.
fn with_ground_flags(
    mut flags: serde_json::Value,
    ground: serde_json::Value,
    motion: Option<MotionSpace>,
) -> anyhow::Result<serde_json::Value> {
    let any_ground_flag = ground.as_object().is_some_and(|g| !g.is_empty());
    if motion == Some(MotionSpace::Image) && any_ground_flag {
        anyhow::bail!(
            "tracklets: the --ground-* flags set the ground motion model; they cannot go with --motion image"
        );
    }
    if motion == Some(MotionSpace::Ground) || any_ground_flag {
        if let Some(map) = flags.as_object_mut() {
            map.insert("ground".into(), ground);
        }
    }
    Ok(flags)
}

/// Writes the stage's output file: tracklets, summaries, viz, provenance.
pub(crate) fn write_output(
    path: &Path,
    out: &tracklets::TrackletOutput,
    provenance: &Provenance,
) -> anyhow::Result<PathBuf> {
    // The tracklets of a shard are merged by the next job: written as a shard.
    let mut w = if provenance.sources.is_empty() {
        LogWriter::create(path)?
    } else {
        LogWriter::create_shard(path)?
    };
    let tracklets: Vec<_> = out.tracklets.iter().map(|t| (t.start_ns, t)).collect();
    write_par(&mut w, "/tracklets", &tracklets)?;
    write_all(&mut w, "/tracklets/summary", out.summaries.iter().map(|s| (0, s)))?;
    let viz: Vec<_> = out.viz.iter().map(|(t, u)| (*t, u)).collect();
    write_par(&mut w, "/viz/tracklets", &viz)?;
    Ok(w.finish(provenance)?)
}

/// As `write_all` (a channel only when there are records), encoding in parallel ([`LogWriter::write_par`]).
fn write_par<T: Record + Sync>(w: &mut LogWriter, topic: &str, records: &[(u64, &T)]) -> anyhow::Result<()> {
    if !records.is_empty() {
        let mut channel = w.channel::<T>(topic)?;
        w.write_par(&mut channel, records)?;
    }
    Ok(())
}

/// The scene's detections in the tracker's form, decoded chunk-parallel straight from the messages' bytes
/// (no owned `Detection` per message), in log-time order.
pub(crate) fn compact_detections(
    reader: &LogReader,
    cameras: &[Camera],
) -> anyhow::Result<Vec<Stamped<CompactDetection>>> {
    let index = tracklets::camera_index(cameras);
    Ok(reader.read_all_as::<Detection, _>("/scene/detections", |data| decode_compact(data, &index))?)
}

/// Decodes one `argus.Detection` message. It refuses what decoding a [`Detection`] refuses (same fields,
/// types, required fields, no unknown ones), and where its borrowed form cannot take a message (a string
/// with escapes) or refuses it, the message is decoded as a `Detection`: the same record, or the same error.
fn decode_compact(data: &[u8], cameras: &HashMap<&str, usize>) -> Result<CompactDetection, (String, String)> {
    if let Some(d) = fast::detection(data, cameras) {
        return Ok(d);
    }
    match serde_json::from_slice::<DetectionFields<'_>>(data) {
        Ok(f) => Ok(CompactDetection {
            t_ns: f.t_ns,
            frame: f.frame,
            camera: tracklets::camera_ref(f.camera_id, cameras),
            box_in_image: f.box_in_image,
            class: f.class.map(|c| c.as_bytes().into()),
            size_m: f.size_m,
            hsv_histogram: f.hsv_histogram.0,
            point_in_world_m: f.point_in_world_m,
        }),
        Err(_) => argus::log::reader::decode::<Detection>(data).map(|d| CompactDetection::of(&d, cameras)),
    }
}

/// The common case of [`decode_compact`]: a message exactly as argus writes an `argus.Detection` (serde's
/// field order, no spaces, absent optional fields left out, strings without escapes). Anything else gives
/// `None` and goes to serde. Numbers follow JSON's grammar and are rounded correctly (an exact division
/// where the decimal has at most 15 digits and 22 decimals, as serde_json's fast path, else the standard
/// library's parser), so they have the bits serde_json gives them.
mod fast {
    use argus::scene::BoxPx;
    use argus::tracklets::{self, CompactDetection, HISTOGRAM_BINS};
    use std::collections::HashMap;

    struct Cursor<'a> {
        bytes: &'a [u8],
    }

    /// Powers of ten that are exact in an f64.
    const POW10: [f64; 23] = [
        1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18, 1e19,
        1e20, 1e21, 1e22,
    ];

    impl<'a> Cursor<'a> {
        fn eat(&mut self, expected: &[u8]) -> Option<()> {
            self.bytes = self.bytes.strip_prefix(expected)?;
            Some(())
        }

        /// Eats `expected` if it comes next.
        fn eat_if(&mut self, expected: &[u8]) -> bool {
            self.eat(expected).is_some()
        }

        fn digits(&mut self) -> &'a [u8] {
            let n = self.bytes.iter().take_while(|b| b.is_ascii_digit()).count();
            let (d, rest) = self.bytes.split_at(n);
            self.bytes = rest;
            d
        }

        /// An unsigned integer without fraction or exponent (what serde_json takes for a u64).
        fn u64(&mut self) -> Option<u64> {
            let d = self.digits();
            if d.is_empty() || (d.len() > 1 && d[0] == b'0') || matches!(self.bytes.first(), Some(b'.' | b'e' | b'E')) {
                return None;
            }
            d.iter()
                .try_fold(0u64, |v, &c| v.checked_mul(10)?.checked_add(u64::from(c - b'0')))
        }

        /// A JSON number as an f64, correctly rounded; `None` when out of range.
        fn f64(&mut self) -> Option<f64> {
            let start = self.bytes;
            let negative = self.eat_if(b"-");
            let int = self.digits();
            if int.is_empty() || (int.len() > 1 && int[0] == b'0') {
                return None;
            }
            let frac = if self.eat_if(b".") {
                let f = self.digits();
                if f.is_empty() {
                    return None;
                }
                f
            } else {
                &[]
            };
            let exponent = matches!(self.bytes.first(), Some(b'e' | b'E'));
            if exponent {
                self.bytes = &self.bytes[1..];
                if !self.eat_if(b"+") {
                    self.eat_if(b"-");
                }
                if self.digits().is_empty() {
                    return None;
                }
            }
            let text = &start[..start.len() - self.bytes.len()];
            let digits = int.len() + frac.len();
            let v = if !exponent && digits <= 15 && frac.len() < POW10.len() {
                // Below 10^15 < 2^53 the digits are exact, and so is 10^k: one correctly rounded division.
                let significand = int.iter().chain(frac).fold(0u64, |v, &c| v * 10 + u64::from(c - b'0'));
                let v = significand as f64 / POW10[frac.len()];
                if negative {
                    -v
                } else {
                    v
                }
            } else {
                std::str::from_utf8(text).ok()?.parse::<f64>().ok()?
            };
            v.is_finite().then_some(v)
        }

        /// A string without escapes or control characters, then its closing quote.
        fn str(&mut self) -> Option<&'a str> {
            let n = self.bytes.iter().position(|&b| b == b'"' || b == b'\\' || b < 0x20)?;
            if self.bytes[n] != b'"' {
                return None;
            }
            let s = std::str::from_utf8(&self.bytes[..n]).ok()?;
            self.bytes = &self.bytes[n + 1..];
            Some(s)
        }

        /// `N` numbers and the closing bracket (the opening one eaten).
        fn array<const N: usize>(&mut self) -> Option<[f64; N]> {
            let mut out = [0.0; N];
            for (k, v) in out.iter_mut().enumerate() {
                if k > 0 {
                    self.eat(b",")?;
                }
                *v = self.f64()?;
            }
            self.eat(b"]")?;
            Some(out)
        }

        /// Numbers to the closing bracket (the opening one eaten), kept when there are exactly N.
        fn histogram<const N: usize>(&mut self) -> Option<Option<[f64; N]>> {
            let mut out = [0.0; N];
            let mut n = 0;
            if !self.eat_if(b"]") {
                loop {
                    let v = self.f64()?;
                    if let Some(slot) = out.get_mut(n) {
                        *slot = v;
                    }
                    n += 1;
                    if self.eat_if(b"]") {
                        break;
                    }
                    self.eat(b",")?;
                }
            }
            Some((n == N).then_some(out))
        }
    }

    pub fn detection(data: &[u8], cameras: &HashMap<&str, usize>) -> Option<CompactDetection> {
        let mut c = Cursor { bytes: data };
        c.eat(b"{\"t_ns\":")?;
        let t_ns = c.u64()?;
        c.eat(b",\"frame\":")?;
        let frame = c.u64()?;
        c.eat(b",\"camera_id\":\"")?;
        let camera_id = c.str()?;
        if c.eat_if(b",\"track_id\":") {
            c.u64()?;
        }
        c.eat(b",\"box_in_image\":{\"left_px\":")?;
        let left_px = c.f64()?;
        c.eat(b",\"top_px\":")?;
        let top_px = c.f64()?;
        c.eat(b",\"width_px\":")?;
        let width_px = c.f64()?;
        c.eat(b",\"height_px\":")?;
        let height_px = c.f64()?;
        c.eat(b"},\"score\":")?;
        c.f64()?;
        let class = if c.eat_if(b",\"class\":\"") {
            Some(c.str()?)
        } else {
            None
        };
        let size_m = if c.eat_if(b",\"size_m\":[") {
            Some(c.array::<3>()?)
        } else {
            None
        };
        let hsv_histogram = if c.eat_if(b",\"hsv_histogram\":[") {
            c.histogram::<HISTOGRAM_BINS>()?
        } else {
            None
        };
        let point_in_world_m = if c.eat_if(b",\"point_in_world_m\":[") {
            Some(c.array::<2>()?)
        } else {
            None
        };
        c.eat(b"}")?;
        if !c.bytes.is_empty() {
            return None;
        }
        Some(CompactDetection {
            t_ns,
            frame,
            camera: tracklets::camera_ref(camera_id, cameras),
            box_in_image: BoxPx {
                left_px,
                top_px,
                width_px,
                height_px,
            },
            class: class.map(|c| c.as_bytes().into()),
            size_m,
            hsv_histogram,
            point_in_world_m,
        })
    }
}

/// The fields of an `argus.Detection` message (see [`Detection`]), its strings borrowed from the bytes.
#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct DetectionFields<'a> {
    t_ns: u64,
    frame: u64,
    camera_id: &'a str,
    /// Checked, not used (the tracker never reads source track ids).
    #[serde(default, rename = "track_id")]
    _track_id: Option<u64>,
    box_in_image: BoxPx,
    /// Checked, not used.
    #[serde(rename = "score")]
    _score: f64,
    #[serde(default)]
    class: Option<&'a str>,
    #[serde(default)]
    size_m: Option<[f64; 3]>,
    #[serde(default)]
    hsv_histogram: Histogram,
    #[serde(default)]
    point_in_world_m: Option<[f64; 2]>,
}

/// A JSON array of numbers, kept when it has the tracker's [`HISTOGRAM_BINS`] bins (as `Detection`'s
/// `Vec<f64>` accepts any length; the tracker ignores other lengths).
#[derive(Default)]
struct Histogram(Option<[f64; HISTOGRAM_BINS]>);

impl<'de> serde::Deserialize<'de> for Histogram {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct Bins;
        impl<'de> serde::de::Visitor<'de> for Bins {
            type Value = Histogram;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a sequence")
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut seq: A) -> Result<Histogram, A::Error> {
                let mut bins = [0.0; HISTOGRAM_BINS];
                let mut n = 0;
                while let Some(v) = seq.next_element::<f64>()? {
                    if let Some(b) = bins.get_mut(n) {
                        *b = v;
                    }
                    n += 1;
                }
                Ok(Histogram((n == HISTOGRAM_BINS).then_some(bins)))
            }
        }
        deserializer.deserialize_seq(Bins)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Guards the borrowed decoder: it takes and refuses exactly what decoding a `Detection` does.
    #[test]
    fn compact_decoding_agrees_with_decoding_a_detection() {
        let cameras = vec![Camera {
            camera_id: "cam_3".into(),
            image_width_px: 1920,
            image_height_px: 1080,
            frame_rate_hz: 6.0,
            model: None,
        }];
        let index = tracklets::camera_index(&cameras);
        let mut messages: Vec<String> = Detection::examples()
            .iter()
            .map(|d| serde_json::to_string(d).unwrap())
            .collect();
        let full = messages[1].clone();
        for (from, to) in [
            ("\"cam_3\"", "\"cam\\u005f3\""),
            ("\"sedan\"", "\"se\\\"dan\""),
            ("\"sedan\"", "null"),
            ("[0.125,", "[0.125,0.5,"),
            ("[0.125,", "[\"x\","),
            ("\"score\":0.87", "\"score\":\"high\""),
            ("\"score\":0.87,", ""),
            ("\"score\":0.87", "\"score\":0.87,\"extra\":1"),
            ("\"score\":0.87", "\"score\":0.87,\"score\":0.5"),
            ("\"frame\":9", "\"frame\":9,\"track_id\":-1"),
            ("\"frame\":9", "\"frame\":-9"),
            ("\"left_px\"", "\"lefty_px\""),
            ("\"size_m\":[4.6,1.8,1.5]", "\"size_m\":[4.6,1.8]"),
            ("\"size_m\":[4.6,1.8,1.5]", "\"size_m\":null"),
            ("\"hsv_histogram\":[", "\"hsv_histogram\":null,\"h\":["),
            ("{", "{\"t_ns\":1e400,"),
        ] {
            assert!(full.contains(from), "{from} not in {full}");
            messages.push(full.replacen(from, to, 1));
        }
        // Numbers in every form JSON allows, near the fast path's limits and past them.
        for number in [
            "1e2",
            "-0.0",
            "-0",
            "0",
            "1E+2",
            "2.5e-3",
            "0.30000000000000004",
            "123456789012345",
            "1234567890123456",
            "12345678901234567890123",
            "1.7976931348623157e308",
            "5e-324",
            "1e-400",
            "0.1e1",
            "00.5",
            "1.",
            ".5",
            "-",
            "+1",
            "0.0000000000000000000001",
            "0.00000000000000000000001",
            "9007199254740993",
        ] {
            assert!(full.contains("\"left_px\":499.2") && full.contains("\"t_ns\":1500000000"));
            messages.push(full.replacen("\"left_px\":499.2", &format!("\"left_px\":{number}"), 1));
            messages.push(full.replacen("\"t_ns\":1500000000", &format!("\"t_ns\":{number}"), 1));
        }
        messages.push(full.replacen("{", "{ ", 1));
        messages.push(format!("{full} "));
        messages.push(full.replace("cam_3", "cam_9"));
        messages.push(full[..full.len() - 1].to_string());
        messages.push(format!("{full} x"));
        let mut refused = 0;
        for m in &messages {
            let compact = decode_compact(m.as_bytes(), &index);
            let reference =
                argus::log::reader::decode::<Detection>(m.as_bytes()).map(|d| CompactDetection::of(&d, &index));
            assert_eq!(compact, reference, "{m}");
            refused += usize::from(reference.is_err());
        }
        assert!(refused >= 10, "{refused} of {} refused", messages.len());
    }
}
