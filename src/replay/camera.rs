//! Virtual PTZ cameras: the grid of settings (pan and tilt as crop centres, zoom), the view each setting
//! cuts out of the full frame, how a target's predicted observation falls into it (visibility), and the
//! detector's probability of detection in the apparent height.
//!
//! "Virtual zoom": a camera is a calibrated high-resolution fixed camera; a setting (pan, tilt, zoom) is the
//! crop of width W/z and height H/z centred at (pan_px, tilt_px) in the full frame. Observations are in
//! full-frame pixels; zoom z scales the zoomed image's pixel noise σ down to σ/z full-frame pixels and the
//! apparent size up by z.

use crate::geometry::{ground_point_within, CameraModel, Projection};
use crate::kalman::{chi_square_cdf, Linearisation, Measurement};
use crate::replay::params::{CameraParams, DetectorParams, TargetModel};
use crate::scene::Camera;
use crate::synth::plaza::Occluder;
use nalgebra::{Matrix2, Matrix2x4, Matrix4, Point3, SMatrix, SVector, Vector2, Vector4};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// One PTZ setting of a virtual camera: the crop centre in full-frame pixels and the zoom factor (≥ 1).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Setting {
    /// Crop centre along the image's x axis (the virtual pan), full-frame pixels.
    pub pan_px: f64,
    /// Crop centre along the image's y axis (the virtual tilt), full-frame pixels.
    pub tilt_px: f64,
    /// Zoom factor: the crop is 1/zoom of the full frame in each direction.
    pub zoom: f64,
}

/// An axis-aligned rectangle in full-frame pixels, [u0, u1] × [v0, v1].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ViewRect {
    pub u0: f64,
    pub v0: f64,
    pub u1: f64,
    pub v1: f64,
}

impl ViewRect {
    pub fn contains(&self, [u, v]: [f64; 2]) -> bool {
        u >= self.u0 && u <= self.u1 && v >= self.v0 && v <= self.v1
    }

    /// The rectangle shrunk by `[du, dv]` on every side (where the centre of a box of half-extent
    /// `[du, dv]` may lie for the box to fit); `None` when nothing is left.
    pub fn shrunk(&self, [du, dv]: [f64; 2]) -> Option<ViewRect> {
        let r = ViewRect {
            u0: self.u0 + du,
            v0: self.v0 + dv,
            u1: self.u1 - du,
            v1: self.v1 - dv,
        };
        (r.u0 <= r.u1 && r.v0 <= r.v1).then_some(r)
    }
}

/// A camera of the replay: its calibration, full image size, and the settings it may take (setting 0 is
/// always the wide view, zoom 1 centred).
#[derive(Clone, Debug)]
pub struct PtzCamera {
    pub camera_id: String,
    pub model: CameraModel,
    pub width_px: f64,
    pub height_px: f64,
    pub settings: Vec<Setting>,
}

/// The zoom levels z_min … z_max, geometrically spaced (`zoom_steps` of them; one step gives z_min only).
pub fn zoom_levels(params: &CameraParams) -> Vec<f64> {
    let n = params.zoom_steps.max(1);
    let z0 = params.zoom_min;
    if n == 1 {
        return vec![z0];
    }
    (0..n)
        .map(|i| z0 * (params.zoom_max / z0).powf(i as f64 / (n - 1) as f64))
        .collect()
}

/// `n` crop centres along an axis of `size` px for a crop of `size / zoom`: evenly spaced from the
/// leftmost to the rightmost centre that keeps the crop inside the image (one centre: the middle).
fn centres(size: f64, zoom: f64, n: usize) -> Vec<f64> {
    let half = size / (2.0 * zoom);
    if n <= 1 || zoom <= 1.0 {
        return vec![size / 2.0];
    }
    (0..n)
        .map(|i| half + (size - 2.0 * half) * i as f64 / (n - 1) as f64)
        .collect()
}

