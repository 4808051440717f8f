//! The 3D scene: `foxglove.SceneUpdate` with its entities, deletions and drawing primitives.
//!
//! Sizes and positions are in the units of the entity's frame, metres for argus's `world`.

use super::common::{
    require_all_properties, Bytes, Color, Duration, KeyValuePair, Point3, Pose, Quaternion, Time, Vector3,
};
use super::integer_enum::integer_enum;
use crate::log::record::Record;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// Entities to remove and entities to add or replace in the 3D panel, applied in that order.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
#[schemars(transform = require_all_properties)]
pub struct SceneUpdate {
    /// Entities to remove, applied before `entities`.
    #[serde(default)]
    pub deletions: Vec<SceneEntityDeletion>,
    /// Entities to add; each replaces any earlier entity on the same topic with the same `id`.
    #[serde(default)]
    pub entities: Vec<SceneEntity>,
}

impl SceneUpdate {
    /// Adds `entity` to the last update of `updates` when that one is at `t_ns`, else starts a new update at
    /// `t_ns`: entities pushed in time order become one update per time.
    pub fn push_at(updates: &mut Vec<(u64, SceneUpdate)>, t_ns: u64, entity: SceneEntity) {
        match updates.last_mut() {
            Some((time, update)) if *time == t_ns => update.entities.push(entity),
            _ => updates.push((
                t_ns,
                SceneUpdate {
                    entities: vec![entity],
                    ..SceneUpdate::default()
                },
            )),
        }
    }
}

integer_enum! {
    /// Which entities a [`SceneEntityDeletion`] removes.
    pub enum SceneEntityDeletionType {
        /// The entity on the same topic whose `id` matches.
        MatchingId = 0 as "MATCHING_ID",
        /// Every entity on the same topic.
        All = 1 as "ALL",
    }
}

/// A command to remove earlier entities.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct SceneEntityDeletion {
    /// Only matching entities with an earlier timestamp are removed.
    pub timestamp: Time,
    /// Whether to remove one entity by `id` or all of them.
    pub r#type: SceneEntityDeletionType,
    /// The entity to remove when `type` is `MATCHING_ID`; ignored otherwise.
    pub id: String,
}

impl SceneEntityDeletion {
    /// Removes the entity `id` if it is older than `timestamp`.
    pub fn matching_id(timestamp: Time, id: impl Into<String>) -> SceneEntityDeletion {
        SceneEntityDeletion {
            timestamp,
            r#type: SceneEntityDeletionType::MatchingId,
            id: id.into(),
        }
    }

    /// Removes every entity on the topic older than `timestamp`.
    pub fn all(timestamp: Time) -> SceneEntityDeletion {
        SceneEntityDeletion {
            timestamp,
            r#type: SceneEntityDeletionType::All,
            id: String::new(),
        }
    }
}

/// One visual element of the scene, made of any number of primitives that share its frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[schemars(transform = require_all_properties)]
pub struct SceneEntity {
    /// Time of the entity.
    pub timestamp: Time,
    /// Frame of reference of every primitive in the entity.
    pub frame_id: String,
    /// Identifier; a later entity with the same `id` on the same topic replaces this one.
    pub id: String,
    /// Time after `timestamp` at which the entity disappears; zero keeps it until it is replaced or deleted.
    pub lifetime: Duration,
    /// Whether the entity follows `frame_id` when that frame moves (true) or stays where it was drawn in the
    /// fixed frame (false).
    pub frame_locked: bool,
    /// User metadata, shown when the entity is selected; keys are unique.
    #[serde(default)]
    pub metadata: Vec<KeyValuePair>,
    /// Arrows.
    #[serde(default)]
    pub arrows: Vec<ArrowPrimitive>,
    /// Cubes and boxes.
    #[serde(default)]
    pub cubes: Vec<CubePrimitive>,
    /// Spheres and ellipsoids.
    #[serde(default)]
    pub spheres: Vec<SpherePrimitive>,
    /// Cylinders and cones.
    #[serde(default)]
    pub cylinders: Vec<CylinderPrimitive>,
    /// Lines.
    #[serde(default)]
    pub lines: Vec<LinePrimitive>,
    /// Triangle meshes.
    #[serde(default)]
    pub triangles: Vec<TriangleListPrimitive>,
    /// Text labels.
    #[serde(default)]
    pub texts: Vec<TextPrimitive>,
    /// 3D models.
    #[serde(default)]
    pub models: Vec<ModelPrimitive>,
}

