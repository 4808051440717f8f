//! `argus eval`: py-motmetrics' figures on the TUD sequences and the MOT15 devkit pairs, the metric
//! definitions on hand-made sequences, and the command's outputs and errors.

use crate::support::{argus, data, kept_outputs, ok, records, root, scratch, stderr, stdout};
use argus::eval::{self, Counts, Frame};
use argus::scene::BoxPx;
use std::collections::BTreeMap;
use std::path::Path;

/// py-motmetrics 1.4.0 on TUD (../shared/data/motmetrics-tud/EXPECTED.txt, table 1), in its column order:
/// idf1 idp idr recall precision num_unique_objects mostly_tracked partially_tracked mostly_lost
/// num_false_positives num_misses num_switches num_fragmentations mota motp.
const TUD_EXPECTED: [(&str, &str); 3] = [
    (
        "TUD-Campus",
        "0.557659 0.729730 0.451253 0.582173 0.941441  8 1  6 1 13 150  7  7 0.526462 0.277201",
    ),
    (
        "TUD-Stadtmitte",
        "0.644619 0.819760 0.531142 0.608997 0.939920 10 5  4 1 45 452  7  6 0.564014 0.345904",
    ),
    (
        "OVERALL",
        "0.624296 0.799176 0.512211 0.602640 0.940268 18 6 10 2 58 602 14 13 0.555116 0.330177",
    ),
];

const KEYS: [&str; 15] = [
    "idf1",
    "idp",
    "idr",
    "recall",
    "precision",
    "num_unique_objects",
    "mostly_tracked",
    "partially_tracked",
    "mostly_lost",
    "num_false_positives",
    "num_misses",
    "num_switches",
    "num_fragmentations",
    "mota",
    "motp",
];

/// Runs `argus eval mot --json` on (name, gt, res) triples and returns the parsed object.
fn eval_json(pairs: &[(&str, &Path, &Path)]) -> serde_json::Value {
    let mut args: Vec<std::ffi::OsString> = vec!["eval".into(), "mot".into(), "--json".into()];
    for (name, gt, res) in pairs {
        args.extend([
            "--name".into(),
            (*name).into(),
            "--gt".into(),
            gt.into(),
            "--res".into(),
            res.into(),
        ]);
    }
    let out = argus(&args);
    ok(&out);
    one_json_line(&stdout(&out))
}

/// `--json` output is JSON Lines: here one object, on one line.
fn one_json_line(text: &str) -> serde_json::Value {
    assert_eq!(
        text.lines().count(),
        1,
        "--json prints one object per line, not indented: {text}"
    );
    serde_json::from_str(text).expect("--json prints JSON")
}

/// Each value printed as py-motmetrics prints it (six decimals for ratios) against the expected line.
#[track_caller]
fn check_row(got: &serde_json::Value, name: &str, expected: &str) {
    let row = &got[name];
    let keys: Vec<&str> = row
        .as_object()
        .expect("a row is an object")
        .keys()
        .map(String::as_str)
        .collect();
    let mut want_keys = KEYS.to_vec();
    want_keys.extend(argus::eval::hota::NAMES);
    want_keys.sort_unstable();
    assert_eq!(
        keys, want_keys,
        "{name}: exactly py-motmetrics' keys and TrackEval's HOTA names"
    );
    let shown: Vec<String> = KEYS
        .iter()
        .map(|k| match &row[*k] {
            serde_json::Value::Number(n) if n.is_u64() => n.to_string(),
            v => format!("{:.6}", v.as_f64().expect("a number")),
        })
        .collect();
    let want: Vec<&str> = expected.split_whitespace().collect();
    assert_eq!(shown, want, "{name}");
}

#[test]
fn tud_sequences_reproduce_py_motmetrics() {
    let Some(dir) = data("motmetrics-tud") else { return };
    let campus = (dir.join("TUD-Campus/gt.txt"), dir.join("TUD-Campus/test.txt"));
    let stadt = (dir.join("TUD-Stadtmitte/gt.txt"), dir.join("TUD-Stadtmitte/test.txt"));
    let got = eval_json(&[
        ("TUD-Campus", &campus.0, &campus.1),
        ("TUD-Stadtmitte", &stadt.0, &stadt.1),
    ]);
    for (name, expected) in TUD_EXPECTED {
        check_row(&got, name, expected);
    }
}

#[test]
fn mot15_devkit_results_reproduce_py_motmetrics_and_the_devkit() {
    let (Some(tud), Some(devkit)) = (data("motmetrics-tud"), data("motchallenge-devkit-mot15")) else {
        return;
    };
    let campus = (tud.join("TUD-Campus/gt.txt"), devkit.join("res_CEM/TUD-Campus.txt"));
    let stadt = (
        tud.join("TUD-Stadtmitte/gt.txt"),
        devkit.join("res_CEM/TUD-Stadtmitte.txt"),
    );
    let got = eval_json(&[
        ("TUD-Campus", &campus.0, &campus.1),
        ("TUD-Stadtmitte", &stadt.0, &stadt.1),
    ]);
    // EXPECTED.txt (3): the CEM files encode the same boxes as test.txt.
    for (name, expected) in TUD_EXPECTED {
        check_row(&got, name, expected);
    }
    // The devkit's own figures (motchallenge-devkit-mot15/EXPECTED.txt A): Rcll Prcn MOTA MOTP, percent.
    for (name, want) in [
        ("TUD-Stadtmitte", ["60.9", "94.0", "56.4", "65.4"]),
        ("TUD-Campus", ["58.2", "94.1", "52.6", "72.3"]),
    ] {
        let r = &got[name];
        let f = |k: &str| r[k].as_f64().expect("a number");
        let shown = [
            format!("{:.1}", 100.0 * f("recall")),
            format!("{:.1}", 100.0 * f("precision")),
            format!("{:.1}", 100.0 * f("mota")),
            format!("{:.1}", 100.0 * (1.0 - f("motp"))),
        ];
        assert_eq!(shown, want, "{name}");
    }
}

