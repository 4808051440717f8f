//! A scene's per-camera ground truth and its tracklets as MOTChallenge text, one sequence per camera: what
//! `argus export mot` and `argus export trackeval` write, so that other tools (py-motmetrics, TrackEval, the
//! MOTChallenge devkit) score exactly what `argus eval tracklets` scores.
//!
//! The conventions of the format, and how argus meets them:
//! - frames are 1-based: a box at data time `t_ns` of a camera at `f` frames per second is on frame
//!   `round(t_ns · f / 1e9) + 1` (MOT ingests start at 0 ns, town scenes at frame 0); two times on one frame
//!   are refused;
//! - pixels are 1-based ("Matlab convention"): left and top are written plus one, as a decimal that
//!   `ingest mot` and `eval mot` (which subtract one) read back to the same `f64`; where no decimal does (a
//!   value with more bits than `x + 1` keeps), the nearest is written and the box counted;
//! - ids are integers: a tracklet's id is its 1-based index in its camera's order (start time, tracklet id),
//!   the order in which `eval tracklets` numbers them; the id map lists `mot_id,tracklet_id`.
//!
//! [`aicity`] writes the AI City Challenge's multi-camera format of trajectories, with its own conventions.
//!
//! Nothing here writes a file; the command does.

use crate::associate::Trajectory;
use crate::eval::scene::SceneTruth;
use crate::eval::tracklets::{tracklets_by_camera, SceneEvalError};
use crate::scene::{BoxPx, Camera};
use crate::tracklets::{Tracklet, TrackletPoint};
use std::collections::BTreeMap;
use std::fmt::Write;

/// One camera as a MOTChallenge sequence: file contents, and what went into them.
#[derive(Clone, Debug, PartialEq)]
pub struct MotSequence {
    /// The camera id (the sequence's name).
    pub name: String,
    /// `seqinfo.ini`: name, frame rate, length, image size.
    pub seqinfo: String,
    /// Ground truth, `frame,id,left,top,width,height,1,-1,-1,-1`.
    pub gt: String,
    /// Tracker results, `frame,id,left,top,width,height,1,-1,-1,-1`, one track per tracklet.
    pub res: String,
    /// `mot_id,tracklet_id` of every tracklet.
    pub id_map: String,
    pub truth_boxes: u64,
    pub result_boxes: u64,
    /// Boxes whose left or top has no decimal that reads back exactly after subtracting one.
    pub inexact_boxes: u64,
    /// The last frame.
    pub length: u64,
}

/// Why a scene's tracklets cannot be written as MOTChallenge text.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ExportError {
    #[error(transparent)]
    Tracklets(#[from] SceneEvalError),
    #[error("camera {camera_id}: no argus.Camera record in the scene (its frame rate numbers the frames)")]
    UnknownCamera { camera_id: String },
    #[error(
        "camera {camera_id}: times {first_ns} ns and {second_ns} ns fall on one frame ({frame}) at {frame_rate_hz} \
         frames/s; expected one time per frame"
    )]
    FrameCollision {
        camera_id: String,
        frame: u64,
        first_ns: u64,
        second_ns: u64,
        frame_rate_hz: f64,
    },
}

/// The 1-based value of a 0-based pixel coordinate whose shortest decimal reads back to it exactly, and
/// whether there is one (else the nearest, one unit in the last place off).
pub fn one_based(x: f64) -> (f64, bool) {
    let y = x + 1.0;
    // y and its two neighbours (one unit in the last place either way).
    let bits = y.to_bits();
    for c in [
        y,
        f64::from_bits(bits.wrapping_sub(1)),
        f64::from_bits(bits.wrapping_add(1)),
    ] {
        if c.is_finite() && c - 1.0 == x {
            return (c, true);
        }
    }
    (y, false)
}

