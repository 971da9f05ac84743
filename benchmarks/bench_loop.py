#!/usr/bin/env python
"""Speed of one closed-loop run: control samples per second, per engine, and start-up time.

Targets (issue 12), on the 2-core machine: the compiled engine >= 500,000
samples/s warm (the 40 s paper run, 40001 samples, in <= 0.1 s of loop
time); the first ``auv-track run`` after install (numba compiling into an
empty cache) <= 20 s, later ones <= 1.5 s for the whole command; the Python
engine no slower than the loop it replaced (~20,000 samples/s, idle
machine).  This is a benchmark that prints figures, not a test.

    .venv/bin/python benchmarks/bench_loop.py                 # both engines, 40 s paper run
    .venv/bin/python benchmarks/bench_loop.py --cold          # + cold / warm start of `auv-track run`
    .venv/bin/python benchmarks/bench_loop.py --engine compiled --repeat 5

Loop time is CPU time of this process (``time.process_time``): the machine
is shared, and wall time under contention measures the neighbours; the load
average is printed.  For a figure that does not depend on the load, count
instructions: ``valgrind --tool=callgrind --callgrind-out-file=/dev/null
.venv/bin/python benchmarks/bench_loop.py --engine compiled --repeat 1``
(the count of the warm run is the total minus that of ``--duration 0.001``).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time

TARGETS = {"compiled": 500_000.0, "python": 20_000.0}


def load(args):
    from auv_mujoco.schema.scenario import load_scenario

    overrides = list(args.overrides)
    if args.duration is not None:
        overrides.append(f"simulation.duration={args.duration}")
    return load_scenario(args.scenario, overrides)


def timed(scenario, engine, repeat):
    from auv_mujoco.engine.simulation import simulate

    simulate(scenario.with_overrides(["simulation.duration=0.01"]), engine=engine)  # compile / load the cache
    best = res = None
    for _ in range(max(1, repeat)):
        start = time.process_time()
        res = simulate(scenario, engine=engine)
        cpu = time.process_time() - start
        best = cpu if best is None else min(best, cpu)
    return best, res


def command_time(cache_dir, out_dir):
    """Wall time of one whole `auv-track run` (a new process) with numba's cache in ``cache_dir``."""
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    start = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-m", "auv_mujoco.cli", "run", "--no-progress", "--out", out_dir],
        env=env,
        capture_output=True,
        text=True,
    )
    wall = time.perf_counter() - start
    if proc.returncode not in (0, 3):
        raise RuntimeError(proc.stderr)
    return wall


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", default=None, help="scenario file or embedded name (default: paper)")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="SECTION.KEY=VALUE")
    parser.add_argument("--duration", type=float, default=None, help="override simulation.duration (s)")
    parser.add_argument("--engine", choices=("compiled", "python", "both"), default="both")
    parser.add_argument("--repeat", type=int, default=3, help="timed runs; the best is reported (default 3)")
    parser.add_argument(
        "--cold",
        action="store_true",
        help="also time `auv-track run` with an empty numba cache, then again with it filled",
    )
    args = parser.parse_args(argv)

    from auv_mujoco.base.errors import ScenarioError

    try:
        scenario = load(args)
    except ScenarioError as err:
        print(f"bench_loop: bad input: {err}", file=sys.stderr)
        return 2
    sim = scenario.simulation
    print(
        f"scenario {scenario.source}  duration {sim.duration:g} s  dt {sim.dt:g} s  substeps {sim.substeps}  "
        f"plant {scenario.plant.name}  python {sys.version.split()[0]}"
    )
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs (other jobs share them)")
    engines = ("compiled", "python") if args.engine == "both" else (args.engine,)
    for engine in engines:
        cpu, res = timed(scenario, engine, args.repeat)
        rate = res.samples / cpu
        status = "completed" if res.completed else f"FAILED at t = {res.failure['time']:.3f} s"
        print(
            f"{engine:9s} ({res.extra['engine']} ran): {status}, {res.samples} samples in {cpu:.3f} s CPU "
            f"(best of {args.repeat}) = {rate:,.0f} samples/s ({1e6 / rate:.2f} us/sample; "
            f"target >= {TARGETS[engine]:,.0f}/s: {'met' if rate >= TARGETS[engine] else 'NOT met'})"
        )
    if args.cold:
        with tempfile.TemporaryDirectory() as tmp:
            cache, out = os.path.join(tmp, "numba-cache"), os.path.join(tmp, "run")
            cold = command_time(cache, out)
            warm = [command_time(cache, out) for _ in range(2)]
        print(
            f"`auv-track run` (40 s paper run, whole command, wall): first with an empty numba cache {cold:.1f} s "
            f"(target <= 20 s: {'met' if cold <= 20 else 'NOT met'}); later {min(warm):.2f} s "
            f"(target <= 1.5 s: {'met' if min(warm) <= 1.5 else 'NOT met'})"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
