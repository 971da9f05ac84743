"""``auv-track tune``: a scenario's gains tuned by optuna on envelope starts (docs/tune.md).

Writes into ``--out``: ``study.db`` (the optuna study, SQLite, unless ``--storage`` names another
database), ``tuned.toml`` (the scenario with the tuned values, for ``auv-track run --scenario``),
``tune.md`` and ``tune.json`` (the best trials, parameter importances, the held-out check) and
``pareto.png``.  Rerunning the same command resumes a tune that was killed.
"""

from __future__ import annotations

import contextlib
import json
import os
import shlex
import sys
import tomllib
from pathlib import Path

from ...base.atomic import check_output_folder, record, replacing, write_text
from ...base.errors import EXIT_OK, ScenarioError
from ._common import ProgressBar, add_engine_argument, add_scenario_arguments, print_json, scenario_from_args
from ._study import add_executor_argument, check_seed, scenario_name

NAME = "tune"
HELP = "tune scenario keys (gains, thresholds) with optuna on envelope starts; tuned.toml, tune.md, pareto.png"
FILES = (
    "study.db",
    "study.db-journal",
    "study.db-wal",
    "study.db-shm",
    "tuned.toml",
    "tune.md",
    "tune.json",
    "pareto.png",
)
DEFAULT_TRIALS = 50
DEFAULT_STARTS = 20
DEFAULT_HOLDOUT = 50


