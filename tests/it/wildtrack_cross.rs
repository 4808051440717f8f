//! Cross-camera evaluation on scenes without detections: `argus synth detections` from the ground truth, then
//! tracklets → score → associate → `eval trajectories` on WILDTRACK's seven overlapping views.

use crate::support::{argus, data, ok, records, root, scratch, stdout};
use argus::log::LogReader;
use argus::scene::{Detection, ImageTruth};
use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// The simulated detector and the stage parameters of `make eval-wildtrack` (the Makefile's WILDTRACK_*).
const DETECTOR: &[&str] = &[
    "--miss-rate",
    "0.1",
    "--box-noise-px",
    "2",
    "--false-alarms-per-frame",
    "0.2",
    "--seed",
    "1",
];
const TRACKLETS: &[&str] = &[
    "--initial-velocity-sd-px-per-s",
    "60",
    "--margin-nats",
    "0.5",
    "--process-noise-px2-per-s3",
    "300",
];
const SCORE: &[&str] = &[
    "--overlap-max-distance-m",
    "1",
    "--rejoin-max-gap-s",
    "2",
    "--rejoin-max-distance-m",
    "2",
];

fn run(args: &[&str], extra: &[&str]) -> std::process::Output {
    let all: Vec<&str> = args.iter().chain(extra).copied().collect();
    let o = argus(&all);
    ok(&o);
    o
}

fn truth_key(t_ns: u64, frame: u64, camera: &str, b: &argus::scene::BoxPx) -> (u64, u64, String, [u64; 4]) {
    let bits = [b.left_px, b.top_px, b.width_px, b.height_px].map(f64::to_bits);
    (t_ns, frame, camera.to_string(), bits)
}

#[test]
fn a_perfect_simulated_detector_gives_the_truth_boxes_and_keeps_the_scene() {
    // Guards against a detector that moves, drops or invents boxes when it has no imperfections.
    let scene = root().join("fixtures/golden/plaza-scene.mcap");
    let dir = scratch();
    let out = dir.path().join("perfect.mcap");
    let o = out.to_str().unwrap();
    let zero = [
        "--miss-rate",
        "0",
        "--box-noise-px",
        "0",
        "--false-alarms-per-frame",
        "0",
        "--frame-numbers",
        "source",
    ];
    run(&["-q", "synth", "detections", scene.to_str().unwrap(), "-o", o], &zero);
    let input = LogReader::open(&scene).unwrap();
    let output = LogReader::open(&out).unwrap();
    let truth: Vec<ImageTruth> = records(&input, "/scene/image_truth");
    assert!(!truth.is_empty());
    let detections: Vec<Detection> = records(&output, "/scene/detections");
    let mut want: Vec<_> = truth
        .iter()
        .map(|t| truth_key(t.t_ns, t.frame, &t.camera_id, &t.box_in_image))
        .collect();
    let mut got: Vec<_> = detections
        .iter()
        .map(|d| truth_key(d.t_ns, d.frame, &d.camera_id, &d.box_in_image))
        .collect();
    want.sort();
    got.sort();
    assert_eq!(got, want);
    assert!(detections
        .iter()
        .all(|d| d.class.as_deref() == Some("human") && d.hsv_histogram.is_empty() && d.track_id.is_none()));
    // Every other channel is copied with its count.
    let counts = |r: &LogReader| -> BTreeMap<String, u64> {
        r.verify()
            .unwrap()
            .into_iter()
            .filter(|s| s.channel.topic != "/scene/detections")
            .map(|s| (s.channel.topic.clone(), s.count))
            .collect()
    };
    assert_eq!(counts(&output), counts(&input));

    // With imperfections: the same bytes twice, and a different seed differs.
    let noisy = |name: &str, seed: &str| {
        let p = dir.path().join(name);
        run(
            &[
                "-q",
                "synth",
                "detections",
                scene.to_str().unwrap(),
                "-o",
                p.to_str().unwrap(),
            ],
            &[
                "--miss-rate",
                "0.2",
                "--box-noise-px",
                "3",
                "--false-alarms-per-frame",
                "0.5",
                "--seed",
                seed,
            ],
        );
        std::fs::read(p).unwrap()
    };
    let (a, b, c) = (noisy("a.mcap", "4"), noisy("b.mcap", "4"), noisy("c.mcap", "5"));
    assert_eq!(a, b);
    assert_ne!(a, c);
}

