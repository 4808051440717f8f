//! Progress on stderr: plain lines with `--progress always` when stderr is a pipe (as here), nothing by
//! default off a terminal, nothing with `-q`; each stage counts in its own unit, to its real length, and
//! never changes a byte of its output.

use crate::support::{argus, ok, scratch, stderr, stdout};

fn synth_town(dir: &std::path::Path, flags: &[&str]) -> String {
    let mut args: Vec<&std::ffi::OsStr> = flags.iter().map(|f| f.as_ref()).collect();
    args.extend(["synth", "town", "--duration-min", "2", "--out-dir"].map(std::ffi::OsStr::new));
    args.push(dir.as_os_str());
    let o = argus(args);
    ok(&o);
    stderr(&o)
}

#[test]
fn progress_always_writes_plain_lines_to_a_pipe_and_quiet_writes_none() {
    let dir = scratch();
    let text = synth_town(&dir.path().join("a"), &["--progress", "always"]);
    let lines: Vec<&str> = text.lines().filter(|l| l.starts_with("synth town: ")).collect();
    assert!(lines.len() >= 2, "a first and a last line: {text}");
    // Two minutes at the town's frame rate, counted in frames, ending at 100 %.
    let last = lines.last().unwrap();
    assert!(last.contains(" frames (100%)"), "{text}");
    let total = last["synth town: ".len()..].split(' ').next().unwrap();
    let (done, len) = total.split_once('/').unwrap();
    assert_eq!(done, len, "{last}");
    assert!(
        !text.contains('\r') && !text.contains('\u{1b}'),
        "plain lines, no terminal codes: {text:?}"
    );

    let text = synth_town(&dir.path().join("b"), &[]);
    assert!(
        !text.contains("synth town: "),
        "auto draws nothing off a terminal: {text}"
    );
    let text = synth_town(&dir.path().join("c"), &["-q", "--progress", "always"]);
    assert!(text.is_empty(), "-q draws nothing: {text}");
}

/// Runs argus three ways: `--progress always` (stderr a pipe), plain, and `-q --progress always`. Returns
/// the first's stderr after checking that all three print the same stdout (progress never changes output)
/// and that `-q` draws no line of `what`.
fn progress_of(args: &[&std::ffi::OsStr], what: &str) -> String {
    let with = |flags: &[&str]| {
        let mut all: Vec<&std::ffi::OsStr> = flags.iter().map(|f| f.as_ref()).collect();
        all.extend_from_slice(args);
        argus(all)
    };
    let (shown, plain, quiet) = (
        with(&["--progress", "always"]),
        with(&[]),
        with(&["-q", "--progress", "always"]),
    );
    assert_eq!(shown.status.code(), plain.status.code(), "{}", stderr(&shown));
    assert_eq!(shown.stdout, plain.stdout, "progress changes no output byte");
    assert_eq!(quiet.stdout, plain.stdout, "-q changes no output byte");
    assert!(
        !stderr(&quiet).lines().any(|l| is_progress(l, what)),
        "-q draws nothing: {}",
        stderr(&quiet)
    );
    assert!(
        !stderr(&plain).lines().any(|l| is_progress(l, what)),
        "auto draws nothing off a terminal: {}",
        stderr(&plain)
    );
    stderr(&shown)
}

/// A plain progress line of `what` (a command's own notes may start with its name too).
fn is_progress(line: &str, what: &str) -> bool {
    line.strip_prefix(what).is_some_and(|rest| rest.starts_with(": ")) && line.contains(" elapsed")
}

/// The plain progress lines of `what`, checked to end at `done` of `done` (100 %) in `unit`.
#[track_caller]
fn assert_finished(text: &str, what: &str, done: u64, unit: &str) {
    let lines: Vec<&str> = text.lines().filter(|l| is_progress(l, what)).collect();
    let last = lines
        .last()
        .unwrap_or_else(|| panic!("no progress line of {what}: {text}"));
    assert!(
        last.starts_with(&format!("{what}: {done}/{done} {unit} (100%)")),
        "{what} ends at {done}/{done} {unit}: {text}"
    );
    assert!(
        !text.contains('\r') && !text.contains('\u{1b}'),
        "plain lines: {text:?}"
    );
}

const TOWN_SCENE: &str = "fixtures/golden/town-scene.mcap";
const TOWN_TRACKLETS: &str = "fixtures/golden/town-tracklets.mcap";

