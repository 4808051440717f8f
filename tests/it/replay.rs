//! `argus replay` and the controller's core: greedy search against exhaustive search with the logged bound
//! on small random problems, the information values written for the numpy referee
//! (`tools/mi_referee.py`), and the closed loop on the plaza fixture (golden, deterministic, strategies).

use crate::golden::check_rerun_identical;
use crate::support::{argus, kept_outputs, ok, root, scratch, stderr};
use argus::log::LogReader;
use argus::replay::camera::FootMeasurement;
use argus::replay::information::{
    binary_entropy, cell_information, combined_detection, expected_target_information, paper_target_information, Sensor,
};
use argus::replay::search::{self, Look, Problem, TargetLook};
use argus::replay::{Objective, ReplayCamera, ReplayFrame, ReplayTrack, TrackStatus};
use nalgebra::{Matrix2, Matrix2x4, Matrix4};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::{json, Value};
use std::path::Path;

/// A random covariance: A Aᵀ + εI.
fn random_covariance(rng: &mut ChaCha8Rng) -> Matrix4<f64> {
    let a = Matrix4::from_fn(|_, _| rng.random_range(-1.0..1.0));
    a * a.transpose() + Matrix4::identity() * 0.05
}

fn random_measurement(rng: &mut ChaCha8Rng) -> FootMeasurement {
    let h = Matrix2x4::from_fn(|_, j| if j < 2 { rng.random_range(-3.0..3.0) } else { 0.0 });
    let sd: f64 = rng.random_range(0.2..2.0);
    FootMeasurement {
        z_hat: [0.0, 0.0],
        h,
        r: Matrix2::identity() * (sd * sd),
    }
}

/// A small random decision problem: `cameras` × `settings`, a few targets and cells.
fn random_problem(rng: &mut ChaCha8Rng, cameras: usize, settings: usize, exploration: bool) -> Problem {
    let targets: Vec<Matrix4<f64>> = (0..rng.random_range(1..=3)).map(|_| random_covariance(rng)).collect();
    let cells: Vec<f64> = (0..if exploration { 6 } else { 0 })
        .map(|_| rng.random_range(0.0..0.6))
        .collect();
    let looks = (0..cameras)
        .map(|_| {
            (0..settings)
                .map(|_| {
                    let mut look = Look::default();
                    for t in 0..targets.len() {
                        if rng.random_bool(0.7) {
                            let m = random_measurement(rng);
                            look.targets.push(TargetLook {
                                target: t,
                                w: if rng.random_bool(0.3) {
                                    1.0
                                } else {
                                    rng.random_range(0.0..1.0)
                                },
                                information: m.information_matrix(),
                            });
                        }
                    }
                    for k in 0..cells.len() {
                        if rng.random_bool(0.5) {
                            look.cells.push((k, rng.random_range(0.0..1.0)));
                        }
                    }
                    look
                })
                .collect()
        })
        .collect();
    Problem {
        targets,
        cells,
        looks,
        objective: Objective::Exact,
        weight_targets: 1.0,
        weight_exploration: 1.0,
        exact_max_cameras: 10,
        false_alarm_per_cell: 0.0,
        layout: None,
    }
}

/// Greedy never beats exhaustive search, and the bound it logs is never below the optimum: on the targets
/// term alone (monotone submodular, where the bound is a theorem) and with exploration (where it is not,
/// and this checks it holds on these cases).
#[test]
fn greedy_against_exact_with_the_bound() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut gaps = Vec::new();
    for case in 0..60 {
        let exploration = case % 2 == 1;
        let cameras = rng.random_range(1..=3);
        let settings = rng.random_range(2..=5);
        let problem = random_problem(&mut rng, cameras, settings, exploration);
        let exact = search::exact(&problem, 1_000_000).unwrap();
        let greedy = search::greedy(&problem, 20).unwrap();
        let tolerance = 1e-9 * exact.total_nats.abs().max(1.0);
        assert!(
            greedy.total_nats <= exact.total_nats + tolerance,
            "case {case}: greedy {} above exact {}",
            greedy.total_nats,
            exact.total_nats
        );
        assert!(
            greedy.bound_nats >= exact.total_nats - tolerance,
            "case {case} (exploration {exploration}): bound {} below the optimum {}",
            greedy.bound_nats,
            exact.total_nats
        );
        assert!(exact.bound_nats >= exact.total_nats - tolerance, "case {case}");
        // The reported total is the objective of the reported settings.
        let settings: Vec<(usize, usize)> = greedy.cameras.iter().map(|c| c.setting).enumerate().collect();
        assert!((problem.total(problem.evaluate(&settings).unwrap()) - greedy.total_nats).abs() <= tolerance);
        gaps.push(exact.total_nats - greedy.total_nats);
    }
    // Greedy with coordinate ascent finds the optimum on most of these small cases.
    let optimal = gaps.iter().filter(|g| **g <= 1e-9).count();
    assert!(optimal >= 45, "greedy optimal on only {optimal} of 60 cases");
}

