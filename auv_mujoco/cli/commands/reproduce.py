"""``auv-track reproduce``: the paper's comparison study in one command.

Runs :data:`auv_mujoco.studies.study.RUNS` on the embedded scenarios, saves every
run's results folder under ``DIR/runs/<name>/``, and writes ``DIR/tables.md``,
one CSV per table and ``DIR/study.json`` (every number, the paper's beside).
The tables are printed as Markdown.  Exit code 0 even when runs fail: a
failed run is a result of the study, reported in its tables.
"""

from __future__ import annotations

import sys
import time

from ...base.atomic import check_output_folder, record
from ...base.errors import EXIT_OK, ScenarioError
from ._common import ProgressBar

NAME = "reproduce"
HELP = "run the paper's comparison study (Tables 4-6, random-Δ study, fixed bound, literal reading)"


def add_arguments(p):
    from ...base import registry

    p.add_argument(
        "--plant",
        choices=registry.plant_names(),
        default=None,
        help="plant backend for every run (default: each scenario's plant.name, 'ode')",
    )
    p.add_argument("--out", metavar="DIR", default="runs/study", help="results folder (default: runs/study)")
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="SECTION.KEY=VALUE",
        help="override a key in every run, e.g. --set simulation.duration=5 for a quick look",
    )
    p.add_argument(
        "--only",
        nargs="+",
        metavar="RUN",
        default=None,
        help="run only these runs of the study (names as in the tables' JSON)",
    )
    p.add_argument("--workers", type=int, default=2, help="worker processes (default 2)")
    from ._study import add_executor_argument

    add_executor_argument(p)
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--no-figures", action="store_true", help="do not write figures")


def main(args) -> int:
    from ...io.executors import open_executor, parse_executor
    from ...studies import study

    parse_executor(args.executor)
    runs = study.RUNS
    if args.only:
        known = {r.name for r in runs}
        for name in args.only:
            if name not in known:
                raise ScenarioError("--only", name, "one of " + ", ".join(r.name for r in runs))
        runs = tuple(r for r in runs if r.name in args.only)
    if args.workers < 1:
        raise ScenarioError("--workers", args.workers, "an integer >= 1")
    overrides = list(args.overrides)
    for run in runs:  # a bad scenario or override is bad input, caught before the pool starts
        study.run_scenario(run, args.plant, overrides)
    # before any run: the folder, its runs/<name>/ and figures/ included, may hold only what an earlier
    # reproduce wrote (their manifest.json files name it); written file by file, each atomically
    out = check_output_folder(args.out, NAME, legacy=study.legacy_name)
    record(out, [], NAME, f"auv-track {NAME}")
    record(out, [f"runs/{run.name}/" for run in runs], "run")  # each run's folder named before it is written
    progress = None if args.no_progress else ProgressBar("study runs")
    if progress is not None and not progress.enabled:  # not a terminal: no bar, no progress queue
        progress = None
    start = time.perf_counter()
    with open_executor(args.executor, args.workers) as executor:
        records = study.run_study(
            out,
            plant=args.plant,
            overrides=overrides,
            runs=runs,
            workers=args.workers,
            progress=progress,
            executor=executor,
        )
    wall = time.perf_counter() - start
    tables = study.build_tables(records)
    figures = "skipped (--no-figures)" if args.no_figures else study.write_figures(out, records)
    study.write_outputs(
        out,
        records,
        tables,
        extra={
            "plant": args.plant or "scenario default",
            "overrides": overrides,
            "wall_time_s": wall,
            "figures": figures,
        },
    )
    for t in tables:
        print(t.markdown())
    errors = [name for name, rec in records.items() if rec.get("summary") is None]
    for name in errors:
        print(f"run {name} raised: {records[name]['error']}", file=sys.stderr)
    print(
        f"{len(records)} runs in {wall:.1f} s; results in {out}/ (tables.md, *.csv, study.json, runs/); "
        f"figures {figures}"
    )
    return EXIT_OK
