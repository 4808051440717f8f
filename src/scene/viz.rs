//! The scene on Foxglove's 3D panel: cameras with their fields of view on the ground (`ground_footprint`), and
//! ground-truth targets with labels and trails. Shared by every command that writes a scene.

use crate::geometry::{ground_point_within, Projection};
use crate::scene::{Camera, GroundTruth};
use crate::viz::{
    Color, Duration, LinePrimitive, LineType, Point3, Pose, SceneEntity, SceneUpdate, SpherePrimitive, TextPrimitive,
    Time, TriangleListPrimitive, Vector3,
};
use std::collections::{BTreeMap, VecDeque};

/// The camera's field of view on the ground: the image border (corners and edge midpoints, clockwise from
/// top-left) cast onto z = 0, clipped at `max_range_m`; border points that never reach the ground are left out,
/// and an uncalibrated camera has none.
pub fn ground_footprint(camera: &Camera, max_range_m: f64) -> Vec<[f64; 2]> {
    let (w, h) = (f64::from(camera.image_width_px), f64::from(camera.image_height_px));
    let border = [
        [0.0, 0.0],
        [w / 2.0, 0.0],
        [w, 0.0],
        [w, h / 2.0],
        [w, h],
        [w / 2.0, h],
        [0.0, h],
        [0.0, h / 2.0],
    ];
    let Some(model) = &camera.model else { return Vec::new() };
    border
        .iter()
        .filter_map(|&px| ground_point_within(model, px, max_range_m))
        .collect()
}

/// How ground truth is drawn.
#[derive(Clone, Copy, Debug)]
pub struct TruthStyle {
    /// Length of the trail behind each target, seconds.
    pub trail_s: f64,
    /// How far a camera's field of view is drawn on the ground, metres.
    pub max_range_m: f64,
    /// Body size of a target (width, depth, height), metres.
    pub body_m: [f64; 3],
}

impl Default for TruthStyle {
    fn default() -> Self {
        TruthStyle {
            trail_s: 2.0,
            max_range_m: 50.0,
            body_m: [0.5, 0.5, 1.8],
        }
    }
}

/// A camera: its centre (when the model has one), its field of view on the ground as a translucent fan and
/// an outline, and its id.
pub fn camera_entity(camera: &Camera, stamp: Time, max_range_m: f64) -> SceneEntity {
    let mut e = SceneEntity::new(stamp, "world", format!("camera/{}", camera.camera_id));
    let footprint: Vec<Point3> = ground_footprint(camera, max_range_m)
        .iter()
        .map(|&[x, y]| Point3::new(x, y, 0.01))
        .collect();
    let centre = camera.model.as_ref().and_then(|m| m.position_in_world());
    // The fan's apex: the camera centre, or for plane homographies the middle of the footprint.
    let apex = match centre {
        Some(c) => Point3::new(c.x, c.y, c.z),
        None if !footprint.is_empty() => {
            let n = footprint.len() as f64;
            Point3::new(
                footprint.iter().map(|p| p.x).sum::<f64>() / n,
                footprint.iter().map(|p| p.y).sum::<f64>() / n,
                0.01,
            )
        }
        None => return e,
    };
    if centre.is_some() {
        let grey = Color::rgba(0.2, 0.2, 0.25, 1.0);
        e.spheres.push(SpherePrimitive {
            pose: Pose::at(apex.x, apex.y, apex.z),
            size: Vector3::new(0.6, 0.6, 0.6),
            color: grey,
        });
    }
    if footprint.len() >= 2 {
        let mut fan = Vec::with_capacity(3 * footprint.len());
        for i in 0..footprint.len() {
            fan.extend([apex, footprint[i], footprint[(i + 1) % footprint.len()]]);
        }
        e.triangles.push(TriangleListPrimitive {
            pose: Pose::identity(),
            points: fan,
            color: Color::rgba(0.3, 0.6, 1.0, 0.12),
            colors: Vec::new(),
            indices: Vec::new(),
        });
        e.lines.push(LinePrimitive::new(
            LineType::LineLoop,
            footprint,
            0.05,
            Color::rgba(0.3, 0.6, 1.0, 0.9),
        ));
    }
    e.texts
        .push(label(Pose::at(apex.x, apex.y, apex.z + 0.8), &camera.camera_id));
    e
}