/// The settings grid of an image of `width_px` × `height_px`: for every zoom level, `pan_steps` ×
/// `tilt_steps` crop centres (zoom 1 has the one centred view), zoom ascending, then tilt, then pan.
pub fn settings_grid(width_px: f64, height_px: f64, params: &CameraParams) -> Vec<Setting> {
    let mut out = Vec::new();
    for zoom in zoom_levels(params) {
        for &tilt_px in &centres(height_px, zoom, params.tilt_steps) {
            for &pan_px in &centres(width_px, zoom, params.pan_steps) {
                out.push(Setting { pan_px, tilt_px, zoom });
            }
        }
    }
    out
}

impl PtzCamera {
    /// The replay's camera for a scene camera; `None` when it has no calibration.
    pub fn new(camera: &Camera, params: &CameraParams) -> Option<PtzCamera> {
        let model = camera.model.clone()?;
        let (w, h) = (f64::from(camera.image_width_px), f64::from(camera.image_height_px));
        Some(PtzCamera {
            camera_id: camera.camera_id.clone(),
            model,
            width_px: w,
            height_px: h,
            settings: settings_grid(w, h, params),
        })
    }

    /// The crop of a setting in full-frame pixels.
    pub fn view(&self, s: &Setting) -> ViewRect {
        let (hw, hh) = (self.width_px / (2.0 * s.zoom), self.height_px / (2.0 * s.zoom));
        ViewRect {
            u0: s.pan_px - hw,
            v0: s.tilt_px - hh,
            u1: s.pan_px + hw,
            v1: s.tilt_px + hh,
        }
    }

    /// The full frame (the maximal field of view).
    pub fn full_view(&self) -> ViewRect {
        ViewRect {
            u0: 0.0,
            v0: 0.0,
            u1: self.width_px,
            v1: self.height_px,
        }
    }

    /// The view of a setting on the ground: its border (corners and edge midpoints, clockwise from top-left)
    /// cast onto z = 0 and clipped at `max_range_m`; border points that never reach the ground are left out.
    pub fn view_on_ground(&self, s: &Setting, max_range_m: f64) -> Vec<[f64; 2]> {
        let r = self.view(s);
        let (um, vm) = ((r.u0 + r.u1) / 2.0, (r.v0 + r.v1) / 2.0);
        [
            [r.u0, r.v0],
            [um, r.v0],
            [r.u1, r.v0],
            [r.u1, vm],
            [r.u1, r.v1],
            [um, r.v1],
            [r.u0, r.v1],
            [r.u0, vm],
        ]
        .iter()
        .filter_map(|&px| ground_point_within(&self.model, px, max_range_m))
        .collect()
    }

    /// Where a ground point appears in the full frame.
    pub fn project_ground(&self, [x, y]: [f64; 2]) -> Option<[f64; 2]> {
        self.model.project(Point3::new(x, y, 0.0))
    }

    /// The foot-point measurement of a ground constant-velocity state `[x, y, vx, vy]` in full-frame pixels,
    /// linearised at `x`: the predicted pixel h(x), H = ∂h/∂x (2×4; zero for the velocities) and the noise
    /// R = (σ/z)² I of setting `s`. `None` where the point does not project (behind the camera).
    pub fn foot_measurement(&self, x: &Vector4<f64>, s: &Setting, pixel_noise_px: f64) -> Option<FootMeasurement> {
        let p = Point3::new(x[0], x[1], 0.0);
        let z_hat = self.model.project(p)?;
        let j = self.model.jacobian(p)?;
        let h = Matrix2x4::new(j[(0, 0)], j[(0, 1)], 0.0, 0.0, j[(1, 0)], j[(1, 1)], 0.0, 0.0);
        let sd = pixel_noise_px / s.zoom;
        Some(FootMeasurement {
            z_hat,
            h,
            r: Matrix2::identity() * (sd * sd),
        })
    }

    /// The settings a camera may take after `current` under the slew limits (every setting when there are
    /// none; always including `current` itself), as indices in ascending order.
    pub fn reachable(&self, current: usize, params: &CameraParams) -> Vec<usize> {
        let c = self.settings[current];
        let within = |limit: Option<f64>, a: f64, b: f64| limit.is_none_or(|l| (a - b).abs() <= l + 1e-9);
        (0..self.settings.len())
            .filter(|&i| {
                let s = self.settings[i];
                i == current
                    || (within(params.max_pan_step_px, s.pan_px, c.pan_px)
                        && within(params.max_tilt_step_px, s.tilt_px, c.tilt_px)
                        && params
                            .max_zoom_ratio_step
                            .is_none_or(|r| (s.zoom / c.zoom).max(c.zoom / s.zoom) <= r + 1e-9))
            })
            .collect()
    }

