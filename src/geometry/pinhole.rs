//! The pinhole camera with OpenCV's radial-tangential distortion (k1 k2 p1 p2 k3), and the parser of OpenCV
//! FileStorage calibrations as WILDTRACK ships them (camera matrix, distortion, Rodrigues `rvec`, `tvec`).

use crate::geometry::xml::Document;
use crate::geometry::Projection;
use crate::parse::ParseError;
use nalgebra::{Matrix2, Matrix2x3, Matrix3, Point3, Rotation3, UnitQuaternion, Vector2, Vector3};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// A pinhole camera: focal lengths and principal point in pixels, OpenCV's lens distortion, and its pose in
/// the world.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Pinhole {
    pub fx_px: f64,
    pub fy_px: f64,
    pub cx_px: f64,
    pub cy_px: f64,
    /// OpenCV's distortion coefficients `[k1, k2, p1, p2, k3]` on normalised image coordinates (unitless);
    /// all zero (the default when absent) is an ideal pinhole.
    #[serde(default)]
    pub distortion: [f64; 5],
    /// Camera centre in the world frame, metres.
    pub position_in_world_m: [f64; 3],
    /// Rotation world_from_camera as a unit quaternion [x, y, z, w]; the camera frame is OpenCV's
    /// (x right, y down, z forward).
    pub world_from_camera_xyzw: [f64; 4],
}

/// Newton's method for undistortion stops when the distortion of the estimate is this close to the
/// distorted point, in normalised image units (about 1e-11 px at a focal length of 1000 px) ...
const UNDISTORT_TOLERANCE: f64 = 1e-14;
/// ... and gives up (no ray) after this many iterations. It converges quadratically: 3 to 6 iterations
/// over the image for ordinary lenses.
const UNDISTORT_MAX_ITERATIONS: usize = 30;

