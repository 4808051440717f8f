//! `argus export`: MOTChallenge text and TrackEval folders of a scene's tracklets; `eval mot` on the files must
//! give what `eval tracklets` gives on the MCAP files.

use crate::support::{argus, golden_town_trajectories, kept_outputs, ok, root, scratch, stderr};
use std::path::Path;

const TOWN_SCENE: &str = "fixtures/golden/town-scene.mcap";
const TOWN_TRACKLETS: &str = "fixtures/golden/town-tracklets.mcap";

fn json_of(args: &[&std::ffi::OsStr]) -> serde_json::Value {
    let out = argus(args);
    ok(&out);
    serde_json::from_slice(&out.stdout).expect("--json prints JSON")
}

fn export(kind: &str, dir: &Path) -> std::process::Output {
    argus([
        "export".as_ref(),
        kind.as_ref(),
        root().join(TOWN_TRACKLETS).as_os_str(),
        "--scene".as_ref(),
        root().join(TOWN_SCENE).as_os_str(),
        "--out-dir".as_ref(),
        dir.as_os_str(),
    ])
}

fn eval_tracklets() -> serde_json::Value {
    json_of(&[
        "eval".as_ref(),
        "tracklets".as_ref(),
        root().join(TOWN_TRACKLETS).as_os_str(),
        "--scene".as_ref(),
        root().join(TOWN_SCENE).as_os_str(),
        "--json".as_ref(),
    ])
}

#[test]
fn export_mot_round_trips_through_eval_mot() {
    let work = scratch();
    let dir = work.path().join("mot");
    let out = export("mot", &dir);
    ok(&out);
    // 2 of the fixture's 1,118 boxes have a left or top in [2^k - 1, 2^k) whose last bit x + 1 cannot keep:
    // counted, and too small (one unit in the last place) to move any metric.
    assert!(
        stderr(&out).contains("mot_pixel_not_exact: 2 boxes"),
        "{}",
        stderr(&out)
    );
    let tracklets = eval_tracklets();
    let cameras: Vec<&String> = tracklets["iou"]
        .as_object()
        .unwrap()
        .keys()
        .filter(|k| *k != "OVERALL")
        .collect();
    let mut args: Vec<std::ffi::OsString> = vec!["eval".into(), "mot".into(), "--json".into()];
    for c in &cameras {
        let seq = dir.join(c);
        let seqinfo = std::fs::read_to_string(seq.join("seqinfo.ini")).unwrap();
        assert!(seqinfo.starts_with(&format!("[Sequence]\nname={c}\n")), "{seqinfo}");
        let ids = std::fs::read_to_string(seq.join("ids.csv")).unwrap();
        assert!(ids.starts_with("mot_id,tracklet_id\n1,"), "{ids}");
        let frames: Vec<u64> = std::fs::read_to_string(seq.join("gt/gt.txt"))
            .unwrap()
            .lines()
            .map(|l| l.split(',').next().unwrap().parse().unwrap())
            .collect();
        assert!(frames.iter().all(|&f| f >= 1), "1-based frames");
        args.extend([
            "--name".into(),
            (*c).into(),
            "--gt".into(),
            seq.join("gt/gt.txt").into(),
        ]);
        args.extend(["--res".into(), seq.join("res.txt").into()]);
    }
    let args: Vec<&std::ffi::OsStr> = args.iter().map(|a| a.as_os_str()).collect();
    let mot = json_of(&args);
    // Every metric of every camera and OVERALL, HOTA included, to the bit.
    for (row, want) in tracklets["iou"].as_object().unwrap() {
        assert_eq!(&mot[row], want, "{row}");
    }
}