/// py-motmetrics 1.4.0 on the DukeMTMC demo pair (computed by tools/motmetrics_referee.py's setup; the devkit
/// gives no figures for this ground truth), same columns as [`TUD_EXPECTED`].
const PETS_EXPECTED: &str = "0.594639 0.559973 0.633881 0.922377 0.814831 23 22  1 0 829 307 24 30 0.706700 0.273620";

#[test]
fn pets09_demo_pair_reproduces_py_motmetrics() {
    let Some(dir) = data("motchallenge-devkit-mot15/pets09-s2l1-idmeasures-demo") else {
        return;
    };
    // The ground truth is space separated, the results comma separated.
    let (gt, res) = (dir.join("PETS09-S2L1_gt.txt"), dir.join("PETS09-S2L1_res.txt"));
    let got = eval_json(&[("PETS09-S2L1", &gt, &res)]);
    check_row(&got, "PETS09-S2L1", PETS_EXPECTED);
    check_row(&got, "OVERALL", PETS_EXPECTED);
}

/// TrackEval (PyPI trackeval 1.3.0, MotChallenge2DBox, BENCHMARK MOT15, HOTA) on the MOT15 devkit pairs, as
/// tools/trackeval_referee.py runs it, to 12 decimals, in the order of `argus::eval::hota::NAMES`.
const HOTA_EXPECTED: [(&str, [f64; 8]); 4] = [
    (
        "PETS09-S2L1",
        [
            0.447804506189,
            0.554122167585,
            0.365913094731,
            0.690398562779,
            0.609900896982,
            0.499698712537,
            0.598654249935,
            0.769944760688,
        ],
    ),
    (
        "TUD-Campus",
        [
            0.391397437845,
            0.418047030143,
            0.369120681208,
            0.441577481308,
            0.714082503556,
            0.383224913943,
            0.754049776587,
            0.770052227022,
        ],
    ),
    (
        "TUD-Stadtmitte",
        [
            0.397849016993,
            0.392267572369,
            0.408840751811,
            0.413130577308,
            0.637622092615,
            0.449219009263,
            0.631203323676,
            0.737521177178,
        ],
    ),
    (
        "OVERALL",
        [
            0.436954107576,
            0.51492174929,
            0.375531712345,
            0.615471952276,
            0.61795733828,
            0.492067236179,
            0.616007548529,
            0.762134006266,
        ],
    ),
];

#[test]
fn hota_of_the_mot15_pairs_equals_trackeval() {
    let (Some(tud), Some(devkit)) = (data("motmetrics-tud"), data("motchallenge-devkit-mot15")) else {
        return;
    };
    let pets = devkit.join("pets09-s2l1-idmeasures-demo");
    let files = [
        (
            "PETS09-S2L1",
            pets.join("PETS09-S2L1_gt.txt"),
            pets.join("PETS09-S2L1_res.txt"),
        ),
        (
            "TUD-Campus",
            tud.join("TUD-Campus/gt.txt"),
            devkit.join("res_CEM/TUD-Campus.txt"),
        ),
        (
            "TUD-Stadtmitte",
            tud.join("TUD-Stadtmitte/gt.txt"),
            devkit.join("res_CEM/TUD-Stadtmitte.txt"),
        ),
    ];
    let pairs: Vec<(&str, &Path, &Path)> = files.iter().map(|(n, g, r)| (*n, g.as_path(), r.as_path())).collect();
    let got = eval_json(&pairs);
    for (name, want) in HOTA_EXPECTED {
        for (field, w) in argus::eval::hota::NAMES.iter().zip(want) {
            let v = got[name][field].as_f64().expect("a number");
            assert!((v - w).abs() < 1e-11, "{name} {field}: argus {v}, TrackEval {w}");
        }
    }
}

/// Reads a MOTChallenge pair through the library (no binary) and evaluates it with IoU at 0.5.
fn counts_of(gt: &Path, res: &Path) -> Counts {
    use argus::ingest::mot::{parse_ground_truth, parse_results, MotParams};
    let mut p = argus::log::Provenance::new("test", &serde_json::json!({}));
    let params = MotParams::default();
    let text = |path: &Path| std::fs::read_to_string(path).expect("readable");
    let truth = parse_ground_truth("gt", &text(gt), &params, &mut p).expect("parses");
    let results = parse_results("res", &text(res), &params, &mut p).expect("parses");
    let frames = eval::frames_from(
        truth.into_iter().map(|t| (t.frame, t.target_id, t.box_in_image)),
        results
            .into_iter()
            .map(|d| (d.frame, d.track_id.expect("tracks"), d.box_in_image)),
    );
    eval::evaluate_boxes(&frames, 0.5).expect("valid")
}

