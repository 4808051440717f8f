//! `argus ingest cityflow` on the layout `argus synth cityflow` writes: the round trip against the rooftop
//! scene it came from, the user's detector output through tracklets → score → associate → eval, and bad input.

use crate::support::{argus, ok, records, scratch, stderr, stdout};
use argus::geometry::{CameraModel, Projection};
use argus::log::LogReader;
use argus::scene::{Camera, Detection, ImageTruth};
use nalgebra::Point3;
use std::path::Path;

fn run(args: &[&str]) -> std::process::Output {
    let o = argus(args);
    ok(&o);
    o
}

fn synth(dir: &Path) {
    run(&[
        "-q",
        "synth",
        "cityflow",
        "--out-dir",
        dir.to_str().unwrap(),
        "--duration-min",
        "1",
    ]);
}

fn read(path: &Path) -> (Vec<Camera>, Vec<ImageTruth>, Vec<Detection>) {
    let r = LogReader::open(path).unwrap();
    (
        records(&r, "/scene/cameras"),
        records(&r, "/scene/image_truth"),
        records(&r, "/scene/detections"),
    )
}

#[test]
fn the_layout_reads_back_to_the_scene_it_was_made_from() {
    let dir = scratch();
    let p = |name: &str| dir.path().join(name).to_str().unwrap().to_string();
    run(&[
        "-q",
        "synth",
        "rooftop",
        "-o",
        &p("rooftop.mcap"),
        "--duration-min",
        "1",
    ]);
    synth(&dir.path().join("cf"));
    // The synth's origin, so that the ground frames agree.
    run(&[
        "-q",
        "ingest",
        "cityflow",
        &p("cf"),
        "-o",
        &p("scene.mcap"),
        "--origin-deg",
        "42.5,-90.7",
    ]);
    let (cameras, truth, detections) = read(&dir.path().join("rooftop.mcap"));
    let (in_cameras, in_truth, in_detections) = read(&dir.path().join("scene.mcap"));
    assert_eq!(in_cameras.len(), cameras.len());
    // Camera k starts 10·k frames (k seconds at 10 fps) into the scene; its files count frames from 1 there.
    let start = |camera_id: &str| -> u64 { 10 * (camera_id.trim_start_matches("cam_").parse::<u64>().unwrap() - 1) };
    let name = |camera_id: &str| format!("c{:03}", camera_id.trim_start_matches("cam_").parse::<u64>().unwrap());
    for (c, i) in cameras.iter().zip(&in_cameras) {
        assert_eq!(
            (name(&c.camera_id), c.image_width_px, c.image_height_px),
            (i.camera_id.clone(), i.image_width_px, i.image_height_px)
        );
        assert_eq!(i.frame_rate_hz, c.frame_rate_hz);
        let (Some(CameraModel::Homography(h)), Some(m)) = (&c.model, &i.model) else {
            panic!("homographies expected: {c:?} {i:?}");
        };
        for ground in [[0.0, 0.0], [5.0, -20.0], [-10.0, 40.0]] {
            let g = Point3::new(ground[0], ground[1], 0.0);
            let (a, b) = (h.project(g).unwrap(), m.project(g).unwrap());
            assert!(
                (a[0] - b[0]).abs() < 1e-6 && (a[1] - b[1]).abs() < 1e-6,
                "{}: {a:?} {b:?}",
                i.camera_id
            );
        }
    }
    let close = |a: f64, b: f64| (a - b).abs() < 1e-9;
    let same_box = |a: &argus::scene::BoxPx, b: &argus::scene::BoxPx| {
        close(a.left_px, b.left_px)
            && close(a.top_px, b.top_px)
            && close(a.width_px, b.width_px)
            && close(a.height_px, b.height_px)
    };
    // What the layout keeps of the scene, in the ingest's order (time, then camera, then id).
    let mut expected: Vec<&ImageTruth> = truth.iter().filter(|g| g.frame >= start(&g.camera_id)).collect();
    expected.sort_by_key(|g| (g.t_ns, name(&g.camera_id), g.target_id));
    assert!(expected.len() < truth.len(), "the later cameras' first seconds are cut");
    assert_eq!(in_truth.len(), expected.len());
    for (g, i) in expected.iter().zip(&in_truth) {
        assert_eq!(
            (name(&g.camera_id), g.target_id, g.frame - start(&g.camera_id) + 1),
            (i.camera_id.clone(), i.target_id, i.frame)
        );
        assert!(g.t_ns.abs_diff(i.t_ns) <= 1, "{g:?} {i:?}");
        assert!(same_box(&g.box_in_image, &i.box_in_image), "{g:?} {i:?}");
    }
    let mut expected: Vec<&Detection> = detections.iter().filter(|d| d.frame >= start(&d.camera_id)).collect();
    expected.sort_by_key(|d| (d.t_ns, name(&d.camera_id)));
    assert_eq!(in_detections.len(), expected.len());
    let key = |d: &Detection| {
        (
            d.t_ns / 1000,
            d.camera_id.clone(),
            (d.box_in_image.left_px * 1e6) as i64,
            (d.box_in_image.top_px * 1e6) as i64,
        )
    };
    let mut want: Vec<_> = expected.iter().map(|d| (key(d), d.score, d.box_in_image)).collect();
    let mut got: Vec<_> = in_detections
        .iter()
        .map(|d| (key(d), d.score, d.box_in_image))
        .collect();
    for (k, ..) in &mut want {
        k.1 = name(&k.1);
    }
    want.sort_by(|a, b| a.0.cmp(&b.0));
    got.sort_by(|a, b| a.0.cmp(&b.0));
    for (w, g) in want.iter().zip(&got) {
        assert_eq!((&w.0 .1, w.1), (&g.0 .1, g.1));
        assert!(same_box(&w.2, &g.2), "{w:?} {g:?}");
    }
    assert!(
        in_detections.iter().all(|d| d.track_id.is_none()),
        "CityFlow's detector files carry no tracks"
    );
}

