//! The behaviours of the paper's section 3.2 (Sommerlade & Reid), on hand-made scenes run through the
//! library's closed loop: a fixed-zoom camera sliding along one axis follows its target on the visibility
//! plateau; a camera whose target has gone turns to a second one when it appears; in the set-up of the
//! paper's Figure 3 (two views, one occluder, one actor) the occluded camera expects nothing of the target
//! while the other's expectation rises, and the reverse once the other loses it; the zoom falls when the
//! other camera loses the target and rises again as the lone filter settles. One behaviour of the paper
//! does not appear here, and its test says so and asserts what happens instead: the zoom does not start low
//! after the first detection (one observation already pins the position; see
//! `the_zoom_after_the_first_detection`).

use argus::geometry::{look_at, CameraModel, Pinhole, Projection};
use argus::replay::{self, OccluderParams, ReplayInput, ReplayOutput, ReplayParams};
use argus::scene::{Camera, GroundTruth};
use nalgebra::Point3;

const FRAME_NS: u64 = 200_000_000;

/// A 1920 × 1080 pinhole camera (f = 1000 px) at `eye` looking at `at`.
fn camera(id: &str, eye: [f64; 3], at: [f64; 3]) -> Camera {
    camera_with_focal(id, eye, at, 1000.0)
}

