"""``auv-track compare``: the proposed controller, Reference 1 and Reference 2, each tuned with the same
space, objective, budget and starts, on held-out starts beside the hand-tuned set (docs/tune.md).

Takes ``auv-track tune``'s options; writes ``study.db`` (one optuna study per method), ``compare.md``
and ``compare.json`` into ``--out``.  Rerunning the same command resumes it.

``--what triggers`` compares Table 6's trigger families instead (the proposed controller with the
scenario's gains): the ``--space`` file has one table per family (``[space.paper]``,
``[space.fixed-threshold]``, ``[space.dynamic-threshold]``, each of its own ``trigger.`` keys), every
family is tuned with the same objective, budget, starts and seed, the objective's ``constraints``
bounded by the hand-set paper trigger; writes ``study.db`` (a study ``trigger-<family>`` each),
``triggers.md``, ``triggers.json`` and ``triggers.png``.
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

from ...base.atomic import check_output_folder, record, replacing, write_text
from ...base.errors import EXIT_OK, ScenarioError
from ._common import ProgressBar, print_json, scenario_from_args
from ._study import scenario_name
from .tune import FILES as TUNE_FILES
from .tune import add_arguments as add_tune_arguments
from .tune import build_config, check_args, trial_pool

NAME = "compare"
HELP = "tune the proposed controller and References 1 and 2 alike; Tables 4-6 on held-out starts, hand-tuned beside"
FILES = TUNE_FILES + ("compare.md", "compare.json")
TRIGGER_FILES = tuple(f for f in TUNE_FILES if f.startswith("study.db")) + (
    "triggers.md",
    "triggers.json",
    "triggers.png",
)
WHAT = ("gains", "triggers")


def add_arguments(p):
    add_tune_arguments(p, study_name=False)
    p.add_argument(
        "--what",
        choices=WHAT,
        default="gains",
        help="gains: the three controllers' gains (Tables 4-6); triggers: Table 6's trigger families' thresholds "
        "(--space has one table per family: examples/tune/triggers.toml)",
    )
    p.add_argument(
        "--reference",
        choices=("paper", "fixed-threshold", "dynamic-threshold"),
        default=None,
        help="--what triggers: the hand-set family whose tracking bounds the objective's constraints "
        "(default paper, Table 6's proposed trigger)",
    )


def _bar(disabled: bool):
    """The commands' progress (``_common.ProgressBar``) over each method's trials in turn, as a
    ``progress(method, done, total)`` callable."""
    if disabled:
        return None
    bars: dict = {}

    def progress(method, done, total):
        bars.setdefault(method, ProgressBar(method))(done, total)

    return progress


def main(args) -> int:
    from ...studies import compare, tune

    check_args(args)
    try:
        import optuna  # noqa: F401
    except ImportError as err:
        raise ScenarioError(
            "compare", "optuna", f"the optuna package (pip install 'auv-mujoco[tune]'; {err})"
        ) from None
    if args.holdout < 1:
        raise ScenarioError("--holdout", args.holdout, "an integer >= 1 (the tables are on held-out starts)")
    if args.duration is not None:
        args.overrides.append(("simulation.duration", args.duration))
    scenario = scenario_from_args(args)
    if scenario.controller.name not in ("paper", "paper-v0", "paper-v1"):
        raise ScenarioError(
            "controller.name", scenario.controller.name, "the proposed controller (paper, paper-v0, paper-v1)"
        )
    if args.what == "triggers":
        return _triggers(args, scenario)
    if args.reference is not None:
        raise ScenarioError("--reference", args.reference, "only with --what triggers")
    out = check_output_folder(args.out or str(Path("runs") / f"compare-{scenario_name(scenario)}"), NAME)
    config = build_config(args, scenario)
    for _, controller, _ in compare.METHODS:  # every method's scenario is valid before anything runs
        tune.parse_space(
            {d.key: {"low": d.low, "high": d.high, "scale": d.scale} for d in config.dims},
            _scenario(compare.method_config(config, controller)),
        )
    # every name goes into the folder's manifest before it is written (base.atomic.record): a tune killed
    # mid-trial leaves a folder the same command resumes in, and nothing the manifest does not name
    record(out, [f for f in FILES if args.storage is None or not f.startswith("study.db")], NAME)
    storage = tune.open_storage(args.storage or f"sqlite:///{(out / 'study.db').resolve()}")
    for name, controller, _ in compare.METHODS:
        tune.open_study(compare.method_config(config, controller), storage, name)
    progress = _bar(args.json or args.no_progress)
    with trial_pool(args.executor, args.workers or os.cpu_count() or 1) as pool:
        rep = compare.run_compare(config, args.trials, storage, args.holdout, pool, progress)
    rep["study"] = {**config.fingerprint(), "trials": args.trials, "command": getattr(args, "_argv", None)}
    title = f"Tuned comparison: {args.trials} trials per method on {args.starts} starts of {scenario.source}"
    md = compare.markdown(rep, title)
    write_text(out / "compare.json", json.dumps(rep, indent=2, allow_nan=False) + "\n")
    write_text(out / "compare.md", md)
    return _printed(args, rep, md, out, "study.db, compare.md, compare.json")


def _printed(args, rep: dict, md: str, out, files: str) -> int:
    """The report on stdout (its JSON with --json, else its markdown), where it was saved on stderr."""
    if args.json:
        print_json(rep)
    else:
        print(md)
        print(f"saved to {out}/ ({files})", file=sys.stderr)
    return EXIT_OK


def _scenario(config):
    from ...schema.scenario import build_scenario

    return build_scenario(config.scenario, source=config.source)


def _triggers(args, scenario) -> int:
    """``--what triggers``: every input checked before anything runs, then the families in turn."""
    from ...studies import compare, tune
    from .tune import _read_table

    if scenario.trigger.name != compare.REFERENCE_FAMILY:
        raise ScenarioError(
            "trigger.name", scenario.trigger.name, "paper (the hand-set reference the trigger families are held to)"
        )
    spaces = compare.parse_trigger_spaces(_read_table(args.space, "space", "--space"), scenario)
    out = check_output_folder(args.out or str(Path("runs") / f"compare-triggers-{scenario_name(scenario)}"), NAME)
    config = build_config(args, scenario, dims=[])
    record(out, [f for f in TRIGGER_FILES if args.storage is None or not f.startswith("study.db")], NAME)
    storage = tune.open_storage(args.storage or f"sqlite:///{(out / 'study.db').resolve()}")
    progress = _bar(args.json or args.no_progress)
    with trial_pool(args.executor, args.workers or os.cpu_count() or 1) as pool:
        rep = compare.run_compare_triggers(
            config,
            spaces,
            args.trials,
            storage,
            args.holdout,
            pool,
            progress,
            reference_family=args.reference or compare.REFERENCE_FAMILY,
        )
    argv = getattr(args, "_argv", None)
    rep["study"] = {**config.fingerprint(), "trials": args.trials, "command": argv}
    title = f"Triggers tuned alike: {args.trials} trials per family on {args.starts} starts of {scenario.source}"
    md = compare.triggers_markdown(rep, title)
    write_text(out / "triggers.json", json.dumps(rep, indent=2, allow_nan=False) + "\n")
    write_text(out / "triggers.md", md)
    with replacing(out / "triggers.png") as tmp:
        compare.triggers_figure(tmp, rep)
    return _printed(args, rep, md, out, "study.db, triggers.md, triggers.json, triggers.png")
