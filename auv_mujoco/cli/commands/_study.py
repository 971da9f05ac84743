"""Arguments shared by ``montecarlo``, ``sweep`` and ``pt-study``."""

from __future__ import annotations

import sys
from pathlib import Path

from ...base.atomic import check_output_folder
from ...base.errors import ScenarioError
from ._common import add_engine_argument

MAX_RUNS = 10**6
RESUME = ".resume"  # studies.resume.FOLDER, base.atomic.SCRATCH (the cli imports no numpy before it must)
# what each command wrote into its folder before folders had a manifest: a folder without one that holds
# only these names is that command's earlier output (base.atomic.check_output_folder's ``legacy``)
LEGACY_FILES = {
    "montecarlo": ("runs.csv", "summary.json", "summary.md", "logs.npz"),
    "sweep": ("runs.csv", "summary.json", "summary.md", "logs.npz"),
    "pt-study": ("runs.csv", "pt_study.json", "pt_study.md", "pt_study.png"),
    "reach": ("reach.csv", "reach.json", "reach.md", "reach.png"),
}


def add_study_arguments(p, runs_default: int, runs_help: str, logs: bool = True):
    """The shared options; ``logs=False`` leaves out --log-every (a command that writes no logs.npz)."""
    p.add_argument("--runs", type=int, default=runs_default, metavar="N", help=runs_help)
    p.add_argument(
        "--draw",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        # self-contained: the installed package ships no docs/ page to point at
        help="a random draw's range (repeatable): position (m), pitch, yaw (rad) and velocity (m/s, rad/s) are "
        "half-widths of uniform draws around the scenario's initial state, phase (s) the width of the "
        "disturbance phase's draw [0, phase); e.g. --draw position=1 --draw yaw=0.2",
    )
    p.add_argument(
        "--seed",
        type=int,
        default=None,
        help="study seed (default: the scenario's simulation.seed); run i draws from rng([seed, i])",
    )
    p.add_argument(
        "--workers", type=int, default=None, help="worker processes (default: one per CPU; 1: in this process)"
    )
    add_executor_argument(p)
    p.add_argument(
        "--chunk",
        type=int,
        default=None,
        metavar="RUNS",
        help="runs per batch (default 500); results do not depend on --workers",
    )
    if logs:
        p.add_argument(
            "--log-every",
            type=int,
            default=0,
            metavar="SAMPLES",
            help="also save every SAMPLES-th log row of every run to logs.npz (default 0: no logs)",
        )
    p.add_argument("--out", metavar="DIR", default=None, help="output folder")
    add_engine_argument(p)
    p.add_argument("--json", action="store_true", help="print the summary JSON on stdout")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def add_executor_argument(p):
    from ...io.executors import HELP

    p.add_argument("--executor", default="process", metavar="KIND[=ADDRESS]", help=HELP)


def check_study_args(args):
    from ...io.executors import parse_executor

    parse_executor(args.executor)  # bad input before anything runs
    if args.runs is None or args.runs < 1:
        raise ScenarioError("--runs", args.runs, "an integer >= 1")
    if args.workers is not None and args.workers < 1:
        raise ScenarioError("--workers", args.workers, "an integer >= 1")
    if args.chunk is not None and args.chunk < 1:
        raise ScenarioError("--chunk", args.chunk, "an integer >= 1")
    log_every = getattr(args, "log_every", None)
    if log_every is not None and log_every < 0:
        raise ScenarioError("--log-every", log_every, "an integer >= 0 (0: no logs)")
    if args.runs > MAX_RUNS:
        raise ScenarioError("--runs", args.runs, f"at most {MAX_RUNS} (every run's summary row is held in memory)")
    check_seed(args.seed)
    if args.out is not None:
        check_output_folder(args.out, args.command, legacy=LEGACY_FILES.get(args.command, ()))


def batch_options(args, executor, progress, out=None) -> dict:
    """The keyword arguments that ``add_study_arguments``'s options give
    ``montecarlo.run_montecarlo`` and ``sweep.run_sweep``; ``out``: the output folder, whose ``.resume/``
    keeps the finished chunks until the outputs are saved (``studies/resume.py``)."""
    from ...studies.resume import Store

    return dict(
        resume=None if out is None else Store(Path(out) / RESUME, kind=args.command),
        executor=executor,
        workers=args.workers,
        chunk_size=args.chunk,
        log_every=getattr(args, "log_every", None) or None,
        progress=progress,
        engine=args.engine,
    )


def check_seed(seed, field="--seed"):
    """numpy's generators take seeds >= 0 (a negative one raised ValueError after the options were read);
    at most simulation.seed's 2^63 - 1 (TOML's largest integer: the seed may be saved in a scenario.toml)."""
    from ...schema.scenario import MAX_SEED

    if seed is not None and not 0 <= seed <= MAX_SEED:
        raise ScenarioError(field, seed, f"an integer 0 ... {MAX_SEED} (2^63 - 1)")


def study_out(args, default: str) -> Path:
    """The output folder, checked before anything is simulated."""
    return check_output_folder(
        default if args.out is None else args.out, args.command, legacy=LEGACY_FILES.get(args.command, ())
    )


def report(message: str) -> None:
    print(message, file=sys.stderr)


def scenario_name(scenario) -> str:
    return Path(scenario.source.strip("<>").replace("embedded ", "")).stem