/// Appends the shortest decimal that reads back to `v`, never with an exponent, as `{v}` writes it: by ryu
/// where ryu writes no exponent either, else by the standard library. Where two decimals of that length are
/// equally near `v` (some of 16 or 17 digits), ryu takes the even last digit and the standard library the
/// upper one; both read back to `v`.
fn push_decimal(out: &mut String, v: f64) {
    let mut buffer = ryu::Buffer::new();
    let text = if v.is_finite() { buffer.format_finite(v) } else { "e" };
    if text.contains('e') {
        let _ = write!(out, "{v}");
    } else {
        // ryu writes integers as `1.0`, the standard library as `1`.
        out.push_str(text.strip_suffix(".0").unwrap_or(text));
    }
}

fn push_integer(out: &mut String, v: u64) {
    out.push_str(itoa::Buffer::new().format(v));
}

/// Numbers one camera's frames from its data times, refusing two times on one frame.
struct Frames<'a> {
    camera_id: &'a str,
    frame_rate_hz: f64,
    seen: BTreeMap<u64, u64>,
}

impl<'a> Frames<'a> {
    /// The scene's camera `camera_id` and its frame numbering, or the error that the scene has no such camera.
    fn of_camera<'c>(cameras: &'c [Camera], camera_id: &'a str) -> Result<(&'c Camera, Frames<'a>), ExportError> {
        let camera = cameras
            .iter()
            .find(|k| k.camera_id == camera_id)
            .ok_or_else(|| ExportError::UnknownCamera {
                camera_id: camera_id.to_string(),
            })?;
        let frames = Frames {
            camera_id,
            frame_rate_hz: camera.frame_rate_hz,
            seen: BTreeMap::new(),
        };
        Ok((camera, frames))
    }

    fn of(&mut self, t_ns: u64) -> Result<u64, ExportError> {
        let frame = (t_ns as f64 * self.frame_rate_hz / 1e9).round() as u64 + 1;
        let first = *self.seen.entry(frame).or_insert(t_ns);
        if first != t_ns {
            return Err(ExportError::FrameCollision {
                camera_id: self.camera_id.to_string(),
                frame,
                first_ns: first.min(t_ns),
                second_ns: first.max(t_ns),
                frame_rate_hz: self.frame_rate_hz,
            });
        }
        Ok(frame)
    }
}

/// One MOT line; counts whether its left and top read back exactly.
fn line(out: &mut String, frame: u64, id: u64, b: &BoxPx) -> bool {
    let (left, exact_left) = one_based(b.left_px);
    let (top, exact_top) = one_based(b.top_px);
    // `{frame},{id},{left},{top},{width},{height},1,-1,-1,-1`, without the formatting machinery.
    push_integer(out, frame);
    out.push(',');
    push_integer(out, id);
    for v in [left, top, b.width_px, b.height_px] {
        out.push(',');
        push_decimal(out, v);
    }
    out.push_str(",1,-1,-1,-1\n");
    exact_left && exact_top
}

/// Every camera of the truth or the tracklets (sorted by id) as a MOTChallenge sequence.
pub fn mot_sequences(
    cameras: &[Camera],
    truth: &SceneTruth,
    tracklets: &[Tracklet],
) -> Result<Vec<MotSequence>, ExportError> {
    let empty = Vec::new();
    let mut out = Vec::new();
    for c in tracklets_by_camera(truth, tracklets)? {
        let (camera, mut frames) = Frames::of_camera(cameras, &c.camera_id)?;
        let mut s = MotSequence {
            name: c.camera_id.clone(),
            seqinfo: String::new(),
            gt: String::new(),
            res: String::new(),
            id_map: String::from("mot_id,tracklet_id\n"),
            truth_boxes: 0,
            result_boxes: 0,
            inexact_boxes: 0,
            length: 0,
        };
        for t in truth.cameras.get(&c.camera_id).unwrap_or(&empty) {
            let frame = frames.of(t.t_ns)?;
            s.inexact_boxes += u64::from(!line(&mut s.gt, frame, t.target_id, &t.box_in_image));
            s.truth_boxes += 1;
        }
        for (k, tracklet) in c.tracklets.iter().enumerate() {
            let id = k as u64 + 1;
            let _ = writeln!(s.id_map, "{id},{}", tracklet.tracklet_id);
            for p in &tracklet.path {
                let frame = frames.of(p.t_ns)?;
                s.inexact_boxes += u64::from(!line(&mut s.res, frame, id, &p.box_in_image));
                s.result_boxes += 1;
            }
        }
        s.length = frames.seen.keys().next_back().copied().unwrap_or(1);
        s.seqinfo = format!(
            "[Sequence]\nname={}\nimDir=img1\nframeRate={}\nseqLength={}\nimWidth={}\nimHeight={}\nimExt=.jpg\n",
            c.camera_id, camera.frame_rate_hz, s.length, camera.image_width_px, camera.image_height_px
        );
        out.push(s);
    }
    Ok(out)
}

