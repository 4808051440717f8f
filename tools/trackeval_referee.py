"""Referee for HOTA in `argus eval mot`: TrackEval (its MotChallenge2DBox dataset, BENCHMARK MOT15, the HOTA metric)
on the same MOTChallenge pairs, every HOTA figure compared.

Pairs (every pair of the shared data that has ground truth, as tools/motmetrics_referee.py groups them):
  tud      TUD-Campus, TUD-Stadtmitte: motmetrics-tud/<seq>/gt.txt vs test.txt
  devkit   TUD-Campus, TUD-Stadtmitte: motmetrics-tud/<seq>/gt.txt vs motchallenge-devkit-mot15/res_CEM/<seq>.txt,
           PETS09-S2L1: motchallenge-devkit-mot15/pets09-s2l1-idmeasures-demo/PETS09-S2L1_{gt,res}.txt
Each group becomes one TrackEval folder in a temporary directory, laid out as TrackEval's MotChallenge2DBox reads
it (gt/MOT15-train/<seq>/{gt/gt.txt, seqinfo.ini}, trackers/MOT15-train/<tracker>/data/<seq>.txt,
seqmaps/MOT15-train.txt); the files are the shared ones with whitespace turned into commas (TrackEval sniffs one
delimiter per file) and seqLength the last frame of either file. One `argus eval mot --json` run per group gives
every sequence and OVERALL, compared with TrackEval's rows and its COMBINED_SEQ.

`--folder DIR` instead runs TrackEval on a folder as it is (what `argus export trackeval` writes) and compares it
with the `argus eval ... --json` output given by `--argus-json FILE` (its `iou` rows, or the top level).

Compared: HOTA, DetA, AssA, LocA, DetRe, DetPr, AssRe, AssPr (TrackEval's means over the 19 alphas), absolute
tolerance 1e-12 (sums run in another order than numpy's).

TrackEval comes from PyPI `trackeval` 1.3.0 (see tools/requirements-nodeps.txt: TrackEval's own code with numpy 2's
spellings). TrackEval's GitHub source still spells `np.float` and `np.int`, which numpy 2 removed: when they are
missing this referee defines them as the builtins they were, so either copy runs unchanged.

Usage: trackeval_referee.py --argus PATH [--data DIR] [--tolerance 1e-12]
       trackeval_referee.py --folder DIR --argus-json FILE
Prints one line per row, then `trackeval-referee: N passed, M failed`; exits non-zero on any failure. Without the
data folder it says so and passes nothing (exit 0), as the tests skip then.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

for _name, _type in (("float", float), ("int", int), ("bool", bool)):
    if not hasattr(np, _name):  # removed in numpy 2.0 (deprecated aliases of the builtins)
        setattr(np, _name, _type)

with contextlib.redirect_stdout(io.StringIO()):  # trackeval prints about optional datasets on import
    import trackeval  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
FIELDS = ["HOTA", "DetA", "AssA", "LocA", "DetRe", "DetPr", "AssRe", "AssPr"]
TRACKER = "argus-referee"
BENCHMARK, SPLIT = "MOT15", "train"


def groups(data: Path) -> dict[str, list[tuple[str, Path, Path]]]:
    tud = data / "motmetrics-tud"
    devkit = data / "motchallenge-devkit-mot15"
    seqs = ("TUD-Campus", "TUD-Stadtmitte")
    return {
        "tud": [(s, tud / s / "gt.txt", tud / s / "test.txt") for s in seqs],
        "devkit": [(s, tud / s / "gt.txt", devkit / "res_CEM" / f"{s}.txt") for s in seqs]
        + [
            (
                "PETS09-S2L1",
                devkit / "pets09-s2l1-idmeasures-demo" / "PETS09-S2L1_gt.txt",
                devkit / "pets09-s2l1-idmeasures-demo" / "PETS09-S2L1_res.txt",
            )
        ],
    }


def comma_lines(path: Path) -> list[str]:
    return [",".join(line.replace(",", " ").split()) for line in path.read_text().splitlines() if line.strip()]


def write_layout(folder: Path, work: list[tuple[str, Path, Path]]) -> None:
    """The MotChallenge2DBox layout of the pairs under `folder`."""
    split = f"{BENCHMARK}-{SPLIT}"
    (folder / "seqmaps").mkdir(parents=True)
    (folder / "seqmaps" / f"{split}.txt").write_text("name\n" + "".join(f"{s}\n" for s, _, _ in work))
    data = folder / "trackers" / split / TRACKER / "data"
    data.mkdir(parents=True)
    for seq, gt, res in work:
        gt_lines, res_lines = comma_lines(gt), comma_lines(res)
        length = max(int(float(line.split(",")[0])) for line in gt_lines + res_lines)
        seq_dir = folder / "gt" / split / seq
        (seq_dir / "gt").mkdir(parents=True)
        (seq_dir / "gt" / "gt.txt").write_text("".join(f"{line}\n" for line in gt_lines))
        (seq_dir / "seqinfo.ini").write_text(f"[Sequence]\nname={seq}\nseqLength={length}\n")
        (data / f"{seq}.txt").write_text("".join(f"{line}\n" for line in res_lines))


def run_trackeval(folder: Path, tracker: str | None = None, benchmark: str = BENCHMARK) -> dict[str, dict[str, float]]:
    """TrackEval's HOTA on a MotChallenge2DBox folder: {sequence or COMBINED_SEQ: {field: mean over alphas}}."""
    eval_config = trackeval.Evaluator.get_default_eval_config()
    eval_config.update(
        {
            "USE_PARALLEL": False,
            "PRINT_RESULTS": False,
            "PRINT_CONFIG": False,
            "TIME_PROGRESS": False,
            "OUTPUT_SUMMARY": False,
            "OUTPUT_DETAILED": False,
            "PLOT_CURVES": False,
            "DISPLAY_LESS_PROGRESS": True,
        }
    )
    dataset_config = trackeval.datasets.MotChallenge2DBox.get_default_dataset_config()
    dataset_config.update(
        {
            "GT_FOLDER": str(folder / "gt"),
            "TRACKERS_FOLDER": str(folder / "trackers"),
            "SEQMAP_FOLDER": str(folder / "seqmaps"),
            "BENCHMARK": benchmark,
            "SPLIT_TO_EVAL": SPLIT,
            "TRACKERS_TO_EVAL": [tracker] if tracker else None,
            "PRINT_CONFIG": False,
        }
    )
    with contextlib.redirect_stdout(io.StringIO()):
        evaluator = trackeval.Evaluator(eval_config)
        dataset = trackeval.datasets.MotChallenge2DBox(dataset_config)
        results, messages = evaluator.evaluate([dataset], [trackeval.metrics.HOTA({"PRINT_CONFIG": False})])
    per_tracker = results["MotChallenge2DBox"]
    name = tracker or next(iter(per_tracker))
    if not isinstance(per_tracker.get(name), dict):
        raise RuntimeError(f"TrackEval failed on {folder}: {messages['MotChallenge2DBox'][name]}")
    return {
        seq: {f: float(np.mean(res["pedestrian"]["HOTA"][f])) for f in FIELDS}
        for seq, res in per_tracker[name].items()
    }


