"""``auv-track pt-study``: the predefined-time claim at scale.

Theorem 1 of the paper claims that the tracking errors reach a small
neighbourhood of zero within the predefined time T_c, from any initial
condition.  This study runs ``--runs`` random initial conditions (the
Monte-Carlo draws of ``auv_mujoco.studies.montecarlo``, the same draws for every
T_c) at each T_c in ``--tc`` (default 2, 5, 10 s) and reports, per T_c:

* the share of runs that settle within T_c: the run completed and every
  channel's settling time (``metrics.settling_times``: the last time
  |error| is outside ``metrics.settle_band``) is <= T_c; a failed run or a
  run still outside the band at its end counts as not settled;
* the same share per channel (rho, theta, phi);
* the distribution of the run's settling time (max over channels) against
  T_c: percentiles, and the share within 2 T_c.

Outputs: ``runs.csv`` (one row per run and T_c), ``pt_study.json``,
``pt_study.md`` (the table) and the figures: ``pt_study.png`` (ECDFs of the
settling time with T_c marked, and the shares), ``settling_time.png`` (the
histogram and ECDF of the distance-settling time per T_c) and
``success_geometry.png`` (settled within T_c against the start's geometry).  The result is reported as it comes
out, whatever it says about the claim.
"""

from __future__ import annotations

import bisect
import json
import math
from pathlib import Path

import numpy as np

from ...base.atomic import folder
from ...base.errors import EXIT_OK, ScenarioError
from ...base.intervals import DEFAULT_LEVEL, wilson_interval
from ...base.params import to_table
from ...base.tables import markdown_table
from ...studies.feasibility import settling_estimates
from ._common import ProgressBar, add_scenario_arguments, print_json, scenario_from_args
from ._study import LEGACY_FILES, add_study_arguments, batch_options, check_study_args, scenario_name, study_out
from ._study import report as report_replaced

NAME = "pt-study"
HELP = "predefined-time study: share of random runs settling within T_c, for T_c in --tc; table and figure"

CHANNEL_KEYS = ("rho", "theta", "phi")


def add_arguments(p):
    add_scenario_arguments(p, plant=False)
    p.add_argument(
        "--tc",
        default="[2, 5, 10]",
        metavar="LIST",
        help="TOML list of predefined times T_c (s) to test (default [2, 5, 10])",
    )
    p.add_argument(
        "--estimate-margin",
        type=float,
        default=None,
        metavar="S",
        help="also test T_c = the fastest-settling estimate's p99 over the draws + S seconds (issue 28: 0.5), "
        "the T_c a controller at the actuator limits could just meet; default: off",
    )
    # 1000: every draw settling then bounds the share below by 99.6 %, so a 99 % claim can be confirmed
    # (at 200 draws even 200 of 200 bound it only by 98.1 %)
    add_study_arguments(p, 1000, "random initial conditions per T_c (default 1000, enough to confirm 99 %%)")
    p.add_argument("--no-figures", action="store_true", help="do not draw the figures (the tables only)")


def run_settling(row) -> float:
    """The run's settling time: max over channels; inf if failed or never settled."""
    if not row["completed"]:
        return math.inf
    values = [row[f"settling_time.{k}"] for k in CHANNEL_KEYS]
    return math.inf if any(v is None for v in values) else max(values)


def settling_table(table, tcs) -> list[dict]:
    out = []
    for tc in tcs:
        rows = [r for r in table if r["grid.controller.Tc"] == tc]
        n = len(rows)
        ts = np.array([run_settling(r) for r in rows])
        finite = ts[np.isfinite(ts)]
        entry = {
            "Tc": tc,
            "runs": n,
            "completed": sum(r["completed"] for r in rows),
            "settled_within_tc": float(np.mean(ts <= tc)) if n else None,
            # over the draws' distribution (auv_mujoco/base/intervals.py, Wilson)
            "settled_within_tc_interval": list(wilson_interval(int(np.sum(ts <= tc)), n)) if n else None,
            "settled_within_2tc": float(np.mean(ts <= 2 * tc)) if n else None,
            "never_settled_or_failed": float(np.mean(~np.isfinite(ts))) if n else None,
        }
        for k in CHANNEL_KEYS:
            ok = [
                r["completed"] and r[f"settling_time.{k}"] is not None and r[f"settling_time.{k}"] <= tc for r in rows
            ]
            entry[f"within_tc.{k}"] = float(np.mean(ok)) if n else None
        for q in (50, 90, 95):
            entry[f"settling_p{q}"] = float(np.percentile(finite, q)) if finite.size else None
        entry["settling_max"] = float(finite.max()) if finite.size else None
        entry["settling_p50_over_tc"] = (entry["settling_p50"] / tc) if finite.size else None
        out.append(entry)
    return out


