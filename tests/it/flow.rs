//! The min-cost-flow solver against a plain reference solver (Bellman-Ford successive shortest paths) and brute
//! force (every set of arc-disjoint source→sink paths) on random DAGs, the tracklet network, the DIMACS-like
//! format both ways, and `argus flow` on the muSSP sample.

use std::path::PathBuf;

use argus::flow::random::{self, RandomParams};
use argus::flow::{self, dimacs, Arc, Graph, GraphError, Solution, TrackletCosts, TrackletGraphBuilder};
use proptest::prelude::*;

use crate::support::{argus, ok, scratch, stderr, stdout};

// --- the reference solver and brute force -------------------------------------------------------------------

/// Successive shortest paths with Bellman-Ford on the residual graph (no potentials, no clipping, no
/// pruning): the textbook method, kept plain so that it can be trusted. Returns (cost, paths).
fn reference(graph: &Graph) -> (f64, usize) {
    let (n, arcs) = (graph.node_count(), graph.arcs());
    let (s, t) = (graph.source() as usize, graph.sink() as usize);
    let mut flow = vec![false; arcs.len()];
    let mut paths = 0;
    loop {
        let mut dist = vec![f64::INFINITY; n];
        let mut via = vec![usize::MAX; n];
        dist[s] = 0.0;
        for _ in 0..n {
            let mut changed = false;
            for (i, a) in arcs.iter().enumerate() {
                let (from, to, cost) = if flow[i] {
                    (a.head as usize, a.tail as usize, -a.cost)
                } else {
                    (a.tail as usize, a.head as usize, a.cost)
                };
                if dist[from] + cost < dist[to] - 1e-12 {
                    dist[to] = dist[from] + cost;
                    via[to] = i;
                    changed = true;
                }
            }
            if !changed {
                break;
            }
        }
        // Stop unless the path lowers the cost (an unreachable sink has distance +inf).
        if dist[t] >= -1e-9 {
            break;
        }
        let mut v = t;
        while v != s {
            let i = via[v];
            flow[i] = !flow[i];
            v = if flow[i] { arcs[i].tail } else { arcs[i].head } as usize;
        }
        paths += 1;
    }
    let cost = arcs.iter().zip(&flow).filter(|(_, &f)| f).map(|(a, _)| a.cost).sum();
    (cost, paths)
}

/// The cheapest set of pairwise arc-disjoint source→sink paths, by enumerating them all (graphs of at most
/// 64 arcs and a few dozen paths). `None` when there are too many paths to try.
fn brute_force(graph: &Graph) -> Option<f64> {
    let arcs = graph.arcs();
    assert!(arcs.len() <= 64);
    // Every path as (arc mask, cost).
    let mut paths: Vec<(u64, f64)> = Vec::new();
    let mut stack = vec![(graph.source(), 0u64, 0.0)];
    while let Some((v, mask, cost)) = stack.pop() {
        if v == graph.sink() {
            paths.push((mask, cost));
            continue;
        }
        for (i, a) in arcs.iter().enumerate().filter(|(_, a)| a.tail == v) {
            stack.push((a.head, mask | 1 << i, cost + a.cost));
        }
        if paths.len() > 40 {
            return None;
        }
    }
    fn best(paths: &[(u64, f64)], used: u64) -> f64 {
        let Some((&(mask, cost), rest)) = paths.split_first() else {
            return 0.0;
        };
        let without = best(rest, used);
        if mask & used == 0 {
            without.min(cost + best(rest, used | mask))
        } else {
            without
        }
    }
    Some(best(&paths, 0))
}

