//! The behaviours of the paper's section 3.2 (Sommerlade & Reid), on hand-made scenes run through the
//! library's closed loop: a fixed-zoom camera sliding along one axis follows its target on the visibility
//! plateau; with zoom 1..12 the zoom starts low, rises as the filter settles and falls when the other
//! camera loses the target; with two cameras and a path behind an occluder, the second camera's gain rises
//! once the first loses the target.

use argus::geometry::{look_at, CameraModel, Pinhole, Projection};
use argus::replay::{self, OccluderParams, ReplayInput, ReplayOutput, ReplayParams};
use argus::scene::{Camera, GroundTruth};
use nalgebra::Point3;

const FRAME_NS: u64 = 200_000_000;

/// A 1920 × 1080 pinhole camera (f = 1000 px) at `eye` looking at `at`.
fn camera(id: &str, eye: [f64; 3], at: [f64; 3]) -> Camera {
    let q = look_at(Point3::from(eye), Point3::from(at)).unwrap();
    Camera {
        camera_id: id.into(),
        image_width_px: 1920,
        image_height_px: 1080,
        frame_rate_hz: 5.0,
        model: Some(CameraModel::Pinhole(Pinhole {
            fx_px: 1000.0,
            fy_px: 1000.0,
            cx_px: 960.0,
            cy_px: 540.0,
            distortion: [0.0; 5],
            position_in_world_m: eye,
            world_from_camera_xyzw: [q.i, q.j, q.k, q.w],
        })),
    }
}

/// One target walking from `from` to `to` in `frames` frames (5 Hz).
fn walk(from: [f64; 2], to: [f64; 2], frames: u64) -> Vec<GroundTruth> {
    let dt = FRAME_NS as f64 * 1e-9;
    let v = [
        (to[0] - from[0]) / ((frames - 1) as f64 * dt),
        (to[1] - from[1]) / ((frames - 1) as f64 * dt),
    ];
    (0..frames)
        .map(|k| {
            let s = k as f64 / (frames - 1) as f64;
            GroundTruth {
                t_ns: k * FRAME_NS,
                target_id: 1,
                point_in_world_m: [from[0] + s * (to[0] - from[0]), from[1] + s * (to[1] - from[1])],
                velocity_mps: Some(v),
            }
        })
        .collect()
}

fn run(cameras: &[Camera], truth: &[GroundTruth], params: &ReplayParams) -> ReplayOutput {
    replay::replay(
        ReplayInput {
            cameras,
            truth,
            image_truth: &[],
        },
        params,
    )
    .unwrap()
}

/// The records of one camera, in frame order.
fn of<'a>(out: &'a ReplayOutput, id: &str) -> Vec<&'a argus::replay::ReplayCamera> {
    out.cameras.iter().filter(|c| c.camera_id == id).collect()
}

/// The first frame the target was observed.
fn acquired(out: &ReplayOutput) -> u64 {
    out.targets
        .iter()
        .find(|t| !t.observed_by.is_empty())
        .expect("the target was detected")
        .frame
}

/// (1) A camera of fixed zoom 4 that may slide its crop along x follows a target walking across its image:
/// once acquired, the target's true image position stays inside the view every frame, and the crop centre
/// moves with it (the plateau of w is where the whole predicted observation lies in the view).
#[test]
fn a_fixed_zoom_camera_slides_with_its_target() {
    let cam = camera("cam", [0.0, -16.0, 6.0], [0.0, 0.0, 0.0]);
    let truth = walk([-9.0, 0.0], [9.0, 0.0], 80);
    let mut params = ReplayParams::default();
    params.camera.zoom_min = 4.0;
    params.camera.zoom_max = 4.0;
    params.camera.zoom_steps = 1;
    params.camera.pan_steps = 61;
    params.camera.tilt_steps = 1;
    params.weights.exploration = 0.05;
    let out = run(std::slice::from_ref(&cam), &truth, &params);
    let first = acquired(&out);
    assert!(first < 15, "acquired only at frame {first}");
    let model = cam.model.as_ref().unwrap();
    let (mut pans, mut us) = (Vec::new(), Vec::new());
    for (c, g) in of(&out, "cam").iter().zip(&truth).skip(first as usize + 1) {
        let [x, y] = g.point_in_world_m;
        let u = model.project(Point3::new(x, y, 0.9)).unwrap()[0];
        let half = c.view_in_image.width_px / 2.0;
        assert!(
            (c.setting.pan_px - u).abs() < half,
            "frame {}: target at u = {u:.0} px, view centred at {:.0} ± {half:.0}",
            c.frame,
            c.setting.pan_px
        );
        pans.push(c.setting.pan_px);
        us.push(u);
    }
    // It slides: the crop centre travels at least as far as the target does beyond one view's width (it
    // need not follow exactly: w is flat while the predicted observation lies well inside the view).
    let travel = pans.last().unwrap() - pans.first().unwrap();
    let target_travel = us.last().unwrap() - us.first().unwrap();
    let width = 1920.0 / 4.0;
    assert!(
        target_travel > 2.0 * width,
        "the scene is too short: {target_travel:.0} px"
    );
    assert!(
        travel >= target_travel - width,
        "the crop centre moved {travel:.0} px, the target {target_travel:.0} px"
    );
}

