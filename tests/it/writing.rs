//! Writing outputs: never over an input, through symlinks, whole or not at all, one file mode, signals,
//! full disks, numbers checked where they enter, and stages that check the kind of their inputs.

use crate::support::{argus, data, ok, root, scratch, stderr, write_raw_mcap, ARGUS};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const TOWN_SCENE: &str = "fixtures/golden/town-scene.mcap";
const TOWN_TRACKLETS: &str = "fixtures/golden/town-tracklets.mcap";
const PLAZA_SCENE: &str = "fixtures/golden/plaza-scene.mcap";
const PLAZA_REPLAY: &str = "fixtures/golden/plaza-replay.mcap";

fn s(p: &Path) -> String {
    p.display().to_string()
}

/// The inputs of every stage, copied or made in a scratch folder.
struct Inputs {
    dir: tempfile::TempDir,
    scene: PathBuf,
    tracklets: PathBuf,
    scores: PathBuf,
    trajectories: PathBuf,
    plaza: PathBuf,
    replay: PathBuf,
    gt: PathBuf,
    config: PathBuf,
}

impl Inputs {
    fn new() -> Self {
        let dir = scratch();
        let copy = |from: &str, name: &str| {
            let to = dir.path().join(name);
            std::fs::copy(root().join(from), &to).unwrap();
            to
        };
        let scene = copy(TOWN_SCENE, "scene.mcap");
        let tracklets = copy(TOWN_TRACKLETS, "tracklets.mcap");
        let plaza = copy(PLAZA_SCENE, "plaza.mcap");
        let replay = copy(PLAZA_REPLAY, "replay.mcap");
        let scores = dir.path().join("scores.mcap");
        ok(&argus([
            "-q",
            "score",
            &s(&tracklets),
            "--scene",
            &s(&scene),
            "-o",
            &s(&scores),
        ]));
        let trajectories = dir.path().join("trajectories.mcap");
        ok(&argus(["-q", "associate", &s(&scores), "-o", &s(&trajectories)]));
        let gt = dir.path().join("gt.txt");
        std::fs::write(&gt, "1,1,10,10,20,40,1,-1,-1,-1\n2,1,12,10,20,40,1,-1,-1,-1\n").unwrap();
        let config = dir.path().join("params.toml");
        std::fs::write(&config, "").unwrap();
        Inputs {
            dir,
            scene,
            tracklets,
            scores,
            trajectories,
            plaza,
            replay,
            gt,
            config,
        }
    }

    fn path(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }
}

/// The entries of `dir` that are argus temporaries.
fn temporaries(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(".argus-"))
        .collect()
}

/// Runs `args` and asserts that it refuses to write over `input`, which keeps its bytes.
#[track_caller]
fn refuses(args: &[String], input: &Path) {
    let before = std::fs::read(input).unwrap();
    let o = argus(args);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
    assert!(err.contains("refusing to overwrite an input"), "{args:?}: {err}");
    assert!(err.contains(&s(input)), "{args:?}: the input is not named: {err}");
    assert!(std::fs::read(input).unwrap() == before, "{args:?}: the input changed");
    let folder = input.parent().unwrap();
    assert!(temporaries(folder).is_empty(), "{args:?}: {:?}", temporaries(folder));
}

fn v(parts: &[&str]) -> Vec<String> {
    parts.iter().map(|p| p.to_string()).collect()
}

