"""The speed target of ``auv-track tune`` (issue 29): 200 trials on 50 starts of 20 s with --workers 2 in
at most 15 minutes.

Runs the CLI on the paper scenario with examples/tune/paper.toml (9 keys: gains, T_c and the trigger's
thresholds) into a fresh folder and prints the wall time, this process tree's CPU time (the parent's
and its workers'), and the time per trial.  The held-out check is left out (--holdout 0): the target
is the tune.  On a loaded machine the wall time is not the machine's: say so.

    nice -n 10 .venv/bin/python benchmarks/bench_tune.py [--trials 200] [--starts 50] [--duration 20]
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SPACE = Path(__file__).resolve().parents[1] / "examples" / "tune" / "paper.toml"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--trials", type=int, default=200)
    ap.add_argument("--starts", type=int, default=50)
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", default=None, help="keep the tune here (default: a temporary folder)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        out = args.out or str(Path(tmp) / "tune")
        cmd = [
            sys.executable, "-m", "auv_mujoco.cli", "tune", "--space", str(SPACE), "--objective", str(SPACE),
            "--trials", str(args.trials), "--starts", str(args.starts), "--duration", str(args.duration),
            "--holdout", "0", "--workers", str(args.workers), "--out", out, "--no-progress",
        ]  # fmt: skip
        start = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, text=True, env=dict(os.environ, PYTHONWARNINGS="ignore"))
        wall = time.perf_counter() - start
    if proc.returncode != 0:
        print(proc.stderr, file=sys.stderr)
        raise SystemExit(proc.returncode)
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = usage.ru_utime + usage.ru_stime
    print(f"tune: {args.trials} trials x {args.starts} starts x {args.duration:g} s, --workers {args.workers}")
    print(f"wall {wall:.1f} s ({wall / 60:.2f} min; target <= 15 min), {wall / args.trials:.2f} s per trial")
    print(
        f"CPU {cpu:.1f} s (parent and workers), {cpu / args.trials:.2f} s per trial; load average {os.getloadavg()[0]:.1f}"
    )


if __name__ == "__main__":
    main()