#[test]
fn transfers_ascends_and_migrations_match_py_motmetrics_extra_columns() {
    let (Some(tud), Some(pets)) = (
        data("motmetrics-tud"),
        data("motchallenge-devkit-mot15/pets09-s2l1-idmeasures-demo"),
    ) else {
        return;
    };
    let campus = counts_of(&tud.join("TUD-Campus/gt.txt"), &tud.join("TUD-Campus/test.txt"));
    let stadt = counts_of(&tud.join("TUD-Stadtmitte/gt.txt"), &tud.join("TUD-Stadtmitte/test.txt"));
    let pets = counts_of(&pets.join("PETS09-S2L1_gt.txt"), &pets.join("PETS09-S2L1_res.txt"));
    let extra = |c: &Counts| (c.num_transfer, c.num_ascend, c.num_migrate);
    // EXPECTED.txt: Campus 2/7/2, Stadtmitte 5/4/2, overall 7/11/4; PETS from py-motmetrics: 10/19/5.
    assert_eq!(extra(&campus), (2, 7, 2));
    assert_eq!(extra(&stadt), (5, 4, 2));
    assert_eq!(extra(&Counts::overall(&[campus, stadt])), (7, 11, 4));
    assert_eq!(extra(&pets), (10, 19, 5));
}

fn b(left_px: f64, top_px: f64) -> BoxPx {
    BoxPx {
        left_px,
        top_px,
        width_px: 10.0,
        height_px: 10.0,
    }
}

type Rows = Vec<(u64, u64, BoxPx)>;

/// Evaluates hand-made rows `(frame, id, box)` with IoU matching at 0.5 and compares selected counts.
#[track_caller]
fn check(truth: Rows, hypotheses: Rows, expected: &[(&str, f64)]) {
    let frames = eval::frames_from(truth, hypotheses);
    let counts = eval::evaluate_boxes(&frames, 0.5).expect("valid frames");
    let m = counts.metrics();
    for (k, want) in expected {
        let got = match *k {
            "idf1" => m.idf1,
            "recall" => m.recall,
            "precision" => m.precision,
            "mota" => m.mota,
            "motp" => m.motp,
            "num_matches" => counts.num_matches as f64,
            "num_switches" => counts.num_switches as f64,
            "num_misses" => counts.num_misses as f64,
            "num_false_positives" => counts.num_false_positives as f64,
            "num_fragmentations" => counts.num_fragmentations as f64,
            "mostly_tracked" => counts.mostly_tracked as f64,
            "partially_tracked" => counts.partially_tracked as f64,
            "mostly_lost" => counts.mostly_lost as f64,
            "idtp" => counts.idtp as f64,
            other => panic!("no metric {other} in this check"),
        };
        assert!(got == *want || (got.is_nan() && want.is_nan()), "{k}: {got} != {want}");
    }
}

#[test]
fn a_switch_and_a_fragmentation() {
    // Object 1 is tracked by hypothesis 10, lost for a frame, then picked up by hypothesis 11.
    let truth = (1..=4).map(|f| (f, 1, b(0.0, 0.0))).collect();
    let hyps = vec![(1, 10, b(1.0, 0.0)), (2, 10, b(1.0, 0.0)), (4, 11, b(0.0, 1.0))];
    check(
        truth,
        hyps,
        &[
            ("num_matches", 2.0),
            ("num_switches", 1.0),
            ("num_misses", 1.0),
            ("num_false_positives", 0.0),
            ("num_fragmentations", 1.0),
            ("mostly_tracked", 0.0),
            ("partially_tracked", 1.0),
            ("mota", 0.5),
            // Global identity matching keeps 10 (two frames) for object 1: IDTP 2 of 4 objects, 3 hypotheses.
            ("idtp", 2.0),
            ("idf1", 4.0 / 7.0),
        ],
    );
}

#[test]
fn a_previous_correspondence_beats_a_closer_newcomer() {
    // Frame 2: hypothesis 11 overlaps object 1 better than 10 does, but 10 is still within the threshold.
    let truth = vec![(1, 1, b(0.0, 0.0)), (2, 1, b(0.0, 0.0))];
    let hyps = vec![(1, 10, b(0.0, 0.0)), (2, 10, b(2.0, 0.0)), (2, 11, b(0.0, 0.0))];
    check(
        truth,
        hyps,
        &[
            ("num_switches", 0.0),
            ("num_matches", 2.0),
            ("num_false_positives", 1.0),
        ],
    );
}

#[test]
fn the_assignment_maximises_the_number_of_pairs_before_their_distance() {
    // Object 1 is closest to hypothesis 10, but taking it leaves object 2 without a partner.
    let truth = vec![(1, 1, b(0.0, 0.0)), (1, 2, b(4.0, 0.0))];
    let hyps = vec![(1, 10, b(1.0, 0.0)), (1, 11, b(-2.0, 0.0))];
    check(truth, hyps, &[("num_matches", 2.0), ("num_misses", 0.0)]);
}

#[test]
fn coverage_thresholds_are_inclusive_at_80_and_20_percent() {
    // Object 1 tracked 4 of 5 frames (80 %: mostly tracked), object 2 1 of 5 (20 %: partially tracked).
    let mut truth = Vec::new();
    let mut hyps = Vec::new();
    for f in 1..=5 {
        truth.push((f, 1, b(0.0, 0.0)));
        truth.push((f, 2, b(100.0, 0.0)));
        if f <= 4 {
            hyps.push((f, 10, b(0.0, 0.0)));
        }
        if f == 1 {
            hyps.push((f, 20, b(100.0, 0.0)));
        }
    }
    check(
        truth,
        hyps,
        &[
            ("mostly_tracked", 1.0),
            ("partially_tracked", 1.0),
            ("mostly_lost", 0.0),
            ("num_fragmentations", 0.0),
        ],
    );
}

