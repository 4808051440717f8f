//! The Tsai camera model with one radial distortion term (kappa1), in Reg Willson's formulation as the PETS
//! 2009 calibration XML gives it (`Geometry`, `Intrinsic`, `Extrinsic`), and the parser of that XML.
//!
//! R. Y. Tsai, "A versatile camera calibration technique for high-accuracy 3D machine vision metrology using
//! off-the-shelf TV cameras and lenses", IEEE J. Robotics and Automation 3(4), 1987; R. Willson's reference
//! implementation (`cal_tran.c`, `cal_main.c`). The sensor plane is in millimetres; the XML's world is in
//! millimetres too, ours in metres, so only the translation is converted (every other world length cancels).

use crate::geometry::xml::Document;
use crate::geometry::Projection;
use crate::parse::ParseError;
use nalgebra::{Matrix2, Matrix2x3, Matrix3, Point3, Rotation3, Vector2, Vector3};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// A Tsai camera. Field names follow Willson's (`Ncx`, `dpx`, `kappa1`, ...), with their units.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Tsai {
    /// Number of sensor elements in the camera's x direction (Ncx).
    pub ncx: f64,
    /// Number of pixels in a frame-grabber line (Nfx).
    pub nfx: f64,
    /// Centre-to-centre distance of the sensor elements in x and y (dx, dy), millimetres on the sensor.
    pub dx_mm: f64,
    pub dy_mm: f64,
    /// Effective pixel size in x and y (dpx = dx·Ncx/Nfx, dpy = dy), millimetres on the sensor.
    pub dpx_mm: f64,
    pub dpy_mm: f64,
    /// Effective focal length (f), millimetres.
    pub focal_mm: f64,
    /// First radial distortion coefficient (kappa1) on the sensor plane, 1/mm²: Xu = Xd·(1 + kappa1·rd²).
    pub kappa1_per_mm2: f64,
    /// Image centre (Cx, Cy), pixels.
    pub cx_px: f64,
    pub cy_px: f64,
    /// Horizontal scale factor (sx), unitless.
    pub sx: f64,
    /// Translation of camera_from_world (Tx, Ty, Tz), metres (the XML gives millimetres).
    pub camera_from_world_translation_m: [f64; 3],
    /// Rotation camera_from_world as Willson's angles (Rx, Ry, Rz), radians: R = Rz·Ry·Rx.
    pub camera_from_world_rxyz_rad: [f64; 3],
}

/// A PETS 2009 calibration file: the camera's name, its image size and its model.
#[derive(Clone, Debug, PartialEq)]
pub struct TsaiCalibration {
    /// `Camera/@name`, e.g. `View_001`.
    pub camera_name: String,
    pub image_width_px: u32,
    pub image_height_px: u32,
    pub model: Tsai,
}

impl Tsai {
    /// Parses a PETS 2009 calibration file and keeps the model; see [`Tsai::calibration_from_xml`].
    pub fn from_xml(file_name: &str, text: &str) -> Result<Tsai, ParseError> {
        Ok(Tsai::calibration_from_xml(file_name, text)?.model)
    }

    /// Parses a PETS 2009 calibration file:
    /// `<Camera name><Geometry width height ncx nfx dx dy dpx dpy/><Intrinsic focal kappa1 cx cy sx/>
    /// <Extrinsic tx ty tz rx ry rz/></Camera>`, world lengths in millimetres. Rejects missing or non-finite
    /// values, sizes and lengths that are not positive, and a focal length or scale factor that is not.
    pub fn calibration_from_xml(file_name: &str, text: &str) -> Result<TsaiCalibration, ParseError> {
        let doc = Document::parse(file_name, text)?;
        let camera = doc.element("Camera")?;
        let camera_name = camera
            .attributes
            .iter()
            .find(|(k, _)| k == "name")
            .map(|(_, v)| v.clone())
            .unwrap_or_default();
        let positive = |path: &str, name: &str| -> Result<f64, ParseError> {
            let v = doc.attribute_number(path, name)?;
            if v > 0.0 {
                Ok(v)
            } else {
                Err(ParseError::at_path(
                    file_name,
                    path,
                    name,
                    &v.to_string(),
                    "a number > 0",
                ))
            }
        };
        let size = |name: &str| -> Result<u32, ParseError> {
            let v = positive("Camera/Geometry", name)?;
            if v.fract() == 0.0 && v <= f64::from(u32::MAX) {
                Ok(v as u32)
            } else {
                Err(ParseError::at_path(
                    file_name,
                    "Camera/Geometry",
                    name,
                    &v.to_string(),
                    "a whole number of pixels",
                ))
            }
        };
        let (g, i, e) = ("Camera/Geometry", "Camera/Intrinsic", "Camera/Extrinsic");
        let number = |path: &str, name: &str| doc.attribute_number(path, name);
        let mm_to_m = 1e-3;
        Ok(TsaiCalibration {
            camera_name,
            image_width_px: size("width")?,
            image_height_px: size("height")?,
            model: Tsai {
                ncx: positive(g, "ncx")?,
                nfx: positive(g, "nfx")?,
                dx_mm: positive(g, "dx")?,
                dy_mm: positive(g, "dy")?,
                dpx_mm: positive(g, "dpx")?,
                dpy_mm: positive(g, "dpy")?,
                focal_mm: positive(i, "focal")?,
                kappa1_per_mm2: number(i, "kappa1")?,
                cx_px: number(i, "cx")?,
                cy_px: number(i, "cy")?,
                sx: positive(i, "sx")?,
                camera_from_world_translation_m: [
                    number(e, "tx")? * mm_to_m,
                    number(e, "ty")? * mm_to_m,
                    number(e, "tz")? * mm_to_m,
                ],
                // Finite angles always give an orthonormal R (it is a product of three axis rotations), so
                // checking them finite is the whole orthonormality check.
                camera_from_world_rxyz_rad: [number(e, "rx")?, number(e, "ry")?, number(e, "rz")?],
            },
        })
    }