/// Guards against `-o` equal to an input (or a symlink or hard link to it) replacing the input.
#[test]
fn no_command_writes_over_its_input() {
    let i = Inputs::new();
    let (scene, tracklets, scores, trajectories) = (s(&i.scene), s(&i.tracklets), s(&i.scores), s(&i.trajectories));
    let (plaza, replay, gt, config) = (s(&i.plaza), s(&i.replay), s(&i.gt), s(&i.config));
    let link = i.path("link.mcap");
    std::os::unix::fs::symlink("scene.mcap", &link).unwrap();
    let hard = i.path("hard.mcap");
    std::fs::hard_link(&i.tracklets, &hard).unwrap();
    let town = i.path("town");
    std::fs::create_dir(&town).unwrap();
    for f in [
        "cameras.json",
        "areas.json",
        "detections.csv",
        "gps.csv",
        "identities.csv",
    ] {
        std::fs::copy(root().join("fixtures/town").join(f), town.join(f)).unwrap();
    }
    let plaza_dir = i.path("plaza");
    copy_dir(&root().join("fixtures/plaza"), &plaza_dir);
    let plaza_config = plaza_dir.join("wildtrack.toml");
    let dir = s(i.dir.path());

    let cases: Vec<(Vec<String>, PathBuf)> = vec![
        (v(&["tracklets", &scene, "-o", &scene]), i.scene.clone()),
        (v(&["tracklets", &scene, "-o", &s(&link)]), i.scene.clone()),
        (
            v(&["tracklets", &scene, "--config", &config, "-o", &config]),
            i.config.clone(),
        ),
        (
            v(&["score", &tracklets, "--scene", &scene, "-o", &tracklets]),
            i.tracklets.clone(),
        ),
        (
            v(&["score", &tracklets, "--scene", &scene, "-o", &scene]),
            i.scene.clone(),
        ),
        (
            v(&["score", &tracklets, "--scene", &scene, "-o", &s(&hard)]),
            i.tracklets.clone(),
        ),
        (v(&["associate", &scores, "-o", &scores]), i.scores.clone()),
        (v(&["flow", "export", &scores, "-o", &scores]), i.scores.clone()),
        (
            v(&["replay", &plaza, "--max-frames", "3", "-o", &plaza]),
            i.plaza.clone(),
        ),
        (v(&["synth", "detections", &plaza, "-o", &plaza]), i.plaza.clone()),
        (
            v(&["synth", "smoke", "--config", &config, "-o", &config]),
            i.config.clone(),
        ),
        (
            v(&["synth", "town", "--config", &config, "--out-dir", &dir]),
            i.config.clone(),
        ),
        (
            v(&["synth", "plaza", "--config", &config, "--out-dir", &dir]),
            i.config.clone(),
        ),
        (v(&["ingest", "mot", "--gt", &gt, "-o", &gt]), i.gt.clone()),
        (
            v(&["ingest", "nocross", "--dir", &s(&town), "-o", &s(&town.join("gps.csv"))]),
            town.join("gps.csv"),
        ),
        (
            v(&[
                "ingest",
                "wildtrack",
                "--dir",
                &s(&plaza_dir),
                "--config",
                &s(&plaza_config),
                "-o",
                &s(&plaza_config),
            ]),
            plaza_config.clone(),
        ),
        (v(&["eval", "mot", "--gt", &gt, "--res", &gt, "-o", &gt]), i.gt.clone()),
        (
            v(&["eval", "tracklets", &tracklets, "--scene", &scene, "-o", &scene]),
            i.scene.clone(),
        ),
        (
            v(&["eval", "tracklets", &tracklets, "--scene", &scene, "--report", &dir]),
            i.tracklets.clone(),
        ),
        (
            v(&[
                "eval",
                "trajectories",
                &trajectories,
                "--tracklets",
                &tracklets,
                "--scene",
                &scene,
                "-o",
                &trajectories,
            ]),
            i.trajectories.clone(),
        ),
        (v(&["eval", "replay", &replay, "-o", &replay]), i.replay.clone()),
        (v(&["eval", "replay", &replay, "--report", &dir]), i.replay.clone()),
        (
            v(&[
                "experiment",
                "active",
                &plaza,
                "--actors",
                "1",
                "--seeds",
                "1",
                "--strategy",
                "wide",
                "--max-frames",
                "3",
                "--out-dir",
                &dir,
            ]),
            i.plaza.clone(),
        ),
    ];
    for (args, input) in &cases {
        refuses(args, input);
    }
    if let Some(pets) = data("pets2009") {
        let xml = i.path("a.xml");
        std::fs::write(&xml, "<dataset>\n<frame number=\"0\"><objectlist>\n<object id=\"1\"><box h=\"100\" w=\"40\" xc=\"300\" yc=\"300\"/></object>\n</objectlist></frame>\n</dataset>\n").unwrap();
        let calibration = pets.join("calibration/View_001.xml");
        refuses(
            &v(&[
                "ingest",
                "cvml",
                "--annotations",
                &s(&xml),
                "--calibration",
                &s(&calibration),
                "-o",
                &s(&xml),
            ]),
            &xml,
        );
    }
    assert!(std::fs::symlink_metadata(&link).unwrap().file_type().is_symlink());
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        let target = to.join(entry.file_name());
        if entry.file_type().unwrap().is_dir() {
            copy_dir(&entry.path(), &target);
        } else {
            std::fs::copy(entry.path(), target).unwrap();
        }
    }
}

