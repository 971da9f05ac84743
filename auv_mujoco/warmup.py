"""Compile every cached block once: ``python -m auv_mujoco.warmup``.

numba compiles a block at its first call and caches it (``auv_mujoco.core.jit``).
An install step (or CI, before the tests) runs this so that the first
``auv-track`` command and every test find the cache filled: tiny runs of
both engines on both plants, a batch of two and a planned capture.
"""

from __future__ import annotations

import sys
import time


def main() -> int:
    from .core import jit
    from .engine.batch import RunSet, simulate_batch
    from .engine.simulation import simulate
    from .schema.scenario import load_scenario

    start = time.perf_counter()
    short = ["simulation.duration=0.01"]
    for plant in ("ode", "mujoco"):
        scenario = load_scenario(None, short + [f"plant.name={plant}"])
        for engine in ("compiled", "python"):
            simulate(scenario, engine=engine)
    scenario = load_scenario(None, ["simulation.duration=0.3"])  # > one window: full and partial ones
    simulate_batch(scenario, RunSet.nominal(scenario, 2), log_every=1)
    # the planned capture (the default's, where the controller alone is late): its planner, its first plan and
    # a re-solve, and its flight on the compiled loop; else every process that first engages it compiles them
    simulate(load_scenario(None, ["simulation.duration=0.3", 'capture.mode="planned"', 'capture.engage="always"']))
    print(f"compiled blocks cached in {jit.CACHE} ({time.perf_counter() - start:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
