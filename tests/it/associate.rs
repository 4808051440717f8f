//! `argus associate` on hand-made scores whose optimum and margins are worked out by hand, the margins
//! against re-solving without each link, its errors, its determinism, and `argus flow export` of a scores
//! file solving to the same optimum.

use std::path::Path;

use argus::associate::{self, AssociateError, AssociateParams, AssociationStats, Trajectory};
use argus::flow;
use argus::log::{LogReader, LogWriter, Provenance};
use argus::score::{LinkKind, LinkScore, LinkTerms, TrackletScore};
use argus::viz::SceneUpdate;

use crate::support::{argus, kept_outputs, ok, records, scratch, stderr, stdout};

const S: u64 = 1_000_000_000;

/// A tracklet with entry and exit cost 2 and own cost −5 (alone it is worth −1), seen from `start_s` to
/// `end_s` moving 10 m east from `x_m`.
fn tracklet(id: &str, camera: &str, start_s: u64, end_s: u64, x_m: f64) -> TrackletScore {
    TrackletScore {
        tracklet_id: id.into(),
        camera_id: camera.into(),
        start_ns: start_s * S,
        end_ns: end_s * S,
        start_point_in_world_m: Some([x_m, 0.0]),
        end_point_in_world_m: Some([x_m + 10.0, 0.0]),
        p_entry: (-2.0f64).exp(),
        p_exit: (-2.0f64).exp(),
        miss_rate: 1.0 / (1.0 + 5.0f64.exp()),
        entry_cost: 2.0,
        detection_cost: -5.0,
        exit_cost: 2.0,
    }
}

fn link(from: &TrackletScore, to: &TrackletScore, cost: f64) -> LinkScore {
    LinkScore {
        from_tracklet_id: from.tracklet_id.clone(),
        to_tracklet_id: to.tracklet_id.clone(),
        from_camera_id: from.camera_id.clone(),
        to_camera_id: to.camera_id.clone(),
        kind: LinkKind::Network,
        gap_s: (to.start_ns as f64 - from.end_ns as f64) / 1e9,
        terms: LinkTerms {
            time: Some(-cost),
            ..LinkTerms::default()
        },
        log_likelihood_ratio: -cost,
        p_link: (-cost).exp(),
        cost,
    }
}

/// Four tracklets a (cam_1), b and c (cam_2), d (cam_3); links a→b 0.5, a→c 1.5, b→d 1.0, c→d 0.8.
/// Each tracklet alone: −1. By hand: a→b + c→d = (2 − 5 + 0.5 − 5 + 2) + (2 − 5 + 0.8 − 5 + 2) = −10.7,
/// better than a→b→d + c (−10.5), a→c→d + b (−9.7), a→c + b→d (−9.5).
/// Without a→b the best is a→c→d + b (−9.7): margin 1.0. Without c→d it is a→b→d + c (−10.5): margin 0.2.
fn four() -> (Vec<TrackletScore>, Vec<LinkScore>) {
    let a = tracklet("cam_1/0/0", "cam_1", 0, 10, 0.0);
    let b = tracklet("cam_2/20/0", "cam_2", 20, 30, 50.0);
    let c = tracklet("cam_2/22/1", "cam_2", 22, 32, 52.0);
    let d = tracklet("cam_3/50/0", "cam_3", 50, 60, 100.0);
    let links = vec![
        link(&a, &b, 0.5),
        link(&a, &c, 1.5),
        link(&b, &d, 1.0),
        link(&c, &d, 0.8),
    ];
    (vec![a, b, c, d], links)
}

fn write_scores(path: &Path, tracklets: &[TrackletScore], links: &[LinkScore]) {
    let mut w = LogWriter::create(path).unwrap();
    let mut ch = w.channel::<TrackletScore>("/score/tracklets").unwrap();
    for t in tracklets {
        w.write(&mut ch, t.start_ns, t).unwrap();
    }
    let mut ch = w.channel::<LinkScore>("/score/links").unwrap();
    for l in links {
        w.write(&mut ch, 0, l).unwrap();
    }
    w.finish(&Provenance::new("test scores", &serde_json::json!({})))
        .unwrap();
}