#[test]
fn the_users_detections_run_through_tracklets_score_associate_and_eval() {
    let dir = scratch();
    let p = |name: &str| dir.path().join(name).to_str().unwrap().to_string();
    synth(&dir.path().join("cf"));
    run(&["-q", "ingest", "cityflow", &p("cf"), "-o", &p("scene.mcap")]);
    run(&["-q", "tracklets", &p("scene.mcap"), "-o", &p("tracklets.mcap")]);
    run(&[
        "-q",
        "score",
        &p("tracklets.mcap"),
        "--scene",
        &p("scene.mcap"),
        "-o",
        &p("scores.mcap"),
        "--factors",
        "time,location,size",
    ]);
    run(&["-q", "associate", &p("scores.mcap"), "-o", &p("trajectories.mcap")]);
    let o = run(&[
        "eval",
        "trajectories",
        &p("trajectories.mcap"),
        "--tracklets",
        &p("tracklets.mcap"),
        "--scene",
        &p("scene.mcap"),
        "--json",
    ]);
    let json: serde_json::Value = serde_json::from_str(stdout(&o).trim()).expect("--json prints one JSON line");
    let overall = &json["pairs"]["OVERALL"];
    // Neighbouring cameras overlap: most true links between them are found, and few found links are wrong.
    let (recall, precision) = (
        overall["recall"].as_f64().unwrap(),
        overall["precision"].as_f64().unwrap(),
    );
    assert!(recall > 0.4 && precision > 0.9, "{overall}");
    assert!(overall["true_links"].as_u64().unwrap() > 50, "{overall}");
    // The cameras' own tracks are scored against CityFlow's truth boxes, every camera apart.
    let o = run(&[
        "eval",
        "tracklets",
        &p("tracklets.mcap"),
        "--scene",
        &p("scene.mcap"),
        "--json",
    ]);
    let json: serde_json::Value = serde_json::from_str(stdout(&o).trim()).expect("--json prints one JSON line");
    let iou = json["iou"].as_object().unwrap();
    let cameras: Vec<&str> = iou.keys().map(String::as_str).filter(|k| *k != "OVERALL").collect();
    assert_eq!(cameras, ["c001", "c002", "c003", "c004", "c005", "c006", "c007"]);
    let mota = iou["OVERALL"]["mota"].as_f64().unwrap();
    assert!(mota > 0.8 && mota < 1.0, "{}", iou["OVERALL"]);
}

