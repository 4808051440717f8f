//! Tracklets on Foxglove's 3D panel: each finished tracklet's ground path as a line strip in a colour of its
//! id (thinned to a few dozen points), with the id as a label at its last point.

use super::record::Tracklet;
use crate::scene::viz::target_color;
use crate::viz::{
    Color, Duration, LinePrimitive, LineType, Point3, Pose, SceneEntity, SceneUpdate, TextPrimitive, Time,
};

/// Height of the drawn paths above the ground, metres (over the areas' outlines).
const PATH_Z_M: f64 = 0.1;
/// A drawn path keeps at most about this many of its points (the tracklet record has them all).
const MAX_POINTS: usize = 24;

/// FNV-1a of the id: a stable colour per tracklet, whatever the platform.
fn id_hash(id: &str) -> u64 {
    id.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

/// One scene update per distinct end time (in time order) holding the tracklets that end then and have at
/// least two ground points; each stays `lifetime_s` seconds. `tracklets` may be in any order.
pub(super) fn tracklet_scene(tracklets: &[Tracklet], lifetime_s: f64) -> Vec<(u64, SceneUpdate)> {
    let lifetime = Duration::from_ns((lifetime_s * 1e9).round() as i64);
    let mut drawn: Vec<&Tracklet> = tracklets
        .iter()
        .filter(|t| t.path.iter().filter(|p| p.point_in_world_m.is_some()).count() >= 2)
        .collect();
    drawn.sort_by(|a, b| (a.end_ns, &a.tracklet_id).cmp(&(b.end_ns, &b.tracklet_id)));
    let mut updates: Vec<(u64, SceneUpdate)> = Vec::new();
    for t in drawn {
        let stamp = Time::from_ns(t.end_ns);
        let ground: Vec<[f64; 2]> = t.path.iter().filter_map(|p| p.point_in_world_m).collect();
        // At most MAX_POINTS points, evenly spaced, the first and the last included.
        let step = ground.len().div_ceil(MAX_POINTS).max(1);
        let mut points: Vec<Point3> = ground
            .iter()
            .step_by(step)
            .map(|&[x, y]| Point3::new(x, y, PATH_Z_M))
            .collect();
        if (ground.len() - 1) % step != 0 {
            let [x, y] = ground[ground.len() - 1];
            points.push(Point3::new(x, y, PATH_Z_M));
        }
        let end = *points.last().expect("at least two points");
        let color = target_color(id_hash(&t.tracklet_id));
        let mut e = SceneEntity::new(stamp, "world", format!("tracklet/{}", t.tracklet_id));
        e.lifetime = lifetime;
        e.lines
            .push(LinePrimitive::new(LineType::LineStrip, points, 0.2, color));
        e.texts.push(TextPrimitive {
            pose: Pose::at(end.x, end.y, 1.5),
            billboard: true,
            font_size: 12.0,
            scale_invariant: true,
            color: Color::rgba(1.0, 1.0, 1.0, 1.0),
            text: t.tracklet_id.clone(),
        });
        SceneUpdate::push_at(&mut updates, t.end_ns, e);
    }
    updates
}