/// A distinct, stable colour per target id.
pub fn target_color(id: u64) -> Color {
    const PALETTE: [(f64, f64, f64); 8] = [
        (0.90, 0.30, 0.20),
        (0.20, 0.70, 0.30),
        (0.90, 0.70, 0.10),
        (0.60, 0.30, 0.80),
        (0.10, 0.60, 0.90),
        (0.95, 0.50, 0.70),
        (0.50, 0.80, 0.80),
        (0.70, 0.50, 0.30),
    ];
    let (r, g, b) = PALETTE[(id % PALETTE.len() as u64) as usize];
    Color::rgba(r, g, b, 1.0)
}

/// Ground truth as scene updates, one per distinct time: every target present then, with its trail; the first
/// update also carries the cameras (which live until replaced). A target entity lives two frame gaps, so that
/// it disappears when its target does.
pub fn ground_truth_scene(cameras: &[Camera], truth: &[GroundTruth], style: &TruthStyle) -> Vec<(u64, SceneUpdate)> {
    let mut times: Vec<u64> = truth.iter().map(|g| g.t_ns).collect();
    times.dedup();
    let gap_ns = times.windows(2).map(|w| w[1] - w[0]).min().unwrap_or(1_000_000_000);
    let lifetime = Duration::from_ns(i64::try_from(2 * gap_ns).unwrap_or(i64::MAX));
    let trail_ns = (style.trail_s * 1e9) as u64;
    let mut history: BTreeMap<u64, VecDeque<(u64, [f64; 2])>> = BTreeMap::new();
    let mut updates = Vec::with_capacity(times.len());
    let mut rest = truth;
    for (i, &t) in times.iter().enumerate() {
        let stamp = Time::from_ns(t);
        let mut update = SceneUpdate::default();
        if i == 0 {
            update
                .entities
                .extend(cameras.iter().map(|c| camera_entity(c, stamp, style.max_range_m)));
        }
        let n = rest.iter().take_while(|g| g.t_ns == t).count();
        let (now, later) = rest.split_at(n);
        rest = later;
        for g in now {
            let trail = history.entry(g.target_id).or_default();
            trail.push_back((t, g.point_in_world_m));
            while trail.front().is_some_and(|&(t0, _)| t0 + trail_ns < t) {
                trail.pop_front();
            }
            let mut e = SceneEntity::new(stamp, "world", format!("target/{}", g.target_id));
            e.lifetime = lifetime;
            let color = target_color(g.target_id);
            let [x, y] = g.point_in_world_m;
            let [w, d, h] = style.body_m;
            e.spheres.push(SpherePrimitive {
                pose: Pose::at(x, y, h / 2.0),
                size: Vector3::new(w, d, h),
                color,
            });
            let points: Vec<Point3> = trail.iter().map(|&(_, [px, py])| Point3::new(px, py, 0.05)).collect();
            if points.len() >= 2 {
                e.lines
                    .push(LinePrimitive::new(LineType::LineStrip, points, 0.08, color));
            }
            e.texts
                .push(label(Pose::at(x, y, h + 0.4), &format!("target {}", g.target_id)));
            update.entities.push(e);
        }
        updates.push((t, update));
    }
    updates
}

fn label(pose: Pose, text: &str) -> TextPrimitive {
    TextPrimitive {
        pose,
        billboard: true,
        font_size: 14.0,
        scale_invariant: true,
        color: Color::rgba(1.0, 1.0, 1.0, 1.0),
        text: text.into(),
    }
}