/// Copies the synthesised layout into a fresh folder, applies `change` to it and ingests it; returns the
/// failed run's stderr, having checked that it failed with exit 2, said one line and left no output.
fn refused(layout: &Path, change: impl FnOnce(&Path), extra: &[&str]) -> String {
    let dir = scratch();
    let copy = dir.path().join("cf");
    let status = std::process::Command::new("cp")
        .arg("-r")
        .arg(layout)
        .arg(&copy)
        .status()
        .unwrap();
    assert!(status.success());
    change(&copy);
    let out = dir.path().join("scene.mcap");
    let mut args = vec![
        "ingest",
        "cityflow",
        copy.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let o = argus(&args);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert_eq!(e.trim().lines().count(), 1, "{e}");
    assert!(!out.exists());
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        1,
        "a temporary was left: {e}"
    );
    e
}

#[test]
fn bad_layouts_are_refused_with_the_file_line_field_and_value() {
    let dir = scratch();
    let layout = dir.path().join("cf");
    synth(&layout);
    let cam = |d: &Path, c: &str| d.join("train/S01").join(c);
    let edit = |path: &Path, f: &dyn Fn(String) -> String| {
        let text = std::fs::read_to_string(path).unwrap();
        std::fs::write(path, f(text)).unwrap();
    };
    /// A change to the layout, the flags to ingest it with, and the error expected.
    type Case<'a> = (Box<dyn FnOnce(&Path) + 'a>, &'a [&'a str], &'a str);
    let cases: Vec<Case> = vec![
        (
            Box::new(|d| std::fs::remove_file(cam(d, "c003").join("calibration.txt")).unwrap()),
            &[],
            "S01/c003/calibration.txt: missing: expected the camera's calibration",
        ),
        (
            Box::new(|d| {
                std::fs::write(
                    cam(d, "c001").join("calibration.txt"),
                    "Homography matrix: 1 0 0;0 1 0\n",
                )
                .unwrap()
            }),
            &[],
            r#"S01/c001/calibration.txt:1: Homography matrix: "1 0 0;0 1 0": expected 3 rows of 3 numbers separated by ';'"#,
        ),
        (
            Box::new(move |d| {
                edit(&cam(d, "c002").join("det/det_argus.txt"), &|t| {
                    t.replacen('\n', "\n7,-1,3,4,5\n", 1)
                })
            }),
            &[],
            r#"S01/c002/det/det_argus.txt:2: "7,-1,3,4,5": expected at least 6 columns"#,
        ),
        (
            Box::new(move |d| {
                edit(&cam(d, "c004").join("gt/gt.txt"), &|t| {
                    t.replacen(",1,-1,-1,-1\n", ",1,-1,-1,-1\n3,5,1,1,x,4,1,-1,-1,-1\n", 1)
                })
            }),
            &[],
            r#"S01/c004/gt/gt.txt:2: width: "x": expected a finite number"#,
        ),
        (
            Box::new(move |d| edit(&d.join("cam_timestamp/S01.txt"), &|t| t + "c099 2.5\n")),
            &[],
            r#"cam_timestamp/S01.txt:8: camera: "c099": expected a camera folder of the scenario (c001, c002"#,
        ),
        (
            Box::new(move |d| edit(&d.join("cam_timestamp/S01.txt"), &|t| t.replace("c005 4\n", ""))),
            &[],
            r#"cam_timestamp/S01.txt: camera: "c005": expected a line for every camera folder"#,
        ),
        (
            Box::new(move |d| edit(&d.join("cam_timestamp/S01.txt"), &|t| t.replace("c005 4", "c005 -4"))),
            &[],
            r#"cam_timestamp/S01.txt:5: c005: "-4": expected a start time in seconds, a finite number ≥ 0"#,
        ),
        (
            Box::new(|d| std::fs::remove_dir_all(d.join("cam_timestamp")).unwrap()),
            &[],
            "no cam_timestamp/S01.txt beside or above the scenario",
        ),
        (
            Box::new(|d| {
                std::fs::copy(
                    cam(d, "c001").join("det/det_argus.txt"),
                    cam(d, "c001").join("det/det_other.txt"),
                )
                .map(drop)
                .unwrap()
            }),
            &[],
            "S01/c001/det: 2 detector files (det_argus, det_other): choose one with --det NAME",
        ),
        (
            Box::new(|_| ()),
            &["--det", "det_yolo3"],
            "det_yolo3.txt: missing: expected the detector file --det det_yolo3 names",
        ),
        (Box::new(|_| ()), &["--scenario", "S02"], "no scenario named S02"),
    ];
    for (change, extra, expected) in cases {
        let e = refused(&layout, change, extra);
        assert!(e.contains(expected), "expected {expected:?} in: {e}");
        assert!(!e.contains("panicked"), "{e}");
    }
}