def compare(label: str, ours: dict, theirs: dict[str, dict[str, float]], tolerance: float) -> tuple[int, int]:
    passed = failed = 0
    for seq, expected in theirs.items():
        row = "OVERALL" if seq == "COMBINED_SEQ" else seq
        got = ours.get(row)
        if got is None:
            print(f"FAIL  {label} {row}: not in argus's output")
            failed += 1
            continue
        bad = [
            f"{f}: argus {got.get(f)} TrackEval {v}"
            for f, v in expected.items()
            if not isinstance(got.get(f), float) or abs(got[f] - v) > tolerance
        ]
        if bad:
            print(f"FAIL  {label} {row}: " + "; ".join(bad))
            failed += 1
        else:
            print(f"ok    {label} {row}: HOTA {100 * expected['HOTA']:.3f}, AssA {100 * expected['AssA']:.3f}")
            passed += 1
    return passed, failed


def argus_hota(argus: str, work: list[tuple[str, Path, Path]]) -> dict:
    cmd = [argus, "--quiet", "eval", "mot", "--json"]
    for seq, gt, res in work:
        cmd += ["--name", seq, "--gt", str(gt), "--res", str(res)]
    return json.loads(subprocess.run(cmd, capture_output=True, text=True, check=True).stdout)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--argus", help="the argus binary")
    env = os.environ.get("ARGUS_DATA")
    parser.add_argument("--data", type=Path, default=Path(env) if env else ROOT.parent / "shared" / "data")
    parser.add_argument("--folder", type=Path, help="a MotChallenge2DBox folder to run TrackEval on as it is")
    parser.add_argument("--argus-json", type=Path, help="with --folder: argus's --json output to compare")
    parser.add_argument("--tolerance", type=float, default=1e-12)
    args = parser.parse_args()

    passed = failed = 0
    if args.folder:
        if not args.argus_json:
            parser.error("--folder needs --argus-json")
        ours = json.loads(args.argus_json.read_text())
        ours = ours.get("iou", ours)
        benchmark = next(p.name for p in (args.folder / "gt").iterdir()).rsplit("-", 1)[0]
        p, f = compare(str(args.folder), ours, run_trackeval(args.folder, benchmark=benchmark), args.tolerance)
        passed, failed = passed + p, failed + f
    else:
        if not args.argus:
            parser.error("--argus is required without --folder")
        if not args.data.is_dir():
            print(f"trackeval-referee: {args.data} not found; skipped (set ARGUS_DATA or --data)")
            return 0
        for label, work in groups(args.data).items():
            with tempfile.TemporaryDirectory(prefix="argus-trackeval-") as tmp:
                write_layout(Path(tmp), work)
                theirs = run_trackeval(Path(tmp), TRACKER)
            p, f = compare(label, argus_hota(args.argus, work), theirs, args.tolerance)
            passed, failed = passed + p, failed + f
    print(f"trackeval-referee: {passed} passed, {failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
