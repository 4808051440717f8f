//! The town scene end to end: `argus synth town` makes the fixture, `argus ingest nocross` turns it into the
//! golden scene; on the default (paper-sized) scene the GPS-derived transit times, the vehicles per camera and
//! the class confusion are what the generator drew; malformed inputs fail cleanly; garbage never panics.

use crate::support::{argus, ok, records, root, scratch, stderr, updating};
use argus::ingest::nocross::{self, DetectionOptions, DetectionReader, GpsReader, DETECTION_COLUMNS};
use argus::log::LogReader;
use argus::scene::traffic::{AreaLink, GeoOrigin, ImageArea, TransitEvent, TransitKind};
use proptest::prelude::*;
use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;
use std::process::Output;

/// The raw files `argus synth town` writes.
const FILES: [&str; 6] = [
    "cameras.json",
    "areas.json",
    "detections.csv",
    "gps.csv",
    "identities.csv",
    "truth.json",
];

fn fixture() -> std::path::PathBuf {
    root().join("fixtures/town")
}

fn synth(dir: &Path, extra: &[&str]) {
    let mut args = vec![
        "-q".as_ref(),
        "synth".as_ref(),
        "town".as_ref(),
        "--out-dir".as_ref(),
        dir.as_os_str(),
    ];
    args.extend(extra.iter().map(|s| std::ffi::OsStr::new(*s)));
    ok(&argus(args));
}

fn ingest(dir: &Path, out: &Path, extra: &[&str]) -> Output {
    let mut args = vec![
        "-q".as_ref(),
        "ingest".as_ref(),
        "nocross".as_ref(),
        "--dir".as_ref(),
        dir.as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
    ];
    args.extend(extra.iter().map(|s| std::ffi::OsStr::new(*s)));
    argus(args)
}

/// Guards the generator against drift: the committed fixture is exactly what the command makes from its
/// config (UPDATE_GOLDEN=1 rewrites it).
#[test]
fn the_fixture_is_what_synth_town_makes() {
    let dir = scratch();
    let config = fixture().join("town.toml");
    synth(dir.path(), &["--config", config.to_str().unwrap()]);
    let mut differ = Vec::new();
    for name in FILES {
        let made = std::fs::read(dir.path().join(name)).unwrap();
        if updating() {
            std::fs::write(fixture().join(name), &made).unwrap();
        } else if std::fs::read(fixture().join(name)).ok().as_ref() != Some(&made) {
            differ.push(name);
        }
    }
    assert!(
        differ.is_empty(),
        "fixtures/town differs from `argus synth town --config fixtures/town/town.toml` in {differ:?}; if intended, UPDATE_GOLDEN=1 cargo test"
    );
    let total: u64 = FILES
        .iter()
        .map(|n| std::fs::metadata(fixture().join(n)).unwrap().len())
        .sum();
    assert!(total < 300_000, "the fixture has grown to {total} bytes");
}

/// The ingested fixture: golden by meaning, byte-identical on a rerun, and every row accounted for.
#[test]
fn town_scene_golden() {
    crate::golden::check_rerun_identical("town-scene", |out| ok(&ingest(&fixture(), out, &[])));
    let golden = LogReader::open(&root().join("fixtures/golden/town-scene.mcap")).unwrap();
    let lines = |name: &str| std::fs::read_to_string(fixture().join(name)).unwrap().lines().count() as u64 - 1;
    let count = |topic: &str| {
        golden
            .verify()
            .unwrap()
            .iter()
            .find(|s| s.channel.topic == topic)
            .map_or(0, |s| s.count)
    };
    assert_eq!(count("/scene/detections"), lines("detections.csv"));
    assert_eq!(count("/scene/gps"), lines("gps.csv"));
    assert_eq!(count("/viz/gps"), lines("gps.csv"));
    assert_eq!(count("/scene/identities"), lines("identities.csv"));
    assert_eq!(count("/scene/cameras"), 2);
    assert_eq!(
        (
            count("/scene/areas"),
            count("/scene/area_links"),
            count("/scene/geo_areas")
        ),
        (4, 1, 4)
    );
    assert!(count("/scene/transits") > 0);
    let provenance = golden.provenance().unwrap().unwrap();
    assert_eq!(provenance.stage, "ingest nocross");
    let names: Vec<&str> = provenance.inputs.iter().map(|i| i.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "cameras.json",
            "areas.json",
            "identities.csv",
            "gps.csv",
            "detections.csv"
        ]
    );
}

