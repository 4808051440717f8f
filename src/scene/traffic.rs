//! Records of cross-camera traffic scenes: enter/exit areas in camera images and their correspondences
//! across cameras, geographic areas, GPS fixes of probe vehicles, transit events (a vehicle enters or leaves a
//! geographic area) and ground-truth identities across cameras.
//!
//! Also the two pieces of geometry these records need: the local tangent plane that ties latitude and
//! longitude to the world frame ([`GeoOrigin`]), and the interpolation of GPS tracks through geographic
//! polygons ([`TransitTracker`]).

use crate::log::record::{Record, RecordKind};
use crate::viz::{Color, LinePrimitive, LineType, LocationFix, Point3, Pose, SceneEntity, TextPrimitive, Time};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, HashMap};

/// Every record type of this module (the crate's registry calls it).
pub fn record_kinds() -> Vec<RecordKind> {
    vec![
        RecordKind::of::<AreaLink>(),
        RecordKind::of::<CrossCameraIdentity>(),
        RecordKind::of::<GeoArea>(),
        RecordKind::of::<GpsFix>(),
        RecordKind::of::<ImageArea>(),
        RecordKind::of::<TransitEvent>(),
    ]
}

/// Whether targets come into a camera's view through an area or leave it there.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum AreaRole {
    Enter,
    Exit,
}

/// An enter or exit area in one camera's image: where tracks of that camera begin or end.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ImageArea {
    pub camera_id: String,
    /// Identifier of the area within its camera, e.g. `enter` or `exit_north`.
    pub area_id: String,
    pub role: AreaRole,
    /// The area's outline in the image, pixels (origin top-left, y down), at least three vertices.
    pub polygon_in_image_px: Vec<[f64; 2]>,
    /// The geographic area that covers the same stretch of ground, when there is one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub geo_area_id: Option<String>,
}

/// A correspondence: targets leaving `from`'s exit area may next appear in `to`'s enter area.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct AreaLink {
    pub from_camera_id: String,
    /// An exit area of `from_camera_id`.
    pub from_area_id: String,
    pub to_camera_id: String,
    /// An enter area of `to_camera_id`.
    pub to_area_id: String,
}

/// A polygon on the ground, in geographic coordinates and in the world frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct GeoArea {
    /// Identifier, unique in the scene, e.g. `cam_1.exit`.
    pub geo_area_id: String,
    /// Vertices as [latitude, longitude], degrees (WGS 84), at least three.
    pub polygon_lat_lon_deg: Vec<[f64; 2]>,
    /// The same vertices on the ground plane of the world frame, metres (see [`GeoOrigin`]).
    pub polygon_in_world_m: Vec<[f64; 2]>,
}

/// One GPS fix of a probe vehicle.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct GpsFix {
    /// Data time, nanoseconds.
    pub t_ns: u64,
    /// The vehicle's global identity (the `global_id` of [`CrossCameraIdentity`]).
    pub vehicle_id: u64,
    pub latitude_deg: f64,
    pub longitude_deg: f64,
    /// The fix on the ground plane of the world frame, metres.
    pub point_in_world_m: [f64; 2],
}

/// Whether a vehicle comes into a geographic area or goes out of it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum TransitKind {
    Enter,
    Leave,
}

/// A vehicle crossing the boundary of a geographic area, at a time interpolated between two GPS fixes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TransitEvent {
    /// Data time of the crossing, nanoseconds (linear interpolation between the fixes around it).
    pub t_ns: u64,
    pub vehicle_id: u64,
    pub geo_area_id: String,
    pub event: TransitKind,
    /// Where the interpolated track crosses the boundary, world frame, metres.
    pub point_in_world_m: [f64; 2],
}

/// Ground truth: which global target a single-camera track belongs to. Tracks without an entry are false
/// alarms.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CrossCameraIdentity {
    pub camera_id: String,
    /// The single-camera track id, as in the detections.
    pub track_id: u64,
    /// The target's identity across all cameras.
    pub global_id: u64,
    /// The target's true class (e.g. `sedan`), when known.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub class: Option<String>,
}