#[track_caller]
fn assert_close(a: f64, b: f64, what: &str) {
    assert!(
        (a - b).abs() <= 1e-9 * (1.0 + a.abs().max(b.abs())),
        "{what}: {a} vs {b}"
    );
}

#[test]
fn four_tracklets_give_the_optimum_and_margins_worked_out_by_hand() {
    let (tracklets, links) = four();
    let out = associate::associate(&tracklets, &links, &AssociateParams::default()).unwrap();
    let ids: Vec<Vec<&str>> = out
        .trajectories
        .iter()
        .map(|t| t.tracklet_ids.iter().map(String::as_str).collect())
        .collect();
    assert_eq!(
        ids,
        vec![vec!["cam_1/0/0", "cam_2/20/0"], vec!["cam_2/22/1", "cam_3/50/0"]]
    );
    let [t0, t1] = &out.trajectories[..] else { panic!() };
    assert_eq!((t0.trajectory_id, t1.trajectory_id), (0, 1));
    assert_eq!(t0.camera_ids, vec!["cam_1", "cam_2"]);
    assert_eq!((t0.start_ns, t0.end_ns), (0, 30 * S));
    assert_close(t0.cost, -5.5, "a→b");
    assert_close(t1.cost, -5.2, "c→d");
    assert_eq!(t0.links.len(), 1);
    assert_eq!(
        (
            t0.links[0].from_tracklet_id.as_str(),
            t0.links[0].to_tracklet_id.as_str()
        ),
        ("cam_1/0/0", "cam_2/20/0")
    );
    assert_close(t0.links[0].cost, 0.5, "link cost");
    assert_close(t0.links[0].margin, 1.0, "margin of a→b");
    assert_close(t1.links[0].margin, 0.2, "margin of c→d");
    let s = &out.stats;
    assert_eq!(
        (
            s.tracklets,
            s.candidate_links,
            s.links_used,
            s.trajectories,
            s.tracklets_used
        ),
        (4, 4, 2, 2, 4)
    );
    assert_close(s.total_cost, -10.7, "total");
    assert_eq!(s.solver_paths, 2);
    assert_eq!(s.margin_searches, 2);
    // One scene update per end time (30 s and 60 s), each a line through the 4 ground points.
    let times: Vec<u64> = out.viz.iter().map(|(t, _)| *t).collect();
    assert_eq!(times, vec![30 * S, 60 * S]);
    assert_eq!(out.viz[0].1.entities[0].lines[0].points.len(), 4);
    assert_eq!(out.viz[1].1.entities[0].texts[0].text, "T1");
}

#[test]
fn an_expensive_tracklet_is_left_out_and_a_link_dearer_than_exit_plus_entry_is_never_used() {
    let (mut tracklets, mut links) = four();
    // A false alarm: own cost +1, so alone it costs 5 and no trajectory takes it for less than its links.
    let mut e = tracklet("cam_3/55/1", "cam_3", 55, 57, 120.0);
    e.detection_cost = 1.0;
    links.push(link(&tracklets[3], &e, 0.1));
    tracklets.push(e);
    // b→c at 4.5 > exit(b) + entry(c) = 4 is clipped.
    let (b, c) = (tracklets[1].clone(), tracklets[2].clone());
    links.push(link(&b, &c, 4.5));
    let out = associate::associate(&tracklets, &links, &AssociateParams::default()).unwrap();
    assert_eq!(out.stats.tracklets_used, 4);
    assert_eq!(out.stats.solver_clipped_arcs, 1);
    assert_close(out.stats.total_cost, -10.7, "the same optimum");
}