/// Sample mean and standard deviation.
fn mean_sd(xs: &[f64]) -> (f64, f64) {
    let n = xs.len() as f64;
    let mean = xs.iter().sum::<f64>() / n;
    let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, var.sqrt())
}

/// Transit times per area link from transit events: for each vehicle, from leaving the link's exit area to
/// the next area it enters, when that is the link's enter area.
fn transit_times(events: &[TransitEvent], areas: &[ImageArea], link: &AreaLink) -> Vec<f64> {
    let geo = |camera: &str, area: &str| {
        areas
            .iter()
            .find(|a| a.camera_id == camera && a.area_id == area)
            .and_then(|a| a.geo_area_id.clone())
            .expect("the link's areas have geographic areas")
    };
    let (from, to) = (
        geo(&link.from_camera_id, &link.from_area_id),
        geo(&link.to_camera_id, &link.to_area_id),
    );
    let mut by_vehicle: BTreeMap<u64, Vec<&TransitEvent>> = BTreeMap::new();
    events
        .iter()
        .for_each(|e| by_vehicle.entry(e.vehicle_id).or_default().push(e));
    let mut out = Vec::new();
    for list in by_vehicle.values() {
        for (i, e) in list.iter().enumerate() {
            if e.geo_area_id == from && e.event == TransitKind::Leave {
                let next = list[i + 1..].iter().find(|n| n.event == TransitKind::Enter);
                if let Some(n) = next.filter(|n| n.geo_area_id == to) {
                    out.push((n.t_ns - e.t_ns) as f64 * 1e-9);
                }
            }
        }
    }
    out
}