const EXAMPLE_QUAD: [[f64; 2]; 4] = [[1700.0, 560.0], [1920.0, 560.0], [1920.0, 900.0], [1600.0, 900.0]];

impl Record for ImageArea {
    const SCHEMA_NAME: &'static str = "argus.ImageArea";
    fn examples() -> Vec<Self> {
        vec![
            ImageArea {
                camera_id: "cam_1".into(),
                area_id: "enter".into(),
                role: AreaRole::Enter,
                polygon_in_image_px: EXAMPLE_QUAD.to_vec(),
                geo_area_id: Some("cam_1.enter".into()),
            },
            ImageArea {
                camera_id: "cam_2".into(),
                area_id: "exit".into(),
                role: AreaRole::Exit,
                polygon_in_image_px: EXAMPLE_QUAD[..3].to_vec(),
                geo_area_id: None,
            },
        ]
    }
}

impl Record for AreaLink {
    const SCHEMA_NAME: &'static str = "argus.AreaLink";
    fn examples() -> Vec<Self> {
        vec![AreaLink {
            from_camera_id: "cam_1".into(),
            from_area_id: "exit".into(),
            to_camera_id: "cam_2".into(),
            to_area_id: "enter".into(),
        }]
    }
}

impl Record for GeoArea {
    const SCHEMA_NAME: &'static str = "argus.GeoArea";
    fn examples() -> Vec<Self> {
        vec![GeoArea {
            geo_area_id: "cam_1.enter".into(),
            polygon_lat_lon_deg: vec![[42.4851, -71.1926], [42.4852, -71.1926], [42.4852, -71.1924]],
            polygon_in_world_m: vec![[0.0, 0.0], [0.0, 11.1], [16.4, 11.1]],
        }]
    }
}

impl Record for GpsFix {
    const SCHEMA_NAME: &'static str = "argus.GpsFix";
    fn examples() -> Vec<Self> {
        vec![GpsFix {
            t_ns: 12_250_000_000,
            vehicle_id: 17,
            latitude_deg: 42.4853117,
            longitude_deg: -71.1911245,
            point_in_world_m: [121.3, 23.4],
        }]
    }
}

impl Record for TransitEvent {
    const SCHEMA_NAME: &'static str = "argus.TransitEvent";
    fn examples() -> Vec<Self> {
        vec![
            TransitEvent {
                t_ns: 12_431_000_000,
                vehicle_id: 17,
                geo_area_id: "cam_1.exit".into(),
                event: TransitKind::Enter,
                point_in_world_m: [125.0, 23.6],
            },
            TransitEvent {
                t_ns: 13_950_000_000,
                vehicle_id: 17,
                geo_area_id: "cam_1.exit".into(),
                event: TransitKind::Leave,
                point_in_world_m: [140.0, 23.9],
            },
        ]
    }
}

impl Record for CrossCameraIdentity {
    const SCHEMA_NAME: &'static str = "argus.CrossCameraIdentity";
    fn examples() -> Vec<Self> {
        vec![
            CrossCameraIdentity {
                camera_id: "cam_2".into(),
                track_id: 4,
                global_id: 17,
                class: Some("sedan".into()),
            },
            CrossCameraIdentity {
                camera_id: "cam_3".into(),
                track_id: 11,
                global_id: 17,
                class: None,
            },
        ]
    }
}

/// The geographic position of the world frame's origin; the world's x axis points east, y north, z up.
///
/// Latitude and longitude map to the ground plane through the local equirectangular approximation, which is
/// exact to centimetres over a few kilometres and consistent in both directions at any size, which is what
/// a town scene needs.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct GeoOrigin {
    pub latitude_deg: f64,
    pub longitude_deg: f64,
}

/// Mean Earth radius, metres (the sphere of the equirectangular approximation).
pub const EARTH_RADIUS_M: f64 = 6_371_000.0;

