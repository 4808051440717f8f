"""Referee and benchmark for `argus flow solve`: OR-tools' SimpleMinCostFlow on the same graphs.

Graphs: the muSSP sample (../shared/data/mussp-sample, 40,422 nodes, 98,256 arcs) and random networks in tracklet
form written by `argus flow export --random N --seed S` (sizes and seeds below). The referee reads every file
with its own parser (the DIMACS-like text: `p min N M`, `a TAIL HEAD COST`, `n` and `c` lines; node 1 the
source, node N the sink, capacity 1) and does not trust argus's.

Modelling the free flow amount in OR-tools: SimpleMinCostFlow needs fixed supplies, so the referee adds a bypass
arc source -> sink of cost 0 and capacity K = the number of arcs out of the source (no flow can use more paths),
and sets supply K at the source and -K at the sink. Every real flow amount k <= K is then feasible (K - k units
take the bypass at no cost), so the optimum is the minimum over k of the min-cost k-flow: exactly the free-amount
optimum. The number of paths is K minus the flow on the bypass.

Costs: OR-tools takes integers, so costs are scaled by 10^7 and rounded. The muSSP sample (7 decimals) and the
random networks (6) are on that grid, so OR-tools solves exactly the same problem; pass: |argus cost - OR-tools
cost| <= 1e-6. Association graphs exported from scores files (`argus flow export SCORES`, costs -ln p) are not:
there OR-tools solves the rounded problem, its solution is costed with the real costs, and argus must be no worse
than that solution (its cost <= OR-tools' real cost + 1e-9) and within the rounding of it (each arc is off by at
most 0.5e-7, so |difference| <= 1e-7 per arc with flow + 1e-6). The numbers of paths are printed side by side;
they may differ only between optima of equal cost.

Usage:
  ortools_referee.py --argus PATH [--data DIR] [--graphs DIR]
                                                     one line per graph, then `ortools-referee: N passed, M failed`;
                                                     exits non-zero on a mismatch. --graphs: also every *.txt in
                                                     DIR (default: the association graphs the tests export into
                                                     target/tmp/argus-outputs/flow-graphs)
  ortools_referee.py --self-test                     the modelling on hand-made graphs with known optima
  ortools_referee.py --bench --argus PATH [--runs R] [--arcs 100000,1000000]
                                                     times the solve alone of both sides on the muSSP sample and
                                                     on random networks of about the given numbers of arcs
                                                     (10^5, 10^6, 10^7 by default; fewer runs on the larger),
                                                     interleaved (one OR-tools solve, then one argus process
                                                     that solves R times); medians, the ratio, and the slope of
                                                     argus's time against the number of arcs
When the muSSP sample is missing it is skipped with a note, as the tests skip.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from ortools.graph.python import min_cost_flow

ROOT = Path(__file__).resolve().parent.parent
SCALE = 10**7
TOLERANCE = 1e-6
# (tracklets, links per tracklet, window, seed): small to mid-sized networks, a few shapes each.
RANDOM_GRAPHS = [
    (1, 1, 1, 1),
    (5, 2, 3, 2),
    (20, 1, 2, 3),
    (50, 3, 10, 4),
    (200, 4, 20, 5),
    (200, 8, 8, 6),
    (1000, 2, 50, 7),
    (1000, 6, 20, 8),
    (5000, 4, 20, 9),
    (5000, 10, 100, 10),
]


class Graph:
    def __init__(self, nodes: int, tails: np.ndarray, heads: np.ndarray, costs: np.ndarray):
        self.nodes, self.tails, self.heads, self.costs = nodes, tails, heads, costs


def parse_dimacs(path: Path) -> Graph:
    """The referee's own reader: 0-based ids, source 0, sink nodes - 1."""
    nodes, declared = None, None
    tails, heads, costs = [], [], []
    with open(path, encoding="utf-8") as f:
        for number, line in enumerate(f, 1):
            fields = line.split()
            if not fields or fields[0] in ("c", "n"):
                continue
            if fields[0] == "p":
                if fields[1] != "min":
                    raise ValueError(f"{path}:{number}: expected `p min`")
                nodes, declared = int(fields[2]), int(fields[3])
            elif fields[0] == "a":
                cost = fields[3] if len(fields) == 4 else fields[5]
                tails.append(int(fields[1]) - 1)
                heads.append(int(fields[2]) - 1)
                costs.append(float(cost))
            else:
                raise ValueError(f"{path}:{number}: unknown line type {fields[0]!r}")
    if nodes is None or declared != len(tails):
        raise ValueError(f"{path}: problem line missing or arc count {declared} != {len(tails)} arc lines")
    return Graph(nodes, np.array(tails, np.int64), np.array(heads, np.int64), np.array(costs, np.float64))


