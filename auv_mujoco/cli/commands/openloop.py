"""``auv-track openloop``: drive a vehicle with actuator commands from a CSV."""

from __future__ import annotations

from ...base.atomic import check_output_folder, record
from ...base.errors import EXIT_OK, EXIT_RUN_FAILED
from ._common import add_scenario_arguments

NAME = "openloop"
HELP = (
    "drive the scenario's vehicle with actuator commands from a CSV (REMUS: t, delta_r, delta_s, n; "
    "the paper's vehicle: t, tau_u, tau_q, tau_r), held row to row; write DIR/trajectory.csv"
)


def add_arguments(p):
    add_scenario_arguments(p)
    p.add_argument("--inputs", metavar="FILE.csv", required=True, help="the commands, one row per change")
    p.add_argument("--out", metavar="DIR", required=True, help="results folder (trajectory.csv)")


def main(args) -> int:
    import sys

    from ...studies.openloop import TRAJECTORY_COLUMNS, read_inputs, run_openloop, write_csv_atomic
    from ._common import scenario_from_args

    scenario = scenario_from_args(args)
    # before simulating: exit 2 promises that nothing was simulated; the folder may hold only what an
    # earlier openloop wrote (its manifest.json names it)
    out = check_output_folder(args.out, NAME, legacy=("trajectory.csv",))
    inputs = read_inputs(args.inputs, scenario)
    result = run_openloop(scenario, inputs)
    # after simulating, an OSError (the disk filled) is not bad input: cli.main exits 5, and an earlier
    # trajectory.csv stays as it was (written beside it, renamed into place)
    record(out, ["trajectory.csv"], NAME, f"auv-track {NAME}")  # named before it is written
    write_csv_atomic(out / "trajectory.csv", TRAJECTORY_COLUMNS, result.trajectory)
    rows = result.trajectory.shape[0]
    if result.completed:
        print(f"openloop completed: {rows} rows, plant {result.plant}; trajectory saved to {out}/trajectory.csv")
        return EXIT_OK
    f = result.failure
    assert f is not None
    print(
        f"openloop FAILED at t = {f['time']:.4f} s, channel {f['channel']}: {f['reason']}\n"
        f"{rows} rows saved to {out}/trajectory.csv",
        file=sys.stderr,
    )
    return EXIT_RUN_FAILED
