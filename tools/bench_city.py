"""Per-job costs of the city chain, single process and sharded (the figures of docs/scale.md).

Runs the chain on a generated town twice: one process per stage (as the Makefile does), and sharded as
workflow/Snakefile runs it (ingest writing the scene and its camera shards, tracklets per shard, merge; score
--learn per block of cameras and --from-shards, score --model per block of cameras, merge; associate), each job under
/usr/bin/time: CPU seconds (user + system), peak resident memory, bytes read (its input files) and written.
Then the chain through the workflow itself (local executor, 2 cores), each job timed from inside it
(tools/job_timer.py), beside the same DAG run with jobs that do nothing (Snakemake's own cost) and its dry run
(the DAG alone). With --sharded-only, only the sharded chain (a city whose single-process jobs do not fit one
machine): its CPU per camera-hour and its largest job's peak, with --baseline-cameras beside the single
process on a smaller town in the same run, before the city and again after it. `argus split` of the single run's scene is
timed beside them (what the workflow ran before ingest wrote the shards; not part of either chain), and its
shards compared with ingest's byte for byte.
"""

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def size(paths):
    total = 0
    for p in paths:
        p = Path(p)
        total += sum(f.stat().st_size for f in p.rglob("*") if f.is_file()) if p.is_dir() else p.stat().st_size
    return total


def timed(cmd, inputs, outputs):
    """Runs cmd under /usr/bin/time; (wall s, CPU s, peak MB, bytes in, bytes out)."""
    stats = Path("/tmp") / f"bench-city-{time.monotonic_ns()}.time"
    start = time.monotonic()
    r = subprocess.run(["/usr/bin/time", "-f", "%U %S %M", "-o", str(stats)] + [str(c) for c in cmd],
                       capture_output=True, text=True, cwd=ROOT)
    wall = time.monotonic() - start
    if r.returncode != 0:
        sys.exit(f"bench_city: {' '.join(map(str, cmd))} failed:\n{r.stderr}")
    user, system, peak_kb = stats.read_text().split()[-3:]
    stats.unlink()
    return wall, float(user) + float(system), int(peak_kb) / 1024, size(inputs), size(outputs)


def row(name, t):
    wall, cpu, peak, bytes_in, bytes_out = t
    return f"| {name} | {wall:.1f} | {cpu:.1f} | {peak:.0f} | {bytes_in / 1e6:.1f} | {bytes_out / 1e6:.1f} |"


