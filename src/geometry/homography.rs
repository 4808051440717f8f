//! Plane homographies between the ground and an image: the camera model, the parsers of 3×3 text files
//! (ETH/BIWI `H.txt`, NGSIM camera homographies) and of CityFlow's `calibration.txt` (GPS → pixel), and
//! estimation from point pairs by the normalised DLT with its reprojection error.

use crate::geometry::xml::finite;
use crate::geometry::Projection;
use crate::parse::ParseError;
use nalgebra::{DMatrix, Matrix2x3, Matrix3, Point3, Vector3};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// A camera known only through the homography from the ground plane to its image.
///
/// A homography knows nothing off the plane: [`Projection::project`] takes a world point at its footprint
/// (z is ignored, and the Jacobian's z column is zero), and it has no centre of projection, so
/// [`Projection::ray`] is `None`. Nor can it tell points behind the camera from points in front: limit it to
/// the part of the ground its image covers.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Homography {
    /// Row-major 3×3 matrix from ground points (metres, homogeneous `[x, y, 1]`) to pixels (homogeneous).
    pub image_from_ground: [f64; 9],
}

/// Why a matrix or a set of point pairs gives no usable homography.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum HomographyError {
    #[error("the matrix has an entry that is not a finite number")]
    NotFinite,
    #[error("the matrix is singular or ill-conditioned (reciprocal condition number {reciprocal_condition:e} after balancing, below {RECIPROCAL_CONDITION_MIN:e})")]
    IllConditioned { reciprocal_condition: f64 },
    #[error("{found} point pairs, at least 4 are needed")]
    TooFewPoints { found: usize },
    #[error("{from} source points and {to} target points: expected as many of each")]
    CountMismatch { from: usize, to: usize },
    #[error("the points are degenerate (collinear or coincident): no unique homography")]
    Degenerate,
}

/// Matrices whose reciprocal condition number (smallest over largest singular value), after balancing the
/// rows and columns (a change of units on each axis), is below this are refused: inverting them loses more
/// than 10 of the 16 digits of a double.
pub const RECIPROCAL_CONDITION_MIN: f64 = 1e-10;

impl Homography {
    /// A homography from its image_from_ground matrix, checked finite and well-conditioned.
    pub fn new(image_from_ground: Matrix3<f64>) -> Result<Homography, HomographyError> {
        check_conditioning(&image_from_ground)?;
        Ok(Homography {
            image_from_ground: row_major(&image_from_ground),
        })
    }

    /// A homography from the inverse direction (image → ground, as ETH/BIWI and NGSIM give it).
    pub fn from_ground_from_image(ground_from_image: Matrix3<f64>) -> Result<Homography, HomographyError> {
        check_conditioning(&ground_from_image)?;
        let inverse = ground_from_image.try_inverse().ok_or(HomographyError::IllConditioned {
            reciprocal_condition: 0.0,
        })?;
        Homography::new(inverse)
    }

    pub fn image_from_ground(&self) -> Matrix3<f64> {
        Matrix3::from_row_slice(&self.image_from_ground)
    }

    /// The inverse map, pixels to ground metres; `None` if the record holds a singular matrix.
    pub fn ground_from_image(&self) -> Option<Matrix3<f64>> {
        self.image_from_ground().try_inverse()
    }
}

/// Applies a homography to a 2-D point; `None` on the line that maps to infinity.
pub fn apply(h: &Matrix3<f64>, [x, y]: [f64; 2]) -> Option<[f64; 2]> {
    let p = h * Vector3::new(x, y, 1.0);
    let scale = h.row(2).abs().sum() * (1.0 + x.abs() + y.abs());
    (p.z.abs() > 1e-14 * scale)
        .then(|| [p.x / p.z, p.y / p.z])
        .filter(|q| q.iter().all(|v| v.is_finite()))
}

