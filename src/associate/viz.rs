//! Trajectories on Foxglove's 3D panel: each trajectory as a line through its tracklets' start and end ground
//! points (so a link is the segment from one camera's exit to the next camera's entry), in a colour of its
//! id, with the id as a label at its last point.

use super::record::Trajectory;
use crate::scene::viz::target_color;
use crate::score::TrackletScore;
use crate::viz::{
    Color, Duration, KeyValuePair, LinePrimitive, LineType, Point3, Pose, SceneEntity, SceneUpdate, TextPrimitive, Time,
};
use std::collections::BTreeMap;

/// Height of the drawn trajectories above the ground, metres (over the tracklets' paths).
const TRAJECTORY_Z_M: f64 = 0.3;

/// One scene update per distinct trajectory end time (in time order) with the trajectories that end then and
/// have at least two ground points; each stays `lifetime_s` seconds.
pub(super) fn trajectory_scene(
    trajectories: &[Trajectory],
    tracklets: &[TrackletScore],
    lifetime_s: f64,
) -> Vec<(u64, SceneUpdate)> {
    let by_id: BTreeMap<&str, &TrackletScore> = tracklets.iter().map(|t| (t.tracklet_id.as_str(), t)).collect();
    let lifetime = Duration::from_ns((lifetime_s * 1e9).round() as i64);
    let mut drawn: Vec<(&Trajectory, Vec<Point3>)> = trajectories
        .iter()
        .map(|t| {
            let points = t
                .tracklet_ids
                .iter()
                .filter_map(|id| by_id.get(id.as_str()))
                .flat_map(|s| [s.start_point_in_world_m, s.end_point_in_world_m])
                .flatten()
                .map(|[x, y]| Point3::new(x, y, TRAJECTORY_Z_M))
                .collect();
            (t, points)
        })
        .filter(|(_, points): &(_, Vec<Point3>)| points.len() >= 2)
        .collect();
    drawn.sort_by_key(|(t, _)| (t.end_ns, t.trajectory_id));
    let mut updates: Vec<(u64, SceneUpdate)> = Vec::new();
    for (t, points) in drawn {
        let end = *points.last().expect("at least two points");
        let mut e = SceneEntity::new(
            Time::from_ns(t.end_ns),
            "world",
            format!("trajectory/{}", t.trajectory_id),
        );
        e.lifetime = lifetime;
        e.metadata.push(KeyValuePair::new("cameras", t.camera_ids.join(" ")));
        e.metadata
            .push(KeyValuePair::new("tracklets", t.tracklet_ids.join(" ")));
        e.lines.push(LinePrimitive::new(
            LineType::LineStrip,
            points,
            0.4,
            target_color(t.trajectory_id),
        ));
        e.texts.push(TextPrimitive {
            pose: Pose::at(end.x, end.y, 2.5),
            billboard: true,
            font_size: 14.0,
            scale_invariant: true,
            color: Color::rgba(1.0, 1.0, 1.0, 1.0),
            text: format!("T{}", t.trajectory_id),
        });
        SceneUpdate::push_at(&mut updates, t.end_ns, e);
    }
    updates
}