impl Pinhole {
    pub fn world_from_camera(&self) -> UnitQuaternion<f64> {
        let [x, y, z, w] = self.world_from_camera_xyzw;
        UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z))
    }

    fn point_in_camera(&self, point_in_world: Point3<f64>) -> Vector3<f64> {
        self.world_from_camera().inverse() * (point_in_world - Point3::from(self.position_in_world_m))
    }

    /// OpenCV's distortion model (the `cv::projectPoints` equations, Brown–Conrady with k1 k2 k3 radial and
    /// p1 p2 tangential terms) on normalised coordinates `x' = X/Z, y' = Y/Z`:
    /// `x'' = x'·(1 + k1 r² + k2 r⁴ + k3 r⁶) + 2 p1 x'y' + p2 (r² + 2x'²)`,
    /// `y'' = y'·(1 + k1 r² + k2 r⁴ + k3 r⁶) + p1 (r² + 2y'²) + 2 p2 x'y'`.
    /// Returns the distorted point and its 2×2 Jacobian d(x'', y'')/d(x', y').
    pub fn distort(&self, [x, y]: [f64; 2]) -> ([f64; 2], Matrix2<f64>) {
        let [k1, k2, p1, p2, k3] = self.distortion;
        let r2 = x * x + y * y;
        let radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
        // d(radial)/d(r²)
        let radial_d = k1 + r2 * (2.0 * k2 + 3.0 * r2 * k3);
        let xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
        let yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y;
        let jacobian = Matrix2::new(
            radial + 2.0 * x * x * radial_d + 2.0 * p1 * y + 6.0 * p2 * x,
            2.0 * x * y * radial_d + 2.0 * p1 * x + 2.0 * p2 * y,
            2.0 * x * y * radial_d + 2.0 * p1 * x + 2.0 * p2 * y,
            radial + 2.0 * y * y * radial_d + 6.0 * p1 * y + 2.0 * p2 * x,
        );
        ([xd, yd], jacobian)
    }

    /// Whether the radial part of the distortion, `r ↦ r·(1 + k1 r² + k2 r⁴ + k3 r⁶)`, keeps increasing from
    /// the centre out to radius² `r2`. Past its first fold the model maps several directions to one pixel
    /// (strong barrel polynomials fold just outside the image they were fitted on), so projection stops there.
    pub fn radial_is_monotone_to(&self, r2: f64) -> bool {
        let [k1, k2, _, _, k3] = self.distortion;
        // d/dr of the radial map as a polynomial in s = r²: g(s) = 1 + 3 k1 s + 5 k2 s² + 7 k3 s³.
        let g = |s: f64| 1.0 + s * (3.0 * k1 + s * (5.0 * k2 + s * 7.0 * k3));
        // g's minimum over [0, r2] is at an end or where g'(s) = 3 k1 + 10 k2 s + 21 k3 s² vanishes.
        let (a, b, c) = (21.0 * k3, 10.0 * k2, 3.0 * k1);
        let mut candidates = vec![r2];
        if a.abs() > 1e-300 {
            let disc = b * b - 4.0 * a * c;
            if disc >= 0.0 {
                candidates.push((-b + disc.sqrt()) / (2.0 * a));
                candidates.push((-b - disc.sqrt()) / (2.0 * a));
            }
        } else if b.abs() > 1e-300 {
            candidates.push(-c / b);
        }
        candidates
            .into_iter()
            .filter(|s| (0.0..=r2).contains(s))
            .all(|s| g(s) > 0.0)
    }

    /// Inverts [`Pinhole::distort`]: the normalised point whose distortion is `distorted`. Newton's method
    /// with the analytic Jacobian, started at the distorted point, step halved when the residual grows; stops
    /// below [`UNDISTORT_TOLERANCE`] or fails after [`UNDISTORT_MAX_ITERATIONS`]. `None` when it does not
    /// converge or lands beyond the fold of the radial polynomial (no direction maps to that pixel).
    pub fn undistort(&self, distorted: [f64; 2]) -> Option<[f64; 2]> {
        if self.distortion == [0.0; 5] {
            return Some(distorted);
        }
        let target = Vector2::from(distorted);
        let residual_at = |x: &Vector2<f64>| {
            let (d, j) = self.distort([x.x, x.y]);
            (Vector2::from(d) - target, j)
        };
        let mut x = target;
        let (mut residual, mut jacobian) = residual_at(&x);
        for _ in 0..UNDISTORT_MAX_ITERATIONS {
            if residual.norm() <= UNDISTORT_TOLERANCE {
                break;
            }
            let step = jacobian.try_inverse()? * residual;
            let mut scale = 1.0;
            loop {
                let candidate = x - scale * step;
                let (r, j) = residual_at(&candidate);
                if r.norm() < residual.norm() || scale < 1e-6 {
                    (x, residual, jacobian) = (candidate, r, j);
                    break;
                }
                scale *= 0.5;
            }
            if !x.iter().all(|v| v.is_finite()) {
                return None;
            }
        }
        (residual.norm() <= UNDISTORT_TOLERANCE && self.radial_is_monotone_to(x.norm_squared())).then_some([x.x, x.y])
    }
}

impl Projection for Pinhole {
    fn project(&self, point_in_world: Point3<f64>) -> Option<[f64; 2]> {
        let p = self.point_in_camera(point_in_world);
        if p.z <= 1e-9 {
            return None;
        }
        let normalised = [p.x / p.z, p.y / p.z];
        if !self.radial_is_monotone_to(normalised[0].powi(2) + normalised[1].powi(2)) {
            return None;
        }
        let ([xd, yd], _) = self.distort(normalised);
        Some([self.fx_px * xd + self.cx_px, self.fy_px * yd + self.cy_px])
    }

    fn jacobian(&self, point_in_world: Point3<f64>) -> Option<Matrix2x3<f64>> {
        self.project(point_in_world)?;
        let p = self.point_in_camera(point_in_world);
        // Chain rule: pixels ← distorted ← normalised ← camera frame ← world.
        let d_normalised = Matrix2x3::new(1.0 / p.z, 0.0, -p.x / (p.z * p.z), 0.0, 1.0 / p.z, -p.y / (p.z * p.z));
        let (_, d_distorted) = self.distort([p.x / p.z, p.y / p.z]);
        let d_pixel = Matrix2::new(self.fx_px, 0.0, 0.0, self.fy_px);
        let camera_from_world = self.world_from_camera().inverse().to_rotation_matrix().into_inner();
        Some(d_pixel * d_distorted * d_normalised * camera_from_world)
    }

    fn ray(&self, [u, v]: [f64; 2]) -> Option<(Point3<f64>, Vector3<f64>)> {
        let [x, y] = self.undistort([(u - self.cx_px) / self.fx_px, (v - self.cy_px) / self.fy_px])?;
        Some((
            Point3::from(self.position_in_world_m),
            (self.world_from_camera() * Vector3::new(x, y, 1.0)).normalize(),
        ))
    }

