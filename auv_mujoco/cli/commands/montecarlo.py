"""``auv-track montecarlo``: N runs with random initial conditions, disturbance phases and Delta seeds."""

from __future__ import annotations

from pathlib import Path

from ...base.errors import EXIT_OK
from ...base.params import to_table
from ._common import ProgressBar, add_scenario_arguments, print_json, scenario_from_args
from ._study import add_study_arguments, batch_options, check_study_args, report, scenario_name, study_out

NAME = "montecarlo"
HELP = (
    "Monte-Carlo study: N random runs of a scenario; runs.csv, summary.json, summary.md and the figures "
    "settling_time.png, success_geometry.png"
)


def add_arguments(p):
    add_scenario_arguments(p, plant=False)
    add_study_arguments(p, 100, "number of runs (default 100)")
    p.add_argument("--no-figures", action="store_true", help="do not draw the figures (the tables only)")


def main(args) -> int:
    from ...io.executors import open_executor
    from ...studies import montecarlo as mc

    check_study_args(args)
    scenario = scenario_from_args(args)
    out = study_out(args, str(Path("runs") / f"montecarlo-{scenario_name(scenario)}"))
    ranges = mc.parse_draws(args.draw)
    progress = None if (args.json or args.no_progress) else ProgressBar("montecarlo")
    with open_executor(args.executor, args.workers) as executor:
        study = mc.run_montecarlo(
            scenario,
            args.runs,
            ranges,
            args.seed,
            **batch_options(args, executor, progress, out),
        )
    table = mc.rows(study.runs, study.summaries)
    stats = mc.statistics(table)
    stats["study"] = {
        "kind": "montecarlo",
        "scenario": scenario.source,
        "overrides": [str(o) for o in args.overrides],
        "draw": to_table(ranges),
        "seed": scenario.simulation.seed if args.seed is None else args.seed,
        "chunk_size": study.chunk_size,
        "executor": args.executor,
        "batch_wall_time_s": study.wall_time_s,
    }
    paths = mc.save_outputs(
        out,
        table,
        stats,
        f"Monte-Carlo: {args.runs} runs of {scenario.source}",
        study.log,
        study.log_samples,
        study.layout,
        scenario.simulation.dt,
        report=report,
        command="auv-track montecarlo",
        scenario=None if args.no_figures else scenario,
    )
    if args.json:
        print_json(stats)
    else:
        print(mc.markdown(stats, f"Monte-Carlo: {args.runs} runs of {scenario.source}").split("\n\nStatistics")[0])
        print(f"\nsaved to {out}/ ({', '.join(p.name for p in paths.values())})")
    return EXIT_OK