    /// Willson's `apply_RPY_transform`: r1..r9 from (Rx, Ry, Rz), i.e. R = Rz(Rz)·Ry(Ry)·Rx(Rx).
    pub fn camera_from_world(&self) -> Rotation3<f64> {
        let [rx, ry, rz] = self.camera_from_world_rxyz_rad;
        let (sa, ca) = rx.sin_cos();
        let (sb, cb) = ry.sin_cos();
        let (sg, cg) = rz.sin_cos();
        Rotation3::from_matrix_unchecked(Matrix3::new(
            cb * cg,
            cg * sa * sb - ca * sg,
            sa * sg + ca * cg * sb,
            cb * sg,
            sa * sb * sg + ca * cg,
            ca * sb * sg - cg * sa,
            -sb,
            cb * sa,
            ca * cb,
        ))
    }

    /// Tsai (1987) step 1: the rigid transform from the world to the camera frame, x_c = R x_w + T (metres).
    fn point_in_camera(&self, point_in_world: Point3<f64>) -> Vector3<f64> {
        self.camera_from_world() * point_in_world.coords + Vector3::from(self.camera_from_world_translation_m)
    }

    /// Tsai (1987) step 3, the explicit direction: undistorted sensor coordinates from distorted ones,
    /// Xu = Xd·(1 + kappa1·rd²), Yu = Yd·(1 + kappa1·rd²) (Willson's `distorted_to_undistorted_sensor_coord`).
    pub fn undistort_sensor(&self, [xd, yd]: [f64; 2]) -> [f64; 2] {
        let factor = 1.0 + self.kappa1_per_mm2 * (xd * xd + yd * yd);
        [xd * factor, yd * factor]
    }

    /// Tsai (1987) step 3, the implicit direction: distorted sensor coordinates from undistorted ones, the
    /// smallest positive root Rd of Ru = Rd·(1 + kappa1·Rd²) by Cardan's method as in Willson's
    /// `undistorted_to_distorted_sensor_coord`, polished by two Newton steps. `None` where no root exists:
    /// for kappa1 < 0 beyond Ru = (2/3)·sqrt(−1/(3·kappa1)), the edge of barrel distortion (Willson clamps
    /// there with a warning; we refuse).
    pub fn distort_sensor(&self, [xu, yu]: [f64; 2]) -> Option<[f64; 2]> {
        let k = self.kappa1_per_mm2;
        let ru = xu.hypot(yu);
        if ru == 0.0 || k == 0.0 {
            return Some([xu, yu]);
        }
        let c = 1.0 / k;
        let (q, r) = (c / 3.0, c * ru / 2.0);
        let disc = q * q * q + r * r;
        let mut rd = if disc >= 0.0 {
            let d = disc.sqrt();
            (r + d).cbrt() + (r - d).cbrt()
        } else {
            let d = (-disc).sqrt();
            let s = r.hypot(d).cbrt();
            let t = d.atan2(r) / 3.0;
            // The smaller positive of the three real roots.
            -s * t.cos() + 3f64.sqrt() * s * t.sin()
        };
        for _ in 0..2 {
            let f = rd + k * rd * rd * rd - ru;
            let df = 1.0 + 3.0 * k * rd * rd;
            if df <= 0.0 {
                break;
            }
            rd -= f / df;
        }
        let on_the_increasing_branch = 1.0 + 3.0 * k * rd * rd > 0.0;
        let solves = (rd + k * rd * rd * rd - ru).abs() <= 1e-12 * ru.max(1.0);
        (rd > 0.0 && on_the_increasing_branch && solves).then(|| [xu * rd / ru, yu * rd / ru])
    }

