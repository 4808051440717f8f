//! Candidate links, found without looking at all pairs.
//!
//! - *Network*: for a tracklet ending in a linked exit area, per learned transit model from that area, the
//!   tracklets starting in the model's enter area within the window (binary search in each area's start
//!   order). Models exist for pairs up to `max_hops` links apart, so links that skip cameras are among them.
//! - *Overlap*: for cameras whose ground coverage (their tracklets' ground points, widened by
//!   `overlap_max_distance_m`) overlaps, the other camera's tracklets that start while this one is seen and
//!   stay within `overlap_max_distance_m` of it on average over the common time.
//! - *Rejoin*: the same camera's tracklets that start within `rejoin_max_gap_s` after this one ends, within
//!   `rejoin_max_distance_m` of where it would be by then at its last velocity.
//!
//! Each is searched per from-tracklet in parallel and collected in tracklet order; a pair found twice keeps
//! its first kind (network, overlap, rejoin).

use super::models::Geometry;
use super::probes::{union, PathFacts, EMPTY_BOX};
use super::record::{EndKind, LinkKind, TransitModel};
use super::ScoreParams;
use crate::tracklets::{Tracklet, TrackletPoint};
use rayon::prelude::*;
use std::collections::BTreeMap;

/// One candidate: indices into the stage's sorted tracklets.
#[derive(Clone, Debug, PartialEq)]
pub struct Candidate {
    pub from: usize,
    pub to: usize,
    pub kind: LinkKind,
    /// to.start − from.end, seconds.
    pub gap_s: f64,
    /// Network links: the index of the transit model.
    pub transit: Option<usize>,
    /// Overlaps: mean ground distance over the common time; rejoins: distance from the predicted position;
    /// metres.
    pub distance_m: Option<f64>,
    /// Rejoins: whether `from` had a velocity to predict with (else the prediction is its end point).
    pub velocity_known: bool,
    /// Overlaps: the time by which `to` sees the target later than `from`, from their positions along
    /// `from`'s direction of motion, seconds.
    pub offset_s: Option<f64>,
}

/// Detections sampled for an overlap's mean distance.
const OVERLAP_SAMPLES: usize = 10;
/// A velocity is taken over at least this much of the tracklet's end, nanoseconds.
const VELOCITY_SPAN_NS: u64 = 1_000_000_000;

/// The candidates from every tracklet `from` accepts, of the sorted tracklets; overlap candidates between the
/// cameras `overlapping` pairs ([`overlapping_cameras`] of all the tracklets' boxes).
pub fn find(
    tracklets: &[&Tracklet],
    from: impl Fn(usize) -> bool + Sync,
    transits: &[TransitModel],
    overlapping: &BTreeMap<String, Vec<String>>,
    geometry: &Geometry<'_>,
    params: &ScoreParams,
) -> Vec<Candidate> {
    // (camera, enter area) → tracklets starting there, and camera → its tracklets, both in start order.
    let mut by_enter: BTreeMap<(&str, &str), Vec<usize>> = BTreeMap::new();
    let by_camera = by_camera(tracklets);
    for (i, t) in tracklets.iter().enumerate() {
        if let Some(a) = t.enter_area_id.as_deref() {
            by_enter.entry((t.camera_id.as_str(), a)).or_default().push(i);
        }
    }
    let mut models_from: BTreeMap<(&str, &str), Vec<usize>> = BTreeMap::new();
    for (k, m) in transits.iter().enumerate() {
        models_from
            .entry((m.from_camera_id.as_str(), m.from_area_id.as_str()))
            .or_default()
            .push(k);
    }
    let per_tracklet: Vec<Vec<Candidate>> = (0..tracklets.len())
        .into_par_iter()
        .map(|i| {
            let mut out = Vec::new();
            if !from(i) {
                return out;
            }
            network(i, tracklets, transits, &models_from, &by_enter, geometry, &mut out);
            for other in overlapping.get(tracklets[i].camera_id.as_str()).into_iter().flatten() {
                if let Some(others) = by_camera.get(other.as_str()) {
                    overlap(i, tracklets, others, params, &mut out);
                }
            }
            rejoin(
                i,
                tracklets,
                &by_camera[tracklets[i].camera_id.as_str()],
                params,
                &mut out,
            );
            out.sort_by_key(|c| c.to);
            out.dedup_by_key(|c| c.to);
            out
        })
        .collect();
    per_tracklet.into_iter().flatten().collect()
}