def run_sharded(a, args, town, d, score_shards, header=True):
    """The chain as the workflow runs it, each job timed and printed; [(job, timed(...))] in order."""
    subprocess.run(["rm", "-rf", str(d)], check=True)
    d.mkdir()
    jobs = []

    def job(name, cmd, inputs, outputs):
        t = timed(cmd, inputs, outputs)
        print(row(name, t), flush=True)
        jobs.append((name, t))

    if header:
        print("\nsharded\n\n| job | wall s | CPU s | peak MB | MB in | MB out |\n|---|---|---|---|---|---|")
    job("ingest nocross --shards", [a, "-q", "ingest", "nocross", "--dir", town, "-o", d / "scene.mcap", "--shards",
                                    args.shards, "--out-dir", d / "split"], [town], [d / "scene.mcap", d / "split"])
    parts = []
    for k in range(args.shards):
        shard, part = d / "split" / f"shard-{k}.mcap", d / f"tracklets-{k}.mcap"
        job(f"tracklets shard {k}", [a, "-q", "tracklets", shard, "-o", part], [shard], [part])
        parts.append(part)
    tracklets = d / "tracklets.mcap"
    job("merge", [a, "-q", "merge", *parts, "-o", tracklets], parts, [tracklets])
    model, scene = d / "score-model.mcap", d / "scene.mcap"
    learned = []
    for k in range(args.learn_shards):
        part = d / f"learn-{k}.mcap"
        job(f"score --learn shard {k}", [a, "-q", "score", tracklets, "--scene", scene, "--learn", "--shards",
                                         args.learn_shards, "--shard", k, "-o", part], [tracklets, scene], [part])
        learned.append(part)
    job("score --learn --from-shards", [a, "-q", "score", tracklets, "--scene", scene, "--learn", "--from-shards",
                                        *learned, "-o", model], [tracklets, scene, *learned], [model])
    if args.single_learn:
        single = d / "score-model-single.mcap"
        job("score --learn (single, in neither chain)",
            [a, "-q", "score", tracklets, "--scene", scene, "--learn", "-o", single], [tracklets, scene], [single])
        print(f"\nthe model file of {args.learn_shards} learn shards is the single learn's bytes: "
              f"{single.read_bytes() == model.read_bytes()}\n", flush=True)
    applied = []
    for k in range(score_shards):
        part = d / f"scores-{k}.mcap"
        job(f"score --model shard {k}", [a, "-q", "score", tracklets, "--model", model, "--shards", score_shards,
                                         "--shard", k, "-o", part], [tracklets, model], [part])
        applied.append(part)
    scores = d / "scores.mcap"
    job("merge (scores)", [a, "-q", "merge", model, *applied, "-o", scores], [model, *applied], [scores])
    if args.windows:
        cut = []
        for k in range(args.windows):
            part = d / f"window-{k}.mcap"
            job(f"associate window {k} (overlap {args.overlap_s:g} s)",
                [a, "-q", "associate", scores, "--windows", args.windows, "--window", k, "--overlap-s",
                 args.overlap_s, "-o", part], [scores], [part])
            cut.append(part)
        job("stitch", [a, "-q", "stitch", *cut, "-o", d / "trajectories.mcap"], cut, [d / "trajectories.mcap"])
    elif args.sharded_only:
        job("associate", [a, "-q", "associate", scores, "-o", d / "trajectories.mcap"], [scores],
            [d / "trajectories.mcap"])
    return jobs


def job_name(args):
    """The workflow rule an argus command of the chain is a job of (its arguments after `argus`)."""
    cmd = [str(x) for x in args if x != "-q"]
    out = Path(cmd[cmd.index("-o") + 1]).name if "-o" in cmd else ""
    if cmd[0] == "score":
        if "--from-shards" in cmd:
            return "score --learn --from-shards"
        if "--learn" in cmd:
            return "score --learn --shard" if "--shard" in cmd else "score --learn"
        return "score --model"
    if cmd[0] == "merge":
        return f"merge ({out.removesuffix('.mcap')})"
    if cmd[0] == "associate" and "--windows" in cmd:
        return "associate window"
    return " ".join(cmd[:2]) if cmd[0] == "ingest" else cmd[0]