/// A file's message count on the topics `keep` accepts, as `argus info --json` gives it.
fn messages_of(path: &str, keep: impl Fn(&str) -> bool) -> u64 {
    let o = argus(["info", "--json", path]);
    ok(&o);
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).expect("info --json prints JSON");
    v["channels"]
        .as_array()
        .expect("channels")
        .iter()
        .filter(|c| keep(c["topic"].as_str().expect("a topic")))
        .map(|c| c["count"].as_u64().expect("a count"))
        .sum()
}

#[test]
fn validate_and_diff_count_messages() {
    let total = messages_of(TOWN_SCENE, |_| true);
    assert!(total > 100, "{total}");
    let text = progress_of(&["validate".as_ref(), TOWN_SCENE.as_ref()], "validate");
    assert_finished(&text, "validate", total, "messages");
    let text = progress_of(&["diff".as_ref(), TOWN_SCENE.as_ref(), TOWN_SCENE.as_ref()], "diff");
    assert_finished(&text, "diff", total, "messages");
    // The last progress line comes before the command's own note.
    let lines: Vec<&str> = text.lines().collect();
    let note = lines.iter().position(|l| l.ends_with("are equal")).expect("the note");
    let last_progress = lines
        .iter()
        .rposition(|l| is_progress(l, "diff"))
        .expect("a progress line");
    assert!(last_progress < note, "{text}");
    // Only the topics compared are counted.
    let detections = messages_of(TOWN_SCENE, |t| t == "/scene/detections");
    assert!(detections > 0, "the scene has detections");
    let args = ["diff", TOWN_SCENE, TOWN_SCENE, "--topic", "/scene/detections"].map(std::ffi::OsStr::new);
    let text = progress_of(&args, "diff");
    assert_finished(&text, "diff", detections, "messages");
}

#[test]
fn eval_mot_counts_sequences() {
    let dir = scratch();
    let out = dir.path().join("mot");
    ok(&argus([
        "-q".as_ref(),
        "export".as_ref(),
        "mot".as_ref(),
        TOWN_TRACKLETS.as_ref(),
        "--scene".as_ref(),
        TOWN_SCENE.as_ref(),
        "--out-dir".as_ref(),
        out.as_os_str(),
    ]));
    let mut args: Vec<std::ffi::OsString> = vec!["eval".into(), "mot".into()];
    let mut sequences = 0;
    for camera in ["cam_1", "cam_2"] {
        args.extend(["--gt".into(), out.join(camera).join("gt/gt.txt").into()]);
        args.extend(["--res".into(), out.join(camera).join("res.txt").into()]);
        sequences += 1;
    }
    let args: Vec<&std::ffi::OsStr> = args.iter().map(|a| a.as_os_str()).collect();
    let text = progress_of(&args, "eval mot");
    assert_finished(&text, "eval mot", sequences, "sequences");
}

#[test]
fn experiment_counts_replays() {
    let dir = scratch();
    let out = dir.path().join("experiment");
    let args: Vec<&std::ffi::OsStr> = [
        "experiment",
        "active",
        "fixtures/golden/plaza-scene.mcap",
        "--actors",
        "1..2",
        "--seeds",
        "2",
        "--strategy",
        "wide,all-shared",
        "--max-frames",
        "10",
        "--json",
        "--out-dir",
    ]
    .iter()
    .map(std::ffi::OsStr::new)
    .chain([out.as_os_str()])
    .collect();
    // Each of the three runs replaces the folder: the same --json rows each time.
    let text = progress_of(&args, "experiment active");
    // 2 actor counts × 2 seeds × 2 strategies.
    assert_finished(&text, "experiment active", 8, "replays");
}

