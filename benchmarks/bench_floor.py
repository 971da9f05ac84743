#!/usr/bin/env python
"""Where a compiled closed-loop sample's time goes: libm against the rest (prints figures; not a test).

    .venv/bin/python benchmarks/bench_floor.py                # 20 runs of the paper scenario, 4 s of perf
    .venv/bin/python benchmarks/bench_floor.py --runs 100 --seconds 8

A child process runs ``batch.simulate_batch`` (the compiled kernel and
its reductions, no log) over --runs copies of the embedded scenario, for
as long as it is sampled;
Linux ``perf record -p`` samples it in its steady state (no import, no
compilation) and the samples are split by shared object.  The child's own
thread CPU time gives the time per run-sample.

Why it matters: a batch member must equal its single run bit for bit on
any CPU (issue 12), so a batch calls the same scalar libm functions as a
single run (no SIMD maths library, whose results depend on the CPU's
vector width).  The time spent inside libm per sample is then a floor of
the batch's cost per run-sample and core, and ``workers / floor`` a ceiling
of its run-samples per second, whatever the rest of the loop costs.  Needs
``perf`` (Debian: linux-perf) and permission to attach to a child
(kernel.perf_event_paranoid <= 2); without them it says so and prints the
per-sample time only.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time


def child(runs: int, seconds: float) -> int:
    from auv_mujoco.engine.batch import RunSet, simulate_batch
    from auv_mujoco.schema.scenario import load_scenario

    scenario = load_scenario(None, ["simulation.duration=10"])
    batch = RunSet.nominal(scenario, runs)
    simulate_batch(scenario.with_overrides(["simulation.duration=0.3"]), RunSet.nominal(scenario, 2))  # compile
    print(f"ready {os.getpid()}", flush=True)
    samples, cpu0, start = 0, time.thread_time(), time.perf_counter()
    while time.perf_counter() - start < seconds:
        simulate_batch(scenario, batch, log_every=None)  # the batch path: kernel and reductions, no log
        samples += runs * (scenario.simulation.n_steps + 1)
    print(f"us_per_sample {(time.thread_time() - cpu0) / samples * 1e6:.4f}", flush=True)
    return 0


def shares(perf_data: str) -> dict:
    """Share of the samples per shared object (perf report --sort dso)."""
    out = subprocess.run(
        ["perf", "report", "-i", perf_data, "--stdio", "--sort", "dso"], capture_output=True, text=True
    ).stdout
    found = {}
    for line in out.splitlines():
        m = re.match(r"\s*([0-9.]+)%\s+(.+?)\s*$", line)
        if m:
            name = "compiled code (numba JIT)" if m.group(2).startswith("[JIT]") else m.group(2)
            found[name] = found.get(name, 0.0) + float(m.group(1))
    return found


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=20, help="runs advanced together (default 20)")
    ap.add_argument("--seconds", type=float, default=4.0, help="seconds of perf sampling (default 4)")
    ap.add_argument("--workers", type=int, default=2, help="workers of the ceiling (default 2)")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.runs < 1 or args.seconds <= 0 or args.workers < 1:
        print("bench_floor: --runs and --workers must be >= 1 and --seconds > 0", file=sys.stderr)
        return 2
    if args.child:
        return child(args.runs, args.seconds)
    warm_up = 3.0
    proc = subprocess.Popen(
        [sys.executable, __file__, "--child", "--runs", str(args.runs), "--seconds", str(args.seconds + 2 * warm_up)],
        stdout=subprocess.PIPE,
        text=True,
    )
    assert proc.stdout is not None
    ready = proc.stdout.readline().split()
    pid = int(ready[1])
    time.sleep(warm_up)
    split = None
    if shutil.which("perf"):
        with tempfile.TemporaryDirectory() as tmp:
            data = os.path.join(tmp, "perf.data")
            rec = subprocess.run(
                ["perf", "record", "-q", "-p", str(pid), "-o", data, "sleep", str(args.seconds)],
                capture_output=True,
                text=True,
            )
            if rec.returncode == 0 and os.path.exists(data):
                split = shares(data)
            else:
                print(f"perf record failed: {rec.stderr.strip()[:200]}")
    else:
        print("perf is not installed (Debian: linux-perf): the split by shared object is not measured")
    per_sample = float(proc.stdout.read().split()[-1])
    proc.wait()
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs (other jobs share them)")
    print(f"compiled batch, {args.runs} runs of the paper scenario: {per_sample:.3f} us per run-sample (thread CPU)")
    if split:
        for name, share in sorted(split.items(), key=lambda kv: -kv[1])[:6]:
            print(f"  {share:5.1f} %  {name}  ({share / 100 * per_sample:.3f} us per sample)")
        libm = sum(v for k, v in split.items() if k.startswith("libm")) / 100 * per_sample
        print(
            f"libm floor {libm:.3f} us per run-sample and core -> at most {args.workers / libm * 1e6:,.0f} "
            f"run-samples/s with {args.workers} workers, with everything outside libm free"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
