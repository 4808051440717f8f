//! Candidate links between cameras on Foxglove's 3D panel: for each tracklet, its most likely incoming link
//! from another camera, as a line from the earlier tracklet's last ground point to its first, coloured from
//! red (P_link 0) to green (1), with P_link as a label. (Every candidate would be ten lines per tracklet:
//! unreadable, and more bytes than the scores; `/score/links` has them all.)

use super::record::LinkScore;
use crate::tracklets::Tracklet;
use crate::viz::{
    Color, Duration, LinePrimitive, LineType, Point3, Pose, SceneEntity, SceneUpdate, TextPrimitive, Time,
};
use std::collections::BTreeMap;

/// Height of the drawn links above the ground, metres (over the tracklets' paths).
const LINK_Z_M: f64 = 0.3;

/// One update per distinct start time of a link's later tracklet, in time order; per later tracklet its
/// best link from another camera whose ends both have ground points (ties: the smaller from id).
/// `tracklets` are the stage's sorted tracklets; `links` are sorted by (from id, to id).
pub(super) fn link_scene(links: &[LinkScore], tracklets: &[&Tracklet], lifetime_s: f64) -> Vec<(u64, SceneUpdate)> {
    let by_id: BTreeMap<&str, &Tracklet> = tracklets.iter().map(|t| (t.tracklet_id.as_str(), *t)).collect();
    let lifetime = Duration::from_ns((lifetime_s * 1e9).round() as i64);
    let mut best: BTreeMap<&str, &LinkScore> = BTreeMap::new();
    for l in links.iter().filter(|l| l.from_camera_id != l.to_camera_id) {
        let e = best.entry(l.to_tracklet_id.as_str()).or_insert(l);
        if l.p_link > e.p_link {
            *e = l;
        }
    }
    let mut drawn: Vec<(u64, SceneEntity)> = Vec::new();
    for l in best.into_values() {
        let (Some(a), Some(b)) = (
            by_id.get(l.from_tracklet_id.as_str()),
            by_id.get(l.to_tracklet_id.as_str()),
        ) else {
            continue;
        };
        let (Some(p), Some(q)) = (a.end_point_in_world_m, b.start_point_in_world_m) else {
            continue;
        };
        let stamp = Time::from_ns(b.start_ns);
        let mut e = SceneEntity::new(
            stamp,
            "world",
            format!("link/{}->{}", l.from_tracklet_id, l.to_tracklet_id),
        );
        e.lifetime = lifetime;
        let color = Color::rgba(1.0 - l.p_link, l.p_link, 0.2, 0.9);
        e.lines.push(LinePrimitive::new(
            LineType::LineStrip,
            vec![Point3::new(p[0], p[1], LINK_Z_M), Point3::new(q[0], q[1], LINK_Z_M)],
            0.3,
            color,
        ));
        e.texts.push(TextPrimitive {
            pose: Pose::at((p[0] + q[0]) / 2.0, (p[1] + q[1]) / 2.0, 2.0),
            billboard: true,
            font_size: 12.0,
            scale_invariant: true,
            color: Color::rgba(1.0, 1.0, 1.0, 1.0),
            text: format!("{:.2}", l.p_link),
        });
        drawn.push((b.start_ns, e));
    }
    drawn.sort_by(|x, y| (x.0, &x.1.id).cmp(&(y.0, &y.1.id)));
    let mut updates: Vec<(u64, SceneUpdate)> = Vec::new();
    for (t, e) in drawn {
        SceneUpdate::push_at(&mut updates, t, e);
    }
    updates
}