fn row_major(m: &Matrix3<f64>) -> [f64; 9] {
    [
        m[(0, 0)],
        m[(0, 1)],
        m[(0, 2)],
        m[(1, 0)],
        m[(1, 1)],
        m[(1, 2)],
        m[(2, 0)],
        m[(2, 1)],
        m[(2, 2)],
    ]
}

/// Refuses non-finite entries and (numerically) singular matrices. The raw condition number of a
/// homography depends on the units of its two planes (pixels against metres or degrees), so it is measured
/// after balancing: rows and columns scaled to unit norm, alternately, a few times (Sinkhorn-style).
fn check_conditioning(m: &Matrix3<f64>) -> Result<(), HomographyError> {
    if !m.iter().all(|v| v.is_finite()) {
        return Err(HomographyError::NotFinite);
    }
    let mut b = *m;
    for _ in 0..8 {
        for mut row in b.row_iter_mut() {
            let n = row.norm();
            if n == 0.0 {
                return Err(HomographyError::IllConditioned {
                    reciprocal_condition: 0.0,
                });
            }
            row /= n;
        }
        for mut column in b.column_iter_mut() {
            let n = column.norm();
            if n == 0.0 {
                return Err(HomographyError::IllConditioned {
                    reciprocal_condition: 0.0,
                });
            }
            column /= n;
        }
    }
    let s = b.singular_values();
    let reciprocal_condition = s.min() / s.max();
    if reciprocal_condition.is_finite() && reciprocal_condition >= RECIPROCAL_CONDITION_MIN {
        Ok(())
    } else {
        Err(HomographyError::IllConditioned { reciprocal_condition })
    }
}

impl Projection for Homography {
    fn project(&self, point_in_world: Point3<f64>) -> Option<[f64; 2]> {
        apply(&self.image_from_ground(), [point_in_world.x, point_in_world.y])
    }

    fn jacobian(&self, point_in_world: Point3<f64>) -> Option<Matrix2x3<f64>> {
        // d(a/w)/dx = (h00·w − a·h20)/w², and likewise; z does not enter.
        let h = self.image_from_ground();
        self.project(point_in_world)?;
        let p = h * Vector3::new(point_in_world.x, point_in_world.y, 1.0);
        let w2 = p.z * p.z;
        Some(Matrix2x3::new(
            (h[(0, 0)] * p.z - p.x * h[(2, 0)]) / w2,
            (h[(0, 1)] * p.z - p.x * h[(2, 1)]) / w2,
            0.0,
            (h[(1, 0)] * p.z - p.y * h[(2, 0)]) / w2,
            (h[(1, 1)] * p.z - p.y * h[(2, 1)]) / w2,
            0.0,
        ))
    }

    fn ray(&self, _pixel: [f64; 2]) -> Option<(Point3<f64>, Vector3<f64>)> {
        None
    }

    fn ground_point(&self, pixel: [f64; 2]) -> Option<[f64; 2]> {
        apply(&self.ground_from_image()?, pixel)
    }

    fn position_in_world(&self) -> Option<Point3<f64>> {
        None
    }
}

/// Which way a homography text file maps, and how its two planes are written.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HomographyText {
    /// The file maps pixels to the ground (ETH/BIWI, NGSIM) rather than the ground to pixels.
    pub maps_image_to_ground: bool,
    /// The file's pixels are `[row, column]` (ETH/BIWI; see the test that checks this on seq_hotel) rather
    /// than `[column, row]` (x right, y down).
    pub pixel_row_first: bool,
    /// Length of the file's ground unit in metres (1 for metres, 0.3048 for NGSIM's feet).
    pub ground_unit_m: f64,
}