    /// The camera centre, when the model has one.
    pub fn centre(&self) -> Option<Point3<f64>> {
        self.model.position_in_world()
    }

    /// How a target at the ground state `x` would be observed at zoom 1: its box (or foot pixel), the
    /// Jacobian, and the observation's centre (for the visibility); `None` where a point does not project.
    pub fn observation(&self, x: &Vector4<f64>, target: &TargetGeometry) -> Option<Observed> {
        match target.model {
            TargetModel::Point => {
                let p = Point3::new(x[0], x[1], 0.0);
                let z = self.model.project(p)?;
                let j = self.model.jacobian(p)?;
                let head = self.model.project(Point3::new(x[0], x[1], target.height_m))?;
                let h = Matrix2x4::new(j[(0, 0)], j[(0, 1)], 0.0, 0.0, j[(1, 0)], j[(1, 1)], 0.0, 0.0);
                Some(Observed {
                    values: vec![z[0], z[1]],
                    h: h.as_slice().to_vec(),
                    centre_px: z,
                    centre_h: h,
                    height_px: ((z[0] - head[0]).powi(2) + (z[1] - head[1]).powi(2)).sqrt(),
                    box_px: None,
                })
            }
            TargetModel::Box => {
                let [fx, fy] = target.footprint_m;
                let mut lo = [(f64::INFINITY, Vector2::zeros()); 2];
                let mut hi = [(f64::NEG_INFINITY, Vector2::zeros()); 2];
                for k in 0..8 {
                    let vertex = Point3::new(
                        x[0] + if k & 1 == 0 { -fx } else { fx } / 2.0,
                        x[1] + if k & 2 == 0 { -fy } else { fy } / 2.0,
                        if k & 4 == 0 { 0.0 } else { target.height_m },
                    );
                    let z = self.model.project(vertex)?;
                    let j = self.model.jacobian(vertex)?;
                    for axis in 0..2 {
                        let d = Vector2::new(j[(axis, 0)], j[(axis, 1)]);
                        if z[axis] < lo[axis].0 {
                            lo[axis] = (z[axis], d);
                        }
                        if z[axis] > hi[axis].0 {
                            hi[axis] = (z[axis], d);
                        }
                    }
                }
                // Rows: left (min u), top (min v), right (max u), bottom (max v); ∂/∂(x, y), none on velocity.
                let rows = [lo[0], lo[1], hi[0], hi[1]];
                let h = SMatrix::<f64, 4, 4>::from_fn(|r, c| if c < 2 { rows[r].1[c] } else { 0.0 });
                let centre_h = Matrix2x4::from_fn(|r, c| 0.5 * (h[(r, c)] + h[(r + 2, c)]));
                let b = [rows[0].0, rows[1].0, rows[2].0, rows[3].0];
                Some(Observed {
                    values: b.to_vec(),
                    h: h.as_slice().to_vec(),
                    centre_px: [(b[0] + b[2]) / 2.0, (b[1] + b[3]) / 2.0],
                    centre_h,
                    height_px: b[3] - b[1],
                    box_px: Some(b),
                })
            }
        }
    }