/// The scene of (2) and (3): camera `a` sees the whole path, camera `b` loses the target behind an
/// occluder for the part of the path with x in about [0.6, 3.1] m.
fn two_cameras() -> (Vec<Camera>, Vec<GroundTruth>, ReplayParams) {
    let cameras = vec![
        camera("a", [0.0, -30.0, 8.0], [0.0, 0.0, 0.0]),
        camera("b", [0.0, 30.0, 8.0], [0.0, 0.0, 0.0]),
    ];
    let truth = walk([-4.0, 0.0], [6.0, 0.0], 100);
    let mut params = ReplayParams::default();
    params.camera.zoom_steps = 12;
    params.camera.pan_steps = 11;
    params.camera.tilt_steps = 5;
    params.tracking.process_noise_m2ps3 = 2.0;
    params.detector.height_at_half_px = 40.0;
    params.detector.height_scale_px = 8.0;
    params.occluders = vec![OccluderParams {
        shape: argus::replay::params::OccluderShape::Box,
        centre_m: [1.5, 5.0],
        size_m: Some([3.0, 1.0]),
        radius_m: None,
        height_m: 2.5,
    }];
    (cameras, truth, params)
}

/// (2), as far as it holds here: with zoom 1..12 allowed, the zoom right after the first detection (an
/// uncertain filter: w would fall at a narrow view) is below the zoom the camera settles at once the filter
/// has converged. (The paper's third part, the zoom falling again when the other camera loses the target,
/// does not appear in this model: with 1 px of pixel noise one camera's filter stays certain enough for the
/// narrow view; see the report of issue 5. Checked again on this scene with pixel noise 1, 5 and 15 px and
/// process noise 2 and 8 m²/s³, and with camera b at right angles to a at 40 and 60 m, noise up to 50 px and
/// 100 m²/s³: a's mean zoom while b has lost the target is 0.05 to 0.6 above its mean while both see it,
/// never below. A camera's own observations keep the prediction's spread in its own image small, so the
/// other's loss raises what a narrow view is worth rather than its risk of missing.)
#[test]
fn zoom_starts_low_and_rises_as_the_filter_settles() {
    let (cameras, truth, mut params) = two_cameras();
    params.camera.pan_steps = 7;
    params.camera.tilt_steps = 3;
    let truth: Vec<GroundTruth> = truth.into_iter().filter(|g| g.t_ns < 40 * FRAME_NS).collect();
    let out = run(&cameras, &truth, &params);
    let first = acquired(&out) as usize;
    for id in ["a", "b"] {
        let zooms: Vec<f64> = of(&out, id).iter().map(|c| c.setting.zoom).collect();
        let settled = zooms[30..].iter().copied().fold(f64::INFINITY, f64::min);
        assert!(
            zooms[first] < settled,
            "{id}: zoom {:.2} at the first detection (frame {first}), {settled:.2} settled; {zooms:?}",
            zooms[first]
        );
    }
}

/// (3) Two cameras, a path behind an occluder for camera `b`: once `b` loses the target (the occluder in
/// its w and in its observations), what camera `a` adds to the target term rises — it is now the only
/// source of information — and falls back when `b` sees the target again.
#[test]
fn the_other_camera_gains_once_the_first_loses_the_target() {
    let (cameras, truth, mut params) = two_cameras();
    params.camera = argus::replay::params::CameraParams::default();
    let out = run(&cameras, &truth, &params);
    let b_sees = |frame: u64| out.targets[frame as usize].observed_by.contains(&"b".to_string());
    let a = of(&out, "a");
    let gain = |frames: &[u64]| frames.iter().map(|&f| a[f as usize].targets_nats).sum::<f64>() / frames.len() as f64;
    let both: Vec<u64> = (10..100).filter(|&f| b_sees(f) && b_sees(f - 1)).collect();
    let alone: Vec<u64> = (10..100).filter(|&f| !b_sees(f) && !b_sees(f - 1)).collect();
    assert!(
        both.len() > 20 && alone.len() > 10,
        "{} frames seen by both, {} by a alone",
        both.len(),
        alone.len()
    );
    assert!(alone
        .iter()
        .all(|&f| out.targets[f as usize].observed_by == vec!["a".to_string()]));
    let (with_b, without_b) = (gain(&both), gain(&alone));
    assert!(
        without_b > 2.0 * with_b,
        "camera a's marginal target information: {with_b:.3} nats while b sees the target, {without_b:.3} after b lost it"
    );
}
