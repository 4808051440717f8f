//! Past one machine: `argus split` by camera (and `argus ingest --shards`, which writes the same shards), the
//! stages on each shard, `argus merge`, against the single run.

use argus::log::LogReader;
use std::path::{Path, PathBuf};

use crate::support::{argus, ok, scratch, stderr};

/// One message: topic, schema name, schema bytes, sequence, log time, data.
type Message = (String, String, Vec<u8>, u32, u64, Vec<u8>);

/// Every message in file order (topic, schema name, schema bytes, sequence, log time, data) and the
/// channels in id order: what makes two files carry the same records byte for byte.
fn messages(path: &Path) -> Vec<Message> {
    let r = LogReader::open(path).unwrap();
    let mut channels = r.channels();
    channels.sort_by_key(|c| c.id);
    let mut out = Vec::new();
    for c in channels {
        for m in r.raw_messages(Some(&[c.topic.as_str()])).unwrap() {
            let m = m.unwrap();
            out.push((
                c.topic.clone(),
                c.schema_name.clone(),
                c.schema_data.to_vec(),
                m.sequence,
                m.log_time_ns,
                m.data,
            ));
        }
    }
    out
}

#[track_caller]
fn assert_same_messages(a: &Path, b: &Path) {
    let (ma, mb) = (messages(a), messages(b));
    assert_eq!(ma.len(), mb.len(), "{} vs {}: message counts", a.display(), b.display());
    for (i, (x, y)) in ma.iter().zip(&mb).enumerate() {
        assert!(
            x == y,
            "{} vs {}: message {i} on {} differs",
            a.display(),
            b.display(),
            x.0
        );
    }
}

/// A town of 6 cameras × 4 minutes, ingested: (folder, scene).
fn town(dir: &Path) -> PathBuf {
    town_of(dir, &["--cameras", "6", "--duration-min", "4", "--seed", "5"])
}

/// `argus synth town` with `flags`, ingested: the scene.
fn town_of(dir: &Path, flags: &[&str]) -> PathBuf {
    let raw = dir.join("town");
    let scene = dir.join("scene.mcap");
    ok(&argus(
        ["-q", "synth", "town"]
            .iter()
            .chain(flags)
            .map(|s| s.to_string())
            .chain(["--out-dir".to_string(), raw.display().to_string()]),
    ));
    ok(&argus([
        "-q".as_ref(),
        "ingest".as_ref(),
        "nocross".as_ref(),
        "--dir".as_ref(),
        raw.as_os_str(),
        "-o".as_ref(),
        scene.as_os_str(),
    ]));
    scene
}

fn run(args: &[&dyn AsRef<std::ffi::OsStr>]) {
    ok(&argus(args.iter().map(|a| a.as_ref())));
}

