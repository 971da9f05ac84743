"""How much of REMUS 100's capture a guidance change can still win (issue 29): per envelope start, REMUS's own
mean |e| (e = rho - R_h, the distance to the helix's circle) beside an estimate of the least a guidance could
make of it, the run's forced part plus the relaxed vehicle's best path after it.

The forced part: a start inside the turn with its course out of it (gamma > 0) drifts outward until the course
comes round; the controller holds full rudder into the turn from t = 0 until then, which is all the yaw a
guidance can ask for. Its integral of |e| up to the first sample where the rudder leaves its limit or gamma
reaches 0 is taken as flown (none for a start whose rudder is not at its limit at t = 0). From the state there,
the relaxed vehicle of ``remus_trajectory_bound.py`` (curvature <= 1 / r_min at 1.5 m/s) flies its best path
found by the direct optimisation over the rest of the run. The estimate is neither a bound nor REMUS's optimum:
REMUS turns tighter than the relaxed vehicle for a few seconds (docs/remus100.md), so after the forced part it
can beat the estimate, and the forced part itself might go otherwise at another speed. Where the estimate is
above REMUS's own run, REMUS's return was already as good as the relaxed vehicle's.

    nice -n 10 .venv/bin/python benchmarks/remus_capture_headroom.py [--starts 40] [--set KEY=VALUE ...]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

# benchmarks/ is on sys.path when this runs as a script
import remus_capture_bound as cb
import remus_trajectory_bound as tb
from remus_capture_compare import SPEED, remus_run
from remus_turn_limit import steady_turn

from auv_mujoco.schema.scenario import load_scenario


def forced_end(t, gamma, rudder, limit):
    """The index where the forced drift ends: the first sample with the rudder off its limit or gamma <= 0."""
    j = 0
    while j < len(t) - 1 and abs(rudder[j]) >= limit - 1e-9 and gamma[j] > 0.0:
        j += 1
    return j


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="remus100-tracking")
    ap.add_argument("--starts", type=int, default=40)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--set", dest="overrides", action="append", default=[])
    args = ap.parse_args()
    sc = load_scenario(args.scenario, [*args.overrides, ("current.speed", 0.0), ("plant.name", "ode")])
    starts, _, centre, radius = tb.envelope_starts(sc, args.starts, args.seed)
    rpm = cb.BANDS[0][2]
    _, _, steady = steady_turn(args.scenario, "ode", rpm)
    r_min = steady / max(1.0, cb.transient_curvature_ratio(args.scenario, "ode", rpm))
    duration = sc.simulation.duration
    limit = sc.actuators.fin_limit
    t0 = time.process_time()
    print(f"scenario {args.scenario} {' '.join(args.overrides)}; r_min {r_min:.2f} m")
    print("| start | forced until (s) | e, gamma there (m, rad) | REMUS mean abs(e) (m) | forced + best after (m) |")
    print("|---|---|---|---|---|")
    own, estimate, forced_share = [], [], []
    for k in range(args.starts):
        t, e, gamma, _, _, res = remus_run(sc, k, args.seed, centre, radius)
        j = forced_end(t, gamma, res["actuator_command"][:, 0], limit)
        forced = float(np.trapezoid(np.abs(e[: j + 1]), t[: j + 1])) if j > 0 else 0.0
        _, cost = tb.direct(float(e[j]), float(gamma[j]), radius, r_min, SPEED * (duration - t[j]))
        est = (forced + cost / SPEED) / duration
        mine = float(np.trapezoid(np.abs(e), t)) / duration
        own.append(mine)
        estimate.append(est)
        forced_share.append(j > 0 and gamma[j] <= 0.0)
        print(f"| {k} | {t[j]:.1f} | {e[j]:+.2f}, {gamma[j]:+.3f} | {mine:.4f} | {est:.4f} |", flush=True)
    own, estimate, drift = np.array(own), np.array(estimate), np.array(forced_share)
    print(
        f"\n{args.starts} starts: REMUS's mean abs(e) {own.mean():.4f} m; forced + best after {estimate.mean():.4f} m; "
        f"the lesser of the two per start {np.minimum(own, estimate).mean():.4f} m. "
        f"{int(drift.sum())} starts drift outward at full rudder until the course comes round, "
        f"{own[drift].sum() / own.sum():.0%} of REMUS's sum; {time.process_time() - t0:.0f} s CPU"
    )


if __name__ == "__main__":
    main()
