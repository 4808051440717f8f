"""Overlapping time windows stitched against the single association (the figures of docs/scale.md).

On a town's scores (made as bench_city.py makes them, or found in --out), runs `argus associate` once on the
whole network, then for each number of windows and overlap: `argus associate --windows N --window K
--overlap-s S` for every K and `argus stitch` of them, each job under /usr/bin/time (CPU = user + system,
peak resident memory). Compares each stitch with the single run: total cost and its gap, the links it keeps
against the optimum's (precision, recall, F), and `argus eval trajectories` of both against the truth (link F,
multi-camera IDF1). Prints a markdown table.
"""

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def timed(cmd):
    """Runs cmd under /usr/bin/time; (CPU s, peak MB, stderr)."""
    stats = Path("/tmp") / f"bench-stitch-{time.monotonic_ns()}.time"
    r = subprocess.run(["/usr/bin/time", "-f", "%U %S %M", "-o", str(stats)] + [str(c) for c in cmd],
                       capture_output=True, text=True, cwd=ROOT)
    if r.returncode != 0:
        sys.exit(f"bench_stitch: {' '.join(map(str, cmd))} failed:\n{r.stderr}")
    user, system, peak_kb = stats.read_text().split()[-3:]
    stats.unlink()
    return float(user) + float(system), int(peak_kb) / 1024, r.stderr


def messages(argus, path, topic):
    out = subprocess.run([str(argus), "cat", str(path), "--topic", topic], capture_output=True, text=True,
                         check=True).stdout
    return [json.loads(line)["data"] for line in out.splitlines()]


def links_of(argus, path):
    return {(l["from_tracklet_id"], l["to_tracklet_id"]) for t in messages(argus, path, "/trajectories")
            for l in t["links"]}


def evaluate(argus, trajectories, d):
    out = subprocess.run([str(argus), "-q", "eval", "trajectories", str(trajectories), "--tracklets",
                          str(d / "tracklets.mcap"), "--scene", str(d / "scene.mcap"), "--json"],
                         capture_output=True, text=True, check=True).stdout
    e = json.loads(out)
    return e["pairs"]["OVERALL"]["f_measure"], e["multi_camera"]["idf1"]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--argus", type=Path, required=True)
    ap.add_argument("--out", type=Path, required=True, help="scratch folder (the town's files are kept and reused)")
    ap.add_argument("--cameras", type=int, default=100)
    ap.add_argument("--minutes", type=int, default=60)
    ap.add_argument("--windows", type=int, nargs="+", default=[4])
    ap.add_argument("--overlaps-s", type=float, nargs="+", default=[60, 200, 400, 800])
    args = ap.parse_args()
    a = args.argus.resolve()
    d = args.out.resolve()
    d.mkdir(parents=True, exist_ok=True)
    town, scene, tracklets, scores = d / "town", d / "scene.mcap", d / "tracklets.mcap", d / "scores.mcap"
    if not scores.exists():
        for cmd in [[a, "-q", "synth", "town", "--cameras", args.cameras, "--duration-min", args.minutes, "--seed", 1,
                     "--out-dir", town],
                    [a, "-q", "ingest", "nocross", "--dir", town, "-o", scene],
                    [a, "-q", "tracklets", scene, "-o", tracklets],
                    [a, "-q", "score", tracklets, "--scene", scene, "-o", scores]]:
            timed(cmd)
    count, longest = 0, 0.0
    with subprocess.Popen([str(a), "cat", str(scores), "--topic", "/score/links"], stdout=subprocess.PIPE,
                          text=True) as cat:
        for line in cat.stdout:
            count, longest = count + 1, max(longest, json.loads(line)["data"]["gap_s"])
    print(f"{count} candidate links, the longest gap {longest:.1f} s", flush=True)

    single = d / "single.mcap"
    cpu, peak, _ = timed([a, "-q", "associate", scores, "-o", single])
    stats = messages(a, single, "/associate/stats")[0]
    optimum = stats["total_cost"]
    best = links_of(a, single)
    f, idf1 = evaluate(a, single, d)
    print("| windows | overlap s | window jobs CPU s (sum) | largest window: tracklets, peak MB | stitch CPU s | "
          "trajectories | cost | gap nats (%) | links kept | links vs optimum's P / R / F | cut links | "
          "dropped into one tracklet | link F | IDF1 |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    print(f"| 1 (single) | — | {cpu:.1f} | {stats['tracklets']}, {peak:.0f} | — | {stats['trajectories']} | "
          f"{optimum:.1f} | 0 | {stats['links_used']} | 1 / 1 / 1 | 0 | 0 | {f:.4f} | {idf1:.4f} |", flush=True)
    for n in args.windows:
        for overlap in args.overlaps_s:
            windows, cpu_sum, largest = [], 0.0, (0, 0.0)
            for k in range(n):
                w = d / f"window-{k}-of-{n}-{overlap:g}.mcap"
                cpu, peak, _ = timed([a, "-q", "associate", scores, "--windows", n, "--window", k, "--overlap-s",
                                      overlap, "-o", w])
                cpu_sum += cpu
                count = messages(a, w, "/associate/window")[0]["tracklets"]
                largest = max(largest, (count, peak))
                windows.append(w)
            out = d / f"stitched-{n}-{overlap:g}.mcap"
            cpu, _, _ = timed([a, "-q", "stitch", *windows, "-o", out])
            s = messages(a, out, "/associate/stats")[0]
            diagnostics = {x["code"]: x["count"] for x in json.loads(subprocess.run(
                [str(a), "info", str(out), "--json"], capture_output=True, text=True, check=True).stdout)
                ["provenance"]["diagnostics"]}
            kept = links_of(a, out)
            common = len(kept & best)
            p, r = common / max(len(kept), 1), common / max(len(best), 1)
            lf = 2 * p * r / (p + r) if p + r else 0.0
            f, idf1 = evaluate(a, out, d)
            gap = s["total_cost"] - optimum
            print(f"| {n} | {overlap:g} | {cpu_sum:.1f} | {largest[0]}, {largest[1]:.0f} | {cpu:.1f} | "
                  f"{s['trajectories']} | {s['total_cost']:.1f} | {gap:.1f} ({100 * gap / abs(optimum):.2f} %) | "
                  f"{s['links_used']} | {p:.4f} / {r:.4f} / {lf:.4f} | {diagnostics.get('link_past_window', 0)} | "
                  f"{diagnostics.get('link_into_claimed_tracklet', 0)} | {f:.4f} | {idf1:.4f} |", flush=True)


if __name__ == "__main__":
    main()