impl SceneEntity {
    /// An entity with no primitives yet, no metadata, not frame-locked, that lives until replaced.
    pub fn new(timestamp: Time, frame_id: impl Into<String>, id: impl Into<String>) -> SceneEntity {
        SceneEntity {
            timestamp,
            frame_id: frame_id.into(),
            id: id.into(),
            lifetime: Duration::ZERO,
            frame_locked: false,
            metadata: Vec::new(),
            arrows: Vec::new(),
            cubes: Vec::new(),
            spheres: Vec::new(),
            cylinders: Vec::new(),
            lines: Vec::new(),
            triangles: Vec::new(),
            texts: Vec::new(),
            models: Vec::new(),
        }
    }
}

/// An arrow: a cylindrical shaft with a conical head.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct ArrowPrimitive {
    /// Position of the tail; the identity orientation points the arrow along +x.
    pub pose: Pose,
    /// Length of the shaft, metres.
    pub shaft_length: f64,
    /// Diameter of the shaft, metres.
    pub shaft_diameter: f64,
    /// Length of the head, metres.
    pub head_length: f64,
    /// Diameter of the base of the head, metres.
    pub head_diameter: f64,
    /// Colour.
    pub color: Color,
}

/// A box.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct CubePrimitive {
    /// Position of the centre and orientation.
    pub pose: Pose,
    /// Edge lengths along the box's x, y and z axes, metres.
    pub size: Vector3,
    /// Colour.
    pub color: Color,
}

/// A sphere or ellipsoid.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct SpherePrimitive {
    /// Position of the centre and orientation of the axes.
    pub pose: Pose,
    /// Diameters along the x, y and z axes, metres.
    pub size: Vector3,
    /// Colour.
    pub color: Color,
}

/// A cylinder, elliptic cylinder or truncated cone, with flat faces perpendicular to its z axis.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct CylinderPrimitive {
    /// Position of the centre and orientation.
    pub pose: Pose,
    /// Size of the bounding box along x, y and z, metres.
    pub size: Vector3,
    /// Diameter of the bottom face (lowest z) as a fraction of the bounding box, 0 to 1.
    pub bottom_scale: f64,
    /// Diameter of the top face (highest z) as a fraction of the bounding box, 0 to 1.
    pub top_scale: f64,
    /// Colour.
    pub color: Color,
}

integer_enum! {
    /// How the points of a [`LinePrimitive`] are joined.
    pub enum LineType {
        /// Connected segments 0-1, 1-2, …, (n-1)-n.
        LineStrip = 0 as "LINE_STRIP",
        /// A closed polygon: 0-1, 1-2, …, (n-1)-n, n-0.
        LineLoop = 1 as "LINE_LOOP",
        /// Separate segments 0-1, 2-3, 4-5, …
        LineList = 2 as "LINE_LIST",
    }
}

/// Points joined by straight lines.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[schemars(transform = require_all_properties)]
pub struct LinePrimitive {
    /// How the points are joined.
    pub r#type: LineType,
    /// Origin of `points` relative to the entity's frame.
    pub pose: Pose,
    /// Line width: metres, or screen pixels if `scale_invariant`.
    pub thickness: f64,
    /// Whether `thickness` is in screen pixels (true) or metres (false).
    pub scale_invariant: bool,
    /// The points, relative to `pose`.
    pub points: Vec<Point3>,
    /// Colour of the whole line; ignored when `colors` is non-empty.
    pub color: Color,
    /// One colour per point, or empty to use `color`.
    #[serde(default)]
    pub colors: Vec<Color>,
    /// Indices into `points` and `colors` giving the drawing order, or empty to use every point in order.
    #[serde(default)]
    pub indices: Vec<u32>,
}

impl LinePrimitive {
    /// A line of one colour through `points` (relative to the entity's frame), `thickness_m` metres wide.
    pub fn new(r#type: LineType, points: Vec<Point3>, thickness_m: f64, color: Color) -> LinePrimitive {
        LinePrimitive {
            r#type,
            pose: Pose::identity(),
            thickness: thickness_m,
            scale_invariant: false,
            points,
            color,
            colors: Vec::new(),
            indices: Vec::new(),
        }
    }
}

/// Triangles: `points` taken three at a time (0-1-2, 3-4-5, …), or as `indices` order them.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[schemars(transform = require_all_properties)]
pub struct TriangleListPrimitive {
    /// Origin of `points` relative to the entity's frame.
    pub pose: Pose,
    /// Vertices, relative to `pose`.
    pub points: Vec<Point3>,
    /// Colour of the whole surface; ignored when `colors` is non-empty.
    pub color: Color,
    /// One colour per vertex, or empty to use `color`.
    #[serde(default)]
    pub colors: Vec<Color>,
    /// Indices into `points` and `colors`, three per triangle, or empty to use every point in order.
    #[serde(default)]
    pub indices: Vec<u32>,
}

