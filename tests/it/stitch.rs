//! Past one machine for a network too large for one job: `argus associate --windows N --window K` on
//! overlapping time windows, `argus stitch` of the windows, against the single run.

use argus::associate::{AssociationStats, Trajectory};
use argus::log::LogReader;
use argus::score::{LinkScore, TrackletScore};
use std::collections::{BTreeMap, BTreeSet};
use std::ffi::OsString;
use std::path::{Path, PathBuf};

use crate::support::{argus, ok, scratch, stderr};

/// A town of 6 cameras × 4 minutes (seed 5) through tracklets and score: the scores file.
fn scores(dir: &Path) -> PathBuf {
    scores_of(dir, &["--cameras", "6", "--duration-min", "4", "--seed", "5"])
}

fn scores_of(dir: &Path, flags: &[&str]) -> PathBuf {
    let (raw, scene, tracklets, scores) = (
        dir.join("town"),
        dir.join("scene.mcap"),
        dir.join("tracklets.mcap"),
        dir.join("scores.mcap"),
    );
    let mut synth: Vec<OsString> = vec!["-q".into(), "synth".into(), "town".into()];
    synth.extend(flags.iter().map(OsString::from));
    synth.extend(["--out-dir".into(), raw.clone().into()]);
    ok(&argus(synth));
    run(&[
        "ingest".as_ref(),
        "nocross".as_ref(),
        "--dir".as_ref(),
        raw.as_os_str(),
        "-o".as_ref(),
        scene.as_os_str(),
    ]);
    run(&[
        "tracklets".as_ref(),
        scene.as_os_str(),
        "-o".as_ref(),
        tracklets.as_os_str(),
    ]);
    run(&[
        "score".as_ref(),
        tracklets.as_os_str(),
        "--scene".as_ref(),
        scene.as_os_str(),
        "-o".as_ref(),
        scores.as_os_str(),
    ]);
    scores
}

fn run(args: &[&std::ffi::OsStr]) {
    ok(&argus(std::iter::once("-q".as_ref()).chain(args.iter().copied())));
}

/// Window `k` of `n` of `scores` with `overlap_s`: the file.
fn window(dir: &Path, scores: &Path, n: usize, k: usize, overlap_s: f64) -> PathBuf {
    let (o, out) = try_window(dir, scores, n, k, overlap_s);
    ok(&o);
    out
}

/// `argus associate --windows n --window k` of `scores`: the command's output and the output's path.
fn try_window(dir: &Path, scores: &Path, n: usize, k: usize, overlap_s: f64) -> (std::process::Output, PathBuf) {
    let out = dir.join(format!("window-{k}-of-{n}-{overlap_s}.mcap"));
    let o = argus([
        OsString::from("-q"),
        "associate".into(),
        scores.into(),
        "--windows".into(),
        n.to_string().into(),
        "--window".into(),
        k.to_string().into(),
        "--overlap-s".into(),
        overlap_s.to_string().into(),
        "-o".into(),
        out.clone().into(),
    ]);
    (o, out)
}

/// `argus stitch` of `windows`: the output's path and the command's output.
fn stitch(dir: &Path, windows: &[PathBuf], name: &str) -> (PathBuf, std::process::Output) {
    let out = dir.join(name);
    let mut args: Vec<OsString> = vec!["stitch".into()];
    args.extend(windows.iter().map(OsString::from));
    args.extend(["-o".into(), out.clone().into()]);
    (out, argus(args))
}

fn read<T: argus::log::Record>(path: &Path, topic: &str) -> Vec<T> {
    let r = LogReader::open(path).unwrap();
    let records = r.read::<T>(topic).unwrap().map(|m| m.unwrap().record).collect();
    records
}

fn raw(path: &Path, topic: &str) -> Vec<(u64, Vec<u8>)> {
    let r = LogReader::open(path).unwrap();
    let messages = r
        .raw_messages(Some(&[topic]))
        .unwrap()
        .map(|m| {
            let m = m.unwrap();
            (m.log_time_ns, m.data)
        })
        .collect();
    messages
}

/// The trajectories with their links' margins set to 0 (a margin is its deciding window's).
fn without_margins(mut trajectories: Vec<Trajectory>) -> Vec<Trajectory> {
    for t in &mut trajectories {
        for l in &mut t.links {
            l.margin = 0.0;
        }
    }
    trajectories
}