/// Reads a 3×3 matrix written as three lines of three numbers (blank lines and `#` comments are skipped).
pub fn matrix3_from_text(file_name: &str, text: &str) -> Result<Matrix3<f64>, ParseError> {
    let mut rows: Vec<[f64; 3]> = Vec::new();
    for (index, line) in text.lines().enumerate() {
        let line_number = index as u64 + 1;
        let content = line.split('#').next().unwrap_or("").trim();
        if content.is_empty() {
            continue;
        }
        let words: Vec<&str> = content.split_whitespace().collect();
        if words.len() != 3 {
            return Err(ParseError::at_line(file_name, line_number, "row", content, "3 numbers"));
        }
        let mut row = [0.0; 3];
        for (k, word) in words.iter().enumerate() {
            row[k] = finite(word).ok_or_else(|| {
                ParseError::at_line(
                    file_name,
                    line_number,
                    &format!("column {}", k + 1),
                    word,
                    "a finite number",
                )
            })?;
        }
        if rows.len() == 3 {
            return Err(ParseError::at_line(
                file_name,
                line_number,
                "row",
                content,
                "only 3 rows",
            ));
        }
        rows.push(row);
    }
    if rows.len() != 3 {
        return Err(ParseError::in_file(
            file_name,
            "rows",
            &rows.len().to_string(),
            "3 rows of 3 numbers",
        ));
    }
    Ok(Matrix3::from_fn(|r, c| rows[r][c]))
}

/// Reads a 3×3 homography text file (ETH/BIWI `H.txt`, NGSIM `cameraN_homo.txt`) and converts it to our
/// convention: ground metres → pixels `[column, row]`.
pub fn homography_from_text(file_name: &str, text: &str, format: HomographyText) -> Result<Homography, ParseError> {
    let m = matrix3_from_text(file_name, text)?;
    if !(format.ground_unit_m.is_finite() && format.ground_unit_m > 0.0) {
        return Err(ParseError::in_file(
            file_name,
            "ground unit",
            &format.ground_unit_m.to_string(),
            "a length > 0 in metres",
        ));
    }
    let swap = Matrix3::new(0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0);
    let identity = Matrix3::identity();
    let file_pixels_from_pixels = if format.pixel_row_first { swap } else { identity };
    let metres_from_file_ground = Matrix3::new(
        format.ground_unit_m,
        0.0,
        0.0,
        0.0,
        format.ground_unit_m,
        0.0,
        0.0,
        0.0,
        1.0,
    );
    let result = if format.maps_image_to_ground {
        Homography::from_ground_from_image(metres_from_file_ground * m * file_pixels_from_pixels)
    } else {
        let file_ground_from_metres = Matrix3::new(
            1.0 / format.ground_unit_m,
            0.0,
            0.0,
            0.0,
            1.0 / format.ground_unit_m,
            0.0,
            0.0,
            0.0,
            1.0,
        );
        Homography::new(file_pixels_from_pixels * m * file_ground_from_metres)
    };
    result.map_err(|e| {
        ParseError::in_file(
            file_name,
            "matrix",
            &format!("{m:?}"),
            format!("a usable homography: {e}"),
        )
    })
}

/// CityFlow's `calibration.txt`: the homography from GPS `(latitude, longitude, 1)` in degrees to pixels,
/// with what else the file gives.
#[derive(Clone, Debug, PartialEq)]
pub struct CityFlowCalibration {
    pub image_from_gps: Matrix3<f64>,
    /// The calibration tool's mean reprojection error, pixels, when the file gives it.
    pub reprojection_error_px: Option<f64>,
    /// `Intrinsic parameter matrix:` when present (CityFlow files for distorted cameras).
    pub intrinsic: Option<Matrix3<f64>>,
    /// `Distortion coefficients:` when present.
    pub distortion: Option<Vec<f64>>,
}

impl CityFlowCalibration {
    /// The pixel of a GPS position (degrees).
    pub fn project_gps(&self, latitude_longitude_deg: [f64; 2]) -> Option<[f64; 2]> {
        apply(&self.image_from_gps, latitude_longitude_deg)
    }