def scaled_costs(g: Graph, exact: bool = True) -> np.ndarray:
    """Costs times 10^7, rounded; with `exact`, refuses costs off the 10^-7 grid (rounding would change the
    problem)."""
    scaled = np.rint(g.costs * SCALE)
    worst = float(np.max(np.abs(scaled - g.costs * SCALE))) if len(g.costs) else 0.0
    if exact and worst > 1e-3:  # more than float rounding: the cost is not on the 10^-7 grid
        raise ValueError(f"a cost is not a multiple of 1e-7 (off by {worst / SCALE:g}): scaling would change the problem")
    return scaled.astype(np.int64)


def on_grid(g: Graph) -> bool:
    scaled = np.rint(g.costs * SCALE)
    return not len(g.costs) or float(np.max(np.abs(scaled - g.costs * SCALE))) <= 1e-3


def ortools_real_cost(g: Graph, costs: np.ndarray) -> tuple[float, int, int]:
    """OR-tools on the rounded costs: (its solution's cost under the real costs, paths, arcs with flow)."""
    smcf, k, bypass = ortools_model(g, costs)
    if smcf.solve() != smcf.OPTIMAL:
        raise RuntimeError("OR-tools did not find an optimum")
    flows = np.array([smcf.flow(i) for i in range(len(g.tails))], np.int64)
    return float(np.dot(flows, g.costs)), k - smcf.flow(bypass), int(flows.sum())


def ortools_model(g: Graph, costs: np.ndarray):
    """The network with the bypass arc (last arc) and supplies +-K; returns (solver, K, bypass arc index)."""
    source, sink = 0, g.nodes - 1
    k = int(np.count_nonzero(g.tails == source))
    smcf = min_cost_flow.SimpleMinCostFlow()
    smcf.add_arcs_with_capacity_and_unit_cost(g.tails, g.heads, np.ones(len(g.tails), np.int64), costs)
    bypass = smcf.add_arc_with_capacity_and_unit_cost(source, sink, k, 0)
    smcf.set_node_supply(source, k)
    smcf.set_node_supply(sink, -k)
    return smcf, k, bypass


def ortools_solve(g: Graph, costs: np.ndarray) -> tuple[float, int, float]:
    """(optimal cost, paths, seconds of smcf.solve() alone)."""
    smcf, k, bypass = ortools_model(g, costs)
    t0 = time.perf_counter()
    status = smcf.solve()
    seconds = time.perf_counter() - t0
    if status != smcf.OPTIMAL:
        raise RuntimeError(f"OR-tools status {status}")
    return smcf.optimal_cost() / SCALE, k - smcf.flow(bypass), seconds


def argus_solve(argus: str, path: Path, runs: int = 1) -> dict:
    cmd = [argus, "--quiet", "bench", "flow", "--json", "--repeat", str(runs), str(path)]
    done = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} exited {done.returncode}: {done.stderr.strip()}")
    return json.loads(done.stdout)


def export(argus: str, out: Path, tracklets: int, links: int, window: int, seed: int) -> None:
    cmd = [argus, "--quiet", "flow", "export", "--random", str(tracklets), "--links-per-tracklet", str(links),
           "--window", str(window), "--seed", str(seed), "-o", str(out)]
    subprocess.run(cmd, check=True)


def default_data() -> Path:
    env = os.environ.get("ARGUS_DATA")
    return Path(env) if env else ROOT.parent / "shared" / "data"


