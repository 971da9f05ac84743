#!/usr/bin/env python
"""Speed of a compiled plugin against a built-in: control samples per second.

Issue 27's target: a third party's controller that brings a numba kernel
runs at >= 0.8x the samples/s of a built-in with similar arithmetic.  Two
comparisons, each the best of ``--repeat`` runs of the 40 s paper scenario
(40001 samples), loop time in CPU seconds of this process:

* **the paper's own kernel as a plugin**: the built-in loop
  (``auv_mujoco.engine.kernel`` as it is) against the same kernels through a
  generated loop (``loops.generated_module``), the path every plugin
  takes.  The arithmetic is identical, so the ratio is the price of the
  plugin path itself (target >= 0.8; expected ~1.0: the same machine code);
* **the example plugin** (``examples/pid_plugin``): its compiled kernel
  against its plain-Python implementation on the Python loop (what a plugin
  without a kernel gets).

This is a benchmark that prints figures, not a test.

    .venv/bin/python benchmarks/bench_plugin.py
    .venv/bin/python benchmarks/bench_plugin.py --repeat 5 --duration 80
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def best_cpu(fn, repeat):
    fn()  # compile, or load the cache
    best = None
    for _ in range(max(1, repeat)):
        start = time.process_time()
        out = fn()
        cpu = time.process_time() - start
        best = cpu if best is None else min(best, cpu)
    return best, out


def paper_through_the_plugin_path(scenario):
    """One run with the built-in components, on a loop generated for their kernels as for a plugin's."""
    from auv_mujoco.components.plants.ode import AnalyticPlant
    from auv_mujoco.engine import driver, loops, simulation

    controller, trigger = simulation.loop_components(scenario)
    chosen = simulation.compiled_loop(scenario, AnalyticPlant, controller, trigger)
    module = loops.generated_module(chosen.controller, chosen.trigger, controller.DIAGNOSTICS, chosen.plant)
    assert module is not loops.builtin_loop
    return driver.run_single(chosen, scenario, module, controller)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=float, default=40.0, help="simulation.duration (s), default 40")
    parser.add_argument("--repeat", type=int, default=3, help="timed runs; the best is reported (default 3)")
    args = parser.parse_args(argv)

    sys.path.insert(0, str(ROOT / "examples" / "pid_plugin"))
    from auv_pid_los import CompiledPidLosController, PidLosController

    from auv_mujoco.engine.simulation import simulate
    from auv_mujoco.schema.scenario import load_scenario

    paper = load_scenario("paper", [("simulation.duration", args.duration)])
    samples = paper.simulation.n_steps + 1
    print(f"load average {os.getloadavg()[0]:.2f}; {samples} samples per run; best of {args.repeat}")

    # interleaved, each the best of its repeats: the machine's state drifts (frequency, neighbours)
    builtin = plugin = None
    for _ in range(max(1, args.repeat)):
        t, a = best_cpu(lambda: simulate(paper), 1)
        u, b = best_cpu(lambda: paper_through_the_plugin_path(paper), 1)
        builtin, plugin = min(t, builtin or t), min(u, plugin or u)
    assert (a.log == b.log).all(), "the generated loop must compute the built-in's numbers"
    print(f"paper controller, built-in loop      {samples / builtin:12,.0f} samples/s")
    print(f"paper controller, plugin path        {samples / plugin:12,.0f} samples/s   ratio {builtin / plugin:.3f}")

    pid = paper.with_overrides([("trigger.name", "periodic")])
    params = CompiledPidLosController.Params()
    compiled, _ = best_cpu(lambda: simulate(pid, controller=CompiledPidLosController(params, pid)), args.repeat)
    plain, _ = best_cpu(lambda: simulate(pid, controller=PidLosController(params, pid)), 1)
    print(f"PID plugin, compiled kernel          {samples / compiled:12,.0f} samples/s")
    print(f"PID plugin, plain Python             {samples / plain:12,.0f} samples/s   ({plain / compiled:.0f}x slower)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