/// A text label.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct TextPrimitive {
    /// Centre of the text box; the identity orientation lays the text in the xy plane, running along +x.
    pub pose: Pose,
    /// Whether the text always faces the viewer (true) or follows `pose.orientation` (false).
    pub billboard: bool,
    /// Height of one line of text: metres, or screen pixels if `scale_invariant`.
    pub font_size: f64,
    /// Whether `font_size` is in screen pixels (true) or metres (false).
    pub scale_invariant: bool,
    /// Colour.
    pub color: Color,
    /// The text.
    pub text: String,
}

/// A 3D model, loaded from `url` or embedded in `data`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct ModelPrimitive {
    /// Origin of the model relative to the entity's frame.
    pub pose: Pose,
    /// Scale factor along each of the model's axes (1 keeps the model's size).
    pub scale: Vector3,
    /// Colour of the whole model, used only if `override_color`.
    pub color: Color,
    /// Whether to draw the model in `color` instead of its own materials.
    pub override_color: bool,
    /// Where to load the model from, or empty if it is in `data`.
    pub url: String,
    /// Media type of the model, e.g. `model/gltf-binary`; required with `data`.
    pub media_type: String,
    /// The model file itself, or empty if it is loaded from `url`.
    pub data: Bytes,
}

impl Record for SceneUpdate {
    const SCHEMA_NAME: &'static str = "foxglove.SceneUpdate";

