#!/usr/bin/env python3
"""The floor that sharding sets under the stage contract, measured on a sharded city's own files.

What any sharded run of the same records pays beyond the single process, each part at its least, timed on one
core by `argus bench shards` and `argus bench associate` (docs/scale.md, "The floor sharding sets"):
1. ingest's shards: the camera records written a second time, into the shards (zstd level 1);
2. the merge of the tracklets: the shards read, every message written once into one file;
3. the merge of the scores (the model file and the apply blocks): the same;
4. score's applies: each block after the first reads the whole tracklets file again;
5. score's learning in blocks: each block and the reduce read the tracklets file (the single run: once);
6. associate's windows: each window after the first reads the whole scores file again, and the links the
   windows hold twice (their overlaps) are read and decoded twice (the reading associate does, in proportion
   to the links).
Solving the overlaps again, decoding a neighbourhood's tracklets in more than one apply, and reading the
scene's GPS fixes in more than one learn block are not counted: the floor is a lower bound.

The city's folder is the workflow's (`make bench-city` keeps it in target/bench-city/workflow): scene.mcap,
split/, tracklets/, tracklets.mcap, learn/, score-model.mcap, scores/, scores.mcap, associate/. The single
process runs on a town of --baseline-cameras in the same run, before the floor and after it, for the ratio
per camera-hour.
"""

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_city import run_single  # noqa: E402

HEADER = "| job | wall s | CPU s | peak MB | MB in | MB out |\n|---|---|---|---|---|---|"


def argus_json(a, *args):
    r = subprocess.run([str(a), *map(str, args), "--json"], capture_output=True, text=True, check=False)
    if r.returncode != 0:
        sys.exit(f"bench_shard_floor: argus {' '.join(map(str, args))} failed:\n{r.stderr}")
    return json.loads(r.stdout)


def shards(d, name):
    files = sorted((d / name).glob("shard-*.mcap"), key=lambda p: int(p.stem.split("-")[1]))
    if not files:
        sys.exit(f"bench_shard_floor: no {name}/shard-*.mcap in {d}")
    return files


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--argus", type=Path, required=True)
    ap.add_argument("--city", type=Path, required=True, help="the sharded city's folder (the workflow's)")
    ap.add_argument("--cameras", type=int, required=True, help="the city's cameras")
    ap.add_argument("--minutes", type=int, default=60)
    ap.add_argument("--baseline-town", type=Path, required=True, help="the single process's town (CSV folder)")
    ap.add_argument("--baseline-cameras", type=int, required=True)
    ap.add_argument("--scratch", type=Path, default=Path("target/bench-shard-floor"))
    args = ap.parse_args()
    a, d = args.argus.resolve(), args.city.resolve()
    scratch = args.scratch.resolve()
    scratch.mkdir(parents=True, exist_ok=True)
    camera_hours = args.cameras * args.minutes / 60

    def single(when):
        """The single process on the baseline town, scaled to the city's camera-hours."""
        print(f"\nsingle process, a town of {args.baseline_cameras} cameras x {args.minutes} min, {when}\n\n{HEADER}",
              flush=True)
        cpu = sum(run_single(a, args.baseline_town.resolve(), scratch / "baseline").values())
        return cpu / (args.baseline_cameras * args.minutes / 60) * camera_hours

    # CPU seconds swell with the machine's load: the single process runs before the floor and after it, and
    # the floor is given against both.
    before = single("before the floor")
    bench = lambda *files, flags=(): argus_json(a, "bench", "shards", *files, *flags, "--out-dir", scratch)

    tracklet_shards, applies, learn = shards(d, "tracklets"), shards(d, "scores"), shards(d, "learn")
    windows = sorted((d / "associate").glob("window-*.mcap"))
    split = bench(*shards(d, "split"))
    tracklets = bench(*tracklet_shards)
    scores = bench(d / "score-model.mcap", *applies)
    read_tracklets = bench(d / "tracklets.mcap", flags=["--read-only"])["read"]["cpu_s"]
    read_scores = bench(d / "scores.mcap", flags=["--read-only"])["read"]["cpu_s"]
    r = subprocess.run([str(a), "bench", "associate", str(d / "scores.mcap"), "--runs", "1", "--json", "-o",
                        str(scratch / "associate.mcap")], capture_output=True, text=True,
                       env={**os.environ, "RAYON_NUM_THREADS": "1"})
    if r.returncode != 0:
        sys.exit(f"bench_shard_floor: argus bench associate failed:\n{r.stderr}")
    associate = json.loads(r.stdout)
    (scratch / "associate.mcap").unlink(missing_ok=True)
    held = 0
    for w in windows:
        out = subprocess.run([str(a), "cat", str(w), "--topic", "/associate/window"], capture_output=True,
                             text=True, check=True).stdout
        held += json.loads(out.splitlines()[0])["data"]["links"]
    links = associate["candidate_links"]
    twice = held / links - 1 if windows else 0.0
    decode = associate["read_s"] - read_scores

    parts = [
        ("ingest's shards: the camera records written again (zstd level 1)", split["write_again_cpu_s"]),
        (f"merge of {len(tracklet_shards)} tracklet shards: read, written into one file",
         tracklets["read_and_write_merged"]["cpu_s"]),
        (f"merge of the model and {len(applies)} apply blocks: read, written into one file",
         scores["read_and_write_merged"]["cpu_s"]),
        (f"{len(applies)} applies: {len(applies) - 1} more reads of the tracklets ({read_tracklets:.2f} s each)",
         (len(applies) - 1) * read_tracklets),
        (f"learning in {len(learn)} blocks and a reduce: {len(learn)} more reads of the tracklets",
         len(learn) * read_tracklets),
        (f"{len(windows)} windows: {max(len(windows) - 1, 0)} more reads of the scores ({read_scores:.2f} s each)",
         max(len(windows) - 1, 0) * read_scores),
        (f"the windows' overlaps: {held:,} links held of {links:,} ({twice:.3f} of the links read twice, "
         f"{decode:.2f} s to decode them all)", twice * decode),
    ]
    floor = sum(s for _, s in parts)

    after = single("after the floor")
    print(f"\nthe floor sharding sets, {args.cameras} cameras x {args.minutes} min (one core, CPU s)\n")
    print("| part | CPU s |\n|---|---|")
    for name, s in parts:
        print(f"| {name} | {s:.1f} |")
    print(f"| **the floor** | **{floor:.1f}** |")
    low, high = sorted([before, after])
    print(f"\nthe single process scaled to {camera_hours:g} camera-hours: {before:.1f} CPU s before, {after:.1f} "
          f"after; the floor is {100 * floor / high:.1f} % to {100 * floor / low:.1f} % of it: a sharded run of "
          f"these records costs at least {1 + floor / high:.3f}x the single process per camera-hour")


if __name__ == "__main__":
    main()