    /// Tsai (1987) step 4: distorted sensor coordinates (mm) to frame-buffer pixels,
    /// Xf = sx·Xd/dpx + Cx, Yf = Yd/dpy + Cy.
    fn sensor_to_pixel(&self, [xd, yd]: [f64; 2]) -> [f64; 2] {
        [self.sx * xd / self.dpx_mm + self.cx_px, yd / self.dpy_mm + self.cy_px]
    }

    /// The inverse of step 4: pixels to distorted sensor coordinates (mm).
    fn pixel_to_sensor(&self, [u, v]: [f64; 2]) -> [f64; 2] {
        [self.dpx_mm * (u - self.cx_px) / self.sx, self.dpy_mm * (v - self.cy_px)]
    }

    /// Rotation world_from_camera (camera frame: x right, y down, z forward, as OpenCV's).
    pub fn world_from_camera(&self) -> Rotation3<f64> {
        self.camera_from_world().inverse()
    }
}

impl Projection for Tsai {
    fn project(&self, point_in_world: Point3<f64>) -> Option<[f64; 2]> {
        let p = self.point_in_camera(point_in_world);
        if p.z <= 1e-9 {
            return None;
        }
        // Tsai (1987) step 2: perspective projection onto the undistorted sensor plane, Xu = f·xc/zc.
        let undistorted = [self.focal_mm * p.x / p.z, self.focal_mm * p.y / p.z];
        Some(self.sensor_to_pixel(self.distort_sensor(undistorted)?))
    }

    fn jacobian(&self, point_in_world: Point3<f64>) -> Option<Matrix2x3<f64>> {
        let p = self.point_in_camera(point_in_world);
        if p.z <= 1e-9 {
            return None;
        }
        let f = self.focal_mm;
        let [xd, yd] = self.distort_sensor([f * p.x / p.z, f * p.y / p.z])?;
        // Steps 2..4 chained. Step 3 is explicit from distorted to undistorted, so its derivative is the
        // inverse of d(Xu)/d(Xd) = (1 + kappa1·rd²)·I + 2·kappa1·Xd·Xdᵀ.
        let k = self.kappa1_per_mm2;
        let d = Vector2::new(xd, yd);
        let d_undistorted = Matrix2::identity() * (1.0 + k * d.norm_squared()) + d * d.transpose() * (2.0 * k);
        let d_distorted = d_undistorted.try_inverse()?;
        let d_sensor = Matrix2x3::new(
            f / p.z,
            0.0,
            -f * p.x / (p.z * p.z),
            0.0,
            f / p.z,
            -f * p.y / (p.z * p.z),
        );
        let d_pixel = Matrix2::new(self.sx / self.dpx_mm, 0.0, 0.0, 1.0 / self.dpy_mm);
        Some(d_pixel * d_distorted * d_sensor * self.camera_from_world().into_inner())
    }

    fn ray(&self, pixel: [f64; 2]) -> Option<(Point3<f64>, Vector3<f64>)> {
        let distorted = self.pixel_to_sensor(pixel);
        let rd2 = distorted[0].powi(2) + distorted[1].powi(2);
        // Past the edge of barrel distortion no world point maps to this pixel (see `distort_sensor`).
        if 1.0 + 3.0 * self.kappa1_per_mm2 * rd2 <= 0.0 {
            return None;
        }
        let [xu, yu] = self.undistort_sensor(distorted);
        let direction = self.world_from_camera() * Vector3::new(xu, yu, self.focal_mm);
        Some((self.position_in_world()?, direction.normalize()))
    }

    /// Willson's `image_coord_to_world_coord` with z_w = 0, by intersecting the ray with the ground.
    fn ground_point(&self, pixel: [f64; 2]) -> Option<[f64; 2]> {
        let (o, d) = self.ray(pixel)?;
        (d.z < 0.0).then(|| {
            let t = -o.z / d.z;
            [o.x + t * d.x, o.y + t * d.y]
        })
    }