/// What every solution must be: paths from source to sink along arcs with flow, each arc with flow used once,
/// the cost their sum, and no arc with flow left out.
#[track_caller]
fn check_solution(graph: &Graph, solution: &Solution) {
    let arcs = graph.arcs();
    let mut used = vec![false; arcs.len()];
    for path in &solution.paths {
        assert_eq!(path.first(), Some(&graph.source()), "{path:?}");
        assert_eq!(path.last(), Some(&graph.sink()), "{path:?}");
        for step in path.windows(2) {
            let i = (0..arcs.len())
                .find(|&i| solution.arc_flow[i] && !used[i] && arcs[i].tail == step[0] && arcs[i].head == step[1])
                .unwrap_or_else(|| panic!("step {step:?} of {path:?} has no arc with flow left"));
            used[i] = true;
        }
    }
    assert_eq!(used, solution.arc_flow, "every arc with flow lies on exactly one path");
    let cost: f64 = arcs.iter().zip(&used).filter(|(_, &u)| u).map(|(a, _)| a.cost).sum();
    assert!((cost - solution.cost).abs() < 1e-9, "{cost} vs {}", solution.cost);
    assert_eq!(solution.stats.paths, solution.paths.len());
}

#[track_caller]
fn assert_close(a: f64, b: f64, what: &str) {
    assert!(
        (a - b).abs() <= 1e-9 * (1.0 + a.abs().max(b.abs())),
        "{what}: {a} vs {b}"
    );
}

/// Every residual arc of the kept arcs has a non-negative reduced cost under the solution's potentials.
#[track_caller]
fn check_reduced_costs(graph: &Graph, solution: &Solution) {
    let pi = &solution.potentials;
    for (i, a) in graph.arcs().iter().enumerate() {
        if !solution.arc_usable[i] {
            continue;
        }
        let (from, to, cost) = if solution.arc_flow[i] {
            (a.head, a.tail, -a.cost)
        } else {
            (a.tail, a.head, a.cost)
        };
        let reduced = cost + pi[from as usize] - pi[to as usize];
        assert!(
            reduced >= -1e-9,
            "arc {i} {a:?} (flow {}): reduced cost {reduced}",
            solution.arc_flow[i]
        );
    }
}

/// Each arc with flow (but those of the source and the sink, which `margins` does not take): its margin
/// equals the optimum of the graph without it minus the optimum.
#[track_caller]
fn check_margins(graph: &Graph) {
    let solution = flow::solve(graph);
    check_reduced_costs(graph, &solution);
    let inner = |a: &Arc| a.tail != graph.source() && a.head != graph.sink();
    let used: Vec<u32> = (0..graph.arcs().len() as u32)
        .filter(|&i| solution.arc_flow[i as usize] && inner(&graph.arcs()[i as usize]))
        .collect();
    let margins = flow::margins(graph, &solution, &used);
    assert_eq!(margins.len(), used.len());
    for (&i, &margin) in used.iter().zip(&margins) {
        let mut arcs = graph.arcs().to_vec();
        arcs.remove(i as usize);
        let without = Graph::new(graph.node_count(), graph.source(), graph.sink(), arcs).expect("still a DAG");
        let resolved = flow::solve(&without).cost;
        assert_close(
            margin,
            resolved - solution.cost,
            &format!("margin of arc {i} {:?}", graph.arcs()[i as usize]),
        );
    }
}

// --- random graphs -----------------------------------------------------------------------------------------

/// A random DAG on `n` nodes: ranks in a random order (so node ids are not topological), the source of rank 0,
/// the sink of the last rank, arcs from a lower to a higher rank, never into the source or out of the sink.
fn dag(max_nodes: usize, max_arcs: usize, costs: impl Strategy<Value = f64> + Clone) -> impl Strategy<Value = Graph> {
    (2..=max_nodes)
        .prop_flat_map(move |n| {
            let arc = (0..n - 1, 1..n, costs.clone());
            (
                Just((0..n as u32).collect::<Vec<u32>>()).prop_shuffle(),
                proptest::collection::vec(arc, 0..=max_arcs),
            )
        })
        .prop_map(|(rank_to_node, raw)| {
            let n = rank_to_node.len();
            let arcs = raw
                .into_iter()
                .filter(|(a, b, _)| a < b)
                .map(|(a, b, cost)| Arc {
                    tail: rank_to_node[a],
                    head: rank_to_node[b],
                    cost,
                })
                .collect();
            Graph::new(n, rank_to_node[0], rank_to_node[n - 1], arcs).expect("arcs go up the ranks")
        })
}