/// The files of `argus export mot`: per camera `<camera>/seqinfo.ini`, `<camera>/gt/gt.txt`,
/// `<camera>/res.txt` and `<camera>/ids.csv`, as (relative path, contents).
pub fn mot_layout(sequences: &[MotSequence]) -> Vec<(String, String)> {
    let mut files = Vec::new();
    for s in sequences {
        files.push((format!("{}/seqinfo.ini", s.name), s.seqinfo.clone()));
        files.push((format!("{}/gt/gt.txt", s.name), s.gt.clone()));
        files.push((format!("{}/res.txt", s.name), s.res.clone()));
        files.push((format!("{}/ids.csv", s.name), s.id_map.clone()));
    }
    files
}

/// TrackEval's benchmark name for the folders: MOT15 is its one MotChallenge2DBox benchmark that evaluates
/// every box (the others keep ground truth of the pedestrian class only).
pub const TRACKEVAL_BENCHMARK: &str = "MOT15";
/// The split, and the tracker's folder name.
pub const TRACKEVAL_SPLIT: &str = "train";
pub const TRACKEVAL_TRACKER: &str = "argus";

/// The files of `argus export trackeval`: TrackEval's MotChallenge2DBox layout (`gt/MOT15-train/<camera>/`
/// with `gt/gt.txt` and `seqinfo.ini`, `trackers/MOT15-train/argus/data/<camera>.txt` with the id maps beside,
/// `seqmaps/MOT15-train.txt`), on which TrackEval runs with `--BENCHMARK MOT15` and the three folders.
pub fn trackeval_layout(sequences: &[MotSequence]) -> Vec<(String, String)> {
    let set = format!("{TRACKEVAL_BENCHMARK}-{TRACKEVAL_SPLIT}");
    let mut seqmap = String::from("name\n");
    let mut files = Vec::new();
    for s in sequences {
        seqmap += &format!("{}\n", s.name);
        files.push((format!("gt/{set}/{}/seqinfo.ini", s.name), s.seqinfo.clone()));
        files.push((format!("gt/{set}/{}/gt/gt.txt", s.name), s.gt.clone()));
        files.push((
            format!("trackers/{set}/{TRACKEVAL_TRACKER}/data/{}.txt", s.name),
            s.res.clone(),
        ));
        files.push((
            format!("trackers/{set}/{TRACKEVAL_TRACKER}/ids/{}.csv", s.name),
            s.id_map.clone(),
        ));
    }
    files.push((format!("seqmaps/{set}.txt"), seqmap));
    files
}

/// A scene's truth and its trajectories in the AI City Challenge's multi-camera format (the city-scale
/// multi-camera vehicle tracking track on CityFlow): one line per box, space-separated,
/// `camera obj frame left top width height x_world y_world`.
///
/// Its conventions, and how argus meets them:
/// - cameras are integers: the number in each camera id (`c041` → 41, `cam_3` → 3) when every camera has one
///   and they differ, else 1, 2, ... in the order of the ids (the challenge numbers videos so); `cameras.csv`
///   lists `camera,camera_id`;
/// - objects are positive integers, one per identity across cameras: a trajectory's is its 1-based index in
///   trajectory-id order, a target's its 1-based index in target-id order (`ids.csv`, `gt_ids.csv`);
/// - frames are 1-based, from each camera's data times as in [`mot_sequences`];
/// - pixels are 0-based, as the challenge's are, written as argus holds them (integers where the boxes are);
/// - `x_world y_world` are the box's ground point in argus's world frame (metres), `-1 -1` where it has none.
///
/// The boxes are those `argus eval trajectories` scores: a trajectory's detections in each camera, one per
/// time (where two of its tracklets overlap, the earlier tracklet's is kept); tracklets on no trajectory are
/// left out.
#[derive(Clone, Debug, PartialEq)]
pub struct Aicity {
    /// The trajectories' boxes.
    pub res: String,
    /// The ground truth's boxes.
    pub gt: String,
    /// `camera,camera_id`.
    pub cameras: String,
    /// `obj,trajectory_id`.
    pub res_ids: String,
    /// `obj,target_id`.
    pub gt_ids: String,
    pub truth_boxes: u64,
    pub result_boxes: u64,
}