def markdown(table_rows, title, note) -> str:
    level = f"{100 * DEFAULT_LEVEL:g} % interval"  # the level settling_table's intervals are at

    def pct(x):
        return "-" if x is None else f"{100 * x:.1f} %"

    def num(x):
        return "-" if x is None else f"{x:.3g}"

    lines = [
        f"# {title}",
        "",
        note,
        "",
    ]
    cells = []
    for e in table_rows:
        span = e.get("settled_within_tc_interval")
        span = "-" if span is None else f"{pct(span[0])} – {pct(span[1])}"
        cells.append(
            [
                f"{e['Tc']:g}",
                e["runs"],
                e["completed"],
                pct(e["settled_within_tc"]),
                span,
                pct(e["within_tc.rho"]),
                pct(e["within_tc.theta"]),
                pct(e["within_tc.phi"]),
                pct(e["settled_within_2tc"]),
                num(e["settling_p50"]),
                num(e["settling_p90"]),
                num(e["settling_p95"]),
                num(e["settling_max"]),
                num(e["settling_p50_over_tc"]),
                pct(e.get("feasible_within_tc")),
            ]
        )
    header = [
        "T_c (s)",
        "runs",
        "completed",
        "settled within T_c",
        level,
        "rho",
        "theta",
        "phi",
        "within 2 T_c",
        "settling p50 (s)",
        "p90",
        "p95",
        "max",
        "p50 / T_c",
        "feasible within T_c",
    ]
    lines += markdown_table(header, cells)
    runs = sorted({e["runs"] for e in table_rows if e["runs"]})
    if runs:
        lines += [
            "",
            f"The {level} is Wilson's score interval for the share settled within T_c over the draws' "
            "distribution (`auv_mujoco/base/intervals.py`); " + "; ".join(_confirmation(n) for n in runs) + ".",
        ]
    return "\n".join(lines) + "\n"


def fewest_to_confirm(n: int, share: float = 0.99) -> int | None:
    """The fewest of ``n`` draws settling whose Wilson interval lies at or above ``share``; None if even n of n
    does not (the lower end grows with the count, so the first count that reaches it is the answer: found by
    bisection, a dozen intervals rather than n)."""
    k = bisect.bisect_left(range(n + 1), True, key=lambda k: wilson_interval(k, n)[0] >= share)
    return k if k <= n else None


def _confirmation(n: int) -> str:
    k = fewest_to_confirm(n)
    if k is None:
        return (
            f"with {n} draws even every run settling would bound it below by only "
            f"{100 * wilson_interval(n, n)[0]:.1f} %, so a share of at least 99 % can be confirmed only on more draws"
        )
    return (
        f"with {n} draws a share of at least 99 % is confirmed (the interval's lower end at 99 % or above) "
        f"where at least {k} of them settle"
    )


def figures(directory, table, tcs, table_rows, scenario, title) -> list[Path]:
    """pt_study.png (the ECDFs of the run settling time and the shares within T_c), settling_time.png (the
    histogram and ECDF of the distance-settling time per T_c) and success_geometry.png (settled within T_c
    against the start), drawn by base/figures.py."""
    from ...base import figures as fig
    from ...studies import montecarlo as mc

    per_tc = {tc: [r for r in table if r["grid.controller.Tc"] == tc] for tc in tcs}
    duration = scenario.simulation.duration
    written = fig.settled_within_tc(
        {tc: [run_settling(r) for r in rows] for tc, rows in per_tc.items()},
        table_rows,
        directory,
        duration,
        title=title,
    )
    band = scenario.metrics.distance_band
    written += fig.settling_distribution(
        {
            f"T_c = {tc:g} s": (
                [r["distance_to_reference.settling_time"] if r["completed"] else None for r in rows],
                tc,
            )
            for tc, rows in per_tc.items()
        },
        directory,
        duration,
        what=f"time from which |p - p_h| <= {band:g} m (s)",
        title=title,
    )
    first = per_tc[tcs[0]]  # every T_c runs the same draws
    geometry = np.array([mc.initial_geometry(r, scenario) for r in first], float).reshape(-1, 3)
    written += fig.success_by_geometry(
        dict(zip(mc.GEOMETRY_LABELS, geometry.T)),
        {f"T_c = {tc:g} s": [run_settling(r) <= tc for r in rows] for tc, rows in per_tc.items()},
        directory,
        what="settled within T_c",
        title=title,
    )
    return written