/// Tracklets of each camera shard, merged, carry the single run's messages byte for byte; score on the merged
/// tracklets (with the whole scene, which the merge's sources name) gives the single run's links, and
/// associate its trajectories.
#[test]
fn tracklets_of_camera_shards_merged_equal_the_single_run_and_so_do_links_and_trajectories() {
    let dir = scratch();
    let d = dir.path();
    let scene = town(d);
    let single = d.join("tracklets.mcap");
    run(&[&"-q", &"tracklets", &scene, &"-o", &single]);
    let split = d.join("split");
    run(&[
        &"-q",
        &"split",
        &scene,
        &"--by",
        &"camera",
        &"--shards",
        &"3",
        &"--out-dir",
        &split,
    ]);
    // The shards hold the scene's records of the topics that have a camera, bytes as in the scene, each in
    // its camera's shard; the topics of no camera (GPS, transits) stay in the scene alone.
    let key = |m: &Message| (m.0.clone(), m.4, m.5.clone());
    let mut in_shards: Vec<_> = (0..3)
        .flat_map(|k| messages(&split.join(format!("shard-{k}.mcap"))))
        .map(|m| key(&m))
        .collect();
    in_shards.sort();
    let topics: std::collections::BTreeSet<String> = in_shards.iter().map(|m| m.0.clone()).collect();
    let mut in_scene: Vec<_> = messages(&scene)
        .iter()
        .filter(|m| topics.contains(&m.0))
        .map(key)
        .collect();
    in_scene.sort();
    assert!(in_shards == in_scene, "the shards' messages are not the scene's");
    assert!(
        topics.contains("/scene/detections") && topics.contains("/scene/cameras"),
        "{topics:?}"
    );
    assert!(
        !topics.contains("/scene/gps") && !topics.contains("/scene/transits"),
        "{topics:?}"
    );
    for k in 0..3 {
        let shard = LogReader::open(&split.join(format!("shard-{k}.mcap"))).unwrap();
        let cameras: Vec<String> = shard
            .read::<argus::scene::Camera>("/scene/cameras")
            .unwrap()
            .map(|c| c.unwrap().record.camera_id)
            .collect();
        assert_eq!(cameras.len(), 2, "shard {k}: 6 cameras in 3 shards");
        for m in shard.raw_messages(Some(&["/scene/detections"])).unwrap() {
            let d: argus::scene::Detection = serde_json::from_slice(&m.unwrap().data).unwrap();
            assert!(
                cameras.contains(&d.camera_id),
                "shard {k} has a detection of {}",
                d.camera_id
            );
        }
    }

    let mut parts = Vec::new();
    for k in 0..3 {
        let part = d.join(format!("tracklets-{k}.mcap"));
        run(&[
            &"-q",
            &"tracklets",
            &split.join(format!("shard-{k}.mcap")),
            &"-o",
            &part,
        ]);
        parts.push(part);
    }
    let merged = d.join("merged.mcap");
    let mut args: Vec<&dyn AsRef<std::ffi::OsStr>> = vec![&"-q", &"merge"];
    for p in &parts {
        args.push(p);
    }
    args.extend([&"-o" as &dyn AsRef<std::ffi::OsStr>, &merged]);
    run(&args);
    assert_same_messages(&single, &merged);

    let merged_provenance = LogReader::open(&merged).unwrap().provenance().unwrap().unwrap();
    let single_provenance = LogReader::open(&single).unwrap().provenance().unwrap().unwrap();
    assert_eq!(merged_provenance.stage, "tracklets");
    assert_eq!(merged_provenance.params, single_provenance.params);
    let names: Vec<&str> = merged_provenance.inputs.iter().map(|i| i.name.as_str()).collect();
    assert_eq!(names, ["tracklets-0.mcap", "tracklets-1.mcap", "tracklets-2.mcap"]);
    assert_eq!(
        merged_provenance.sources, single_provenance.inputs,
        "the merge stands for the scene"
    );

    let (scores_single, scores_merged) = (d.join("scores-single.mcap"), d.join("scores-merged.mcap"));
    run(&[&"-q", &"score", &single, &"--scene", &scene, &"-o", &scores_single]);
    run(&[&"-q", &"score", &merged, &"--scene", &scene, &"-o", &scores_merged]);
    assert_same_messages(&scores_single, &scores_merged);
    let (t_single, t_merged) = (d.join("trajectories-single.mcap"), d.join("trajectories-merged.mcap"));
    run(&[&"-q", &"associate", &scores_single, &"-o", &t_single]);
    run(&[&"-q", &"associate", &scores_merged, &"-o", &t_merged]);
    assert_same_messages(&t_single, &t_merged);
}