#[test]
fn several_detectors_are_chosen_by_name_and_rows_past_the_frame_count_are_counted() {
    let dir = scratch();
    let layout = dir.path().join("cf");
    synth(&layout);
    for k in 1..=7 {
        let det = layout.join(format!("train/S01/c00{k}/det"));
        std::fs::copy(det.join("det_argus.txt"), det.join("det_mask_rcnn.txt")).unwrap();
    }
    let det = layout.join("train/S01/c001/det");
    // c001 has 600 frames; two rows past them.
    let mut text = std::fs::read_to_string(det.join("det_mask_rcnn.txt")).unwrap();
    text.push_str("601,-1,10,10,20,20,0.5,-1,-1,-1\n700,-1,10,10,20,20,0.5,-1,-1,-1\n");
    std::fs::write(det.join("det_mask_rcnn.txt"), &text).unwrap();
    let out = dir.path().join("scene.mcap");
    let o = run(&[
        "ingest",
        "cityflow",
        layout.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--det",
        "det_mask_rcnn",
    ]);
    let e = stderr(&o);
    assert!(e.contains("warning: 2 × cityflow_frame_past_framenum_dropped"), "{e}");
    assert!(e.contains("det_mask_rcnn.txt:"), "{e}");
    let info = run(&["info", "--json", out.to_str().unwrap()]);
    let json: serde_json::Value = serde_json::from_str(stdout(&info).lines().next().unwrap()).unwrap();
    let diagnostics = json["provenance"]["diagnostics"].to_string();
    assert!(
        diagnostics.contains("cityflow_frame_past_framenum_dropped"),
        "{diagnostics}"
    );
    assert_eq!(json["provenance"]["params"]["detector"], "det_mask_rcnn");
}

/// `argus bench ingest` on a CityFlow layout counts the boxes `ingest cityflow` writes and times the command
/// beside the floor and beside parse + the writer.
#[test]
fn bench_ingest_counts_the_layouts_boxes() {
    let dir = scratch();
    let layout = dir.path().join("cf");
    synth(&layout);
    let out = argus(["bench", "ingest", layout.to_str().unwrap(), "--runs", "1", "--json"]);
    ok(&out);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("--json prints JSON");
    let scene = dir.path().join("scene.mcap");
    run(&[
        "-q",
        "ingest",
        "cityflow",
        layout.to_str().unwrap(),
        "-o",
        scene.to_str().unwrap(),
    ]);
    let (_, truth, detections) = read(&scene);
    assert_eq!(v["truth_boxes"].as_u64(), Some(truth.len() as u64), "{v}");
    assert_eq!(v["detections"].as_u64(), Some(detections.len() as u64), "{v}");
    for key in ["ingest_over_floor", "ingest_over_parse_and_writer", "writer_us_per_box"] {
        assert!(v[key].as_f64().is_some_and(|x| x > 0.0), "{key}: {v}");
    }
}