    /// A ground-metres homography: the GPS homography composed with the local tangent plane at `origin`
    /// (latitude, longitude in degrees), x east and y north in metres ([`gps_from_ground`]).
    pub fn to_homography(&self, origin_latitude_longitude_deg: [f64; 2]) -> Result<Homography, HomographyError> {
        Homography::new(self.image_from_gps * gps_from_ground(origin_latitude_longitude_deg))
    }

    /// The GPS position (latitude, longitude in degrees) seen at a pixel; `None` on the horizon.
    pub fn gps_of_pixel(&self, pixel: [f64; 2]) -> Option<[f64; 2]> {
        apply(&self.image_from_gps.try_inverse()?, pixel)
    }
}

/// The local tangent plane at `origin` (latitude, longitude in degrees): `(latitude, longitude, 1)` in degrees
/// from `(x east, y north, 1)` in metres, with WGS-84's meridian and prime-vertical radii of curvature at the
/// origin (first-order, millimetres over a few hundred metres).
pub fn gps_from_ground([lat0, lon0]: [f64; 2]) -> Matrix3<f64> {
    let (a, f) = (6_378_137.0, 1.0 / 298.257_223_563);
    let e2 = f * (2.0 - f);
    let s = lat0.to_radians().sin();
    let w = (1.0 - e2 * s * s).sqrt();
    let meridian_m = a * (1.0 - e2) / (w * w * w);
    let prime_vertical_m = a / w;
    let deg_per_m_north = 1.0 / meridian_m.to_radians();
    let deg_per_m_east = 1.0 / (prime_vertical_m * lat0.to_radians().cos()).to_radians();
    Matrix3::new(0.0, deg_per_m_north, lat0, deg_per_m_east, 0.0, lon0, 0.0, 0.0, 1.0)
}

/// Parses CityFlow's `calibration.txt`: `Homography matrix: h11 h12 h13;h21 h22 h23;h31 h32 h33`, and
/// optionally `Reprojection error: e`, `Intrinsic parameter matrix: ...;...;...`, `Distortion coefficients: ...`.
/// The GPS homography is not checked for conditioning: raw latitude and longitude make it badly conditioned
/// by nature (see [`CityFlowCalibration::to_homography`] for a well-conditioned one).
pub fn cityflow_calibration_from_text(file_name: &str, text: &str) -> Result<CityFlowCalibration, ParseError> {
    let mut image_from_gps = None;
    let mut reprojection_error_px = None;
    let mut intrinsic = None;
    let mut distortion = None;
    for (index, line) in text.lines().enumerate() {
        let line_number = index as u64 + 1;
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        let Some((key, value)) = line.split_once(':') else {
            return Err(ParseError::at_line(file_name, line_number, "", line, "`key: value`"));
        };
        let numbers = |value: &str| -> Result<Vec<f64>, ParseError> {
            value
                .split(|c: char| c == ';' || c.is_whitespace())
                .filter(|w| !w.is_empty())
                .map(|w| {
                    finite(w).ok_or_else(|| ParseError::at_line(file_name, line_number, key, w, "a finite number"))
                })
                .collect()
        };
        let matrix = |value: &str| -> Result<Matrix3<f64>, ParseError> {
            let rows: Vec<&str> = value.split(';').collect();
            let v = numbers(value)?;
            if rows.len() != 3 || v.len() != 9 {
                return Err(ParseError::at_line(
                    file_name,
                    line_number,
                    key,
                    value.trim(),
                    "3 rows of 3 numbers separated by ';'",
                ));
            }
            Ok(Matrix3::from_row_slice(&v))
        };
        match key.trim() {
            "Homography matrix" => image_from_gps = Some(matrix(value)?),
            "Intrinsic parameter matrix" => intrinsic = Some(matrix(value)?),
            "Distortion coefficients" => distortion = Some(numbers(value)?),
            "Reprojection error" => {
                let v = numbers(value)?;
                match v.as_slice() {
                    [e] if *e >= 0.0 => reprojection_error_px = Some(*e),
                    _ => {
                        return Err(ParseError::at_line(
                            file_name,
                            line_number,
                            key,
                            value.trim(),
                            "one number ≥ 0",
                        ))
                    }
                }
            }
            other => return Err(ParseError::at_line(
                file_name,
                line_number,
                "key",
                other,
                "`Homography matrix`, `Reprojection error`, `Intrinsic parameter matrix` or `Distortion coefficients`",
            )),
        }
    }
    let image_from_gps =
        image_from_gps.ok_or_else(|| ParseError::in_file(file_name, "Homography matrix", "", "this line"))?;
    if image_from_gps.determinant() == 0.0 {
        return Err(ParseError::in_file(
            file_name,
            "Homography matrix",
            &format!("{image_from_gps:?}"),
            "an invertible matrix",
        ));
    }
    Ok(CityFlowCalibration {
        image_from_gps,
        reprojection_error_px,
        intrinsic,
        distortion,
    })
}