/// `ingest nocross --shards N --out-dir DIR` writes the scene plain ingest writes and the shards `argus split`
/// of that scene writes, byte for byte (guards the workflow, which no longer runs split, against drift
/// between the two writers of shards).
#[test]
fn ingest_writes_the_scene_and_the_shards_split_writes() {
    let dir = scratch();
    let d = dir.path();
    let scene = town(d);
    let split = d.join("split");
    run(&[
        &"-q",
        &"split",
        &scene,
        &"--by",
        &"camera",
        &"--shards",
        &"4",
        &"--out-dir",
        &split,
    ]);
    let (both, raw) = (d.join("both"), d.join("town"));
    let (scene_b, split_b) = (both.join("scene.mcap"), both.join("split"));
    run(&[
        &"-q",
        &"ingest",
        &"nocross",
        &"--dir",
        &raw,
        &"-o",
        &scene_b,
        &"--shards",
        &"4",
        &"--out-dir",
        &split_b,
    ]);
    assert!(
        std::fs::read(&scene).unwrap() == std::fs::read(&scene_b).unwrap(),
        "the scene is not plain ingest's"
    );
    let names = |dir: &Path| {
        let mut n: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        n.sort();
        n
    };
    assert_eq!(names(&split_b), names(&split));
    for name in names(&split) {
        assert!(
            std::fs::read(split.join(&name)).unwrap() == std::fs::read(split_b.join(&name)).unwrap(),
            "{name} is not split's bytes"
        );
    }
    // Run again over its own outputs: the same bytes (the shards' folder replaces an earlier split's).
    run(&[
        &"-q",
        &"ingest",
        &"nocross",
        &"--dir",
        &raw,
        &"-o",
        &scene_b,
        &"--shards",
        &"4",
        &"--out-dir",
        &split_b,
    ]);
    assert!(std::fs::read(split.join("shard-3.mcap")).unwrap() == std::fs::read(split_b.join("shard-3.mcap")).unwrap());
}

/// Shards ingest cannot write fail before anything is written, with one line naming the flag.
#[test]
fn ingest_refuses_shards_it_cannot_write() {
    let dir = scratch();
    let d = dir.path();
    town(d);
    let raw = d.join("town");
    let (scene, split) = (d.join("out").join("scene.mcap"), d.join("out").join("split"));
    let ingest = |out: &Path, shards: &str, out_dir: &Path| {
        argus([
            OsArg::from("ingest"),
            "nocross".into(),
            "--dir".into(),
            raw.clone().into(),
            "-o".into(),
            out.into(),
            "--shards".into(),
            shards.into(),
            "--out-dir".into(),
            out_dir.into(),
        ])
    };
    let too_many = ingest(&scene, "7", &split);
    assert_eq!(too_many.status.code(), Some(2));
    let e = stderr(&too_many);
    assert!(
        e.contains("ingest nocross: --shards 7: expected 1 to 6 (the scene's cameras)"),
        "{e}"
    );
    assert_eq!(e.trim().lines().count(), 1, "{e}");
    let inside = ingest(&split.join("scene.mcap"), "2", &split);
    assert_eq!(inside.status.code(), Some(2));
    let e = stderr(&inside);
    assert!(e.contains("is inside --out-dir"), "{e}");
    assert_eq!(e.trim().lines().count(), 1, "{e}");
    assert!(!scene.exists() && !split.exists());
    let alone = argus([
        OsArg::from("ingest"),
        "nocross".into(),
        "--dir".into(),
        raw.clone().into(),
        "-o".into(),
        scene.clone().into(),
        "--shards".into(),
        "2".into(),
    ]);
    assert_eq!(alone.status.code(), Some(2));
    assert!(stderr(&alone).contains("--out-dir"), "{}", stderr(&alone));
    assert!(!scene.exists());
}

/// Shards that do not belong together, or a corrupt one, fail with one line naming the file, and nothing is
/// written.
/// `argus split` of `scene` by camera into 2 shards in `d/split`: their paths.
fn split_in_two(d: &Path, scene: &Path) -> [PathBuf; 2] {
    let split = d.join("split");
    run(&[
        &"-q",
        &"split",
        &scene,
        &"--by",
        &"camera",
        &"--shards",
        &"2",
        &"--out-dir",
        &split,
    ]);
    [split.join("shard-0.mcap"), split.join("shard-1.mcap")]
}