/// With an overlap past the longest candidate link's gap, every window decides its own tracklets as the
/// whole network's optimum does on this town (not a guarantee: docs/scale.md), so the stitch of 1 (the
/// whole), 2, 3 or 4 windows is the single run: the same trajectories, costs and drawing, and the
/// optimum's total cost.
#[test]
fn stitched_windows_overlapping_past_the_longest_link_give_the_single_run() {
    let dir = scratch();
    let d = dir.path();
    let scores = scores(d);
    let single = d.join("single.mcap");
    run(&[
        "associate".as_ref(),
        scores.as_os_str(),
        "-o".as_ref(),
        single.as_os_str(),
    ]);
    let links: Vec<LinkScore> = read(&scores, "/score/links");
    let longest_s = links.iter().map(|l| l.gap_s).fold(0.0, f64::max);
    let overlap_s = longest_s.ceil() + 1.0;
    let expected: Vec<Trajectory> = read(&single, "/trajectories");
    let used = expected.iter().map(|t| t.links.len()).sum::<usize>();
    assert!(used > 20, "{used} links used: too few to say anything");
    let single_stats: Vec<AssociationStats> = read(&single, "/associate/stats");
    for n in [1, 2, 3, 4] {
        let windows: Vec<PathBuf> = (0..n).map(|k| window(d, &scores, n, k, overlap_s)).collect();
        let (out, o) = stitch(d, &windows, &format!("stitched-{n}.mcap"));
        ok(&o);
        let got: Vec<Trajectory> = read(&out, "/trajectories");
        assert_eq!(without_margins(got), without_margins(expected.clone()), "{n} windows");
        assert_eq!(
            raw(&out, "/viz/trajectories"),
            raw(&single, "/viz/trajectories"),
            "{n} windows"
        );
        let stats: Vec<AssociationStats> = read(&out, "/associate/stats");
        let (s, t) = (&stats[0], &single_stats[0]);
        assert_eq!(
            (
                s.tracklets,
                s.candidate_links,
                s.links_used,
                s.trajectories,
                s.tracklets_used,
                s.total_cost
            ),
            (
                t.tracklets,
                t.candidate_links,
                t.links_used,
                t.trajectories,
                t.tracklets_used,
                t.total_cost
            ),
            "{n} windows"
        );
        let p = LogReader::open(&out).unwrap().provenance().unwrap().unwrap();
        assert_eq!(p.stage, "stitch");
        assert!(p.diagnostics.is_empty(), "{:?}", p.diagnostics);
        let names: Vec<String> = p.inputs.iter().map(|i| i.name.clone()).collect();
        let given: Vec<String> = windows
            .iter()
            .map(|w| w.file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names, given);
        assert_eq!(
            p.sources.iter().map(|s| s.name.as_str()).collect::<Vec<_>>(),
            ["scores.mcap"]
        );
        assert!(
            p.params.get("window").is_none() && p.params["windows"] == n,
            "{}",
            p.params
        );
    }
    // The same windows stitched again give the same bytes.
    let windows: Vec<PathBuf> = (0..3).map(|k| window(d, &scores, 3, k, overlap_s)).collect();
    let (again, o) = stitch(d, &windows, "again.mcap");
    ok(&o);
    assert_eq!(
        std::fs::read(again).unwrap(),
        std::fs::read(d.join("stitched-3.mcap")).unwrap()
    );
}