/// A seeded random network in tracklet form as scores (tracklet i starts at i seconds), every cost times
/// `scale`.
fn random_scores(tracklets: usize, seed: u64, scale: f64) -> (Vec<TrackletScore>, Vec<LinkScore>) {
    let network = flow::random::tracklet_graph(flow::random::RandomParams {
        tracklets,
        links_per_tracklet: 4,
        window: 12,
        seed,
    });
    // Arcs are (entry, own, exit) per tracklet, then the links.
    let arcs = network.graph().arcs();
    let n = network.tracklet_count();
    let scores: Vec<TrackletScore> = (0..n)
        .map(|i| {
            let mut t = tracklet(&format!("c/{i}"), "c", i as u64, i as u64 + 1, i as f64);
            (t.entry_cost, t.detection_cost, t.exit_cost) = (
                scale * arcs[3 * i].cost,
                scale * arcs[3 * i + 1].cost,
                scale * arcs[3 * i + 2].cost,
            );
            t
        })
        .collect();
    let links = arcs[3 * n..]
        .iter()
        .map(|a| {
            let (from, to) = (
                network.tracklet_of(a.tail).unwrap(),
                network.tracklet_of(a.head).unwrap(),
            );
            link(&scores[from as usize], &scores[to as usize], scale * a.cost)
        })
        .collect();
    (scores, links)
}

/// Each used link's margin equals the optimum of the network without that link minus the optimum.
#[test]
fn margins_equal_resolving_without_each_link() {
    let (tracklets, links) = random_scores(300, 3, 1.0);
    let network = associate::network(&tracklets, &links).unwrap();
    let out = associate::associate(&tracklets, &links, &AssociateParams::default()).unwrap();
    let optimum = flow::solve(network.graph()).cost;
    assert_close(out.stats.total_cost, optimum, "associate vs the solver");
    assert!(out.stats.links_used > 20, "{:?}", out.stats);
    let mut checked = 0;
    for link in out.trajectories.iter().flat_map(|t| &t.links) {
        let k = links
            .iter()
            .position(|l| l.from_tracklet_id == link.from_tracklet_id && l.to_tracklet_id == link.to_tracklet_id)
            .unwrap();
        let mut without = links.clone();
        without.remove(k);
        let resolved = flow::solve(associate::network(&tracklets, &without).unwrap().graph()).cost;
        assert_close(link.margin, resolved - optimum, &format!("margin of link {k}"));
        checked += 1;
    }
    assert_eq!(checked, out.stats.links_used);
}

#[test]
fn bad_scores_are_named_with_topic_message_and_ids() {
    let (tracklets, mut links) = four();
    let params = AssociateParams::default();
    let mut bad = links.clone();
    bad[2].to_tracklet_id = "cam_9/0/0".into();
    let e = associate::associate(&tracklets, &bad, &params).unwrap_err();
    assert_eq!(
        e.to_string(),
        r#"/score/links message 2 ("cam_2/20/0" → "cam_9/0/0"): to_tracklet_id "cam_9/0/0" is not a tracklet of /score/tracklets"#
    );
    let mut bad = tracklets.clone();
    bad[1].exit_cost = f64::INFINITY;
    assert!(matches!(
        associate::associate(&bad, &links, &params).unwrap_err(),
        AssociateError::NonFiniteTrackletCost {
            index: 1,
            field: "exit_cost",
            ..
        }
    ));
    let mut bad = links.clone();
    bad[0].cost = f64::NAN;
    assert!(matches!(
        associate::associate(&tracklets, &bad, &params).unwrap_err(),
        AssociateError::NonFiniteLinkCost { index: 0, .. }
    ));
    let mut bad = tracklets.clone();
    bad[3].tracklet_id = bad[0].tracklet_id.clone();
    assert_eq!(
        associate::associate(&bad, &links, &params).unwrap_err().to_string(),
        r#"/score/tracklets message 3: tracklet_id "cam_1/0/0" appears again (first at message 0); expected each tracklet once"#
    );
    // d → a closes a → b → d → a.
    links.push(link(&tracklets[3], &tracklets[0], 0.1));
    let e = associate::associate(&tracklets, &links, &params).unwrap_err();
    assert!(matches!(e, AssociateError::Cycle { .. }), "{e}");
    assert!(e.to_string().contains("lies on a directed cycle of links"), "{e}");
}

