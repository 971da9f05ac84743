#!/usr/bin/env python
"""Speed of the single-run closed loop: control samples per second.

Target (issue 2): >= 20,000 samples/s for the full 40 s paper run (analytic
plant, 40001 samples at 1 ms) on one core.  This is a benchmark that prints
figures, not a test.

    .venv/bin/python benchmarks/bench_loop.py                 # 40 s default scenario, breakdown
    .venv/bin/python benchmarks/bench_loop.py --preset repaired-v0   # + the first repair set (below)
    .venv/bin/python benchmarks/bench_loop.py --scenario my.toml --set controller.Tc=2
    .venv/bin/python benchmarks/bench_loop.py --profile 20    # + cProfile: the 20 costliest functions

What it reports:

1. the CPU time of ``simulate`` (best of ``--repeat``; process time, since the
   machine is shared and wall time then measures the neighbours) and samples/s;
2. a per-block breakdown without a profiler: every block is replayed alone
   on the inputs it saw in the run (the plant on the logged torques and
   Delta, the controller on the logged states and saturation flags, the
   trigger on the controller's outputs, the reference and the uncertainty
   stream on their own); "loop + logging" is what remains of the run's time
   (row tuple building, the preallocated log write, saturation, bookkeeping);
3. optionally a cProfile pass (its per-call overhead inflates call-heavy
   code, so its shares are indicative; the replay breakdown is not inflated).

``--preset none`` (default) runs the scenario as loaded (models/paper.toml
carries the repaired controller).  ``--preset repaired-v0`` first applies the
override set that completed the 40 s run before that default landed
(target-ahead LOS, 3 m lookahead, virtual-control limits, decaying release),
for runs of older scenario files.
"""

from __future__ import annotations

import argparse
import cProfile
import io
import pstats
import sys
import time

REPAIRED = (
    'controller.los_sign="target-ahead"',
    "controller.lookahead=3.0",
    "controller.rho_d=3.0",
    "controller.alpha_limits=[3,3,3]",
    'controller.release="decay"',
    'controller.bound_rate="transient"',
    'controller.bound_init="scaled"',
)
TARGET = 20_000.0
# CPU time of this process: the machine is shared, and wall time under contention measures the
# neighbours.  The wall time of the run is printed too.
_clock = time.process_time


def load(args):
    from auv_mujoco.scenario import load_scenario

    overrides = (list(REPAIRED) if args.preset == "repaired-v0" else []) + list(args.overrides)
    if args.duration is not None:
        overrides.append(f"simulation.duration={args.duration}")
    return load_scenario(args.scenario, overrides)


def timed_run(scenario):
    from auv_mujoco.simulation import simulate

    start, wall = _clock(), time.perf_counter()
    res = simulate(scenario)
    return _clock() - start, time.perf_counter() - wall, res


def replay_breakdown(scenario, res):
    """Seconds spent in each block, each replayed alone on the run's own inputs."""
    from auv_mujoco.controllers.base import ControlOutput  # noqa: F401  (documents the trigger input)
    from auv_mujoco.simulation import make_controller, make_plant, make_trigger
    from auv_mujoco.uncertainty import UncertaintyStream
    from auv_mujoco.xp import SCALAR

    n = res.samples
    t = [float(x) for x in res.time]
    eta = [tuple(float(v) for v in row) for row in res["eta"]]
    nu = [tuple(float(v) for v in row) for row in res["nu"]]
    applied = [tuple(float(v) for v in row) for row in res["applied"]]
    delta = [tuple(float(v) for v in row) for row in res["uncertainty"]]
    sat = [tuple(bool(v > 0.5) for v in row) for row in res["saturated"]]
    reference = scenario.reference
    out = {}

    start = _clock()
    refs = [reference.sample(SCALAR, tk) for tk in t]
    out["reference p_h(t)"] = _clock() - start

    ctrl = make_controller(scenario)
    ctrl.reset()
    outputs = []
    previous = (False, False, False)
    start = _clock()
    for k in range(n):
        outputs.append(ctrl.compute(t[k], eta[k], nu[k], refs[k], previous))
        previous = sat[k]
    out["controller (LOS ... H-inf law)"] = _clock() - start

    trig = make_trigger(scenario)
    trig.reset()
    start = _clock()
    for k in range(n):
        trig.update(k, t[k], outputs[k])
    out["trigger (48)-(51)"] = _clock() - start

    stream = UncertaintyStream(scenario.uncertainty.mode, scenario.uncertainty.delta, scenario.simulation.seed)
    start = _clock()
    for k in range(n):
        stream.draw(k)
    out["uncertainty Delta"] = _clock() - start

    plant = make_plant(scenario)
    plant.reset(scenario.initial.eta, scenario.initial.nu, 0.0)
    states = [plant.state]
    start = _clock()
    for k in range(n - 1):
        states.append(plant.advance(applied[k], delta[k]))
    out["plant RK4 (4)-(5)"] = _clock() - start

    # The loop itself with every block replaced by a stub that returns the recorded value:
    # what simulate() costs around the blocks (row building, log write, saturation, Delta draw,
    # p_h(t) sampling, which the stubs cannot skip).
    triggered = [trig_out for trig_out in _trigger_outputs(scenario, t, outputs)]
    loop = _loop_only(scenario, states, outputs, triggered, type(ctrl).DIAGNOSTICS)
    out["loop + logging (stubbed blocks)"] = loop - out["reference p_h(t)"] - out["uncertainty Delta"]
    return out