    fn ground_point(&self, pixel: [f64; 2]) -> Option<[f64; 2]> {
        let (o, d) = self.ray(pixel)?;
        (d.z < 0.0).then(|| {
            let t = -o.z / d.z;
            [o.x + t * d.x, o.y + t * d.y]
        })
    }

    fn position_in_world(&self) -> Option<Point3<f64>> {
        Some(Point3::from(self.position_in_world_m))
    }
}

/// Reads an OpenCV FileStorage calibration pair as WILDTRACK ships it: `intrinsic` = (file name, text) with
/// `camera_matrix` (3×3) and `distortion_coefficients` (5: k1 k2 p1 p2 k3; 4 or 8 are not accepted), and
/// `extrinsic` = (file name, text) with `rvec` (Rodrigues vector of camera_from_world, radians) and `tvec`
/// (camera_from_world translation) in units of `extrinsic_unit_m` metres (WILDTRACK: centimetres, 0.01).
/// The world frame keeps the calibration's axes, scaled to metres.
pub fn pinhole_from_opencv_xml(
    intrinsic: (&str, &str),
    extrinsic: (&str, &str),
    extrinsic_unit_m: f64,
) -> Result<Pinhole, ParseError> {
    let (intrinsic_file, intrinsic_text) = intrinsic;
    let (extrinsic_file, extrinsic_text) = extrinsic;
    let doc = Document::parse(intrinsic_file, intrinsic_text)?;
    let k_path = "opencv_storage/camera_matrix/data";
    let k = doc.text_numbers(k_path, 9)?;
    let d = doc.text_numbers("opencv_storage/distortion_coefficients/data", 5)?;
    let (fx, fy, cx, cy) = (k[0], k[4], k[2], k[5]);
    let expected_zero = [(1, "k[0][1] (skew)"), (3, "k[1][0]"), (6, "k[2][0]"), (7, "k[2][1]")];
    for (i, name) in expected_zero {
        if k[i] != 0.0 {
            return Err(ParseError::at_path(
                intrinsic_file,
                k_path,
                name,
                &k[i].to_string(),
                "0",
            ));
        }
    }
    if k[8] != 1.0 {
        return Err(ParseError::at_path(
            intrinsic_file,
            k_path,
            "k[2][2]",
            &k[8].to_string(),
            "1",
        ));
    }
    for (value, name) in [(fx, "fx (k[0][0])"), (fy, "fy (k[1][1])")] {
        if value <= 0.0 {
            return Err(ParseError::at_path(
                intrinsic_file,
                k_path,
                name,
                &value.to_string(),
                "a focal length > 0",
            ));
        }
    }
    if !(extrinsic_unit_m.is_finite() && extrinsic_unit_m > 0.0) {
        return Err(ParseError::in_file(
            extrinsic_file,
            "unit",
            &extrinsic_unit_m.to_string(),
            "a length unit > 0 in metres",
        ));
    }
    let doc = Document::parse(extrinsic_file, extrinsic_text)?;
    let rvec = doc.text_numbers("opencv_storage/rvec", 3)?;
    let tvec = doc.text_numbers("opencv_storage/tvec", 3)?;
    let camera_from_world = rodrigues(Vector3::new(rvec[0], rvec[1], rvec[2]));
    let t_m = Vector3::new(tvec[0], tvec[1], tvec[2]) * extrinsic_unit_m;
    // x_camera = R x_world + t, so the centre is -Rᵀ t and world_from_camera = Rᵀ.
    let world_from_camera = camera_from_world.inverse();
    let centre = -(world_from_camera * t_m);
    let q = UnitQuaternion::from_rotation_matrix(&world_from_camera);
    Ok(Pinhole {
        fx_px: fx,
        fy_px: fy,
        cx_px: cx,
        cy_px: cy,
        distortion: [d[0], d[1], d[2], d[3], d[4]],
        position_in_world_m: [centre.x, centre.y, centre.z],
        world_from_camera_xyzw: [q.i, q.j, q.k, q.w],
    })
}