    /// The share of a target's position Gaussian (mean `xy`, 2 × 2 covariance `p`) from which the camera
    /// sees the target's middle (half its height) past every occluder: a 3 × 3 Gauss–Hermite rule on the
    /// Gaussian's principal axes (nodes 0, ±√3 σ; weights 2/3, 1/6), exact for the Gaussian's moments up to
    /// degree 5. 1 without occluders or without a camera centre.
    pub fn unoccluded_share(&self, xy: [f64; 2], p: &Matrix2<f64>, height_m: f64, occluders: &[Occluder]) -> f64 {
        let Some(eye) = self.centre().filter(|_| !occluders.is_empty()) else {
            return 1.0;
        };
        let eig = nalgebra::SymmetricEigen::new(*p);
        let axes: Vec<Vector2<f64>> = (0..2)
            .map(|i| eig.eigenvectors.column(i) * eig.eigenvalues[i].max(0.0).sqrt())
            .collect();
        const NODES: [(f64, f64); 3] = [
            (-1.732_050_807_568_877_2, 1.0 / 6.0),
            (0.0, 2.0 / 3.0),
            (1.732_050_807_568_877_2, 1.0 / 6.0),
        ];
        let mut share = 0.0;
        for (a, wa) in NODES {
            for (b, wb) in NODES {
                let q = Vector2::from(xy) + axes[0] * a + axes[1] * b;
                if !blocked(eye, [q[0], q[1]], height_m, occluders) {
                    share += wa * wb;
                }
            }
        }
        share
    }

    /// Whether an occluder hides the middle of a target standing at `xy`.
    pub fn occluded(&self, xy: [f64; 2], height_m: f64, occluders: &[Occluder]) -> bool {
        self.centre().is_some_and(|eye| blocked(eye, xy, height_m, occluders))
    }

    /// The apparent height in pixels of a person of `height_m` standing at a ground point, seen at zoom
    /// `zoom`: z × the full-frame distance between the projected foot and head. `None` where either point
    /// does not project.
    pub fn apparent_height_px(&self, [x, y]: [f64; 2], height_m: f64, zoom: f64) -> Option<f64> {
        let foot = self.model.project(Point3::new(x, y, 0.0))?;
        let head = self.model.project(Point3::new(x, y, height_m))?;
        Some(zoom * ((foot[0] - head[0]).powi(2) + (foot[1] - head[1]).powi(2)).sqrt())
    }
}

fn blocked(eye: Point3<f64>, xy: [f64; 2], height_m: f64, occluders: &[Occluder]) -> bool {
    let target = Point3::new(xy[0], xy[1], height_m / 2.0);
    occluders.iter().any(|o| o.blocks(eye, target))
}

/// What a target is, for its observation: point or box, its footprint and height.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TargetGeometry {
    pub model: TargetModel,
    pub footprint_m: [f64; 2],
    pub height_m: f64,
}

impl TargetGeometry {
    pub fn from_params(d: &DetectorParams) -> Self {
        TargetGeometry {
            model: d.target_model,
            footprint_m: d.target_footprint_m,
            height_m: d.target_height_m,
        }
    }

    /// The observation's dimension: 2 (foot pixel) or 4 (box).
    pub fn dimension(&self) -> usize {
        match self.model {
            TargetModel::Point => 2,
            TargetModel::Box => 4,
        }
    }
}

/// A target's observation at zoom 1 (full-frame pixels), linearised at a ground state.
#[derive(Clone, Debug, PartialEq)]
pub struct Observed {
    /// The observation: [u, v] (point) or [left, top, right, bottom] (box).
    pub values: Vec<f64>,
    /// ∂values/∂(x, y, vx, vy), column-major (`values.len()` rows, 4 columns).
    pub h: Vec<f64>,
    /// The observation's centre (the foot pixel, or the box's centre): what must fall in the view.
    pub centre_px: [f64; 2],
    /// ∂centre/∂(x, y, vx, vy).
    pub centre_h: Matrix2x4<f64>,
    /// The apparent height at zoom 1, px.
    pub height_px: f64,
    /// The box [left, top, right, bottom], for box targets.
    pub box_px: Option<[f64; 4]>,
}

impl Observed {
    /// Half the box's width and height, px (0 for a foot pixel): how far its centre must keep from the
    /// view's border for the whole box to be observed.
    pub fn half_extent_px(&self) -> [f64; 2] {
        self.box_px
            .map_or([0.0, 0.0], |b| [(b[2] - b[0]) / 2.0, (b[3] - b[1]) / 2.0])
    }

    /// Whether the whole observation (the box, or the foot pixel) lies inside `view`.
    pub fn fits(&self, view: &ViewRect) -> bool {
        view.shrunk(self.half_extent_px())
            .is_some_and(|r| r.contains(self.centre_px))
    }