/// A random network in tracklet form: tracklets in time order, links forward, costs of the association's
/// shape (links sometimes dearer than exit + entry, to exercise clipping).
fn tracklet_network(max_tracklets: usize, max_links: usize) -> impl Strategy<Value = argus::flow::TrackletGraph> {
    let costs = (0.5..4.0f64, -6.0..1.0f64, 0.5..4.0f64);
    (1..=max_tracklets)
        .prop_flat_map(move |n| {
            (
                proptest::collection::vec(costs.clone(), n),
                proptest::collection::vec((0..n, 0..n, -1.0..7.0f64), 0..=max_links),
            )
        })
        .prop_map(|(tracklets, links)| {
            let mut builder = TrackletGraphBuilder::new();
            for (entry, detection, exit) in tracklets {
                builder.add_tracklet(TrackletCosts { entry, detection, exit });
            }
            for (a, b, cost) in links {
                if a < b {
                    builder.add_link(a as u32, b as u32, cost);
                }
            }
            builder.build().expect("links go forward")
        })
}

fn integer_cost() -> impl Strategy<Value = f64> + Clone {
    (-8i32..=8).prop_map(f64::from)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]

    #[test]
    fn tiny_dags_with_integer_costs_agree_with_reference_and_brute_force(graph in dag(7, 14, integer_cost())) {
        let solution = flow::solve(&graph);
        check_solution(&graph, &solution);
        let (reference_cost, _) = reference(&graph);
        assert_close(solution.cost, reference_cost, "solver vs reference");
        if let Some(brute) = brute_force(&graph) {
            assert_close(solution.cost, brute, "solver vs brute force");
        }
        prop_assert_eq!(&flow::solve(&graph), &solution, "the same graph gives the same solution");
    }

    #[test]
    fn tiny_dags_with_real_costs_agree_with_brute_force(graph in dag(8, 16, -5.0..5.0f64)) {
        let solution = flow::solve(&graph);
        check_solution(&graph, &solution);
        if let Some(brute) = brute_force(&graph) {
            assert_close(solution.cost, brute, "solver vs brute force");
        }
    }

    #[test]
    fn tiny_tracklet_networks_agree_with_brute_force(network in tracklet_network(6, 12)) {
        let graph = network.graph();
        let solution = flow::solve(graph);
        check_solution(graph, &solution);
        if let Some(brute) = brute_force(graph) {
            assert_close(solution.cost, brute, "solver vs brute force");
        }
        // Node-disjoint in the tracklets: no tracklet on two trajectories, each trajectory forward in time.
        let trajectories = network.trajectories(&solution);
        let mut seen = vec![false; network.tracklet_count()];
        for trajectory in &trajectories {
            prop_assert!(!trajectory.is_empty());
            prop_assert!(trajectory.windows(2).all(|w| w[0] < w[1]), "{:?}", trajectory);
            for &k in trajectory {
                prop_assert!(!seen[k as usize], "tracklet {} twice in {:?}", k, trajectories);
                seen[k as usize] = true;
            }
        }
    }

    #[test]
    fn tracklet_networks_agree_with_reference(network in tracklet_network(40, 160)) {
        let graph = network.graph();
        let solution = flow::solve(graph);
        check_solution(graph, &solution);
        assert_close(solution.cost, reference(graph).0, "solver vs reference");
    }

    #[test]
    fn potentials_certify_the_optimum(graph in dag(8, 18, -5.0..5.0f64)) {
        let solution = flow::solve(&graph);
        check_reduced_costs(&graph, &solution);
    }

    #[test]
    fn margins_equal_the_rise_of_a_resolve_without_the_arc(network in tracklet_network(12, 40)) {
        check_margins(network.graph());
    }

    #[test]
    fn margins_on_any_dag_equal_a_resolve(graph in dag(8, 18, integer_cost())) {
        check_margins(&graph);
    }

    #[test]
    fn dimacs_round_trips(network in tracklet_network(12, 30)) {
        let graph = network.graph();
        let text = dimacs::to_dimacs(graph);
        prop_assert_eq!(&dimacs::parse("g.txt", &text).expect("our own output reads back"), graph);
    }

    #[test]
    fn dimacs_of_any_dag_solves_to_the_same_optimum(graph in dag(7, 14, -5.0..5.0f64)) {
        // Source and sink are renumbered to 1 and NODES; the optimum does not depend on numbering.
        let back = dimacs::parse("g.txt", &dimacs::to_dimacs(&graph)).expect("our own output reads back");
        prop_assert_eq!(back.arcs().len(), graph.arcs().len());
        assert_close(flow::solve(&back).cost, flow::solve(&graph).cost, "after the round trip");
    }
}

