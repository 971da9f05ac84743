"""Compile every cached block once: ``python -m auv_mujoco.warmup [--without remus100]``.

numba compiles a block at its first call and caches it (``auv_mujoco.core.jit``).
An install step (or CI, before the tests) runs this so that the first
``auv-track`` command and every test find the cache filled: tiny runs of
both engines on both plants, REMUS 100 on both, a batch of two and a planned capture.
``--without remus100`` leaves REMUS 100's out, for a session that never flies
it (CI's test subset on the minimum versions).
"""

from __future__ import annotations

import argparse
import sys
import time


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m auv_mujoco.warmup", description="compile every cached block once")
    ap.add_argument("--without", action="append", default=[], choices=["remus100"], help="a vehicle left out")
    args = ap.parse_args(argv)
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
        if "remus100" not in args.without:  # REMUS 100's plant is another compiled loop: ~14 s of compile
            simulate(load_scenario("remus100-tracking", short + [f"plant.name={plant}"]))
    scenario = load_scenario(None, ["simulation.duration=0.3"])  # > one window: full and partial ones
    simulate_batch(scenario, RunSet.nominal(scenario, 2), log_every=1)
    # the planned capture (the default's, where the controller alone is late): its planner, its first plan and
    # a re-solve, and its flight on the compiled loop; else every process that first engages it compiles them
    for plant in ("ode", "mujoco"):  # MuJoCo's flight is a chunk of its own (kernel.mujoco_flight_chunk)
        simulate(load_scenario(None, ["simulation.duration=0.3", 'capture.mode="planned"', 'capture.engage="always"',
                                      f"plant.name={plant}"]))  # fmt: skip
    print(f"compiled blocks cached in {jit.CACHE} ({time.perf_counter() - start:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