    fn position_in_world(&self) -> Option<Point3<f64>> {
        let t = Vector3::from(self.camera_from_world_translation_m);
        Some(Point3::from(-(self.world_from_camera() * t)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::tests::assert_jacobian_matches_finite_differences;

    /// PETS 2009 View_001 as distributed.
    const VIEW_001: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<Camera name="View_001">
	<Geometry width="768" height="576" ncx="7.9500000000e+02" nfx="7.5200000000e+02" dx="4.8500000000e-03" dy="4.6500000000e-03" dpx="5.1273271277e-03" dpy="4.6500000000e-03"/>
	<Intrinsic focal="5.5549183034e+00" kappa1="5.1113043639e-03" cx="3.2422149053e+02" cy="2.8256650051e+02" sx="1.0937855397e+00"/>
	<Extrinsic tx="8.2873214225e+02" ty="-3.1754796051e+03" tz="3.5469298547e+04" rx="2.0405458695e+00" ry="-8.9337703748e-01" rz="-4.3056124791e-01"/>
 </Camera>"#;

    fn view_001() -> Tsai {
        Tsai::from_xml("View_001.xml", VIEW_001).unwrap()
    }

    #[test]
    fn the_pets_file_parses_with_metres_and_its_image_size() {
        let c = Tsai::calibration_from_xml("View_001.xml", VIEW_001).unwrap();
        assert_eq!(
            (c.camera_name.as_str(), c.image_width_px, c.image_height_px),
            ("View_001", 768, 576)
        );
        assert!((c.model.camera_from_world_translation_m[2] - 35.469298547).abs() < 1e-12);
        let r = c.model.camera_from_world().into_inner();
        assert!((r * r.transpose() - Matrix3::identity()).norm() < 1e-12);
        // The camera is some metres above the ground.
        let z = c.model.position_in_world().unwrap().z;
        assert!(z > 5.0 && z < 50.0, "camera height {z} m");
    }

    #[test]
    fn the_two_directions_of_the_radial_distortion_are_inverse() {
        for k in [5.1e-3, -5.1e-3, 0.0] {
            let c = Tsai {
                kappa1_per_mm2: k,
                ..view_001()
            };
            for xu in [[0.0, 0.0], [1.2, -0.7], [-2.0, 1.5], [0.01, 0.0]] {
                let xd = c.distort_sensor(xu).unwrap();
                let back = c.undistort_sensor(xd);
                assert!(
                    (back[0] - xu[0]).abs() < 1e-13 && (back[1] - xu[1]).abs() < 1e-13,
                    "{k} {xu:?}"
                );
            }
        }
        // Barrel distortion has an edge: Ru beyond (2/3)·sqrt(-1/(3 kappa1)) has no distorted point.
        let barrel = Tsai {
            kappa1_per_mm2: -5.1e-3,
            ..view_001()
        };
        let edge = 2.0 / 3.0 * (-1.0 / (3.0 * -5.1e-3f64)).sqrt();
        assert!(barrel.distort_sensor([edge * 0.999, 0.0]).is_some());
        assert!(barrel.distort_sensor([edge * 1.001, 0.0]).is_none());
    }

    #[test]
    fn pixels_round_trip_through_the_ground() {
        let c = view_001();
        for i in 0..=12 {
            for j in 0..=9 {
                let px = [768.0 * f64::from(i) / 12.0, 576.0 * f64::from(j) / 9.0];
                let Some([x, y]) = c.ground_point(px) else { continue };
                let back = c.project(Point3::new(x, y, 0.0)).unwrap();
                assert!((back[0] - px[0]).hypot(back[1] - px[1]) < 1e-8, "{px:?} -> {back:?}");
            }
        }
    }

    #[test]
    fn jacobians_match_finite_differences() {
        let c = view_001();
        for px in [[384.0, 288.0], [50.0, 500.0], [700.0, 400.0]] {
            let [x, y] = c.ground_point(px).unwrap();
            assert_jacobian_matches_finite_differences(&c, Point3::new(x, y, 0.0));
            assert_jacobian_matches_finite_differences(&c, Point3::new(x, y, 1.7));
        }
    }

    #[test]
    fn malformed_calibrations_are_rejected_with_their_place() {
        let check = |from: &str, to: &str, expected: &str| {
            let text = VIEW_001.replace(from, to);
            let e = Tsai::from_xml("View_001.xml", &text).unwrap_err();
            assert_eq!(e.to_string(), expected);
        };
        check(
            r#"kappa1="5.1113043639e-03""#,
            r#"kappa1="nan""#,
            r#"View_001.xml: Camera/Intrinsic: kappa1: "nan": expected a finite number"#,
        );
        check(
            r#"width="768""#,
            r#"width="-768""#,
            r#"View_001.xml: Camera/Geometry: width: "-768": expected a number > 0"#,
        );
        check(
            r#"width="768""#,
            r#"width="76.8""#,
            r#"View_001.xml: Camera/Geometry: width: "76.8": expected a whole number of pixels"#,
        );
        check(
            r#"rz="-4.3056124791e-01""#,
            r#"rz="inf""#,
            r#"View_001.xml: Camera/Extrinsic: rz: "inf": expected a finite number"#,
        );
        check(
            r#"dpx="5.1273271277e-03""#,
            "",
            r#"View_001.xml: Camera/Geometry: dpx: "": expected this attribute"#,
        );
        check(
            "<Intrinsic",
            "<Intrinsik",
            r#"View_001.xml: Camera/Intrinsic: "": expected this element"#,
        );
        assert!(Tsai::from_xml("View_001.xml", "<Camera><Geometry></Camera>").is_err());
        assert!(Tsai::from_xml("View_001.xml", "").is_err());
    }
}