#[test]
fn random_networks_of_the_referee_agree_with_reference() {
    for seed in 0..6 {
        let params = RandomParams {
            tracklets: 150,
            links_per_tracklet: 1 + seed as usize,
            window: 12,
            seed,
        };
        let network = random::tracklet_graph(params);
        assert_eq!(
            random::tracklet_graph(params),
            network,
            "the same parameters give the same network"
        );
        let solution = flow::solve(network.graph());
        check_solution(network.graph(), &solution);
        assert_close(solution.cost, reference(network.graph()).0, &format!("seed {seed}"));
    }
}

// --- the network and its special cases ----------------------------------------------------------------------

fn two_tracklets(link: f64) -> argus::flow::TrackletGraph {
    let mut b = TrackletGraphBuilder::new();
    let costs = TrackletCosts {
        entry: 2.0,
        detection: -4.0,
        exit: 1.0,
    };
    let a = b.add_tracklet(costs);
    let c = b.add_tracklet(costs);
    b.add_link(a, c, link);
    b.build().unwrap()
}

#[test]
fn a_link_dearer_than_exit_plus_entry_is_clipped_and_never_chosen() {
    // exit(a) + entry(c) = 3: a link at 3.5 is clipped, two trajectories; at 2.5 one trajectory through it.
    let clipped = flow::solve(two_tracklets(3.5).graph());
    assert_eq!(clipped.stats.clipped_arcs, 1);
    assert_eq!(two_tracklets(3.5).trajectories(&clipped), vec![vec![0], vec![1]]);
    assert_close(clipped.cost, -2.0, "two paths of cost -1");
    let linked = flow::solve(two_tracklets(2.5).graph());
    assert_eq!(linked.stats.clipped_arcs, 0);
    assert_eq!(two_tracklets(2.5).trajectories(&linked), vec![vec![0, 1]]);
    assert_close(linked.cost, 2.0 - 4.0 + 2.5 - 4.0 + 1.0, "one path");
    // At equality (3.0) the link is kept; either optimum costs the same.
    let tie = flow::solve(two_tracklets(3.0).graph());
    assert_eq!(tie.stats.clipped_arcs, 0);
    assert_close(tie.cost, -2.0, "tie");
}

#[test]
fn no_path_when_nothing_lowers_the_cost() {
    let mut b = TrackletGraphBuilder::new();
    b.add_tracklet(TrackletCosts {
        entry: 1.0,
        detection: -0.5,
        exit: 1.0,
    });
    let solution = flow::solve(b.build().unwrap().graph());
    assert!(solution.paths.is_empty());
    assert_eq!(solution.cost, 0.0);
    // A zero-cost path does not lower the cost either.
    let g = Graph::new(
        2,
        0,
        1,
        vec![Arc {
            tail: 0,
            head: 1,
            cost: 0.0,
        }],
    )
    .unwrap();
    assert!(flow::solve(&g).paths.is_empty());
    // Nor can arcs off every source→sink path (here all four nodes are on none, and are pruned).
    let g = Graph::new(
        4,
        0,
        3,
        vec![
            Arc {
                tail: 0,
                head: 1,
                cost: -5.0,
            },
            Arc {
                tail: 2,
                head: 3,
                cost: -5.0,
            },
        ],
    )
    .unwrap();
    let s = flow::solve(&g);
    assert!(s.paths.is_empty());
    assert_eq!(s.stats.pruned_nodes, 4);
}