#[test]
fn the_command_writes_trajectories_stats_and_viz_the_same_bytes_twice_and_export_solves_to_the_same_cost() {
    let dir = scratch();
    let scores = dir.path().join("scores.mcap");
    let (tracklets, links) = four();
    write_scores(&scores, &tracklets, &links);
    let (a, b) = (dir.path().join("a.mcap"), dir.path().join("b.mcap"));
    for out in [&a, &b] {
        ok(&argus([
            "-q".as_ref(),
            "associate".as_ref(),
            scores.as_os_str(),
            "-o".as_ref(),
            out.as_os_str(),
        ]));
    }
    assert_eq!(
        std::fs::read(&a).unwrap(),
        std::fs::read(&b).unwrap(),
        "byte-identical reruns"
    );
    let reader = LogReader::open(&a).unwrap();
    let trajectories = records::<Trajectory>(&reader, "/trajectories");
    let expected = associate::associate(&tracklets, &links, &AssociateParams::default()).unwrap();
    assert_eq!(trajectories, expected.trajectories);
    let stats = records::<AssociationStats>(&reader, "/associate/stats");
    assert_eq!(stats, vec![expected.stats.clone()]);
    assert_eq!(records::<SceneUpdate>(&reader, "/viz/trajectories").len(), 2);
    // Kept for tools/referee.py: the official reader and Foxglove's schemas check it after the tests.
    std::fs::copy(&a, kept_outputs().join("associate-four.mcap")).unwrap();

    let graph = dir.path().join("graph.txt");
    ok(&argus([
        "-q".as_ref(),
        "flow".as_ref(),
        "export".as_ref(),
        scores.as_os_str(),
        "-o".as_ref(),
        graph.as_os_str(),
    ]));
    let text = std::fs::read_to_string(&graph).unwrap();
    assert_eq!(
        text,
        flow::dimacs::to_dimacs(associate::network(&tracklets, &links).unwrap().graph())
    );
    let out = argus(["flow".as_ref(), "solve".as_ref(), "--json".as_ref(), graph.as_os_str()]);
    ok(&out);
    let v: serde_json::Value = serde_json::from_str(&stdout(&out)).unwrap();
    assert_close(
        v["cost"].as_f64().unwrap(),
        stats[0].total_cost,
        "flow solve of the export vs associate",
    );
    assert_eq!(v["paths"], 2);
}