/// Guards against `-o LINK` replacing the symlink itself instead of the file it names.
#[test]
fn writing_through_a_symlink_replaces_its_target() {
    let dir = scratch();
    let target = dir.path().join("smoke.mcap");
    std::fs::write(&target, b"old").unwrap();
    let link = dir.path().join("link.mcap");
    std::os::unix::fs::symlink("smoke.mcap", &link).unwrap();
    ok(&argus(["-q", "synth", "smoke", "-o", &s(&link)]));
    assert!(std::fs::symlink_metadata(&link).unwrap().file_type().is_symlink());
    assert!(std::fs::read(&target).unwrap().starts_with(b"\x89MCAP0\r\n"));
    // A dangling link: its target is made.
    let dangling = dir.path().join("dangling.mcap");
    std::os::unix::fs::symlink("new.mcap", &dangling).unwrap();
    ok(&argus(["-q", "synth", "smoke", "-o", &s(&dangling)]));
    assert!(dir.path().join("new.mcap").is_file());
    assert!(temporaries(dir.path()).is_empty());
}

/// Guards against a missing output folder being reported as the hidden temporary file's path.
#[test]
fn a_missing_output_folder_is_named() {
    let i = Inputs::new();
    let missing = i.path("missing");
    for args in [
        v(&["synth", "smoke", "-o", &s(&missing.join("s.mcap"))]),
        v(&["flow", "export", &s(&i.scores), "-o", &s(&missing.join("g.txt"))]),
        v(&[
            "eval",
            "mot",
            "--gt",
            &s(&i.gt),
            "--res",
            &s(&i.gt),
            "-o",
            &s(&missing.join("m.mcap")),
        ]),
    ] {
        let o = argus(&args);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(
            err.contains(&format!("the output folder {} does not exist", missing.display())),
            "{args:?}: {err}"
        );
        assert!(!err.contains(".argus-"), "{err}");
    }
    // A device is not replaced (root could rename over /dev/full).
    let o = argus(["synth", "smoke", "-o", "/dev/full"]);
    assert!(
        stderr(&o).contains("/dev/full: exists and is not a regular file"),
        "{}",
        stderr(&o)
    );
}

/// Guards against one output getting another file mode (flow export wrote 0600, the others 0644).
#[test]
fn every_output_has_the_mode_of_an_ordinary_file() {
    use std::os::unix::fs::PermissionsExt;
    let i = Inputs::new();
    let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
    let plain_file = i.path("plain");
    std::fs::write(&plain_file, b"").unwrap();
    let plain_dir = i.path("plain-dir");
    std::fs::create_dir(&plain_dir).unwrap();
    let (file_mode, dir_mode) = (mode(&plain_file), mode(&plain_dir));
    let out = i.path("out");
    std::fs::create_dir(&out).unwrap();
    ok(&argus(["-q", "synth", "smoke", "-o", &s(&out.join("smoke.mcap"))]));
    ok(&argus([
        "-q",
        "flow",
        "export",
        &s(&i.scores),
        "-o",
        &s(&out.join("graph.txt")),
    ]));
    ok(&argus([
        "-q",
        "eval",
        "tracklets",
        &s(&i.tracklets),
        "--scene",
        &s(&i.scene),
        "--report",
        &s(&out.join("report")),
    ]));
    ok(&argus([
        "-q",
        "synth",
        "town",
        "--cameras",
        "2",
        "--duration-min",
        "0.5",
        "--out-dir",
        &s(&out.join("town")),
    ]));
    let mut stack = vec![out];
    let mut files = 0;
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                assert_eq!(mode(&p), dir_mode, "{}", p.display());
                stack.push(p);
            } else {
                assert_eq!(mode(&p), file_mode, "{}", p.display());
                files += 1;
            }
        }
    }
    assert!(files > 8, "{files} files");
}

