"""Arguments and helpers shared by several subcommands."""

from __future__ import annotations

import json
import sys
from pathlib import Path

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
    """A one-line progress bar on stderr, drawn only on a terminal."""

    def __init__(self, label: str, enabled: bool | None = None, stream=None):
        self.stream = stream or sys.stderr
        self.enabled = self.stream.isatty() if enabled is None else enabled
        self.label = label
        self._last = -1

    def __call__(self, done: int, total: int, note: str = ""):
        if not self.enabled or total <= 0:
            return
        pct = int(100 * done / total)
        if pct == self._last and done != total:
            return
        self._last = pct
        width = 30
        fill = int(width * done / total)
        self.stream.write(f"\r{self.label} [{'#' * fill}{'.' * (width - fill)}] {pct:3d}% {note}")
        if done >= total:
            self.stream.write("\n")
        self.stream.flush()
