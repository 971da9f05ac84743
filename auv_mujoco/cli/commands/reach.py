"""``auv-track reach``: how soon could these starts be on p_h, and how soon does the controller get there?

For ``--runs`` random starts (the Monte-Carlo draws of ``auv_mujoco.studies.montecarlo``)
it reports, start by start:

* the earliest arrival on p_h that a trajectory of Eq. (5) witnesses
  (``auv_mujoco/engine/reachability.py``: commands within the actuator limits
  found by least squares; an upper bound on the fastest settling);
* the estimate of the fastest settling from below (``auv_mujoco/studies/feasibility.py``);
* the controller's distance settling time on the same start (the closed
  loop of ``auv-track montecarlo``).

Outputs: ``reach.csv`` (one row per start), ``reach.json``, ``reach.md``
and ``reach.png`` (the three ECDFs, T_c marked).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from ...base.atomic import folder
from ...base.errors import EXIT_OK, ScenarioError
from ...base.params import to_table
from ...base.tables import markdown_table
from ._common import ProgressBar, add_scenario_arguments, print_json, scenario_from_args
from ._study import add_study_arguments, batch_options, check_study_args, scenario_name, study_out
from ._study import report as report_replaced

NAME = "reach"
HELP = (
    "earliest arrival on p_h that a trajectory within the actuator limits witnesses, for random starts, "
    "beside the estimate from below and the controller's distance settling; table and figure"
)
FILES = ("reach.csv", "reach.json", "reach.md", "reach.png")
WARM_EVERY = 0.02  # s between the logged torques that make the warm starts (finer than any knot)
WARM_BLOCK = 100  # runs whose logs are held at once: 100 x 40 s / 0.02 s x 79 columns x 8 bytes ~ 130 MB


def add_arguments(p):
    add_scenario_arguments(p, plant=False)
    # no --log-every: reach writes no logs.npz (its closed loop logs the torques it needs itself)
    add_study_arguments(p, 100, "random starts (default 100; about 3 s of search each)", logs=False)
    p.add_argument(
        "--reach",
        dest="reach_overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a parameter of the search (auv_mujoco/engine/reachability.py ReachParams), the value parsed as TOML "
        "(repeatable), e.g. --reach speed_limits=false for the torque limits alone",
    )
    p.add_argument(
        "--within",
        default="[]",
        metavar="LIST",
        help="TOML list of further times (s) at which to give the shares of the earliest arrival and of the "
        "estimate, such as the pt-study's T_c (default []; the controller's share is given at its own T_c only)",
    )
    p.add_argument(
        "--envelope",
        action="store_true",
        help="the starts of auv-track acceptance's Monte-Carlo tier (its draws, random Delta and 20 s runs; "
        "--seed 2026 unless given): the first --runs of its 1000; later --draw and --set still apply",
    )


def reach_params(items):
    from ...base.params import from_table
    from ...engine.reachability import ReachParams
    from ...schema.scenario import parse_value

    table = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ScenarioError("--reach", item, "KEY=VALUE, e.g. speed_limits=false")
        table[key.strip()] = parse_value(value)
    return from_table(ReachParams, table, "reach")


def _percentiles(x) -> dict:
    x = np.asarray(x, float)
    # by rank ("nearest"): a start with none found is inf, never interpolated into nan
    out = {f"p{q}": float(np.percentile(x, q, method="nearest")) for q in (10, 50, 90)}
    return {k: (v if math.isfinite(v) else None) for k, v in out.items()}


def _finite_or_none(x):
    return float(x) if math.isfinite(x) else None


def summarise(arrival, below, controller, tc, within=()) -> dict:
    arrival, below, controller = (np.asarray(a, float) for a in (arrival, below, controller))
    both = np.isfinite(arrival) & np.isfinite(controller)
    return {
        "runs": int(arrival.size),
        "found": int(np.sum(np.isfinite(arrival))),
        "earliest_arrival": _percentiles(arrival),
        "estimate_from_below": _percentiles(below),
        "controller_settling": _percentiles(controller),
        "within_tc": {
            "earliest_arrival": float(np.mean(arrival <= tc)),
            "estimate_from_below": float(np.mean(below <= tc)),
            "controller_settling": float(np.mean(controller <= tc)),
        },
        # the shares within other times, such as the pt-study's other T_c (the controller ran at its own T_c only)
        "within": [
            {
                "time": float(t),
                "earliest_arrival": float(np.mean(arrival <= t)),
                "estimate_from_below": float(np.mean(below <= t)),
            }
            for t in within
        ],
        # the witness is an upper bound: where the controller is faster, the search missed a quicker path
        "controller_faster_than_found": int(np.sum(controller < arrival)),
        "ratio_controller_to_found_p50": _finite_or_none(np.median(controller[both] / arrival[both]))
        if np.any(both)
        else None,
    }


def markdown(stats, title, note) -> str:
    def s(x):
        return "–" if x is None else f"{x:.2f}"

    rows = [
        ("earliest arrival found (upper bound)", "earliest_arrival"),
        ("estimate from below (feasibility.py)", "estimate_from_below"),
        ("controller's distance settling", "controller_settling"),
    ]
    others = stats["within"]
    head = f"within T_c = {stats['Tc']:g} s" if stats["Tc"] is not None else "ever"
    lines = [
        f"# {title}",
        "",
        note,
        "",
    ]
    cells = []
    for label, key in rows:
        e = stats[key]
        shares = ["–" if key not in w else f"{100 * w[key]:.1f} %" for w in others]  # the controller: its own T_c only
        cells.append([label, s(e["p10"]), s(e["p50"]), s(e["p90"]), f"{100 * stats['within_tc'][key]:.1f} %"] + shares)
    header = [f"time to be on p_h (s), {stats['runs']} starts", "p10", "p50", "p90", head]
    lines += markdown_table(header + [f"within {e['time']:g} s" for e in others], cells)
    ratio, faster = stats["ratio_controller_to_found_p50"], stats["controller_faster_than_found"]
    lines += [
        "",
        f"A trajectory was found for {stats['found']} of the {stats['runs']} starts; the controller settles "
        f"{s(ratio)} times later than the earliest arrival found (the median of the ratio), and earlier on "
        f"{faster} start{'' if faster == 1 else 's'} (where the search missed a quicker path, or found none).",
    ]
    return "\n".join(lines) + "\n"


def figure(path, arrival, below, controller, tc, title):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.2))
    n = len(arrival)
    longest = max([t for t in (*arrival, *below, *controller) if math.isfinite(t)], default=1.0)
    for values, label in (
        (below, "estimate from below (feasibility.py)"),
        (arrival, "earliest arrival found (a witnessed trajectory)"),
        (controller, "the controller's distance settling"),
    ):
        finite = np.sort([t for t in values if math.isfinite(t)])
        x = np.concatenate([[0.0], finite, [1.05 * longest]])
        y = np.concatenate([[0.0], np.arange(1, finite.size + 1) / n, [finite.size / n]])
        ax.step(x, y, where="post", label=label)
    if math.isfinite(tc):
        ax.axvline(tc, color="k", ls="--", lw=1, label=f"T_c = {tc:g} s")
    ax.set_xlim(0, 1.05 * longest)
    ax.set_ylim(0, 1.02)
    ax.set_xlabel("time to be on p_h (s)")
    ax.set_ylabel("share of starts")
    ax.legend(loc="lower right", fontsize=8)
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def run_search(scenario, runs, params, executor, workers, progress, warm):
    """The search of every start, in chunks of a few starts, where ``montecarlo.execute`` runs them."""
    from ...engine.reachability import reach_chunk
    from ...studies.montecarlo import execute

    raw = scenario.to_dict()
    size = 4
    tasks = [
        {
            "id": k,
            "scenario": raw,
            "source": scenario.source,
            "params": to_table(params),
            "eta0": runs.eta0[lo : lo + size].tolist(),
            "nu0": runs.nu0[lo : lo + size].tolist(),
            "warm": warm[lo : lo + size],
        }
        for k, lo in enumerate(range(0, runs.n, size))
    ]
    results = execute(tasks, executor, workers, progress, work=reach_chunk, size=lambda task: len(task["eta0"]))
    return np.concatenate([r["time"] for r in results]), np.concatenate([r["error"] for r in results])


def closed_loop_and_warm_starts(scenario, args, ranges, params, options):
    """The closed loop on the study's starts (``montecarlo``'s draws and batches), a block of
    WARM_BLOCK runs at a time so that the logged torques held in memory stay bounded; returns the
    starts (a RunSet), each run's distance settling time (inf: never, or failed) and its warm start:
    its applied torques, logged every WARM_EVERY s, held on the search's intervals up to its
    settling time (None where it never settled)."""
    from ...engine.batch import RunSet
    from ...engine.reachability import held_commands
    from ...engine.results import Layout
    from ...studies import montecarlo as mc

    options = dict(options, log_every=max(1, round(WARM_EVERY / scenario.simulation.dt)))
    chunk = int(options.pop("chunk_size") or mc.DEFAULT_CHUNK)
    parts, controller, warm = [], [], []
    for lo in range(0, args.runs, WARM_BLOCK):
        runs = mc.draw_runs(scenario, min(WARM_BLOCK, args.runs - lo), ranges, args.seed, start=lo)
        tasks = mc.make_tasks(scenario, runs, chunk, options["log_every"], engine=options["engine"])
        study = mc.gather(scenario, runs, mc.execute(tasks, options["executor"], options["workers"]), chunk)
        log, layout = study.log, study.layout
        assert isinstance(layout, Layout) and log is not None and study.log_samples is not None  # log_every is set
        times = study.log_samples * scenario.simulation.dt
        applied = layout.slice("applied")
        for i, summary in enumerate(study.summaries):
            t = (summary["distance_to_reference"]["settling_time"] if summary.get("completed") else None) or math.inf
            controller.append(t)
            warm.append(
                [t, held_commands(times, log[i][:, applied], t, params.knots).tolist()] if math.isfinite(t) else None
            )
        parts.append(runs)
    runs = RunSet(*(np.concatenate([getattr(p, k) for p in parts]) for k in ("eta0", "nu0", "seed", "phase", "index")))
    return runs, np.array(controller), warm


def main(args) -> int:
    from ...engine.reachability import ReachProblem
    from ...io.executors import open_executor
    from ...schema.scenario import controller_alone, parse_value
    from ...studies import montecarlo as mc
    from ...studies.feasibility import settling_estimates

    check_study_args(args)
    params = reach_params(args.reach_overrides)
    within = parse_value(args.within)
    if not isinstance(within, list) or any(
        isinstance(t, bool) or not isinstance(t, (int, float)) or not t > 0 for t in within
    ):
        raise ScenarioError("--within", args.within, "a TOML list of positive numbers, e.g. [2, 10]")
    if args.envelope:
        from ...studies.acceptance import ENVELOPE_DRAWS, ENVELOPE_DURATION, ENVELOPE_OVERRIDES

        args.draw = [f"{k}={v!r}" for k, v in ENVELOPE_DRAWS.items()] + list(args.draw)
        args.overrides = [*ENVELOPE_OVERRIDES, ("simulation.duration", ENVELOPE_DURATION), *args.overrides]
        args.seed = 2026 if args.seed is None else args.seed
    # the controller alone beside the hull's reach: the question is how far the controller is from it (and its
    # torques are the search's warm starts), not what a plan flown in front of it does
    scenario = controller_alone(scenario_from_args(args))
    overrides = [o if isinstance(o, str) else f"{o[0]}={o[1]!r}" for o in args.overrides]
    ReachProblem(scenario, params)  # a vehicle it cannot search for is bad input, before anything runs
    out = study_out(args, str(Path("runs") / f"reach-{scenario_name(scenario)}"))
    ranges = mc.parse_draws(args.draw)
    progress = None if (args.json or args.no_progress) else ProgressBar("reach")
    with open_executor(args.executor, args.workers) as executor:
        runs, controller, warm = closed_loop_and_warm_starts(
            scenario, args, ranges, params, batch_options(args, executor, progress)
        )
        arrival, error = run_search(scenario, runs, params, executor, args.workers, progress, warm)
    below = settling_estimates(scenario, runs.eta0, runs.nu0)
    tc = scenario.to_dict()["controller"].get("Tc")
    tc = float(tc) if isinstance(tc, (int, float)) else math.inf  # no T_c: "within T_c" is "ever"
    stats = summarise(arrival, below, controller, tc, within)
    stats["Tc"] = tc if math.isfinite(tc) else None
    limits = "the torque limits and the controller's alpha limits" if params.speed_limits else "the torque limits"
    note = (
        f"Scenario {scenario.source} {' '.join(overrides)}; {args.runs} random starts (draws "
        f"{to_table(ranges)}, seed {scenario.simulation.seed if args.seed is None else args.seed}). "
        f"Earliest arrival: the shortest horizon on which `auv_mujoco/engine/reachability.py` found torques within "
        f"{limits} (and |theta| <= {params.pitch_limit:g} rad) that bring the nominal hull, in calm water, onto "
        f"p_h with its velocity and the tangent's heading (within {params.position_tol:g} m and "
        f"{params.velocity_tol:g} m/s on each axis, {params.rate_tol:g} rad/s, {params.angle_tol:g} rad): a witnessed "
        f"trajectory, so an upper bound on the fastest settling (the search is local; none found: –). The "
        f"estimate from below leaves the couplings of (5) out (`auv_mujoco/studies/feasibility.py`). The controller's: "
        f"the distance settling time (the last time |p - p_h| > {scenario.metrics.distance_band:g} m) of the "
        f"closed loop on the same start, with its disturbance and Delta."
    )
    report = {
        "study": {
            "kind": "reach",
            "scenario": scenario.source,
            "overrides": overrides,
            "reach": to_table(params),
            "runs": args.runs,
            "draw": to_table(ranges),
            "seed": scenario.simulation.seed if args.seed is None else args.seed,
        },
        "stats": stats,
    }
    table = [
        {
            "run": int(i),
            **{f"eta0.{k}": float(v) for k, v in zip(("x", "y", "z", "theta", "psi"), e)},
            **{f"nu0.{k}": float(v) for k, v in zip(("u", "v", "w", "q", "r"), n)},
            "earliest_arrival": float(a) if math.isfinite(a) else None,
            "arrival_residual": float(r) if math.isfinite(r) else None,
            "estimate_from_below": float(b) if math.isfinite(b) else None,
            "controller_settling": float(c) if math.isfinite(c) else None,
        }
        for i, e, n, a, r, b, c in zip(runs.index, runs.eta0, runs.nu0, arrival, error, below, controller)
    ]
    title = "How soon could the vehicle be on p_h? (auv-track reach)"
    md = markdown(stats, title, note)
    with folder(out, report_replaced, kind=NAME, command=f"auv-track {NAME}", legacy=FILES) as tmp:
        mc.write_csv(tmp / "reach.csv", table)
        (tmp / "reach.json").write_text(json.dumps(report, indent=2, allow_nan=False) + "\n")
        (tmp / "reach.md").write_text(md)
        figure(tmp / "reach.png", arrival, below, controller, tc, title)
    if args.json:
        print_json(report)
    else:
        print(md)
        print(f"saved to {out}/ ({', '.join(FILES)})")
    return EXIT_OK