/// Asserts a refused input: exit 2, every fragment in the one line of stderr, no output.
#[track_caller]
fn refused(args: &[String], fragments: &[&str], out: &Path) {
    let o = argus(args);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
    for f in fragments {
        assert!(err.contains(f), "{args:?}: {f:?} not in {err}");
    }
    assert!(!out.exists(), "{args:?}: an output was written");
}

/// Guards against a stage reading a file of the wrong stage as its input and reporting nothing wrong
/// ("0 trajectories"), and against tracklets evaluated or scored against another scene.
#[test]
fn stages_refuse_files_of_the_wrong_kind_and_of_another_scene() {
    let i = Inputs::new();
    let out = i.path("out.mcap");
    let o = s(&out);
    let (scene, tracklets, plaza) = (s(&i.scene), s(&i.tracklets), s(&i.plaza));
    let scene_file = "scene.mcap is a scene file (written by argus ingest nocross)";
    refused(
        &v(&["associate", &scene, "-o", &o]),
        &[scene_file, "; associate reads scores (argus score's output)"],
        &out,
    );
    refused(
        &v(&["associate", &tracklets, "-o", &o]),
        &["tracklets.mcap is a tracklets file (written by argus tracklets); associate reads scores"],
        &out,
    );
    refused(
        &v(&["flow", "export", &scene, "-o", &o]),
        &[scene_file, "flow export reads scores"],
        &out,
    );
    refused(
        &v(&[
            "eval",
            "trajectories",
            &tracklets,
            "--tracklets",
            &tracklets,
            "--scene",
            &scene,
            "-o",
            &o,
        ]),
        &[
            "is a tracklets file",
            "eval trajectories reads trajectories (argus associate's output)",
        ],
        &out,
    );
    refused(
        &v(&["eval", "tracklets", &scene, "--scene", &scene, "-o", &o]),
        &[scene_file, "eval tracklets reads tracklets (argus tracklets' output)"],
        &out,
    );
    refused(
        &v(&["tracklets", &tracklets, "-o", &o]),
        &["is a tracklets file", "tracklets reads scene"],
        &out,
    );
    refused(&v(&["replay", &tracklets, "-o", &o]), &["replay reads scene"], &out);
    refused(
        &v(&["eval", "replay", &plaza, "-o", &o]),
        &["eval replay reads replay"],
        &out,
    );
    // A file without provenance is judged by its channels.
    let bare = i.path("bare.mcap");
    write_raw_mcap(&bare, "argus.Camera", b"{}", "/scene/cameras", &[]);
    refused(
        &v(&["associate", &s(&bare), "-o", &o]),
        &["bare.mcap is a scene file (it has /scene/cameras and no argus stage in its provenance)"],
        &out,
    );
    // Tracklets of the town against the plaza: refused, unless forced.
    let mismatch = "tracklets.mcap was not made from";
    refused(
        &v(&["eval", "tracklets", &tracklets, "--scene", &plaza, "-o", &o]),
        &[mismatch, "plaza.mcap", "pass --force-mismatch"],
        &out,
    );
    refused(
        &v(&["score", &tracklets, "--scene", &plaza, "-o", &o]),
        &[mismatch, "pass --force-mismatch"],
        &out,
    );
    let forced = argus([
        "eval",
        "tracklets",
        &tracklets,
        "--scene",
        &plaza,
        "--force-mismatch",
        "-o",
        &o,
    ]);
    assert!(
        stderr(&forced).contains("used together anyway (--force-mismatch)"),
        "{}",
        stderr(&forced)
    );
    // Every link of the pipeline's own chain is accepted.
    ok(&argus(["-q", "eval", "tracklets", &tracklets, "--scene", &scene]));
    ok(&argus([
        "-q",
        "eval",
        "trajectories",
        &s(&i.trajectories),
        "--tracklets",
        &tracklets,
        "--scene",
        &scene,
    ]));
}

