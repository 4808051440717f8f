//! Candidate links between cameras on Foxglove's 3D panel: for each tracklet, its most likely incoming link
//! from another camera, as a line from the earlier tracklet's last ground point to its first, coloured from
//! red (P_link 0) to green (1), with P_link as a label. (Every candidate would be ten lines per tracklet:
//! unreadable, and more bytes than the scores; `/score/links` has them all.)
//!
//! Drawn from the stage's records alone (the links and the tracklet scores), so that `argus merge` of apply
//! shards, whose links into one tracklet come from several shards, draws what the single run draws.

use super::record::{LinkScore, TrackletScore};
use crate::viz::{
    Color, Duration, LinePrimitive, LineType, Point3, Pose, SceneEntity, SceneUpdate, TextPrimitive, Time,
};
use std::collections::BTreeMap;

/// Height of the drawn links above the ground, metres (over the tracklets' paths).
const LINK_Z_M: f64 = 0.3;

/// Per later tracklet, its best link from another camera so far: (from id, P_link).
#[derive(Debug, Default)]
pub struct LinkViz {
    best: BTreeMap<String, (String, f64)>,
}

impl LinkViz {
    /// Takes one link; links must come in (from id, to id) order (ties of P_link keep the smaller from id).
    pub fn add(&mut self, from_tracklet_id: &str, to_tracklet_id: &str, cross_camera: bool, p_link: f64) {
        if !cross_camera {
            return;
        }
        match self.best.get_mut(to_tracklet_id) {
            Some(e) if p_link > e.1 => *e = (from_tracklet_id.to_string(), p_link),
            Some(_) => {}
            None => {
                self.best
                    .insert(to_tracklet_id.to_string(), (from_tracklet_id.to_string(), p_link));
            }
        }
    }

    /// One update per distinct start time of a link's later tracklet, in time order; links whose ends both
    /// have ground points. `tracklets` are the stage's tracklet scores.
    pub fn draw(self, tracklets: &[TrackletScore], lifetime_s: f64) -> Vec<(u64, SceneUpdate)> {
        let by_id: BTreeMap<&str, &TrackletScore> = tracklets.iter().map(|t| (t.tracklet_id.as_str(), t)).collect();
        let lifetime = Duration::from_ns((lifetime_s * 1e9).round() as i64);
        let mut drawn: Vec<(u64, SceneEntity)> = Vec::new();
        for (to, (from, p_link)) in &self.best {
            let (Some(a), Some(b)) = (by_id.get(from.as_str()), by_id.get(to.as_str())) else {
                continue;
            };
            let (Some(p), Some(q)) = (a.end_point_in_world_m, b.start_point_in_world_m) else {
                continue;
            };
            let stamp = Time::from_ns(b.start_ns);
            let mut e = SceneEntity::new(stamp, "world", format!("link/{from}->{to}"));
            e.lifetime = lifetime;
            let color = Color::rgba(1.0 - p_link, *p_link, 0.2, 0.9);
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
                text: format!("{p_link:.2}"),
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
}

/// The drawing of `links` (sorted by (from id, to id)) over `tracklets`.
pub fn link_scene(links: &[LinkScore], tracklets: &[TrackletScore], lifetime_s: f64) -> Vec<(u64, SceneUpdate)> {
    let mut viz = LinkViz::default();
    for l in links {
        viz.add(
            &l.from_tracklet_id,
            &l.to_tracklet_id,
            l.from_camera_id != l.to_camera_id,
            l.p_link,
        );
    }
    viz.draw(tracklets, lifetime_s)
}