/// The camera numbers of the AI City format for camera ids sorted by id.
fn camera_numbers(ids: &[&str]) -> Vec<u64> {
    let digits: Option<Vec<u64>> = ids
        .iter()
        .map(|id| {
            let tail = &id[id.trim_end_matches(|c: char| c.is_ascii_digit()).len()..];
            tail.parse().ok()
        })
        .collect();
    match digits {
        Some(d) if d.iter().collect::<std::collections::BTreeSet<_>>().len() == d.len() => d,
        _ => (1..=ids.len() as u64).collect(),
    }
}

fn aicity_line(out: &mut String, camera: u64, obj: u64, frame: u64, b: &BoxPx, ground: Option<[f64; 2]>) {
    let [x, y] = ground.unwrap_or([-1.0, -1.0]);
    let _ = writeln!(
        out,
        "{camera} {obj} {frame} {} {} {} {} {x} {y}",
        b.left_px, b.top_px, b.width_px, b.height_px
    );
}

/// Every camera of the truth or the tracklets, the truth and the trajectories in the AI City format.
pub fn aicity(
    cameras: &[Camera],
    truth: &SceneTruth,
    tracklets: &[Tracklet],
    trajectories: &[Trajectory],
) -> Result<Aicity, ExportError> {
    let by_camera = tracklets_by_camera(truth, tracklets)?;
    let ids: Vec<&str> = by_camera.iter().map(|c| c.camera_id.as_str()).collect();
    let numbers = camera_numbers(&ids);
    let mut trajectory_ids: Vec<u64> = trajectories.iter().map(|t| t.trajectory_id).collect();
    trajectory_ids.sort_unstable();
    let obj_of_trajectory: BTreeMap<u64, u64> = trajectory_ids.iter().zip(1..).map(|(&t, k)| (t, k)).collect();
    let trajectory_of: BTreeMap<&str, u64> = trajectories
        .iter()
        .flat_map(|t| {
            let obj = obj_of_trajectory[&t.trajectory_id];
            t.tracklet_ids.iter().map(move |id| (id.as_str(), obj))
        })
        .collect();
    let target_ids: std::collections::BTreeSet<u64> = truth.cameras.values().flatten().map(|t| t.target_id).collect();
    let obj_of_target: BTreeMap<u64, u64> = target_ids.iter().zip(1..).map(|(&t, k)| (t, k)).collect();
    let mut out = Aicity {
        res: String::new(),
        gt: String::new(),
        cameras: String::from("camera,camera_id\n"),
        res_ids: String::from("obj,trajectory_id\n"),
        gt_ids: String::from("obj,target_id\n"),
        truth_boxes: 0,
        result_boxes: 0,
    };
    for (&t, &k) in &obj_of_trajectory {
        let _ = writeln!(out.res_ids, "{k},{t}");
    }
    for (&t, &k) in &obj_of_target {
        let _ = writeln!(out.gt_ids, "{k},{t}");
    }
    let empty = Vec::new();
    for (c, &number) in by_camera.iter().zip(&numbers) {
        let _ = writeln!(out.cameras, "{number},{}", c.camera_id);
        let (_, mut frames) = Frames::of_camera(cameras, &c.camera_id)?;
        for t in truth.cameras.get(&c.camera_id).unwrap_or(&empty) {
            let frame = frames.of(t.t_ns)?;
            aicity_line(
                &mut out.gt,
                number,
                obj_of_target[&t.target_id],
                frame,
                &t.box_in_image,
                t.point_in_world_m,
            );
            out.truth_boxes += 1;
        }
        // A trajectory's points in this camera, one per time, the earlier tracklet's first.
        let mut points: BTreeMap<u64, Vec<&TrackletPoint>> = BTreeMap::new();
        for tracklet in &c.tracklets {
            if let Some(&obj) = trajectory_of.get(tracklet.tracklet_id.as_str()) {
                points.entry(obj).or_default().extend(&tracklet.path);
            }
        }
        for (obj, mut path) in points {
            path.sort_by_key(|p| p.t_ns);
            path.dedup_by_key(|p| p.t_ns);
            for p in path {
                let frame = frames.of(p.t_ns)?;
                aicity_line(&mut out.res, number, obj, frame, &p.box_in_image, p.point_in_world_m);
                out.result_boxes += 1;
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn camera_numbers_come_from_the_ids_when_they_tell_them_apart() {
        assert_eq!(camera_numbers(&["c010", "c011", "c041"]), [10, 11, 41]);
        assert_eq!(camera_numbers(&["cam_1", "cam_10", "cam_2"]), [1, 10, 2]);
        assert_eq!(camera_numbers(&["a1", "b1"]), [1, 2], "equal numbers");
        assert_eq!(camera_numbers(&["east", "west3"]), [1, 2], "a camera without one");
    }

    /// `push_decimal` writes what `{v}` writes, for any bits (integers, halves, pixels, tiny, huge, signed
    /// zeros, subnormals, non-finite), but for the last digit of an exact tie: then a decimal as short that
    /// reads back to the same bits.
    #[test]
    fn decimals_are_written_as_the_standard_library_writes_them() {
        let mut values = vec![
            0.0,
            -0.0,
            1.0,
            -1.0,
            0.5,
            1e-5,
            9.999_999e-6,
            1e15,
            1e16,
            1.5e16,
            123_456_789_012_345_680.0,
            5e-324,
            f64::MAX,
            f64::MIN_POSITIVE,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            1_919.999_999_999,
            0.1 + 0.2,
        ];
        let mut state = 0x9E37_79B9_7F4A_7C15_u64;
        for _ in 0..200_000 {
            // xorshift over every bit pattern, and over pixel-like values.
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            values.push(f64::from_bits(state));
            values.push((state % 4_000_000) as f64 / 1024.0 - 100.0);
            values.push((state % 100_000_000) as f64 * 1e-4);
        }
        let mut ties = 0;
        for v in values {
            let mut out = String::new();
            push_decimal(&mut out, v);
            let std = v.to_string();
            if out != std {
                ties += 1;
                assert_eq!(out.len(), std.len(), "{std} as {out}");
                assert_eq!(out.parse::<f64>().unwrap().to_bits(), v.to_bits(), "{std} as {out}");
                assert_eq!(out[..out.len() - 1], std[..std.len() - 1], "{std} as {out}");
            }
        }
        assert!(ties < 100, "{ties} ties of 600,000");
    }

    #[test]
    fn one_based_pixels_read_back_exactly_where_a_decimal_can() {
        for x in [0.0, 10.0, 112.84, -3.25, 0.5, 127.25, 1_919.999_999_999] {
            let (y, exact) = one_based(x);
            let text = y.to_string();
            assert!(exact, "{x}");
            assert_eq!(text.parse::<f64>().unwrap() - 1.0, x, "{x} as {text}");
        }
        // Below 1 px, x + 1 keeps 52 bits after the point only: 0.1 and 1e-20 cannot come back, and are
        // written to the nearest.
        for x in [0.1, 1e-20] {
            let (y, exact) = one_based(x);
            let text = y.to_string();
            assert!(!exact, "{x}");
            assert!(
                (text.parse::<f64>().unwrap() - 1.0 - x).abs() <= f64::EPSILON,
                "{x} as {text}"
            );
        }
    }
}
