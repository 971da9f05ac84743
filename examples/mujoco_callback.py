"""Run the paper's closed loop inside your own MuJoCo loop.

    .venv/bin/python examples/mujoco_callback.py             # headless, 10 s
    .venv/bin/python examples/mujoco_callback.py --viewer    # interactive viewer (needs a screen)

The event-triggered, saturated H-infinity controller is installed as
MuJoCo's control callback (``auv_mujoco.engine.mjcb``): it samples the state every
``simulation.dt``, holds the applied torques in ``data.ctrl`` between
samples, and applies the hydrodynamic forces at every RK4 stage, so any loop
that calls ``mujoco.mj_step`` runs the same closed loop as
``auv-track run --plant mujoco``.
"""

from __future__ import annotations

import argparse
import math
import time

import mujoco

from auv_mujoco.components.plants.mujoco_plant import load_model
from auv_mujoco.engine import mjcb
from auv_mujoco.schema.scenario import load_scenario


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenario", default="paper", help="scenario TOML or embedded name")
    ap.add_argument("--duration", type=float, default=10.0, help="simulated seconds")
    ap.add_argument("--viewer", action="store_true", help="open mujoco.viewer (needs a display)")
    args = ap.parse_args()

    scenario = load_scenario(args.scenario)
    model = load_model(scenario)  # scene.xml, timestep and ranges from the scenario
    data = mjcb.initial_data(scenario, model)  # the scenario's [initial] state
    steps = int(round(args.duration / model.opt.timestep))

    with mjcb.ControlCallback(scenario, model, data) as control:
        if args.viewer:
            from mujoco import viewer as mujoco_viewer  # only here: it needs a display

            with mujoco_viewer.launch_passive(model, data) as viewer:
                for _ in range(steps):
                    if not viewer.is_running():
                        break
                    start = time.perf_counter()
                    mujoco.mj_step(model, data)
                    viewer.sync()
                    time.sleep(max(0.0, model.opt.timestep - (time.perf_counter() - start)))
        else:
            for _ in range(steps):
                mujoco.mj_step(model, data)

    if control.failure:
        print(f"control stopped at t = {control.failure['time']:.3f} s: {control.failure['reason']}")
    t, eta, nu, held, applied, fired = control.log[-1]
    ref = scenario.reference.sample(t).p
    distance = math.dist(eta[:3], ref)
    events = [sum(row[5][i] for row in control.log) for i in range(3)]
    print(
        f"t = {t:.3f} s: position {tuple(round(x, 3) for x in eta[:3])} m (NED), "
        f"reference {tuple(round(x, 3) for x in ref)} m, distance {distance:.3f} m"
    )
    print(
        f"{len(control.log)} samples, trigger events (u, q, r) = {tuple(int(e) for e in events)}, "
        f"last applied torques {tuple(round(x, 2) for x in applied)}"
    )


if __name__ == "__main__":
    main()