/// The lazy greedy, whose keys are bounds and whose gains are computed only where a bound cannot rule them
/// out, chooses what plain greedy chooses: each round every remaining look's gain from the objective of
/// the looks so far (`Problem::evaluate`), the largest taken, the first camera and setting on ties. On
/// problems where f is submodular (no false alarms, every camera's look in the exact expectation), where
/// the lazy keys are bounds.
#[test]
fn lazy_greedy_chooses_as_plain_greedy() {
    let mut rng = ChaCha8Rng::seed_from_u64(29);
    for case in 0..80 {
        let cameras = rng.random_range(1..=4);
        let settings = rng.random_range(2..=7);
        let mut problem = random_problem(&mut rng, cameras, settings, case % 4 != 0);
        if case % 7 == 3 {
            problem.objective = Objective::Paper;
        }
        if case % 6 == 1 {
            // Repeated looks tie, and the first must be taken.
            for looks in &mut problem.looks {
                looks[1] = looks[0].clone();
            }
        }
        let mut looks: Vec<(usize, usize)> = Vec::new();
        while looks.len() < cameras {
            let base = problem.total(problem.evaluate(&looks).unwrap());
            let mut best: Option<(f64, (usize, usize))> = None;
            for c in (0..cameras).filter(|c| looks.iter().all(|l| l.0 != *c)) {
                for a in 0..problem.looks[c].len() {
                    let mut with = looks.clone();
                    with.push((c, a));
                    let gain = problem.total(problem.evaluate(&with).unwrap()) - base;
                    if best.is_none_or(|(g, _)| gain > g) {
                        best = Some((gain, (c, a)));
                    }
                }
            }
            looks.push(best.unwrap().1);
        }
        looks.sort();
        let plain: Vec<usize> = looks.iter().map(|l| l.1).collect();
        let lazy = search::greedy(&problem, 0).unwrap();
        let chosen: Vec<usize> = lazy.cameras.iter().map(|c| c.setting).collect();
        assert_eq!(chosen, plain, "case {case}");
    }
}

/// Guards the searches' shortcuts: branch and bound returns exhaustive search's choice (with its
/// tie-breaking) and value, and greedy with bounded gains returns the decision of greedy computing every
/// gain, bit for bit; with false alarms too (where exact search falls back to exhaustive).
#[test]
fn decisions_with_a_run_layout_and_kept_scratch_are_the_fresh_ones() {
    // As the replay decides: the cells numbered once for all settings, a slew-limited subset offered, one
    // scratch kept across decisions of different sizes; every field bit for bit as a decision alone.
    let mut rng = ChaCha8Rng::seed_from_u64(23);
    let mut scratch = search::Scratch::default();
    let mut subsets = 0;
    for case in 0..60 {
        let cameras = rng.random_range(1..=4);
        let settings = rng.random_range(3..=7);
        let mut full = random_problem(&mut rng, cameras, settings, case % 5 != 0);
        if case % 4 == 3 {
            full.false_alarm_per_cell = 0.05;
        }
        if case % 6 == 1 {
            for looks in &mut full.looks {
                looks[2] = looks[0].clone();
            }
        }
        let cells: Vec<Vec<Vec<(usize, f64)>>> = full
            .looks
            .iter()
            .map(|s| s.iter().map(|l| l.cells.clone()).collect())
            .collect();
        let layout = std::sync::Arc::new(search::SlotLayout::new(&cells));
        // Camera order reversed and, on odd cases, a subset of each camera's settings.
        let order: Vec<usize> = (0..cameras).rev().collect();
        let offered: Vec<Vec<usize>> = order
            .iter()
            .map(|_| {
                (0..settings)
                    .filter(|&a| case % 2 == 0 || a == 0 || rng.random_bool(0.6))
                    .collect()
            })
            .collect();
        subsets += offered.iter().filter(|o| o.len() < settings).count();
        let mut plain = full.clone();
        plain.looks = order
            .iter()
            .zip(&offered)
            .map(|(&c, o)| o.iter().map(|&a| full.looks[c][a].clone()).collect())
            .collect();
        let mut laid = plain.clone();
        laid.layout = Some(search::LayoutUse {
            layout: layout.clone(),
            cameras: order.clone(),
            settings: offered.clone(),
        });
        assert_eq!(
            search::greedy_in(&laid, 20, &mut scratch).unwrap(),
            search::greedy(&plain, 20).unwrap(),
            "case {case}"
        );
        assert_eq!(
            search::exact_in(&laid, 1_000_000, &mut scratch).unwrap(),
            search::exact(&plain, 1_000_000).unwrap(),
            "case {case}"
        );
        let fixed: Vec<usize> = plain.looks.iter().map(|l| l.len() - 1).collect();
        assert_eq!(
            search::assess_in(&laid, &fixed, &mut scratch).unwrap(),
            search::assess(&plain, &fixed).unwrap(),
            "case {case}"
        );
        // A layout that does not fit the looks is refused.
        if let Some(look) = laid.looks[0].iter_mut().find(|l| !l.cells.is_empty()) {
            look.cells.pop();
            assert!(matches!(
                search::greedy_in(&laid, 20, &mut scratch),
                Err(search::SearchError::LayoutMismatch { .. })
            ));
        }
    }
    assert!(subsets >= 20, "only {subsets} cameras offered a subset");
}