def add_arguments(p, study_name: bool = True):
    add_scenario_arguments(p)
    p.add_argument(
        "--space",
        metavar="FILE",
        required=True,
        help="TOML file with the [space] table (examples: examples/tune/*.toml)",
    )
    p.add_argument(
        "--objective",
        metavar="FILE",
        default=None,
        help="TOML file with the [objective] table (default: the mean distance to p_h; may be the --space file)",
    )
    p.add_argument(
        "--trials", type=int, default=DEFAULT_TRIALS, help=f"finished trials to reach (default {DEFAULT_TRIALS})"
    )
    p.add_argument(
        "--starts", type=int, default=DEFAULT_STARTS, help=f"envelope starts per trial (default {DEFAULT_STARTS})"
    )
    p.add_argument(
        "--holdout",
        type=int,
        default=DEFAULT_HOLDOUT,
        help=f"held-out starts for the check, never tuned on (default {DEFAULT_HOLDOUT}; 0: no check)",
    )
    p.add_argument(
        "--duration", type=float, default=None, metavar="S", help="horizon of every run (default the scenario's)"
    )
    p.add_argument(
        "--draw",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="range of the start draws (as for montecarlo; default its ranges)",
    )
    p.add_argument(
        "--seed", type=int, default=None, help="draw and sampler seed (default the scenario's simulation.seed)"
    )
    p.add_argument(
        "--sampler",
        choices=("auto", "cmaes", "tpe", "random"),
        default="auto",
        help="optuna sampler (auto: multivariate TPE, chosen by measurement: benchmarks/compare_samplers.py)",
    )
    p.add_argument("--batch", type=int, default=None, help="trials per generation (default 8); the trials depend on it")
    p.add_argument(
        "--workers", type=int, default=None, help="worker processes (default one per CPU; 1: in this process)"
    )
    add_executor_argument(p)
    p.add_argument(
        "--storage",
        metavar="URL",
        default=None,
        help="SQLAlchemy URL of the study's database (default sqlite:///OUT/study.db)",
    )
    if study_name:
        p.add_argument("--study-name", default="tune", help="the study's name in the database (default 'tune')")
    p.add_argument("--out", metavar="DIR", default=None, help="output folder (default runs/tune-SCENARIO)")
    add_engine_argument(p)
    p.add_argument("--json", action="store_true", help="print the report JSON on stdout")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def _read_table(path, table: str, field: str):
    if path is None:
        return None
    file = Path(path)
    if not file.is_file():
        raise ScenarioError(field, path, "an existing TOML file")
    try:
        doc = tomllib.loads(file.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as err:
        raise ScenarioError(field, path, f"a readable TOML file ({err})") from None
    if table not in doc:
        raise ScenarioError(field, path, f"a TOML file with a [{table}] table")
    return doc[table]


@contextlib.contextmanager
def trial_pool(executor_spec, workers: int):
    """What the trials run on: ``--executor``'s executor, or without one a local process pool of
    ``workers`` (a generation's trials in parallel), shut down with the command; one worker: this process."""
    from ...io.executors import open_executor

    with open_executor(executor_spec, workers) as executor:
        if executor is not None or workers <= 1:
            yield executor
            return
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(max_workers=workers) as pool:
            yield pool


def check_args(args):
    from ...io.executors import parse_executor

    parse_executor(args.executor)
    for name, low in (("--trials", 1), ("--starts", 1), ("--holdout", 0), ("--workers", 1), ("--batch", 1)):
        value = getattr(args, name[2:])
        if value is not None and value < low:
            raise ScenarioError(name, value, f"an integer >= {low}")
    check_seed(args.seed)
    if args.duration is not None and not args.duration > 0:
        raise ScenarioError("--duration", args.duration, "a horizon > 0 s")


def build_config(args, scenario, dims=None):
    """The tune's configuration from the options; ``dims`` given (the trigger comparison's families each
    have their own): the --space file is not read here."""
    from ...studies import montecarlo as mc
    from ...studies import tune

    if dims is None:
        dims = tune.parse_space(_read_table(args.space, "space", "--space"), scenario)
    objective = tune.parse_objective(_read_table(args.objective, "objective", "--objective"))
    ranges = mc.parse_draws(args.draw)
    seed = scenario.simulation.seed if args.seed is None else args.seed
    mc.draw_runs(scenario, 1, ranges, seed)  # a draw the scenario cannot take is bad input now
    return tune.TuneConfig(
        scenario=scenario.to_dict(),
        dims=dims,
        objective=objective,
        ranges=ranges,
        n_starts=args.starts,
        seed=seed,
        sampler=args.sampler,
        batch=args.batch or tune.DEFAULT_BATCH,
        engine=args.engine,
        source=scenario.source,
    )


def main(args) -> int:
    from ...studies import tune

    check_args(args)
    try:
        import optuna  # noqa: F401
    except ImportError as err:
        raise ScenarioError("tune", "optuna", f"the optuna package (pip install 'auv-mujoco[tune]'; {err})") from None
    if args.duration is not None:
        args.overrides.append(("simulation.duration", args.duration))
    scenario = scenario_from_args(args)
    out = check_output_folder(args.out or str(Path("runs") / f"tune-{scenario_name(scenario)}"), NAME)
    config = build_config(args, scenario)
    # every name goes into the folder's manifest before it is written (base.atomic.record): a tune killed
    # mid-trial leaves a folder the same command resumes in, and nothing the manifest does not name
    record(out, [f for f in FILES if args.storage is None or not f.startswith("study.db")], NAME)
    storage = tune.open_storage(args.storage or f"sqlite:///{(out / 'study.db').resolve()}")
    progress = None if (args.json or args.no_progress) else ProgressBar("tune")  # tqdm's rate and ETA per trial
    with trial_pool(args.executor, args.workers or os.cpu_count() or 1) as pool:
        config = tune.set_bounds(config, executor=pool)  # the constraints' bounds: the scenario as given
        tune.open_study(config, storage, args.study_name)  # another tune's study there is bad input, before running
        result = tune.run_tune(config, args.trials, storage, args.study_name, pool, progress)
        report = tune.report(result, args.holdout, pool)
    argv = getattr(args, "_argv", None)
    command = None if argv is None else "auv-track " + shlex.join(str(a) for a in argv)
    write_text(out / "tuned.toml", tune.tuned_toml(result, report, command))
    write_text(out / "tune.json", json.dumps(report, indent=2, allow_nan=False) + "\n")
    write_text(out / "tune.md", tune.markdown(report))
    with replacing(out / "pareto.png") as tmp:
        tune.pareto_figure(tmp, result.study, config.objective, result.study.trials[report["best"]["number"]])
    if args.json:
        print_json(report)
    else:
        print(tune.markdown(report))
        print(f"saved to {out}/ (study.db, tuned.toml, tune.md, tune.json, pareto.png)", file=sys.stderr)
    return EXIT_OK