#[test]
fn the_second_path_may_reroute_the_first() {
    // The classic case: the cheapest single path 0-1-2-3 blocks two disjoint paths 0-1-3 and 0-2-3, which the
    // second augmentation finds by sending flow back along 1-2.
    let arc = |tail, head, cost| Arc { tail, head, cost };
    let g = Graph::new(
        4,
        0,
        3,
        vec![
            arc(0, 1, -1.0),
            arc(0, 2, -1.0),
            arc(1, 2, -10.0),
            arc(1, 3, -1.0),
            arc(2, 3, -1.0),
        ],
    )
    .unwrap();
    let s = flow::solve(&g);
    check_solution(&g, &s);
    assert_close(s.cost, -12.0, "0-1-2-3 alone");
    let g = Graph::new(
        4,
        0,
        3,
        vec![
            arc(0, 1, -3.0),
            arc(0, 2, -3.0),
            arc(1, 2, -1.0),
            arc(1, 3, -3.0),
            arc(2, 3, -3.0),
        ],
    )
    .unwrap();
    let s = flow::solve(&g);
    check_solution(&g, &s);
    assert_close(s.cost, -12.0, "two paths");
    assert_eq!(s.paths, vec![vec![0, 1, 3], vec![0, 2, 3]]);
}

/// Regression: an arc straight from the source to the sink, once it carries flow, is no longer the sink's
/// candidate (the solver once took it again and again).
#[test]
fn an_arc_from_source_to_sink_is_used_once() {
    let arc = |tail, head, cost| Arc { tail, head, cost };
    let g = Graph::new(
        3,
        0,
        2,
        vec![arc(0, 2, -1.0), arc(0, 1, -2.0), arc(1, 2, -2.0), arc(0, 2, -0.5)],
    )
    .unwrap();
    let s = flow::solve(&g);
    check_solution(&g, &s);
    assert_close(s.cost, -5.5, "all three paths");
    assert_eq!(s.paths.len(), 3);
}

#[test]
fn tracklet_costs_come_from_probabilities() {
    let c = TrackletCosts::from_probabilities(0.1, 0.2, 0.5).unwrap();
    assert_close(c.entry, -(0.1f64).ln(), "entry");
    assert_close(c.detection, (0.25f64).ln(), "own arc, ln(β / (1 − β))");
    assert_close(c.exit, (2.0f64).ln(), "exit");
    assert!(TrackletCosts::from_probabilities(0.0, 0.2, 0.5).is_none());
    assert!(TrackletCosts::from_probabilities(0.1, 1.0, 0.5).is_none());
    assert_eq!(flow::link_cost(1.0), Some(0.0));
    assert_eq!(flow::link_cost(1.5), None);
}

#[test]
fn networks_that_are_not_dags_or_have_unknown_tracklets_are_refused() {
    let arc = |tail, head| Arc { tail, head, cost: 1.0 };
    let e = Graph::new(5, 0, 4, vec![arc(0, 1), arc(1, 2), arc(2, 3), arc(3, 1), arc(3, 4)]).unwrap_err();
    assert_eq!(
        e,
        GraphError::Cycle {
            arc: 1,
            tail: 1,
            head: 2
        }
    );
    assert_eq!(
        Graph::new(3, 0, 2, vec![arc(1, 0)]).unwrap_err(),
        GraphError::ArcIntoSource { arc: 0 }
    );
    assert_eq!(
        Graph::new(3, 0, 2, vec![arc(2, 1)]).unwrap_err(),
        GraphError::ArcOutOfSink { arc: 0 }
    );
    let mut b = TrackletGraphBuilder::new();
    b.add_tracklet(TrackletCosts {
        entry: 1.0,
        detection: -1.0,
        exit: 1.0,
    });
    b.add_link(0, 3, 1.0);
    assert_eq!(
        b.build().unwrap_err().to_string(),
        "link 0: tracklet 3 is not below the tracklet count 1"
    );
    let mut b = TrackletGraphBuilder::new();
    for _ in 0..2 {
        b.add_tracklet(TrackletCosts {
            entry: 1.0,
            detection: -1.0,
            exit: 1.0,
        });
    }
    b.add_link(0, 1, 1.0);
    b.add_link(1, 0, 1.0);
    assert!(matches!(b.build().unwrap_err(), GraphError::Cycle { .. }));
}