#[test]
fn empty_sides_give_py_motmetrics_edge_values() {
    // No hypotheses: everything missed, precision and MOTP undefined (0/0).
    check(
        vec![(1, 1, b(0.0, 0.0))],
        vec![],
        &[
            ("recall", 0.0),
            ("precision", f64::NAN),
            ("motp", f64::NAN),
            ("mota", 0.0),
            ("mostly_lost", 1.0),
            ("idf1", 0.0),
        ],
    );
    // No ground truth: MOTA is 1 − 1/0 = −∞.
    check(
        vec![],
        vec![(1, 10, b(0.0, 0.0))],
        &[
            ("num_false_positives", 1.0),
            ("mota", f64::NEG_INFINITY),
            ("recall", f64::NAN),
        ],
    );
}

#[test]
fn overall_adds_counts_and_an_empty_part_makes_its_motp_undefined() {
    let frames = eval::frames_from(vec![(1, 1, b(0.0, 0.0))], vec![(1, 10, b(1.0, 0.0))]);
    let one = eval::evaluate_boxes(&frames, 0.5).expect("valid");
    let two = Counts::overall(&[one, one]);
    assert_eq!(two.num_unique_objects, 2);
    assert_eq!(two.metrics().motp, one.metrics().motp);
    let empty = eval::evaluate_boxes(&eval::frames_from(vec![(1, 1, b(0.0, 0.0))], vec![]), 0.5).expect("valid");
    assert!(Counts::overall(&[one, empty]).metrics().motp.is_nan());
}

#[test]
fn ground_plane_matching_uses_metres() {
    let frame = |f, x: f64| Frame {
        frame: f,
        truth: vec![(1, [0.0, 0.0])],
        hypotheses: vec![(7, [x, 0.0])],
    };
    let counts = eval::evaluate_ground(&[frame(1, 0.5), frame(2, 1.5)], 1.0).expect("valid");
    assert_eq!(
        (counts.num_matches, counts.num_misses, counts.num_false_positives),
        (1, 1, 1)
    );
    assert_eq!(counts.metrics().motp, 0.5);
}

#[test]
fn duplicate_ids_and_unordered_frames_are_refused() {
    let dup = Frame {
        frame: 3,
        truth: vec![(1, b(0.0, 0.0)), (1, b(5.0, 0.0))],
        hypotheses: vec![],
    };
    let e = eval::evaluate_boxes(&[dup], 0.5).unwrap_err();
    assert_eq!(e.to_string(), "frame 3 has ground-truth id 1 twice");
    let f = |frame| Frame {
        frame,
        truth: vec![],
        hypotheses: vec![(1, b(0.0, 0.0))],
    };
    let e = eval::evaluate_boxes(&[f(2), f(2)], 0.5).unwrap_err();
    assert_eq!(e.to_string(), "frame 2 comes after frame 2: frames must increase");
}

#[test]
fn eval_mot_writes_a_table_metrics_mcap_and_a_report() {
    let dir = scratch();
    let gt = dir.path().join("seq/gt.txt");
    std::fs::create_dir_all(gt.parent().expect("a parent")).expect("mkdir");
    std::fs::write(&gt, "1,1,1,1,10,10,1,-1,-1,-1\n2,1,1,1,10,10,1,-1,-1,-1\n").expect("write");
    let res = dir.path().join("res.txt");
    std::fs::write(&res, "1,5,1,1,10,10,-1,-1,-1,-1\n").expect("write");
    // Kept for the referees (the official MCAP reader reads every file there).
    let out = kept_outputs().join("eval-mot-metrics.mcap");
    let report = dir.path().join("report");
    let o = argus([
        "eval".as_ref(),
        "mot".as_ref(),
        "--gt".as_ref(),
        gt.as_os_str(),
        "--res".as_ref(),
        res.as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
        "--report".as_ref(),
        report.as_os_str(),
    ]);
    ok(&o);
    let table = stdout(&o);
    let lines: Vec<&str> = table.lines().collect();
    assert!(lines[0].contains("IDF1") && lines[0].contains("MOTA"), "{table}");
    assert!(lines[1].starts_with("seq ") && lines[1].contains("50.0%"), "{table}");
    assert!(lines[2].starts_with("OVERALL"), "{table}");
    for file in ["metrics.json", "metrics.md", "metrics.svg"] {
        assert!(report.join(file).is_file(), "{file}");
    }
    let reader = argus::log::LogReader::open(&out).expect("metrics.mcap opens");
    let records = reader
        .read_all::<argus::eval::MetricsRecord>("/metrics")
        .expect("reads");
    assert_eq!(
        records.len(),
        8,
        "four groups (CLEAR-MOT, identity, coverage, HOTA) for seq and OVERALL"
    );
}