#[test]
fn export_trackeval_writes_the_motchallenge2dbox_layout() {
    let dir = kept_outputs().join("export-trackeval");
    let _ = std::fs::remove_dir_all(&dir);
    ok(&export("trackeval", &dir));
    let seqmap = std::fs::read_to_string(dir.join("seqmaps/MOT15-train.txt")).unwrap();
    let names: Vec<&str> = seqmap.lines().collect();
    assert_eq!(names[0], "name");
    assert!(names.len() > 1, "{seqmap}");
    for seq in &names[1..] {
        for f in [
            format!("gt/MOT15-train/{seq}/gt/gt.txt"),
            format!("gt/MOT15-train/{seq}/seqinfo.ini"),
            format!("trackers/MOT15-train/argus/data/{seq}.txt"),
        ] {
            assert!(dir.join(&f).is_file(), "{f}");
        }
    }
    // For tools/trackeval_referee.py --folder: TrackEval on the folder against these figures.
    let json = eval_tracklets();
    std::fs::write(
        kept_outputs().join("export-trackeval.json"),
        serde_json::to_string_pretty(&json).unwrap(),
    )
    .unwrap();
    // Replacing a folder leaves no temporary folder behind.
    ok(&export("trackeval", &dir));
    let parent: Vec<String> = std::fs::read_dir(kept_outputs())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains("export-trackeval") && n.starts_with('.'))
        .collect();
    assert!(parent.is_empty(), "{parent:?}");
}

#[test]
fn export_refuses_a_scene_without_the_tracklets_cameras_and_leaves_nothing() {
    let work = scratch();
    let dir = work.path().join("out");
    let out = argus([
        "export".as_ref(),
        "mot".as_ref(),
        root().join(TOWN_TRACKLETS).as_os_str(),
        "--scene".as_ref(),
        root().join("fixtures/golden/plaza-scene.mcap").as_os_str(),
        "--out-dir".as_ref(),
        dir.as_os_str(),
    ]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(!dir.exists());
    assert_eq!(
        std::fs::read_dir(work.path()).unwrap().count(),
        0,
        "no temporary folder left"
    );
    // A folder that is not an earlier export is never replaced.
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("notes.txt"), "mine").unwrap();
    let out = export("mot", &dir);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        stderr(&out).contains("is not an earlier output of this command"),
        "{}",
        stderr(&out)
    );
    assert_eq!(std::fs::read_to_string(dir.join("notes.txt")).unwrap(), "mine");
}

/// The AI City files as one MOTChallenge sequence, as the challenge's evaluation reads them: each camera's
/// frames after the previous camera's last, left and top 1-based.
fn aicity_as_one_sequence(text: &str, offsets: &std::collections::BTreeMap<u64, u64>) -> String {
    let mut out = String::new();
    for line in text.lines() {
        let f: Vec<&str> = line.split(' ').collect();
        assert_eq!(
            f.len(),
            9,
            "camera obj frame left top width height x_world y_world: {line}"
        );
        let (camera, frame): (u64, u64) = (f[0].parse().unwrap(), f[2].parse().unwrap());
        assert!(frame >= 1, "1-based frames: {line}");
        let one_based = |v: &str| argus::export::one_based(v.parse().unwrap()).0;
        out += &format!(
            "{},{},{},{},{},{},1,-1,-1,-1\n",
            offsets[&camera] + frame,
            f[1],
            one_based(f[3]),
            one_based(f[4]),
            f[5],
            f[6]
        );
    }
    out
}