#[test]
fn tracklets_count_cameras_score_its_reading_steps_and_writing_and_associate_components() {
    let dir = scratch();
    let (tracklets, scores, trajectories) = (
        dir.path().join("tracklets.mcap"),
        dir.path().join("scores.mcap"),
        dir.path().join("trajectories.mcap"),
    );
    let args = [
        "tracklets".as_ref(),
        TOWN_SCENE.as_ref(),
        "-o".as_ref(),
        tracklets.as_os_str(),
    ];
    let text = progress_of(&args, "tracklets");
    // The golden town has two cameras.
    assert_finished(&text, "tracklets", 2, "cameras");
    let args = [
        "score".as_ref(),
        tracklets.as_os_str(),
        "--scene".as_ref(),
        TOWN_SCENE.as_ref(),
        "-o".as_ref(),
        scores.as_os_str(),
    ];
    let text = progress_of(&args, "score: reading");
    let scene_topics = [
        "/scene/cameras",
        "/scene/areas",
        "/scene/area_links",
        "/scene/transits",
        "/scene/gps",
        "/scene/identities",
    ];
    let read = messages_of(&tracklets.to_string_lossy(), |t| t == "/tracklets")
        + messages_of(TOWN_SCENE, |t| scene_topics.contains(&t));
    assert_finished(&text, "score: reading", read, "messages");
    // Learning's 4 steps, applying's 3, drawing the links.
    assert!(
        text.lines().any(|l| l.starts_with("score: 8/8 steps (100%)")),
        "score ends at 8/8 steps: {text}"
    );
    let written = messages_of(&scores.to_string_lossy(), |t| {
        ["/score/tracklets", "/score/links", "/viz/score"].contains(&t)
    });
    assert_finished(&text, "score: writing", written, "messages");
    let args = [
        "associate".as_ref(),
        scores.as_os_str(),
        "-o".as_ref(),
        trajectories.as_os_str(),
    ];
    let text = progress_of(&args, "associate");
    let o = argus([
        "cat".as_ref(),
        trajectories.as_os_str(),
        "--topic".as_ref(),
        "/associate/stats".as_ref(),
    ]);
    ok(&o);
    let stats: serde_json::Value = serde_json::from_str(stdout(&o).trim()).unwrap();
    let components = stats["data"]["components"].as_u64().expect("the component count");
    assert!(components > 1, "{stats}");
    assert_finished(&text, "associate", components, "components");
}

#[test]
fn eval_tracklets_and_export_count_the_messages_they_read() {
    let tracklets = messages_of(TOWN_TRACKLETS, |t| t == "/tracklets");
    // The golden town's truth is its labelled detections.
    let detections = messages_of(TOWN_SCENE, |t| t == "/scene/detections");
    assert!(tracklets > 0 && detections > 0);
    let args = [
        "eval".as_ref(),
        "tracklets".as_ref(),
        TOWN_TRACKLETS.as_ref(),
        "--scene".as_ref(),
        TOWN_SCENE.as_ref(),
    ];
    let text = progress_of(&args, "eval tracklets: /tracklets");
    assert_finished(&text, "eval tracklets: /tracklets", tracklets, "messages");
    assert_finished(&text, "eval tracklets: /scene/detections", detections, "messages");

    let dir = scratch();
    let out = dir.path().join("mot");
    let args = [
        "export".as_ref(),
        "mot".as_ref(),
        TOWN_TRACKLETS.as_ref(),
        "--scene".as_ref(),
        TOWN_SCENE.as_ref(),
        "--out-dir".as_ref(),
        out.as_os_str(),
    ];
    // Each run replaces the folder the one before wrote.
    let text = progress_of(&args, "export mot: /scene/detections");
    assert_finished(&text, "export mot: /tracklets", tracklets, "messages");
    assert_finished(&text, "export mot: /scene/detections", detections, "messages");
}

#[test]
fn replay_counts_frames_and_eval_replay_the_messages_it_reads() {
    let dir = scratch();
    let out = dir.path().join("replay.mcap");
    let args = [
        "replay".as_ref(),
        "fixtures/golden/plaza-scene.mcap".as_ref(),
        "--max-frames".as_ref(),
        "12".as_ref(),
        "-o".as_ref(),
        out.as_os_str(),
    ];
    let text = progress_of(&args, "replay");
    assert_finished(&text, "replay", 12, "frames");

    const REPLAY: &str = "fixtures/golden/plaza-replay.mcap";
    let frames = messages_of(REPLAY, |t| t == "/replay/frames");
    let targets = messages_of(REPLAY, |t| t == "/replay/targets");
    assert!(frames > 0 && targets > 0);
    let args = ["eval".as_ref(), "replay".as_ref(), REPLAY.as_ref()];
    let text = progress_of(&args, "eval replay: /replay/frames");
    assert_finished(&text, "eval replay: /replay/frames", frames, "messages");
    assert_finished(&text, "eval replay: /replay/targets", targets, "messages");
}