    /// Visibility w of the observation in `view`: the probability that the whole box falls inside it, as
    /// the probability that its centre falls in the view shrunk by the predicted half-extent (0 when the
    /// box is larger than the view); see [`visibility`].
    pub fn visibility_in(&self, view: &ViewRect, spread_px2: &Matrix2<f64>) -> f64 {
        view.shrunk(self.half_extent_px())
            .map_or(0.0, |r| visibility(&r, self.centre_px, spread_px2))
    }

    /// Hᵀ R⁻¹ H with R = (σ/z)² I: (z/σ)² Hᵀ H.
    pub fn information_matrix(&self, pixel_noise_px: f64, zoom: f64) -> Matrix4<f64> {
        let m = self.values.len();
        let h = nalgebra::DMatrix::from_column_slice(m, 4, &self.h);
        let j = h.transpose() * h * (zoom / pixel_noise_px).powi(2);
        let j = Matrix4::from_fn(|r, c| j[(r, c)]);
        (j + j.transpose()) * 0.5
    }

    /// The centre's predicted covariance H_c P H_cᵀ + R_c in full-frame px², R_c the centre's share of
    /// the pixel noise ((σ/z)² per axis for a foot pixel, half that for a box's centre, the mean of two
    /// edges).
    pub fn centre_spread(&self, p: &Matrix4<f64>, pixel_noise_px: f64, zoom: f64) -> Matrix2<f64> {
        let edge_share = if self.values.len() == 4 { 0.5 } else { 1.0 };
        self.centre_h * p * self.centre_h.transpose()
            + Matrix2::identity() * ((pixel_noise_px / zoom).powi(2) * edge_share)
    }
}

/// A camera's observation of a target under a setting, as the EKF's measurement model (M = 2 for point
/// targets, 4 for boxes): h(x) from [`PtzCamera::observation`], R = (σ/z)² I.
pub struct ObservationModel<'a> {
    pub camera: &'a PtzCamera,
    pub target: TargetGeometry,
    pub zoom: f64,
    pub pixel_noise_px: f64,
}

impl<const M: usize> Measurement<4, M> for ObservationModel<'_> {
    fn linearise(&self, x: &SVector<f64, 4>) -> Option<Linearisation<4, M>> {
        let o = self.camera.observation(x, &self.target)?;
        if o.values.len() != M {
            return None;
        }
        let sd = self.pixel_noise_px / self.zoom;
        Some(Linearisation {
            z_hat: SVector::<f64, M>::from_column_slice(&o.values),
            h: SMatrix::<f64, M, 4>::from_column_slice(&o.h),
            r: SMatrix::<f64, M, M>::identity() * (sd * sd),
        })
    }
}

/// The intersection over union of two boxes [left, top, right, bottom].
pub fn iou(a: [f64; 4], b: [f64; 4]) -> f64 {
    let w = (a[2].min(b[2]) - a[0].max(b[0])).max(0.0);
    let h = (a[3].min(b[3]) - a[1].max(b[1])).max(0.0);
    let inter = w * h;
    let union = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter;
    if union > 0.0 {
        inter / union
    } else {
        0.0
    }
}

/// The foot-point measurement model of one target under one setting, linearised at the predicted mean.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FootMeasurement {
    /// The predicted pixel, full frame.
    pub z_hat: [f64; 2],
    /// ∂(u, v)/∂(x, y, vx, vy).
    pub h: Matrix2x4<f64>,
    /// Pixel noise covariance, full-frame px².
    pub r: Matrix2<f64>,
}

impl FootMeasurement {
    /// Hᵀ R⁻¹ H, what this observation adds to the information matrix.
    pub fn information_matrix(&self) -> Matrix4<f64> {
        let r_inv = self.r.try_inverse().expect("R = (σ/z)² I with σ > 0 is invertible");
        let j = self.h.transpose() * r_inv * self.h;
        (j + j.transpose()) * 0.5
    }
}

