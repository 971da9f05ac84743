#!/usr/bin/env python
"""What the planned capture costs (issue 28): the first plan, and a whole run against the same run without it.

    .venv/bin/python benchmarks/bench_capture.py                 # first plans on 30 envelope starts
    .venv/bin/python benchmarks/bench_capture.py --starts 100 --search   # also today's scipy search
    .venv/bin/python benchmarks/bench_capture.py --runs 30       # whole runs: capture on against off

CPU time (``time.process_time``) of this process, after a warm-up that
compiles everything: the machine is shared, so wall time would measure the
other processes.  The starts are the acceptance envelope's first draws
(``acceptance.ENVELOPE_DRAWS``, seed 2026, ``montecarlo.draw_runs``).

``--search`` also times ``ReachProblem.earliest`` (the scipy search that
capture.py used before issue 28; 4 restarts as the capture had it).  Every
plan counts only where ``ReachProblem``'s own residual check (the project's
compiled RK4, the exact target) passes.  CasADi's IPOPT (the issue's
prototype) is not timed here: casadi is not a dependency of the project.

``--runs N``: N 20-s envelope runs (Delta ~ U[0, 0.3], the disturbance) with
``capture.mode = "planned"`` against ``"off"``, each member by
``simulation.simulate``; prints the per-run overhead (median, p90, p99, max).
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np


def envelope_starts(n: int, seed: int = 2026):
    from auv_mujoco.schema.scenario import load_scenario
    from auv_mujoco.studies import montecarlo as mc
    from auv_mujoco.studies.acceptance import ENVELOPE_DRAWS, ENVELOPE_DURATION, ENVELOPE_OVERRIDES

    overrides = list(ENVELOPE_OVERRIDES) + [("simulation.duration", ENVELOPE_DURATION)]
    scenario = load_scenario("paper", overrides)
    ranges = mc.parse_draws([f"{k}={v!r}" for k, v in ENVELOPE_DRAWS.items()])
    return scenario, mc.draw_runs(scenario, n, ranges, seed)


def quantiles(values) -> str:
    v = np.asarray([x for x in values if math.isfinite(x)], float)
    if v.size == 0:
        return "none"
    q = np.quantile(v, [0.5, 0.9, 0.99])
    return f"median {q[0]:.4f} s, p90 {q[1]:.4f} s, p99 {q[2]:.4f} s, max {v.max():.4f} s"


def model_problem(scenario):
    from auv_mujoco.engine.capture import capture_problem, latest_arrival
    from auv_mujoco.engine.simulation import make_controller

    return capture_problem(scenario, make_controller(scenario)), latest_arrival(scenario)  # as the capture has it


def first_plans(scenario, etas, nus, search: bool) -> None:
    from auv_mujoco.engine.capture import capture_planner

    problem, latest = model_problem(scenario)
    planner = capture_planner(problem, scenario.capture)  # as capture.CaptureController has it
    state = np.concatenate([etas[0], nus[0]])
    problem.turn_origin = float(state[4])
    planner.earliest(state, latest)  # compile
    cpu, arrivals, evals, errors = [], [], [], []
    for eta, nu in zip(etas, nus):
        state = np.concatenate([eta, nu])
        problem.turn_origin = float(eta[4])
        t0 = time.process_time()
        T, _, err = planner.earliest(state, latest)
        cpu.append(time.process_time() - t0)
        arrivals.append(T)
        errors.append(err)
        evals.append(planner.evaluations)
    reached = sum(math.isfinite(T) for T in arrivals)
    print(f"compiled planner, first plan on {len(cpu)} starts (latest arrival {latest} s): {quantiles(cpu)} CPU")
    print(f"  reached {reached}/{len(cpu)} (ReachProblem's check <= 1); arrival {quantiles(arrivals)}; "
          f"residual evaluations median {int(np.median(evals))}, max {max(evals)}")  # fmt: skip
    if search:
        cpu_s, arrivals_s = [], []
        for eta, nu in zip(etas, nus):
            problem.turn_origin = float(eta[4])
            t0 = time.process_time()
            a = problem.earliest(eta, nu)
            cpu_s.append(time.process_time() - t0)
            arrivals_s.append(a.time if a.time <= latest else math.inf)
        both = [(a, b) for a, b in zip(arrivals, arrivals_s) if math.isfinite(a) and math.isfinite(b)]
        print(f"scipy search (ReachProblem.earliest, {problem.params.restarts} restarts): {quantiles(cpu_s)} CPU")
        print(f"  reached by {latest} s: {sum(math.isfinite(t) for t in arrivals_s)}/{len(cpu_s)}; arrival "
              f"{quantiles(arrivals_s)}; compiled minus search, median over both reached: "
              f"{np.median([a - b for a, b in both]) if both else float('nan'):+.3f} s")  # fmt: skip


def whole_runs(scenario, runs, n: int) -> None:
    from auv_mujoco.engine.simulation import simulate

    on_cpu, off_cpu, engaged, handed = [], [], 0, 0
    for mode in ("off", "planned"):  # compile (or load) everything first
        simulate(runs.member_scenario(scenario, 0).with_overrides([("capture.mode", mode)]))
    for i in range(n):
        member = runs.member_scenario(scenario, i)
        planned = member.with_overrides([("capture.mode", "planned")])
        off = member.with_overrides([("capture.mode", "off")])
        t0 = time.process_time()
        simulate(off)
        off_cpu.append(time.process_time() - t0)
        t0 = time.process_time()
        r = simulate(planned)
        on_cpu.append(time.process_time() - t0)
        record = r.extra.get("capture", {})
        engaged += record.get("planned_arrival") is not None
        handed += record.get("handover") is not None
    overhead = [a - b for a, b in zip(on_cpu, off_cpu)]
    print(f"{n} envelope runs: off {quantiles(off_cpu)}; planned {quantiles(on_cpu)} CPU")
    print(f"  per-run overhead of the capture: {quantiles(overhead)} CPU; planned {engaged}, handed over {handed}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--starts", type=int, default=30, help="envelope starts for the first plan")
    ap.add_argument("--search", action="store_true", help="also time today's scipy search")
    ap.add_argument("--runs", type=int, default=0, help="whole runs, capture on against off")
    args = ap.parse_args()
    scenario, runs = envelope_starts(max(args.starts, args.runs))
    if args.starts:
        first_plans(scenario, runs.eta0[: args.starts], runs.nu0[: args.starts], args.search)
    if args.runs:
        whole_runs(scenario, runs, args.runs)


if __name__ == "__main__":
    main()