#[test]
fn bad_detector_parameters_are_refused_without_output() {
    let scene = root().join("fixtures/golden/plaza-scene.mcap");
    let dir = scratch();
    let out = dir.path().join("bad.mcap");
    let o = argus([
        "synth",
        "detections",
        scene.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--miss-rate",
        "1.5",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(crate::support::stderr(&o).contains("miss_rate must be in [0, 1], got 1.5"));
    assert!(!out.exists());

    // A scene without ground-truth boxes has nothing to detect: an error naming the file and the topic.
    let smoke = dir.path().join("smoke.mcap");
    crate::support::smoke(&smoke);
    let o = argus([
        "synth",
        "detections",
        smoke.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let e = crate::support::stderr(&o);
    assert!(
        e.contains("smoke.mcap: topic /scene/image_truth has no argus.ImageTruth records"),
        "{e}"
    );
    assert!(!out.exists());
}

/// Camera pairs whose ground truth shares at least one identity.
fn pairs_sharing_identities(scene: &Path) -> BTreeSet<String> {
    let reader = LogReader::open(scene).unwrap();
    let truth: Vec<ImageTruth> = records(&reader, "/scene/image_truth");
    let mut ids: BTreeMap<String, BTreeSet<u64>> = BTreeMap::new();
    for t in &truth {
        ids.entry(t.camera_id.clone()).or_default().insert(t.target_id);
    }
    let cameras: Vec<&String> = ids.keys().collect();
    let mut pairs = BTreeSet::new();
    for (i, a) in cameras.iter().enumerate() {
        for b in &cameras[i + 1..] {
            if !ids[*a].is_disjoint(&ids[*b]) {
                pairs.insert(format!("{a}-{b}"));
            }
        }
    }
    pairs
}

#[test]
fn wildtrack_cross_camera_chain_finds_overlap_links_and_identities() {
    let Some(dir) = data("wildtrack") else { return };
    let work = scratch();
    let p = |name: &str| work.path().join(name).to_str().unwrap().to_string();
    let (scene, detected, tracklets, scores, trajectories) = (
        p("scene.mcap"),
        p("detected.mcap"),
        p("tracklets.mcap"),
        p("scores.mcap"),
        p("trajectories.mcap"),
    );
    run(
        &[
            "-q",
            "ingest",
            "wildtrack",
            "--dir",
            dir.to_str().unwrap(),
            "-o",
            &scene,
        ],
        &[],
    );
    run(&["-q", "synth", "detections", &scene, "-o", &detected], DETECTOR);
    run(&["-q", "tracklets", &detected, "-o", &tracklets], TRACKLETS);
    run(&["-q", "score", &tracklets, "--scene", &detected, "-o", &scores], SCORE);
    // `score --learn` cuts the paths it holds but reads the tracklets of these overlapping views whole (their
    // overlap candidates compare paths): its models are the single run's.
    let model = p("model.mcap");
    run(
        &["-q", "score", &tracklets, "--scene", &detected, "--learn", "-o", &model],
        SCORE,
    );
    let models = |file: &str| -> Vec<String> {
        let o = run(&["cat", file, "-t", "/score/models/*"], &[]);
        stdout(&o)
            .lines()
            .filter(|l| !l.contains("\"topic\":\"/score/models/summary\""))
            .map(str::to_string)
            .collect()
    };
    let learned = models(&model);
    assert!(learned.len() > 10, "{} model records", learned.len());
    assert!(
        learned == models(&scores),
        "the model file's models differ from the single run's"
    );
    // Learned in 3 blocks of views and reduced (every view overlaps another: the reduce reads them all
    // whole): the single learn's model file, byte for byte.
    let mut reduce = vec![
        "-q",
        "score",
        &tracklets,
        "--scene",
        &detected,
        "--learn",
        "--from-shards",
    ];
    let parts: Vec<String> = (0..3).map(|k| p(&format!("learn-{k}.mcap"))).collect();
    for (k, part) in parts.iter().enumerate() {
        let k = k.to_string();
        let block = [
            "-q", "score", &tracklets, "--scene", &detected, "--learn", "--shards", "3", "--shard", &k,
        ];
        run(&[&block[..], &["-o", part]].concat(), SCORE);
        reduce.push(part);
    }
    let from_blocks = p("model-from-blocks.mcap");
    run(&[&reduce[..], &["-o", &from_blocks]].concat(), SCORE);
    assert!(
        std::fs::read(&model).unwrap() == std::fs::read(&from_blocks).unwrap(),
        "the model file learned in blocks differs from the single learn's"
    );
    run(&["-q", "associate", &scores, "-o", &trajectories], &[]);

    // Score found overlap candidates, and says that colour is neutral and that nothing was trained.
    let reader = LogReader::open(Path::new(&scores)).unwrap();
    let summary: Vec<argus::score::ScoreSummary> = records(&reader, "/score/summary");
    let overlap = summary[0].links_by_kind.get("overlap").copied().unwrap_or(0);
    assert!(overlap > 10_000, "{overlap} overlap candidates");
    let provenance = reader.provenance().unwrap().unwrap();
    let codes: BTreeSet<&str> = provenance.diagnostics.iter().map(|d| d.code.as_str()).collect();
    assert!(codes.contains("colour_factor_neutral"), "{codes:?}");
    assert!(codes.contains("training_set_empty"), "{codes:?}");
    assert!(
        !codes.contains("colour_transfer_fallback"),
        "no colour to fall back from: {codes:?}"
    );
    let links: Vec<argus::score::LinkScore> = records(&reader, "/score/links");
    assert!(
        links.iter().all(|l| l.terms.colour.is_none()),
        "a colour term without histograms"
    );
    assert!(links
        .iter()
        .any(|l| l.kind == argus::score::LinkKind::Overlap && l.from_camera_id != l.to_camera_id));

    let o = run(
        &[
            "eval",
            "trajectories",
            &trajectories,
            "--tracklets",
            &tracklets,
            "--scene",
            &detected,
            "--json",
        ],
        &[],
    );
    let json: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let overall = &json["pairs"]["OVERALL"];
    let recall = overall["recall"].as_f64().unwrap();
    let f = overall["f_measure"].as_f64().unwrap();
    let idf1 = json["multi_camera"]["idf1"].as_f64().unwrap();
    // Measured with these parameters: recall 0.558, F 0.467, multi-camera IDF1 0.414 (docs/evaluation.md).
    assert!(recall > 0.50, "cross-camera recall {recall}");
    assert!(f > 0.40, "cross-camera F-measure {f}");
    assert!(idf1 > 0.35, "multi-camera IDF1 {idf1}");
    let precision = overall["precision"].as_f64().unwrap();
    let same_target = overall["same_target_precision"].as_f64().unwrap();
    assert!(
        same_target >= precision,
        "every correct link joins one target: {same_target} < {precision}"
    );
    let table: BTreeSet<String> = json["pairs"].as_object().unwrap().keys().cloned().collect();
    let sharing = pairs_sharing_identities(Path::new(&detected));
    assert_eq!(sharing.len(), 21, "WILDTRACK's 7 views all share people: {sharing:?}");
    let missing: Vec<&String> = sharing.difference(&table).collect();
    assert!(
        missing.is_empty(),
        "camera pairs sharing identities missing from the table: {missing:?}"
    );
    for camera in ["CVLab1", "CVLab2", "CVLab3", "CVLab4", "IDIAP1", "IDIAP2", "IDIAP3"] {
        let c = &json["cameras"][camera];
        for key in [
            "mostly_tracked",
            "partially_tracked",
            "mostly_lost",
            "num_fragmentations",
        ] {
            assert!(c[key].is_u64(), "{camera}: {key} = {}", c[key]);
        }
    }
}