#[test]
fn merge_refuses_mixed_or_corrupt_shards_naming_the_file() {
    let dir = scratch();
    let d = dir.path();
    let scene = town(d);
    let [s0, s1] = split_in_two(d, &scene);
    let t0 = d.join("t0.mcap");
    run(&[&"-q", &"tracklets", &s0, &"-o", &t0]);
    let out = d.join("out.mcap");

    let mixed = argus(
        [t0.as_os_str(), s1.as_os_str()]
            .iter()
            .fold(vec!["merge".into()], |mut v: Vec<std::ffi::OsString>, p| {
                v.push(p.into());
                v
            })
            .into_iter()
            .chain(["-o".into(), out.clone().into_os_string()]),
    );
    assert_eq!(mixed.status.code(), Some(2));
    let e = stderr(&mixed);
    assert!(
        e.contains("shard-1.mcap: stage split, but") && e.contains("t0.mcap has tracklets"),
        "{e}"
    );
    assert_eq!(e.trim().lines().count(), 1, "{e}");
    assert!(!out.exists());
    let shards = argus([
        OsArg::from("merge"),
        s0.clone().into(),
        s1.clone().into(),
        "-o".into(),
        out.clone().into(),
    ]);
    assert!(
        stderr(&shards).contains("shard-0.mcap: a shard of `argus split` (of scene.mcap)"),
        "{}",
        stderr(&shards)
    );
    assert!(!out.exists());

    let corrupt = d.join("corrupt.mcap");
    let bytes = std::fs::read(&t0).unwrap();
    std::fs::write(&corrupt, &bytes[..bytes.len() / 2]).unwrap();
    let o = argus([
        OsArg::from("merge"),
        t0.clone().into(),
        corrupt.clone().into(),
        "-o".into(),
        out.clone().into(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(e.contains("corrupt.mcap"), "{e}");
    assert_eq!(e.trim().lines().count(), 1, "{e}");
    assert!(!out.exists());

    let too_many = argus([
        OsArg::from("split"),
        scene.clone().into(),
        "--by".into(),
        "camera".into(),
        "--shards".into(),
        "7".into(),
        "--out-dir".into(),
        d.join("x").into(),
    ]);
    assert_eq!(too_many.status.code(), Some(2));
    assert!(
        stderr(&too_many).contains("--shards 7: expected 1 to 6"),
        "{}",
        stderr(&too_many)
    );
}

type OsArg = std::ffi::OsString;

/// `score --learn`, then `score --model` on each of `shards` camera blocks, then `argus merge` of the model
/// file and the apply shards, with `flags` on every score: the merged file.
fn score_sharded(d: &Path, tracklets: &Path, scene: &Path, shards: usize, flags: &[&str]) -> PathBuf {
    let model = d.join(format!("model-{shards}.mcap"));
    let args = |extra: Vec<OsArg>| -> Vec<OsArg> {
        let mut v: Vec<OsArg> = vec!["-q".into(), "score".into(), tracklets.into()];
        v.extend(extra);
        v.extend(flags.iter().map(OsArg::from));
        v
    };
    ok(&argus(args(vec![
        "--scene".into(),
        scene.into(),
        "--learn".into(),
        "-o".into(),
        model.clone().into(),
    ])));
    let mut merge: Vec<OsArg> = vec!["-q".into(), "merge".into(), model.clone().into()];
    for k in 0..shards {
        let part = d.join(format!("apply-{k}-of-{shards}.mcap"));
        ok(&argus(args(vec![
            "--model".into(),
            model.clone().into(),
            "--shards".into(),
            shards.to_string().into(),
            "--shard".into(),
            k.to_string().into(),
            "-o".into(),
            part.clone().into(),
        ])));
        merge.push(part.into());
    }
    let merged = d.join(format!("scores-{shards}-blocks.mcap"));
    merge.extend(["-o".into(), merged.clone().into()]);
    ok(&argus(merge));
    merged
}

/// Score learned once and applied in 2 to 4 blocks of cameras, merged, carries the single run's messages
/// byte for byte (links, tracklet scores, models, summary, drawing), with the stage's provenance; associate
/// on it gives the single run's trajectories.
#[test]
fn score_applied_in_camera_blocks_merged_equals_the_single_run() {
    let dir = scratch();
    let d = dir.path();
    let scene = town(d);
    let tracklets = d.join("tracklets.mcap");
    run(&[&"-q", &"tracklets", &scene, &"-o", &tracklets]);
    let single = d.join("scores.mcap");
    run(&[&"-q", &"score", &tracklets, &"--scene", &scene, &"-o", &single]);
    let links = messages(&single).iter().filter(|m| m.0 == "/score/links").count();
    assert!(links > 50, "{links} links: too few to say anything");
    for shards in [2, 4] {
        let merged = score_sharded(d, &tracklets, &scene, shards, &[]);
        assert_same_messages(&single, &merged);
        let p = LogReader::open(&merged).unwrap().provenance().unwrap().unwrap();
        let q = LogReader::open(&single).unwrap().provenance().unwrap().unwrap();
        assert_eq!((p.stage.as_str(), &p.params), ("score", &q.params));
        assert_eq!(
            p.diagnostics, q.diagnostics,
            "the learning's and the shards' diagnostics add up"
        );
        assert_eq!(p.inputs.len(), shards + 1);
    }
    // A block reads the tracklets of its neighbourhood only (cam_6 ends the road: its own).
    let model = d.join("model-4.mcap");
    let o = argus([
        OsArg::from("score"),
        tracklets.clone().into(),
        "--model".into(),
        model.into(),
        "--shards".into(),
        "4".into(),
        "--shard".into(),
        "3".into(),
        "-o".into(),
        d.join("last.mcap").into(),
    ]);
    ok(&o);
    assert!(
        stderr(&o).contains("block 3 of 4: cameras cam_6 to cam_6, reading the tracklets of 1 of 6 cameras"),
        "{}",
        stderr(&o)
    );
    let (t_single, t_merged) = (d.join("t-single.mcap"), d.join("t-merged.mcap"));
    run(&[&"-q", &"associate", &single, &"-o", &t_single]);
    run(&[&"-q", &"associate", &d.join("scores-4-blocks.mcap"), &"-o", &t_merged]);
    assert_same_messages(&t_single, &t_merged);
}

/// The paper's conditions (`--preset nocross-paper`, `--similarity paper`: the calibration is learned once
/// and applied per block): the merged blocks carry the single run's messages.
#[test]
fn score_of_the_paper_preset_applied_in_blocks_equals_the_single_run() {
    let dir = scratch();
    let d = dir.path();
    let scene = town_of(d, &["--preset", "nocross-paper", "--duration-min", "6", "--seed", "2"]);
    let tracklets = d.join("tracklets.mcap");
    run(&[&"-q", &"tracklets", &scene, &"-o", &tracklets]);
    let single = d.join("scores.mcap");
    run(&[
        &"-q",
        &"score",
        &tracklets,
        &"--scene",
        &scene,
        &"--similarity",
        &"paper",
        &"-o",
        &single,
    ]);
    let merged = score_sharded(d, &tracklets, &scene, 3, &["--similarity", "paper"]);
    assert_same_messages(&single, &merged);
}

/// A model file of another scene, a block naming no camera, a model of other parameters, and apply shards
/// merged out of order or without their model each fail with one line naming the file and what was
/// expected, and write nothing.
#[test]
fn score_shards_refuse_what_does_not_belong_together() {
    let dir = scratch();
    let d = dir.path();
    let scene = town(d);
    let tracklets = d.join("tracklets.mcap");
    run(&[&"-q", &"tracklets", &scene, &"-o", &tracklets]);
    score_sharded(d, &tracklets, &scene, 2, &[]);
    let model = d.join("model-2.mcap");
    let other_dir = d.join("other");
    std::fs::create_dir(&other_dir).unwrap();
    let other_scene = town_of(&other_dir, &["--cameras", "6", "--duration-min", "3", "--seed", "9"]);
    let other_tracklets = other_dir.join("tracklets.mcap");
    run(&[&"-q", &"tracklets", &other_scene, &"-o", &other_tracklets]);
    let out = d.join("out.mcap");
    let fails = |args: Vec<OsArg>, expected: &[&str]| fails_in_one_line(args, expected, &out);
    let apply = |t: &Path, extra: &[&str]| -> Vec<OsArg> {
        let mut v: Vec<OsArg> = vec!["score".into(), t.into(), "--model".into(), model.clone().into()];
        v.extend(extra.iter().map(OsArg::from));
        v.extend(["-o".into(), out.clone().into()]);
        v
    };
    fails(
        apply(&other_tracklets, &["--shards", "2", "--shard", "0"]),
        &["model-2.mcap: learned from other tracklets", "tracklets.mcap"],
    );
    fails(
        apply(&tracklets, &["--shards", "7", "--shard", "0"]),
        &["--shards 7", "model-2.mcap has 6 cameras", "expected 1 to 6"],
    );
    fails(
        apply(&tracklets, &["--shards", "2", "--shard", "2"]),
        &["--shard 2 names no block of --shards 2", "expected 0 to 1"],
    );
    fails(
        apply(&tracklets, &["--shards", "2", "--shard", "0", "--window-sigmas", "4"]),
        &["model-2.mcap: learned with window_sigmas = 3.0, but this run has window_sigmas = 4.0"],
    );
    let scores = d.join("scores.mcap");
    run(&[&"-q", &"score", &tracklets, &"--scene", &scene, &"-o", &scores]);
    fails(
        vec![
            "score".into(),
            tracklets.clone().into(),
            "--model".into(),
            scores.into(),
            "-o".into(),
            out.clone().into(),
        ],
        &["scores.mcap: not a model file; expected what `argus score --learn` writes"],
    );
    let (a0, a1) = (d.join("apply-0-of-2.mcap"), d.join("apply-1-of-2.mcap"));
    let merge = |files: &[&Path]| -> Vec<OsArg> {
        let mut v: Vec<OsArg> = vec!["merge".into()];
        v.extend(files.iter().map(|f| OsArg::from(*f)));
        v.extend(["-o".into(), out.clone().into()]);
        v
    };
    fails(
        merge(&[&model, &a1, &a0]),
        &["apply-1-of-2.mcap: block 1 of 2; expected block 0 of 2"],
    );
    fails(
        merge(&[&model, &a0]),
        &["apply-0-of-2.mcap: block 0 of 2; expected block 0 of 1"],
    );
    fails(
        merge(&[&a0, &a1]),
        &["apply-0-of-2.mcap: written by `score apply`; expected the model file of `score --learn` first"],
    );
    // Block 1 of a model learned with other parameters, beside block 0 of this one.
    let (model_b, b1) = (d.join("model-b.mcap"), d.join("b1.mcap"));
    run(&[
        &"-q",
        &"score",
        &tracklets,
        &"--scene",
        &scene,
        &"--learn",
        &"--window-sigmas",
        &"4",
        &"-o",
        &model_b,
    ]);
    run(&[
        &"-q",
        &"score",
        &tracklets,
        &"--model",
        &model_b,
        &"--window-sigmas",
        &"4",
        &"--shards",
        &"2",
        &"--shard",
        &"1",
        &"-o",
        &b1,
    ]);
    fails(
        merge(&[&model, &a0, &b1]),
        &["b1.mcap: applies another model", "none with", "model-2.mcap's content"],
    );
}

/// `score --learn --shards N --shard K` for every block, then `score --learn --from-shards` of the learn
/// shards, with `flags` on every score: (the model file, the learn shards).
fn learn_sharded(d: &Path, tracklets: &Path, scene: &Path, shards: usize, flags: &[&str]) -> (PathBuf, Vec<PathBuf>) {
    let args = |extra: Vec<OsArg>| -> Vec<OsArg> {
        let mut v: Vec<OsArg> = vec![
            "-q".into(),
            "score".into(),
            tracklets.into(),
            "--scene".into(),
            scene.into(),
            "--learn".into(),
        ];
        v.extend(extra);
        v.extend(flags.iter().map(OsArg::from));
        v
    };
    let parts: Vec<PathBuf> = (0..shards)
        .map(|k| {
            let part = d.join(format!("learn-{k}-of-{shards}.mcap"));
            ok(&argus(args(vec![
                "--shards".into(),
                shards.to_string().into(),
                "--shard".into(),
                k.to_string().into(),
                "-o".into(),
                part.clone().into(),
            ])));
            part
        })
        .collect();
    let model = d.join(format!("model-from-{shards}-shards.mcap"));
    let mut reduce: Vec<OsArg> = vec!["--from-shards".into()];
    reduce.extend(parts.iter().map(OsArg::from));
    reduce.extend(["-o".into(), model.clone().into()]);
    ok(&argus(args(reduce)));
    (model, parts)
}

/// The model file of `score --learn` learned in 1 to 4 blocks of cameras and reduced is the single
/// `score --learn`'s, byte for byte (provenance included), on the town and on the paper's preset with
/// `--similarity paper`.
#[test]
fn score_learned_in_camera_blocks_writes_the_single_learns_model_file() {
    let dir = scratch();
    let d = dir.path();
    for (name, flags, score_flags) in [
        (
            "town",
            &["--cameras", "6", "--duration-min", "4", "--seed", "5"][..],
            &[][..],
        ),
        (
            "paper",
            &["--preset", "nocross-paper", "--duration-min", "6", "--seed", "2"][..],
            &["--similarity", "paper"][..],
        ),
    ] {
        let d = d.join(name);
        std::fs::create_dir(&d).unwrap();
        let scene = town_of(&d, flags);
        let tracklets = d.join("tracklets.mcap");
        run(&[&"-q", &"tracklets", &scene, &"-o", &tracklets]);
        let single = d.join("model.mcap");
        let mut learn: Vec<OsArg> = vec!["-q".into(), "score".into(), tracklets.clone().into()];
        learn.extend([
            "--scene".into(),
            scene.clone().into(),
            "--learn".into(),
            "-o".into(),
            single.clone().into(),
        ]);
        learn.extend(score_flags.iter().map(OsArg::from));
        ok(&argus(learn));
        for shards in [1, 2, 4] {
            let (model, _) = learn_sharded(&d, &tracklets, &scene, shards, score_flags);
            assert!(
                std::fs::read(&single).unwrap() == std::fs::read(&model).unwrap(),
                "{name}: the model file of {shards} learn shards differs from the single learn's"
            );
        }
    }
}

/// Learn shards given out of order, incomplete, of other tracklets or of other parameters, or a file that is
/// not a learn shard, fail the reduce with one line naming the file, and write nothing.
#[test]
fn learn_shards_refuse_what_does_not_belong_together() {
    let dir = scratch();
    let d = dir.path();
    let scene = town(d);
    let tracklets = d.join("tracklets.mcap");
    run(&[&"-q", &"tracklets", &scene, &"-o", &tracklets]);
    let (model, parts) = learn_sharded(d, &tracklets, &scene, 2, &[]);
    let other_dir = d.join("other");
    std::fs::create_dir(&other_dir).unwrap();
    let other_scene = town_of(&other_dir, &["--cameras", "6", "--duration-min", "3", "--seed", "9"]);
    let other_tracklets = other_dir.join("tracklets.mcap");
    run(&[&"-q", &"tracklets", &other_scene, &"-o", &other_tracklets]);
    let (_, other_parts) = learn_sharded(&other_dir, &other_tracklets, &other_scene, 2, &[]);
    let out = d.join("out.mcap");
    let reduce = |files: &[&Path], extra: &[&str]| -> Vec<OsArg> {
        let mut v: Vec<OsArg> = vec![
            "score".into(),
            tracklets.clone().into(),
            "--scene".into(),
            scene.clone().into(),
            "--learn".into(),
            "--from-shards".into(),
        ];
        v.extend(files.iter().map(|f| OsArg::from(*f)));
        v.extend(extra.iter().map(OsArg::from));
        v.extend(["-o".into(), out.clone().into()]);
        v
    };
    let fails = |args: Vec<OsArg>, expected: &[&str]| fails_in_one_line(args, expected, &out);
    let (p0, p1) = (parts[0].as_path(), parts[1].as_path());
    fails(
        reduce(&[p1, p0], &[]),
        &["learn-1-of-2.mcap: block 1 of 2 given as file 0 of --from-shards; expected the blocks in order"],
    );
    fails(
        reduce(&[p0], &[]),
        &["learn-0-of-2.mcap: block 0 of 2, but --from-shards gives 1 files; expected every block"],
    );
    fails(
        reduce(&[p0, &other_parts[1]], &[]),
        &[
            "other/learn-1-of-2.mcap: learned from other inputs",
            "tracklets.mcap's content",
        ],
    );
    fails(
        reduce(&[p0, p1], &["--window-sigmas", "4"]),
        &["learn-0-of-2.mcap: learned with other parameters"],
    );
    fails(
        reduce(&[&model, p1], &[]),
        &["model-from-2-shards.mcap: not a learn shard; expected what `argus score --learn --shards N --shard K` writes"],
    );
    fails(
        vec!["merge".into(), p0.into(), p1.into(), "-o".into(), out.clone().into()],
        &[
            "learn-0-of-2.mcap: a learn shard",
            "expected `argus score --learn --from-shards`",
        ],
    );
    fails(
        vec![
            "score".into(),
            tracklets.clone().into(),
            "--scene".into(),
            scene.clone().into(),
            "--shards".into(),
            "2".into(),
            "--shard".into(),
            "0".into(),
            "-o".into(),
            out.clone().into(),
        ],
        &["--shards 2 --shard 0: expected --model (an apply block) or --learn (a learn shard)"],
    );
}

/// Runs argus with `args`: it fails (exit 2) with one line naming each of `expected`, and writes no `out`.
fn fails_in_one_line(args: Vec<OsArg>, expected: &[&str], out: &Path) {
    let o = argus(args);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    for x in expected {
        assert!(e.contains(x), "expected {x:?} in: {e}");
    }
    assert_eq!(e.trim().lines().count(), 1, "{e}");
    assert!(!out.exists());
}

/// `argus bench shards` walks every message of the shards it is given (a split's: read and written again, no
/// merge; a stage's: also written into one file about the size `argus merge` writes), and leaves no file
/// behind.
#[test]
fn bench_shards_counts_every_message_and_leaves_nothing() {
    let dir = scratch();
    let d = dir.path();
    let scene = town(d);
    let shards = split_in_two(d, &scene);
    let tracklets = [d.join("t0.mcap"), d.join("t1.mcap")];
    for (s, t) in shards.iter().zip(&tracklets) {
        run(&[&"-q", &"tracklets", s, &"-o", t]);
    }
    let merged = d.join("merged.mcap");
    run(&[&"-q", &"merge", &tracklets[0], &tracklets[1], &"-o", &merged]);
    let out = d.join("bench");
    let bench = |files: &[PathBuf], flags: &[&str]| -> serde_json::Value {
        let mut args: Vec<std::ffi::OsString> = vec!["bench".into(), "shards".into()];
        args.extend(files.iter().map(|f| f.clone().into_os_string()));
        args.extend(flags.iter().map(|f| f.into()));
        args.extend(["--out-dir".into(), out.clone().into_os_string(), "--json".into()]);
        let o = argus(args);
        ok(&o);
        serde_json::from_slice(&o.stdout).expect("bench shards --json prints one JSON object")
    };
    let count = |files: &[PathBuf]| files.iter().map(|f| messages(f).len() as u64).sum::<u64>();

    let of_split = bench(&shards, &[]);
    assert_eq!(of_split["split"], true, "{of_split}");
    assert_eq!(of_split["messages"].as_u64(), Some(count(&shards)), "{of_split}");
    assert!(of_split["again_bytes"].as_u64().is_some_and(|b| b > 0), "{of_split}");
    assert!(
        of_split["read_and_write_merged"].is_null(),
        "a split is never merged: {of_split}"
    );

    let of_stage = bench(&tracklets, &[]);
    assert_eq!(of_stage["split"], false, "{of_stage}");
    assert_eq!(of_stage["messages"].as_u64(), Some(count(&tracklets)), "{of_stage}");
    let (bench_merged, merge_wrote) = (
        of_stage["merged_bytes"].as_u64().expect("a stage's shards are merged") as f64,
        std::fs::metadata(&merged).unwrap().len() as f64,
    );
    // One shard after the other compresses a little better than merge's interleaving in log time.
    assert!(
        (0.8..=1.0).contains(&(bench_merged / merge_wrote)),
        "the one file is about the size merge writes: {bench_merged} against {merge_wrote}"
    );

    let read_only = bench(std::slice::from_ref(&merged), &["--read-only"]);
    assert_eq!(read_only["messages"].as_u64(), Some(count(&[merged])), "{read_only}");
    assert!(read_only["read_and_write_again"].is_null(), "{read_only}");
    let left: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .flatten()
        .map(|e| e.file_name())
        .collect();
    assert!(left.is_empty(), "bench shards left {left:?} in its --out-dir");
}
