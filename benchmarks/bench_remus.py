#!/usr/bin/env python
"""Speed of REMUS 100 runs: closed loop and open loop, analytic and MuJoCo plants.

Target (issue 13): a REMUS single run >= 20,000 samples/s on the analytic plant.
Prints figures (a benchmark, not a test); process CPU time, best of --repeat,
after one warm-up run (numba's compiled code is loaded from its cache there).

    .venv/bin/python benchmarks/bench_remus.py            # models/remus100-tracking.toml, both plants
    .venv/bin/python benchmarks/bench_remus.py --repeat 5
"""

from __future__ import annotations

import argparse
import os
import time

TARGET = 20_000.0


def cpu(fn, repeat):
    best = float("inf")
    out = None
    for _ in range(repeat):
        t0 = time.process_time()
        out = fn()
        best = min(best, time.process_time() - t0)
    return best, out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()

    import numpy as np

    from auv_mujoco.engine.simulation import simulate
    from auv_mujoco.schema.scenario import load_scenario
    from auv_mujoco.studies.openloop import Inputs, run_openloop

    print(f"load average: {os.getloadavg()[0]:.2f} (2 cores shared)")
    for plant, engine in (("ode", "compiled"), ("ode", "python"), ("mujoco", "python")):
        sc = load_scenario("remus100-tracking", [("plant.name", plant)])
        n = sc.simulation.n_steps + 1
        simulate(sc.with_overrides([("simulation.duration", 1.0)]), engine=engine)  # warm-up (numba cache, MuJoCo)
        t, res = cpu(lambda: simulate(sc, engine=engine), args.repeat)
        ran = res.extra.get("engine", engine)
        flag = ""
        if plant == "ode" and engine == "compiled":
            flag = "  (target >= 20,000: " + ("met)" if n / t >= TARGET else "NOT met)")
        print(
            f"closed loop, {plant:6s} {ran:8s}: {n} samples in {t:.3f} s CPU = {n / t:,.0f} samples/s"
            f"  ({'completed' if res.completed else 'failed'}){flag}"
        )
    for plant in ("ode", "mujoco"):
        sc = load_scenario("remus100-tracking", [("plant.name", plant)])
        steps = sc.simulation.n_steps
        u = np.array([[0.05, -0.05, 1200.0]] * 2)
        inputs = Inputs(t=np.array([0.0, steps * sc.simulation.dt]), u=u, steps=np.array([steps, 0]))
        run_openloop(sc, Inputs(t=np.array([0.0, 1.0]), u=u, steps=np.array([int(1 / sc.simulation.dt), 0])))
        t, res = cpu(lambda: run_openloop(sc, inputs), args.repeat)
        print(f"open loop,   {plant:6s}         : {steps} samples in {t:.3f} s CPU = {steps / t:,.0f} samples/s")


if __name__ == "__main__":
    main()
