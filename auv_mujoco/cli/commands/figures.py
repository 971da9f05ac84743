"""``auv-track figures``: the paper's Figs 4-12 (PNG and PDF) from saved runs, without re-simulating."""

from __future__ import annotations

import re
import sys
from pathlib import Path

from ...base.atomic import check_output_folder, folder
from ...base.errors import EXIT_OK, ScenarioError
from ._common import print_json

NAME = "figures"
HELP = "draw the paper's figures (4-12) from one or several saved run folders (label = folder name)"


def add_arguments(p):
    p.add_argument(
        "run_dirs",
        nargs="+",
        metavar="RUN_DIR",
        help="results folders written by `auv-track run` (several: compared, labelled by folder name)",
    )
    p.add_argument("--out", metavar="DIR", help="output folder (default: RUN_DIR/figures, or ./figures for several)")
    p.add_argument(
        "--label",
        action="append",
        default=[],
        metavar="NAME",
        help="label of each RUN_DIR, in order (repeatable; default: the folder names)",
    )
    p.add_argument(
        "--primary",
        metavar="NAME",
        help="the run of the one-run figures 7-9, 11, 12 (default: "
        "'random' if given, else the first labelled 'proposed', "
        "else the first)",
    )
    p.add_argument(
        "--compare",
        action="append",
        metavar="NAME",
        help="a run of the comparison figures 4-6 (repeatable; default: proposed, reference-1, "
        "reference-2 where given, else every run without a fixed bound)",
    )
    p.add_argument(
        "--format",
        dest="formats",
        action="append",
        choices=("png", "pdf", "svg"),
        help="file type (repeatable; default: png and pdf)",
    )
    p.add_argument("--json", action="store_true", help="print the files written as JSON")


def figure_legacy(name: str) -> bool:
    """What `figures` wrote before folders had a manifest: its fig*.png/pdf/svg."""
    return re.fullmatch(r"fig\d\d[\w.-]*\.(png|pdf|svg)", name) is not None


def report(message: str) -> None:
    print(message, file=sys.stderr)


def load_runs(run_dirs, labels=()) -> dict:
    from ...engine.results import Results

    if labels and len(labels) != len(run_dirs):
        raise ScenarioError("--label", list(labels), f"one label per RUN_DIR ({len(run_dirs)})")
    runs = {}
    for i, d in enumerate(run_dirs):
        d = Path(d)
        if not (d / "results.npz").is_file() or not (d / "scenario.toml").is_file():
            raise ScenarioError("RUN_DIR", str(d), "a folder written by `auv-track run` (results.npz, scenario.toml)")
        r = Results.load(d)  # a damaged file is named with what is wrong with it (exit 2)
        if r.samples == 0:
            raise ScenarioError(
                "RUN_DIR",
                str(d),
                f"a run with at least one sample (this run failed at t = 0: {(r.failure or {}).get('reason')})",
            )
        label = labels[i] if labels else (d.resolve().name or str(d))
        if label in runs:
            label = f"{label} ({i + 1})"
        runs[label] = r
    return runs


def main(args) -> int:
    from ...base.figures import write_study_figures

    runs = load_runs(args.run_dirs, args.label)
    if args.primary is not None and args.primary not in runs:
        raise ScenarioError("--primary", args.primary, "one of " + ", ".join(runs))
    out_text = (
        args.out
        if args.out is not None
        else str(Path(args.run_dirs[0]) / "figures" if len(runs) == 1 else Path("figures"))
    )
    # the folder may hold only what an earlier `figures` wrote (its manifest.json names it); it is written
    # as a unit, so stale figures of an earlier call go with it
    out = check_output_folder(out_text, NAME, legacy=figure_legacy)
    for name in args.compare or ():
        if name not in runs:
            raise ScenarioError("--compare", name, "one of " + ", ".join(runs))
    with folder(out, report, kind=NAME, command=f"auv-track {NAME}", field="--out", legacy=figure_legacy) as tmp:
        drawn = write_study_figures(
            runs, tmp, primary=args.primary, compare=args.compare, formats=tuple(args.formats or ("png", "pdf"))
        )
    written = [out / p.relative_to(tmp) for p in drawn]
    if args.json:
        print_json({"out": str(out), "files": [str(p) for p in written]})
    else:
        print(f"wrote {len(written)} files to {out}/")
        for p in written:
            if p.suffix == ".png":
                print(f"  {p.name}")
    return EXIT_OK
