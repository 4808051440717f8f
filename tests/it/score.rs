//! `argus score`: the models it learns from a generated town (transit times against the drawn ones), the
//! recall of its candidates against the generator's identities, the separation of true and false links by
//! the log-likelihood ratio (held out: links of vehicles that are not GPS probes, the training set), the two
//! colour normalisations compared, byte-identical output whatever the thread count, and clean failures.

use crate::support::{argus, kept_outputs, ok, records, scratch, stderr};
use argus::log::LogReader;
use argus::scene::traffic::{AreaLink, CrossCameraIdentity, GpsFix, ImageArea, TransitEvent};
use argus::scene::{Camera, Detection};
use argus::score::{
    self, truth, ColourNormalisation, LinkKind, LinkScore, PathFacts, ScoreInput, ScoreParams, Similarity,
    TrackletScore, TransitModel,
};
use argus::tracklets::Tracklet;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// Minutes of the generated town the scoring tests run on (the default town's transits, over 24 minutes,
/// have their own test).
const TOWN_MIN: &str = "12";

struct Scene {
    cameras: Vec<Camera>,
    areas: Vec<ImageArea>,
    links: Vec<AreaLink>,
    transits: Vec<TransitEvent>,
    gps: Vec<GpsFix>,
    identities: Vec<CrossCameraIdentity>,
    detections: Vec<Detection>,
}

impl Scene {
    fn read(path: &Path) -> Scene {
        let r = LogReader::open(path).unwrap();
        Scene {
            cameras: records(&r, "/scene/cameras"),
            areas: records(&r, "/scene/areas"),
            links: records(&r, "/scene/area_links"),
            transits: records(&r, "/scene/transits"),
            gps: records(&r, "/scene/gps"),
            identities: records(&r, "/scene/identities"),
            detections: records(&r, "/scene/detections"),
        }
    }

    fn input<'a>(&'a self, tracklets: &'a [Tracklet]) -> ScoreInput<'a> {
        ScoreInput {
            cameras: &self.cameras,
            tracklets,
            areas: &self.areas,
            area_links: &self.links,
            transits: &self.transits,
            gps: &self.gps,
            identities: &self.identities,
        }
    }
}

/// The generated town, its tracklets and scores (made once per test run by the binary; `ARGUS_SCORE_TOWN`
/// names a folder holding `town-scene.mcap` and `town-tracklets.mcap` to use instead, for iterating).
struct Town {
    _dir: Option<tempfile::TempDir>,
    scene_path: PathBuf,
    tracklets_path: PathBuf,
    scores_path: PathBuf,
    scene: Scene,
    tracklets: Vec<Tracklet>,
    /// Tracklet id → true global id.
    labels: BTreeMap<String, u64>,
    /// The GPS probe vehicles: the training set's vehicles, left out of every held-out measurement.
    probes: BTreeSet<u64>,
}

fn town() -> &'static Town {
    static TOWN: OnceLock<Town> = OnceLock::new();
    TOWN.get_or_init(|| {
        let (dir, base) = match std::env::var_os("ARGUS_SCORE_TOWN") {
            Some(d) => (None, PathBuf::from(d)),
            None => {
                let d = scratch();
                let base = d.path().to_path_buf();
                ok(&argus(
                    [
                        "-q",
                        "synth",
                        "town",
                        "--seed",
                        "1",
                        "--duration-min",
                        TOWN_MIN,
                        "--out-dir",
                    ]
                    .iter()
                    .map(|s| s.as_ref())
                    .chain([base.join("town").as_os_str()]),
                ));
                ok(&argus([
                    "-q".as_ref(),
                    "ingest".as_ref(),
                    "nocross".as_ref(),
                    "--dir".as_ref(),
                    base.join("town").as_os_str(),
                    "-o".as_ref(),
                    base.join("town-scene.mcap").as_os_str(),
                ]));
                ok(&argus([
                    "-q".as_ref(),
                    "tracklets".as_ref(),
                    base.join("town-scene.mcap").as_os_str(),
                    "-o".as_ref(),
                    base.join("town-tracklets.mcap").as_os_str(),
                ]));
                (Some(d), base)
            }
        };
        let scene_path = base.join("town-scene.mcap");
        let tracklets_path = base.join("town-tracklets.mcap");
        let scores_path = kept_outputs().join("score-town.mcap");
        ok(&run_score(&tracklets_path, &scene_path, &scores_path, &[], None));
        let scene = Scene::read(&scene_path);
        let tracklets: Vec<Tracklet> = records(&LogReader::open(&tracklets_path).unwrap(), "/tracklets");
        let labels = truth::label_tracklets(&tracklets, &scene.detections, &scene.identities);
        let probes = scene.gps.iter().map(|f| f.vehicle_id).collect();
        Town {
            _dir: dir,
            scene_path,
            tracklets_path,
            scores_path,
            scene,
            tracklets,
            labels,
            probes,
        }
    })
}

fn run_score(
    tracklets: &Path,
    scene: &Path,
    out: &Path,
    extra: &[&str],
    threads: Option<&str>,
) -> std::process::Output {
    let mut args: Vec<std::ffi::OsString> = vec![
        "-q".into(),
        "score".into(),
        tracklets.into(),
        "--scene".into(),
        scene.into(),
        "-o".into(),
        out.into(),
    ];
    args.extend(extra.iter().map(|s| s.into()));
    match threads {
        None => argus(args),
        Some(n) => {
            let o = std::process::Command::new(crate::support::ARGUS)
                .args(&args)
                .env("RAYON_NUM_THREADS", n)
                .output()
                .expect("running argus");
            o
        }
    }
}

