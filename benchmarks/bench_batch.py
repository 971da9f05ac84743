"""Speed and memory of batch runs against the single-run loop (prints figures; not a test).

    .venv/bin/python benchmarks/bench_batch.py --workers 2      # N = 1000, 40 s, 2 workers (the issue's target)
    .venv/bin/python benchmarks/bench_batch.py --runs 200 --duration 4

Reports run-samples per second (runs x samples / wall time) of a
Monte-Carlo study (``auv_mujoco.studies.montecarlo``: chunks of runs, each one
``batch.simulate_batch`` call of the compiled kernel, on a process pool)
and of one ``simulation.simulate`` run, and the peak resident memory
(``resource.getrusage``; for --workers > 1 the largest worker).  Default
scenario: the embedded one with the given --set overrides.  Target (issue
12): >= 5,000,000 run-samples/s with 2 workers at N = 1000 (1000 runs of
40 s in <= 8 s), peak memory <= 1 GB.  The machine is shared: the CPU time
and the load average are printed too.
"""

from __future__ import annotations

import argparse
import os
import resource
import sys
import time


def _cpu_seconds():
    own = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=1000)
    ap.add_argument("--duration", type=float, default=40.0)
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--chunk", type=int, default=None, help="runs per batch (default: montecarlo's)")
    ap.add_argument(
        "--log-every", type=int, default=0, help="keep every n-th log row (default 0: none, as auv-track montecarlo)"
    )
    ap.add_argument("--single-duration", type=float, default=4.0, help="duration of the single-run reference")
    ap.add_argument("--set", dest="overrides", action="append", default=[])
    args = ap.parse_args(argv)

    from auv_mujoco.engine.simulation import simulate
    from auv_mujoco.schema.scenario import load_scenario
    from auv_mujoco.studies import montecarlo

    overrides = list(args.overrides) + [f"simulation.duration={args.duration}"]
    scenario = load_scenario(None, overrides)
    n_samples = scenario.simulation.n_steps + 1
    print(f"scenario: embedded default, --set {overrides}")

    single = load_scenario(None, list(args.overrides) + [f"simulation.duration={args.single_duration}"])
    t0 = time.perf_counter()
    c0 = time.process_time()
    simulate(single.with_overrides(["simulation.duration=0.01"]))  # compile / load the cache
    t0 = time.perf_counter()
    c0 = time.process_time()
    res = simulate(single)
    wall = time.perf_counter() - t0
    cpu = time.process_time() - c0
    print(
        f"single run (compiled kernel): {res.samples} samples in {wall:.2f} s = {res.samples / wall:,.0f} samples/s"
        f" ({res.samples / cpu:,.0f} per CPU-second; completed: {res.completed})"
    )

    cpu0 = _cpu_seconds()
    t0 = time.perf_counter()
    study = montecarlo.run_montecarlo(
        scenario, args.runs, workers=args.workers, chunk_size=args.chunk, log_every=args.log_every or None
    )
    wall = time.perf_counter() - t0
    cpu = _cpu_seconds() - cpu0
    rs = args.runs * n_samples
    done = sum(s["samples"] for s in study.summaries)
    completed = sum(s["completed"] for s in study.summaries)
    print(
        f"batch: {args.runs} runs x {n_samples} samples in {wall:.1f} s = {rs / wall:,.0f} run-samples/s "
        f"(chunks of {study.chunk_size}, {args.workers} worker(s); {completed} runs completed, "
        f"{done:,} samples actually logged)"
    )
    print(
        f"CPU time (this process + workers): {cpu:.1f} s = {rs / cpu:,.0f} run-samples per CPU-second; "
        f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs (other jobs share them)"
    )
    self_kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    child_kb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    print(f"peak RSS: this process {self_kb / 1024:.0f} MB, largest worker {child_kb / 1024:.0f} MB")
    print(
        f"target: >= 5,000,000 run-samples/s -> {'met' if rs / wall >= 5e6 else 'NOT met'}; "
        f"peak <= 1 GB -> {'met' if max(self_kb, child_kb) <= 1024**2 else 'NOT met'}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