def run_workflow(a, args, town, score_shards, camera_hours):
    """The chain through workflow/Snakefile (local executor, 2 cores), every job timed from inside the workflow
    (tools/job_timer.py); then the same DAG with jobs that do nothing: what Snakemake itself costs."""
    out = args.out.resolve()
    timer = [sys.executable, str(ROOT / "tools" / "job_timer.py")]

    def workflow(wf, argus, dry=False):
        subprocess.run(["rm", "-rf", str(wf)], check=True)
        wf.mkdir()
        # The workflow starts from the town already made: link it in, so that synth is up to date.
        (wf / "town").symlink_to(town)
        cmd = [str(args.snakemake), "--snakefile", "workflow/Snakefile", "--workflow-profile", "workflow/profiles/local",
               "--cores", "2", "--quiet", "all"] + (["--dry-run"] if dry else []) + [
               "--config", f"out={wf}", f"argus={argus}", f"town_cameras={args.cameras}",
               f"town_duration_min={args.minutes}", f"shards={args.shards}", f"score_shards={score_shards}",
               f"learn_shards={args.learn_shards}", f"associate_windows={args.windows}",
               f"associate_overlap_s={args.overlap_s:g}"]
        start = time.monotonic()
        r = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
        if r.returncode != 0:
            sys.exit(f"bench_city: the workflow in {wf} failed:\n{r.stderr}")
        return time.monotonic() - start

    timed_dir = out / "workflow-jobs"
    subprocess.run(["rm", "-rf", str(timed_dir)], check=True)
    dag = workflow(out / "workflow", " ".join(timer + [str(timed_dir), str(a)]), dry=True)
    whole = workflow(out / "workflow", " ".join(timer + [str(timed_dir), str(a)]))
    jobs = [json.loads(l) for l in (timed_dir / "jobs.jsonl").read_text().splitlines()]
    null = workflow(out / "workflow-null", " ".join(timer + [str(out / "workflow-null-jobs"), "--null"]))
    subprocess.run(["rm", "-rf", str(out / "workflow-null")], check=True)

    rules = {}
    for j in jobs:
        rules.setdefault(job_name(j["args"]), []).append(j)
    print(f"\nthe workflow (local executor, 2 cores), {len(jobs)} jobs, each timed inside it\n")
    print("| rule | jobs | wall s (each) | CPU s (all) | peak MB (each) |\n|---|---|---|---|---|")
    def span(xs, f):
        lo, hi = f"{min(xs):{f}}", f"{max(xs):{f}}"
        return lo if lo == hi else f"{lo}–{hi}"

    for name, js in rules.items():
        print(f"| {name} | {len(js)} | {span([j['wall_s'] for j in js], '.1f')} | "
              f"{sum(j['cpu_s'] for j in js):.1f} | {span([j['peak_mb'] for j in js], '.0f')} |")
    cpu = sum(j["cpu_s"] for j in jobs)
    top = max(jobs, key=lambda j: j["peak_mb"])
    print(f"\nthe jobs: {cpu:.1f} CPU s, {cpu / camera_hours:.3f} CPU s per camera-hour ({camera_hours:g} "
          f"camera-hours), {sum(j['wall_s'] for j in jobs):.1f} s of job wall; largest peak {top['peak_mb']:.0f} MB "
          f"({job_name(top['args'])})")
    print(f"the workflow: {whole:.1f} s wall for ingest..associate; Snakemake alone (the same {len(jobs)} jobs doing "
          f"nothing): {null:.1f} s wall, {null / len(jobs):.2f} s a job; its dry run (the DAG): {dag:.1f} s")
    return cpu