/// Held-out links: true (both ends the same non-probe vehicle) and false (both ends labelled, different
/// vehicles, neither a probe), by kind.
fn held_out<'a>(town: &Town, links: &'a [LinkScore], kind: LinkKind) -> (Vec<&'a LinkScore>, Vec<&'a LinkScore>) {
    let mut right = Vec::new();
    let mut wrong = Vec::new();
    for l in links.iter().filter(|l| l.kind == kind) {
        let (Some(a), Some(b)) = (town.labels.get(&l.from_tracklet_id), town.labels.get(&l.to_tracklet_id)) else {
            continue;
        };
        if town.probes.contains(a) || town.probes.contains(b) {
            continue;
        }
        if a == b {
            right.push(l);
        } else {
            wrong.push(l);
        }
    }
    (right, wrong)
}

fn mean(xs: &[f64]) -> f64 {
    xs.iter().sum::<f64>() / xs.len().max(1) as f64
}

fn links_of(path: &Path) -> Vec<LinkScore> {
    records(&LogReader::open(path).unwrap(), "/score/links")
}

/// The default town's transit times (24 minutes, GPS only: the scene is ingested without detections and
/// scored without tracklets) are the drawn ones within sampling error: a mean within 4·σ/√n of the drawn
/// mean and a standard deviation within 4·σ/√(2(n−1)), each plus 0.5 s for the GPS interpolation (as in
/// the town test). Pairs that skip a camera get a model too, with a mean near the sum of the hops'.
#[test]
fn transit_times_learned_from_gps_are_the_drawn_ones() {
    let dir = scratch();
    let raw = dir.path().join("town");
    ok(&argus([
        "-q".as_ref(),
        "synth".as_ref(),
        "town".as_ref(),
        "--seed".as_ref(),
        "1".as_ref(),
        "--out-dir".as_ref(),
        raw.as_os_str(),
    ]));
    let header = std::fs::read_to_string(raw.join("detections.csv"))
        .unwrap()
        .lines()
        .next()
        .unwrap()
        .to_string();
    let no_detections = dir.path().join("no-detections.csv");
    std::fs::write(&no_detections, header + "\n").unwrap();
    let scene_path = dir.path().join("scene.mcap");
    ok(&argus([
        "-q".as_ref(),
        "ingest".as_ref(),
        "nocross".as_ref(),
        "--dir".as_ref(),
        raw.as_os_str(),
        "--detections".as_ref(),
        no_detections.as_os_str(),
        "-o".as_ref(),
        scene_path.as_os_str(),
    ]));
    let scene = Scene::read(&scene_path);
    let out = score::score(&scene.input(&[]), &ScoreParams::default()).unwrap();
    let truth: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(raw.join("truth.json")).unwrap()).unwrap();
    let mut report = Vec::new();
    let model = |from: &str, to: &str| -> &TransitModel {
        out.models
            .transits
            .iter()
            .find(|m| m.from_camera_id == from && m.to_camera_id == to)
            .unwrap_or_else(|| panic!("no transit model {from} → {to}: {:?}", out.models.transits))
    };
    for drawn in truth["truth"]["links"].as_array().unwrap() {
        let (from, to) = (
            drawn["from_camera_id"].as_str().unwrap(),
            drawn["to_camera_id"].as_str().unwrap(),
        );
        let (mu, sigma) = (
            drawn["transit_mean_s"].as_f64().unwrap(),
            drawn["transit_sd_s"].as_f64().unwrap(),
        );
        let m = model(from, to);
        let n = m.count as f64;
        report.push(format!(
            "{from}→{to}: n {n}, mean {:.1} s (drawn {mu}), sd {:.2} s (drawn {sigma})",
            m.mean_s, m.sd_s
        ));
        assert!(n >= 20.0 && m.hops == 1, "{}", report.join("\n"));
        assert!(
            (m.mean_s - mu).abs() <= 4.0 * sigma / n.sqrt() + 0.5,
            "{}",
            report.join("\n")
        );
        assert!(
            (m.sd_s - sigma).abs() <= 4.0 * sigma / (2.0 * (n - 1.0)).sqrt() + 0.5,
            "{}",
            report.join("\n")
        );
    }
    // cam_1 → cam_3 skips cam_2: its mean is the two transits plus the drive through cam_2's view.
    let skip = model("cam_1", "cam_3");
    let (a, b) = (model("cam_1", "cam_2"), model("cam_2", "cam_3"));
    report.push(format!(
        "cam_1→cam_3 (skips cam_2): n {}, mean {:.1} s, sd {:.2} s",
        skip.count, skip.mean_s, skip.sd_s
    ));
    assert_eq!(skip.hops, 2);
    let through_view_s = skip.mean_s - a.mean_s - b.mean_s;
    assert!(
        (3.0..15.0).contains(&through_view_s),
        "80 m of view at 8–14 m/s: {through_view_s} s\n{}",
        report.join("\n")
    );
    eprintln!("{}", report.join("\n"));
}