/// The reprojection error of a homography over point pairs: distances between `h·from` and `to`, in the
/// units of `to` (pixels when `to` is the image).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReprojectionError {
    pub mean: f64,
    pub rms: f64,
    pub max: f64,
}

/// [`ReprojectionError`] of `to_from_from` on the pairs; `None` if a point maps to infinity or the lists
/// differ in length or are empty.
pub fn reprojection_error(
    to_from_from: &Matrix3<f64>,
    from: &[[f64; 2]],
    to: &[[f64; 2]],
) -> Option<ReprojectionError> {
    if from.len() != to.len() || from.is_empty() {
        return None;
    }
    let mut sum = 0.0;
    let mut sum_squares = 0.0;
    let mut max: f64 = 0.0;
    for (&a, &b) in from.iter().zip(to) {
        let p = apply(to_from_from, a)?;
        let d = (p[0] - b[0]).hypot(p[1] - b[1]);
        sum += d;
        sum_squares += d * d;
        max = max.max(d);
    }
    let n = from.len() as f64;
    Some(ReprojectionError {
        mean: sum / n,
        rms: (sum_squares / n).sqrt(),
        max,
    })
}

/// An estimated homography and how well it fits the pairs it came from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HomographyFit {
    /// Maps `from` points to `to` points; scaled so that its Frobenius norm is 1 and its largest-magnitude
    /// entry is positive.
    pub to_from_from: Matrix3<f64>,
    pub error: ReprojectionError,
}

/// Hartley's normalisation (Hartley, "In defense of the eight-point algorithm", 1997; Hartley & Zisserman,
/// Multiple View Geometry, 2nd ed., Alg. 4.2): the similarity that moves the centroid to the origin and
/// scales the mean distance from it to √2. `None` when all points coincide.
fn hartley_normalisation(points: &[[f64; 2]]) -> Option<Matrix3<f64>> {
    let n = points.len() as f64;
    let cx = points.iter().map(|p| p[0]).sum::<f64>() / n;
    let cy = points.iter().map(|p| p[1]).sum::<f64>() / n;
    let mean_distance = points.iter().map(|p| (p[0] - cx).hypot(p[1] - cy)).sum::<f64>() / n;
    if !(mean_distance > 0.0 && mean_distance.is_finite()) {
        return None;
    }
    let s = std::f64::consts::SQRT_2 / mean_distance;
    Some(Matrix3::new(s, 0.0, -s * cx, 0.0, s, -s * cy, 0.0, 0.0, 1.0))
}