/// A 1920 × 1080 pinhole camera of focal length `f_px` at `eye` looking at `at`.
fn camera_with_focal(id: &str, eye: [f64; 3], at: [f64; 3], f_px: f64) -> Camera {
    let q = look_at(Point3::from(eye), Point3::from(at)).unwrap();
    Camera {
        camera_id: id.into(),
        image_width_px: 1920,
        image_height_px: 1080,
        frame_rate_hz: 5.0,
        model: Some(CameraModel::Pinhole(Pinhole {
            fx_px: f_px,
            fy_px: f_px,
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

/// A camera of fixed zoom 4 that may slide its crop along x only (61 centres), exploring a little.
fn sliding_camera() -> ReplayParams {
    let mut params = ReplayParams::default();
    params.camera.zoom_min = 4.0;
    params.camera.zoom_max = 4.0;
    params.camera.zoom_steps = 1;
    params.camera.pan_steps = 61;
    params.camera.tilt_steps = 1;
    params.weights.exploration = 0.05;
    params
}

/// (1) A camera of fixed zoom 4 that may slide its crop along x follows a target walking across its image:
/// once acquired, the target's true image position stays inside the view every frame, and the crop centre
/// moves with it (the plateau of w is where the whole predicted observation lies in the view).
#[test]
fn a_fixed_zoom_camera_slides_with_its_target() {
    let cam = camera("cam", [0.0, -16.0, 6.0], [0.0, 0.0, 0.0]);
    let truth = walk([-9.0, 0.0], [9.0, 0.0], 80);
    let params = sliding_camera();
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

/// The set-up of the paper's Figure 3: two views, one occluder, one actor. The actor walks along the x axis
/// from x = -6 to 12 m (0.75 m/s, 5 Hz). Camera `a` (south, f = 1000 px) sees the whole path except where
/// the occluder (a box 2 × 0.6 m, 2.5 m high, 3 m in front of the path) hides it, about |x| < 1.1 m;
/// camera `b` (north, f = 2500 px: a narrower field) sees the path up to x ≈ 6.5 m, where the actor
/// leaves its maximal field of view.
fn figure3() -> (Vec<Camera>, Vec<GroundTruth>, ReplayParams) {
    let cameras = vec![
        camera("a", [0.0, -25.0, 7.0], [2.0, 0.0, 0.0]),
        camera_with_focal("b", [0.0, 25.0, 7.0], [-3.0, 0.0, 0.0], 2500.0),
    ];
    let truth = walk([-6.0, 0.0], [12.0, 0.0], 121);
    let mut params = ReplayParams::default();
    params.tracking.process_noise_m2ps3 = 2.0;
    params.detector.height_at_half_px = 40.0;
    params.detector.height_scale_px = 8.0;
    params.occluders = vec![OccluderParams {
        shape: argus::replay::params::OccluderShape::Box,
        centre_m: [0.0, -3.0],
        size_m: Some([2.0, 0.6]),
        radius_m: None,
        height_m: 2.5,
    }];
    (cameras, truth, params)
}

/// Frames of the Figure 3 replay, after the first observation, by who can see the actor: both cameras,
/// `a` hidden by the occluder (only `b`), `b` lost (only `a`).
fn phases(out: &ReplayOutput) -> [Vec<usize>; 3] {
    let first = acquired(out) as usize;
    let sees = |f: usize, id: &str| out.targets[f].visible_in.iter().any(|v| v == id);
    let frames = || (first + 1)..out.targets.len();
    [
        frames().filter(|&f| sees(f, "a") && sees(f, "b")).collect(),
        frames().filter(|&f| !sees(f, "a") && sees(f, "b")).collect(),
        frames().filter(|&f| sees(f, "a") && !sees(f, "b")).collect(),
    ]
}

fn mean_of(out: &ReplayOutput, id: &str, frames: &[usize], value: fn(&argus::replay::ReplayCamera) -> f64) -> f64 {
    let records = of(out, id);
    frames.iter().map(|&f| value(records[f])).sum::<f64>() / frames.len() as f64
}

/// Figure 3 (e): while the occluder hides the actor from `a`, what `a` expects to learn about it is near
/// zero (below 5 % of what it expects while both see it) and what `b` expects rises (it is the only
/// source); once `b` loses the actor, what `a` expects rises above its value while both saw it. The
/// likelihood and zoom of both cameras over time are drawn into the kept outputs (figure3/likelihood.svg,
/// figure3/zoom.svg: the paper's Figure 3 (e) and (f)).
#[test]
fn figure3_the_occluded_camera_expects_nothing_the_other_more() {
    let (cameras, truth, params) = figure3();
    let out = run(&cameras, &truth, &params);
    let [both, hidden_from_a, b_lost] = phases(&out);
    assert!(
        both.len() > 40 && hidden_from_a.len() > 8 && b_lost.len() > 20,
        "phases: {} frames both, {} a hidden, {} b lost",
        both.len(),
        hidden_from_a.len(),
        b_lost.len()
    );
    let nats = |c: &argus::replay::ReplayCamera| c.targets_nats;
    let (a_both, a_hidden, a_alone) = (
        mean_of(&out, "a", &both, nats),
        mean_of(&out, "a", &hidden_from_a, nats),
        mean_of(&out, "a", &b_lost, nats),
    );
    let (b_both, b_alone) = (
        mean_of(&out, "b", &both, nats),
        mean_of(&out, "b", &hidden_from_a, nats),
    );
    assert!(
        a_hidden < 0.05 * a_both,
        "a expects {a_hidden:.4} nats while hidden, {a_both:.4} while both see"
    );
    assert!(
        b_alone > 2.0 * b_both,
        "b expects {b_alone:.3} nats while a is hidden, {b_both:.3} while both see"
    );
    assert!(
        a_alone > 2.0 * a_both,
        "a expects {a_alone:.3} nats once b lost the actor, {a_both:.3} while both saw it"
    );
    let dir = crate::support::kept_outputs().join("figure3");
    std::fs::create_dir_all(&dir).unwrap();
    for (file, svg) in argus::report::active::camera_timelines(&out.cameras) {
        std::fs::write(dir.join(file), svg).unwrap();
    }
}

/// Pearson's correlation of two equally long series.
fn correlation(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx).powi(2)).sum();
    let syy: f64 = y.iter().map(|b| (b - my).powi(2)).sum();
    sxy / (sxx * syy).sqrt()
}

/// Section 3.2 says the zoom starts low after the first detection and rises as the covariance shrinks.
/// That does not appear in this model, and this test asserts what happens instead: one detection with 1 px
/// of noise already pins the position (the track's spread in `a`'s image is a few pixels), so the first
/// setting after it is the highest zoom `a` takes in its first 30 frames, and the zoom does not rise over
/// the 15 frames that follow (correlation with the frame index ≤ 0), while the entropy of the estimate
/// does fall. What the paper describes later does appear: `a`'s zoom falls when `b` loses the actor
/// (the lone filter's prediction spreads) and rises again as that filter settles.
#[test]
fn the_zoom_after_the_first_detection() {
    let (cameras, truth, params) = figure3();
    let out = run(&cameras, &truth, &params);
    let first = acquired(&out) as usize;
    let zooms: Vec<f64> = of(&out, "a").iter().map(|c| c.setting.zoom).collect();
    let early = &zooms[first + 1..30];
    assert!(
        early[0] >= early.iter().copied().fold(0.0, f64::max),
        "a's zoom right after the first detection (frame {first}) is below a later one: {early:?}"
    );
    let window: Vec<f64> = zooms[first + 1..first + 16].to_vec();
    let frames: Vec<f64> = (0..window.len()).map(|k| k as f64).collect();
    let r = correlation(&frames, &window);
    assert!(
        r.is_nan() || r <= 0.0,
        "the zoom rose after the first detection (r = {r:.2}): {window:?}"
    );
    let entropy: Vec<f64> = (first..first + 16)
        .map(|f| out.tracks.iter().find(|t| t.frame == f as u64).unwrap().entropy_nats)
        .collect();
    assert!(entropy[15] < entropy[0], "the estimate did not settle: {entropy:?}");

    // b loses the actor at frame `lost`: a's zoom over the 10 frames before, the 10 after, and the last 10.
    let [_, _, b_lost] = phases(&out);
    let lost = b_lost[0];
    let mean = |s: &[f64]| s.iter().sum::<f64>() / s.len() as f64;
    let (before, after, last) = (
        mean(&zooms[lost - 10..lost]),
        mean(&zooms[lost..lost + 10]),
        mean(&zooms[zooms.len() - 10..]),
    );
    assert!(
        after < before && last > after,
        "a's mean zoom: {before:.2} before b lost the actor, {after:.2} after, {last:.2} at the end"
    );
}

/// A camera whose target has gone, with no other objective than exploring, turns to a second target when it
/// appears: one camera of fixed zoom 4 that may slide its crop along x; target 1 walks out of the image to
/// the left (x from -9 to -25 m in frames 0-49), target 2 appears on the right at frame 50. Target 2 is
/// acquired within 20 frames of appearing, and from then on it lies inside the camera's view every frame.
#[test]
fn a_camera_turns_to_a_second_target_when_it_appears() {
    let cam = camera("cam", [0.0, -16.0, 6.0], [0.0, 0.0, 0.0]);
    let mut truth: Vec<GroundTruth> = walk([-9.0, 0.0], [-25.0, 0.0], 50);
    let second: Vec<GroundTruth> = walk([6.0, 0.0], [9.0, 0.0], 50)
        .into_iter()
        .map(|g| GroundTruth {
            t_ns: g.t_ns + 50 * FRAME_NS,
            target_id: 2,
            ..g
        })
        .collect();
    truth.extend(second);
    truth.sort_by_key(|g| (g.t_ns, g.target_id));
    let params = sliding_camera();
    let out = run(std::slice::from_ref(&cam), &truth, &params);
    let first_of = |id: u64| {
        out.targets
            .iter()
            .find(|t| t.target_id == id && !t.observed_by.is_empty())
            .map(|t| t.frame)
    };
    assert!(first_of(1).is_some(), "target 1 was never acquired");
    let second = first_of(2).expect("target 2 was never acquired");
    assert!(
        second < 70,
        "target 2 (there from frame 50) acquired only at frame {second}"
    );
    let model = cam.model.as_ref().unwrap();
    let records = of(&out, "cam");
    for g in truth.iter().filter(|g| g.target_id == 2 && g.t_ns > second * FRAME_NS) {
        let frame = (g.t_ns / FRAME_NS) as usize;
        let [x, y] = g.point_in_world_m;
        let u = model.project(Point3::new(x, y, 0.9)).unwrap()[0];
        let c = records.iter().find(|c| c.t_ns == g.t_ns).unwrap();
        let half = c.view_in_image.width_px / 2.0;
        assert!(
            (c.setting.pan_px - u).abs() < half,
            "frame {frame}: target 2 at u = {u:.0} px, view centred at {:.0} ± {half:.0}",
            c.setting.pan_px
        );
    }
}