/// With a small overlap the windows cut links and decide apart: the stitch still gives valid trajectories
/// (every tracklet on at most one, each link a candidate joining consecutive tracklets forward in time,
/// costs summed from the scores) and costs no less than the optimum; it says what it cut.
#[test]
fn stitched_windows_with_a_small_overlap_give_valid_trajectories() {
    let dir = scratch();
    let d = dir.path();
    let scores = scores(d);
    let single = d.join("single.mcap");
    run(&[
        "associate".as_ref(),
        scores.as_os_str(),
        "-o".as_ref(),
        single.as_os_str(),
    ]);
    let tracklets: BTreeMap<String, TrackletScore> = read::<TrackletScore>(&scores, "/score/tracklets")
        .into_iter()
        .map(|t| (t.tracklet_id.clone(), t))
        .collect();
    let candidates: BTreeMap<(String, String), f64> = read::<LinkScore>(&scores, "/score/links")
        .into_iter()
        .map(|l| ((l.from_tracklet_id, l.to_tracklet_id), l.cost))
        .collect();
    let optimum = read::<AssociationStats>(&single, "/associate/stats")[0].total_cost;
    for (n, overlap_s) in [(3, 20.0), (4, 5.0), (2, 0.0)] {
        let windows: Vec<PathBuf> = (0..n).map(|k| window(d, &scores, n, k, overlap_s)).collect();
        let (out, o) = stitch(d, &windows, &format!("small-{n}.mcap"));
        ok(&o);
        let trajectories: Vec<Trajectory> = read(&out, "/trajectories");
        let mut seen: BTreeSet<&str> = BTreeSet::new();
        let mut total = 0.0;
        for (i, t) in trajectories.iter().enumerate() {
            assert_eq!(t.trajectory_id, i as u64);
            assert_eq!(t.links.len() + 1, t.tracklet_ids.len());
            let path: Vec<&TrackletScore> = t.tracklet_ids.iter().map(|id| &tracklets[id]).collect();
            let mut cost = path[0].entry_cost + path[path.len() - 1].exit_cost;
            for (k, id) in t.tracklet_ids.iter().enumerate() {
                assert!(
                    seen.insert(id),
                    "{id} on two trajectories ({n} windows, overlap {overlap_s} s)"
                );
                cost += path[k].detection_cost;
                if let Some(l) = t.links.get(k) {
                    assert_eq!((&l.from_tracklet_id, &l.to_tracklet_id), (id, &t.tracklet_ids[k + 1]));
                    let key = (l.from_tracklet_id.clone(), l.to_tracklet_id.clone());
                    assert_eq!(candidates.get(&key), Some(&l.cost), "{key:?} is not a candidate link");
                    assert!(path[k + 1].start_ns >= path[k].start_ns, "{key:?} goes back in time");
                    cost += l.cost;
                }
            }
            assert_eq!(t.cost, cost, "trajectory {i}");
            total += t.cost;
        }
        assert!(total >= optimum - 1e-9, "{total} below the optimum {optimum}");
        let stats = &read::<AssociationStats>(&out, "/associate/stats")[0];
        assert_eq!(stats.total_cost, total);
        assert_eq!(stats.tracklets as usize, tracklets.len());
        assert_eq!(stats.candidate_links as usize, candidates.len());
        let p = LogReader::open(&out).unwrap().provenance().unwrap().unwrap();
        let cut = p.diagnostics.iter().find(|d| d.code == "link_past_window");
        assert!(cut.is_some_and(|c| c.count > 0), "{:?}", p.diagnostics);
        assert!(stderr(&o).contains("link_past_window"), "{}", stderr(&o));
    }
    // A stitched file is a trajectories file: eval reads it.
    let o = argus([
        OsString::from("eval"),
        "trajectories".into(),
        d.join("small-3.mcap").into(),
        "--tracklets".into(),
        d.join("tracklets.mcap").into(),
        "--scene".into(),
        d.join("scene.mcap").into(),
        "--json".into(),
    ]);
    ok(&o);
}