/// The normalised direct linear transform (Hartley & Zisserman, Alg. 4.2): normalise both point sets, stack
/// two rows of A·h = 0 per pair (Alg. 4.1, eq. 4.3), take the right singular vector of the smallest singular
/// value, denormalise, then measure the reprojection error in the `to` plane. Needs at least 4 pairs, not
/// degenerate; it minimises the algebraic error, not the reprojection error (no nonlinear refinement).
pub fn estimate_homography(from: &[[f64; 2]], to: &[[f64; 2]]) -> Result<HomographyFit, HomographyError> {
    if from.len() != to.len() {
        return Err(HomographyError::CountMismatch {
            from: from.len(),
            to: to.len(),
        });
    }
    if from.len() < 4 {
        return Err(HomographyError::TooFewPoints { found: from.len() });
    }
    if !from.iter().chain(to).flatten().all(|v| v.is_finite()) {
        return Err(HomographyError::NotFinite);
    }
    let t_from = hartley_normalisation(from).ok_or(HomographyError::Degenerate)?;
    let t_to = hartley_normalisation(to).ok_or(HomographyError::Degenerate)?;
    // At least 9 rows, so that the SVD gives all 9 right singular vectors (a zero row changes nothing).
    let rows = (2 * from.len()).max(9);
    let mut a = DMatrix::<f64>::zeros(rows, 9);
    for (i, (&p, &q)) in from.iter().zip(to).enumerate() {
        let x = t_from * Vector3::new(p[0], p[1], 1.0);
        let y = t_to * Vector3::new(q[0], q[1], 1.0);
        let (u, v, w) = (y.x, y.y, y.z);
        // Eq. (4.3): [0ᵀ, −w·xᵀ, v·xᵀ; w·xᵀ, 0ᵀ, −u·xᵀ] h = 0.
        for k in 0..3 {
            a[(2 * i, 3 + k)] = -w * x[k];
            a[(2 * i, 6 + k)] = v * x[k];
            a[(2 * i + 1, k)] = w * x[k];
            a[(2 * i + 1, 6 + k)] = -u * x[k];
        }
    }
    let svd = a.svd(false, true);
    let v_t = svd.v_t.as_ref().ok_or(HomographyError::Degenerate)?;
    let (smallest, second) = {
        let mut s: Vec<(usize, f64)> = svd.singular_values.iter().copied().enumerate().collect();
        s.sort_by(|a, b| a.1.total_cmp(&b.1));
        (s[0], s[1])
    };
    // A second (near-)null vector means the pairs do not pin the homography down.
    if second.1 <= 1e-12 * svd.singular_values.max() {
        return Err(HomographyError::Degenerate);
    }
    let h = v_t.row(smallest.0);
    let normalised = Matrix3::new(h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], h[8]);
    let t_to_inverse = t_to.try_inverse().ok_or(HomographyError::Degenerate)?;
    let mut to_from_from = t_to_inverse * normalised * t_from;
    let norm = to_from_from.norm();
    let largest = to_from_from
        .iter()
        .copied()
        .max_by(|a, b| a.abs().total_cmp(&b.abs()))
        .unwrap_or(1.0);
    if norm.is_nan() || norm <= 0.0 {
        return Err(HomographyError::Degenerate);
    }
    to_from_from /= norm * largest.signum();
    if to_from_from.determinant().abs() <= 1e-300 {
        return Err(HomographyError::Degenerate);
    }
    let error = reprojection_error(&to_from_from, from, to).ok_or(HomographyError::Degenerate)?;
    Ok(HomographyFit { to_from_from, error })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::tests::assert_jacobian_matches_finite_differences;

    fn example() -> Matrix3<f64> {
        Matrix3::new(120.0, -15.0, 960.0, 8.0, -40.0, 900.0, 0.002, -0.03, 1.0)
    }

    #[test]
    fn ground_points_round_trip_through_the_image() {
        let h = Homography::new(example()).unwrap();
        for g in [[0.0, 0.0], [3.0, 10.0], [-4.0, 20.0]] {
            let px = h.project(Point3::new(g[0], g[1], 5.0)).unwrap();
            let back = h.ground_point(px).unwrap();
            assert!(
                (back[0] - g[0]).abs() < 1e-9 && (back[1] - g[1]).abs() < 1e-9,
                "{g:?} {back:?}"
            );
        }
        assert!(h.ray([1.0, 2.0]).is_none());
        assert!(h.position_in_world().is_none());
    }

    #[test]
    fn jacobians_match_finite_differences() {
        let h = Homography::new(example()).unwrap();
        for g in [[0.0, 0.0], [3.0, 10.0], [-4.0, 20.0]] {
            assert_jacobian_matches_finite_differences(&h, Point3::new(g[0], g[1], 0.0));
        }
    }

    #[test]
    fn singular_and_non_finite_matrices_are_refused() {
        let singular = Matrix3::new(1.0, 2.0, 3.0, 2.0, 4.0, 6.0, 0.0, 0.0, 1.0);
        assert!(matches!(
            Homography::new(singular),
            Err(HomographyError::IllConditioned { .. })
        ));
        let nearly = Matrix3::new(1.0, 2.0, 3.0, 2.0, 4.0 + 1e-13, 6.0, 0.0, 0.0, 1.0);
        assert!(matches!(
            Homography::new(nearly),
            Err(HomographyError::IllConditioned { .. })
        ));
        let mut nan = example();
        nan[(1, 1)] = f64::NAN;
        assert_eq!(Homography::new(nan), Err(HomographyError::NotFinite));
        // Very different units on the two planes are not ill-conditioning.
        let units = Matrix3::new(1e6, 0.0, 0.0, 0.0, 1e6, 0.0, 0.0, 0.0, 1e-3);
        assert!(Homography::new(units).is_ok());
    }

    #[test]
    fn text_files_parse_and_say_where_they_are_wrong() {
        let text = "# comment\n1 0 0\n0 1 0\n\n0 0 1\n";
        assert_eq!(matrix3_from_text("H.txt", text).unwrap(), Matrix3::identity());
        let e = matrix3_from_text("H.txt", "1 0 0\n0 x 0\n0 0 1\n").unwrap_err();
        assert_eq!(e.to_string(), r#"H.txt:2: column 2: "x": expected a finite number"#);
        let e = matrix3_from_text("H.txt", "1 0 0\n0 1\n0 0 1\n").unwrap_err();
        assert_eq!(e.to_string(), r#"H.txt:2: row: "0 1": expected 3 numbers"#);
        let e = matrix3_from_text("H.txt", "1 0 0\n0 1 0\n").unwrap_err();
        assert_eq!(e.to_string(), r#"H.txt: rows: "2": expected 3 rows of 3 numbers"#);
        let format = HomographyText {
            maps_image_to_ground: true,
            pixel_row_first: false,
            ground_unit_m: 1.0,
        };
        let e = homography_from_text("H.txt", "1 2 3\n2 4 6\n0 0 1\n", format).unwrap_err();
        assert!(e.to_string().contains("singular or ill-conditioned"), "{e}");
    }

    #[test]
    fn text_conventions_are_converted() {
        // A file mapping [row, column] pixels to feet.
        let image_from_ground_m = example();
        let ft = 0.3048;
        let s = Matrix3::new(0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0);
        let feet_from_m = Matrix3::new(1.0 / ft, 0.0, 0.0, 0.0, 1.0 / ft, 0.0, 0.0, 0.0, 1.0);
        let file = feet_from_m * image_from_ground_m.try_inverse().unwrap() * s;
        let text: String = (0..3)
            .map(|r| format!("{:e} {:e} {:e}\n", file[(r, 0)], file[(r, 1)], file[(r, 2)]))
            .collect();
        let format = HomographyText {
            maps_image_to_ground: true,
            pixel_row_first: true,
            ground_unit_m: ft,
        };
        let h = homography_from_text("H.txt", &text, format).unwrap();
        let expected = Homography::new(image_from_ground_m).unwrap();
        let (a, b) = (
            h.project(Point3::new(2.0, 7.0, 0.0)).unwrap(),
            expected.project(Point3::new(2.0, 7.0, 0.0)).unwrap(),
        );
        assert!((a[0] - b[0]).abs() < 1e-9 && (a[1] - b[1]).abs() < 1e-9, "{a:?} {b:?}");
    }

    #[test]
    fn the_dlt_recovers_an_exact_homography() {
        let truth = example();
        let from: Vec<[f64; 2]> = (0..12)
            .map(|i| [f64::from(i % 4) * 3.0 - 4.0, f64::from(i / 4) * 5.0 + 2.0])
            .collect();
        let to: Vec<[f64; 2]> = from.iter().map(|&p| apply(&truth, p).unwrap()).collect();
        let fit = estimate_homography(&from, &to).unwrap();
        assert!(fit.error.max < 1e-9, "{:?}", fit.error);
        let scaled = truth / truth.norm();
        assert!((fit.to_from_from - scaled).norm() < 1e-12, "{}", fit.to_from_from);
        // Four points are enough, unless they are collinear (the first four are).
        assert_eq!(
            estimate_homography(&from[..4], &to[..4]),
            Err(HomographyError::Degenerate)
        );
        let four = [from[0], from[3], from[8], from[11]];
        let four_to = [to[0], to[3], to[8], to[11]];
        assert!(estimate_homography(&four, &four_to).unwrap().error.max < 1e-9);
    }

    #[test]
    fn degenerate_point_sets_are_refused() {
        let p = [[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]];
        assert_eq!(
            estimate_homography(&p, &p),
            Err(HomographyError::TooFewPoints { found: 3 })
        );
        let same = [[1.0, 1.0]; 5];
        assert_eq!(estimate_homography(&same, &same), Err(HomographyError::Degenerate));
        let line = [[0.0, 0.0], [1.0, 1.0], [2.0, 2.0], [3.0, 3.0], [4.0, 4.0]];
        assert_eq!(estimate_homography(&line, &line), Err(HomographyError::Degenerate));
        assert_eq!(
            estimate_homography(&line, &line[..4]),
            Err(HomographyError::CountMismatch { from: 5, to: 4 })
        );
    }

    #[test]
    fn cityflow_files_parse() {
        let text = "Homography matrix: 1 0 0;0 1 0;0 0 1\nReprojection error: 2.5\n";
        let c = cityflow_calibration_from_text("calibration.txt", text).unwrap();
        assert_eq!(
            (c.image_from_gps, c.reprojection_error_px),
            (Matrix3::identity(), Some(2.5))
        );
        let e = cityflow_calibration_from_text("calibration.txt", "Homography matrix: 1 0 0;0 1 0\n").unwrap_err();
        assert!(
            e.to_string().starts_with("calibration.txt:1: Homography matrix: "),
            "{e}"
        );
        let e = cityflow_calibration_from_text("calibration.txt", "Reprojection error: 2\n").unwrap_err();
        assert_eq!(
            e.to_string(),
            r#"calibration.txt: Homography matrix: "": expected this line"#
        );
        let e =
            cityflow_calibration_from_text("calibration.txt", "Homography matrix: 1 0 0;0 1 0;0 0 nan\n").unwrap_err();
        assert_eq!(
            e.to_string(),
            r#"calibration.txt:1: Homography matrix: "nan": expected a finite number"#
        );
    }

    #[test]
    fn the_gps_homography_becomes_a_metric_one() {
        // A pixel grid 10 px per metre, north up: (lat, lon) -> pixel, built through the tangent plane.
        let c = CityFlowCalibration {
            image_from_gps: Matrix3::identity(),
            reprojection_error_px: None,
            intrinsic: None,
            distortion: None,
        };
        let origin = [42.4983, -90.6881];
        let h = c.to_homography(origin).unwrap();
        // 100 m north is about 0.0009 degrees of latitude.
        let [lat, lon] = h.project(Point3::new(0.0, 100.0, 0.0)).unwrap();
        assert!((lon - origin[1]).abs() < 1e-12);
        assert!(((lat - origin[0]) * 111_000.0 - 100.0).abs() < 0.5, "{lat}");
    }
}