/// The standard normal distribution function Φ(z), through the chi-square distribution of one degree of
/// freedom: Φ(z) = ½ (1 + sign(z) · P(χ²₁ ≤ z²)) (accurate to about 1e-15 absolute).
pub fn normal_cdf(z: f64) -> f64 {
    let half = 0.5 * chi_square_cdf(1, z * z);
    if z >= 0.0 {
        0.5 + half
    } else {
        0.5 - half
    }
}

/// Visibility w: the probability that the observation falls inside `view`, for a predicted observation
/// with mean `mean_px` and covariance `s_px2` (H P Hᵀ + R, full-frame px²).
///
/// Approximation, documented: the observation's Gaussian (after linearisation through the camera's
/// Jacobian) is integrated over the rectangle as the product of its two 1-D marginals,
/// w = Π_axis [Φ((b − μ)/σ) − Φ((a − μ)/σ)], which ignores the correlation between u and v (exact when S is
/// diagonal; for an elongated tilted ellipse it errs on the side of the marginals). Occlusion is not in w.
pub fn visibility(view: &ViewRect, mean_px: [f64; 2], s_px2: &Matrix2<f64>) -> f64 {
    let axis = |lo: f64, hi: f64, mu: f64, var: f64| {
        let sd = var.max(0.0).sqrt();
        if sd <= 0.0 {
            return if mu >= lo && mu <= hi { 1.0 } else { 0.0 };
        }
        (normal_cdf((hi - mu) / sd) - normal_cdf((lo - mu) / sd)).clamp(0.0, 1.0)
    };
    axis(view.u0, view.u1, mean_px[0], s_px2[(0, 0)]) * axis(view.v0, view.v1, mean_px[1], s_px2[(1, 1)])
}

/// The detector's probability of detection: logistic in the apparent height h (px),
/// p = 1 / (1 + exp(−(h − h½)/s)).
pub fn detection_probability(apparent_height_px: f64, detector: &DetectorParams) -> f64 {
    1.0 / (1.0 + (-(apparent_height_px - detector.height_at_half_px) / detector.height_scale_px).exp())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_grid_starts_wide_and_keeps_crops_inside() {
        let params = CameraParams::default();
        let grid = settings_grid(1920.0, 1080.0, &params);
        assert_eq!(
            grid[0],
            Setting {
                pan_px: 960.0,
                tilt_px: 540.0,
                zoom: 1.0
            }
        );
        let levels = zoom_levels(&params);
        assert_eq!(
            grid.len(),
            1 + (levels.len() - 1) * params.pan_steps * params.tilt_steps
        );
        assert!((levels.last().unwrap() - params.zoom_max).abs() < 1e-12);
        for s in &grid {
            let (hw, hh) = (960.0 / s.zoom, 540.0 / s.zoom);
            assert!(s.pan_px - hw >= -1e-9 && s.pan_px + hw <= 1920.0 + 1e-9, "{s:?}");
            assert!(s.tilt_px - hh >= -1e-9 && s.tilt_px + hh <= 1080.0 + 1e-9, "{s:?}");
        }
    }

    #[test]
    fn normal_cdf_matches_known_values() {
        // Φ(1) = 0.8413447460685429, Φ(−1.96) = 0.024997895148220435 (Abramowitz & Stegun table 26.1).
        assert!((normal_cdf(1.0) - 0.841_344_746_068_542_9).abs() < 1e-14);
        assert!((normal_cdf(-1.96) - 0.024_997_895_148_220_435).abs() < 1e-14);
        assert_eq!(normal_cdf(0.0), 0.5);
    }

    #[test]
    fn visibility_is_a_probability_that_shrinks_with_uncertainty() {
        let view = ViewRect {
            u0: 0.0,
            v0: 0.0,
            u1: 100.0,
            v1: 100.0,
        };
        let sharp = visibility(&view, [50.0, 50.0], &(Matrix2::identity() * 1.0));
        let vague = visibility(&view, [50.0, 50.0], &(Matrix2::identity() * 2500.0));
        assert!(sharp > 0.999_999 && vague < sharp && vague > 0.0);
        let edge = visibility(&view, [100.0, 50.0], &(Matrix2::identity() * 25.0));
        assert!((edge - 0.5).abs() < 1e-9, "{edge}");
    }
}