#[test]
fn bounded_searches_decide_as_the_plain_ones() {
    let mut rng = ChaCha8Rng::seed_from_u64(17);
    let mut fewer = 0;
    for case in 0..80 {
        let cameras = rng.random_range(1..=4);
        let settings = rng.random_range(2..=6);
        let mut problem = random_problem(&mut rng, cameras, settings, case % 4 != 0);
        if case % 5 == 4 {
            problem.false_alarm_per_cell = 0.05;
        }
        if case % 7 == 3 {
            problem.objective = Objective::Paper;
        }
        if case % 8 == 5 {
            // The documented approximation: the least likely looks folded in (not submodular).
            problem.exact_max_cameras = 1;
        }
        if case % 6 == 1 {
            // Repeated looks (the views of zoom 1) share their gains, and ties must break alike.
            for looks in &mut problem.looks {
                looks[1] = looks[0].clone();
            }
        }
        let plain = search::exact_exhaustive(&problem, 1_000_000).unwrap();
        let bounded = search::exact(&problem, 1_000_000).unwrap();
        let chosen = |d: &search::Decision| d.cameras.iter().map(|c| c.setting).collect::<Vec<_>>();
        assert_eq!(chosen(&bounded), chosen(&plain), "case {case}");
        assert_eq!(bounded.total_nats.to_bits(), plain.total_nats.to_bits(), "case {case}");
        assert_eq!(bounded.bound_nats.to_bits(), plain.bound_nats.to_bits(), "case {case}");
        if bounded.evaluations < plain.evaluations {
            fewer += 1;
        }
        assert_eq!(
            search::greedy(&problem, 20).unwrap(),
            search::greedy_unbounded(&problem, 20).unwrap(),
            "case {case}"
        );
    }
    assert!(
        fewer >= 20,
        "branch and bound evaluated less on only {fewer} of 80 cases"
    );
}

fn matrix_json(m: &Matrix4<f64>) -> Value {
    json!((0..4)
        .map(|i| (0..4).map(|j| m[(i, j)]).collect::<Vec<_>>())
        .collect::<Vec<_>>())
}

/// Writes `mi-cases.json` for `tools/mi_referee.py`: inputs and argus's values of the target information
/// (exact expectation over detection subsets, information-form combination), the paper's formula, and
/// eq. (10) for cells with the combined detection chance.
#[test]
fn information_values_for_the_referee() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut target_cases = Vec::new();
    for _ in 0..40 {
        let p = random_covariance(&mut rng);
        let n = rng.random_range(0..=4);
        let measurements: Vec<(f64, FootMeasurement)> = (0..n)
            .map(|_| {
                let q = match rng.random_range(0..4) {
                    0 => 1.0,
                    1 => 0.0,
                    _ => rng.random_range(0.0..1.0),
                };
                (q, random_measurement(&mut rng))
            })
            .collect();
        let sensors: Vec<Sensor> = measurements
            .iter()
            .map(|(q, m)| Sensor {
                q: *q,
                information: m.information_matrix(),
            })
            .collect();
        let exact = expected_target_information(&p, &sensors, 10).unwrap();
        let paper = paper_target_information(&p, &sensors);
        target_cases.push(json!({
            "prior_p": matrix_json(&p),
            "sensors": measurements.iter().map(|(q, m)| json!({
                "q": q,
                "h": (0..2).map(|i| (0..4).map(|j| m.h[(i, j)]).collect::<Vec<_>>()).collect::<Vec<_>>(),
                "r": [[m.r[(0, 0)], m.r[(0, 1)]], [m.r[(1, 0)], m.r[(1, 1)]]],
            })).collect::<Vec<_>>(),
            "expected_information_nats": exact,
            "paper_information_nats": paper,
        }));
        assert!(exact >= 0.0 && exact.is_finite());
    }
    let mut cell_cases = Vec::new();
    for i in 0..40 {
        let p: f64 = if i == 0 { 0.0 } else { rng.random_range(0.0..1.0) };
        let pds: Vec<f64> = (0..rng.random_range(0..=3))
            .map(|_| {
                if rng.random_bool(0.2) {
                    1.0
                } else {
                    rng.random_range(0.0..1.0)
                }
            })
            .collect();
        let pd = combined_detection(pds.iter().copied());
        cell_cases.push(json!({
            "p_exist": p,
            "p_detect_per_camera": pds,
            "p_detect": pd,
            "information_nats": cell_information(p, pd),
            "entropy_nats": binary_entropy(p),
        }));
    }
    let path = kept_outputs().join("mi-cases.json");
    let doc = json!({"target_cases": target_cases, "cell_cases": cell_cases});
    std::fs::write(&path, serde_json::to_string_pretty(&doc).unwrap()).unwrap();
}

fn fixture_scene() -> std::path::PathBuf {
    root().join("fixtures/golden/plaza-scene.mcap")
}

fn replay_to(out: &Path, extra: &[&str]) {
    let scene = fixture_scene();
    let mut args = vec![
        "-q".as_ref(),
        "replay".as_ref(),
        scene.as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
    ];
    args.extend(extra.iter().map(std::ffi::OsStr::new));
    ok(&argus(args));
}

fn plaza_occluders() -> std::path::PathBuf {
    root().join("fixtures/golden/plaza-replay-occluders.json")
}

/// The closed loop on the plaza fixture (with the plaza's occluder, as `argus synth plaza` places it by
/// default): the golden file, byte-identical on a rerun.
#[test]
fn plaza_replay_golden() {
    let occluders = plaza_occluders();
    let occluders = occluders.to_str().unwrap();
    check_rerun_identical("plaza-replay", |out| {
        replay_to(out, &["--max-frames", "40", "--occluders", occluders])
    });
}

fn read<T: argus::log::Record + Send>(path: &Path, topic: &str) -> Vec<T> {
    LogReader::open(path)
        .unwrap()
        .read_all::<T>(topic)
        .unwrap()
        .into_iter()
        .map(|s| s.record)
        .collect()
}