def mussp_sample(data: Path) -> Path | None:
    path = data / "mussp-sample" / "input_MOT_seq07_followme.txt"
    if path.is_file():
        return path
    print(f"skip  mussp-sample: {path} not found (set ARGUS_DATA or --data)")
    return None


def referee(argus: str, data: Path, exported: Path) -> int:
    passed = failed = 0
    with tempfile.TemporaryDirectory(prefix="ortools-referee-") as tmp:
        graphs: list[tuple[str, Path]] = []
        sample = mussp_sample(data)
        if sample:
            graphs.append(("mussp-sample", sample))
        if exported.is_dir():
            graphs += [(f"exported {p.name}", p) for p in sorted(exported.glob("*.txt"))]
        else:
            print(f"note  no exported association graphs in {exported} (the tests write them)")
        for tracklets, links, window, seed in RANDOM_GRAPHS:
            name = f"random-{tracklets}x{links}w{window}s{seed}"
            path = Path(tmp) / f"{name}.txt"
            export(argus, path, tracklets, links, window, seed)
            graphs.append((name, path))
        for name, path in graphs:
            try:
                g = parse_dimacs(path)
                exact = on_grid(g)
                if exact:
                    want, want_paths, _ = ortools_solve(g, scaled_costs(g))
                    good = lambda got: abs(got - want) <= TOLERANCE  # noqa: E731
                else:
                    want, want_paths, flow_arcs = ortools_real_cost(g, scaled_costs(g, exact=False))
                    slack = 1e-7 * flow_arcs + TOLERANCE
                    good = lambda got: got <= want + 1e-9 and abs(got - want) <= slack  # noqa: E731
                ours = argus_solve(argus, path)
                got, got_paths = float(ours["cost"]), int(ours["paths"])
            except (ValueError, RuntimeError, subprocess.CalledProcessError) as e:
                print(f"FAIL  {name}  {e}")
                failed += 1
                continue
            line = (f"{name}  nodes={g.nodes} arcs={len(g.tails)}  argus cost={got:.7f} paths={got_paths}  "
                    f"ortools cost={want:.7f} paths={want_paths}{'' if exact else ' (rounded costs, costed exactly)'}")
            if math.isfinite(got) and good(got):
                print(f"ok    {line}")
                passed += 1
            else:
                print(f"FAIL  {line}  (differ by {got - want:g})")
                failed += 1
    print(f"ortools-referee: {passed} passed, {failed} failed")
    return 1 if failed else 0


def self_test() -> int:
    """The modelling on graphs whose optimum is known by hand."""
    def graph(nodes, arcs):
        t, h, c = zip(*arcs) if arcs else ((), (), ())
        return Graph(nodes, np.array(t, np.int64), np.array(h, np.int64), np.array(c, np.float64))

    cases = [
        # One path of cost -12 beats two of -2 each (0-1-2-3 vs 0-1-3 + 0-2-3).
        ("one-path", graph(4, [(0, 1, -1), (0, 2, -1), (1, 2, -10), (1, 3, -1), (2, 3, -1)]), -12.0, 1),
        # Two paths of -6 each beat one of -7; the second reroutes the first.
        ("two-paths", graph(4, [(0, 1, -3), (0, 2, -3), (1, 2, -1), (1, 3, -3), (2, 3, -3)]), -12.0, 2),
        # Nothing lowers the cost: no path (free amount, not forced to send flow).
        ("no-path", graph(3, [(0, 1, 1), (1, 2, -0.5)]), 0.0, 0),
        ("no-arc", graph(2, []), 0.0, 0),
    ]
    failed = 0
    for name, g, cost, paths in cases:
        got, got_paths, _ = ortools_solve(g, scaled_costs(g))
        good = abs(got - cost) <= TOLERANCE and got_paths == paths
        failed += not good
        print(f"{'ok  ' if good else 'FAIL'}  self-test {name}: cost {got} (expected {cost}), paths {got_paths} "
              f"(expected {paths})")
    print(f"ortools-referee self-test: {len(cases) - failed} passed, {failed} failed")
    return 1 if failed else 0