/// Share of true consecutive links (per target, its tracklets in start order) among the candidates, and
/// candidates per tracklet. Measured on the 12-minute town (seed 1): recall 0.99 with about 10 candidates
/// per tracklet (the 446 ± 30 s pair's window is ±92 s wide at 500 vehicles per hour); the bounds leave room
/// for other seeds, not for a search that loses links or looks at all pairs.
#[test]
fn candidates_recall_the_true_links_without_all_pairs() {
    let town = town();
    let links = links_of(&town.scores_path);
    let truth_links = truth::true_links(&town.tracklets, &town.labels);
    let (found, total) = truth::candidate_recall(&links, &truth_links);
    let recall = found as f64 / total as f64;
    let per_tracklet = links.len() as f64 / town.tracklets.len() as f64;
    let cameras: BTreeSet<(&str, &str)> = links
        .iter()
        .map(|l| (l.from_camera_id.as_str(), l.to_camera_id.as_str()))
        .collect();
    eprintln!("candidate recall {found}/{total} = {recall:.4}; {per_tracklet:.2} candidates per tracklet; camera pairs {cameras:?}");
    assert!(total > 300, "{total} true links");
    assert!(recall >= 0.97, "recall {recall}");
    assert!(per_tracklet <= 15.0, "{per_tracklet} candidates per tracklet");
    // Skipping links are among them (cam_2 → cam_4; cam_1 → cam_3's 638 s transit hardly fits in 12
    // minutes), and fragments are rejoined within a camera.
    assert!(
        cameras.contains(&("cam_2", "cam_4")) && cameras.contains(&("cam_2", "cam_2")),
        "{cameras:?}"
    );
    for l in &links {
        assert!(
            l.p_link > 0.0 && l.p_link <= 1.0 && (l.cost + l.p_link.ln()).abs() < 1e-9,
            "{l:?}"
        );
        assert!((l.log_likelihood_ratio - l.terms.sum()).abs() < 1e-9, "{l:?}");
    }
    let scores: Vec<TrackletScore> = records(&LogReader::open(&town.scores_path).unwrap(), "/score/tracklets");
    assert_eq!(scores.len(), town.tracklets.len());
    for t in &scores {
        assert!(
            t.p_entry > 0.0 && t.p_entry <= 1.0 && t.p_exit > 0.0 && t.p_exit <= 1.0,
            "{t:?}"
        );
        assert!(t.miss_rate > 0.0 && t.miss_rate < 1.0, "{t:?}");
    }
}

/// True links score higher than false ones, held out (neither end a GPS probe vehicle, so no training
/// tracklet is involved). Measured on the 12-minute town: network links AUC 0.99 and the mean LLR of true
/// links about 10 nats above the false ones'; rejoins AUC 0.90 (fragments of one camera are close in time,
/// place, size and class by construction, so colour does most of the work, and people walking together
/// stay ambiguous). The bounds are a few points
/// below what is measured.
#[test]
fn true_links_score_higher_than_false_ones() {
    let town = town();
    let links = links_of(&town.scores_path);
    let mut report = Vec::new();
    for (kind, min_auc, min_margin) in [(LinkKind::Network, 0.95, 5.0), (LinkKind::Rejoin, 0.85, 3.0)] {
        let (right, wrong) = held_out(town, &links, kind);
        let llr = |v: &[&LinkScore]| v.iter().map(|l| l.log_likelihood_ratio).collect::<Vec<_>>();
        let (r, w) = (llr(&right), llr(&wrong));
        let auc = truth::auc(&r, &w);
        let margin = mean(&r) - mean(&w);
        report.push(format!(
            "{kind:?}: {} true, {} false; mean LLR {:.2} vs {:.2}; AUC {auc:.4}",
            r.len(),
            w.len(),
            mean(&r),
            mean(&w)
        ));
        type Term = fn(&argus::score::LinkTerms) -> Option<f64>;
        let terms: [(&str, Term); 5] = [
            ("time", |t| t.time),
            ("location", |t| t.location),
            ("size", |t| t.size),
            ("class", |t| t.class),
            ("colour", |t| t.colour),
        ];
        for (name, f) in terms {
            let a: Vec<f64> = right.iter().filter_map(|l| f(&l.terms)).collect();
            let b: Vec<f64> = wrong.iter().filter_map(|l| f(&l.terms)).collect();
            if !a.is_empty() {
                report.push(format!(
                    "  {name}: mean {:.2} vs {:.2}, AUC {:.4}",
                    mean(&a),
                    mean(&b),
                    truth::auc(&a, &b)
                ));
            }
        }
        assert!(r.len() >= 100 && w.len() >= 100, "{}", report.join("\n"));
        assert!(auc >= min_auc && margin >= min_margin, "{}", report.join("\n"));
    }
    eprintln!("{}", report.join("\n"));
}

/// The colour factor's AUC on held-out true against false network links, for no normalisation, the
/// paper's brightness equalisation and the learned histogram transfer (which refines brightness). Measured
/// (seed 1): 0.913, 0.927, 0.933 on the 12-minute town; 0.893, 0.944, 0.958 on the default 24-minute one
/// (more probes to learn the transfer from). The order is asserted (the scene is fixed, so are the numbers).
#[test]
fn colour_normalisations_compared() {
    let town = town();
    let mut report = Vec::new();
    let mut aucs = Vec::new();
    for method in [
        ColourNormalisation::None,
        ColourNormalisation::Brightness,
        ColourNormalisation::Transfer,
    ] {
        let params = ScoreParams {
            colour_normalisation: method,
            ..ScoreParams::default()
        };
        let out = score::score(&town.scene.input(&town.tracklets), &params).unwrap();
        let (right, wrong) = held_out(town, &out.links, LinkKind::Network);
        let colour = |v: &[&LinkScore]| v.iter().filter_map(|l| l.terms.colour).collect::<Vec<_>>();
        let (a, b) = (colour(&right), colour(&wrong));
        let auc = truth::auc(&a, &b);
        report.push(format!(
            "{method:?}: colour AUC {auc:.4}, mean term {:.2} (true) vs {:.2} (false), {} / {} links",
            mean(&a),
            mean(&b),
            a.len(),
            b.len()
        ));
        aucs.push(auc);
    }
    eprintln!("{}", report.join("\n"));
    assert!(aucs[2] > aucs[1] && aucs[1] > aucs[0], "{}", report.join("\n"));
}

