"""``auv-track run``: one closed-loop run, saved, summarised."""

from __future__ import annotations

import sys

from ...base.atomic import check_output_folder
from ...base.errors import EXIT_OK, EXIT_RUN_FAILED
from ...engine.results import RUN_FILES
from ._common import (
    ProgressBar,
    add_engine_argument,
    add_scenario_arguments,
    default_run_folder,
    print_json,
    scenario_from_args,
)

NAME = "run"
HELP = "run one scenario (default: the embedded paper scenario) and save its results"


def add_arguments(p):
    add_scenario_arguments(p)
    p.add_argument(
        "--out",
        metavar="DIR",
        default=None,
        help="results folder (default: runs/<scenario name>-<plant>, e.g. runs/paper-ode: a run on another plant "
        "or scenario never replaces this one)",
    )
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object on stdout")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_engine_argument(p)


def format_summary(s: dict, latest_arrival: float | None = None) -> str:
    def f(x, spec=".4g"):
        return "-" if x is None else format(x, spec)

    lines = []
    status = (
        "completed"
        if s["completed"]
        else (
            f"FAILED at t = {s['failure']['time']:.3f} s, channel {s['failure']['channel']}: {s['failure']['reason']}"
        )
    )
    lines.append(f"run {status}  ({s['samples']} samples, {s['wall_time_s']:.2f} s wall, plant {s['plant']})")
    lines.append("")
    lines.append(f"{'':30s} {'rho (m)':>12s} {'theta (rad)':>12s} {'phi (rad)':>12s}")
    for key, label in (
        ("mean_abs_error", "mean |error|"),
        ("max_abs_error_after_tc", "max |error| after T_c"),
        ("settling_time", "settling time (s)"),
    ):
        v = s[key]
        lines.append(f"{label:30s} {f(v['rho']):>12s} {f(v['theta']):>12s} {f(v['phi']):>12s}")
    lines.append("")
    lines.append(f"{'':30s} {'tau_u':>12s} {'tau_q':>12s} {'tau_r':>12s}")
    lines.append(f"{'triggers':30s} " + " ".join(f"{s['triggers'][c]:>12d}" for c in "uqr"))
    lines.append(f"{'saved':30s} " + " ".join(f"{f(s['saved'][c], '.2%'):>12s}" for c in "uqr"))
    lines.append(
        f"{'saturated fraction':30s} " + " ".join(f"{f(s['saturated_fraction'][c], '.2%'):>12s}" for c in "uqr")
    )
    lines.append("")
    d = s["distance_to_reference"]
    lines.append(
        f"distance to p_h: mean {f(d['mean'])} m, after T_c mean {f(d['mean_after_tc'])} m, "
        f"max {f(d['max_after_tc'])} m, settling time (metrics.distance_band) "
        f"{f(d['settling_time'])} s"
    )
    lines.append(
        f"bound violations: {s['bound_violations']}   reversing after T_c: "
        f"{f(s['reverse_fraction_after_tc'], '.2%')}   net yaw turns: {f(s['net_yaw_turns'], '.3f')} "
        f"(reference turns {f(s['reference_turns'], '.3f')})"
    )
    if s.get("capture") is not None:
        lines.append(capture_line(s["capture"], latest_arrival))
    return "\n".join(lines)


def capture_line(c: dict, latest_arrival: float | None) -> str:
    """What the planned capture did (the summary's capture record, engine/capture.py; ``latest_arrival``:
    ``capture.latest_arrival`` of the run's scenario)."""
    alone = c["controller_alone"]
    # None: later than the latest arrival (the prediction stops there) or never
    later = "never" if latest_arrival is None else f"later than {latest_arrival:g} s"
    predicted = later if alone is None else f"at {alone:.3f} s"
    if c["handover"] is not None or c["flight_samples"]:
        until = "to the end of the run" if c["handover"] is None else f"until the handover at {c['handover']:.3f} s"
        return (
            f"planned capture: flown {until} ({c['solves']} solves, {c['reached']} on p_h); the controller alone "
            f"was predicted on p_h {predicted}"
        )
    in_time = alone is not None and latest_arrival is not None and alone <= latest_arrival
    if c["engage"] == "late" and in_time and c["planned_arrival"] is None:
        return f"planned capture: not needed, the controller alone is predicted on p_h {predicted} (by {latest_arrival:g} s)"
    return f"planned capture: no plan by the latest arrival; the controller from t = 0 (alone: on p_h {predicted})"


def main(args) -> int:
    from ...engine.simulation import simulate

    scenario = scenario_from_args(args)
    # before simulating: exit 2 promises that nothing was simulated
    out = check_output_folder(default_run_folder(scenario) if args.out is None else args.out, "run", legacy=RUN_FILES)
    progress = None if (args.json or args.no_progress) else ProgressBar("simulating")
    results = simulate(scenario, progress=progress, engine=args.engine)
    # after simulating, an OSError (the disk filled) is not bad input: cli.main exits 5, and the folder is
    # written as a unit (atomic.folder), so an earlier run's stays as it was
    results.save(out, report=lambda message: print(message, file=sys.stderr), command="auv-track run")
    summary = results.summary()
    if args.json:
        print_json(summary)
    else:
        from ...engine.capture import latest_arrival

        print(format_summary(summary, latest_arrival(scenario)))
        print(f"\nresults saved to {out}/ (results.npz, scenario.toml, summary.json, manifest.json)")
    return EXIT_OK if results.completed else EXIT_RUN_FAILED
