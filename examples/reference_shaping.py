"""Prototype a guidance change around the controller, and judge it paired on the envelope's starts.

    python examples/reference_shaping.py --runs 100                 # the first 100 starts of the tier
    python examples/reference_shaping.py --runs 100 --speed 3 --min-time 1

The change tried here is a *joining reference*: instead of p_h the
controller is handed

    r(t) = p_h(t) + e_perp(0) b(t / T),   b(x) = 1 - (10 x^3 - 15 x^4 + 6 x^5)  (b = 0 for x >= 1)

with e_perp(0) the start's offset from p_h(0) across the path's tangent
(``--along`` takes the whole offset) and T = max(--min-time, 1.875
|e_perp(0)| / --speed) (1.875 / T is the peak of |b'|, so the offset moves
at no more than --speed).  r starts at the vehicle and joins p_h at T with
its velocity and acceleration, a smooth capture.  The wrapper runs through
the Python loop (``simulate(..., engine="python")``), which drives any
object with the controller interface; the run's log and summary still
measure the distance to p_h, not to r.

Each start is run twice, with the scenario's own controller (the compiled
loop) and with the wrapper, and the script prints the paired comparison of
the distance settling times.  Measured on the first 100 starts of
``auv-track acceptance``'s Monte-Carlo tier (docs/diagnosis.md, limit 2):
the joining reference is slower, because the controller pursues r as it
pursues p_h, so the shaped offset adds a lag to the same pursuit.
"""

from __future__ import annotations

import argparse
import math
import statistics

from auv_mujoco.core.reference import ReferenceSample
from auv_mujoco.engine.simulation import make_controller, simulate
from auv_mujoco.schema.scenario import load_scenario
from auv_mujoco.studies import acceptance as acc
from auv_mujoco.studies import montecarlo as mc


def join_weight(x: float) -> tuple[float, float, float]:
    """b(x), b'(x), b''(x) of the quintic that falls from 1 to 0 on [0, 1] with zero slope and curvature at both ends."""
    if x >= 1.0:
        return 0.0, 0.0, 0.0
    s = x * x * x * (10.0 + x * (-15.0 + 6.0 * x))
    ds = 30.0 * x * x * (1.0 - x) ** 2
    dds = 60.0 * x * (1.0 - x) * (1.0 - 2.0 * x)
    return 1.0 - s, -ds, -dds


class JoiningReference:
    """The scenario's controller, handed r(t) instead of p_h(t) (see the module docstring)."""

    def __init__(self, inner, speed: float, min_time: float, along: bool = False):
        self.inner, self.speed, self.min_time, self.along = inner, speed, min_time, along
        self.DIAGNOSTICS = inner.DIAGNOSTICS
        self.offset: tuple[float, float, float] | None = None
        self.duration = 0.0

    def reset(self):
        self.inner.reset()
        self.offset = None

    def shaped(self, t, eta, ref) -> ReferenceSample:
        if self.offset is None:  # the first sample fixes the offset to be closed and its duration
            e = [eta[i] - ref.p[i] for i in range(3)]
            norm = math.sqrt(sum(d * d for d in ref.dp))
            tangent = [d / norm for d in ref.dp]
            s = sum(e[i] * tangent[i] for i in range(3))
            offset = e if self.along else [e[i] - s * tangent[i] for i in range(3)]
            self.offset = (offset[0], offset[1], offset[2])
            size = math.sqrt(sum(d * d for d in offset))
            self.duration = max(self.min_time, 1.875 * size / self.speed)
        T = self.duration
        b, db, ddb = join_weight(t / T) if T > 0 else (0.0, 0.0, 0.0)
        o = self.offset
        return ReferenceSample(
            tuple(ref.p[i] + o[i] * b for i in range(3)),
            tuple(ref.dp[i] + o[i] * db / T if T > 0 else ref.dp[i] for i in range(3)),
            tuple(ref.ddp[i] + o[i] * ddb / T**2 if T > 0 else ref.ddp[i] for i in range(3)),
        )

    def compute(self, t, eta, nu, reference, saturated):
        return self.inner.compute(t, eta, nu, self.shaped(t, eta, reference), saturated)


def settling(results) -> float:
    value = results.summary()["distance_to_reference"]["settling_time"]
    return math.inf if value is None or not results.completed else float(value)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--runs", type=int, default=20, help="the first RUNS starts of the tier (default 20)")
    p.add_argument("--seed", type=int, default=2026, help="the tier's seed (default 2026, as auv-track acceptance)")
    p.add_argument("--speed", type=float, default=1.5, help="m/s: the shaped offset's peak speed (default 1.5)")
    p.add_argument("--min-time", type=float, default=2.0, help="s: the shortest joining time T (default 2)")
    p.add_argument("--along", action="store_true", help="shape the whole offset, along-track part included")
    p.add_argument("--duration", type=float, default=acc.ENVELOPE_DURATION, help="s per run (default 20, the tier's)")
    args = p.parse_args(argv)
    if not args.speed > 0 or not args.min_time >= 0:
        p.error(f"--speed must be > 0 and --min-time >= 0 (got {args.speed}, {args.min_time})")
    scenario = load_scenario("paper", list(acc.ENVELOPE_OVERRIDES) + [("simulation.duration", args.duration)])
    ranges = mc.parse_draws([f"{k}={v!r}" for k, v in acc.ENVELOPE_DRAWS.items()])
    runs = mc.draw_runs(scenario, args.runs, ranges, args.seed)
    base, shaped = [], []
    for i in range(runs.n):
        member = runs.member_scenario(scenario, i)
        base.append(settling(simulate(member)))
        wrapper = JoiningReference(make_controller(member), args.speed, args.min_time, args.along)
        shaped.append(settling(simulate(member, controller=wrapper, engine="python")))
        print(f"start {i}: distance settling {base[-1]:.3f} s -> {shaped[-1]:.3f} s", flush=True)
    band = 2 * scenario.controller.params.Tc
    print(f"starts: {runs.n} (seed {args.seed}); joining reference: speed {args.speed} m/s, T >= {args.min_time} s")
    for name, values in (("default", base), ("joining", shaped)):
        print(
            f"{name}: median settling {statistics.median(values):.2f} s; on p_h from {band:g} s on: "
            f"{sum(v <= band for v in values)} of {runs.n}"
        )
    faster = sum(s < b for b, s in zip(base, shaped))
    print(f"paired: faster on {faster}, slower on {sum(s > b for b, s in zip(base, shaped))} of {runs.n}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