// --- the DIMACS-like format ---------------------------------------------------------------------------------

/// Parses `text` and checks the error message (file:line: field: "value": expected ...).
#[track_caller]
fn check_error(text: &str, expected: &str) {
    let e = dimacs::parse("g.txt", text).expect_err("the text is malformed");
    assert_eq!(e.to_string(), expected);
}

#[test]
fn dimacs_errors_say_where_and_what_was_expected() {
    check_error(
        "a 1 2 3\n",
        r#"g.txt:1: "a": expected the problem line `p min NODES ARCS` first"#,
    );
    check_error(
        "p max 3 1\n",
        r#"g.txt:1: problem: "max": expected min (a min-cost-flow problem)"#,
    );
    check_error(
        "p min 1 0\n",
        r#"g.txt:1: NODES: "1": expected an integer from 2 to 2^31 − 1"#,
    );
    check_error(
        "p min 3 1\nc x\na 1 4 2\n",
        r#"g.txt:3: HEAD: "4": expected a node id from 1 to 3"#,
    );
    check_error(
        "p min 3 1\na 1 2 nan\n",
        r#"g.txt:2: COST: "nan": expected a finite number"#,
    );
    check_error(
        "p min 3 1\na 1 2 x\n",
        r#"g.txt:2: COST: "x": expected a finite number"#,
    );
    check_error(
        "p min 3 1\na 1 2\n",
        r#"g.txt:2: a: "a 1 2": expected 4 fields `a TAIL HEAD COST` (or 6: `a TAIL HEAD 0 1 COST`)"#,
    );
    check_error(
        "p min 3 1\na 1 2 0 2 5\n",
        r#"g.txt:2: CAP: "2": expected 1 (every arc has capacity 1)"#,
    );
    check_error(
        "p min 3 1\na 2 1 5\n",
        r#"g.txt:2: HEAD: "1": expected not 1: no arc enters the source"#,
    );
    check_error(
        "p min 3 1\na 3 2 5\n",
        r#"g.txt:2: TAIL: "3": expected not 3: no arc leaves the sink"#,
    );
    check_error(
        "p min 3 2\na 1 2 5\n",
        r#"g.txt:1: ARCS: "2": expected the number of arc lines, 1"#,
    );
    check_error(
        "p min 3 1\na 1 2 5\na 2 3 5\n",
        r#"g.txt:3: a: "a 2 3 5": expected no more than the 1 arcs of the problem line"#,
    );
    check_error(
        "p min 3 1\nn 2 0\n",
        r#"g.txt:2: ID: "2": expected 1 (the source) or 3 (the sink): other nodes have no supply"#,
    );
    check_error(
        "p min 3 1\nn 1 4\n",
        r#"g.txt:2: SUPPLY: "4": expected 0 (the flow amount is free)"#,
    );
    check_error(
        "p min 3 0\nx\n",
        r#"g.txt:2: "x": expected a line starting with p, c, n or a"#,
    );
    check_error(
        "c nothing\n",
        r#"g.txt: p: "": expected a problem line `p min NODES ARCS`"#,
    );
    check_error(
        "p min 4 4\na 1 2 1\na 2 3 1\na 3 2 1\na 3 4 1\n",
        r#"g.txt:3: a: "a 2 3 1": expected arc 1 (1 → 2) lies on a directed cycle: expected a DAG"#,
    );
}

#[test]
fn dimacs_reads_comments_supplies_and_the_standard_arc_form() {
    let text = "c a comment\np min 4 3\nn 1 0\nn 4 0\n\na 1 2 -1.5\na\t2 3 0 1 -2\na 3 4 0.25\n";
    let g = dimacs::parse("g.txt", text).unwrap();
    assert_eq!((g.node_count(), g.source(), g.sink()), (4, 0, 3));
    assert_eq!(
        g.arcs()[1],
        Arc {
            tail: 1,
            head: 2,
            cost: -2.0
        }
    );
    assert_close(flow::solve(&g).cost, -3.25, "one path");
}