/// The same inputs give the same bytes with one thread and with two.
#[test]
fn same_bytes_whatever_the_thread_count() {
    let town = town();
    let dir = scratch();
    let (one, two) = (dir.path().join("one.mcap"), dir.path().join("two.mcap"));
    ok(&run_score(&town.tracklets_path, &town.scene_path, &one, &[], Some("1")));
    ok(&run_score(&town.tracklets_path, &town.scene_path, &two, &[], Some("2")));
    assert!(
        std::fs::read(&one).unwrap() == std::fs::read(&two).unwrap(),
        "outputs differ between 1 and 2 threads"
    );
}

/// `--similarity paper-product`: every term is the logarithm of a similarity in (0, 1], P_link their product.
#[test]
fn paper_product_is_a_product_of_similarities() {
    let town = town();
    let out_path = kept_outputs().join("score-town-paper-product.mcap");
    ok(&run_score(
        &town.tracklets_path,
        &town.scene_path,
        &out_path,
        &["--similarity", "paper-product"],
        None,
    ));
    let links = links_of(&out_path);
    assert!(!links.is_empty());
    for l in &links {
        let t = &l.terms;
        for v in [t.time, t.location, t.size, t.class, t.colour].into_iter().flatten() {
            assert!(v <= 1e-12, "{l:?}");
        }
        assert!(
            (l.p_link - l.log_likelihood_ratio.exp()).abs() <= 1e-12 * l.p_link.max(1e-300) + 1e-300,
            "{l:?}"
        );
    }
    let (right, wrong) = held_out(town, &links, LinkKind::Network);
    let llr = |v: &[&LinkScore]| v.iter().map(|l| l.log_likelihood_ratio).collect::<Vec<_>>();
    eprintln!(
        "paper similarity, network links: AUC {:.4}",
        truth::auc(&llr(&right), &llr(&wrong))
    );
}

/// Held-out links whose cost is below ending the one tracklet and starting the other
/// (−ln P_link < −ln P_exit(from) − ln P_entry(to)): the links the flow would take if alone.
fn cheaper_than_end_and_start(path: &Path, links: &[&LinkScore]) -> f64 {
    let tracklets: BTreeMap<String, TrackletScore> =
        records::<TrackletScore>(&LogReader::open(path).unwrap(), "/score/tracklets")
            .into_iter()
            .map(|t| (t.tracklet_id.clone(), t))
            .collect();
    let cheaper = links
        .iter()
        .filter(|l| l.cost < tracklets[&l.from_tracklet_id].exit_cost + tracklets[&l.to_tracklet_id].entry_cost)
        .count();
    cheaper as f64 / links.len().max(1) as f64
}

/// `--similarity paper` with the paper's factors (7.2): the product calibrated on the training candidates
/// makes many right network links cheaper than ending one track and starting another, few wrong ones, and
/// more right ones than the uncalibrated product. Guards against a paper mode that links nothing.
#[test]
fn paper_mode_links_what_it_should() {
    let town = town();
    let scored = |similarity: &str, name: &str| {
        let out = kept_outputs().join(name);
        let args = ["--similarity", similarity, "--factors", "time,location,class,colour"];
        ok(&run_score(&town.tracklets_path, &town.scene_path, &out, &args, None));
        out
    };
    let paper = scored("paper", "score-town-paper.mcap");
    let product = scored("paper-product", "score-town-paper-product-factors.mcap");
    let links = links_of(&paper);
    assert!(
        links.iter().all(|l| l.terms.size.is_none()),
        "size is not one of the factors"
    );
    let (right, wrong) = held_out(town, &links, LinkKind::Network);
    let (r, w) = (
        cheaper_than_end_and_start(&paper, &right),
        cheaper_than_end_and_start(&paper, &wrong),
    );
    let product_links = links_of(&product);
    let (product_right, _) = held_out(town, &product_links, LinkKind::Network);
    let r0 = cheaper_than_end_and_start(&product, &product_right);
    eprintln!("paper mode: {r:.3} of right and {w:.3} of wrong network links cheaper; uncalibrated {r0:.3} of right");
    // Measured on this town: 0.42 of right, 0.03 of wrong, 0.26 of right uncalibrated.
    assert!(
        r > 0.3 && w < 0.05 && r > r0 + 0.1,
        "right {r:.3}, wrong {w:.3}, uncalibrated right {r0:.3}"
    );
    let models: Vec<score::LinkModel> = records(&LogReader::open(&paper).unwrap(), "/score/models/links");
    let network = models.iter().find(|m| m.kind == LinkKind::Network).unwrap();
    assert!(
        network.paper_fits.iter().any(|f| f.hops == Some(1) && f.slope > 0.0),
        "{network:?}"
    );
    let params = LogReader::open(&paper).unwrap().provenance().unwrap().unwrap().params;
    assert_eq!(
        params["factors"],
        serde_json::json!(["time", "location", "class", "colour"])
    );
}