#[test]
fn export_aicity_gives_the_multi_camera_idf1_of_eval_trajectories() {
    let work = scratch();
    let (_, trajectories) = golden_town_trajectories(work.path());
    let (scene, tracklets) = (root().join(TOWN_SCENE), root().join(TOWN_TRACKLETS));
    let dir = work.path().join("aicity");
    ok(&argus([
        "export".as_ref(),
        "aicity".as_ref(),
        trajectories.as_os_str(),
        "--tracklets".as_ref(),
        tracklets.as_os_str(),
        "--scene".as_ref(),
        scene.as_os_str(),
        "--out-dir".as_ref(),
        dir.as_os_str(),
    ]));
    let read = |f: &str| std::fs::read_to_string(dir.join(f)).unwrap();
    assert!(
        read("cameras.csv").starts_with("camera,camera_id\n1,cam_1\n2,cam_2\n"),
        "{}",
        read("cameras.csv")
    );
    assert!(read("ids.csv").starts_with("obj,trajectory_id\n1,"));
    let (gt, res) = (read("gt.txt"), read("res.txt"));
    // Each camera after the previous one's last frame, truth or result.
    let mut last: std::collections::BTreeMap<u64, u64> = Default::default();
    for line in gt.lines().chain(res.lines()) {
        let f: Vec<u64> = line.split(' ').take(3).map(|v| v.parse().unwrap()).collect();
        let l = last.entry(f[0]).or_default();
        *l = (*l).max(f[2]);
    }
    let mut offsets = std::collections::BTreeMap::new();
    let mut offset = 0;
    for (&camera, &l) in &last {
        offsets.insert(camera, offset);
        offset += l;
    }
    std::fs::write(work.path().join("gt.txt"), aicity_as_one_sequence(&gt, &offsets)).unwrap();
    std::fs::write(work.path().join("res.txt"), aicity_as_one_sequence(&res, &offsets)).unwrap();
    let from_files = json_of(&[
        "eval".as_ref(),
        "mot".as_ref(),
        "--gt".as_ref(),
        work.path().join("gt.txt").as_os_str(),
        "--res".as_ref(),
        work.path().join("res.txt").as_os_str(),
        "--json".as_ref(),
    ]);
    let from_mcap = json_of(&[
        "eval".as_ref(),
        "trajectories".as_ref(),
        trajectories.as_os_str(),
        "--tracklets".as_ref(),
        tracklets.as_os_str(),
        "--scene".as_ref(),
        scene.as_os_str(),
        "--json".as_ref(),
    ]);
    let (files, mcap) = (&from_files["OVERALL"], &from_mcap["multi_camera"]);
    let idf1 = mcap["idf1"].as_f64().unwrap();
    assert!(
        idf1 > 0.0 && idf1 < 1.0,
        "a real association, neither empty nor perfect: {mcap:#}"
    );
    for key in ["idf1", "idp", "idr"] {
        let (a, b) = (files[key].as_f64().unwrap(), mcap[key].as_f64().unwrap());
        assert!((a - b).abs() <= 1e-12, "{key}: files {a}, MCAP {b}");
    }
}

/// `argus bench export` runs the command's own phases: it counts the boxes `export mot` writes, and writes
/// the same folder.
#[test]
fn bench_export_times_the_boxes_export_mot_writes() {
    let work = scratch();
    let (bench_dir, dir) = (work.path().join("bench"), work.path().join("mot"));
    let v = json_of(&[
        "bench".as_ref(),
        "export".as_ref(),
        root().join(TOWN_TRACKLETS).as_os_str(),
        "--scene".as_ref(),
        root().join(TOWN_SCENE).as_os_str(),
        "--out-dir".as_ref(),
        bench_dir.as_os_str(),
        "--repeat".as_ref(),
        "1".as_ref(),
        "--json".as_ref(),
    ]);
    let out = export("mot", &dir);
    ok(&out);
    let note = stderr(&out);
    let count = |what: &str| -> u64 {
        let before = note.split(what).next().expect("the note");
        before
            .split_whitespace()
            .last()
            .expect("a count")
            .parse()
            .expect("a number")
    };
    let boxes = count(" ground-truth and") + count(" tracklet boxes");
    assert_eq!(v["boxes"].as_u64(), Some(boxes), "{v} against {note}");
    assert!(v["mcap_to_text_boxes_per_s"].as_f64().is_some_and(|r| r > 0.0), "{v}");
    for camera in std::fs::read_dir(&dir).unwrap() {
        let name = camera.unwrap().file_name();
        for file in ["gt/gt.txt", "res.txt", "seqinfo.ini", "ids.csv"] {
            assert_eq!(
                std::fs::read(dir.join(&name).join(file)).unwrap(),
                std::fs::read(bench_dir.join(&name).join(file)).unwrap(),
                "{name:?}/{file}"
            );
        }
    }
}