#[test]
fn a_link_to_an_unknown_tracklet_fails_naming_file_topic_and_ids_and_writes_nothing() {
    let dir = scratch();
    let scores = dir.path().join("scores.mcap");
    let (tracklets, mut links) = four();
    links[1].from_tracklet_id = "ghost".into();
    write_scores(&scores, &tracklets, &links);
    let out_path = dir.path().join("t.mcap");
    let out = argus([
        "associate".as_ref(),
        scores.as_os_str(),
        "-o".as_ref(),
        out_path.as_os_str(),
    ]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    let err = stderr(&out);
    assert!(err.contains("scores.mcap"), "{err}");
    assert!(
        err.contains(r#"/score/links message 1 ("ghost" → "cam_2/22/1"): from_tracklet_id "ghost" is not a tracklet"#),
        "{err}"
    );
    assert!(!out_path.exists(), "no output file on failure");
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        1,
        "no temporary file left"
    );
}

/// Association graphs for tools/ortools_referee.py (which solves every graph in `flow-graphs/` with OR-tools
/// after the tests): written by `argus flow export SCORES`, with costs on no decimal grid (times π/3), as the
/// −ln p costs of real scores are.
#[test]
fn association_graphs_are_exported_for_the_ortools_referee() {
    let dir = scratch();
    let graphs = kept_outputs().join("flow-graphs");
    std::fs::create_dir_all(&graphs).unwrap();
    let cases = [
        ("four", four()),
        ("random-300", random_scores(300, 5, std::f64::consts::FRAC_PI_3)),
        ("random-3000", random_scores(3000, 6, std::f64::consts::FRAC_PI_3)),
    ];
    for (name, (tracklets, links)) in cases {
        let scores = dir.path().join(format!("{name}.mcap"));
        write_scores(&scores, &tracklets, &links);
        let graph = graphs.join(format!("association-{name}.txt"));
        ok(&argus([
            "-q".as_ref(),
            "flow".as_ref(),
            "export".as_ref(),
            scores.as_os_str(),
            "-o".as_ref(),
            graph.as_os_str(),
        ]));
        let parsed = flow::dimacs::parse("g", &std::fs::read_to_string(&graph).unwrap()).unwrap();
        let expected = associate::associate(&tracklets, &links, &AssociateParams::default()).unwrap();
        assert_close(flow::solve(&parsed).cost, expected.stats.total_cost, name);
    }
}

/// Random scores in several connected components: blocks of a random network each, every link kept with
/// probability `keep` (so that blocks also fall apart inside), tracklets of the blocks interleaved in the
/// list so that a component's tracklets are not contiguous.
fn random_components(blocks: usize, per_block: usize, keep: f64, seed: u64) -> (Vec<TrackletScore>, Vec<LinkScore>) {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut tracklets = Vec::new();
    let mut links = Vec::new();
    for b in 0..blocks {
        let (mut t, l) = random_scores(per_block, seed * 100 + b as u64, 1.0);
        for x in &mut t {
            x.tracklet_id = format!("b{b}/{}", x.tracklet_id);
        }
        links.extend(l.into_iter().filter(|_| rng.random_bool(keep)).map(|mut x| {
            x.from_tracklet_id = format!("b{b}/{}", x.from_tracklet_id);
            x.to_tracklet_id = format!("b{b}/{}", x.to_tracklet_id);
            x
        }));
        tracklets.push(t);
    }
    let mut interleaved = Vec::new();
    for i in 0..per_block {
        for t in &tracklets {
            interleaved.push(t[i].clone());
        }
    }
    // Links in a seeded shuffled order: components must not depend on the order links come in.
    for k in (1..links.len()).rev() {
        links.swap(k, rng.random_range(0..=k));
    }
    (interleaved, links)
}

/// Solving per connected component gives the whole network's optimum: the same cost, the same trajectories
/// (random costs make the optimum unique) and the same margins, against one solve of the whole network.
#[test]
fn components_solved_apart_give_the_optimum_of_the_whole_network() {
    for seed in 1..=12 {
        let keep = [1.0, 0.7, 0.4][seed as usize % 3];
        let blocks = 1 + seed as usize % 4;
        let (tracklets, links) = random_components(blocks, 60, keep, seed);
        let out = associate::associate(&tracklets, &links, &AssociateParams::default()).unwrap();

        let network = associate::network(&tracklets, &links).unwrap();
        let whole = flow::solve(network.graph());
        assert_close(out.stats.total_cost, whole.cost, &format!("seed {seed}: cost"));
        let mut expected: Vec<Vec<String>> = network
            .trajectories(&whole)
            .iter()
            .map(|p| p.iter().map(|&i| tracklets[i as usize].tracklet_id.clone()).collect())
            .collect();
        let mut got: Vec<Vec<String>> = out.trajectories.iter().map(|t| t.tracklet_ids.clone()).collect();
        expected.sort();
        got.sort();
        assert_eq!(got, expected, "seed {seed}: trajectories");

        let link_arc = |k: usize| (3 * tracklets.len() + k) as u32;
        let used: Vec<usize> = (0..links.len())
            .filter(|&k| whole.arc_flow[link_arc(k) as usize])
            .collect();
        let margins = flow::margins(
            network.graph(),
            &whole,
            &used.iter().map(|&k| link_arc(k)).collect::<Vec<_>>(),
        );
        let mut whole_margin = std::collections::BTreeMap::new();
        for (&k, m) in used.iter().zip(margins) {
            whole_margin.insert((links[k].from_tracklet_id.clone(), links[k].to_tracklet_id.clone()), m);
        }
        let mut checked = 0;
        for l in out.trajectories.iter().flat_map(|t| &t.links) {
            let m = whole_margin[&(l.from_tracklet_id.clone(), l.to_tracklet_id.clone())];
            assert_close(
                l.margin,
                m,
                &format!("seed {seed}: margin of {} → {}", l.from_tracklet_id, l.to_tracklet_id),
            );
            checked += 1;
        }
        assert_eq!(checked, used.len());
        assert!(out.stats.components >= blocks as u64, "seed {seed}: {:?}", out.stats);
        assert!(
            out.stats.largest_component_tracklets <= 60,
            "seed {seed}: {:?}",
            out.stats
        );
    }
}

/// The components of a small graph: ordered by their first tracklet, isolated tracklets on their own.
#[test]
fn components_follow_links_whatever_their_order() {
    let arc = |from, to| associate::LinkArc { from, to, cost: 0.0 };
    let parts = associate::components(6, &[arc(4, 5), arc(0, 2), arc(2, 4)]);
    let got: Vec<(Vec<usize>, Vec<usize>)> = parts.into_iter().map(|c| (c.tracklets, c.links)).collect();
    assert_eq!(
        got,
        vec![(vec![0, 2, 4, 5], vec![0, 1, 2]), (vec![1], vec![]), (vec![3], vec![])]
    );
}

/// Window `spec` of the scores solved alone, as `argus associate --windows` does it.
fn solved_window(
    tracklets: &[TrackletScore],
    links: &[LinkScore],
    spec: &associate::window::WindowSpec,
) -> associate::stitch::WindowOutput {
    let mut window = associate::window::Window::new(tracklets, spec);
    let mut inside = Vec::new();
    for (k, l) in links.iter().enumerate() {
        if window.take(k, l).unwrap() {
            inside.push(l.clone());
        }
    }
    let held: Vec<TrackletScore> = tracklets.iter().filter(|t| window.holds(t)).cloned().collect();
    let out = associate::associate(&held, &inside, &AssociateParams::default()).unwrap();
    associate::stitch::WindowOutput {
        window: window.record().clone(),
        owned: tracklets.iter().filter(|t| window.owns(t)).cloned().collect(),
        trajectories: out.trajectories,
        stats: out.stats,
    }
}

/// Windows of random networks, stitched: one window is the whole network's optimum, margins and all; any
/// cut and overlap gives trajectories with every tracklet on at most one, each link a candidate from one
/// trajectory's tracklet to the next, and a total cost no lower than the optimum's.
#[test]
fn windows_of_random_networks_stitch_into_valid_trajectories_no_cheaper_than_the_optimum() {
    use associate::window::WindowSpec;
    let params = AssociateParams::default();
    for seed in [1, 2, 3] {
        let (tracklets, links) = random_scores(300, seed, 1.0);
        let whole = associate::associate(&tracklets, &links, &params).unwrap();
        let candidates: std::collections::BTreeSet<(&str, &str)> = links
            .iter()
            .map(|l| (l.from_tracklet_id.as_str(), l.to_tracklet_id.as_str()))
            .collect();
        for windows in 1..=5u64 {
            for overlap_s in [0.0, 3.0, 12.0, 40.0] {
                let parts: Vec<_> = (0..windows)
                    .map(|window| {
                        let spec = WindowSpec {
                            windows,
                            window,
                            overlap_s,
                        };
                        solved_window(&tracklets, &links, &spec)
                    })
                    .collect();
                let stitched = associate::stitch::stitch(&parts, &params).unwrap().output;
                let what = format!("seed {seed}, {windows} windows, overlap {overlap_s} s");
                if windows == 1 {
                    assert_eq!(stitched, whole, "{what}");
                }
                let mut seen = std::collections::BTreeSet::new();
                for t in &stitched.trajectories {
                    for (k, id) in t.tracklet_ids.iter().enumerate() {
                        assert!(seen.insert(id.clone()), "{what}: {id} twice");
                        if let Some(l) = t.links.get(k) {
                            assert_eq!(&l.to_tracklet_id, &t.tracklet_ids[k + 1], "{what}");
                            let key = (l.from_tracklet_id.as_str(), l.to_tracklet_id.as_str());
                            assert!(candidates.contains(&key), "{what}: {key:?}");
                        }
                    }
                }
                assert_eq!(stitched.stats.candidate_links as usize, links.len(), "{what}");
                assert!(
                    stitched.stats.total_cost >= whole.stats.total_cost - 1e-9,
                    "{what}: {} below the optimum {}",
                    stitched.stats.total_cost,
                    whole.stats.total_cost
                );
            }
        }
    }
    // A window sees every link once and refuses a bad one as the whole network's check does.
    let (tracklets, mut links) = four();
    links[2].to_tracklet_id = "cam_9/0/0".into();
    let spec = WindowSpec {
        windows: 2,
        window: 1,
        overlap_s: 5.0,
    };
    let mut window = associate::window::Window::new(&tracklets, &spec);
    assert_eq!(
        window.take(2, &links[2]).unwrap_err(),
        associate::network(&tracklets, &links).unwrap_err()
    );
}