def bench(argus: str, data: Path, runs: int, arc_sizes: list[int]) -> int:
    """Times both sides, interleaved, on the same graphs."""
    rows = []
    with tempfile.TemporaryDirectory(prefix="ortools-bench-") as tmp:
        graphs: list[tuple[str, Path]] = []
        sample = mussp_sample(data)
        if sample:
            graphs.append(("mussp-sample", sample))
        for arcs in arc_sizes:
            tracklets = max(1, arcs // 7)  # 3 arcs per tracklet + 4 links
            path = Path(tmp) / f"random-{arcs}.txt"
            export(argus, path, tracklets, 4, 20, 1)
            graphs.append((f"random {tracklets} tracklets", path))
        for name, path in graphs:
            g = parse_dimacs(path)
            costs = scaled_costs(g)
            # Fewer runs where one takes seconds: at least 3, about 2e6 arcs' worth per graph beyond that.
            graph_runs = max(3, min(runs, int(2e6 * runs / max(len(g.tails), 1) / 10)))
            repeat = 3 if len(g.tails) < 3_000_000 else 1
            if len(g.tails) < 3_000_000:
                ortools_solve(g, costs)  # warm-up
            ours_t, theirs_t = [], []
            ours = None
            for _ in range(graph_runs):
                want, want_paths, seconds = ortools_solve(g, costs)
                theirs_t.append(seconds)
                ours = argus_solve(argus, path, runs=repeat)
                ours_t.append(float(ours["solve_s"]))
            if abs(float(ours["cost"]) - want) > TOLERANCE:
                print(f"bench: {name}: argus cost {ours['cost']} != OR-tools {want}", file=sys.stderr)
                return 1
            rows.append((name, g.nodes, len(g.tails), int(ours["paths"]), statistics.median(ours_t), min(ours_t),
                         statistics.median(theirs_t), min(theirs_t), graph_runs))
    print(f"{'graph':<28}{'nodes':>10}{'arcs':>11}{'paths':>8}{'argus s':>11}{'(min)':>10}{'ortools s':>11}"
          f"{'(min)':>10}{'ratio':>8}{'runs':>6}")
    for name, nodes, arcs, paths, ours_med, ours_min, theirs_med, theirs_min, graph_runs in rows:
        print(f"{name:<28}{nodes:>10}{arcs:>11}{paths:>8}{ours_med:>11.4f}{ours_min:>10.4f}{theirs_med:>11.4f}"
              f"{theirs_min:>10.4f}{theirs_med / ours_med:>7.1f}x{graph_runs:>6}")
    randoms = [r for r in rows if r[0].startswith("random")]
    for a, b in zip(randoms, randoms[1:]):
        slope = math.log(b[4] / a[4]) / math.log(b[2] / a[2])
        theirs = math.log(b[6] / a[6]) / math.log(b[2] / a[2])
        print(f"time vs arcs (log-log), {a[2]} -> {b[2]}: argus slope {slope:.2f}, OR-tools slope {theirs:.2f} "
              f"(1 = linear)")
    print("(medians of the interleaved runs; argus: solve_s of `argus bench flow --repeat 3` (after one untimed "
          "warm-up solve in its process, as OR-tools gets; --repeat 1 from 3e6 "
          "arcs), the median of its solves; OR-tools: smcf.solve() alone)")
    return 0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--argus", help="the argus binary")
    parser.add_argument("--data", type=Path, default=default_data(), help="the shared data folder")
    parser.add_argument("--self-test", action="store_true")
    parser.add_argument("--bench", action="store_true")
    parser.add_argument("--runs", type=int, default=15, help="interleaved runs per graph (--bench)")
    parser.add_argument("--graphs", type=Path, default=ROOT / "target" / "tmp" / "argus-outputs" / "flow-graphs",
                        help="a folder of exported association graphs (*.txt) to check as well")
    parser.add_argument("--arcs", default="100000,1000000,10000000",
                        help="approximate arc counts of the random networks, comma-separated (--bench)")
    args = parser.parse_args()
    if args.self_test:
        return self_test()
    if not args.argus:
        parser.error("--argus is required")
    if args.bench:
        return bench(args.argus, args.data, args.runs, [int(a) for a in args.arcs.split(",") if a])
    return referee(args.argus, args.data, args.graphs)


if __name__ == "__main__":
    sys.exit(main())
