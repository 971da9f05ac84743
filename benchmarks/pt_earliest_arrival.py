#!/usr/bin/env python
"""How early can the pt-study's draws be on p_h at all? Witnessed earliest arrivals by multistart IPOPT (issue 28).

    .venv/bin/python benchmarks/pt_earliest_arrival.py --runs 1000 --workers 2
    .venv/bin/python benchmarks/pt_earliest_arrival.py --runs 1000 --workers 2 --runs-csv runs/pt/runs.csv
    .venv/bin/python benchmarks/pt_earliest_arrival.py --draws 0,104,254 --knots 36 --substeps 2 --random 8
    .venv/bin/python benchmarks/pt_earliest_arrival.py --runs 1000 --delta 0.3   # the envelope's heaviest hull

The pt-study's estimate of the fastest settling (``studies/feasibility.py``)
takes each axis of Eq. (5) alone at its torque limit: a lower bound, and no
witness. For each draw of ``auv-track pt-study`` (the paper scenario, its
seed, ``montecarlo.draw_runs``) at T_c = ``--tc``, this script asks CasADi's
IPOPT for the minimum-time arrival on the problem the capture plans on
(``capture.capture_problem``: the model hull with Delta = ``--delta``, default
the capture's model_delta 0.15, calm water; the arrival box 0.8 of reach's
tolerances; the handover's LOS rows; the path limits), with the horizon free
up to ``--latest`` (default 2 T_c) rather than capped at T_c as the capture's
planner has it. It starts from several guesses (the straight line to p_h at
T0 = 0.6, 1 and 1.5 times T_c with zero torque, and ``--random`` guesses with
random torques), and keeps the earliest plan that ``ReachProblem``'s own check
of the commands passes. That is a witness: the model hull can be on p_h by
then. It is an upper bound on the earliest arrival, not the earliest itself
(IPOPT is local, and the commands are piecewise constant on ``--knots``
intervals).

It prints the distribution of the witnessed earliest arrival, the draws whose
earliest is within ``--margins`` of T_c or later, and, with ``--runs-csv``
(a pt-study's runs.csv at the same T_c), the share settled within T_c in each
band of the earliest arrival. Needs the ``[ipopt]`` extra.
"""

from __future__ import annotations

import argparse
import csv
import math
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace

import numpy as np


def earliest_arrivals(task: dict) -> list[tuple[int, float, int, float]]:
    """(draw, the earliest witnessed arrival (inf: none by ``latest``), plans found, CPU s) of each draw."""
    from auv_mujoco.engine.capture import capture_problem
    from auv_mujoco.engine.ipopt_planner import IpoptPlanner
    from auv_mujoco.engine.reachability import ReachParams
    from auv_mujoco.engine.simulation import make_controller
    from auv_mujoco.schema.scenario import load_scenario
    from auv_mujoco.studies import montecarlo as mc

    tc, latest, knots, substeps = task["tc"], task["latest"], task["knots"], task["substeps"]
    scenario = load_scenario("paper", [("controller.Tc", tc)])
    runs = mc.draw_runs(scenario, max(task["draws"]) + 1, mc.parse_draws([]), None)
    rows = []
    for i in task["draws"]:
        member = runs.member_scenario(scenario, i)
        delta = member.capture.model_delta if task["delta"] is None else task["delta"]
        p = replace(member.capture, model_delta=delta, handover_los=task["los"] and member.capture.handover_los)
        params = ReachParams(restarts=p.restarts, knots=knots, substeps=substeps)
        problem = capture_problem(member, make_controller(member), p, params=params)  # the capture's own problem
        state = np.array(member.initial.eta + member.initial.nu, float)
        problem.turn_origin = float(state[4])
        planner = IpoptPlanner(problem, target=member.capture.arrival_box, max_iter=1000, max_wall_time=30.0)
        rng = np.random.default_rng(i)
        guesses = [(share * tc, False) for share in (0.6, 1.0, 1.5)]
        guesses += [(rng.uniform(0.5 * tc, 1.5 * tc), True) for _ in range(task["random"])]
        best, found, t0 = math.inf, 0, time.process_time()
        for T0, random_torques in guesses:
            U = rng.uniform(-1.0, 1.0, (knots, 3)) if random_torques else None
            T, x = planner.from_guess(state, latest, T0, U)
            if math.isfinite(T) and T <= latest and problem.check(state, T, x, 0.0) <= 1.0:
                found += 1
                best = min(best, T)
        rows.append((i, best, found, time.process_time() - t0))
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=100, help="the pt-study's first N draws")
    ap.add_argument("--draws", default="", help="comma-separated draw indices instead of --runs")
    ap.add_argument("--tc", type=float, default=2.0, help="T_c (s)")
    ap.add_argument("--latest", type=float, default=None, help="s: the latest arrival searched (default 2 T_c)")
    ap.add_argument("--delta", type=float, default=None, help="Delta of the model hull (default: model_delta)")
    ap.add_argument("--knots", type=int, default=12, help="piecewise-constant command intervals (the capture's 12)")
    ap.add_argument("--substeps", type=int, default=6, help="RK4 steps per interval (the capture's 6)")
    ap.add_argument("--random", type=int, default=2, help="guesses with random torques, beside the three lines")
    ap.add_argument("--no-los", action="store_true", help="without the handover's LOS rows")
    ap.add_argument("--margins", default="0,0.05,0.1,0.2", help="s: count the draws later than T_c minus each")
    ap.add_argument("--runs-csv", default="", help="a pt-study's runs.csv at the same T_c: settled per band")
    ap.add_argument("--workers", type=int, default=1)
    args = ap.parse_args()
    from auv_mujoco.engine.ipopt_planner import casadi_available

    if not casadi_available():
        ap.error("casadi is not installed (pip install auv-mujoco[ipopt])")
    draws = parse_args_or_exit(ap, args)
    latest = 2.0 * args.tc if args.latest is None else args.latest
    chunks = [draws[k :: max(1, args.workers)] for k in range(max(1, args.workers))]
    base = {"tc": args.tc, "latest": latest, "knots": args.knots, "substeps": args.substeps,
            "random": args.random, "los": not args.no_los, "delta": args.delta}  # fmt: skip
    t0 = time.time()
    with ProcessPoolExecutor(len(chunks)) as pool:
        rows = sorted(
            r for part in pool.map(earliest_arrivals, [{**base, "draws": c} for c in chunks if c]) for r in part
        )
    wall = time.time() - t0
    best = np.array([r[1] for r in rows])
    finite = best[np.isfinite(best)]
    cpu = np.array([r[3] for r in rows])
    hull = "model_delta" if args.delta is None else f"Delta {args.delta:g}"
    print(f"{len(rows)} pt-study draws at T_c = {args.tc:g} s, hull {hull}, {args.knots} x {args.substeps} steps, "
          f"{3 + args.random} guesses each, LOS rows {'off' if args.no_los else 'on'}: {wall:.0f} s wall, "
          f"{cpu.sum():.0f} s CPU")  # fmt: skip
    if finite.size:
        q = np.percentile(finite, [50, 90, 99, 100])
        print(f"  witnessed earliest arrival: p50 {q[0]:.3f} s, p90 {q[1]:.3f}, p99 {q[2]:.3f}, max {q[3]:.3f}; "
              f"no plan by {latest:g} s: {int(np.sum(~np.isfinite(best)))}")  # fmt: skip
    for margin in (float(m) for m in args.margins.split(",")):
        late = [r[0] for r in rows if r[1] > args.tc - margin]
        shown = ", ".join(str(d) for d in late[:30]) + (" ..." if len(late) > 30 else "")
        print(f"  later than T_c - {margin:g} s: {len(late)} ({100.0 * len(late) / len(rows):.1f} %): {shown}")
    if args.runs_csv:
        settled_by_band(rows, args.runs_csv, args.tc)