/// Windows of another cut, of other scores, missing or out of order, a file that is no window, and a
/// window that names none fail with one line naming the file and what was expected, and write nothing.
#[test]
fn stitch_refuses_windows_that_do_not_belong_together() {
    let dir = scratch();
    let d = dir.path();
    let scores = scores(d);
    let w: Vec<PathBuf> = (0..3).map(|k| window(d, &scores, 3, k, 60.0)).collect();
    let other_overlap = window(d, &scores, 3, 1, 30.0);
    let other_dir = d.join("other");
    std::fs::create_dir(&other_dir).unwrap();
    let other_scores = scores_of(&other_dir, &["--cameras", "6", "--duration-min", "3", "--seed", "9"]);
    let other = window(&other_dir, &other_scores, 3, 1, 60.0);
    let plain = d.join("plain.mcap");
    run(&[
        "associate".as_ref(),
        scores.as_os_str(),
        "-o".as_ref(),
        plain.as_os_str(),
    ]);
    let out = d.join("out.mcap");
    let fails = |windows: &[&PathBuf], expected: &[&str]| {
        let windows: Vec<PathBuf> = windows.iter().map(|p| p.to_path_buf()).collect();
        let (path, o) = stitch(d, &windows, "out.mcap");
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        let e = stderr(&o);
        for x in expected {
            assert!(e.contains(x), "expected {x:?} in: {e}");
        }
        assert_eq!(e.trim().lines().count(), 1, "{e}");
        assert!(!path.exists());
    };
    fails(
        &[&w[0], &other_overlap, &w[2]],
        &[
            "window-1-of-3-30.mcap: overlap_s = 30.0, but",
            "window-0-of-3-60.mcap has overlap_s = 60.0",
        ],
    );
    fails(
        &[&w[0], &other, &w[2]],
        &[
            "other/window-1-of-3-60.mcap: cut from [scores.mcap (",
            "expected windows of one scores file",
        ],
    );
    fails(
        &[&w[0], &w[2]],
        &["window-0-of-3-60.mcap: window 0 of 3; expected window 0 of 2"],
    );
    fails(
        &[&w[0], &w[2], &w[1]],
        &["window-2-of-3-60.mcap: window 2 of 3; expected window 1 of 3"],
    );
    fails(
        &[&w[0], &plain],
        &["plain.mcap: written by `associate`; expected a window of `argus associate --windows`"],
    );
    fails(
        &[&scores],
        &["scores.mcap: written by `score`; expected a window of `argus associate --windows`"],
    );
    let o = argus([
        OsString::from("associate"),
        scores.clone().into(),
        "--windows".into(),
        "3".into(),
        "--window".into(),
        "3".into(),
        "--overlap-s".into(),
        "60".into(),
        "-o".into(),
        out.clone().into(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("--window 3 names no window of --windows 3: expected 0 to 2"),
        "{}",
        stderr(&o)
    );
    assert!(!out.exists());
}

/// A window passes over the links out of tracklets outside it undecoded; the window that owns a link's
/// from-tracklet decodes it, and refuses a bad one as the single run does, naming the file, the message and
/// the field. So every link of the scores is checked by some window.
#[test]
fn a_bad_link_is_refused_by_the_window_that_owns_its_from_tracklet() {
    use argus::log::{LogWriter, Provenance, RecordKind};
    let dir = scratch();
    let scores = scores(dir.path());
    let tracklets: Vec<TrackletScore> = read(&scores, "/score/tracklets");
    let links: Vec<LinkScore> = read(&scores, "/score/links");
    // The cores of 2 windows meet at first + ⌊span / 2⌋ (as `argus associate --windows` cuts them).
    let first = tracklets.iter().map(|t| t.start_ns).min().unwrap();
    let last = tracklets.iter().map(|t| t.end_ns.max(t.start_ns)).max().unwrap();
    let boundary = first + (last + 1 - first) / 2;
    let overlap_s = 1.0;
    let tracklet = |id: &str| tracklets.iter().find(|t| t.tracklet_id == id).unwrap();
    // A link whose from-tracklet starts after window 0 ends: window 1 owns it, window 0 never holds it.
    let bad = links
        .iter()
        .position(|l| tracklet(&l.from_tracklet_id).start_ns > boundary + 1_000_000_000)
        .expect("a link out of a tracklet of the second half");

    let broken = dir.path().join("broken-scores.mcap");
    let mut w = LogWriter::create(&broken).unwrap();
    let mut t = w.channel::<TrackletScore>("/score/tracklets").unwrap();
    for s in &tracklets {
        w.write(&mut t, s.start_ns, s).unwrap();
    }
    let mut l = w.channel_of("/score/links", &RecordKind::of::<LinkScore>()).unwrap();
    for (k, link) in links.iter().enumerate() {
        let mut json = serde_json::to_value(link).unwrap();
        if k == bad {
            json["cost"] = serde_json::json!("cheap");
        }
        w.write_json(&mut l, 0, &serde_json::to_vec(&json).unwrap()).unwrap();
    }
    w.finish(&Provenance::new("score", &serde_json::json!({}))).unwrap();

    let (o, out) = try_window(dir.path(), &broken, 2, 0, overlap_s);
    ok(&o);
    assert!(out.exists());
    let (o, out) = try_window(dir.path(), &broken, 2, 1, overlap_s);
    assert!(!o.status.success(), "window 1 took the bad link");
    let message = stderr(&o);
    for needed in [broken.display().to_string(), "/score/links".into(), "cost".into()] {
        assert!(message.contains(&needed), "{needed} missing from: {message}");
    }
    assert!(!out.exists(), "a failed window left its output");
    let whole = argus([
        OsString::from("-q"),
        "associate".into(),
        broken.clone().into(),
        "-o".into(),
        dir.path().join("whole.mcap").into(),
    ]);
    assert!(!whole.status.success());
    assert_eq!(
        stderr(&whole),
        message,
        "the window refuses the link as the single run does"
    );
}