#[test]
fn eval_mot_refuses_unpaired_files_and_detections_without_tracks() {
    let dir = scratch();
    let gt = dir.path().join("gt.txt");
    std::fs::write(&gt, "1,1,1,1,10,10,1,-1,-1,-1\n").expect("write");
    let o = argus([
        "eval".as_ref(),
        "mot".as_ref(),
        "--gt".as_ref(),
        gt.as_os_str(),
        "--gt".as_ref(),
        gt.as_os_str(),
        "--res".as_ref(),
        gt.as_os_str(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("2 --gt and 1 --res given"), "{}", stderr(&o));
    let res = dir.path().join("det.txt");
    std::fs::write(&res, "1,-1,1,1,10,10,0.9,-1,-1,-1\n").expect("write");
    let o = argus([
        "eval".as_ref(),
        "mot".as_ref(),
        "--gt".as_ref(),
        gt.as_os_str(),
        "--res".as_ref(),
        res.as_os_str(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("det.txt:1: id: \"-1\": expected a track id ≥ 0 (-1 is a detection without a track id"),
        "{}",
        stderr(&o)
    );
}

// ---- argus eval tracklets / trajectories on the town fixture ----

const TOWN_SCENE: &str = "fixtures/golden/town-scene.mcap";
const TOWN_TRACKLETS: &str = "fixtures/golden/town-tracklets.mcap";

fn run_json(args: &[&std::ffi::OsStr]) -> serde_json::Value {
    let mut all: Vec<&std::ffi::OsStr> = vec!["-q".as_ref(), "eval".as_ref()];
    all.extend_from_slice(args);
    let out = argus(&all);
    ok(&out);
    one_json_line(&stdout(&out))
}

/// Each tracklet's target, found without argus's matching: its detections looked up in the scene by
/// (camera, time, box), their track ids mapped to global ids through /scene/identities, the majority taken.
fn tracklet_targets(scene: &Path, tracklets: &[argus::tracklets::Tracklet]) -> BTreeMap<String, u64> {
    use argus::scene::traffic::CrossCameraIdentity;
    use argus::scene::Detection;
    let reader = argus::log::LogReader::open(scene).unwrap();
    let identities: Vec<CrossCameraIdentity> = records(&reader, "/scene/identities");
    let global: BTreeMap<(String, u64), u64> = identities
        .into_iter()
        .map(|i| ((i.camera_id, i.track_id), i.global_id))
        .collect();
    let detections: Vec<Detection> = records(&reader, "/scene/detections");
    let key = |c: &str, t: u64, b: &BoxPx| (c.to_string(), t, b.left_px.to_bits(), b.top_px.to_bits());
    let target: BTreeMap<_, u64> = detections
        .iter()
        .filter_map(|d| {
            let g = global.get(&(d.camera_id.clone(), d.track_id?))?;
            Some((key(&d.camera_id, d.t_ns, &d.box_in_image), *g))
        })
        .collect();
    let mut out = BTreeMap::new();
    for t in tracklets {
        let mut votes: BTreeMap<u64, u64> = BTreeMap::new();
        for p in &t.path {
            if let Some(g) = target.get(&key(&t.camera_id, p.t_ns, &p.box_in_image)) {
                *votes.entry(*g).or_default() += 1;
            }
        }
        if let Some((g, _)) = votes.into_iter().max_by_key(|&(g, n)| (n, std::cmp::Reverse(g))) {
            out.insert(t.tracklet_id.clone(), g);
        }
    }
    out
}

/// Trajectories from groups of tracklets (each group in time order), numbered as the association numbers them.
fn trajectories_of(groups: Vec<Vec<&argus::tracklets::Tracklet>>) -> Vec<argus::associate::Trajectory> {
    let mut groups: Vec<Vec<&argus::tracklets::Tracklet>> = groups
        .into_iter()
        .map(|mut g| {
            g.sort_by(|a, b| (a.start_ns, &a.tracklet_id).cmp(&(b.start_ns, &b.tracklet_id)));
            g
        })
        .collect();
    groups.sort_by(|a, b| (a[0].start_ns, &a[0].tracklet_id).cmp(&(b[0].start_ns, &b[0].tracklet_id)));
    groups
        .into_iter()
        .enumerate()
        .map(|(k, g)| argus::associate::Trajectory {
            trajectory_id: k as u64,
            tracklet_ids: g.iter().map(|t| t.tracklet_id.clone()).collect(),
            camera_ids: g.iter().map(|t| t.camera_id.clone()).collect(),
            start_ns: g[0].start_ns,
            end_ns: g.iter().map(|t| t.end_ns).max().unwrap(),
            links: Vec::new(),
            cost: 0.0,
        })
        .collect()
}

fn write_trajectories(path: &Path, trajectories: &[argus::associate::Trajectory]) {
    let mut w = argus::log::LogWriter::create(path).unwrap();
    let mut channel = w.channel::<argus::associate::Trajectory>("/trajectories").unwrap();
    for t in trajectories {
        w.write(&mut channel, t.start_ns, t).unwrap();
    }
    w.finish(&argus::log::Provenance::new("test oracle", &())).unwrap();
}

#[test]
fn eval_tracklets_on_the_town_fixture() {
    let (scene, tracklets) = (root().join(TOWN_SCENE), root().join(TOWN_TRACKLETS));
    let kept = kept_outputs().join("eval-tracklets-town");
    let _ = std::fs::remove_dir_all(&kept);
    let dir = scratch();
    let (m1, m2) = (dir.path().join("m1.mcap"), dir.path().join("m2.mcap"));
    let report = dir.path().join("report");
    let got = run_json(&[
        "tracklets".as_ref(),
        tracklets.as_os_str(),
        "--scene".as_ref(),
        scene.as_os_str(),
        "--json".as_ref(),
        "-o".as_ref(),
        m1.as_os_str(),
        "--report".as_ref(),
        report.as_os_str(),
        "--export-mot".as_ref(),
        kept.join("mot").as_os_str(),
    ]);
    std::fs::write(kept.join("metrics.json"), serde_json::to_string_pretty(&got).unwrap()).unwrap();

    // The truth is every labelled detection, each in some tracklet: recall is 1 and nothing is missed.
    let reader = argus::log::LogReader::open(&scene).unwrap();
    let cameras: Vec<argus::scene::Camera> = records(&reader, "/scene/cameras");
    for matching in ["iou", "ground"] {
        let rows = got[matching].as_object().expect("one object per matching");
        let mut names: Vec<&str> = rows.keys().map(String::as_str).collect();
        names.sort_unstable();
        let mut want: Vec<&str> = cameras
            .iter()
            .map(|c| c.camera_id.as_str())
            .chain(["OVERALL"])
            .collect();
        want.sort_unstable();
        assert_eq!(names, want, "{matching}");
        for (name, row) in rows {
            let mut keys: Vec<&str> = row.as_object().unwrap().keys().map(String::as_str).collect();
            keys.sort_unstable();
            let mut want_keys = KEYS.to_vec();
            if matching == "iou" {
                // HOTA beside py-motmetrics' metrics; every true box is found, at every localisation threshold.
                want_keys.extend(argus::eval::hota::NAMES);
                assert_eq!(row["DetRe"], 1.0, "{name}");
            }
            want_keys.sort_unstable();
            assert_eq!(keys, want_keys, "{matching} {name}");
            assert_eq!(row["num_misses"], 0, "{matching} {name}");
            assert_eq!(row["recall"], 1.0, "{matching} {name}");
        }
        let sum: u64 = cameras
            .iter()
            .map(|c| rows[&c.camera_id]["num_false_positives"].as_u64().unwrap())
            .sum();
        assert_eq!(rows["OVERALL"]["num_false_positives"].as_u64(), Some(sum));
    }
    // False positives are exactly the detections of unlabelled tracks that ended up in tracklets.
    let all: Vec<argus::tracklets::Tracklet> = records(&argus::log::LogReader::open(&tracklets).unwrap(), "/tracklets");
    let targets = tracklet_targets(&scene, &all);
    let unlabelled: u64 = all
        .iter()
        .filter(|t| !targets.contains_key(&t.tracklet_id))
        .map(|t| t.path.len() as u64)
        .sum();
    assert!(got["iou"]["OVERALL"]["num_false_positives"].as_u64().unwrap() >= unlabelled);
    assert_eq!(got["tracklets"]["tracklets"].as_u64(), Some(all.len() as u64));
    assert_eq!(got["tracklets"]["labelled"].as_u64(), Some(targets.len() as u64));

    // metrics.mcap: 3 groups per row and matching and HOTA per row, and one identity per tracklet agreeing
    // with ours.
    let r = argus::log::LogReader::open(&m1).unwrap();
    let metrics: Vec<eval::MetricsRecord> = records(&r, "/metrics");
    assert_eq!(metrics.len(), (3 * 2 + 1) * (cameras.len() + 1));
    let truth: Vec<eval::TrackletTruth> = records(&r, "/eval/tracklet_truth");
    assert_eq!(truth.len(), all.len());
    for t in &truth {
        assert_eq!(t.target_id, targets.get(&t.tracklet_id).copied(), "{}", t.tracklet_id);
    }
    // The same bytes on one thread (cameras are evaluated in parallel), and the report's files.
    let o = std::process::Command::new(crate::support::ARGUS)
        .env("RAYON_NUM_THREADS", "1")
        .args([
            "-q".as_ref(),
            "eval".as_ref(),
            "tracklets".as_ref(),
            tracklets.as_os_str(),
        ])
        .args(["--scene".as_ref(), scene.as_os_str(), "-o".as_ref(), m2.as_os_str()])
        .output()
        .unwrap();
    ok(&o);
    assert_eq!(std::fs::read(&m1).unwrap(), std::fs::read(&m2).unwrap());
    for f in [
        "metrics.json",
        "metrics.md",
        "cameras.svg",
        "cameras_ground.svg",
        "coverage_cam_1.svg",
    ] {
        let text = std::fs::read_to_string(report.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
        if f.ends_with(".svg") {
            assert!(text.starts_with("<svg") && text.ends_with("</svg>\n"), "{f}");
        }
    }
    for c in &cameras {
        assert!(kept.join("mot").join(&c.camera_id).join("res.txt").is_file());
    }
}

#[test]
fn eval_trajectories_of_an_oracle_and_of_a_wrong_merge() {
    let (scene, tracklets_path) = (root().join(TOWN_SCENE), root().join(TOWN_TRACKLETS));
    let all: Vec<argus::tracklets::Tracklet> =
        records(&argus::log::LogReader::open(&tracklets_path).unwrap(), "/tracklets");
    let targets = tracklet_targets(&scene, &all);
    let mut by_target: BTreeMap<u64, Vec<&argus::tracklets::Tracklet>> = BTreeMap::new();
    for t in &all {
        if let Some(g) = targets.get(&t.tracklet_id) {
            by_target.entry(*g).or_default().push(t);
        }
    }
    let oracle = trajectories_of(by_target.values().cloned().collect());
    let dir = scratch();
    let path = dir.path().join("oracle.mcap");
    write_trajectories(&path, &oracle);
    let eval_trajectories = |path: &Path| {
        run_json(&[
            "trajectories".as_ref(),
            path.as_os_str(),
            "--tracklets".as_ref(),
            tracklets_path.as_os_str(),
            "--scene".as_ref(),
            scene.as_os_str(),
            "--json".as_ref(),
        ])
    };
    let got = eval_trajectories(&path);
    let overall = &got["pairs"]["OVERALL"];
    let true_links = overall["true_links"].as_u64().unwrap();
    assert!(true_links > 0, "the fixture has vehicles crossing: {got:#}");
    assert_eq!(overall["recall"], 1.0, "{got:#}");
    assert_eq!(overall["precision"], 1.0, "{got:#}");
    assert_eq!(overall["x_frag"], 0);
    assert_eq!(got["multi_camera"]["idf1"], 1.0, "{got:#}");
    assert!(got["pairs"]["cam_1-cam_2"].is_object(), "{got:#}");

    // A wrong merge: one target's trajectory continued by another target's that starts later in another
    // camera adds one wrong cross-camera link and nothing else.
    let mut groups: Vec<Vec<&argus::tracklets::Tracklet>> = by_target.values().cloned().collect();
    groups.sort_by_key(|g| g[0].start_ns);
    let (i, j) = (0..groups.len())
        .flat_map(|i| (0..groups.len()).map(move |j| (i, j)))
        .find(|&(i, j)| {
            let (a, b) = (&groups[i], &groups[j]);
            let end = a.iter().map(|t| t.end_ns).max().unwrap();
            let last = a.iter().max_by_key(|t| t.end_ns).unwrap();
            i != j && b[0].start_ns > end && b[0].camera_id != last.camera_id
        })
        .expect("two targets, one after the other in different cameras");
    let b = groups[j].clone();
    groups[i].extend(b);
    groups.remove(j);
    let merged = trajectories_of(groups);
    let path = dir.path().join("merged.mcap");
    write_trajectories(&path, &merged);
    let got = eval_trajectories(&path);
    // Kept with its MOTChallenge text for tools/motmetrics_referee.py (per-camera and multi-camera metrics),
    // and the trajectories and metrics files for tools/referee.py.
    let kept = kept_outputs().join("eval-trajectories-town-wrong-merge");
    let _ = std::fs::remove_dir_all(&kept);
    std::fs::create_dir_all(&kept).unwrap();
    std::fs::copy(&path, kept.join("trajectories.mcap")).unwrap();
    ok(&argus([
        "-q".as_ref(),
        "eval".as_ref(),
        "trajectories".as_ref(),
        path.as_os_str(),
        "--tracklets".as_ref(),
        tracklets_path.as_os_str(),
        "--scene".as_ref(),
        scene.as_os_str(),
        "--export-mot".as_ref(),
        kept.join("mot").as_os_str(),
        "-o".as_ref(),
        kept.join("metrics.mcap").as_os_str(),
        "--report".as_ref(),
        kept.join("report").as_os_str(),
    ]));
    std::fs::write(kept.join("metrics.json"), serde_json::to_string_pretty(&got).unwrap()).unwrap();
    let r = argus::log::LogReader::open(&kept.join("metrics.mcap")).unwrap();
    let pairs: Vec<eval::MetricsRecord> = records(&r, "/metrics/cross_camera");
    assert_eq!(pairs.last().unwrap().scope, "OVERALL");
    let eval::MetricGroup::CrossCamera { x_ids, .. } = pairs.last().unwrap().metrics else {
        panic!("{:?}", pairs.last())
    };
    assert_eq!(x_ids, 1);
    let o = &got["pairs"]["OVERALL"];
    let correct = overall["correct_links"].as_u64().unwrap();
    assert_eq!(
        o["hypothesis_links"].as_u64(),
        Some(overall["hypothesis_links"].as_u64().unwrap() + 1)
    );
    assert_eq!(o["correct_links"].as_u64(), Some(correct));
    assert_eq!(o["precision"].as_f64(), Some(correct as f64 / (correct + 1) as f64));
    assert_eq!(o["recall"], 1.0);
    assert_eq!(o["x_ids"], 1);
    assert!(got["multi_camera"]["idf1"].as_f64().unwrap() < 1.0);

    // A trajectory naming a tracklet that does not exist is refused with the file named.
    let mut bad = oracle.clone();
    bad[0].tracklet_ids[0] = "cam_9/0/0".into();
    let path = dir.path().join("bad.mcap");
    write_trajectories(&path, &bad);
    let out = argus([
        "eval".as_ref(),
        "trajectories".as_ref(),
        path.as_os_str(),
        "--tracklets".as_ref(),
        tracklets_path.as_os_str(),
        "--scene".as_ref(),
        scene.as_os_str(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    let err = stderr(&out);
    assert!(
        err.contains("bad.mcap") && err.contains("tracklet cam_9/0/0 is not among the tracklets"),
        "{err}"
    );
}

/// A denser generated town than the fixture (identity switches, impure tracklets, false alarms), evaluated
/// and exported for tools/motmetrics_referee.py, which recomputes every metric with py-motmetrics.
#[test]
fn eval_tracklets_of_a_generated_town_for_the_referee() {
    let dir = scratch();
    let (raw, scene, tracklets) = (
        dir.path().join("town"),
        dir.path().join("scene.mcap"),
        dir.path().join("t.mcap"),
    );
    for args in [
        vec![
            "synth",
            "town",
            "--seed",
            "2",
            "--cameras",
            "2",
            "--duration-min",
            "4",
            "--vehicles-per-hour",
            "1200",
        ],
        vec!["ingest", "nocross"],
        vec!["tracklets"],
    ] {
        let mut all: Vec<std::ffi::OsString> = vec!["-q".into()];
        all.extend(args.iter().map(|a| a.into()));
        match args[0] {
            "synth" => all.extend(["--out-dir".into(), raw.clone().into()]),
            "ingest" => all.extend(["--dir".into(), raw.clone().into(), "-o".into(), scene.clone().into()]),
            _ => all.extend([scene.clone().into(), "-o".into(), tracklets.clone().into()]),
        }
        ok(&argus(&all));
    }
    let kept = kept_outputs().join("eval-tracklets-generated-town");
    let _ = std::fs::remove_dir_all(&kept);
    let got = run_json(&[
        "tracklets".as_ref(),
        tracklets.as_os_str(),
        "--scene".as_ref(),
        scene.as_os_str(),
        "--json".as_ref(),
        "--export-mot".as_ref(),
        kept.join("mot").as_os_str(),
    ]);
    std::fs::write(kept.join("metrics.json"), serde_json::to_string_pretty(&got).unwrap()).unwrap();
    let overall = &got["iou"]["OVERALL"];
    assert!(overall["num_switches"].as_u64().unwrap() > 0, "{overall}");
    assert!(overall["num_false_positives"].as_u64().unwrap() > 0, "{overall}");
}

#[test]
fn eval_tracklets_refuses_a_scene_without_ground_truth() {
    let tracklets = root().join(TOWN_TRACKLETS);
    // The smoke scene has cameras and ground positions, but no image boxes and no labelled detections.
    let scene = root().join("fixtures/golden/smoke.mcap");
    let out = argus([
        "eval".as_ref(),
        "tracklets".as_ref(),
        tracklets.as_os_str(),
        "--scene".as_ref(),
        scene.as_os_str(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    let err = stderr(&out);
    assert!(
        err.contains("smoke.mcap: no ground truth: expected argus.ImageTruth on /scene/image_truth"),
        "{err}"
    );
    assert_eq!(err.lines().count(), 1, "{err}");
    let out = argus([
        "eval".as_ref(),
        "tracklets".as_ref(),
        tracklets.as_os_str(),
        "--scene".as_ref(),
        root().join(TOWN_SCENE).as_os_str(),
        "--max-iou-distance".as_ref(),
        "1.5".as_ref(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        stderr(&out).contains("max_iou_distance must lie in [0, 1], got 1.5"),
        "{}",
        stderr(&out)
    );
}

/// `eval tracklets` on a scene with annotated boxes (`ingest mot --gt --results`), its tracklets made from
/// the tracker's results (one per track id), gives py-motmetrics' figures for TUD, as `eval mot` does.
#[test]
fn eval_tracklets_on_tud_reproduces_py_motmetrics() {
    let Some(dir) = data("motmetrics-tud") else { return };
    let work = scratch();
    let mut got = serde_json::Map::new();
    for (name, _) in &TUD_EXPECTED[..2] {
        let scene = work.path().join(format!("{name}.mcap"));
        ok(&argus([
            "-q".as_ref(),
            "ingest".as_ref(),
            "mot".as_ref(),
            "--gt".as_ref(),
            dir.join(name).join("gt.txt").as_os_str(),
            "--results".as_ref(),
            dir.join(name).join("test.txt").as_os_str(),
            "-o".as_ref(),
            scene.as_os_str(),
        ]));
        let reader = argus::log::LogReader::open(&scene).unwrap();
        let detections: Vec<argus::scene::Detection> = records(&reader, "/scene/detections");
        let mut tracks: BTreeMap<u64, Vec<&argus::scene::Detection>> = BTreeMap::new();
        for d in &detections {
            tracks
                .entry(d.track_id.expect("results have track ids"))
                .or_default()
                .push(d);
        }
        let tracklets: Vec<argus::tracklets::Tracklet> = tracks
            .values()
            .map(|ds| {
                let (first, last) = (ds[0], ds[ds.len() - 1]);
                argus::tracklets::Tracklet {
                    tracklet_id: format!("{}/{}/{}", first.camera_id, first.t_ns, first.track_id.unwrap()),
                    camera_id: first.camera_id.clone(),
                    start_ns: first.t_ns,
                    end_ns: last.t_ns,
                    first_frame: first.frame,
                    last_frame: last.frame,
                    enter_area_id: None,
                    exit_area_id: None,
                    start_point_in_world_m: None,
                    end_point_in_world_m: None,
                    path: ds
                        .iter()
                        .map(|d| argus::tracklets::TrackletPoint {
                            t_ns: d.t_ns,
                            frame: d.frame,
                            box_in_image: d.box_in_image,
                            point_in_world_m: None,
                        })
                        .collect(),
                    class_votes: BTreeMap::new(),
                    size_m: None,
                    mean_hsv_histogram: Vec::new(),
                    detection_count: ds.len() as u64,
                    span_frames: last.frame - first.frame + 1,
                    miss_rate: 0.0,
                }
            })
            .collect();
        let path = work.path().join(format!("{name}-tracklets.mcap"));
        let mut w = argus::log::LogWriter::create(&path).unwrap();
        let mut channel = w.channel::<argus::tracklets::Tracklet>("/tracklets").unwrap();
        for t in &tracklets {
            w.write(&mut channel, t.start_ns, t).unwrap();
        }
        w.finish(&argus::log::Provenance::new("test", &())).unwrap();
        let json = run_json(&[
            "tracklets".as_ref(),
            path.as_os_str(),
            "--scene".as_ref(),
            scene.as_os_str(),
            "--json".as_ref(),
        ]);
        assert!(json["ground"].is_null(), "MOTChallenge scenes have no ground positions");
        got.insert(name.to_string(), json["iou"][name].clone());
    }
    let got = serde_json::Value::Object(got);
    for (name, expected) in &TUD_EXPECTED[..2] {
        check_row(&got, name, expected);
    }
}
