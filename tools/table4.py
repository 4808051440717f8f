#!/usr/bin/env python3
"""The max-flow paper's Table 4 beside argus: runs the argus commands of tools/table4.json on every seed and
prints recall / precision / F per camera pair and overall, as the mean and 95 % interval over seeds, with the
paired difference of overall F against the reference run. Only orchestrates and formats: every figure comes
from `argus eval trajectories --json`.

    python3 tools/table4.py --argus target/release/argus --out-dir out/table4 [--experiment tools/table4.json]
"""

import argparse
import json
import math
import subprocess
import sys
from pathlib import Path

# Two-sided 95 % quantiles of Student's t by degrees of freedom.
T95 = {1: 12.706, 2: 4.303, 3: 3.182, 4: 2.776, 5: 2.571, 6: 2.447, 7: 2.365, 8: 2.306, 9: 2.262, 10: 2.228}


def run(cmd):
    done = subprocess.run([str(c) for c in cmd], capture_output=True, text=True)
    if done.returncode != 0:
        sys.exit(f"table4: {' '.join(map(str, cmd))} failed:\n{done.stderr}")
    return done.stdout


def mean_ci(xs):
    xs = [x for x in xs if x is not None]
    if not xs:
        return None, None
    m = sum(xs) / len(xs)
    if len(xs) < 2:
        return m, None
    sd = math.sqrt(sum((x - m) ** 2 for x in xs) / (len(xs) - 1))
    return m, T95.get(len(xs) - 1, 1.96) * sd / math.sqrt(len(xs))


def cell(xs):
    m, h = mean_ci(xs)
    if m is None:
        return "–"
    short = lambda v: f"{v:.3f}".replace("0.", ".", 1)
    return short(m) if h is None else f"{short(m)} ± {short(h)}"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--argus", required=True)
    ap.add_argument("--out-dir", required=True, type=Path)
    ap.add_argument("--experiment", default=Path(__file__).with_name("table4.json"), type=Path)
    a = ap.parse_args()
    exp = json.loads(a.experiment.read_text())
    argus = [a.argus, "-q"]
    a.out_dir.mkdir(parents=True, exist_ok=True)
    results = {r["name"]: [] for r in exp["runs"]}
    reach = []
    for seed in exp["seeds"]:
        d = a.out_dir / f"seed-{seed}"
        scene, tracklets = d / "scene.mcap", d / "tracklets.mcap"
        if not tracklets.exists():
            run(argus + ["synth", "town", "--preset", exp["preset"], "--seed", seed, "--out-dir", d / "town"])
            run(argus + ["ingest", "nocross", "--dir", d / "town", "-o", scene])
            run(argus + ["tracklets", scene, "-o", tracklets])
        truth = json.loads((d / "town" / "truth.json").read_text())["truth"]
        reach.append((truth["vehicles_on_to_next"][0], truth["vehicles_per_camera"][0]))
        for k, r in enumerate(exp["runs"]):
            scores, trajectories = d / f"scores-{k}.mcap", d / f"trajectories-{k}.mcap"
            run(argus + ["score", tracklets, "--scene", scene, "-o", scores] + r["score"])
            run(argus + ["associate", scores, "-o", trajectories])
            out = run(argus + ["eval", "trajectories", trajectories, "--tracklets", tracklets, "--scene", scene, "--json"])
            results[r["name"]].append(json.loads(out)["pairs"])
        print(f"seed {seed} done", file=sys.stderr)

    pairs = exp["pairs"]
    lines = [
        f"Table 4 on `synth town --preset {exp['preset']}`, seeds {exp['seeds']}: mean ± 95 % interval over seeds "
        "(R / P / F per camera pair and over all pairs).",
        "",
        "| run | " + " | ".join(f"{p} R | P | F" for p in pairs) + " | ΔF overall (paired) |",
        "|---|" + "---|---|---|" * len(pairs) + "---|",
    ]
    paper = exp["paper"]
    lines.append(
        "| the paper (NOCrossCamera) | "
        + " | ".join(" | ".join(cell([v]) for v in paper[p]) for p in pairs)
        + " | |"
    )
    ref = results[exp["reference"]]
    for name, per_seed in results.items():
        row = []
        for p in pairs:
            for key in ["recall", "precision", "f_measure"]:
                row.append(cell([s.get(p, {}).get(key) for s in per_seed]))
        diffs = [
            s["OVERALL"]["f_measure"] - r["OVERALL"]["f_measure"]
            for s, r in zip(per_seed, ref)
            if s["OVERALL"]["f_measure"] is not None and r["OVERALL"]["f_measure"] is not None
        ]
        delta = "reference" if name == exp["reference"] else cell(diffs)
        lines.append(f"| {name} | " + " | ".join(row) + f" | {delta} |")
    shares = ", ".join(f"{on}/{seen}" for on, seen in reach)
    total_on, total_seen = sum(o for o, _ in reach), sum(s for _, s in reach)
    lines += [
        "",
        f"cam_1's vehicles that go on to cam_2, per seed: {shares} ({100 * total_on / total_seen:.1f} % overall).",
    ]
    text = "\n".join(lines) + "\n"
    (a.out_dir / "table4.md").write_text(text)
    (a.out_dir / "table4.json").write_text(
        json.dumps({"experiment": exp, "results": results, "reach": reach}, indent=1) + "\n"
    )
    print(text)


if __name__ == "__main__":
    main()
