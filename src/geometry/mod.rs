//! Camera geometry: the camera models (pinhole with OpenCV distortion, Tsai, plane homography), projection
//! into the image and its Jacobian, rays back to the ground plane, and the calibration parsers and homography estimation that make the models.

pub mod homography;
pub mod pinhole;
pub mod tsai;
mod xml;

pub use homography::{
    cityflow_calibration_from_text, estimate_homography, gps_from_ground, homography_from_text, matrix3_from_text,
    reprojection_error, CityFlowCalibration, Homography, HomographyError, HomographyFit, HomographyText,
    ReprojectionError,
};
pub use pinhole::{pinhole_from_opencv_xml, Pinhole};
pub use tsai::{Tsai, TsaiCalibration};

use nalgebra::{Matrix2x3, Matrix3, Point3, Rotation3, UnitQuaternion, Vector3};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// How a camera maps the world to its image.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum CameraModel {
    /// A pinhole camera with OpenCV's distortion.
    Pinhole(Pinhole),
    /// Tsai's model with one radial distortion term, as PETS 2009 calibrates its views.
    Tsai(Tsai),
    /// A plane homography from the ground to the image (no centre of projection).
    Homography(Homography),
}

impl CameraModel {
    /// The camera's pose, world_from_camera, in OpenCV's camera frame (x right, y down, z forward): its
    /// centre in metres and its rotation; `None` for a homography.
    pub fn world_from_camera(&self) -> Option<(Point3<f64>, UnitQuaternion<f64>)> {
        match self {
            CameraModel::Pinhole(m) => Some((Point3::from(m.position_in_world_m), m.world_from_camera())),
            CameraModel::Tsai(m) => Some((
                m.position_in_world()?,
                UnitQuaternion::from_rotation_matrix(&m.world_from_camera()),
            )),
            CameraModel::Homography(_) => None,
        }
    }
}

/// What every camera model offers. World points are in metres in frame `world` (z up); pixels have their
/// origin at the image's top-left corner, x right, y down.
pub trait Projection {
    /// The pixel where a world point appears; `None` behind the camera, and where the lens model has no
    /// pixel for the direction (past the fold of a pinhole's distortion polynomial, past the edge of Tsai's
    /// barrel distortion).
    fn project(&self, point_in_world: Point3<f64>) -> Option<[f64; 2]>;
    /// The ray through a pixel: its origin and unit direction in the world; `None` for models without a
    /// centre of projection (plane homographies).
    fn ray(&self, pixel: [f64; 2]) -> Option<(Point3<f64>, Vector3<f64>)>;
    /// Where the ray through a pixel meets the ground plane z = 0; `None` above the horizon.
    fn ground_point(&self, pixel: [f64; 2]) -> Option<[f64; 2]>;
    /// The camera centre in the world, when the model has one.
    fn position_in_world(&self) -> Option<Point3<f64>>;
    /// The Jacobian d(u, v)/d(x, y, z) of [`Projection::project`] at a world point, analytic; `None` where
    /// `project` is.
    fn jacobian(&self, point_in_world: Point3<f64>) -> Option<Matrix2x3<f64>>;
}

impl Projection for CameraModel {
    fn project(&self, p: Point3<f64>) -> Option<[f64; 2]> {
        match self {
            CameraModel::Pinhole(m) => m.project(p),
            CameraModel::Tsai(m) => m.project(p),
            CameraModel::Homography(m) => m.project(p),
        }
    }
    fn ray(&self, pixel: [f64; 2]) -> Option<(Point3<f64>, Vector3<f64>)> {
        match self {
            CameraModel::Pinhole(m) => m.ray(pixel),
            CameraModel::Tsai(m) => m.ray(pixel),
            CameraModel::Homography(m) => m.ray(pixel),
        }
    }
    fn ground_point(&self, pixel: [f64; 2]) -> Option<[f64; 2]> {
        match self {
            CameraModel::Pinhole(m) => m.ground_point(pixel),
            CameraModel::Tsai(m) => m.ground_point(pixel),
            CameraModel::Homography(m) => m.ground_point(pixel),
        }
    }
    fn jacobian(&self, p: Point3<f64>) -> Option<Matrix2x3<f64>> {
        match self {
            CameraModel::Pinhole(m) => m.jacobian(p),
            CameraModel::Tsai(m) => m.jacobian(p),
            CameraModel::Homography(m) => m.jacobian(p),
        }
    }
    fn position_in_world(&self) -> Option<Point3<f64>> {
        match self {
            CameraModel::Pinhole(m) => m.position_in_world(),
            CameraModel::Tsai(m) => m.position_in_world(),
            CameraModel::Homography(m) => m.position_in_world(),
        }
    }
}