/// Guards against NaN, infinity or an out-of-range number in a flag or a TOML key silently becoming the
/// default: each is an error naming the flag or key, and nothing is written.
#[test]
fn bad_numbers_are_refused_where_they_enter() {
    let i = Inputs::new();
    let out = i.path("out.mcap");
    let o = s(&out);
    let (scene, tracklets, scores, plaza) = (s(&i.scene), s(&i.tracklets), s(&i.scores), s(&i.plaza));
    let toml = |name: &str, text: &str| {
        let p = i.path(name);
        std::fs::write(&p, text).unwrap();
        s(&p)
    };
    let margin = toml("margin.toml", "margin_nats = nan\n");
    let zoom = toml("zoom.toml", "[camera]\nzoom_max = inf\n");
    let finite = "is not a finite number; expected a finite value";
    let town_dir = s(&i.path("town"));
    let cases: Vec<(Vec<String>, String)> = vec![
        (
            v(&["tracklets", &scene, "-o", &o, "--margin-nats", "nan"]),
            format!("--margin-nats: NaN {finite}"),
        ),
        (
            v(&["tracklets", &scene, "-o", &o, "--gate-probability", "nan"]),
            format!("--gate-probability: NaN {finite}"),
        ),
        (
            v(&["tracklets", &scene, "-o", &o, "--config", &margin]),
            format!("margin.toml: parameter margin_nats: NaN {finite}"),
        ),
        (
            v(&["tracklets", &scene, "-o", &o, "--gate-probability", "2"]),
            "gate_probability must lie in (0, 1), got 2".into(),
        ),
        (
            v(&[
                "score",
                &tracklets,
                "--scene",
                &scene,
                "-o",
                &o,
                "--window-sigmas",
                "inf",
            ]),
            format!("--window-sigmas: inf {finite}"),
        ),
        (
            v(&["associate", &scores, "-o", &o, "--viz-lifetime-s=-inf"]),
            format!("--viz-lifetime-s: -inf {finite}"),
        ),
        (
            v(&["replay", &plaza, "-o", &o, "--zoom-max", "inf"]),
            format!("--zoom-max: inf {finite}"),
        ),
        (
            v(&["replay", &plaza, "-o", &o, "--config", &zoom]),
            format!("zoom.toml: parameter camera.zoom_max: inf {finite}"),
        ),
        (
            v(&["synth", "smoke", "-o", &o, "--duration-s", "nan"]),
            format!("--duration-s: NaN {finite}"),
        ),
        (
            v(&["synth", "detections", &plaza, "-o", &o, "--miss-rate", "nan"]),
            format!("--miss-rate: NaN {finite}"),
        ),
        (
            v(&["ingest", "mot", "--gt", &s(&i.gt), "-o", &o, "--frame-rate-hz", "inf"]),
            format!("--frame-rate-hz: inf {finite}"),
        ),
        (
            v(&[
                "eval",
                "tracklets",
                &tracklets,
                "--scene",
                &scene,
                "-o",
                &o,
                "--max-iou-distance",
                "nan",
            ]),
            format!("--max-iou-distance: NaN {finite}"),
        ),
        (
            v(&["synth", "town", "--out-dir", &town_dir, "--duration-min", "nan"]),
            format!("--duration-min: NaN {finite}"),
        ),
        (
            v(&["synth", "town", "--out-dir", &town_dir, "--duration-min=-1"]),
            "duration_min (minutes) must be a positive number, got -1".into(),
        ),
        (
            v(&["synth", "plaza", "--out-dir", &town_dir, "--duration-s", "inf"]),
            format!("--duration-s: inf {finite}"),
        ),
    ];
    for (args, expected) in &cases {
        refused(args, &[expected], &out);
        assert!(!i.path("town").exists(), "{args:?}");
    }
}

/// A running argus child, with the folder it writes into.
fn spawn(args: &[String]) -> std::process::Child {
    Command::new(ARGUS)
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("starting argus")
}

/// Waits until `child` has a temporary in `dir` (it is writing), at most 60 s.
fn wait_for_temporary(child: &std::process::Child, dir: &Path) {
    let start = Instant::now();
    let prefix = format!(".argus-{}-", child.id());
    while !temporaries(dir).iter().any(|n| n.starts_with(&prefix)) {
        assert!(start.elapsed() < Duration::from_secs(60), "no temporary after 60 s");
        std::thread::sleep(Duration::from_millis(10));
    }
    // Let it write into the temporary for a moment.
    std::thread::sleep(Duration::from_millis(200));
}

