"""``auv-track robustness``: the paper's controller on the paper vehicle and REMUS 100 under
current, sensor noise and actuator lag, Monte-Carlo over starts (auv_mujoco/studies/robustness.py)."""

from __future__ import annotations

import contextlib

from ...base.atomic import check_output_folder, record, replacing
from ...base.errors import EXIT_OK, ScenarioError
from ._common import ProgressBar

NAME = "robustness"
HELP = (
    "robustness study: {paper, remus100} x {no current, 0.3 m/s constant, 0.6 m/s Gauss-Markov} x "
    "{noise off, on} x {ideal, lagged actuators}, Monte-Carlo over starts; table, CSV and figure"
)
OUT_FILES = ("robustness.md", "robustness.csv", "robustness.png")


def add_arguments(p):
    p.add_argument("--starts", type=int, default=4, help="Monte-Carlo starts per grid point (default 4)")
    p.add_argument(
        "--radius",
        type=float,
        default=2.0,
        help="start positions within this distance (m) of the scenario's (default 2)",
    )
    p.add_argument(
        "--success-distance",
        type=float,
        default=1.0,
        help="success: completed, mean distance to p_h over the last half below this (m; default 1)",
    )
    p.add_argument("--vehicles", default="paper,remus100", help="comma-separated subset of paper,remus100")
    p.add_argument(
        "--duration",
        action="append",
        default=[],
        metavar="VEHICLE=S",
        help="override a vehicle's run duration (s), e.g. paper=20",
    )
    p.add_argument("--out", metavar="DIR", required=True, help="results folder")
    p.add_argument("--no-progress", action="store_true")


def main(args) -> int:
    from ...studies.robustness import VEHICLES, StudySettings, figure, run_study, table_markdown, write_csv

    if args.starts < 1 or args.starts > 10000:
        raise ScenarioError("--starts", args.starts, "an integer from 1 to 10000")
    if not args.radius >= 0:
        raise ScenarioError("--radius", args.radius, "a distance >= 0 (m)")
    if not args.success_distance > 0:
        raise ScenarioError("--success-distance", args.success_distance, "a distance > 0 (m)")
    vehicles = tuple(v.strip() for v in args.vehicles.split(",") if v.strip())
    for v in vehicles:
        if v not in VEHICLES:
            raise ScenarioError("--vehicles", args.vehicles, "a comma-separated subset of " + ",".join(VEHICLES))
    durations = {}
    for item in args.duration:
        v, _, s = item.partition("=")
        try:
            durations[v] = float(s)
        except ValueError:
            durations[v] = -1.0
        if v not in VEHICLES or not durations[v] > 0:
            raise ScenarioError("--duration", item, "VEHICLE=SECONDS with VEHICLE in " + ",".join(VEHICLES))
    # before simulating: exit 2 promises that nothing was simulated; the folder may hold only what an
    # earlier robustness study wrote (its manifest.json names it)
    out = check_output_folder(args.out, NAME, legacy=OUT_FILES)
    settings = StudySettings(
        starts=args.starts,
        start_radius=args.radius,
        success_distance=args.success_distance,
        vehicles=vehicles,
        duration=durations,
    )
    progress = None if args.no_progress else ProgressBar("robustness")
    points = run_study(settings, progress)
    table = table_markdown(points)
    # All three or none: each is written beside its target and renamed into place only once all three are
    # written.  After simulating, an OSError (the disk filled) is not bad input: cli.main exits 5, the
    # temporary files are removed and earlier results are left as they were.
    record(out, OUT_FILES, NAME, f"auv-track {NAME}")  # named before they are written
    with contextlib.ExitStack() as stack:
        md, csv, png = (stack.enter_context(replacing(out / name)) for name in OUT_FILES)
        md.write_text(table + "\n", encoding="utf-8")
        write_csv(points, csv)
        figure(points, png)
    print(table)
    print(f"\nsaved to {out}/ ({', '.join(OUT_FILES)})")
    return EXIT_OK