def _trigger_outputs(scenario, t, outputs):
    from auv_mujoco.simulation import make_trigger

    trig = make_trigger(scenario)
    trig.reset()
    return [tuple(tuple(x) for x in trig.update(k, t[k], outputs[k])) for k in range(len(outputs))]


def _loop_only(scenario, states, outputs, triggered, diagnostics):
    from auv_mujoco.simulation import simulate

    class StubPlant:
        def reset(self, eta, nu, t=0.0):
            self.k = 0
            return states[0]

        def advance(self, tau, delta):
            self.k += 1
            return states[self.k]

    class StubController:
        DIAGNOSTICS = diagnostics

        def reset(self):
            self.k = -1

        def compute(self, t, eta, nu, reference, saturated):
            self.k += 1
            return outputs[self.k]

    class StubTrigger:
        def reset(self):
            pass

        def update(self, k, t, output):
            return triggered[k]

    start = _clock()
    simulate(scenario, plant=StubPlant(), controller=StubController(), trigger=StubTrigger())
    return _clock() - start


def profile(scenario, top):
    from auv_mujoco.simulation import simulate

    prof = cProfile.Profile()
    prof.enable()
    simulate(scenario)
    prof.disable()
    buf = io.StringIO()
    stats = pstats.Stats(prof, stream=buf)
    stats.sort_stats("tottime").print_stats(top)
    return buf.getvalue()


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", default=None, help="scenario file or embedded name (default: paper)")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="SECTION.KEY=VALUE")
    parser.add_argument("--preset", choices=("none", "repaired-v0"), default="none",
                        help="controller overrides applied before --set (default: none)")
    parser.add_argument("--duration", type=float, default=None, help="override simulation.duration (s)")
    parser.add_argument("--repeat", type=int, default=2, help="timed runs; the best is reported (default 2)")
    parser.add_argument("--no-breakdown", action="store_true", help="skip the per-block replay")
    parser.add_argument("--profile", type=int, default=0, metavar="N", help="cProfile pass: print the N "
                        "functions with the most own time (0: none)")
    args = parser.parse_args(argv)

    from auv_mujoco.errors import ScenarioError

    try:
        scenario = load(args)
    except ScenarioError as err:
        print(f"bench_loop: bad input: {err}", file=sys.stderr)
        return 2
    sim = scenario.simulation
    print(f"scenario {scenario.source}  preset {args.preset}  duration {sim.duration:g} s  dt {sim.dt:g} s  "
          f"substeps {sim.substeps}  plant {scenario.plant.name}  python {sys.version.split()[0]}")
    best, best_wall, res = None, None, None
    for _ in range(max(1, args.repeat)):
        cpu, wall, res = timed_run(scenario)
        best = cpu if best is None else min(best, cpu)
        best_wall = wall if best_wall is None else min(best_wall, wall)
    rate = res.samples / best
    status = "completed" if res.completed else (
        f"FAILED at t = {res.failure['time']:.3f} s ({res.failure['channel']}: {res.failure['reason']})")
    print(f"run {status}: {res.samples} samples in {best:.3f} s CPU, {best_wall:.3f} s wall "
          f"(best of {max(1, args.repeat)})")
    print(f"  {rate:,.0f} control samples/s   ({1e6 / rate:.1f} us/sample; target >= {TARGET:,.0f}/s: "
          f"{'met' if rate >= TARGET else 'NOT met'})")
    if not res.completed:
        print("  note: the run stopped early; the rate is over the samples it completed")

    if not res.completed and not args.no_breakdown:
        print("  (no per-block breakdown for a run that stopped early)")
    elif not args.no_breakdown and res.samples > 1:
        parts = replay_breakdown(scenario, res)
        # what the isolated replays do not account for: the blocks run slower interleaved (cache,
        # branch prediction) than alone
        parts["unaccounted (interleaving)"] = best - sum(parts.values())
        print("\nper-block time (each block replayed alone on the run's inputs; no profiler):")
        for name, sec in sorted(parts.items(), key=lambda kv: -kv[1]):
            print(f"  {name:32s} {sec:7.3f} s  {1e6 * sec / res.samples:6.2f} us/sample  {100 * sec / best:5.1f} %")
    if args.profile:
        print(f"\ncProfile (own time; the profiler's per-call overhead inflates these):")
        print(profile(scenario, args.profile))
    return 0


if __name__ == "__main__":
    sys.exit(main())
