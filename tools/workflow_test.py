"""The Snakemake workflow (workflow/Snakefile) against the single-machine chain, and its faults.

1. The chain run by hand, one process per stage (as the Makefile runs it): synth town, ingest, tracklets,
   score, associate; and `argus split` of the scene, and associate in time windows stitched.
2. The workflow, local executor, 2 cores, ingest writing the scene and its camera shards in one job, score
   learned per block of cameras (the model file the single `score --learn` of its tracklets writes, byte for
   byte) and applied per block of cameras: the scene and every shard byte-identical to the single run's scene and its
   split; tracklets, links and trajectories carrying the same messages (`argus cat`: topic, log time, data) as
   the single run's (the provenance differs: the merges name the shards). Then the workflow with associate in
   time windows (`associate_windows`) and `argus stitch`: its trajectories carry the messages of the windows
   stitched by hand from the single run's scores, at a cost no lower than the single run's optimum (the gap is
   printed); with the overlap the whole span, the single run's trajectories.
3. Faults: a tracklets job is SIGKILLed while it runs; Snakemake runs it again (the profile's retries) and
   every output is the same bytes as the undisturbed workflow's. A corrupt shard fails its job with argus's
   one-line error while the other shards' jobs finish (--keep-going).

Exits non-zero with a message on the first check that fails.
"""

import argparse
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def fail(message):
    print(f"workflow_test: FAIL: {message}", file=sys.stderr)
    sys.exit(1)


def run(cmd, **kw):
    r = subprocess.run([str(c) for c in cmd], cwd=ROOT, capture_output=True, text=True, **kw)
    if r.returncode != 0:
        fail(f"{' '.join(map(str, cmd))} exited {r.returncode}:\n{r.stderr}")
    return r


def cat(argus, path, topic=None):
    return run([argus, "cat", path] + (["--topic", topic] if topic else [])).stdout


def stats(argus, path):
    """The /associate/stats record of a trajectories file."""
    return json.loads(cat(argus, path, "/associate/stats"))["data"]


def snakemake_cmd(args, out, *extra):
    return [
        args.snakemake, "--snakefile", "workflow/Snakefile", "--workflow-profile", "workflow/profiles/local",
        "--cores", "2", "--quiet", "rules",
        "--config", f"out={out}", f"argus={args.argus}", f"town_cameras={args.cameras}",
        f"town_duration_min={args.minutes}", f"shards={args.shards}", f"score_shards={args.shards}",
        f"learn_shards={args.shards}", *extra,
    ]