/// Camera → its tracklets, in start order.
fn by_camera<'a>(tracklets: &[&'a Tracklet]) -> BTreeMap<&'a str, Vec<usize>> {
    let mut by_camera: BTreeMap<&str, Vec<usize>> = BTreeMap::new();
    for (i, t) in tracklets.iter().enumerate() {
        by_camera.entry(t.camera_id.as_str()).or_default().push(i);
    }
    by_camera
}

fn network(
    i: usize,
    tracklets: &[&Tracklet],
    transits: &[TransitModel],
    models_from: &BTreeMap<(&str, &str), Vec<usize>>,
    by_enter: &BTreeMap<(&str, &str), Vec<usize>>,
    geometry: &Geometry<'_>,
    out: &mut Vec<Candidate>,
) {
    let a = tracklets[i];
    let Some(exit) = a.exit_area_id.as_deref() else { return };
    if geometry.end_kind(a, false) != EndKind::LinkedArea {
        return;
    }
    for &k in models_from.get(&(a.camera_id.as_str(), exit)).into_iter().flatten() {
        let m = &transits[k];
        let Some(starts) = by_enter.get(&(m.to_camera_id.as_str(), m.to_area_id.as_str())) else {
            continue;
        };
        let lo = offset_ns(a.end_ns, m.window_s[0]).max(a.start_ns.saturating_add(1));
        let hi = offset_ns(a.end_ns, m.window_s[1]);
        let first = starts.partition_point(|&j| tracklets[j].start_ns < lo);
        for &j in &starts[first..] {
            let b = tracklets[j];
            if b.start_ns > hi {
                break;
            }
            if geometry.end_kind(b, true) != EndKind::LinkedArea {
                continue;
            }
            out.push(Candidate {
                from: i,
                to: j,
                kind: LinkKind::Network,
                gap_s: gap_s(a, b),
                transit: Some(k),
                distance_m: None,
                velocity_known: false,
                offset_s: None,
            });
        }
    }
}

fn offset_ns(t_ns: u64, offset_s: f64) -> u64 {
    let v = t_ns as f64 + offset_s * 1e9;
    if v <= 0.0 {
        0
    } else if v >= u64::MAX as f64 {
        u64::MAX
    } else {
        v as u64
    }
}

pub(crate) fn gap_s(a: &Tracklet, b: &Tracklet) -> f64 {
    (b.start_ns as f64 - a.end_ns as f64) * 1e-9
}

/// Camera → the bounding box of its tracklets' ground points, `[min x, min y, max x, max y]`, metres, for
/// the cameras with tracklets (by id; `None` without any ground point). `facts[i]` are what
/// `tracklets[i]`'s whole path gives. Minima and maxima: per camera, so a block of cameras gives its boxes
/// exactly as the whole does.
pub fn ground_boxes<'a>(tracklets: &[&'a Tracklet], facts: &[&PathFacts]) -> BTreeMap<&'a str, Option<[f64; 4]>> {
    by_camera(tracklets)
        .into_iter()
        .map(|(c, idx)| {
            let b = idx.iter().filter_map(|&i| facts[i].ground_box).fold(EMPTY_BOX, union);
            (c, b[0].is_finite().then_some(b))
        })
        .collect()
}

