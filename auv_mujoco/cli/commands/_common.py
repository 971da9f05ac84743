"""Arguments and helpers shared by several subcommands."""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path
from typing import Any

from ...base import registry


def add_scenario_arguments(parser, plant=True):
    parser.add_argument(
        "--scenario",
        metavar="FILE",
        help="scenario TOML file or embedded name (paper, paper-random, paper-literal); "
        "default: the embedded paper scenario",
    )
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="SECTION.KEY=VALUE",
        help="override a scenario key, the value parsed as TOML (repeatable), "
        "e.g. --set controller.Tc=2 --set 'actuators.limits=[100, 120, 120]'",
    )
    if plant:
        parser.add_argument(
            "--plant",
            choices=registry.plant_names(),
            default=None,
            help="plant backend (default: the scenario's plant.name, 'ode')",
        )


def add_engine_argument(parser):
    parser.add_argument(
        "--engine",
        choices=("compiled", "python"),
        default="compiled",
        help="closed loop: 'compiled' (numba kernel, the default) or 'python' (the loop over the "
        "component interfaces); a component without a compiled kernel (the MuJoCo plant, "
        "a plugin) runs in the Python loop either way",
    )


def scenario_from_args(args):
    from ...schema.scenario import load_scenario

    overrides = list(args.overrides)
    if getattr(args, "plant", None):
        overrides.append(("plant.name", args.plant))
    return load_scenario(args.scenario, overrides)


def scenario_stem(scenario) -> str:
    """The scenario's name: its file's stem, or the embedded scenario's name."""
    return Path(scenario.source.strip("<>").replace("embedded ", "")).stem


def default_run_folder(scenario) -> str:
    """runs/<scenario>-<plant>: one folder per scenario and plant, so that `run --plant mujoco` never
    replaces the analytic plant's run of the same scenario (issue 30)."""
    return str(Path("runs") / f"{scenario_stem(scenario)}-{scenario.plant.name}")


def print_json(obj):
    json.dump(obj, sys.stdout, indent=2, allow_nan=False)
    sys.stdout.write("\n")


class ProgressBar:
    """Progress on stderr, drawn by tqdm: its rate and ETA.

    On a terminal, one bar redrawn in place; elsewhere (a log file, CI, a pipe) a line per tenth of the
    work (``lines``), with the same counts, rate and ETA, so that a long study's log shows it moving without
    filling with carriage returns.  Called as ``progress(done, total, note)``, the callback the engine and
    the studies take; ``enabled=False`` draws nothing (``--no-progress``, ``--json``).
    """

    def __init__(self, label: str, enabled: bool = True, stream=None, lines: int = 10):
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.label = label
        self.lines = lines
        self.interactive = bool(getattr(self.stream, "isatty", lambda: False)())
        self._bar: Any = None  # tqdm's bar on a terminal
        self._start = 0.0
        self._line = -1  # the last tenth written as a line

    def __call__(self, done: int, total: int, note: str = ""):
        if not self.enabled or total <= 0:
            return
        from tqdm import tqdm  # on use: `auv-track --help` imports no more than the parser

        if self.interactive:
            bar = self._bar
            if bar is None or bar.total != total or bar.disable:
                bar = self._bar = tqdm(total=total, desc=self.label, file=self.stream, dynamic_ncols=True, leave=True)
            bar.set_postfix_str(note, refresh=False)
            bar.update(max(0, done - bar.n))
            if done >= total:
                bar.close()
            return
        now = time.monotonic()
        if self._line < 0 or done < self._line * total / self.lines:  # the first call, or a new loop
            self._start, self._line = now, 0
        tenth = self.lines if done >= total else int(self.lines * done / total)
        if tenth > self._line:
            self._line = tenth
            meter = tqdm.format_meter(done, total, now - self._start, prefix=self.label, postfix=note or None)
            self.stream.write(meter + "\n")
            self.stream.flush()
            if done >= total:
                self._line = -1  # the next call starts a new loop