/// Every strategy runs; `wide` stays at zoom 1, `mi` zooms in once it tracks; tracks follow their targets;
/// the logged bound is never below the chosen objective.
#[test]
fn strategies_behave() {
    let dir = scratch();
    let mut zooms = Vec::new();
    for strategy in ["mi", "wide", "random", "mi-single", "mi-zoomout"] {
        let out = dir.path().join(format!("{strategy}.mcap"));
        replay_to(&out, &["--max-frames", "30", "--strategy", strategy]);
        let frames: Vec<ReplayFrame> = read(&out, "/replay/frames");
        let cameras: Vec<ReplayCamera> = read(&out, "/replay/cameras");
        let tracks: Vec<ReplayTrack> = read(&out, "/replay/tracks");
        assert_eq!(frames.len(), 30, "{strategy}");
        assert_eq!(cameras.len(), 60, "{strategy}");
        for f in &frames {
            assert!(f.bound_nats >= f.total_nats - 1e-9, "{strategy} frame {}", f.frame);
        }
        assert!(
            tracks.iter().any(|t| t.status == TrackStatus::Started),
            "{strategy}: no track started"
        );
        let max_zoom = cameras.iter().map(|c| c.setting.zoom).fold(0.0, f64::max);
        zooms.push(max_zoom);
        if strategy == "mi" {
            // A tracked target's estimate stays near the truth (a few decimetres after it settles).
            let truth: Vec<argus::scene::GroundTruth> = read(&fixture_scene(), "/scene/truth");
            let mut errors = Vec::new();
            for t in tracks.iter().filter(|t| t.frames_unobserved == 0 && t.frame >= 5) {
                let g = truth
                    .iter()
                    .find(|g| g.t_ns == t.t_ns && g.target_id == t.target_id)
                    .unwrap();
                let d = ((g.point_in_world_m[0] - t.point_in_world_m[0]).powi(2)
                    + (g.point_in_world_m[1] - t.point_in_world_m[1]).powi(2))
                .sqrt();
                errors.push(d);
            }
            errors.sort_by(f64::total_cmp);
            let median = errors[errors.len() / 2];
            assert!(median < 0.3, "median position error {median} m");
        }
    }
    assert!(zooms[0] > 1.0, "mi never zoomed in");
    assert_eq!(zooms[1], 1.0, "wide zoomed");
    assert!(
        zooms[3] > 1.0 && zooms[4] > 1.0,
        "mi-single or mi-zoomout never zoomed in: {zooms:?}"
    );
}

/// The four assignment × fusion contrasts: the old names and the new ones are the same controllers (the
/// same bytes); `all-per-camera` keeps filters per camera and counts several tracks in one camera's
/// objective; `one-shared` shares the filters and counts at most one per camera.
#[test]
fn the_four_contrasts_under_their_names() {
    let dir = scratch();
    let run = |name: &str, strategy: &str| {
        let out = dir.path().join(format!("{name}.mcap"));
        replay_to(&out, &["--max-frames", "25", "--strategy", strategy]);
        out
    };
    for (old, new) in [
        ("mi", "all-shared"),
        ("mi-single", "one-per-camera"),
        ("mi-zoomout", "zoom-out"),
    ] {
        let (a, b) = (run(old, old), run(new, new));
        assert_eq!(std::fs::read(a).unwrap(), std::fs::read(b).unwrap(), "{old} and {new}");
    }
    // Most tracks one camera's objective counts in any frame (the visibilities it logs).
    let most_counted = |path: &Path| {
        let cameras: Vec<ReplayCamera> = read(path, "/replay/cameras");
        cameras.iter().map(|c| c.visibility.len()).max().unwrap_or(0)
    };
    let all_shared = dir.path().join("all-shared.mcap");
    let all_per_camera = run("all-per-camera", "all-per-camera");
    let one_shared = run("one-shared", "one-shared");
    assert!(
        most_counted(&all_shared) > 1,
        "the fixture needs two tracks in one view"
    );
    assert!(most_counted(&all_per_camera) > 1);
    assert_eq!(most_counted(&one_shared), 1);
    let tracks = |path: &Path| read::<ReplayTrack>(path, "/replay/tracks");
    assert!(tracks(&all_per_camera).iter().all(|t| t.camera_id.is_some()));
    assert!(tracks(&one_shared).iter().all(|t| t.camera_id.is_none()));
    assert!(!tracks(&one_shared).is_empty());
}

/// `--protocol paper` is the shipped file fixtures/active/paper-protocol.toml laid under the flags: the
/// same bytes as `--config` of that file; zoom only (the crop centred), 1 to 9.
#[test]
fn the_paper_protocol_is_the_shipped_file() {
    let dir = scratch();
    let (a, b) = (dir.path().join("a.mcap"), dir.path().join("b.mcap"));
    let file = root().join("fixtures/active/paper-protocol.toml");
    replay_to(&a, &["--max-frames", "20", "--protocol", "paper"]);
    replay_to(&b, &["--max-frames", "20", "--config", file.to_str().unwrap()]);
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    let cameras: Vec<ReplayCamera> = read(&a, "/replay/cameras");
    assert!(cameras.iter().any(|c| c.setting.zoom > 1.0));
    for c in &cameras {
        assert!((1.0..=9.0 + 1e-9).contains(&c.setting.zoom), "zoom {}", c.setting.zoom);
        let centre = c.view_in_image.left_px + c.view_in_image.width_px / 2.0;
        assert!((centre - 960.0).abs() < 1e-6, "the crop moved: centre {centre} px");
    }
}