/// Rodrigues' rotation formula (as `cv::Rodrigues`): the rotation by angle |r| about the axis r/|r|,
/// R = I + sin θ [k]ₓ + (1 − cos θ) [k]ₓ².
pub fn rodrigues(r: Vector3<f64>) -> Rotation3<f64> {
    let theta = r.norm();
    if theta < 1e-300 {
        return Rotation3::identity();
    }
    let k = r / theta;
    let kx = k.cross_matrix();
    Rotation3::from_matrix_unchecked(Matrix3::identity() + kx * theta.sin() + kx * kx * (1.0 - theta.cos()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::tests::assert_jacobian_matches_finite_differences;
    use crate::geometry::{ground_point_within, look_at};

    fn camera() -> Pinhole {
        let eye = Point3::new(0.0, -10.0, 5.0);
        let q = look_at(eye, Point3::origin()).unwrap();
        Pinhole {
            fx_px: 800.0,
            fy_px: 800.0,
            cx_px: 500.0,
            cy_px: 400.0,
            distortion: [0.0; 5],
            position_in_world_m: [eye.x, eye.y, eye.z],
            world_from_camera_xyzw: [q.i, q.j, q.k, q.w],
        }
    }

    fn distorted_camera() -> Pinhole {
        // Values of the order of WILDTRACK's, milder so that the whole image is inside the fold.
        Pinhole {
            distortion: [-0.25, 0.12, 0.0015, -0.001, -0.02],
            ..camera()
        }
    }

    #[test]
    fn the_look_at_point_projects_to_the_principal_point() {
        let c = camera();
        let [u, v] = c.project(Point3::origin()).unwrap();
        assert!((u - 500.0).abs() < 1e-9 && (v - 400.0).abs() < 1e-9, "{u} {v}");
        let [x, y] = c.ground_point([500.0, 400.0]).unwrap();
        assert!(x.abs() < 1e-9 && y.abs() < 1e-9, "{x} {y}");
    }

    #[test]
    fn ground_points_reproject_to_their_pixels() {
        let c = camera();
        for px in [[100.0, 700.0], [900.0, 500.0], [500.0, 799.0]] {
            let [x, y] = c.ground_point(px).unwrap();
            let back = c.project(Point3::new(x, y, 0.0)).unwrap();
            assert!(
                (px[0] - back[0]).abs() < 1e-6 && (px[1] - back[1]).abs() < 1e-6,
                "{px:?} -> {back:?}"
            );
        }
        // Right of the image is right on the ground (+x, seen from the south), bottom is near.
        assert!(c.ground_point([900.0, 400.0]).unwrap()[0] > 0.0);
        assert!(c.ground_point([500.0, 799.0]).unwrap()[1] < 0.0);
        // Above the horizon: no ground point, but a clipped one at the range.
        assert!(c.ground_point([500.0, 0.0]).is_none());
        let [x, y] = ground_point_within(&c, [500.0, 0.0], 30.0).unwrap();
        assert!((x.hypot(y + 10.0) - 30.0).abs() < 1e-9);
    }

    #[test]
    fn distorted_rays_reproject_to_their_pixels_over_the_whole_image() {
        let c = distorted_camera();
        let mut worst: f64 = 0.0;
        for i in 0..=20 {
            for j in 0..=16 {
                let px = [1000.0 * f64::from(i) / 20.0, 800.0 * f64::from(j) / 16.0];
                let (origin, direction) = c.ray(px).unwrap_or_else(|| panic!("no ray through {px:?}"));
                let back = c.project(origin + 7.0 * direction).unwrap();
                worst = worst.max((back[0] - px[0]).hypot(back[1] - px[1]));
            }
        }
        assert!(worst < 1e-6, "worst round trip {worst:e} px");
    }

    #[test]
    fn distortion_moves_off_centre_points_and_not_the_centre() {
        let (plain, distorted) = (camera(), distorted_camera());
        let centre = Point3::origin();
        assert_eq!(plain.project(centre), distorted.project(centre));
        let off = Point3::new(3.0, 0.0, 0.0);
        let (a, b) = (plain.project(off).unwrap(), distorted.project(off).unwrap());
        assert!(
            b[0] < a[0],
            "barrel distortion pulls points towards the centre: {a:?} {b:?}"
        );
    }

    #[test]
    fn points_beyond_the_fold_of_the_distortion_do_not_project() {
        // WILDTRACK CVLab1's coefficients fold at about r² = 0.65 (normalised).
        let c = Pinhole {
            distortion: [-0.432486, 0.610623, 0.008234, 0.00186, -0.692371],
            ..camera()
        };
        assert!(c.radial_is_monotone_to(0.5));
        assert!(!c.radial_is_monotone_to(0.8));
        // A direction at r² = 1 in front of the camera: no pixel.
        let in_camera = Vector3::new(1.0, 0.0, 1.0);
        let p = Point3::from(c.position_in_world_m) + c.world_from_camera() * in_camera;
        assert!(c.project(p).is_none());
    }

    #[test]
    fn jacobians_match_finite_differences() {
        for c in [camera(), distorted_camera()] {
            for p in [
                Point3::new(0.0, 0.0, 0.0),
                Point3::new(2.5, -1.0, 0.0),
                Point3::new(-3.0, 4.0, 1.7),
            ] {
                assert_jacobian_matches_finite_differences(&c, p);
            }
        }
    }

    #[test]
    fn rodrigues_matches_the_axis_angle_rotation() {
        let r = Vector3::new(0.3, -0.2, 1.1);
        let expected = Rotation3::from_scaled_axis(r);
        assert!((rodrigues(r).matrix() - expected.matrix()).norm() < 1e-12);
        assert_eq!(rodrigues(Vector3::zeros()), Rotation3::identity());
    }

    const INTRINSIC: &str = r#"<?xml version="1.0"?>
<opencv_storage>
<camera_matrix type_id="opencv-matrix"><rows>3</rows><cols>3</cols><dt>d</dt>
  <data>1000 0.0 960 0.0 1000 540 0.0 0.0 1.0</data></camera_matrix>
<distortion_coefficients type_id="opencv-matrix"><rows>5</rows><cols>1</cols><dt>d</dt>
  <data>-0.1 0.01 0 0 0</data></distortion_coefficients>
</opencv_storage>"#;

    #[test]
    fn opencv_calibrations_give_the_camera_centre_in_metres() {
        // A camera 5 m above the origin looking straight down: R = rotation by pi about x, t = -R C.
        let extrinsic = "<opencv_storage><rvec>3.141592653589793 0 0</rvec><tvec>0 0 500</tvec></opencv_storage>";
        let c = pinhole_from_opencv_xml(("intr.xml", INTRINSIC), ("extr.xml", extrinsic), 0.01).unwrap();
        let centre = c.position_in_world().unwrap();
        assert!((centre - Point3::new(0.0, 0.0, 5.0)).norm() < 1e-9, "{centre}");
        assert_eq!(c.distortion, [-0.1, 0.01, 0.0, 0.0, 0.0]);
        let [u, v] = c.project(Point3::origin()).unwrap();
        assert!((u - 960.0).abs() < 1e-9 && (v - 540.0).abs() < 1e-9);
    }

    #[test]
    fn malformed_opencv_calibrations_are_rejected_with_their_place() {
        let extrinsic = "<opencv_storage><rvec>0 0 0</rvec><tvec>0 0 500</tvec></opencv_storage>";
        let bad = INTRINSIC.replace("1000 0.0 960", "-1000 0.0 960");
        let e = pinhole_from_opencv_xml(("intr.xml", &bad), ("extr.xml", extrinsic), 0.01).unwrap_err();
        assert_eq!(
            e.to_string(),
            r#"intr.xml: opencv_storage/camera_matrix/data: fx (k[0][0]): "-1000": expected a focal length > 0"#
        );
        let bad = "<opencv_storage><rvec>0 nan 0</rvec><tvec>0 0 500</tvec></opencv_storage>";
        let e = pinhole_from_opencv_xml(("intr.xml", INTRINSIC), ("extr.xml", bad), 0.01).unwrap_err();
        assert_eq!(
            e.to_string(),
            r#"extr.xml: opencv_storage/rvec: "nan": expected a finite number"#
        );
        let bad = "<opencv_storage><rvec>0 0</rvec><tvec>0 0 500</tvec></opencv_storage>";
        assert!(pinhole_from_opencv_xml(("intr.xml", INTRINSIC), ("extr.xml", bad), 0.01).is_err());
        let bad = "<opencv_storage><rvec>0 0 0</rvec>";
        assert!(pinhole_from_opencv_xml(("intr.xml", INTRINSIC), ("extr.xml", bad), 0.01).is_err());
    }
}