/// `--factors` naming a factor twice, or one that does not exist, fails before anything is written.
#[test]
fn bad_factor_lists_fail_cleanly() {
    let town = town();
    let dir = scratch();
    let out = dir.path().join("scores.mcap");
    for (factors, expected) in [("time,time", "twice"), ("time,speed", "speed")] {
        let o = run_score(
            &town.tracklets_path,
            &town.scene_path,
            &out,
            &["--factors", factors],
            None,
        );
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(stderr(&o).contains(expected), "{expected:?} not in {}", stderr(&o));
        assert!(!out.exists(), "an output was left behind");
    }
}

/// Bad inputs fail with one line naming the file, topic and what was expected, and leave no output.
#[test]
fn bad_inputs_fail_cleanly_without_output() {
    let town = town();
    let dir = scratch();
    let out = dir.path().join("scores.mcap");
    let fails = |o: std::process::Output, expected: &[&str]| {
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        let e = stderr(&o);
        for x in expected {
            assert!(e.contains(x), "{x:?} not in {e}");
        }
        assert!(!out.exists(), "an output was left behind");
    };
    // The scene given as the tracklets: no /tracklets topic.
    fails(
        run_score(&town.scene_path, &town.scene_path, &out, &[], None),
        &["town-scene.mcap", "topic /tracklets is missing", "argus tracklets"],
    );
    // The tracklets given as the scene: no cameras.
    fails(
        run_score(&town.tracklets_path, &town.tracklets_path, &out, &[], None),
        &["topic /scene/cameras is missing"],
    );
    // A tracklet of a camera the scene does not have.
    let mut tracklets = town.tracklets[..3].to_vec();
    tracklets[1].camera_id = "cam_9".into();
    let bad = dir.path().join("bad-tracklets.mcap");
    let mut w = argus::log::LogWriter::create(&bad).unwrap();
    let mut ch = w.channel::<Tracklet>("/tracklets").unwrap();
    for t in &tracklets {
        w.write(&mut ch, t.start_ns, t).unwrap();
    }
    w.finish(&argus::log::Provenance::new("test", &serde_json::json!({})))
        .unwrap();
    fails(
        run_score(&bad, &town.scene_path, &out, &[], None),
        &[
            "bad-tracklets.mcap",
            "topic /tracklets",
            "tracklet 1",
            "camera_id \"cam_9\"",
            "expected one of cam_1, cam_2, cam_3, cam_4",
        ],
    );
    // A parameter out of range.
    fails(
        run_score(
            &town.tracklets_path,
            &town.scene_path,
            &out,
            &["--window-sigmas", "0"],
            None,
        ),
        &["window_sigmas", "positive"],
    );
}

/// A tracklet walking from `from` at `velocity` (m/s) for `frames` frames at 10 fps from `start_frame`.
fn walker(camera: &str, id: &str, start_frame: u64, frames: u64, from: [f64; 2], velocity: [f64; 2]) -> Tracklet {
    let path: Vec<argus::tracklets::TrackletPoint> = (0..frames)
        .map(|k| {
            let t = k as f64 * 0.1;
            argus::tracklets::TrackletPoint {
                t_ns: (start_frame + k) * 100_000_000,
                frame: start_frame + k,
                box_in_image: argus::scene::BoxPx {
                    left_px: 500.0 + 10.0 * k as f64,
                    top_px: 400.0,
                    width_px: 40.0,
                    height_px: 100.0,
                },
                point_in_world_m: Some([from[0] + velocity[0] * t, from[1] + velocity[1] * t]),
            }
        })
        .collect();
    Tracklet {
        tracklet_id: id.into(),
        camera_id: camera.into(),
        start_ns: path[0].t_ns,
        end_ns: path[path.len() - 1].t_ns,
        first_frame: start_frame,
        last_frame: start_frame + frames - 1,
        enter_area_id: None,
        exit_area_id: None,
        start_point_in_world_m: path[0].point_in_world_m,
        end_point_in_world_m: path[path.len() - 1].point_in_world_m,
        class_votes: BTreeMap::from([("human".to_string(), frames)]),
        size_m: Some([0.5, 0.5, 1.75]),
        mean_hsv_histogram: Vec::new(),
        detection_count: frames,
        span_frames: frames,
        miss_rate: 0.0,
        path,
    }
}

/// A full-HD camera at 10 Hz without a model.
fn camera(id: &str) -> Camera {
    Camera {
        camera_id: id.into(),
        image_width_px: 1920,
        image_height_px: 1080,
        frame_rate_hz: 10.0,
        model: None,
    }
}

/// Overlapping cameras (no areas, no GPS): two views of one walker at the same time are an overlap
/// candidate with a negative gap and a positive location term; a walker 10 m away is not a candidate; a
/// fragment that continues the walker in the same camera is a rejoin (location models are the defaults here:
/// there is no training set without GPS).
#[test]
fn overlapping_views_and_fragments_are_candidates() {
    let cameras = [camera("C1"), camera("C2")];
    let tracklets = [
        walker("C1", "C1/a", 0, 50, [0.0, 0.0], [1.5, 0.0]),
        walker("C2", "C2/a", 10, 50, [1.6, 0.2], [1.5, 0.0]),
        walker("C2", "C2/far", 5, 50, [0.0, 10.0], [1.5, 0.0]),
        // C1's walker again after a 0.5 s gap, where it would be by then.
        walker("C1", "C1/a2", 54, 20, [8.1, 0.0], [1.5, 0.0]),
    ];
    let input = ScoreInput {
        cameras: &cameras,
        tracklets: &tracklets,
        areas: &[],
        area_links: &[],
        transits: &[],
        gps: &[],
        identities: &[],
    };
    let out = score::score(&input, &ScoreParams::default()).unwrap();
    let pairs: Vec<(&str, &str, LinkKind)> = out
        .links
        .iter()
        .map(|l| (l.from_tracklet_id.as_str(), l.to_tracklet_id.as_str(), l.kind))
        .collect();
    assert_eq!(
        pairs,
        [
            ("C1/a", "C1/a2", LinkKind::Rejoin),
            ("C1/a", "C2/a", LinkKind::Overlap),
            // C2 still sees the walker when C1 picks it up again.
            ("C2/a", "C1/a2", LinkKind::Overlap),
        ],
        "{:#?}",
        out.links
    );
    let overlap = &out.links[1];
    assert!(
        overlap.gap_s < 0.0 && overlap.terms.location.unwrap() > 0.0,
        "{overlap:?}"
    );
    let rejoin = &out.links[0];
    assert!(rejoin.terms.location.unwrap() > 0.0, "{rejoin:?}");

    // Applied per camera: C1's neighbourhood holds C2 by their overlapping coverage, and the two blocks'
    // links, in block order, are the whole's.
    let params = ScoreParams::default();
    let learned = score::learn(&input, &params).unwrap();
    assert_eq!(learned.summary.overlapping_cameras["C1"], ["C2"]);
    assert_eq!(applied_in_blocks(&input, &learned, &params, 2), out.links);
}