def parse_args_or_exit(ap, args) -> list:
    """The draws to search; every bad option is refused (exit 2, naming it) before anything is solved."""
    try:
        draws = [int(d) for d in args.draws.split(",")] if args.draws else list(range(args.runs))
    except ValueError:
        ap.error(f"--draws {args.draws!r}: comma-separated draw indices (integers >= 0), e.g. 0,104,254")
    if not draws or min(draws) < 0:
        ap.error(f"--runs {args.runs} / --draws {args.draws!r}: at least one draw, indices >= 0")
    if not (math.isfinite(args.tc) and args.tc > 0):
        ap.error(f"--tc {args.tc}: a number of seconds > 0")
    if args.latest is not None and not (math.isfinite(args.latest) and args.latest > 0):
        ap.error(f"--latest {args.latest}: a number of seconds > 0")
    if args.delta is not None and not (math.isfinite(args.delta) and args.delta >= 0):
        ap.error(f"--delta {args.delta}: a number >= 0")
    for name, value in (("--knots", args.knots), ("--substeps", args.substeps), ("--workers", args.workers)):
        if value < 1:
            ap.error(f"{name} {value}: an integer >= 1")
    if args.random < 0:
        ap.error(f"--random {args.random}: an integer >= 0")
    try:
        margins = [float(m) for m in args.margins.split(",")]
    except ValueError:
        margins = [math.nan]
    if not all(math.isfinite(m) and m >= 0 for m in margins):
        ap.error(f"--margins {args.margins!r}: comma-separated seconds >= 0, e.g. 0,0.05,0.1")
    if args.runs_csv:
        needed = {"run", "grid.controller.Tc", *(f"settling_time.{c}" for c in ("rho", "theta", "phi"))}
        try:
            with open(args.runs_csv, newline="") as handle:
                header = set(next(csv.reader(handle), []))
        except (OSError, UnicodeDecodeError) as err:
            ap.error(f"--runs-csv {args.runs_csv!r}: a pt-study's runs.csv ({err})")
        if not needed <= header:
            ap.error(f"--runs-csv {args.runs_csv!r}: a pt-study's runs.csv (no columns {sorted(needed - header)})")
    return draws


def settled_by_band(rows, path: str, tc: float) -> None:
    """The share of the draws settled within T_c (the slowest channel's settling, as pt-study counts it) in
    each band of the witnessed earliest arrival."""
    with open(path, newline="") as handle:
        table = {int(r["run"]): r for r in csv.DictReader(handle) if float(r["grid.controller.Tc"]) == tc}
    edges = [0.0, tc - 0.2, tc - 0.1, tc - 0.05, tc, math.inf]
    print("  | witnessed earliest arrival (s) | draws | settled within T_c |")
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        members = [r for r in rows if lo < r[1] <= hi and r[0] in table]
        settled = 0
        for r in members:
            times = [float(table[r[0]][f"settling_time.{c}"] or "inf") for c in ("rho", "theta", "phi")]
            settled += max(times) <= tc
        share = f"{100.0 * settled / len(members):.1f} %" if members else "-"
        print(f"  | {lo:.2f}-{hi:.2f} | {len(members)} | {share} ({settled}) |")


if __name__ == "__main__":
    main()