/// Eq. (10) summed over cameras (`--exploration-combine sum`) is another objective than the union: the
/// exploration term is logged and differs, and the provenance names the switch (absent at its default).
#[test]
fn exploration_combine_sum_is_a_switch() {
    let dir = scratch();
    let (union, sum) = (dir.path().join("union.mcap"), dir.path().join("sum.mcap"));
    replay_to(&union, &["--max-frames", "15"]);
    replay_to(&sum, &["--max-frames", "15", "--exploration-combine", "sum"]);
    let terms = |path: &Path| {
        read::<ReplayFrame>(path, "/replay/frames")
            .iter()
            .map(|f| f.exploration_nats)
            .collect::<Vec<f64>>()
    };
    let (u, s) = (terms(&union), terms(&sum));
    assert!(
        s.iter().all(|v| v.is_finite() && *v >= 0.0) && s.iter().any(|v| *v > 0.0),
        "{s:?}"
    );
    assert_ne!(u, s);
    let params = |path: &Path| {
        let o = argus(["info".as_ref(), "--json".as_ref(), path.as_os_str()]);
        ok(&o);
        let v: Value = serde_json::from_slice(&o.stdout).unwrap();
        v["provenance"]["params"]["exploration"].clone()
    };
    assert_eq!(params(&sum)["combine"], json!("sum"));
    assert!(params(&union).get("combine").is_none());
}

/// `mi-single`: every track belongs to one camera's own filter, and two cameras may follow the same target
/// with separate tracks; `mi` shares one filter per target among all cameras.
#[test]
fn mi_single_keeps_one_filter_per_camera() {
    let dir = scratch();
    let single = dir.path().join("single.mcap");
    let shared = dir.path().join("shared.mcap");
    replay_to(&single, &["--max-frames", "20", "--strategy", "mi-single"]);
    replay_to(&shared, &["--max-frames", "20"]);
    let single: Vec<ReplayTrack> = read(&single, "/replay/tracks");
    let shared: Vec<ReplayTrack> = read(&shared, "/replay/tracks");
    assert!(single.iter().all(|t| t.camera_id.is_some()));
    assert!(shared.iter().all(|t| t.camera_id.is_none()));
    let per_target_cameras = |tracks: &[ReplayTrack]| {
        let mut owners: std::collections::BTreeMap<(u64, u64), std::collections::BTreeSet<u64>> = Default::default();
        for t in tracks {
            owners.entry((t.frame, t.target_id)).or_default().insert(t.track_id);
        }
        owners.values().map(|s| s.len()).max().unwrap_or(0)
    };
    assert_eq!(per_target_cameras(&shared), 1, "mi: one filter per target");
    assert_eq!(
        per_target_cameras(&single),
        2,
        "mi-single: both cameras follow some target on their own"
    );
    // Each camera's own track of a target is observed by that camera only.
    for t in &single {
        assert!(t.observed_by.iter().all(|c| Some(c) == t.camera_id.as_ref()), "{t:?}");
    }
}

/// Slew limits: no camera's crop centre moves further than the limit between frames, and zoom changes by
/// at most the allowed ratio.
#[test]
fn slew_limits_hold() {
    let dir = scratch();
    let config = dir.path().join("slew.toml");
    std::fs::write(
        &config,
        "[camera]\nmax_pan_step_px = 250.0\nmax_tilt_step_px = 200.0\nmax_zoom_ratio_step = 2.0\n",
    )
    .unwrap();
    let out = dir.path().join("slew.mcap");
    replay_to(&out, &["--max-frames", "30", "--config", config.to_str().unwrap()]);
    let cameras: Vec<ReplayCamera> = read(&out, "/replay/cameras");
    let mut moved = false;
    for id in ["cam_1", "cam_2"] {
        let mine: Vec<&ReplayCamera> = cameras.iter().filter(|c| c.camera_id == id).collect();
        for w in mine.windows(2) {
            let (a, b) = (&w[0].setting, &w[1].setting);
            assert!(
                (a.pan_px - b.pan_px).abs() <= 250.0 + 1e-6,
                "{id} frame {}: {a:?} -> {b:?}",
                w[1].frame
            );
            assert!(
                (a.tilt_px - b.tilt_px).abs() <= 200.0 + 1e-6,
                "{id} frame {}",
                w[1].frame
            );
            assert!(
                (a.zoom / b.zoom).max(b.zoom / a.zoom) <= 2.0 + 1e-9,
                "{id} frame {}",
                w[1].frame
            );
            moved |= a != b;
        }
    }
    assert!(moved, "no camera ever moved");
}

/// The occluder is in the controller's visibility: a camera's w for a track behind the occluder (as seen
/// from it) is below its w for the same view without occluders.
#[test]
fn occluders_lower_the_visibility() {
    let dir = scratch();
    let with = dir.path().join("with.mcap");
    let without = dir.path().join("without.mcap");
    let occluders = plaza_occluders();
    replay_to(
        &with,
        &[
            "--max-frames",
            "40",
            "--strategy",
            "wide",
            "--occluders",
            occluders.to_str().unwrap(),
        ],
    );
    replay_to(&without, &["--max-frames", "40", "--strategy", "wide"]);
    let a: Vec<ReplayCamera> = read(&with, "/replay/cameras");
    let b: Vec<ReplayCamera> = read(&without, "/replay/cameras");
    let (mut lower, mut never_higher) = (0, true);
    for (x, y) in a.iter().zip(&b) {
        for vy in &y.visibility {
            // A track the occluder hides entirely has no entry (w = 0).
            let wx = x
                .visibility
                .iter()
                .find(|v| v.track_id == vy.track_id)
                .map_or(0.0, |v| v.w);
            lower += usize::from(wx < vy.w - 1e-6);
            never_higher &= wx <= vy.w + 1e-12;
        }
    }
    assert!(never_higher, "an occluder raised a visibility");
    assert!(lower > 0, "the occluder never lowered a visibility on the plaza");
}