/// The paper-sized default scene (4 cameras, 24 min at 6 fps): what the later stages must learn back is there.
///
/// Tolerances are sampling error, four standard errors wide so that a correct generator fails about once in
/// 15,000 seeds: a mean within 4·σ/√n of the drawn mean, a standard deviation within 4·σ/√(2(n−1)) of the
/// drawn one (its asymptotic standard error under normality), each plus 0.5 s for the GPS interpolation (2 m
/// of noise at 8–14 m/s moves a crossing by about 0.2 s). Class shares per true class are within
/// 4·√(p(1−p)/n) + 0.05 of the confusion row, n the number of tracks (the 0.05 allows for short tracks whose
/// majority vote differs from their track class).
#[test]
fn the_default_town_gives_back_what_it_drew() {
    let dir = scratch();
    synth(dir.path(), &["--seed", "1"]);
    let truth: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("truth.json")).unwrap()).unwrap();

    // Transit times from the ingested GPS (detections are left out here: this test is about GPS).
    let header_only = dir.path().join("no-detections.csv");
    std::fs::write(&header_only, nocross::header_line(&DETECTION_COLUMNS)).unwrap();
    let scene = dir.path().join("scene.mcap");
    ok(&ingest(
        dir.path(),
        &scene,
        &["--detections", header_only.to_str().unwrap()],
    ));
    let reader = LogReader::open(&scene).unwrap();
    let events: Vec<TransitEvent> = records(&reader, "/scene/transits");
    let areas: Vec<ImageArea> = records(&reader, "/scene/areas");
    let links: Vec<AreaLink> = records(&reader, "/scene/area_links");
    assert_eq!(links.len(), 3);
    let mut report = Vec::new();
    for (link, drawn) in links.iter().zip(truth["truth"]["links"].as_array().unwrap()) {
        let (mu, sigma) = (
            drawn["transit_mean_s"].as_f64().unwrap(),
            drawn["transit_sd_s"].as_f64().unwrap(),
        );
        let times = transit_times(&events, &areas, link);
        let n = times.len() as f64;
        assert!(n >= 20.0, "{link:?}: only {n} probe transits");
        let (mean, sd) = mean_sd(&times);
        report.push(format!(
            "{}→{}: n {n}, mean {mean:.1} s (drawn {mu}), sd {sd:.2} s (drawn {sigma})",
            link.from_camera_id, link.to_camera_id
        ));
        assert!(
            (mean - mu).abs() <= 4.0 * sigma / n.sqrt() + 0.5,
            "{}",
            report.join("\n")
        );
        assert!(
            (sd - sigma).abs() <= 4.0 * sigma / (2.0 * (n - 1.0)).sqrt() + 0.5,
            "{}",
            report.join("\n")
        );
    }
    eprintln!("{}", report.join("\n"));

    // Vehicles per camera, from the ground-truth identities.
    let identities = nocross::parse_identities(
        "identities.csv",
        std::fs::File::open(dir.path().join("identities.csv")).unwrap(),
        &nocross::parse_cameras("c", &std::fs::read_to_string(dir.path().join("cameras.json")).unwrap())
            .unwrap()
            .cameras,
    )
    .unwrap();
    let mut vehicles: BTreeMap<&str, BTreeSet<u64>> = BTreeMap::new();
    for id in identities.iter().filter(|i| i.class.as_deref() != Some("human")) {
        vehicles.entry(id.camera_id.as_str()).or_default().insert(id.global_id);
    }
    assert_eq!(vehicles.len(), 4);
    for (camera, ids) in &vehicles {
        assert!(ids.len() > 150, "{camera}: {} vehicles", ids.len());
    }
    let any: BTreeSet<u64> = vehicles.values().flatten().copied().collect();
    let all = any
        .iter()
        .filter(|v| vehicles.values().all(|ids| ids.contains(v)))
        .count();
    assert!(
        all > 0 && all < any.len() / 2,
        "{all} of {} vehicles pass all four cameras",
        any.len()
    );

    // Class confusion: each track's majority class against its true class, per camera.
    let text = std::fs::read_to_string(dir.path().join("cameras.json")).unwrap();
    let cameras = nocross::parse_cameras("cameras.json", &text).unwrap().cameras;
    let file = std::fs::File::open(dir.path().join("detections.csv")).unwrap();
    let mut votes: BTreeMap<(String, u64), [u32; 5]> = BTreeMap::new();
    for d in DetectionReader::new(
        "detections.csv",
        std::io::BufReader::new(file),
        &cameras,
        DetectionOptions::default(),
    ) {
        let d = d.unwrap();
        if let (Some(track), Some(class)) = (d.track_id, d.class) {
            let k = nocross::CLASSES.iter().position(|c| *c == class).unwrap();
            votes.entry((d.camera_id, track)).or_default()[k] += 1;
        }
    }
    let true_class: BTreeMap<(String, u64), usize> = identities
        .iter()
        .map(|i| {
            let k = nocross::CLASSES
                .iter()
                .position(|c| Some(*c) == i.class.as_deref())
                .unwrap();
            ((i.camera_id.clone(), i.track_id), k)
        })
        .collect();
    for (c, camera) in truth["truth"]["cameras"].as_array().unwrap().iter().enumerate() {
        let id = camera["camera_id"].as_str().unwrap();
        let mut counts = [[0u32; 5]; 5];
        for ((cam, track), v) in &votes {
            if cam == id {
                if let Some(&k) = true_class.get(&(cam.clone(), *track)) {
                    let majority = (0..5).max_by_key(|&j| (v[j], std::cmp::Reverse(j))).unwrap();
                    counts[k][majority] += 1;
                }
            }
        }
        for (k, row) in counts.iter().enumerate() {
            let n: u32 = row.iter().sum();
            if n < 15 {
                continue;
            }
            for (j, &m) in row.iter().enumerate() {
                let p = camera["confusion"][k][j].as_f64().unwrap();
                let got = f64::from(m) / f64::from(n);
                let tolerance = 4.0 * (p * (1.0 - p) / f64::from(n)).sqrt() + 0.05;
                assert!(
                    (got - p).abs() <= tolerance,
                    "camera {c} ({id}), true {} detected {}: {got:.3} of {n} tracks, matrix {p:.3}",
                    nocross::CLASSES[k],
                    nocross::CLASSES[j]
                );
            }
        }
    }
}