/// Camera → the other cameras whose ground coverage (their [`ground_boxes`], widened by `pad_m`) overlaps
/// its own, both sorted.
pub fn overlapping_cameras<'a>(
    boxes: impl IntoIterator<Item = (&'a str, Option<[f64; 4]>)>,
    pad_m: f64,
) -> BTreeMap<String, Vec<String>> {
    let mut boxes: Vec<(&str, [f64; 4])> = boxes
        .into_iter()
        .filter_map(|(c, b)| b.map(|b| (c, [b[0] - pad_m, b[1] - pad_m, b[2] + pad_m, b[3] + pad_m])))
        .collect();
    boxes.sort_by(|a, b| a.0.cmp(b.0));
    let mut out: BTreeMap<String, Vec<String>> = BTreeMap::new();
    for (x, (cx, bx)) in boxes.iter().enumerate() {
        for (cy, by) in &boxes[x + 1..] {
            if bx[0] <= by[2] && by[0] <= bx[2] && bx[1] <= by[3] && by[1] <= bx[3] {
                out.entry(cx.to_string()).or_default().push(cy.to_string());
                out.entry(cy.to_string()).or_default().push(cx.to_string());
            }
        }
    }
    out
}

/// The tracklet's ground position at `t_ns` (linear between its detections), inside its span only.
pub(crate) fn position_at(t: &Tracklet, t_ns: u64) -> Option<[f64; 2]> {
    let k = t.path.partition_point(|p| p.t_ns <= t_ns);
    let before = t.path[..k]
        .iter()
        .rev()
        .find_map(|p| p.point_in_world_m.map(|w| (p.t_ns, w)))?;
    if before.0 == t_ns {
        return Some(before.1);
    }
    let after = t.path[k..]
        .iter()
        .find_map(|p| p.point_in_world_m.map(|w| (p.t_ns, w)))?;
    let u = (t_ns - before.0) as f64 / (after.0 - before.0) as f64;
    Some([
        before.1[0] + u * (after.1[0] - before.1[0]),
        before.1[1] + u * (after.1[1] - before.1[1]),
    ])
}

fn overlap(i: usize, tracklets: &[&Tracklet], others: &[usize], params: &ScoreParams, out: &mut Vec<Candidate>) {
    let a = tracklets[i];
    let first = others.partition_point(|&j| (tracklets[j].start_ns, j) <= (a.start_ns, i));
    let velocity = mean_velocity(a);
    for &j in &others[first..] {
        let b = tracklets[j];
        if b.start_ns > a.end_ns {
            break;
        }
        let until = a.end_ns.min(b.end_ns);
        let common: Vec<u64> = a
            .path
            .iter()
            .filter(|p| p.t_ns >= b.start_ns && p.t_ns <= until && p.point_in_world_m.is_some())
            .map(|p| p.t_ns)
            .collect();
        let step = common.len().div_ceil(OVERLAP_SAMPLES).max(1);
        let mut distances = Vec::new();
        let mut offsets = Vec::new();
        for &t in common.iter().step_by(step) {
            let (Some(pa), Some(pb)) = (position_at(a, t), position_at(b, t)) else {
                continue;
            };
            let d = [pb[0] - pa[0], pb[1] - pa[1]];
            distances.push(d[0].hypot(d[1]));
            if let Some(v) = velocity {
                // B ahead along A's motion: B sees the target's position A will reach later, so B's clock
                // (or view) runs behind by that time.
                offsets.push(-(d[0] * v[0] + d[1] * v[1]) / (v[0] * v[0] + v[1] * v[1]));
            }
        }
        if distances.is_empty() {
            continue;
        }
        let mean = distances.iter().sum::<f64>() / distances.len() as f64;
        if mean <= params.overlap_max_distance_m {
            out.push(Candidate {
                from: i,
                to: j,
                kind: LinkKind::Overlap,
                gap_s: gap_s(a, b),
                transit: None,
                distance_m: Some(mean),
                velocity_known: velocity.is_some(),
                offset_s: (!offsets.is_empty()).then(|| offsets.iter().sum::<f64>() / offsets.len() as f64),
            });
        }
    }
}

