"""``auv-track triggers``: the event trigger's price, a Pareto front per trigger family (docs/triggers.md).

Sweeps every trigger family over its thresholds on the paper scenario and
on Monte-Carlo starts (``auv_mujoco.studies.trigger_price``) and writes
``triggers.md`` (tables and verdicts), ``triggers.csv`` (one row per point),
``triggers.json`` and ``triggers.png`` (the fronts).
"""

from __future__ import annotations

import json
import sys

from ...base.atomic import check_output_folder, folder
from ...base.errors import EXIT_OK
from ._common import ProgressBar, add_scenario_arguments, print_json, scenario_from_args
from ._study import check_seed
from ._study import report as report_replaced

NAME = "triggers"
FILES = ("triggers.md", "triggers.csv", "triggers.json", "triggers.png")
HELP = "sweep every event-trigger family's thresholds; Pareto front of transmissions saved vs ITAE and distance"

DEFAULT_MC_RUNS = 32
DEFAULT_MC_DURATION = 20.0
QUICK = {"duration": 6.0, "mc_runs": 4, "mc_duration": 6.0}


def add_arguments(p):
    add_scenario_arguments(p, plant=False)
    p.add_argument("--out", metavar="DIR", default=None, help="output folder (default runs/triggers)")
    p.add_argument(
        "--duration",
        type=float,
        default=None,
        metavar="S",
        help="horizon of the paper-scenario runs (default: the scenario's, 40 s)",
    )
    p.add_argument(
        "--mc-runs",
        type=int,
        default=None,
        metavar="N",
        help=f"Monte-Carlo starts per point (default {DEFAULT_MC_RUNS}; 0: none)",
    )
    p.add_argument(
        "--mc-duration",
        type=float,
        default=None,
        metavar="S",
        help=f"horizon of the Monte-Carlo runs (default {DEFAULT_MC_DURATION:g} s)",
    )
    p.add_argument(
        "--draw",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="range of the Monte-Carlo draws (as for montecarlo; default its ranges)",
    )
    p.add_argument("--seed", type=int, default=None, help="Monte-Carlo study seed (default the scenario's)")
    p.add_argument(
        "--quick",
        action="store_true",
        help="one or two points per family, 6 s paper runs, 4 starts of 6 s (what the tests run)",
    )
    p.add_argument("--workers", type=int, default=2, help="worker processes (default 2; 1: in this process)")
    p.add_argument("--json", action="store_true", help="print the verdicts JSON on stdout")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def main(args) -> int:
    from ...studies import montecarlo as mc
    from ...studies import trigger_price as tp

    scenario = scenario_from_args(args)
    q = QUICK if args.quick else {}
    duration = args.duration if args.duration is not None else q.get("duration", scenario.simulation.duration)
    mc_runs = args.mc_runs if args.mc_runs is not None else int(q.get("mc_runs", DEFAULT_MC_RUNS))
    mc_duration = args.mc_duration if args.mc_duration is not None else q.get("mc_duration", DEFAULT_MC_DURATION)
    tp.check_counts(mc_runs, duration, mc_duration, args.workers)
    if scenario.plant.name != "ode":
        from ...base.errors import ScenarioError

        raise ScenarioError("plant.name", scenario.plant.name, "'ode' (the Monte-Carlo batches need it)")
    ranges = mc.parse_draws(args.draw)
    check_seed(args.seed)
    out = check_output_folder(args.out or "runs/triggers", NAME, legacy=FILES)
    spec, mc_spec = (tp.QUICK, tp.QUICK) if args.quick else (tp.FULL, tp.MC_GRID)
    progress = None if (args.json or args.no_progress) else ProgressBar("triggers")
    results = tp.run(
        scenario,
        spec,
        mc_spec,
        duration,
        mc_runs,
        mc_duration,
        ranges,
        args.seed,
        workers=args.workers,
        progress=progress,
    )
    from ...base.params import to_table

    seed = scenario.simulation.seed if args.seed is None else args.seed
    notes = {
        "paper": f"Scenario {scenario.source} {' '.join(args.overrides)}, its own start, {duration:g} s; "
        f"thresholds scaled from Table 3 (j = {list(tp.table3(scenario)['j'])}, "
        f"jbar = {list(tp.table3(scenario)['j_bar'])}).",
        "montecarlo": f"{mc_runs} random starts per point (draws {to_table(ranges)}, seed {seed}), the same "
        f"at every point, {mc_duration:g} s each; means over the completed runs.",
    }
    md = tp.markdown(results, notes)
    flat = [
        {"study": study, **{k: (json.dumps(v) if isinstance(v, dict) else v) for k, v in r.items()}}
        for study, rows in results.items()
        for r in rows
    ]
    verdicts = {study: tp.verdict(rows) for study, rows in results.items()}
    report = {
        "study": {
            "kind": "triggers",
            "scenario": scenario.source,
            "overrides": list(args.overrides),
            "duration": duration,
            "mc_runs": mc_runs,
            "mc_duration": mc_duration,
            "draw": to_table(ranges),
            "seed": seed,
            "quick": bool(args.quick),
        },
        "verdict": verdicts,
        "points": results,
    }
    with folder(
        out, report_replaced, kind=NAME, command=f"auv-track {NAME}", legacy=FILES
    ) as tmp:  # the folder as a unit
        mc.write_csv(tmp / "triggers.csv", flat)
        (tmp / "triggers.json").write_text(json.dumps(report, indent=2, allow_nan=False) + "\n")
        (tmp / "triggers.md").write_text(md)
        tp.figure(tmp / "triggers.png", results, "The event trigger's price: transmissions against tracking")
    if args.json:
        print_json(verdicts)
    else:
        print(md)
        print(f"saved to {out}/ (triggers.md, triggers.csv, triggers.json, triggers.png)", file=sys.stderr)
    return EXIT_OK
