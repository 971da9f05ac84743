"""How tight REMUS 100 can turn, against what its helix asks for in still water and in a current (issue 29).

1. The vehicle's own limit, measured on the plant in open loop: the rudder held at its limit (stern planes at 0)
   at several propeller speeds until the turn is steady; per speed the water speed U = |(u, v)|, the yaw rate r
   and the turning radius U / |r| over the last third of the run (no current: in a uniform current the
   water-relative motion is the same).
2. What the scenario's reference asks for: p_h sampled over one turn, its ground velocity V_g and acceleration
   a_g (central differences); in a current V_c the vehicle on p_h moves through the water at V_w = V_g - V_c
   (horizontal), so its water-relative path must bend with the curvature kappa_w = |V_w x a_g| / |V_w|^3
   (V_c constant). Where kappa_w exceeds 1 / R_min(|V_w|) (the measured radius at that water speed, linearly
   interpolated) no rudder angle holds p_h: the share of the turn where that happens is a lower bound on the
   time any controller keeps the rudder at its limit, and on that arc the vehicle must fall off p_h.

    nice -n 10 .venv/bin/python benchmarks/remus_turn_limit.py [--scenario remus100-tracking] [--plant ode]
        [--current 0.3] [--direction 1.5708]
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from auv_mujoco.schema.scenario import load_scenario
from auv_mujoco.studies.openloop import Inputs, run_openloop

RPMS = (600, 750, 896, 1100, 1300, 1525)
DURATION = 150.0  # s: the yaw and sway settle in a few tens of seconds (time constants of seconds)


def open_water(source, plant, rpm):
    """``source`` on ``plant`` in still water, level at 10 m depth, under way at 1.5 m/s, propeller at ``rpm``."""
    return load_scenario(
        source,
        [
            ("plant.name", plant),
            ("current.speed", 0.0),
            ("initial.eta", [0.0, 0.0, 10.0, 0.0, 0.0]),
            ("initial.nu", [1.5, 0.0, 0.0, 0.0, 0.0]),
            ("initial.actuators", [0.0, 0.0, float(rpm)]),
        ],
    )


def steady_turn(source, plant, rpm):
    """(U, r, R) of the steady full-rudder turn at ``rpm``, from the open-loop run on ``plant``."""
    sc = open_water(source, plant, rpm)
    dt = sc.simulation.dt
    rows = int(round(DURATION))  # one row a second, each held for 1 s
    per = int(round(1.0 / dt))
    limit = sc.actuators.fin_limit
    u = np.array([[limit, 0.0, float(rpm)]] * (rows + 1))
    steps = np.array([per] * rows + [0])
    out = run_openloop(sc, Inputs(t=np.arange(rows + 1) * 1.0, u=u, steps=steps))
    if out.failure:
        raise SystemExit(f"open-loop run at {rpm} rpm failed: {out.failure}")
    tr = out.trajectory[-rows // 3 :]
    speed = np.hypot(tr[:, 7], tr[:, 8])
    r = np.abs(tr[:, 12])
    return float(speed.mean()), float(r.mean()), float((speed / r).mean())


def required_curvature(sc, current, direction, samples=3600):
    """(|V_w|, kappa_w) along one turn of p_h in the horizontal plane, with the current (speed, direction)."""
    ref = sc.reference
    dp0 = np.asarray(ref.sample(0.0).dp, float)
    dpp = np.asarray(ref.sample(0.0).ddp, float)
    rate = np.linalg.norm(dpp[:2]) / max(np.linalg.norm(dp0[:2]), 1e-12)  # the turn's angular rate
    period = 2 * math.pi / rate
    t = np.linspace(0.0, period, samples, endpoint=False)
    vg = np.array([ref.sample(float(x)).dp[:2] for x in t])
    ag = np.array([ref.sample(float(x)).ddp[:2] for x in t])
    vc = current * np.array([math.cos(direction), math.sin(direction)])
    vw = vg - vc
    speed = np.linalg.norm(vw, axis=1)
    kappa = np.abs(vw[:, 0] * ag[:, 1] - vw[:, 1] * ag[:, 0]) / speed**3
    return speed, kappa


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="remus100-tracking")
    ap.add_argument("--plant", default="ode", choices=("ode", "mujoco"))
    ap.add_argument("--current", type=float, default=0.3, help="current speed (m/s)")
    ap.add_argument("--direction", type=float, default=math.pi / 2, help="toward (rad from north)")
    args = ap.parse_args()

    print(f"full-rudder steady turns on the {args.plant} plant ({args.scenario}, no current):")
    print("| rpm | water speed U (m/s) | yaw rate (rad/s) | radius U / r (m) |")
    print("|---|---|---|---|")
    turns = []
    for rpm in RPMS:
        U, r, R = steady_turn(args.scenario, args.plant, rpm)
        turns.append((U, R))
        print(f"| {rpm} | {U:.3f} | {r:.4f} | {R:.2f} |", flush=True)
    turns.sort()
    speeds, radii = np.array([a for a, _ in turns]), np.array([b for _, b in turns])

    sc = load_scenario(args.scenario)
    print(f"\nthe reference of {args.scenario} over one turn:")
    print(
        "| current | water speed on p_h (m/s) | tightest radius asked (m) | radius the rudder gives there (m) "
        "| share of the turn beyond full rudder | smallest R_asked / R_min (< 1: beyond) |"
    )
    print("|---|---|---|---|---|---|")
    for c in (0.0, args.current):
        speed, kappa = required_curvature(sc, c, args.direction)
        if speed.min() < speeds[0] or speed.max() > speeds[-1]:
            print(
                f"(water speeds {speed.min():.2f}-{speed.max():.2f} m/s leave the measured {speeds[0]:.2f}-"
                f"{speeds[-1]:.2f}: the radius is extrapolated flat)"
            )
        available = np.interp(speed, speeds, radii)
        beyond = kappa * available > 1.0
        worst = int(np.argmax(kappa * available))
        print(
            f"| {c:.2f} m/s | {speed.min():.2f}-{speed.max():.2f} | {1 / kappa.max():.1f} | "
            f"{available[worst]:.1f} | {beyond.mean():.1%} ({beyond.mean() * 360:.0f} deg) | "
            f"{float(np.min(1.0 / (kappa * available))):.2f} |"
        )


if __name__ == "__main__":
    main()