def argus_children(out):
    """Pids of argus tracklets processes writing under `out` (ours: their command line names it)."""
    found = []
    for p in Path("/proc").iterdir():
        if not p.name.isdigit():
            continue
        try:
            argv = (p / "cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        words = [a.decode(errors="replace") for a in argv if a]
        if len(words) > 2 and words[0].endswith("argus") and "tracklets" in words and any(str(out) in w for w in words):
            found.append(int(p.name))
    return found


def start_from_scene(done, fresh, more=()):
    """A workflow folder holding `done`'s town, scene and shards (and `more` of its files), times kept."""
    fresh.mkdir()
    for name in ["town", "scene.mcap", "split", *more]:
        subprocess.run(["cp", "-a", str(done / name), str(fresh / name)], check=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--argus", type=Path, required=True)
    ap.add_argument("--snakemake", type=Path, required=True)
    ap.add_argument("--out", type=Path, required=True, help="scratch folder (replaced)")
    ap.add_argument("--cameras", type=int, default=16)
    ap.add_argument("--minutes", type=int, default=30)
    ap.add_argument("--shards", type=int, default=4)
    ap.add_argument("--windows", type=int, default=3, help="associate's time windows in the second workflow run")
    ap.add_argument("--overlap-s", type=int, default=800, help="their overlap, seconds")
    args = ap.parse_args()
    args.argus = args.argus.resolve()
    out = args.out.resolve()
    subprocess.run(["rm", "-rf", str(out)], check=True)
    out.mkdir(parents=True)
    a = args.argus

    # 1. The single run.
    single = out / "single"
    single.mkdir()
    start = time.monotonic()
    run([a, "-q", "synth", "town", "--cameras", args.cameras, "--duration-min", args.minutes, "--seed", 1,
         "--out-dir", single / "town"])
    run([a, "-q", "ingest", "nocross", "--dir", single / "town", "-o", single / "scene.mcap"])
    run([a, "-q", "tracklets", single / "scene.mcap", "-o", single / "tracklets.mcap"])
    run([a, "-q", "score", single / "tracklets.mcap", "--scene", single / "scene.mcap", "-o", single / "scores.mcap"])
    run([a, "-q", "associate", single / "scores.mcap", "-o", single / "trajectories.mcap"])
    print(f"single run: {time.monotonic() - start:.1f} s")
    run([a, "-q", "split", single / "scene.mcap", "--by", "camera", "--shards", args.shards,
         "--out-dir", single / "split"])
    (single / "associate").mkdir()
    windows = [single / "associate" / f"window-{k}.mcap" for k in range(args.windows)]
    for k, window in enumerate(windows):
        run([a, "-q", "associate", single / "scores.mcap", "--windows", args.windows, "--window", k,
             "--overlap-s", args.overlap_s, "-o", window])
    run([a, "-q", "stitch", *windows, "-o", single / "stitched.mcap"])

    # 2. The workflow, undisturbed.
    city = out / "city-a"
    start = time.monotonic()
    run(snakemake_cmd(args, city))
    print(f"workflow, {args.shards} shards: {time.monotonic() - start:.1f} s")
    if (city / "scene.mcap").read_bytes() != (single / "scene.mcap").read_bytes():
        fail("the workflow's scene.mcap is not the single run's bytes")
    # (Snakemake adds .snakemake_timestamp to a folder it made.)
    shards = sorted(p.name for p in (city / "split").glob("shard-*.mcap"))
    if shards != sorted(p.name for p in (single / "split").iterdir()):
        fail(f"the workflow's shards {shards} are not those of `argus split` of the single run's scene")
    for name in shards:
        if (city / "split" / name).read_bytes() != (single / "split" / name).read_bytes():
            fail(f"ingest's split/{name} is not the bytes of `argus split` of the single run's scene")
    print(f"  scene and its {len(shards)} shards: the bytes of the single run's ingest and split")
    for name, what in [("tracklets.mcap", "tracklets"), ("scores.mcap", "links"), ("trajectories.mcap", "trajectories")]:
        if cat(a, city / name) != cat(a, single / name):
            fail(f"{what}: {city / name} does not carry the single run's messages")
        print(f"  {what}: the same messages as the single run")
    # The model file learned in blocks is the single `score --learn`'s on the same tracklets, byte for byte.
    run([a, "-q", "score", city / "tracklets.mcap", "--scene", city / "scene.mcap", "--learn", "-o",
         out / "score-model.mcap"])
    if (out / "score-model.mcap").read_bytes() != (city / "score-model.mcap").read_bytes():
        fail("the workflow's score-model.mcap (learned in blocks) is not the single score --learn's bytes")
    print(f"  score-model.mcap of {args.shards} learn shards: the single score --learn's bytes")

    # 2b. Associate in time windows and stitched, from the scores already made (copied with their times):
    # at --overlap-s, the messages of the same windows stitched by hand, and the gap to the single run's
    # optimum; with the overlap the whole span (every window the whole network), the single run's trajectories.
    whole_s = args.minutes * 60
    for overlap_s in [args.overlap_s, whole_s]:
        windowed = out / f"city-w{overlap_s}"
        start_from_scene(city, windowed, ["tracklets", "tracklets.mcap", "learn", "score-model.mcap", "scores",
                                          "scores.mcap"])
        start = time.monotonic()
        run(snakemake_cmd(args, windowed, f"associate_windows={args.windows}", f"associate_overlap_s={overlap_s}"))
        print(f"workflow, {args.windows} associate windows of {overlap_s} s overlap: "
              f"{time.monotonic() - start:.1f} s")
        found = sorted(p.name for p in (windowed / "associate").glob("window-*.mcap"))
        if found != sorted(w.name for w in windows):
            fail(f"the workflow's windows {found} are not {[w.name for w in windows]}")
        stitched = windowed / "trajectories.mcap"
        if overlap_s == args.overlap_s:
            if cat(a, stitched) != cat(a, single / "stitched.mcap"):
                fail("stitched trajectories: not the messages of the single run's windows stitched by hand")
            print("  stitched trajectories: the same messages as the single run's windows stitched by hand")
            got, best = stats(a, stitched), stats(a, single / "trajectories.mcap")
            if got["total_cost"] < best["total_cost"] - 1e-6 * abs(best["total_cost"]):
                fail(f"stitched cost {got['total_cost']} below the single run's optimum {best['total_cost']}")
            print(f"  gap to the single run's optimum: {got['total_cost'] - best['total_cost']:.1f} nats "
                  f"({got['trajectories']} trajectories against {best['trajectories']}, {got['links_used']} links "
                  f"against {best['links_used']})")
        else:
            if cat(a, stitched, "/trajectories") != cat(a, single / "trajectories.mcap", "/trajectories"):
                fail(f"stitched trajectories with {overlap_s} s overlap: not the single run's /trajectories")
            print("  stitched trajectories: the single run's /trajectories")

    # 3a. A tracklets job killed while it runs (from the scene and shards already made: copied with their
    # times, so that Snakemake finds synth and ingest done).
    killed = out / "city-b"
    start_from_scene(city, killed)
    proc = subprocess.Popen([str(c) for c in snakemake_cmd(args, killed)], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    victim = None
    while proc.poll() is None and victim is None:
        pids = argus_children(killed)
        if pids:
            victim = pids[0]
            os.kill(victim, signal.SIGKILL)
        time.sleep(0.002)
    log = proc.communicate()[0]
    if victim is None:
        fail("no tracklets job was seen running, so none was killed")
    if proc.returncode != 0:
        fail(f"the workflow did not recover from the killed job (pid {victim}):\n{log}")
    for rel in ["tracklets.mcap", "score-model.mcap", "scores.mcap", "trajectories.mcap"] + [
        f"{stage}/shard-{k}.mcap" for stage in ["tracklets", "learn", "scores"] for k in range(args.shards)
    ]:
        if (killed / rel).read_bytes() != (city / rel).read_bytes():
            fail(f"after the kill, {rel} is not the undisturbed run's bytes")
    left = [p for p in killed.rglob(".argus-*")]
    if left:
        fail(f"temporaries left after the rerun: {left}")
    print(f"  killed tracklets job (pid {victim}) rerun: every output the undisturbed run's bytes")

    # 3b. A corrupt shard.
    corrupt = out / "city-c"
    start_from_scene(city, corrupt)
    bad = corrupt / "split" / "shard-1.mcap"
    bad.write_bytes(bad.read_bytes()[: bad.stat().st_size // 2])
    r = subprocess.run([str(c) for c in snakemake_cmd(args, corrupt, "--keep-going")], cwd=ROOT,
                       capture_output=True, text=True)
    log = r.stdout + r.stderr
    if r.returncode == 0:
        fail("the workflow succeeded on a corrupt shard")
    errors = [l for l in log.splitlines() if l.startswith("argus: error:")]
    if not errors or not all("shard-1.mcap" in e for e in errors):
        fail(f"expected argus's one-line error naming shard-1.mcap, got:\n{log}")
    for k in range(args.shards):
        done = corrupt / "tracklets" / f"shard-{k}.mcap"
        if k == 1 and done.exists():
            fail("the corrupt shard's job left an output")
        if k != 1 and done.read_bytes() != (city / "tracklets" / f"shard-{k}.mcap").read_bytes():
            fail(f"shard {k} did not finish with the undisturbed run's bytes")
    if (corrupt / "tracklets.mcap").exists():
        fail("merge ran without the corrupt shard's tracklets")
    print(f"  corrupt shard: {errors[0]}")
    print("  the other shards finished")
    print("workflow_test: ok")


if __name__ == "__main__":
    main()