def run_single(a, town, s):
    """The single-process chain (as the Makefile runs it) on `town`, each job timed and printed; CPU s by stage."""
    s.mkdir(parents=True, exist_ok=True)
    scene = s / "scene.mcap"
    jobs = [
        ("ingest nocross", [a, "-q", "ingest", "nocross", "--dir", town, "-o", scene], [town], [scene]),
        ("tracklets", [a, "-q", "tracklets", scene, "-o", s / "tracklets.mcap"], [scene], [s / "tracklets.mcap"]),
        ("score", [a, "-q", "score", s / "tracklets.mcap", "--scene", scene, "-o", s / "scores.mcap"],
         [s / "tracklets.mcap", scene], [s / "scores.mcap"]),
        ("associate", [a, "-q", "associate", s / "scores.mcap", "-o", s / "trajectories.mcap"],
         [s / "scores.mcap"], [s / "trajectories.mcap"]),
    ]
    cpu = {}
    for name, cmd, i, o in jobs:
        t = timed(cmd, i, o)
        cpu[name.split()[0]] = t[1]
        print(row(name, t), flush=True)
    return cpu


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--argus", type=Path, required=True)
    ap.add_argument("--snakemake", type=Path, required=True)
    ap.add_argument("--out", type=Path, required=True, help="scratch folder (the town is kept and reused)")
    ap.add_argument("--cameras", type=int, default=100)
    ap.add_argument("--minutes", type=int, default=60)
    ap.add_argument("--shards", type=int, default=8)
    ap.add_argument("--score-shards", type=int, default=None, help="blocks of score's apply (default: --shards)")
    ap.add_argument("--learn-shards", type=int, default=None,
                    help="blocks of score --learn (default: the score shards)")
    ap.add_argument("--single-learn", action="store_true",
                    help="also time the single score --learn on the same tracklets, beside its shards, and "
                         "compare the model files' bytes")
    ap.add_argument("--no-workflow", action="store_true", help="skip the Snakemake run (the jobs' figures only)")
    ap.add_argument("--windows", type=int, default=0,
                    help="also run associate as this many time windows of the merged scores, and their stitch")
    ap.add_argument("--overlap-s", type=float, default=800.0, help="the windows' overlap (with --windows)")
    ap.add_argument("--sharded-only", action="store_true",
                    help="only the sharded chain, for a city whose single-process jobs do not fit one machine: "
                         "prints its CPU per camera-hour and its largest job's peak memory; through the workflow "
                         "(each job timed inside it) unless --no-workflow, which runs the jobs one by one")
    ap.add_argument("--baseline-cameras", type=int, default=0,
                    help="with --sharded-only: also the single-process chain on a town of this many cameras "
                         "(as many minutes), in the same run, before and after the city, for the ratio of CPU per camera-hour")
    args = ap.parse_args()
    a = args.argus.resolve()
    out = args.out.resolve()
    score_shards = args.score_shards or args.shards
    args.learn_shards = args.learn_shards or score_shards
    out.mkdir(parents=True, exist_ok=True)
    town = out / "town"
    header = "| job | wall s | CPU s | peak MB | MB in | MB out |\n|---|---|---|---|---|---|"
    rows = []
    if not town.exists():
        rows.append(row("synth town", timed([a, "-q", "synth", "town", "--cameras", args.cameras, "--duration-min",
                                             args.minutes, "--seed", 1, "--out-dir", town], [], [town])))
    camera_hours = args.cameras * args.minutes / 60
    if args.sharded_only:
        print(f"town {args.cameras} cameras x {args.minutes} min, {args.shards} shards\n\n"
              + "\n".join([header] + rows), flush=True)
        if args.baseline_cameras:
            base_town = out / f"town-{args.baseline_cameras}"
            print(f"\nsingle process, a town of {args.baseline_cameras} cameras x {args.minutes} min\n\n{header}")
            if not base_town.exists():
                print(row("synth town", timed([a, "-q", "synth", "town", "--cameras", args.baseline_cameras,
                                               "--duration-min", args.minutes, "--seed", 1, "--out-dir", base_town],
                                              [], [base_town])), flush=True)
            base_hours = args.baseline_cameras * args.minutes / 60
            before = sum(run_single(a, base_town, out / "baseline").values()) / base_hours
        if args.no_workflow:
            jobs = run_sharded(a, args, town, out / "sharded", score_shards, header=False)
            jobs = [(n, t) for n, t in jobs if "in neither chain" not in n]
            cpu = sum(t[1] for _, t in jobs)
            name, peak = max(((n, t[2]) for n, t in jobs), key=lambda j: j[1])
            print(f"\nsharded chain: {cpu:.1f} CPU s, {cpu / camera_hours:.3f} CPU s per camera-hour "
                  f"({camera_hours:g} camera-hours); largest peak {peak:.0f} MB ({name})")
        else:
            cpu = run_workflow(a, args, town, score_shards, camera_hours)
        if args.baseline_cameras:
            # The single process again after the city: CPU seconds swell with the machine's load, so the ratio
            # is taken against the mean of the two, and both are printed.
            print(f"\nsingle process again, after the city\n\n{header}")
            after = sum(run_single(a, base_town, out / "baseline").values()) / base_hours
            base = (before + after) / 2
            print(f"\nCPU s per camera-hour: the city sharded {cpu / camera_hours:.3f}, the single process at "
                  f"{args.baseline_cameras} cameras {before:.3f} before and {after:.3f} after (ratio "
                  f"{cpu / camera_hours / base:.2f} to their mean, {cpu / camera_hours / max(before, after):.2f} to "
                  f"{cpu / camera_hours / min(before, after):.2f})")
        return
    print(f"town {args.cameras} cameras x {args.minutes} min, {args.shards} shards")
    s = out / "single"
    print("\nsingle process\n\n" + header + "\n" + "\n".join(rows))
    cpu = run_single(a, town, s)
    scene = s / "scene.mcap"

    d = out / "sharded"
    jobs = dict(run_sharded(a, args, town, d, score_shards))
    sharded = {"ingest": jobs["ingest nocross --shards"][1],
               "shards": sum(t[1] for n, t in jobs.items() if n.startswith("tracklets shard")),
               "merge": jobs["merge"][1],
               "learn": sum(t[1] for n, t in jobs.items() if n.startswith("score --learn shard"))
               + jobs["score --learn --from-shards"][1],
               "apply": sum(t[1] for n, t in jobs.items() if n.startswith("score --model shard")),
               "merge scores": jobs["merge (scores)"][1]}

    # The split the workflow ran before ingest wrote the shards, for comparison (in neither chain).
    t = timed([a, "-q", "split", scene, "--by", "camera", "--shards", args.shards, "--out-dir", s / "split"],
              [scene], [s / "split"])
    print("\nfor comparison (in neither chain)\n\n" + header + "\n" + row("split (of the single run's scene)", t))
    same_shards = all((s / "split" / f"shard-{k}.mcap").read_bytes() == (d / "split" / f"shard-{k}.mcap").read_bytes()
                      for k in range(args.shards))
    same_scene = scene.read_bytes() == (d / "scene.mcap").read_bytes()

    # CPU of each stage both ways, from the jobs above (associate is one job either way).
    ingest_tracklets_single = cpu["ingest"] + cpu["tracklets"]
    ingest_tracklets_sharded = sharded["ingest"] + sharded["shards"] + sharded["merge"]
    score_sharded = sharded["learn"] + sharded["apply"] + sharded["merge scores"]
    single_chain = sum(cpu.values())
    sharded_chain = single_chain - ingest_tracklets_single + ingest_tracklets_sharded - cpu["score"] + score_sharded
    print("\nCPU s per stage, single process and sharded, in this run\n")
    print("| stage | single | sharded | ratio |\n|---|---|---|---|")
    print(f"| ingest (sharded: the scene and {args.shards} shards) | {cpu['ingest']:.1f} | {sharded['ingest']:.1f} | "
          f"{sharded['ingest'] / cpu['ingest']:.2f} |")
    print(f"| tracklets (sharded: {args.shards} shards {sharded['shards']:.1f} + merge {sharded['merge']:.1f}) | "
          f"{cpu['tracklets']:.1f} | {sharded['shards'] + sharded['merge']:.1f} | "
          f"{(sharded['shards'] + sharded['merge']) / cpu['tracklets']:.2f} |")
    print(f"| ingest and tracklets | {ingest_tracklets_single:.1f} | {ingest_tracklets_sharded:.1f} | "
          f"{ingest_tracklets_sharded / ingest_tracklets_single:.2f} |")
    print(f"| score (sharded: {args.learn_shards} learn shards and their reduce {sharded['learn']:.1f} + {score_shards} applies {sharded['apply']:.1f} + "
          f"merge {sharded['merge scores']:.1f}) | {cpu['score']:.1f} | {score_sharded:.1f} | "
          f"{score_sharded / cpu['score']:.2f} |")
    print(f"| chain (ingest, tracklets, score, associate) | {single_chain:.1f} | {sharded_chain:.1f} | "
          f"{sharded_chain / single_chain:.2f} |")
    for name in ["tracklets.mcap", "scores.mcap"]:
        same = subprocess.run([str(a), "cat", str(d / name)], capture_output=True).stdout == \
            subprocess.run([str(a), "cat", str(s / name)], capture_output=True).stdout
        print(f"\nmerged {name} carries the single run's messages: {same}")
    print(f"\ningest's scene is the single run's bytes: {same_scene}; its {args.shards} shards are the bytes of "
          f"`argus split` of the single run's scene: {same_shards}")
    if args.no_workflow:
        return

    run_workflow(a, args, town, score_shards, camera_hours)

if __name__ == "__main__":
    main()