def main(args) -> int:
    from ...io.executors import open_executor
    from ...schema.scenario import parse_value
    from ...studies import montecarlo as mc
    from ...studies import sweep

    check_study_args(args)
    tcs = parse_value(args.tc)
    tcs = tcs if isinstance(tcs, list) else [tcs]
    if not tcs or any(isinstance(t, bool) or not isinstance(t, (int, float)) or not t > 0 for t in tcs):
        raise ScenarioError("--tc", args.tc, "a TOML list of positive numbers, e.g. [2, 5, 10]")
    scenario = scenario_from_args(args)
    out = study_out(args, str(Path("runs") / f"pt-study-{scenario_name(scenario)}"))
    if "Tc" not in scenario.to_dict()["controller"]:
        raise ScenarioError("controller.name", scenario.controller.name, "a controller with a Tc parameter")
    ranges = mc.parse_draws(args.draw)
    if args.estimate_margin is not None:
        if not (math.isfinite(args.estimate_margin) and args.estimate_margin >= 0):
            raise ScenarioError("--estimate-margin", args.estimate_margin, "a number of seconds >= 0")
        draws = mc.draw_runs(scenario, args.runs, ranges, args.seed)  # the sweep's own draws (same seed)
        p99 = float(np.percentile(settling_estimates(scenario, draws.eta0, draws.nu0), 99, method="lower"))
        at_estimate = round(p99 + args.estimate_margin, 3)
        if math.isfinite(at_estimate) and at_estimate not in tcs:
            tcs = sorted([*tcs, at_estimate])
    axes = [sweep.GridAxis("controller.Tc", tuple(tcs))]
    sweep.point_scenarios(scenario, axes)
    progress = None if (args.json or args.no_progress) else ProgressBar("pt-study")
    with open_executor(args.executor, args.workers) as executor:
        result = sweep.run_sweep(
            scenario,
            axes,
            args.runs,
            ranges,
            args.seed,
            **batch_options(args, executor, progress, out),
        )
    rows = settling_table(result.table, tcs)
    draws = result.studies[0].runs  # every T_c runs the same draws
    fastest = settling_estimates(scenario, draws.eta0, draws.nu0)  # inf: not within the run's duration
    for e in rows:  # the share of the draws that any controller could settle within T_c at these limits
        e["feasible_within_tc"] = float(np.mean(fastest <= e["Tc"]))
    # percentiles by rank ("lower"): an unreachable start is inf, never interpolated into nan
    estimate = {
        q: float(np.percentile(fastest, p, method="lower")) for q, p in (("p50", 50), ("p99", 99), ("max", 100))
    }

    def seconds(x):
        return f"{x:.3g} s" if math.isfinite(x) else f"more than the run ({scenario.simulation.duration:g} s)"

    band = scenario.metrics.settle_band
    note = (
        f"Scenario {scenario.source} {' '.join(args.overrides)}; {args.runs} random initial conditions per T_c "
        f"(draws {to_table(ranges)}), the same for every T_c; settling band {list(band)} "
        f"(rho m, theta rad, phi rad); a failed run counts as not settled.\n\n"
        f"Actuator-limited estimate of the fastest possible settling of these draws "
        f"(`auv_mujoco/studies/feasibility.py`: each axis of (5) alone at its torque limit, the disturbance helping): "
        f"p50 {seconds(estimate['p50'])}, p99 {seconds(estimate['p99'])}, max {seconds(estimate['max'])}. "
        f"No controller can settle 99 % of these starts within a T_c below {seconds(estimate['p99'])} at these "
        f"limits; the last column is the share of the draws whose "
        f"estimate is within T_c."
    )
    title = "Predefined-time claim: settling within T_c"
    report = {
        "study": {
            "kind": "pt-study",
            "scenario": scenario.source,
            "overrides": list(args.overrides),
            "runs_per_tc": args.runs,
            "draw": to_table(ranges),
            "settle_band": list(band),
            "seed": scenario.simulation.seed if args.seed is None else args.seed,
        },
        "table": rows,
        "fastest_settling_estimate": {q: (x if math.isfinite(x) else None) for q, x in estimate.items()},
    }
    md = markdown(rows, title, note)
    with folder(
        out, report_replaced, kind=NAME, command=f"auv-track {NAME}", legacy=LEGACY_FILES[NAME]
    ) as tmp:  # the folder as a unit
        mc.write_csv(tmp / "runs.csv", result.table)
        (tmp / "pt_study.json").write_text(json.dumps(report, indent=2, allow_nan=False) + "\n")
        (tmp / "pt_study.md").write_text(md)
        written = [] if args.no_figures else figures(tmp, result.table, tcs, rows, scenario, title)
    if args.json:
        print_json(report)
    else:
        print(md)
        print(
            f"saved to {out}/ ({', '.join(['runs.csv', 'pt_study.json', 'pt_study.md'] + [f.name for f in written])})"
        )
    return EXIT_OK
