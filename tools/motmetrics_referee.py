"""Referee for `argus eval mot`: runs py-motmetrics 1.4.0 on the same MOTChallenge pairs and compares every metric.

Pairs (every pair of the shared data that has ground truth):
  tud      TUD-Campus, TUD-Stadtmitte: motmetrics-tud/<seq>/gt.txt vs test.txt (py-motmetrics' own test data)
  devkit   TUD-Campus, TUD-Stadtmitte: motmetrics-tud/<seq>/gt.txt vs motchallenge-devkit-mot15/res_CEM/<seq>.txt,
           PETS09-S2L1: motchallenge-devkit-mot15/pets09-s2l1-idmeasures-demo/PETS09-S2L1_{gt,res}.txt
  tracklets  our tracklets of generated scenes: every `eval-tracklets-*` folder the integration tests keep in
           target/tmp/argus-outputs holds `argus eval tracklets --json` (metrics.json) and, per camera, the
           MOTChallenge text it was computed from (`--export-mot`: mot/<camera>/{gt,res}.txt boxes and
           {gt,res}_ground.txt ground positions). py-motmetrics' MOTAccumulator is fed frame by frame with
           `iou_matrix(max_iou=0.5)` and with `sqrt(norm2squared_matrix(max_d2=d²))` (its 'euc' distance), as
           `compare_to_groundtruth` does, and every metric of every camera and OVERALL is compared for both
           matchings.
  trajectories  the same for `argus eval trajectories` (`eval-trajectories-*` folders): each camera's CLEAR-MOT
           and identity metrics with the trajectory ids as hypotheses (and OVERALL), and the multi-camera metrics
           (the AI City Challenge's IDF1) on mot/ALL_CAMERAS, the cameras' frames one after another.
Each group of the first two is one `argus eval mot --json` run and one py-motmetrics `compute_many(..., generate_overall=True)`, so
the OVERALL rows are compared too. py-motmetrics is driven as its MOTChallenge test does: `mm.io.loadtxt` (default
min_confidence), `mm.utils.compare_to_groundtruth(gt, res, 'iou', distth=0.5)`, `mm.metrics.motchallenge_metrics`, of which the
15 metrics argus prints are compared.

Tolerance: 1e-9 absolute for every metric (counts must be equal). A ratio py-motmetrics leaves undefined (NaN, or
-inf for MOTA without ground truth) must be null in argus's JSON.

py-motmetrics 1.4.0 calls `np.asfarray`, which numpy 2 removed; the referee defines it as `np.asarray(a, float64)`
(what it was) before importing motmetrics.

Usage: motmetrics_referee.py --argus PATH [--data DIR] [--outputs DIR] [--tolerance 1e-9]
Prints one line per (group, sequence) row, then `motmetrics-referee: N passed, M failed`; exits non-zero on any
failure. When the data folder is missing it says so and passes nothing (exit 0), as the tests skip then.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

if not hasattr(np, "asfarray"):  # removed in numpy 2.0; py-motmetrics 1.4.0 still calls it
    np.asfarray = lambda a, dtype=np.float64: np.asarray(a, dtype=dtype)

import motmetrics as mm  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
# The metrics `argus eval mot --json` prints (issue 4's list). py-motmetrics' motchallenge_metrics adds
# num_transfer, num_ascend and num_migrate, which argus writes to metrics.mcap only; the integration test checks
# them against EXPECTED.txt.
METRICS = [
    "idf1",
    "idp",
    "idr",
    "recall",
    "precision",
    "num_unique_objects",
    "mostly_tracked",
    "partially_tracked",
    "mostly_lost",
    "num_false_positives",
    "num_misses",
    "num_switches",
    "num_fragmentations",
    "mota",
    "motp",
]
COUNTS = {
    "num_unique_objects",
    "mostly_tracked",
    "partially_tracked",
    "mostly_lost",
    "num_false_positives",
    "num_misses",
    "num_switches",
    "num_fragmentations",
}


def default_data() -> Path:
    env = os.environ.get("ARGUS_DATA")
    return Path(env) if env else ROOT.parent / "shared" / "data"


def groups(data: Path) -> dict[str, list[tuple[str, Path, Path]]]:
    tud = data / "motmetrics-tud"
    devkit = data / "motchallenge-devkit-mot15"
    pets = devkit / "pets09-s2l1-idmeasures-demo"
    seqs = ["TUD-Campus", "TUD-Stadtmitte"]
    return {
        "tud": [(s, tud / s / "gt.txt", tud / s / "test.txt") for s in seqs],
        "devkit": [(s, tud / s / "gt.txt", devkit / "res_CEM" / f"{s}.txt") for s in seqs]
        + [("PETS09-S2L1", pets / "PETS09-S2L1_gt.txt", pets / "PETS09-S2L1_res.txt")],
    }


def motmetrics_summary(pairs: list[tuple[str, Path, Path]]) -> dict[str, dict[str, float]]:
    accs, names = [], []
    for name, gt, res in pairs:
        df_gt = mm.io.loadtxt(str(gt), fmt="mot15-2D")
        df_res = mm.io.loadtxt(str(res), fmt="mot15-2D")
        accs.append(mm.utils.compare_to_groundtruth(df_gt, df_res, "iou", distth=0.5))
        names.append(name)
    mh = mm.metrics.create()
    summary = mh.compute_many(accs, metrics=mm.metrics.motchallenge_metrics, names=names, generate_overall=True)
    return {str(row): {k: float(summary.loc[row, k]) for k in METRICS} for row in summary.index}


def argus_summary(argus: str, pairs: list[tuple[str, Path, Path]]) -> dict:
    cmd = [argus, "--quiet", "eval", "mot", "--json"]
    for name, gt, res in pairs:
        cmd += ["--name", name, "--gt", str(gt), "--res", str(res)]
    done = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} exited {done.returncode}: {done.stderr.strip()}")
    return json.loads(done.stdout)


def load_rows(path: Path, columns: int) -> np.ndarray:
    """Comma-separated numbers, `columns` per row (an empty file is no rows)."""
    rows = [line.split(",") for line in path.read_text().splitlines() if line.strip()]
    return np.array([[float(v) for v in r[:columns]] for r in rows], dtype=np.float64).reshape(-1, columns)


def accumulate(gt: np.ndarray, res: np.ndarray, distance) -> mm.MOTAccumulator:
    """Rows (frame, id, values...) fed to a MOTAccumulator frame by frame, frames the union of both sides."""
    acc = mm.MOTAccumulator(auto_id=False)
    frames = sorted(set(gt[:, 0].astype(int)) | set(res[:, 0].astype(int)))
    for f in frames:
        g, r = gt[gt[:, 0] == f], res[res[:, 0] == f]
        acc.update(g[:, 1].astype(int), r[:, 1].astype(int), distance(g[:, 2:], r[:, 2:]), frameid=f)
    return acc


def tracklet_groups(outputs: Path) -> list[Path]:
    return sorted(p for p in outputs.glob("eval-tracklets-*") if (p / "metrics.json").is_file())


def referee_tracklets(folder: Path, tolerance: float) -> tuple[int, int]:
    ours = json.loads((folder / "metrics.json").read_text())
    params = ours["params"]
    max_d2 = params["max_ground_distance_m"] ** 2
    matchings = {
        "iou": ("gt.txt", "res.txt", 6, lambda a, b: mm.distances.iou_matrix(a, b, max_iou=params["max_iou_distance"])),
        "ground": ("gt_ground.txt", "res_ground.txt", 4, lambda a, b: np.sqrt(mm.distances.norm2squared_matrix(a, b, max_d2=max_d2))),
    }
    cameras = sorted(p.name for p in (folder / "mot").iterdir() if p.is_dir())
    passed = failed = 0
    mh = mm.metrics.create()
    for matching, (gt_name, res_name, columns, distance) in matchings.items():
        if ours.get(matching) is None:
            continue
        accs = [
            accumulate(
                load_rows(folder / "mot" / c / gt_name, columns), load_rows(folder / "mot" / c / res_name, columns), distance
            )
            for c in cameras
        ]
        summary = mh.compute_many(accs, metrics=mm.metrics.motchallenge_metrics, names=cameras, generate_overall=True)
        for row in summary.index:
            py = {k: float(summary.loc[row, k]) for k in METRICS}
            got = ours[matching].get(str(row))
            problems = compare(py, got, tolerance) if got is not None else [f"no row {row}"]
            label = f"{folder.name}/{matching}/{row}"
            if problems:
                failed += 1
                for p in problems:
                    print(f"FAIL  {label}: {p}")
            else:
                passed += 1
                print(
                    f"ok    {label}: {len(py)} metrics agree (idf1 {py['idf1']:.6f} mota {py['mota']:.6f} "
                    f"IDs {py['num_switches']:g} FP {py['num_false_positives']:g} FM {py['num_fragmentations']:g})"
                )
    return passed, failed


def report(label: str, py: dict[str, float], got, tolerance: float) -> bool:
    problems = compare(py, got, tolerance) if got is not None else ["no such row in argus's output"]
    for p in problems:
        print(f"FAIL  {label}: {p}")
    if not problems:
        print(
            f"ok    {label}: {len(py)} metrics agree (idf1 {py['idf1']:.6f} mota {py['mota']:.6f} "
            f"IDs {py['num_switches']:g} FP {py['num_false_positives']:g} FM {py['num_fragmentations']:g})"
        )
    return not problems


def referee_trajectories(folder: Path, tolerance: float) -> tuple[int, int]:
    ours = json.loads((folder / "metrics.json").read_text())
    max_iou = ours["params"]["max_iou_distance"]

    def acc(c: str) -> mm.MOTAccumulator:
        return accumulate(
            load_rows(folder / "mot" / c / "gt.txt", 6),
            load_rows(folder / "mot" / c / "res.txt", 6),
            lambda a, b: mm.distances.iou_matrix(a, b, max_iou=max_iou),
        )

    cameras = sorted(p.name for p in (folder / "mot").iterdir() if p.is_dir() and p.name != "ALL_CAMERAS")
    mh = mm.metrics.create()
    results = []
    summary = mh.compute_many([acc(c) for c in cameras], metrics=mm.metrics.motchallenge_metrics, names=cameras, generate_overall=True)
    for row in summary.index:
        py = {k: float(summary.loc[row, k]) for k in METRICS}
        results.append(report(f"{folder.name}/cameras/{row}", py, ours["cameras"].get(str(row)), tolerance))
    multi = mh.compute(acc("ALL_CAMERAS"), metrics=mm.metrics.motchallenge_metrics, name="ALL_CAMERAS")
    py = {k: float(multi.loc["ALL_CAMERAS", k]) for k in METRICS}
    results.append(report(f"{folder.name}/multi_camera", py, ours["multi_camera"], tolerance))
    return sum(results), len(results) - sum(results)


# TrackEval's HOTA family, which argus's rows carry beside py-motmetrics' metrics; tools/trackeval_referee.py
# checks those against TrackEval. Any other key that py-motmetrics does not compute is still a difference.
HOTA_KEYS = {"HOTA", "DetA", "AssA", "LocA", "DetRe", "DetPr", "AssRe", "AssPr"}


def compare(py: dict[str, float], ours: dict, tolerance: float) -> list[str]:
    """What differs between py-motmetrics' row and argus's row (empty when they agree)."""
    problems = []
    ours = {k: v for k, v in ours.items() if k not in HOTA_KEYS}
    if set(py) != set(ours):
        missing, extra = sorted(set(py) - set(ours)), sorted(set(ours) - set(py))
        problems.append(f"keys differ: missing {missing}, extra {extra}")
    for key in sorted(set(py) & set(ours)):
        want, got = py[key], ours[key]
        if not math.isfinite(want):
            if got is not None:
                problems.append(f"{key}: argus {got!r}, py-motmetrics {want!r} (expected null)")
        elif got is None or not isinstance(got, (int, float)) or isinstance(got, bool):
            problems.append(f"{key}: argus {got!r}, py-motmetrics {want!r}")
        elif key in COUNTS and (not isinstance(got, int) or got != want):
            problems.append(f"{key}: argus {got!r}, py-motmetrics {want:g} (counts must be equal)")
        elif abs(got - want) > tolerance:
            problems.append(f"{key}: argus {got!r}, py-motmetrics {want!r} (|diff| {abs(got - want):.3g})")
    return problems


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--argus", required=True, help="the argus binary")
    parser.add_argument("--data", type=Path, default=default_data(), help="the shared data folder")
    parser.add_argument(
        "--outputs", type=Path, default=ROOT / "target" / "tmp" / "argus-outputs", help="the tests' kept outputs"
    )
    parser.add_argument("--tolerance", type=float, default=1e-9, help="absolute tolerance per metric")
    args = parser.parse_args()

    passed = failed = 0
    folders = tracklet_groups(args.outputs)
    if not folders:
        print(f"FAIL  tracklets: no eval-tracklets-* folder in {args.outputs} (run the integration tests first)")
        failed += 1
    for folder in folders:
        p, f = referee_tracklets(folder, args.tolerance)
        passed, failed = passed + p, failed + f
    trajectory_folders = sorted(p for p in args.outputs.glob("eval-trajectories-*") if (p / "metrics.json").is_file())
    if not trajectory_folders:
        print(f"FAIL  trajectories: no eval-trajectories-* folder in {args.outputs} (run the integration tests first)")
        failed += 1
    for folder in trajectory_folders:
        p, f = referee_trajectories(folder, args.tolerance)
        passed, failed = passed + p, failed + f
    if not (args.data / "motmetrics-tud").is_dir():
        print(f"skipped: {args.data / 'motmetrics-tud'} not found (set ARGUS_DATA or --data)")
        print(f"motmetrics-referee: {passed} passed, {failed} failed")
        return 1 if failed else 0
    for group, pairs in groups(args.data).items():
        present = [p for p in pairs if p[1].is_file() and p[2].is_file()]
        for name, gt, res in pairs:
            if (name, gt, res) not in present:
                print(f"FAIL  {group}/{name}: missing {gt if not gt.is_file() else res}")
                failed += 1
        if not present:
            continue
        py = motmetrics_summary(present)
        try:
            ours = argus_summary(args.argus, present)
        except RuntimeError as e:
            print(f"FAIL  {group}: {e}")
            failed += len(py)
            continue
        for row in py:
            problems = compare(py[row], ours.get(row, {}), args.tolerance) if row in ours else [f"no row {row}"]
            if problems:
                failed += 1
                for p in problems:
                    print(f"FAIL  {group}/{row}: {p}")
            else:
                passed += 1
                r = py[row]
                print(
                    f"ok    {group}/{row}: {len(r)} metrics agree (idf1 {r['idf1']:.6f} mota {r['mota']:.6f} "
                    f"motp {r['motp']:.6f} IDs {r['num_switches']:g} FM {r['num_fragmentations']:g})"
                )
    print(f"motmetrics-referee: {passed} passed, {failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