/// The rotation world_from_camera of a camera at `eye` looking at `target`, in OpenCV's camera frame
/// (x right, y down, z forward), with the world's z up. `None` when the view is vertical.
pub fn look_at(eye: Point3<f64>, target: Point3<f64>) -> Option<UnitQuaternion<f64>> {
    let forward = (target - eye).try_normalize(1e-12)?;
    let right = forward.cross(&Vector3::z()).try_normalize(1e-12)?;
    let down = forward.cross(&right);
    let basis = Matrix3::from_columns(&[right, down, forward]);
    Some(UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(
        basis,
    )))
}

/// Where the ray through `pixel` meets the ground, at most `max_range_m` from the camera horizontally (rays
/// above the horizon end at that range). Models without rays fall back to [`Projection::ground_point`].
pub fn ground_point_within(model: &impl Projection, pixel: [f64; 2], max_range_m: f64) -> Option<[f64; 2]> {
    let Some((origin, ray)) = model.ray(pixel) else {
        return model.ground_point(pixel);
    };
    let horizontal = ray.xy().norm();
    let t_range = if horizontal > 0.0 {
        max_range_m / horizontal
    } else {
        f64::INFINITY
    };
    let t = if ray.z < 0.0 {
        (-origin.z / ray.z).min(t_range)
    } else {
        t_range
    };
    t.is_finite().then(|| [origin.x + t * ray.x, origin.y + t * ray.y])
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// Checks a model's analytic Jacobian at `p` against central finite differences (step 1e-6 m; agreement
    /// to 1e-5 relative to the Jacobian's size, about the truncation error of the differences).
    #[track_caller]
    pub(crate) fn assert_jacobian_matches_finite_differences(model: &impl Projection, p: Point3<f64>) {
        let analytic = model.jacobian(p).expect("a Jacobian at a projectable point");
        let h = 1e-6;
        let mut numeric = Matrix2x3::zeros();
        for axis in 0..3 {
            let mut step = Vector3::zeros();
            step[axis] = h;
            let plus = model.project(p + step).expect("projectable near p");
            let minus = model.project(p - step).expect("projectable near p");
            numeric[(0, axis)] = (plus[0] - minus[0]) / (2.0 * h);
            numeric[(1, axis)] = (plus[1] - minus[1]) / (2.0 * h);
        }
        let scale = analytic.norm().max(1e-9);
        assert!(
            (analytic - numeric).norm() <= 1e-5 * scale,
            "at {p}: analytic {analytic} finite differences {numeric}"
        );
    }

    #[test]
    fn the_enum_dispatches_to_its_models() {
        let h = Homography::new(Matrix3::new(100.0, 0.0, 500.0, 0.0, -100.0, 500.0, 0.0, 0.0, 1.0)).unwrap();
        let model = CameraModel::Homography(h);
        assert_eq!(model.project(Point3::new(1.0, 1.0, 0.0)), Some([600.0, 400.0]));
        assert_eq!(model.ground_point([600.0, 400.0]), Some([1.0, 1.0]));
        assert!(model.world_from_camera().is_none());
        assert_jacobian_matches_finite_differences(&model, Point3::new(1.0, 2.0, 0.0));
    }
}