/// The links of `learned` applied to each of `shards` camera blocks, each with the tracklets of its
/// neighbourhood only, in block order.
fn applied_in_blocks(
    input: &ScoreInput<'_>,
    learned: &score::Learned,
    params: &ScoreParams,
    shards: usize,
) -> Vec<LinkScore> {
    let mut links = Vec::new();
    for block in score::camera_blocks(input.cameras, shards) {
        let block: Vec<&str> = block.iter().map(String::as_str).collect();
        let near = score::neighbourhood(&block, &learned.models, &learned.summary);
        let tracklets: Vec<Tracklet> = input
            .tracklets
            .iter()
            .filter(|t| near.contains(&t.camera_id))
            .cloned()
            .collect();
        let apply_input = score::ApplyInput {
            cameras: input.cameras,
            tracklets: &tracklets,
            areas: input.areas,
            area_links: input.area_links,
        };
        links.extend(score::apply(&apply_input, &block, learned, params).unwrap().links);
    }
    links
}

/// Every learned model survives its record's trip through JSON bit for bit (serde_json's float_roundtrip:
/// a re-parsed float prints as the same shortest digits only if it is the same float), and the models
/// applied in camera blocks give the single run's links, byte for byte, with ratio and paper similarities.
#[test]
fn learned_models_round_trip_through_json_and_apply_per_block_as_the_whole() {
    let town = town();
    for similarity in [score::Similarity::Ratio, score::Similarity::Paper] {
        let params = ScoreParams {
            similarity,
            ..ScoreParams::default()
        };
        let input = town.scene.input(&town.tracklets);
        let learned = score::learn(&input, &params).unwrap();
        fn round_trip<T: serde::Serialize + serde::de::DeserializeOwned + PartialEq + std::fmt::Debug>(records: &[T]) {
            for r in records {
                let text = serde_json::to_string(r).unwrap();
                let back: T = serde_json::from_str(&text).unwrap();
                assert_eq!(serde_json::to_string(&back).unwrap(), text);
                assert_eq!(&back, r);
            }
        }
        let m = &learned.models;
        round_trip(&m.transits);
        round_trip(&m.classes);
        round_trip(&m.sizes);
        round_trip(&m.colours);
        round_trip(&m.links);
        round_trip(&m.ends);
        round_trip(std::slice::from_ref(&learned.summary));
        assert!(
            m.transits.len() > 3 && learned.summary.training_tracklets > 50,
            "{:?}",
            learned.summary
        );

        let whole = score::score(&input, &params).unwrap();
        for shards in [2, 3] {
            let links = applied_in_blocks(&input, &learned, &params, shards);
            assert_eq!(links.len(), whole.links.len(), "{similarity:?}, {shards} blocks");
            for (a, b) in links.iter().zip(&whole.links) {
                assert_eq!(serde_json::to_string(a).unwrap(), serde_json::to_string(b).unwrap());
            }
        }
        let merged = score::merge_summaries(
            &score::camera_blocks(&town.scene.cameras, 3)
                .iter()
                .map(|block| {
                    let block: Vec<&str> = block.iter().map(String::as_str).collect();
                    score::apply(&input.apply_input(), &block, &learned, &params)
                        .unwrap()
                        .summary
                })
                .collect::<Vec<_>>(),
        )
        .unwrap();
        assert_eq!(merged, whole.summary);
    }
}

/// The prior of network links is learned per number of hops: a vehicle seen in two cameras one apart was
/// almost always seen in the one between, so a candidate that skips it is rarely its next sighting.
/// Measured on the 12-minute town: 1 hop 0.058 (38 right of 668), 2 hops 0.006 (0 of 160); on the default
/// 24-minute one 0.060 and 0.0007. The skip prior is asserted below a fifth of the direct one, both learned
/// (not the kind's stand-in).
#[test]
fn skip_links_learn_a_smaller_prior_than_direct_ones() {
    let town = town();
    let models: Vec<argus::score::LinkModel> =
        records(&LogReader::open(&town.scores_path).unwrap(), "/score/models/links");
    let network = models
        .iter()
        .find(|m| m.kind == LinkKind::Network)
        .expect("a network link model");
    let hop = |h: u32| {
        network
            .hop_priors
            .iter()
            .find(|p| p.hops == h)
            .unwrap_or_else(|| panic!("no {h}-hop prior"))
    };
    let (direct, skip) = (hop(1), hop(2));
    eprintln!("hop priors: {:?}", network.hop_priors);
    assert!(!direct.from_kind && !skip.from_kind, "{:?}", network.hop_priors);
    assert!(skip.prior < direct.prior / 5.0, "{:?}", network.hop_priors);
    assert!(direct.right_links >= 20, "{:?}", network.hop_priors);
}