    fn examples() -> Vec<SceneUpdate> {
        let t = Time::from_ns(12_500_000_000);
        let red = Color::rgba(1.0, 0.0, 0.0, 1.0);
        let square = vec![
            Point3::new(0.0, 0.0, 0.0),
            Point3::new(1.0, 0.0, 0.0),
            Point3::new(1.0, 1.0, 0.0),
            Point3::new(0.0, 1.0, 0.0),
        ];
        let lines = LineType::ALL
            .iter()
            .map(|&line_type| LinePrimitive::new(line_type, square.clone(), 0.05, red))
            .chain([LinePrimitive {
                scale_invariant: true,
                colors: vec![red, red, red, Color::rgba(0.0, 0.0, 1.0, 0.5)],
                indices: vec![0, 1, 2, 3],
                ..LinePrimitive::new(LineType::LineStrip, square.clone(), 2.0, red)
            }])
            .collect();
        let everything = SceneEntity {
            lifetime: Duration::from_ns(500_000_000),
            frame_locked: true,
            metadata: vec![KeyValuePair::new("camera", "cam1")],
            arrows: vec![ArrowPrimitive {
                pose: Pose {
                    orientation: Quaternion::from_yaw(0.5),
                    ..Pose::at(1.0, 2.0, 0.0)
                },
                shaft_length: 1.0,
                shaft_diameter: 0.1,
                head_length: 0.3,
                head_diameter: 0.2,
                color: red,
            }],
            cubes: vec![CubePrimitive {
                pose: Pose::at(3.0, 0.0, 0.5),
                size: Vector3::new(1.0, 1.0, 1.0),
                color: red,
            }],
            spheres: vec![SpherePrimitive {
                pose: Pose::identity(),
                size: Vector3::new(2.0, 1.0, 0.01),
                color: Color::rgba(0.0, 1.0, 0.0, 0.3),
            }],
            cylinders: vec![CylinderPrimitive {
                pose: Pose::at(0.0, 5.0, 1.0),
                size: Vector3::new(0.5, 0.5, 2.0),
                bottom_scale: 1.0,
                top_scale: 0.0,
                color: red,
            }],
            lines,
            triangles: vec![
                TriangleListPrimitive {
                    pose: Pose::identity(),
                    points: square[..3].to_vec(),
                    color: red,
                    colors: Vec::new(),
                    indices: Vec::new(),
                },
                TriangleListPrimitive {
                    pose: Pose::identity(),
                    points: square.clone(),
                    color: red,
                    colors: vec![red; 4],
                    indices: vec![0, 1, 2, 0, 2, 3],
                },
            ],
            texts: vec![TextPrimitive {
                pose: Pose::at(0.0, 0.0, 2.0),
                billboard: true,
                font_size: 14.0,
                scale_invariant: true,
                color: Color::rgba(1.0, 1.0, 1.0, 1.0),
                text: "track 7".into(),
            }],
            models: vec![
                ModelPrimitive {
                    pose: Pose::identity(),
                    scale: Vector3::new(1.0, 1.0, 1.0),
                    color: red,
                    override_color: false,
                    url: "package://argus/camera.glb".into(),
                    media_type: String::new(),
                    data: Bytes::default(),
                },
                ModelPrimitive {
                    pose: Pose::identity(),
                    scale: Vector3::new(0.5, 0.5, 0.5),
                    color: red,
                    override_color: true,
                    url: String::new(),
                    media_type: "model/gltf-binary".into(),
                    data: Bytes(b"glTF\x02\x00\x00\x00".to_vec()),
                },
            ],
            ..SceneEntity::new(t, "world", "everything")
        };
        vec![
            SceneUpdate::default(),
            SceneUpdate {
                deletions: vec![
                    SceneEntityDeletion::matching_id(t, "track/3"),
                    SceneEntityDeletion::all(t),
                ],
                entities: vec![SceneEntity::new(t, "world", "empty"), everything],
            },
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    const ENTITY_FIELDS: [&str; 14] = [
        "timestamp",
        "frame_id",
        "id",
        "lifetime",
        "frame_locked",
        "metadata",
        "arrows",
        "cubes",
        "spheres",
        "cylinders",
        "lines",
        "triangles",
        "texts",
        "models",
    ];

    #[test]
    fn new_entity_writes_every_array_empty() {
        let entity = SceneEntity::new(Time::from_ns(2_000_000_001), "world", "cam1/fov");
        let value = serde_json::to_value(&entity).unwrap();
        let mut keys: Vec<&str> = value.as_object().unwrap().keys().map(String::as_str).collect();
        let mut expected = ENTITY_FIELDS.to_vec();
        keys.sort_unstable();
        expected.sort_unstable();
        assert_eq!(keys, expected);
        for field in &ENTITY_FIELDS[5..] {
            assert_eq!(value[field], json!([]), "{field}");
        }
        assert_eq!(value["timestamp"], json!({"sec": 2, "nsec": 1}));
        assert_eq!(value["lifetime"], json!({"sec": 0, "nsec": 0}));
    }

    #[test]
    fn empty_update_writes_both_arrays() {
        assert_eq!(
            serde_json::to_value(SceneUpdate::default()).unwrap(),
            json!({"deletions": [], "entities": []})
        );
    }

    #[test]
    fn schema_requires_every_entity_field() {
        let schema = serde_json::to_value(schemars::schema_for!(SceneEntity)).unwrap();
        let mut required: Vec<&str> = schema["required"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_str().unwrap())
            .collect();
        let mut expected = ENTITY_FIELDS.to_vec();
        required.sort_unstable();
        expected.sort_unstable();
        assert_eq!(required, expected);
    }

    #[test]
    fn entity_without_arrays_decodes_with_empty_arrays() {
        let entity: SceneEntity = serde_json::from_value(json!({
            "timestamp": {"sec": 2, "nsec": 1},
            "frame_id": "world",
            "id": "cam1/fov",
            "lifetime": {"sec": 0, "nsec": 0},
            "frame_locked": false,
        }))
        .unwrap();
        assert_eq!(
            entity,
            SceneEntity::new(Time::from_ns(2_000_000_001), "world", "cam1/fov")
        );
    }

    #[test]
    fn enums_are_integers() {
        let line = LinePrimitive::new(LineType::LineList, Vec::new(), 0.1, Color::rgba(0.0, 0.0, 0.0, 1.0));
        assert_eq!(serde_json::to_value(&line).unwrap()["type"], json!(2));
        let deletion = SceneEntityDeletion::all(Time::ZERO);
        assert_eq!(serde_json::to_value(&deletion).unwrap()["type"], json!(1));
        assert_eq!(
            serde_json::from_value::<LineType>(json!(1)).unwrap(),
            LineType::LineLoop
        );
    }

    #[test]
    fn unknown_enum_integer_is_an_error_not_a_panic() {
        for value in [json!(3), json!(256), json!(-1), json!(1.5), json!("LINE_LIST")] {
            assert!(serde_json::from_value::<LineType>(value.clone()).is_err(), "{value}");
        }
        let err = serde_json::from_value::<LineType>(json!(3)).unwrap_err().to_string();
        assert_eq!(
            err,
            "3 is not a LineType; expected one of 0 (LINE_STRIP), 1 (LINE_LOOP), 2 (LINE_LIST)"
        );
    }

    #[test]
    fn enum_schema_is_an_integer_enumeration() {
        let schema = serde_json::to_value(schemars::schema_for!(LineType)).unwrap();
        assert_eq!(schema["type"], "integer");
        assert_eq!(schema["enum"], json!([0, 1, 2]));
    }

    #[test]
    fn model_data_is_base64() {
        let model = &SceneUpdate::examples()[1].entities[1].models[1];
        assert_eq!(serde_json::to_value(model).unwrap()["data"], json!("Z2xURgIAAAA="));
    }
}
