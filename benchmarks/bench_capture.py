#!/usr/bin/env python
"""What the planned capture costs (issue 28): the first plan, and a whole run against the same run without it.

    .venv/bin/python benchmarks/bench_capture.py                 # first plans on 30 envelope starts
    .venv/bin/python benchmarks/bench_capture.py --starts 100 --search   # also today's scipy search
    .venv/bin/python benchmarks/bench_capture.py --runs 30       # whole runs: capture on against off
    .venv/bin/python benchmarks/bench_capture.py --starts 0 --runs 30 --plant mujoco   # the same on MuJoCo
    .venv/bin/python benchmarks/bench_capture.py --starts 0 --runs 100 --set capture.shorten_resolution=0.05
    .venv/bin/python benchmarks/bench_capture.py --starts 0 --pt 200   # pt-study draws at T_c = 2 s: IPOPT
    .venv/bin/python benchmarks/bench_capture.py --starts 0 --pt 60 --pt-runs   # and the misses' whole runs

CPU time (``time.process_time``) of this process, after a warm-up that
compiles everything: the machine is shared, so wall time would measure the
other processes.  The starts are the acceptance envelope's first draws
(``acceptance.ENVELOPE_DRAWS``, seed 2026, ``montecarlo.draw_runs``).

``--search`` also times ``ReachProblem.earliest`` (the scipy search that
capture.py used before issue 28; 4 restarts as the capture had it).  Every
plan counts only where ``ReachProblem``'s own residual check (the project's
compiled RK4, the exact target) passes.  Where casadi is installed (the
``[ipopt]`` extra), the first plans are also timed with CasADi's IPOPT
(``ipopt_planner.IpoptPlanner``, the same problem and commands).

``--pt N``: the pt-study's first N draws (``auv-track pt-study``'s: the paper
scenario, its seed, ``montecarlo.draw_runs``) at T_c = ``--tc`` (2 s): which
draws engage the capture (``capture.settling_alone`` later than T_c), which
of those the compiled planner finds no plan for by T_c, and how many of
those IPOPT serves (a plan by T_c that passes ``ReachProblem``'s check);
IPOPT's CPU time per first plan over the engaged draws.

``--runs N``: N 20-s envelope runs (Delta ~ U[0, 0.3], the disturbance) with
``capture.mode = "planned"`` against ``"off"``, each member by
``simulation.simulate``; prints the per-run overhead (median, p90, p99, max).
``--plant mujoco``: the envelope on MuJoCo, the plans solved on its
roll-constrained hull (``MujocoPlant.capture_hull``), the flight on the
Python loop.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np


def envelope_starts(n: int, seed: int = 2026, plant: str = "ode", overrides=()):
    from auv_mujoco.schema.scenario import load_scenario
    from auv_mujoco.studies import montecarlo as mc
    from auv_mujoco.studies.acceptance import ENVELOPE_DRAWS, ENVELOPE_DURATION, ENVELOPE_OVERRIDES

    overrides = (
        list(ENVELOPE_OVERRIDES) + [("simulation.duration", ENVELOPE_DURATION), ("plant.name", plant)] + list(overrides)
    )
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
    from auv_mujoco.engine.simulation import capture_hull, make_controller

    # as the capture has it: on the model that is the plant's hull
    return capture_problem(scenario, make_controller(scenario), hull=capture_hull(scenario)), latest_arrival(scenario)


def timed_first_plans(planner, problem, latest, etas, nus):
    """(CPU s, arrival, planner.evaluations) of each start's first plan, after one untimed plan that compiles
    (or builds) the planner."""
    problem.turn_origin = float(etas[0][4])
    planner.earliest(np.concatenate([etas[0], nus[0]]), latest)
    cpu, arrivals, evals = [], [], []
    for eta, nu in zip(etas, nus):
        problem.turn_origin = float(eta[4])
        t0 = time.process_time()
        T, _, _ = planner.earliest(np.concatenate([eta, nu]), latest)
        cpu.append(time.process_time() - t0)
        arrivals.append(T)
        evals.append(planner.evaluations)
    return cpu, arrivals, evals


def first_plans(scenario, etas, nus, search: bool) -> None:
    from auv_mujoco.engine.capture import capture_planner

    problem, latest = model_problem(scenario)
    planner = capture_planner(problem, scenario.capture)  # as capture.CaptureController has it
    cpu, arrivals, evals = timed_first_plans(planner, problem, latest, etas, nus)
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


def ipopt_first_plans(scenario, etas, nus) -> None:
    from auv_mujoco.engine.ipopt_planner import IpoptPlanner, casadi_available

    if not casadi_available():
        print("IPOPT planner: casadi is not installed (pip install auv-mujoco[ipopt]); not timed")
        return
    problem, latest = model_problem(scenario)
    planner = IpoptPlanner(problem, target=scenario.capture.arrival_box)
    cpu, arrivals, iters = timed_first_plans(planner, problem, latest, etas, nus)  # the NLP built once, untimed
    reached = sum(math.isfinite(T) for T in arrivals)
    print(f"IPOPT planner, first plan on {len(cpu)} starts (latest arrival {latest} s): {quantiles(cpu)} CPU")
    print(f"  reached {reached}/{len(cpu)} (ReachProblem's check <= 1); arrival {quantiles(arrivals)}; "
          f"IPOPT iterations median {int(np.median(iters))}, max {max(iters)}")  # fmt: skip


def pt_draws(n: int, tc: float, whole: bool = False, overrides=()) -> None:
    """The pt-study's first ``n`` draws at T_c = ``tc``: engaged, compiled misses, and IPOPT on the engaged;
    ``whole``: also each compiled miss's whole run with planner = "compiled+ipopt" against "compiled" (CPU)."""
    from auv_mujoco.engine.capture import capture_planner, capture_problem, latest_arrival, settling_alone
    from auv_mujoco.engine.ipopt_planner import IpoptPlanner, casadi_available
    from auv_mujoco.engine.simulation import make_controller, simulate
    from auv_mujoco.schema.scenario import load_scenario
    from auv_mujoco.studies import montecarlo as mc

    scenario = load_scenario("paper", [("controller.Tc", float(tc)), *overrides])
    runs = mc.draw_runs(scenario, n, mc.parse_draws([]), None)  # pt-study's draws (the scenario's seed)
    with_ipopt = casadi_available()
    rows = []
    for i in range(n):
        member = runs.member_scenario(scenario, i)
        latest = latest_arrival(member)
        alone = settling_alone(member, simulate=simulate)
        if alone <= latest:
            rows.append((i, False, None, None, None, None))
            continue
        problem = capture_problem(member, make_controller(member))
        state = np.array(member.initial.eta + member.initial.nu, float)
        problem.turn_origin = float(state[4])
        compiled = capture_planner(problem, member.capture)
        t0 = time.process_time()
        T_c, _, _ = compiled.earliest(state, latest)
        cpu_c = time.process_time() - t0
        T_i = cpu_i = None
        if with_ipopt:
            planner = IpoptPlanner(problem, target=member.capture.arrival_box)
            planner.build()  # built once, outside the timing (kept for the other draws)
            t0 = time.process_time()
            T_i, _, _ = planner.earliest(state, latest)
            cpu_i = time.process_time() - t0
        rows.append((i, True, T_c, cpu_c, T_i, cpu_i))
    engaged = [r for r in rows if r[1]]
    missed = [r for r in engaged if not math.isfinite(r[2])]
    print(f"pt-study draws 0-{n - 1} at T_c = {tc:g} s: {len(engaged)} engage the capture (the controller alone "
          f"later than {latest:g} s on the model hull); the compiled planner finds no plan by {latest:g} s for "
          f"{len(missed)}: {[r[0] for r in missed]}")  # fmt: skip
    print(f"  compiled planner, first plan over the engaged: {quantiles([r[3] for r in engaged])} CPU")
    if not with_ipopt:
        print("  IPOPT: casadi is not installed (pip install auv-mujoco[ipopt]); not measured")
        return
    served = [r for r in missed if math.isfinite(r[4])]
    print(f"  IPOPT serves {len(served)} of the {len(missed)} misses (plan by {latest:g} s passing ReachProblem's "
          f"check); misses IPOPT does not serve: {[r[0] for r in missed if not math.isfinite(r[4])]}")  # fmt: skip
    print(
        f"  IPOPT over all {len(engaged)} engaged: reached {sum(math.isfinite(r[4]) for r in engaged)}; "
        f"first plan {quantiles([r[5] for r in engaged])} CPU; on the misses {quantiles([r[5] for r in missed])}"
    )
    if whole:
        extra, settled = [], 0
        for r in missed:
            member = runs.member_scenario(scenario, r[0])
            t0 = time.process_time()
            simulate(member)
            off = time.process_time() - t0
            t0 = time.process_time()
            result = simulate(member.with_overrides([("capture.planner", "compiled+ipopt")]))
            extra.append(time.process_time() - t0 - off)
            st = result.summary()["settling_time"]
            settled += result.completed and all(v is not None and v <= tc for v in st.values())
        print(f"  whole runs of the {len(missed)} misses with the fallback: {settled} settle within T_c; CPU added "
              f"per run by the fallback: {quantiles(extra)}")  # fmt: skip
    both = [r[4] - r[2] for r in engaged if math.isfinite(r[2]) and math.isfinite(r[4])]
    if both:
        print(
            f"  arrival IPOPT minus compiled where both plan: median {np.median(both):+.3f} s "
            f"(min {min(both):+.3f}, max {max(both):+.3f})"
        )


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
    ap.add_argument("--pt", type=int, default=0, help="pt-study draws at --tc: compiled misses, IPOPT on them")
    ap.add_argument("--tc", type=float, default=2.0, help="T_c of --pt (s)")
    ap.add_argument("--pt-runs", action="store_true", help="with --pt: the misses' whole runs with the fallback")
    ap.add_argument(
        "--plant", default="ode", choices=("ode", "mujoco"), help="the envelope's plant (first plans, runs)"
    )
    ap.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="SECTION.KEY=VALUE",
        help="override of every scenario (e.g. capture.shorten_resolution=0.02), to measure a variant",
    )
    args = ap.parse_args()
    from auv_mujoco.base.errors import ScenarioError
    from auv_mujoco.schema.scenario import apply_overrides

    overrides = list(args.overrides)  # "section.key=value" strings, which load_scenario parses itself
    try:
        apply_overrides({}, overrides)  # their form, before anything is timed
    except ScenarioError as error:
        ap.error(str(error))
    scenario, runs = envelope_starts(max(args.starts, args.runs, 1), plant=args.plant, overrides=overrides)
    if args.starts:
        first_plans(scenario, runs.eta0[: args.starts], runs.nu0[: args.starts], args.search)
        ipopt_first_plans(scenario, runs.eta0[: args.starts], runs.nu0[: args.starts])
    if args.pt:
        pt_draws(args.pt, args.tc, args.pt_runs, overrides)
    if args.runs:
        whole_runs(scenario, runs, args.runs)


if __name__ == "__main__":
    main()