// --- the command --------------------------------------------------------------------------------------------

fn mussp_sample() -> Option<PathBuf> {
    let data = std::env::var_os("ARGUS_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| crate::support::root().join("../shared/data"));
    let path = data.join("mussp-sample/input_MOT_seq07_followme.txt");
    if path.is_file() {
        Some(path)
    } else {
        eprintln!("skipping: {} not found (set ARGUS_DATA)", path.display());
        None
    }
}

#[test]
fn flow_solve_finds_the_optimum_of_the_mussp_sample() {
    let Some(path) = mussp_sample() else { return };
    let out = argus(["flow".as_ref(), "solve".as_ref(), "--json".as_ref(), path.as_os_str()]);
    ok(&out);
    let v: serde_json::Value = serde_json::from_str(&stdout(&out)).unwrap();
    // OR-tools SimpleMinCostFlow on the costs scaled by 10^7 (exact at 7 decimals): -1224515500028 / 10^7,
    // with 470 paths (tools/ortools_referee.py checks this every run).
    assert!((v["cost"].as_f64().unwrap() - -122451.5500028).abs() < 1e-6, "{v}");
    assert_eq!(v["paths"], 470);
    assert!(v.get("solve_s").is_none(), "wall-clock time only in bench: {v}");
    assert_eq!(v["stats"]["dijkstra_runs"], 470);
    let timed = argus([
        "bench".as_ref(),
        "flow".as_ref(),
        "--json".as_ref(),
        "--repeat".as_ref(),
        "1".as_ref(),
        path.as_os_str(),
    ]);
    ok(&timed);
    let t: serde_json::Value = serde_json::from_str(&stdout(&timed)).unwrap();
    assert!(t["solve_s"].as_f64().unwrap() > 0.0, "{t}");
    assert_eq!(t["cost"], v["cost"], "bench flow solves the same problem");
    assert_eq!(stdout(&timed).lines().count(), 1, "JSON Lines");
}

#[test]
fn flow_export_writes_what_solve_reads_the_same_for_the_same_seed() {
    let dir = scratch();
    let a = dir.path().join("a.txt");
    let b = dir.path().join("b.txt");
    for path in [&a, &b] {
        ok(&argus([
            "-q".as_ref(),
            "flow".as_ref(),
            "export".as_ref(),
            "--random".as_ref(),
            "300".as_ref(),
            "--seed".as_ref(),
            "7".as_ref(),
            "-o".as_ref(),
            path.as_os_str(),
        ]));
    }
    let text = std::fs::read_to_string(&a).unwrap();
    assert_eq!(
        text,
        std::fs::read_to_string(&b).unwrap(),
        "byte-identical for the same seed"
    );
    let network = random::tracklet_graph(RandomParams {
        tracklets: 300,
        links_per_tracklet: 4,
        window: 20,
        seed: 7,
    });
    assert_eq!(text, dimacs::to_dimacs(network.graph()));
    let out = argus([
        "flow".as_ref(),
        "solve".as_ref(),
        "--json".as_ref(),
        "--paths".as_ref(),
        a.as_os_str(),
    ]);
    ok(&out);
    let v: serde_json::Value = serde_json::from_str(&stdout(&out)).unwrap();
    let solution = flow::solve(network.graph());
    assert_close(v["cost"].as_f64().unwrap(), solution.cost, "command vs library");
    let ids: Vec<Vec<u32>> = solution
        .paths
        .iter()
        .map(|p| p.iter().map(|v| v + 1).collect())
        .collect();
    assert_eq!(v["path_nodes"], serde_json::json!(ids));
}

#[test]
fn flow_solve_names_the_line_of_a_bad_file_and_exits_2() {
    let dir = scratch();
    let path = dir.path().join("bad.txt");
    std::fs::write(&path, "p min 3 1\na 1 9 1.0\n").unwrap();
    let out = argus(["flow".as_ref(), "solve".as_ref(), path.as_os_str()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        stderr(&out).contains(r#"bad.txt:2: HEAD: "9": expected a node id from 1 to 3"#),
        "{}",
        stderr(&out)
    );
}