/// The tracklet's mean ground velocity, m/s, when it moves at least half a metre per second.
fn mean_velocity(t: &Tracklet) -> Option<[f64; 2]> {
    let (s, e) = (t.start_point_in_world_m?, t.end_point_in_world_m?);
    let dt = (t.end_ns - t.start_ns) as f64 * 1e-9;
    let v = [(e[0] - s[0]) / dt, (e[1] - s[1]) / dt];
    (dt > 0.0 && v[0].hypot(v[1]) >= 0.5).then_some(v)
}

/// The velocity over the tracklet's last second (or all of it), m/s.
pub(crate) fn end_velocity(t: &Tracklet) -> Option<[f64; 2]> {
    let points: Vec<(u64, [f64; 2])> = t
        .path
        .iter()
        .filter_map(|p| p.point_in_world_m.map(|w| (p.t_ns, w)))
        .collect();
    let &(t1, p1) = points.last()?;
    let &(t0, p0) = points
        .iter()
        .rev()
        .find(|(t, _)| t1 - t >= VELOCITY_SPAN_NS)
        .or(points.first())?;
    let dt = (t1 - t0) as f64 * 1e-9;
    (dt > 0.0).then(|| [(p1[0] - p0[0]) / dt, (p1[1] - p0[1]) / dt])
}

/// `path` cut to the detections that learning reads of a tracklet whose camera's coverage overlaps no
/// other's: the first and the last (where it begins and ends in the image, [`Geometry::end_kind`]), and the
/// first and the last with a ground point and the one [`end_velocity`] takes the velocity from. Its
/// [`end_velocity`] is the whole path's.
pub(crate) fn cut_path(path: &mut Vec<TrackletPoint>) {
    let ground: Vec<usize> = (0..path.len())
        .filter(|&k| path[k].point_in_world_m.is_some())
        .collect();
    let mut keep: Vec<usize> = Vec::with_capacity(5);
    keep.extend(path.len().checked_sub(1).map(|last| [0, last]).into_iter().flatten());
    if let (Some(&first), Some(&last)) = (ground.first(), ground.last()) {
        let t1 = path[last].t_ns;
        let from = ground.iter().rev().find(|&&k| t1 - path[k].t_ns >= VELOCITY_SPAN_NS);
        keep.extend([first, last, *from.unwrap_or(&first)]);
    }
    keep.sort_unstable();
    keep.dedup();
    let mut k = 0;
    path.retain(|_| {
        let kept = keep.binary_search(&k).is_ok();
        k += 1;
        kept
    });
    path.shrink_to_fit();
}

/// Where `a` would be `gap_s` after its end, at its end velocity (its end point when it has no velocity).
pub(crate) fn predicted_position(a: &Tracklet, gap_s: f64) -> Option<[f64; 2]> {
    let e = a.end_point_in_world_m?;
    Some(match end_velocity(a) {
        Some(v) => [e[0] + v[0] * gap_s, e[1] + v[1] * gap_s],
        None => e,
    })
}

fn rejoin(i: usize, tracklets: &[&Tracklet], same_camera: &[usize], params: &ScoreParams, out: &mut Vec<Candidate>) {
    let a = tracklets[i];
    let limit = offset_ns(a.end_ns, params.rejoin_max_gap_s);
    let first = same_camera.partition_point(|&j| tracklets[j].start_ns <= a.end_ns);
    let velocity_known = end_velocity(a).is_some();
    for &j in &same_camera[first..] {
        let b = tracklets[j];
        if b.start_ns > limit {
            break;
        }
        let gap = gap_s(a, b);
        let distance_m = match (predicted_position(a, gap), b.start_point_in_world_m) {
            (Some(p), Some(q)) => Some((p[0] - q[0]).hypot(p[1] - q[1])),
            _ => None,
        };
        if distance_m.is_some_and(|d| d > params.rejoin_max_distance_m) {
            continue;
        }
        out.push(Candidate {
            from: i,
            to: j,
            kind: LinkKind::Rejoin,
            gap_s: gap,
            transit: None,
            distance_m,
            velocity_known,
            offset_s: None,
        });
    }
}