/// `score` holds only the GPS fixes on some camera's ground (`score::Grounds`): learning from those alone
/// makes the same models, training set and diagnostics as learning from every fix of the scene.
#[test]
fn learning_from_the_fixes_on_the_cameras_ground_learns_what_every_fix_does() {
    let t = town();
    let params = ScoreParams::default();
    let refs: Vec<&Tracklet> = t.tracklets.iter().collect();
    let facts: Vec<PathFacts> = t.tracklets.iter().map(PathFacts::of).collect();
    let grounds = score::Grounds::new(&refs, &facts.iter().collect::<Vec<_>>(), &params);
    let kept: Vec<GpsFix> = t.scene.gps.iter().filter(|f| grounds.keeps(f)).cloned().collect();
    assert!(
        !kept.is_empty() && kept.len() < t.scene.gps.len(),
        "{} of {} fixes kept: the test needs fixes on and off the cameras' ground",
        kept.len(),
        t.scene.gps.len()
    );
    let every = score::learn(&t.scene.input(&t.tracklets), &params).unwrap();
    let mut input = t.scene.input(&t.tracklets);
    input.gps = &kept;
    let on_ground = score::learn(&input, &params).unwrap();
    assert!(!every.training.is_empty());
    assert_learned_alike(&every, &on_ground);
}

/// Two learnings made the same training set, models, summary and diagnostics.
fn assert_learned_alike(a: &score::Learned, b: &score::Learned) {
    assert_eq!(a.training, b.training);
    assert_eq!(format!("{:?}", a.models), format!("{:?}", b.models));
    assert_eq!(format!("{:?}", a.summary), format!("{:?}", b.summary));
    assert_eq!(format!("{:?}", a.diagnostics), format!("{:?}", b.diagnostics));
}

/// `score --learn` holds each tracklet with its path cut to the few detections learning reads of it
/// (`score::cut_for_learning`), beside what the whole path gives: learning from those makes the same models,
/// summary, training set and diagnostics as learning from the whole tracklets, with both similarities.
#[test]
fn learning_from_cut_paths_learns_what_the_whole_paths_do() {
    let t = town();
    let (cut, facts): (Vec<Tracklet>, Vec<PathFacts>) =
        t.tracklets.iter().cloned().map(score::cut_for_learning).unzip();
    let points = |ts: &[Tracklet]| ts.iter().map(|t| t.path.len()).sum::<usize>();
    assert!(
        points(&cut) * 4 < points(&t.tracklets),
        "{} of {} detections kept: the cut keeps a few per tracklet",
        points(&cut),
        points(&t.tracklets)
    );
    for similarity in [Similarity::Ratio, Similarity::Paper] {
        let params = ScoreParams {
            similarity,
            ..ScoreParams::default()
        };
        assert!(score::overlapping_cameras(&cut, &facts, &params).is_empty());
        let whole = score::learn(&t.scene.input(&t.tracklets), &params).unwrap();
        let from_cut = score::learn_cut(&t.scene.input(&cut), &facts, &params).unwrap();
        assert!(!whole.training.is_empty());
        assert_learned_alike(&whole, &from_cut);
    }
}

/// Cameras whose coverages overlap need their tracklets whole (their overlap candidates compare the
/// paths): learning refuses them cut, naming the tracklet and the cameras, and with them whole and the
/// others cut learns what the whole tracklets do.
#[test]
fn learning_needs_the_paths_of_overlapping_cameras_whole() {
    let cameras = [camera("C1"), camera("C2"), camera("C3")];
    let tracklets = [
        walker("C1", "C1/a", 0, 50, [0.0, 0.0], [1.5, 0.0]),
        walker("C2", "C2/a", 10, 50, [1.6, 0.2], [1.5, 0.0]),
        walker("C1", "C1/a2", 54, 20, [8.1, 0.0], [1.5, 0.0]),
        walker("C3", "C3/a", 0, 50, [500.0, 0.0], [1.5, 0.0]),
        walker("C3", "C3/b", 52, 30, [508.0, 0.0], [1.5, 0.0]),
    ];
    let input = |tracklets| ScoreInput {
        cameras: &cameras,
        tracklets,
        areas: &[],
        area_links: &[],
        transits: &[],
        gps: &[],
        identities: &[],
    };
    let params = ScoreParams::default();
    let (cut, facts): (Vec<Tracklet>, Vec<PathFacts>) = tracklets.iter().cloned().map(score::cut_for_learning).unzip();
    assert_eq!(score::overlapping_cameras(&cut, &facts, &params), ["C1", "C2"]);
    let e = score::learn_cut(&input(&cut), &facts, &params).unwrap_err().to_string();
    assert!(
        e.contains("tracklet C1/a has its path cut, but camera C1's coverage overlaps C2's"),
        "{e}"
    );
    let (mut mixed, mut mixed_facts) = (cut.clone(), facts.clone());
    for (k, t) in tracklets.iter().enumerate() {
        if t.camera_id != "C3" {
            mixed[k] = t.clone();
            mixed_facts[k] = PathFacts::of(t);
        }
    }
    let whole = score::learn(&input(&tracklets), &params).unwrap();
    let from_mixed = score::learn_cut(&input(&mixed), &mixed_facts, &params).unwrap();
    assert_eq!(format!("{:?}", whole.models), format!("{:?}", from_mixed.models));
    assert_eq!(format!("{:?}", whole.summary), format!("{:?}", from_mixed.summary));
}