impl GeoOrigin {
    /// A point of the ground plane as [latitude, longitude], degrees.
    pub fn to_lat_lon(&self, [x, y]: [f64; 2]) -> [f64; 2] {
        let cos_lat = self.latitude_deg.to_radians().cos();
        [
            self.latitude_deg + (y / EARTH_RADIUS_M).to_degrees(),
            self.longitude_deg + (x / (EARTH_RADIUS_M * cos_lat)).to_degrees(),
        ]
    }

    /// [latitude, longitude] in degrees as a point of the ground plane, metres.
    pub fn to_world(&self, [lat, lon]: [f64; 2]) -> [f64; 2] {
        let cos_lat = self.latitude_deg.to_radians().cos();
        [
            (lon - self.longitude_deg).to_radians() * EARTH_RADIUS_M * cos_lat,
            (lat - self.latitude_deg).to_radians() * EARTH_RADIUS_M,
        ]
    }
}

/// Whether `p` lies inside the polygon (even-odd rule; points on the boundary may go either way).
pub fn point_in_polygon(p: [f64; 2], polygon: &[[f64; 2]]) -> bool {
    let mut inside = false;
    let n = polygon.len();
    for i in 0..n {
        let (a, b) = (polygon[i], polygon[(i + n - 1) % n]);
        if (a[1] > p[1]) != (b[1] > p[1]) {
            let x = a[0] + (p[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
            if p[0] < x {
                inside = !inside;
            }
        }
    }
    inside
}

/// Where the segment p→q crosses the polygon's edges, as fractions of the way from p to q in (0, 1],
/// sorted.
fn crossings(p: [f64; 2], q: [f64; 2], polygon: &[[f64; 2]]) -> Vec<f64> {
    let d = [q[0] - p[0], q[1] - p[1]];
    let n = polygon.len();
    let mut out = Vec::new();
    for i in 0..n {
        let (a, b) = (polygon[i], polygon[(i + 1) % n]);
        let e = [b[0] - a[0], b[1] - a[1]];
        let denom = d[0] * e[1] - d[1] * e[0];
        if denom == 0.0 {
            continue; // parallel: touching along an edge changes nothing under the even-odd rule
        }
        let w = [a[0] - p[0], a[1] - p[1]];
        let u = (w[0] * e[1] - w[1] * e[0]) / denom; // along p→q
        let v = (w[0] * d[1] - w[1] * d[0]) / denom; // along a→b
                                                     // Half-open on both: a crossing at a fix belongs to the segment that ends there, and one through a
                                                     // vertex to one of its two edges only.
        if u > 0.0 && u <= 1.0 && (0.0..1.0).contains(&v) {
            out.push(u);
        }
    }
    out.sort_by(f64::total_cmp);
    out
}

/// Turns GPS fixes into transit events, one fix at a time, so that memory grows with the number of vehicles
/// and areas, not with the length of the track.
///
/// Between two fixes of a vehicle the track is a straight line at constant speed; each crossing of an
/// area's boundary on it is an event at the interpolated time. No event is made for the area a vehicle is
/// in at its first fix (its entry was not observed), nor across a gap longer than `max_gap_ns` between two
/// fixes (the crossing time would be a guess): the state is taken afresh from the fix after the gap.
pub struct TransitTracker {
    areas: Vec<GeoArea>,
    /// Where the areas are: only an area whose box a fix or a track segment meets is tested against it.
    index: AreaIndex,
    max_gap_ns: u64,
    /// Per vehicle: the last fix and the areas (indices, sorted) that fix was inside.
    vehicles: BTreeMap<u64, (GpsFix, Vec<usize>)>,
    gaps: u64,
}

impl TransitTracker {
    pub fn new(areas: Vec<GeoArea>, max_gap_ns: u64) -> Self {
        TransitTracker {
            index: AreaIndex::new(&areas),
            areas,
            max_gap_ns,
            vehicles: BTreeMap::new(),
            gaps: 0,
        }
    }

    /// The pairs of successive fixes that were further apart than the gap limit.
    pub fn gaps(&self) -> u64 {
        self.gaps
    }

    /// Adds the next fix of its vehicle (fixes of one vehicle come in time order) and appends the crossings
    /// since the vehicle's previous fix to `out`, in time order.
    pub fn push(&mut self, fix: &GpsFix, out: &mut Vec<TransitEvent>) {
        let q = fix.point_in_world_m;
        let inside_now = |areas: &[GeoArea], index: &AreaIndex| -> Vec<usize> {
            index
                .near(q, q)
                .into_iter()
                .filter(|&k| point_in_polygon(q, &areas[k].polygon_in_world_m))
                .collect()
        };
        let Some((last, inside)) = self.vehicles.get_mut(&fix.vehicle_id) else {
            let state = inside_now(&self.areas, &self.index);
            self.vehicles.insert(fix.vehicle_id, (fix.clone(), state));
            return;
        };
        let dt_ns = fix.t_ns.saturating_sub(last.t_ns);
        if dt_ns > self.max_gap_ns {
            self.gaps += 1;
            *inside = inside_now(&self.areas, &self.index);
            *last = fix.clone();
            return;
        }
        let p = last.point_in_world_m;
        let start = out.len();
        for k in self.index.near(p, q) {
            let area = &self.areas[k];
            for u in crossings(p, q, &area.polygon_in_world_m) {
                let now_inside = match inside.binary_search(&k) {
                    Ok(at) => {
                        inside.remove(at);
                        false
                    }
                    Err(at) => {
                        inside.insert(at, k);
                        true
                    }
                };
                out.push(TransitEvent {
                    t_ns: last.t_ns + (u * dt_ns as f64).round() as u64,
                    vehicle_id: fix.vehicle_id,
                    geo_area_id: area.geo_area_id.clone(),
                    event: if now_inside {
                        TransitKind::Enter
                    } else {
                        TransitKind::Leave
                    },
                    point_in_world_m: [p[0] + u * (q[0] - p[0]), p[1] + u * (q[1] - p[1])],
                });
            }
        }
        out[start..].sort_by(|a, b| a.t_ns.cmp(&b.t_ns).then_with(|| a.geo_area_id.cmp(&b.geo_area_id)));
        *last = fix.clone();
    }
}

/// The areas' bounding boxes on a grid of cells, so that a fix is tested against the areas near it and not
/// against every area of a city. A point outside an area's box is outside the area, and a segment whose box
/// misses the area's box crosses none of its edges; the boxes are widened by [`AreaIndex::MARGIN_M`] so that
/// rounding near an edge never decides that, and the areas found are tested exactly as before.
struct AreaIndex {
    boxes: Vec<[f64; 4]>,
    /// Cell → the areas (indices, ascending) whose box meets it. Looked up only, never iterated.
    cells: HashMap<(i64, i64), Vec<usize>>,
}

impl AreaIndex {
    const CELL_M: f64 = 100.0;
    const MARGIN_M: f64 = 1.0;

    fn new(areas: &[GeoArea]) -> Self {
        let mut boxes = Vec::with_capacity(areas.len());
        let mut cells: HashMap<(i64, i64), Vec<usize>> = HashMap::new();
        for (k, a) in areas.iter().enumerate() {
            let mut b = [f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY];
            for v in &a.polygon_in_world_m {
                b = [b[0].min(v[0]), b[1].min(v[1]), b[2].max(v[0]), b[3].max(v[1])];
            }
            let m = Self::MARGIN_M;
            let b = [b[0] - m, b[1] - m, b[2] + m, b[3] + m];
            if b[0].is_finite() && b[1].is_finite() && b[2].is_finite() && b[3].is_finite() {
                for cx in Self::cell(b[0])..=Self::cell(b[2]) {
                    for cy in Self::cell(b[1])..=Self::cell(b[3]) {
                        cells.entry((cx, cy)).or_default().push(k);
                    }
                }
            }
            boxes.push(b);
        }
        AreaIndex { boxes, cells }
    }

    fn cell(v: f64) -> i64 {
        (v / Self::CELL_M).floor() as i64
    }

    /// The areas (indices, ascending) whose box meets the box of the segment p→q.
    fn near(&self, p: [f64; 2], q: [f64; 2]) -> Vec<usize> {
        let lo = [p[0].min(q[0]), p[1].min(q[1])];
        let hi = [p[0].max(q[0]), p[1].max(q[1])];
        if !(lo[0].is_finite() && lo[1].is_finite() && hi[0].is_finite() && hi[1].is_finite()) {
            // Not a place on the ground: every area is tested, as without the index.
            return (0..self.boxes.len()).collect();
        }
        let mut out = Vec::new();
        for cx in Self::cell(lo[0])..=Self::cell(hi[0]) {
            for cy in Self::cell(lo[1])..=Self::cell(hi[1]) {
                for &k in self.cells.get(&(cx, cy)).into_iter().flatten() {
                    let b = self.boxes[k];
                    if lo[0] <= b[2] && hi[0] >= b[0] && lo[1] <= b[3] && hi[1] >= b[1] {
                        out.push(k);
                    }
                }
            }
        }
        out.sort_unstable();
        out.dedup();
        out
    }
}

/// Transit events of a whole set of fixes (any order), sorted by time, vehicle and area; and the number of
/// gaps that were not interpolated.
pub fn transit_events(fixes: &[GpsFix], areas: &[GeoArea], max_gap_ns: u64) -> (Vec<TransitEvent>, u64) {
    let mut sorted: Vec<&GpsFix> = fixes.iter().collect();
    sorted.sort_by_key(|f| (f.vehicle_id, f.t_ns));
    let mut tracker = TransitTracker::new(areas.to_vec(), max_gap_ns);
    let mut events = Vec::new();
    for f in sorted {
        tracker.push(f, &mut events);
    }
    events.sort_by(|a, b| {
        (a.t_ns, a.vehicle_id, &a.geo_area_id, a.event).cmp(&(b.t_ns, b.vehicle_id, &b.geo_area_id, b.event))
    });
    (events, tracker.gaps())
}

/// A GPS fix for Foxglove's Map panel: one frame per vehicle (`vehicle_<id>`), a stable colour per vehicle.
pub fn location_fix(fix: &GpsFix) -> LocationFix {
    let mut out = LocationFix::new(
        Time::from_ns(fix.t_ns),
        format!("vehicle_{}", fix.vehicle_id),
        fix.latitude_deg,
        fix.longitude_deg,
        0.0,
    );
    out.color = Some(crate::scene::viz::target_color(fix.vehicle_id));
    out
}

/// Geographic areas on the 3D panel's ground plane: an outline and a label each, green where targets enter a
/// camera's view, orange where they leave it, grey for areas no camera names.
pub fn area_entities(geo_areas: &[GeoArea], image_areas: &[ImageArea], stamp: Time) -> Vec<SceneEntity> {
    geo_areas
        .iter()
        .map(|g| {
            let role = image_areas
                .iter()
                .find(|a| a.geo_area_id.as_deref() == Some(g.geo_area_id.as_str()))
                .map(|a| a.role);
            let color = match role {
                Some(AreaRole::Enter) => Color::rgba(0.2, 0.8, 0.3, 0.9),
                Some(AreaRole::Exit) => Color::rgba(1.0, 0.55, 0.1, 0.9),
                None => Color::rgba(0.6, 0.6, 0.6, 0.9),
            };
            let points: Vec<Point3> = g
                .polygon_in_world_m
                .iter()
                .map(|&[x, y]| Point3::new(x, y, 0.02))
                .collect();
            let n = points.len().max(1) as f64;
            let (cx, cy) = (
                points.iter().map(|p| p.x).sum::<f64>() / n,
                points.iter().map(|p| p.y).sum::<f64>() / n,
            );
            let mut e = SceneEntity::new(stamp, "world", format!("area/{}", g.geo_area_id));
            e.lines
                .push(LinePrimitive::new(LineType::LineLoop, points, 0.15, color));
            e.texts.push(TextPrimitive {
                pose: Pose::at(cx, cy, 1.0),
                billboard: true,
                font_size: 12.0,
                scale_invariant: true,
                color: Color::rgba(1.0, 1.0, 1.0, 1.0),
                text: g.geo_area_id.clone(),
            });
            e
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square() -> GeoArea {
        GeoArea {
            geo_area_id: "sq".into(),
            polygon_lat_lon_deg: Vec::new(),
            polygon_in_world_m: vec![[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]],
        }
    }

    fn fix(t_s: u64, x: f64, y: f64) -> GpsFix {
        GpsFix {
            t_ns: t_s * 1_000_000_000,
            vehicle_id: 1,
            latitude_deg: 0.0,
            longitude_deg: 0.0,
            point_in_world_m: [x, y],
        }
    }

    #[test]
    fn geographic_round_trip() {
        let o = GeoOrigin {
            latitude_deg: 42.4851,
            longitude_deg: -71.1926,
        };
        for p in [[0.0, 0.0], [1234.5, -678.9], [-20_000.0, 35_000.0]] {
            let back = o.to_world(o.to_lat_lon(p));
            assert!(
                (back[0] - p[0]).abs() < 1e-6 && (back[1] - p[1]).abs() < 1e-6,
                "{p:?} {back:?}"
            );
        }
        // 0.001° of latitude is about 111 m.
        let north = o.to_world([o.latitude_deg + 0.001, o.longitude_deg]);
        assert!((north[1] - 111.19).abs() < 0.01, "{north:?}");
    }

    #[test]
    fn crossings_are_interpolated_between_fixes() {
        // Through the square at 5 m/s along y = 5: enters at x = 0 (t = 2 s), leaves at x = 10 (t = 4 s).
        let fixes: Vec<GpsFix> = (0..7).map(|t| fix(t, -10.0 + 5.0 * t as f64, 5.0)).collect();
        let (events, gaps) = transit_events(&fixes, &[square()], 5_000_000_000);
        assert_eq!(gaps, 0);
        let got: Vec<(u64, TransitKind)> = events.iter().map(|e| (e.t_ns, e.event)).collect();
        assert_eq!(
            got,
            [(2_000_000_000, TransitKind::Enter), (4_000_000_000, TransitKind::Leave)]
        );
        // A fix exactly on the boundary gives one event, not two.
        let fixes = [fix(0, -5.0, 5.0), fix(1, 0.0, 5.0), fix(2, 5.0, 5.0)];
        assert_eq!(transit_events(&fixes, &[square()], 5_000_000_000).0.len(), 1);
    }

    #[test]
    fn no_event_for_the_first_fix_or_across_a_gap() {
        let fixes = [
            fix(0, 5.0, 5.0),
            fix(1, 15.0, 5.0),
            fix(20, -5.0, 5.0),
            fix(21, 5.0, 5.0),
        ];
        let (events, gaps) = transit_events(&fixes, &[square()], 5_000_000_000);
        assert_eq!(gaps, 1);
        let got: Vec<(u64, TransitKind)> = events.iter().map(|e| (e.t_ns, e.event)).collect();
        assert_eq!(
            got,
            [(500_000_000, TransitKind::Leave), (20_500_000_000, TransitKind::Enter)]
        );
    }

    #[test]
    fn point_in_polygon_even_odd() {
        let sq = square().polygon_in_world_m;
        assert!(point_in_polygon([5.0, 5.0], &sq));
        assert!(!point_in_polygon([15.0, 5.0], &sq));
        assert!(!point_in_polygon([5.0, -0.1], &sq));
    }
}
