"""REMUS 100's tracking targets (issue 29): the scenario on N envelope starts, both plants, with and without
a 0.3 m/s current.  Per cell: stops, mean distance to p_h (over the run, after T_c, and after --settled
seconds: the capture of an envelope start is over by then, so it is the tracking itself), and the share of
the samples after T_c with the rudder or the stern-plane command at its limit (the fins' actual command,
``actuator_command``, not the controller's saturated flag).

Targets: mean distance <= 0.1 m, fins at their limits in <= 10 % of the samples after T_c, no stop.
The starts are montecarlo's draws with REMUS's envelope: position +- 1 m, yaw +- 0.3 rad, pitch +- 0.05
rad (the robustness study's ball of 2 m and +- 0.3 rad, a little tighter in position).

    nice -n 10 .venv/bin/python benchmarks/remus_targets.py [--scenario FILE] [--starts 100] [--first 0] [--plants ode,mujoco]
"""

from __future__ import annotations

import argparse
import math
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from auv_mujoco.engine.simulation import simulate
from auv_mujoco.schema.scenario import load_scenario
from auv_mujoco.studies import montecarlo as mc

DRAWS = mc.DrawRanges(position=1.0, yaw=0.3, pitch=0.05)
CURRENTS = {
    "none": [("current.speed", 0.0)],
    "0.3 m/s east": [("current.speed", 0.3), ("current.direction", math.pi / 2)],
}


def one(job):
    source, overrides, k, seed, settled = job
    scenario = load_scenario(source, overrides)
    runs = mc.draw_runs(scenario, 1, DRAWS, seed, start=k)
    res = simulate(runs.member_scenario(scenario, 0))
    s = res.summary()
    after = res.time >= res.Tc - 1e-12
    cmd = res["actuator_command"][after]
    limit = scenario.actuators.fin_limit
    at = (np.abs(cmd[:, :2]) >= limit - 1e-9).mean(axis=0) if cmd.size else [math.nan, math.nan]
    d = s["distance_to_reference"]
    late = res.time >= settled - 1e-12
    settled_mean = float(np.linalg.norm(res["eta"][late, :3] - res["reference"][late], axis=1).mean())
    return s["completed"], d["mean"], d["mean_after_tc"], float(at[0]), float(at[1]), settled_mean


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--scenario", default="remus100-tracking")
    ap.add_argument("--starts", type=int, default=100)
    ap.add_argument("--plants", default="ode,mujoco")
    ap.add_argument("--mujoco-starts", type=int, default=None, help="fewer starts on MuJoCo (its loop is Python)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--first", type=int, default=0, help="the index of the first start (held-out sets)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--set", dest="overrides", action="append", default=[])
    ap.add_argument("--settled", type=float, default=30.0, help="s: the last column's mean starts here")
    args = ap.parse_args()
    print(f"scenario {args.scenario} {' '.join(args.overrides)}; draws {DRAWS}")
    print(
        "| plant | current | starts | stops | mean distance (m) | after T_c (m) | rudder at limit | stern at limit "
        f"| after {args.settled:g} s (m) |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    with ProcessPoolExecutor(args.workers) as pool:
        for plant in args.plants.split(","):
            n = args.mujoco_starts if (plant == "mujoco" and args.mujoco_starts) else args.starts
            for cname, cur in CURRENTS.items():
                overrides = list(args.overrides) + cur + [("plant.name", plant)]
                ks = range(args.first, args.first + n)
                jobs = [(args.scenario, overrides, k, args.seed, args.settled) for k in ks]
                rows = list(pool.map(one, jobs))
                ok = [r for r in rows if r[0]]
                mean = lambda i: float(np.mean([r[i] for r in ok])) if ok else math.nan  # noqa: E731
                print(
                    f"| {plant} | {cname} | {n} | {n - len(ok)} | {mean(1):.3f} | {mean(2):.3f} | "
                    f"{mean(3):.1%} | {mean(4):.1%} | {mean(5):.3f} |",
                    flush=True,
                )


if __name__ == "__main__":
    main()