/// `score --learn` in blocks of cameras: each block's part ([`score::learn_block`], reading its
/// neighbourhood's tracklets, cut, and the fixes on its ground), then the reduce of the parts
/// ([`score::learn_from_blocks`], with the overlapping cameras' tracklets whole), learned as in the CLI.
fn learned_in_blocks(input: &ScoreInput<'_>, shards: usize, params: &ScoreParams) -> score::Learned {
    let transits = score::transit_models(input, params);
    let mut parts = Vec::new();
    for block in score::camera_blocks(input.cameras, shards) {
        let block: Vec<&str> = block.iter().map(String::as_str).collect();
        let wanted = score::learn_neighbourhood(&block, &transits);
        let (tracklets, facts): (Vec<Tracklet>, Vec<PathFacts>) = input
            .tracklets
            .iter()
            .filter(|t| wanted.contains(&t.camera_id))
            .cloned()
            .map(score::cut_for_learning)
            .unzip();
        let own: Vec<usize> = (0..tracklets.len())
            .filter(|&i| block.contains(&tracklets[i].camera_id.as_str()))
            .collect();
        let grounds = score::Grounds::new(
            &own.iter().map(|&i| &tracklets[i]).collect::<Vec<_>>(),
            &own.iter().map(|&i| &facts[i]).collect::<Vec<_>>(),
            params,
        );
        let gps: Vec<GpsFix> = input.gps.iter().filter(|f| grounds.keeps(f)).cloned().collect();
        let block_input = ScoreInput {
            tracklets: &tracklets,
            gps: &gps,
            identities: &[],
            ..*input
        };
        parts.push(score::learn_block(&block_input, &facts, &block, params).unwrap());
    }
    let cameras: Vec<score::LearnCamera> = parts.iter().flat_map(|p| p.cameras.clone()).collect();
    let overlapping = score::overlapping_of(&cameras, params);
    let whole = input
        .tracklets
        .iter()
        .filter(|t| overlapping.contains_key(&t.camera_id))
        .cloned()
        .collect();
    let tracklets = score::reduce_tracklets(
        parts.iter().flat_map(|p| p.tracklets.clone()).collect(),
        parts.iter().flat_map(|p| p.reached.clone()).collect(),
        &overlapping,
        whole,
    );
    assert!(tracklets.len() < input.tracklets.len() || !overlapping.is_empty() || input.tracklets.is_empty());
    let reduce_input = ScoreInput {
        tracklets: &tracklets,
        gps: &[],
        ..*input
    };
    let speeds = parts.iter().flat_map(|p| p.speeds.clone()).collect();
    let labels: Vec<score::LearnLabel> = parts.iter().flat_map(|p| p.labels.clone()).collect();
    let diagnostics: Vec<argus::log::Diagnostic> = parts.iter().flat_map(|p| p.diagnostics.clone()).collect();
    score::learn_from_blocks(
        &reduce_input,
        &cameras,
        speeds,
        &labels,
        &diagnostics,
        params,
        &mut |_| {},
    )
    .unwrap()
}

/// Learning in 1 to 5 blocks of cameras and reducing their parts learns what one pass over every tracklet
/// does (training set, models, summary, diagnostics), with both similarities: the sums a part adds are per
/// camera, or added up by the reduce in the single pass's order.
#[test]
fn learning_in_camera_blocks_learns_what_one_pass_does() {
    let t = town();
    for similarity in [Similarity::Ratio, Similarity::Paper] {
        let params = ScoreParams {
            similarity,
            ..ScoreParams::default()
        };
        let whole = score::learn(&t.scene.input(&t.tracklets), &params).unwrap();
        assert!(!whole.training.is_empty());
        for shards in [1, 3, 5] {
            let blocks = learned_in_blocks(&t.scene.input(&t.tracklets), shards, &params);
            assert_learned_alike(&whole, &blocks);
        }
    }
}

/// With cameras whose coverages overlap (their overlap candidates found by the reduce, among their
/// tracklets read whole), learning in blocks learns what one pass does.
#[test]
fn learning_in_camera_blocks_with_overlapping_cameras_learns_what_one_pass_does() {
    let cameras = [camera("C1"), camera("C2"), camera("C3")];
    let tracklets = [
        walker("C1", "C1/a", 0, 50, [0.0, 0.0], [1.5, 0.0]),
        walker("C2", "C2/a", 10, 50, [1.6, 0.2], [1.5, 0.0]),
        walker("C1", "C1/a2", 54, 20, [8.1, 0.0], [1.5, 0.0]),
        walker("C3", "C3/a", 0, 50, [500.0, 0.0], [1.5, 0.0]),
        walker("C3", "C3/b", 52, 30, [508.0, 0.0], [1.5, 0.0]),
    ];
    let input = ScoreInput {
        cameras: &cameras,
        tracklets: &tracklets,
        areas: &[],
        area_links: &[],
        transits: &[],
        gps: &[],
        identities: &[],
    };
    let params = ScoreParams::default();
    let whole = score::learn(&input, &params).unwrap();
    assert_eq!(whole.summary.overlapping_cameras.len(), 2);
    for shards in [1, 2, 3] {
        assert_learned_alike(&whole, &learned_in_blocks(&input, shards, &params));
    }
}
