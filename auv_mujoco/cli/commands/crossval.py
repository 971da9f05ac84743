"""``auv-track crossval``: the MuJoCo plant checked against the analytic plant."""

from __future__ import annotations

import sys

from ...base.errors import EXIT_OK, EXIT_RUN_FAILED, ScenarioError, SimulationFailure
from ._common import add_scenario_arguments, print_json, scenario_from_args

NAME = "crossval"
HELP = "cross-validate the MuJoCo plant against the analytic plant (open loop and closed loop)"


def add_arguments(p):
    add_scenario_arguments(p, plant=False)
    p.add_argument("--json", action="store_true", help="print the report as one JSON object on stdout")
    p.add_argument(
        "--no-closed-loop", action="store_true", help="skip the closed-loop comparison (two full runs of the scenario)"
    )


def main(args) -> int:
    from ...studies.crossval import crossval, format_report

    scenario = scenario_from_args(args)
    if scenario.vehicle_model != "paper-5dof":  # its cases set plant.model: name what the user did set
        raise ScenarioError(
            "vehicle.model",
            scenario.vehicle_model,
            "'paper-5dof' (crossval compares the paper vehicle's MuJoCo model with its analytic 5-DOF and "
            "roll-constrained models; there is no such comparison for this vehicle)",
        )

    def progress(name):
        if not args.json and sys.stderr.isatty():
            sys.stderr.write(f"  done: {name}\n")

    try:
        report = crossval(scenario, closed=not args.no_closed_loop, progress=progress)
    except SimulationFailure as err:  # an open-loop case diverged: nothing to compare
        print(
            f"auv-track crossval: a cross-validation run failed at t = {err.time} s ({err.channel}: "
            f"{err.reason}); no report",
            file=sys.stderr,
        )
        return EXIT_RUN_FAILED
    if args.json:
        print_json(report)
    else:
        print(format_report(report))
    return EXIT_OK if report["passed"] else EXIT_RUN_FAILED