/// `argus eval replay`: the metrics of `wide` (zoom 1 only: size increase exactly 1) and of `mi` (zooms
/// in: larger), JSON and the report folder; a file that is not a replay fails with exit 2.
#[test]
fn eval_replay_metrics() {
    let dir = scratch();
    let mut metrics = Vec::new();
    for strategy in ["wide", "mi"] {
        let out = dir.path().join(format!("{strategy}.mcap"));
        replay_to(&out, &["--max-frames", "40", "--strategy", strategy]);
        let o = argus(["eval".as_ref(), "replay".as_ref(), out.as_os_str(), "--json".as_ref()]);
        ok(&o);
        assert_eq!(
            o.stdout.iter().filter(|&&b| b == b'\n').count(),
            1,
            "JSON Lines: one object, one line"
        );
        let m: Value = serde_json::from_slice(&o.stdout).unwrap();
        metrics.push(m);
    }
    for key in [
        "size_increase_per_frame",
        "size_increase_per_target",
        "lifetime_max_size_increase",
    ] {
        assert_eq!(metrics[0][key], json!(1.0), "{key}");
    }
    assert!(
        metrics[1]["lifetime_max_size_increase"].as_f64().unwrap() > 4.0,
        "{}",
        metrics[1]
    );
    // A per-frame mean is at most the mean of the lifetime maxima, and above 1 once the camera zooms.
    let per_frame = metrics[1]["size_increase_per_target"].as_f64().unwrap();
    assert!(
        per_frame > 1.0 && per_frame <= metrics[1]["lifetime_max_size_increase"].as_f64().unwrap(),
        "{}",
        metrics[1]
    );
    for m in &metrics {
        let share = m["observed_share"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&share), "{m}");
        assert!(m["targets_acquired"].as_u64().unwrap() >= 1);
        assert!(m["mean_acquisition_delay_frames"].as_f64().unwrap() >= 0.0);
    }
    let report = dir.path().join("report");
    let mcap = dir.path().join("metrics.mcap");
    let replay = dir.path().join("mi.mcap");
    ok(&argus([
        "-q".as_ref(),
        "eval".as_ref(),
        "replay".as_ref(),
        replay.as_os_str(),
        "-o".as_ref(),
        mcap.as_os_str(),
        "--report".as_ref(),
        report.as_os_str(),
    ]));
    for f in [
        "metrics.json",
        "metrics.md",
        "coverage.svg",
        "likelihood.svg",
        "zoom.svg",
    ] {
        assert!(report.join(f).exists(), "{f}");
    }
    let records: Vec<argus::replay::ReplayMetrics> = read(&mcap, "/metrics/replay");
    assert_eq!(records.len(), 1);
    assert_eq!(serde_json::to_value(&records[0]).unwrap(), metrics[1]);
    let o = argus(["eval".as_ref(), "replay".as_ref(), fixture_scene().as_os_str()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("is a scene file (written by argus ingest wildtrack); eval replay reads replay"),
        "{}",
        stderr(&o)
    );
}

/// `--search exact` and `--objective paper` run on a coarse grid, and exact search is never below greedy.
#[test]
fn exact_search_and_paper_objective_run() {
    let dir = scratch();
    let config = dir.path().join("coarse.toml");
    std::fs::write(&config, "[camera]\nzoom_steps = 3\npan_steps = 3\ntilt_steps = 2\n").unwrap();
    let config_arg = config.to_str().unwrap();
    let exact = dir.path().join("exact.mcap");
    let greedy = dir.path().join("greedy.mcap");
    let paper = dir.path().join("paper.mcap");
    let common = ["--max-frames", "3", "--config", config_arg];
    replay_to(&exact, &[&common[..], &["--search", "exact"]].concat());
    replay_to(&greedy, &common);
    replay_to(&paper, &[&common[..], &["--objective", "paper"]].concat());
    let e: Vec<ReplayFrame> = read(&exact, "/replay/frames");
    let g: Vec<ReplayFrame> = read(&greedy, "/replay/frames");
    // The first frame has the same input for both (nothing observed yet).
    assert!(e[0].total_nats >= g[0].total_nats - 1e-9);
    assert!(e[0].bound_nats >= e[0].total_nats - 1e-9);
    let p: Vec<ReplayFrame> = read(&paper, "/replay/frames");
    assert!(p.iter().all(|f| f.objective == Objective::Paper));
}

