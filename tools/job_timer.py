"""What the workflow's jobs cost, measured from inside the workflow (tools/bench_city.py --workflow).

The workflow's `argus` (its config key) is set to `python3 tools/job_timer.py DIR ARGUS`: each job then runs
`ARGUS ARGS...` under /usr/bin/time and appends one JSON line to DIR/jobs.jsonl: the arguments, wall s, CPU s
(user + system), peak resident MB and the exit code. The job's exit code is argus's.

With `--null` in place of ARGUS, nothing runs: the job only creates the outputs its arguments name (`-o FILE`,
an empty file; `--out-dir DIR`, an empty folder) and exits 0. The same DAG run so costs Snakemake alone: its
DAG, its scheduling and each job's start.
"""

import fcntl
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def null(args):
    for flag, make in (("-o", lambda p: p.touch()), ("--out-dir", lambda p: p.mkdir(parents=True, exist_ok=True))):
        for i, a in enumerate(args[:-1]):
            if a == flag:
                p = Path(args[i + 1])
                p.parent.mkdir(parents=True, exist_ok=True)
                make(p)
    return 0


def main():
    if len(sys.argv) < 3:
        sys.exit("usage: job_timer.py DIR (ARGUS | --null) ARGS...")
    out, argus, args = Path(sys.argv[1]), sys.argv[2], sys.argv[3:]
    if argus == "--null":
        sys.exit(null(args))
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.NamedTemporaryFile(dir=out, suffix=".time", delete=False) as f:
        stats = Path(f.name)
    start = time.monotonic()
    rc = subprocess.run(["/usr/bin/time", "-f", "%U %S %M", "-o", str(stats), argus] + args).returncode
    wall = time.monotonic() - start
    lines = stats.read_text().split("\n")
    stats.unlink()
    # /usr/bin/time's last line is the figures (a line before them names a signal that killed the job).
    figures = [l for l in lines if l.strip()][-1].split()
    user, system, peak_kb = (float(x) for x in figures[-3:])
    record = {"args": args, "wall_s": round(wall, 3), "cpu_s": round(user + system, 2),
              "peak_mb": round(peak_kb / 1024, 1), "exit": rc}
    with open(out / "jobs.jsonl", "a") as log:
        fcntl.flock(log, fcntl.LOCK_EX)
        log.write(json.dumps(record) + "\n")
    sys.exit(rc)


if __name__ == "__main__":
    main()
