"""Speed of the MuJoCo plant: closed loop on the paper scenario, and the plant alone.

    .venv/bin/python benchmarks/bench_mujoco.py [--duration 40]

Prints control samples per second by CPU time of this process (one core;
the machine may be shared, so wall time is printed too) for:

* the closed loop (controller, trigger, saturation, plant, log) on the
  MuJoCo plant and on the analytic plant, with the compiled engine (the
  loop compiled, mj_step called from it, the hydrodynamics a compiled
  MuJoCo callback) and the Python engine;
* the plants alone (``advance`` with held torques), which separates the
  plant's cost from the controller's;
* MuJoCo's RK4 ``mj_step`` with no callback (the floor of this scheme).
"""

from __future__ import annotations

import argparse
import time

import mujoco


def rate(fn, n):
    w0, c0 = time.perf_counter(), time.process_time()
    fn()
    w, c = time.perf_counter() - w0, time.process_time() - c0
    return n / c, n / w


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--duration", type=float, default=40.0, help="simulated seconds of the closed loop")
    args = ap.parse_args()

    from auv_mujoco.components.plants.mujoco_plant import MujocoPlant, load_model
    from auv_mujoco.components.plants.ode import AnalyticPlant
    from auv_mujoco.engine.simulation import simulate
    from auv_mujoco.schema.scenario import load_scenario

    sc = load_scenario("paper", [("simulation.duration", args.duration)])
    n = sc.simulation.n_steps + 1
    rows = []
    for name in ("mujoco", "ode"):
        for engine in ("compiled", "python"):
            s = sc.with_overrides([("plant.name", name)])
            simulate(s.with_overrides([("simulation.duration", 0.01)]), engine=engine)  # compile / load the cache
            box = {}
            cpu, wall = rate(lambda: box.setdefault("r", simulate(s, engine=engine)), n)
            status = "completed" if box["r"].completed else f"FAILED at {box['r'].failure['time']} s"
            rows.append((f"closed loop, {name} plant, {engine} ({status})", cpu, wall))
    steps = 20000
    delta = (0.1,) * 11
    for cls in (MujocoPlant, AnalyticPlant):
        plant = cls(sc)
        plant.reset(sc.initial.eta, (0.5, 0.0, 0.0, 0.0, 0.0))

        def go(plant=plant):
            for _ in range(steps):
                plant.advance((20.0, 0.5, 0.5), delta)

        cpu, wall = rate(go, steps)
        rows.append((f"plant alone, {cls.__name__}.advance", cpu, wall))
    model = load_model(sc)
    data = mujoco.MjData(model)

    def bare():
        for _ in range(steps):
            mujoco.mj_step(model, data)

    cpu, wall = rate(bare, steps)
    rows.append(("mj_step (RK4) without callback", cpu, wall))

    print(f"{'':54s} {'samples/s (CPU)':>16s} {'samples/s (wall)':>17s} {'us/sample (CPU)':>16s}")
    for label, cpu, wall in rows:
        print(f"{label:54s} {cpu:16,.0f} {wall:17,.0f} {1e6 / cpu:16.1f}")
    import os

    print(f"\nload average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs (other jobs share them)")
    print("target (issue 12): closed loop on MuJoCo >= 60,000 samples/s (compiled engine)")


if __name__ == "__main__":
    main()