/// The malformed corpus (`tests/corpus/nocross/<file>-<case>.<ext>` replaces the fixture's `<file>.<ext>`,
/// `<same>.expected` holds the start of the message after `argus: error: `): each case exits 2 with one line
/// naming file, line (or JSON path), field, value and expectation, and leaves no output, not even a temporary
/// file.
#[test]
fn malformed_inputs_fail_with_their_place_and_leave_no_output() {
    let corpus = root().join("tests/corpus/nocross");
    let mut cases: Vec<_> = std::fs::read_dir(&corpus)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x != "expected"))
        .collect();
    cases.sort();
    assert!(cases.len() >= 20, "{} cases", cases.len());
    let mut failures = Vec::new();
    for case in &cases {
        let stem = case.file_stem().unwrap().to_string_lossy().into_owned();
        let (file, _) = stem.split_once('-').unwrap();
        let target = format!("{file}.{}", case.extension().unwrap().to_string_lossy());
        let dir = scratch();
        for name in FILES {
            std::fs::copy(fixture().join(name), dir.path().join(name)).unwrap();
        }
        std::fs::copy(case, dir.path().join(&target)).unwrap();
        let out = dir.path().join("scene.mcap");
        let extra: &[&str] = if stem.contains("outside-image") {
            &["--outside-image", "reject"]
        } else {
            &[]
        };
        let o = ingest(dir.path(), &out, extra);
        let err = stderr(&o);
        let expected_path = case.with_extension("expected");
        let expected = std::fs::read_to_string(&expected_path).unwrap_or_default();
        let expected = format!("argus: error: {}", expected.trim_end());
        let leftovers: Vec<String> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.starts_with('.') || n.ends_with(".mcap"))
            .collect();
        if o.status.code() != Some(2)
            || err.trim_end().lines().count() != 1
            || !err.starts_with(&expected)
            || err.contains("panicked")
            || !leftovers.is_empty()
        {
            failures.push(format!(
                "{stem}: exit {:?}, leftovers {leftovers:?}\n  expected {expected:?}\n  got      {:?}",
                o.status.code(),
                err.trim_end()
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// Without the flag a box reaching outside the image is clipped and counted in the provenance.
#[test]
fn boxes_outside_the_image_are_clipped_and_counted() {
    let dir = scratch();
    for name in FILES {
        std::fs::copy(fixture().join(name), dir.path().join(name)).unwrap();
    }
    let case = root().join("tests/corpus/nocross/detections-outside-image.csv");
    std::fs::copy(case, dir.path().join("detections.csv")).unwrap();
    let out = dir.path().join("scene.mcap");
    let o = argus([
        "ingest".as_ref(),
        "nocross".as_ref(),
        "--dir".as_ref(),
        dir.path().as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
    ]);
    ok(&o);
    assert!(stderr(&o).contains("box_clipped_to_image"), "{}", stderr(&o));
    let provenance = LogReader::open(&out).unwrap().provenance().unwrap().unwrap();
    let codes: Vec<(&str, u64)> = provenance
        .diagnostics
        .iter()
        .map(|d| (d.code.as_str(), d.count))
        .collect();
    assert!(codes.contains(&("box_clipped_to_image", 1)), "{codes:?}");
    // The fixture's identities name tracks this one-row file does not have.
    assert!(
        codes.iter().any(|(c, _)| *c == "identity_without_detections"),
        "{codes:?}"
    );
}

/// A scene ingested with its own transit events recomputed in memory gives the same events (the streaming
/// tracker and the batch function agree).
#[test]
fn streamed_and_batch_transits_agree() {
    let cameras = nocross::parse_cameras(
        "cameras.json",
        &std::fs::read_to_string(fixture().join("cameras.json")).unwrap(),
    )
    .unwrap();
    let areas = nocross::parse_areas(
        "areas.json",
        &std::fs::read_to_string(fixture().join("areas.json")).unwrap(),
        &cameras,
    )
    .unwrap();
    let text = std::fs::read_to_string(fixture().join("gps.csv")).unwrap();
    let fixes: Vec<_> = GpsReader::new("gps.csv", text.as_bytes(), cameras.world_origin)
        .collect::<Result<_, _>>()
        .unwrap();
    let (mut batch, _) = argus::scene::traffic::transit_events(&fixes, &areas.geo_areas, 5_000_000_000);
    let golden = LogReader::open(&root().join("fixtures/golden/town-scene.mcap")).unwrap();
    let mut streamed: Vec<TransitEvent> = records(&golden, "/scene/transits");
    let key = |e: &TransitEvent| (e.t_ns, e.vehicle_id, e.geo_area_id.clone());
    batch.sort_by_key(key);
    streamed.sort_by_key(key);
    assert!(!batch.is_empty());
    assert_eq!(batch, streamed);
}

fn origin() -> GeoOrigin {
    GeoOrigin {
        latitude_deg: 42.0,
        longitude_deg: -71.0,
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    /// Guards against panics on any text after a valid header (and without one): cut rows, odd numbers,
    /// quotes, wrong field counts.
    #[test]
    fn no_text_makes_the_nocross_csv_parsers_panic(
        lines in prop::collection::vec("[-0-9.,eEaNnfi_cam\" x]{0,60}", 0..12),
        with_header in any::<bool>(),
    ) {
        let cameras = nocross::parse_cameras(
            "cameras.json",
            &std::fs::read_to_string(fixture().join("cameras.json")).unwrap(),
        ).unwrap().cameras;
        let body = lines.join("\n");
        for header in [nocross::header_line(&DETECTION_COLUMNS), "vehicle,time_s,latitude_deg,longitude_deg\n".into(), "camera,track_id,global_id,class\n".into()] {
            let text = if with_header { format!("{header}{body}") } else { body.clone() };
            let _ = DetectionReader::new("d.csv", text.as_bytes(), &cameras, DetectionOptions::default()).count();
            let _ = GpsReader::new("g.csv", text.as_bytes(), origin()).count();
            let _ = nocross::parse_identities("i.csv", text.as_bytes(), &cameras);
        }
    }

    /// Guards against panics on rows that are nearly right: a valid detection row with one field replaced.
    #[test]
    fn no_field_value_makes_the_detection_parser_panic(field in 0usize..37, value in "[-0-9.eEaNnfi]{0,12}") {
        let cameras = nocross::parse_cameras(
            "cameras.json",
            &std::fs::read_to_string(fixture().join("cameras.json")).unwrap(),
        ).unwrap().cameras;
        let detections = std::fs::read_to_string(fixture().join("detections.csv")).unwrap();
        let row = detections.lines().nth(1).unwrap();
        let mut fields: Vec<&str> = row.split(',').collect();
        fields[field] = &value;
        let text = format!("{}{}\n{}\n", nocross::header_line(&DETECTION_COLUMNS), row, fields.join(","));
        let _ = DetectionReader::new("d.csv", text.as_bytes(), &cameras, DetectionOptions::default()).count();
    }
}
