"""``auv-track sweep``: a grid over scenario keys, each point run (optionally with Monte-Carlo draws)."""

from __future__ import annotations

from pathlib import Path

from ...base.errors import EXIT_OK, ScenarioError
from ...base.params import to_table
from ._common import ProgressBar, add_scenario_arguments, print_json, scenario_from_args
from ._study import add_study_arguments, batch_options, check_study_args, report, scenario_name, study_out

NAME = "sweep"
HELP = "sweep a grid of scenario keys (e.g. --grid 'controller.Tc=[2, 5, 10]'); runs.csv, summary.json, summary.md"


def add_arguments(p):
    add_scenario_arguments(p, plant=False)
    p.add_argument(
        "--grid",
        action="append",
        default=[],
        metavar="KEY=VALUES",
        help="a swept key and a TOML list of its values (repeatable; the grid is the product), "
        "e.g. --grid 'controller.Tc=[2, 5, 10]' --grid 'disturbance.scale=[0, 1]'",
    )
    add_study_arguments(
        p,
        1,
        "runs per grid point (default 1: the point's scenario as is; more: Monte-Carlo draws, the same at every point)",
    )


def main(args) -> int:
    from ...io.executors import open_executor
    from ...studies import montecarlo as mc
    from ...studies import sweep

    check_study_args(args)
    if not args.grid:
        raise ScenarioError("--grid", None, "at least one KEY=VALUES, e.g. --grid 'controller.Tc=[2, 5, 10]'")
    scenario = scenario_from_args(args)
    out = study_out(args, str(Path("runs") / f"sweep-{scenario_name(scenario)}"))
    axes = [sweep.parse_axis(g) for g in args.grid]
    ranges = mc.parse_draws(args.draw) if (args.draw or args.runs > 1) else None
    sweep.point_scenarios(scenario, axes)  # validate every point before running any
    progress = None if (args.json or args.no_progress) else ProgressBar("sweep")
    with open_executor(args.executor, args.workers) as executor:
        result = sweep.run_sweep(
            scenario,
            axes,
            args.runs,
            ranges,
            args.seed,
            **batch_options(args, executor, progress, out),
        )
    stats = sweep.statistics(result)
    stats["study"] = {
        "kind": "sweep",
        "scenario": scenario.source,
        "overrides": [str(o) for o in args.overrides],
        "runs_per_point": args.runs,
        "draw": to_table(ranges) if ranges else None,
        "seed": scenario.simulation.seed if args.seed is None else args.seed,
    }
    title = f"Sweep of {', '.join(a.key for a in axes)} ({args.runs} run(s) per point, {scenario.source})"
    paths = sweep.save_outputs(out, result, stats, title, report=report, command="auv-track sweep")
    if args.json:
        print_json(stats)
    else:
        print(sweep.markdown(stats, title))
        print(f"saved to {out}/ ({', '.join(p.name for p in paths.values())})")
    return EXIT_OK
