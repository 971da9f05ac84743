"""``auv-track hinf``: Theorem 1's H-infinity claim measured (docs/hinf.md).

Runs the disturbance families of :mod:`auv_mujoco.studies.hinf` through the closed
loop (with the scenario's trigger and untriggered), computes Z (32), omega
and the lumped f (8) from the logged signals, and writes ``hinf.md`` (the
tables), ``hinf.csv`` (one row per run), ``hinf.json`` and ``hinf.png``.
"""

from __future__ import annotations

import json
import math
import sys

from ...base.atomic import check_output_folder, folder
from ...base.errors import EXIT_OK, ScenarioError
from ._common import ProgressBar, add_scenario_arguments, print_json, scenario_from_args
from ._study import report as report_replaced

NAME = "hinf"
FILES = ("hinf.md", "hinf.csv", "hinf.json", "hinf.png")
DEFAULT_DURATION = 20.0
"""s: four settling times T_c of the default, and the longest sine period of the grid but one."""
HELP = "measure the empirical L2 gain from the disturbance to Z (32) against Upsilon; table and figure"


def add_arguments(p):
    add_scenario_arguments(p, plant=False)
    p.add_argument("--out", metavar="DIR", default=None, help="output folder (default runs/hinf)")
    p.add_argument(
        "--duration",
        type=float,
        default=None,
        metavar="S",
        help=f"horizon of every run (s); default {DEFAULT_DURATION:g} s, 8 s with --quick",
    )
    p.add_argument("--quick", action="store_true", help="one point per disturbance family (what the tests run)")
    p.add_argument("--workers", type=int, default=2, help="worker processes (default 2; 1: in this process)")
    p.add_argument("--json", action="store_true", help="print the verdict JSON on stdout")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def check_args(args, scenario):
    if args.workers is None or args.workers < 1:
        raise ScenarioError("--workers", args.workers, "an integer >= 1")
    if args.duration is not None and not (math.isfinite(args.duration) and 0 < args.duration <= 3600):
        raise ScenarioError("--duration", args.duration, "a number of seconds in (0, 3600]")
    if scenario.plant.name != "ode":
        raise ScenarioError("plant.name", scenario.plant.name, "'ode': the families drive the analytic plant")
    if getattr(scenario, "vehicle_model", "paper") == "remus100":
        raise ScenarioError("vehicle.model", "remus100", "the paper's vehicle (the families drive Eqs (4)-(5))")
    current = getattr(scenario, "current", None)
    if current is not None and current.active:
        raise ScenarioError("current", "active", "no current: the study's only disturbance is the family's omega")
    params = scenario.controller.params
    for key in ("lambda_z1", "lambda_z2", "upsilon"):
        if not hasattr(params, key):
            raise ScenarioError(
                "controller.name",
                scenario.controller.name,
                f"a controller with the H-infinity design of (45)-(47) (parameter {key})",
            )


def main(args) -> int:
    from ...studies import hinf

    scenario = scenario_from_args(args)
    check_args(args, scenario)
    out = check_output_folder(args.out or "runs/hinf", NAME, legacy=FILES)
    grid = hinf.QUICK_GRID if args.quick else hinf.Grid()
    duration = args.duration or (hinf.QUICK_DURATION if args.quick else DEFAULT_DURATION)
    progress = None if (args.json or args.no_progress) else ProgressBar("hinf")
    rows = hinf.run_study(scenario, grid, duration, workers=args.workers, progress=progress)
    verdicts = hinf.verdict(rows)
    p = scenario.controller.params
    note = (
        f"Scenario {scenario.source} {' '.join(args.overrides)}; horizon {duration:g} s, dt "
        f"{scenario.simulation.dt:g} s; Z (32) = (λ_z1 ξ_v, λ_z2 v_e,v) for v = u, q, r with λ_z1 = "
        f"{p.lambda_z1:g}, λ_z2 = {p.lambda_z2:g}; Υ = {p.upsilon:g}; uncertainty "
        f"{scenario.uncertainty.mode} Δ = {scenario.uncertainty.delta:g}; "
        f"{'--quick grid' if args.quick else 'full grid'}."
    )
    md = hinf.markdown(rows, verdicts, note)
    from ...studies.montecarlo import write_csv

    table = [{k: v for k, v in r.items() if k != "failure"} for r in rows]
    report = {
        "study": {
            "kind": "hinf",
            "scenario": scenario.source,
            "overrides": list(args.overrides),
            "duration": duration,
            "quick": bool(args.quick),
        },
        "verdict": verdicts,
        "runs": rows,
    }
    with folder(
        out, report_replaced, kind=NAME, command=f"auv-track {NAME}", legacy=FILES
    ) as tmp:  # the folder as a unit
        write_csv(tmp / "hinf.csv", table)
        (tmp / "hinf.json").write_text(json.dumps(report, indent=2, allow_nan=False) + "\n")
        (tmp / "hinf.md").write_text(md)
        hinf.figure(tmp / "hinf.png", rows, "Empirical L2 gains ω → Z (32) against Υ")
    if args.json:
        print_json(verdicts)
    else:
        print(md.split("### Every run")[0])
        print(f"saved to {out}/ (hinf.md, hinf.csv, hinf.json, hinf.png)", file=sys.stderr)
    return EXIT_OK