/// A scene without image annotations (the smoke scene) replays with visibility from projection alone and
/// says so; a bad parameter fails with exit 2, names the key and leaves no output file.
#[test]
fn unannotated_scenes_and_bad_parameters() {
    let dir = scratch();
    let smoke = dir.path().join("smoke.mcap");
    crate::support::smoke(&smoke);
    let out = dir.path().join("replay.mcap");
    let o = argus([
        "replay".as_ref(),
        smoke.as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
        "--max-frames".as_ref(),
        "5".as_ref(),
    ]);
    ok(&o);
    assert!(stderr(&o).contains("camera_without_image_truth"), "{}", stderr(&o));
    let provenance = LogReader::open(&out).unwrap().provenance().unwrap().unwrap();
    assert!(provenance
        .diagnostics
        .iter()
        .any(|d| d.code == "camera_without_image_truth"));
    let tracks: Vec<ReplayTrack> = read(&out, "/replay/tracks");
    assert!(!tracks.is_empty(), "nothing tracked on the smoke scene");

    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, "[camera]\nzoom_max = 0.5\n").unwrap();
    let failed = dir.path().join("failed.mcap");
    let o = argus([
        "replay".as_ref(),
        smoke.as_os_str(),
        "-o".as_ref(),
        failed.as_os_str(),
        "--config".as_ref(),
        bad.as_os_str(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("zoom_max"), "{}", stderr(&o));
    assert!(!failed.exists());
}

/// `argus experiment active` on the plaza fixture: one row per (actors, strategy) with the runs of every
/// seed, the plots and the table written, `wide`'s size increase exactly 1 and `mi`'s above; the JSON
/// is identical on a rerun; asking for more actors than the scene has fails with exit 2.
#[test]
fn experiment_active_sweeps_actors() {
    let dir = scratch();
    let run = |out: &Path| {
        argus([
            "-q".as_ref(),
            "experiment".as_ref(),
            "active".as_ref(),
            fixture_scene().as_os_str(),
            "--actors".as_ref(),
            "1..3".as_ref(),
            "--seeds".as_ref(),
            "2".as_ref(),
            "--strategy".as_ref(),
            "all-shared,one-per-camera,wide".as_ref(),
            "--max-frames".as_ref(),
            "30".as_ref(),
            "--json".as_ref(),
            "--out-dir".as_ref(),
            out.as_os_str(),
        ])
    };
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    let o = run(&a);
    ok(&o);
    ok(&run(&b));
    let rows: Vec<Value> = String::from_utf8(o.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(rows.len(), 9);
    for r in &rows {
        assert_eq!(r["runs"], json!(2), "{r}");
        let size = &r["size_increase_per_frame"];
        let (mean, low, high) = (
            size["mean"].as_f64().unwrap(),
            size["low"].as_f64().unwrap(),
            size["high"].as_f64().unwrap(),
        );
        assert!(low <= mean && mean <= high, "{r}");
        match r["strategy"].as_str().unwrap() {
            "wide" => assert_eq!((mean, low, high), (1.0, 1.0, 1.0), "{r}"),
            _ => assert!(mean > 1.0, "{r}"),
        }
    }
    for f in [
        "experiment.json",
        "experiment.md",
        "delay.svg",
        "size.svg",
        "observed.svg",
    ] {
        assert!(a.join(f).exists(), "{f}");
    }
    assert_eq!(
        std::fs::read(a.join("experiment.json")).unwrap(),
        std::fs::read(b.join("experiment.json")).unwrap()
    );
    // The paired difference all-shared − one-per-camera: one per number of actors, over both seeds.
    let doc: Value = serde_json::from_slice(&std::fs::read(a.join("experiment.json")).unwrap()).unwrap();
    let paired = doc["paired"].as_array().unwrap();
    assert_eq!(paired.len(), 3);
    for p in paired {
        assert_eq!(
            (p["a"].as_str(), p["b"].as_str()),
            (Some("mi"), Some("mi-single")),
            "{p}"
        );
        assert_eq!(p["size_increase_per_frame"]["n"], json!(2), "{p}");
    }
    assert!(a.join("paired.svg").exists());
    let o = argus([
        "experiment".as_ref(),
        "active".as_ref(),
        fixture_scene().as_os_str(),
        "--actors".as_ref(),
        "99".as_ref(),
        "--out-dir".as_ref(),
        dir.path().join("c").as_os_str(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--actors asks for 99"), "{}", stderr(&o));
}

/// A random network of independent groups: each group a [`random_problem`] over its own targets and cells,
/// so that the groups are the components of the camera–target–cell graph (or fewer, where a group's
/// cameras happen to share nothing).
fn random_network(rng: &mut ChaCha8Rng, groups: usize, exploration: bool) -> Problem {
    let mut all: Option<Problem> = None;
    for _ in 0..groups {
        let cameras = rng.random_range(1..=3);
        let settings = rng.random_range(2..=4);
        let mut group = random_problem(rng, cameras, settings, exploration);
        let Some(network) = all.as_mut() else {
            all = Some(group);
            continue;
        };
        let (t0, k0) = (network.targets.len(), network.cells.len());
        for look in group.looks.iter_mut().flatten() {
            look.targets.iter_mut().for_each(|t| t.target += t0);
            look.cells.iter_mut().for_each(|c| c.0 += k0);
        }
        network.targets.append(&mut group.targets);
        network.cells.append(&mut group.cells);
        network.looks.append(&mut group.looks);
    }
    let mut network = all.expect("one group at least");
    // Interleave the groups' cameras, so that a component's cameras are not consecutive.
    network.looks.reverse();
    network
}

/// Guards the decomposition: on random networks of independent groups, greedy searched per component
/// chooses what the reference (the whole network at once) chooses, with the same values and bound to
/// rounding; exact search per component finds the optimum of every joint setting of the whole network
/// (brute force through `Problem::evaluate`), with the first joint setting on ties.
#[test]
fn decomposition_decides_as_the_whole_search() {
    let mut rng = ChaCha8Rng::seed_from_u64(41);
    let mut split = 0;
    for case in 0..40 {
        let groups = rng.random_range(1..=3);
        let mut problem = random_network(&mut rng, groups, case % 3 != 0);
        if case % 5 == 4 {
            problem.false_alarm_per_cell = 0.05;
        }
        let parts = search::components(&problem);
        split += usize::from(parts.len() > 1);
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * (1.0 + a.abs().max(b.abs()));
        let chosen = |d: &search::Decision| d.cameras.iter().map(|c| c.setting).collect::<Vec<_>>();
        let whole = search::greedy_reference_in(&problem, 20, &mut search::Scratch::default()).unwrap();
        let apart = search::greedy(&problem, 20).unwrap();
        assert_eq!(chosen(&apart), chosen(&whole), "case {case}");
        assert!(close(apart.total_nats, whole.total_nats), "case {case}");
        assert!(close(apart.bound_nats, whole.bound_nats), "case {case}");
        assert_eq!(apart.loss_bound_nats, 0.0, "case {case}");
        for (a, w) in apart.cameras.iter().zip(&whole.cameras) {
            assert!(close(a.best_extra_gain_nats, w.best_extra_gain_nats), "case {case}");
            assert!(close(a.marginal.targets_nats, w.marginal.targets_nats), "case {case}");
            assert_eq!(a.runner_up.map(|r| r.0), w.runner_up.map(|r| r.0), "case {case}");
        }
        // Every joint setting of the whole network, the first best kept.
        let mut best: Option<(f64, Vec<usize>)> = None;
        let mut settings = vec![0usize; problem.looks.len()];
        loop {
            let looks: Vec<(usize, usize)> = settings.iter().copied().enumerate().collect();
            let value = problem.total(problem.evaluate(&looks).unwrap());
            if best.as_ref().is_none_or(|(v, _)| value > *v + 1e-9 * (1.0 + v.abs())) {
                best = Some((value, settings.clone()));
            }
            let Some(c) = (0..settings.len())
                .rev()
                .find(|&c| settings[c] + 1 < problem.looks[c].len())
            else {
                break;
            };
            settings[c] += 1;
            settings[c + 1..].iter_mut().for_each(|a| *a = 0);
        }
        let (value, _) = best.unwrap();
        let exact = search::exact(&problem, 1_000_000).unwrap();
        assert!(
            close(exact.total_nats, value),
            "case {case}: {} vs {value}",
            exact.total_nats
        );
    }
    assert!(split >= 15, "only {split} of 40 networks split into components");
}

/// Guards the bounded subsets: with a tolerance of 0 the bounded greedy is the plain one; with one, on
/// networks where targets are seen by more cameras than the exact expectation enumerates, the logged loss
/// bound holds: the chosen settings' exact objective lies within [total − loss, total].
#[test]
fn bounded_subsets_log_a_loss_that_holds() {
    let mut rng = ChaCha8Rng::seed_from_u64(43);
    let mut lossy = 0;
    for case in 0..30 {
        let cameras = rng.random_range(5..=8);
        let mut problem = random_problem(&mut rng, cameras, 3, case % 2 == 0);
        problem.exact_max_cameras = 4;
        let mut scratch = search::Scratch::default();
        assert_eq!(
            search::greedy_bounded_in(&problem, 20, 0.0, &mut scratch).unwrap(),
            search::greedy(&problem, 20).unwrap(),
            "case {case}"
        );
        let d = search::greedy_bounded_in(&problem, 20, 0.5, &mut scratch).unwrap();
        let looks: Vec<(usize, usize)> = d.cameras.iter().map(|c| c.setting).enumerate().collect();
        let exact = problem.total(problem.evaluate(&looks).unwrap());
        let rounding = 1e-9 * (1.0 + exact.abs());
        assert!(d.loss_bound_nats >= 0.0, "case {case}");
        assert!(
            d.total_nats >= exact - rounding,
            "case {case}: {} below {exact}",
            d.total_nats
        );
        assert!(
            d.total_nats - d.loss_bound_nats <= exact + rounding,
            "case {case}: {} − {} above {exact}",
            d.total_nats,
            d.loss_bound_nats
        );
        lossy += usize::from(d.loss_bound_nats > 0.0);
    }
    assert!(lossy >= 5, "only {lossy} of 30 decisions bounded a subset");
}

/// Guards the interval-decided greedy: on random networks whose targets are seen by more cameras than
/// their expectation enumerates (the gains of those targets held as intervals, enumerated only where a
/// comparison needs it), the decision is the reference's in every field and bit — the same choices,
/// values, bound, runner-ups and evaluation count — with a loss bound of 0.
#[test]
fn interval_greedy_decides_as_the_reference() {
    let mut rng = ChaCha8Rng::seed_from_u64(47);
    let mut folded = 0;
    for case in 0..60 {
        let cameras = rng.random_range(5..=10);
        let settings = rng.random_range(2..=6);
        let mut problem = random_problem(&mut rng, cameras, settings, case % 2 == 0);
        problem.exact_max_cameras = rng.random_range(2..=4);
        // Visibilities near 0, near ½ and near 1, and information far above the prior's.
        for look in problem.looks.iter_mut().flatten() {
            for t in &mut look.targets {
                t.w = match rng.random_range(0..4) {
                    0 => 1.0 - rng.random_range(0.0..1e-3),
                    1 => rng.random_range(0.3..0.7),
                    2 => rng.random_range(0.0..0.05),
                    _ => t.w,
                };
                t.information *= rng.random_range(1.0..400.0);
            }
        }
        let mut seen = vec![std::collections::BTreeSet::new(); problem.targets.len()];
        for (c, settings) in problem.looks.iter().enumerate() {
            for t in settings.iter().flat_map(|l| &l.targets).filter(|t| t.w > 0.0) {
                seen[t.target].insert(c);
            }
        }
        // One component: the reference searches the whole network at once, the others per component.
        if seen.iter().all(|s| s.len() <= problem.exact_max_cameras) || search::components(&problem).len() > 1 {
            continue;
        }
        folded += 1;
        let reference = search::greedy_reference_in(&problem, 20, &mut search::Scratch::default()).unwrap();
        let d = search::greedy(&problem, 20).unwrap();
        assert_eq!(d, reference, "case {case}");
        assert_eq!(d.loss_bound_nats, 0.0, "case {case}");
    }
    assert!(
        folded >= 30,
        "only {folded} of 60 networks are one component with a target seen by many cameras"
    );
}