/// The write end of the FIFO at `path`, once its reader has opened it (at most 60 s).
fn fifo_writer(path: &Path) -> std::fs::File {
    use std::os::unix::fs::OpenOptionsExt;
    let start = Instant::now();
    loop {
        // Without a reader, a non-blocking open for writing fails (ENXIO) rather than waiting.
        match std::fs::OpenOptions::new()
            .write(true)
            .custom_flags(libc::O_NONBLOCK)
            .open(path)
        {
            Ok(f) => return f,
            Err(e) => assert!(
                start.elapsed() < Duration::from_secs(60),
                "no reader of {} after 60 s: {e}",
                path.display()
            ),
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

fn signal(child: &std::process::Child, signal: i32) {
    let pid = libc::pid_t::try_from(child.id()).unwrap();
    // SAFETY: sending a signal to our own child.
    assert_eq!(unsafe { libc::kill(pid, signal) }, 0);
}

/// Long enough to be interrupted while writing: a town of an hour (tens of seconds in a debug build).
fn long_town(out: &Path) -> Vec<String> {
    v(&[
        "synth",
        "town",
        "--cameras",
        "4",
        "--duration-min",
        "60",
        "--out-dir",
        &s(out),
    ])
}

/// Guards against SIGINT and SIGTERM leaving the hidden temporary (up to 75 MB) beside the output, and
/// against SIGKILL's leftovers staying forever.
#[test]
fn signals_remove_the_temporaries_and_the_next_run_sweeps_a_killed_ones() {
    let dir = scratch();
    // SIGINT while synth town writes its folder's files.
    let mut child = spawn(&long_town(&dir.path().join("town")));
    wait_for_temporary(&child, dir.path());
    let detections = dir.path().join(&temporaries(dir.path())[0]).join("detections.csv");
    let start = Instant::now();
    while std::fs::metadata(&detections).map_or(true, |m| m.len() == 0) {
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "no detections written after 60 s"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    signal(&child, libc::SIGINT);
    assert_eq!(child.wait().unwrap().code(), Some(130));
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        0,
        "{:?}",
        temporaries(dir.path())
    );

    // SIGTERM while an MCAP stage streams its output: ingest of a town whose detections come through a FIFO
    // that this test holds open, so the stage is still writing when the signal comes, however fast the build.
    let town = scratch();
    let town_dir = town.path().join("town");
    ok(&argus([
        "-q",
        "synth",
        "town",
        "--cameras",
        "4",
        "--duration-min",
        "2",
        "--out-dir",
        &s(&town_dir),
    ]));
    let detections = town_dir.join("detections.csv");
    let rows = std::fs::read_to_string(&detections).unwrap();
    std::fs::remove_file(&detections).unwrap();
    let fifo = std::ffi::CString::new(s(&detections)).unwrap();
    // SAFETY: a NUL-terminated path.
    assert_eq!(unsafe { libc::mkfifo(fifo.as_ptr(), 0o600) }, 0);
    let mut child = spawn(&v(&[
        "ingest",
        "nocross",
        "--dir",
        &s(&town_dir),
        "-o",
        &s(&dir.path().join("scene.mcap")),
    ]));
    let mut writer = fifo_writer(&detections);
    let head: String = rows.lines().take(50).map(|l| format!("{l}\n")).collect();
    std::io::Write::write_all(&mut writer, head.as_bytes()).unwrap();
    wait_for_temporary(&child, dir.path());
    signal(&child, libc::SIGTERM);
    assert_eq!(child.wait().unwrap().code(), Some(143));
    drop(writer);
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        0,
        "{:?}",
        temporaries(dir.path())
    );

    // SIGKILL leaves the temporary; the next argus writing there removes it and says so.
    let mut child = spawn(&long_town(&dir.path().join("town")));
    wait_for_temporary(&child, dir.path());
    child.kill().unwrap();
    child.wait().unwrap();
    let left = temporaries(dir.path());
    assert_eq!(left.len(), 1, "{left:?}");
    let o = argus(["synth", "smoke", "-o", &s(&dir.path().join("smoke.mcap"))]);
    ok(&o);
    assert!(
        stderr(&o).contains(&format!(
            "removed {}, left by argus process {}",
            dir.path().join(&left[0]).display(),
            child.id()
        )),
        "{}",
        stderr(&o)
    );
    assert!(temporaries(dir.path()).is_empty(), "{:?}", temporaries(dir.path()));
}

/// A small tmpfs, filled up, unmounted when dropped; `None` (and a note) where mounting is not permitted.
struct FullDisk {
    dir: tempfile::TempDir,
}

impl FullDisk {
    fn mount() -> Option<Self> {
        let dir = scratch();
        let mounted = Command::new("mount")
            .args(["-t", "tmpfs", "-o", "size=512k", "tmpfs"])
            .arg(dir.path())
            .stderr(Stdio::null())
            .status()
            .is_ok_and(|s| s.success());
        if !mounted {
            eprintln!("skipped: cannot mount a tmpfs (needs root) to fill a disk");
            return None;
        }
        let disk = FullDisk { dir };
        let mut filler = std::fs::File::create(disk.path().join("filler")).unwrap();
        let block = vec![0u8; 4096];
        while std::io::Write::write_all(&mut filler, &block).is_ok() {}
        Some(disk)
    }

    fn path(&self) -> &Path {
        self.dir.path()
    }
}

impl Drop for FullDisk {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(self.dir.path()).status();
    }
}

/// Guards against a full disk being reported as "I/O error from writing, or reading a compression
/// stream" and against partial outputs (a report with `.coverage_cam_3.svg.tmp`, an empty town folder).
#[test]
fn a_full_disk_is_named_and_leaves_nothing() {
    let Some(disk) = FullDisk::mount() else {
        return;
    };
    let i = Inputs::new();
    let at = |name: &str| s(&disk.path().join(name));
    for args in [
        v(&["synth", "smoke", "-o", &at("smoke.mcap")]),
        v(&["tracklets", &s(&i.scene), "-o", &at("tracklets.mcap")]),
        v(&["flow", "export", &s(&i.scores), "-o", &at("graph.txt")]),
        v(&[
            "synth",
            "town",
            "--cameras",
            "2",
            "--duration-min",
            "1",
            "--out-dir",
            &at("town"),
        ]),
        v(&[
            "eval",
            "tracklets",
            &s(&i.tracklets),
            "--scene",
            &s(&i.scene),
            "--report",
            &at("report"),
        ]),
    ] {
        let o = argus(&args);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains("No space left on device"), "{args:?}: {err}");
        assert!(err.contains(&s(disk.path())), "{args:?}: the path is not named: {err}");
        let left: Vec<_> = std::fs::read_dir(disk.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .filter(|n| n != "filler")
            .collect();
        assert!(left.is_empty(), "{args:?}: left {left:?}");
    }
}

/// Guards against a report folder being mixed with an older one's files (a stale `coverage_cam_9.svg`)
/// and against replacing a folder of other things.
#[test]
fn an_output_folder_is_replaced_whole_and_only_by_its_own_kinds_of_files() {
    let i = Inputs::new();
    let report = i.path("report");
    std::fs::create_dir(&report).unwrap();
    std::fs::write(report.join("coverage_cam_9.svg"), "<svg/>").unwrap();
    let args = v(&[
        "-q",
        "eval",
        "tracklets",
        &s(&i.tracklets),
        "--scene",
        &s(&i.scene),
        "--report",
        &s(&report),
    ]);
    ok(&argus(&args));
    assert!(report.join("metrics.json").is_file());
    assert!(
        !report.join("coverage_cam_9.svg").exists(),
        "the old report's file stayed"
    );
    std::fs::write(report.join("keep.mcap"), "mine").unwrap();
    let o = argus(&args);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("exists and holds files this command does not write (*.mcap); refusing to replace it"),
        "{}",
        stderr(&o)
    );
    assert_eq!(std::fs::read(report.join("keep.mcap")).unwrap(), b"mine");
    assert!(temporaries(i.dir.path()).is_empty(), "{:?}", temporaries(i.dir.path()));
}
