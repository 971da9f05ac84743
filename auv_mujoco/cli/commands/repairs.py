"""``auv-track repairs``: the ablation of the repairs (docs/diagnosis.md)."""

from __future__ import annotations

import sys
from concurrent.futures import ProcessPoolExecutor

from ...base.atomic import check_output_file, check_output_folder, record, write_text
from ...base.errors import ScenarioError
from ._common import ProgressBar, print_json

NAME = "repairs"


def diagnosis_legacy(name: str) -> bool:
    """What `repairs --figures` wrote before folders had a manifest: its PNGs."""
    return "/" not in name and name.endswith(".png")


HELP = "measure each repair of the paper's controller alone and left out (the ablation table)"


def add_arguments(p):
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="SECTION.KEY=VALUE",
        help="override applied to every run (e.g. simulation.duration=20)",
    )
    p.add_argument("--workers", type=int, default=2, help="worker processes (default 2)")
    p.add_argument("--out", metavar="FILE.md", help="also write the tables to this Markdown file")
    p.add_argument("--json", action="store_true", help="print every run's summary as JSON")
    p.add_argument(
        "--varied",
        type=int,
        default=0,
        metavar="N",
        help="also run the leave-one-out ablation on 3N + 2 varied starts (acceptance.varied_cases)",
    )
    p.add_argument(
        "--envelope",
        type=int,
        default=0,
        metavar="N",
        help="also measure the issue-10 mechanisms alone and left out on N Monte-Carlo starts of the "
        "acceptance envelope (acceptance.run_envelope)",
    )
    p.add_argument("--figures", metavar="DIR", help="also write the diagnosis figures here")


def main(args) -> int:
    from ...schema.scenario import apply_overrides, load_scenario, parse_value
    from ...studies.repairs import (
        ablation,
        ablation_runs,
        envelope_ablation,
        envelope_ablation_markdown,
        leave_one_out_varied,
        markdown,
        paper_comparison_markdown,
        repairs_markdown,
        varied_markdown,
    )

    if args.workers < 1:
        raise ScenarioError("--workers", args.workers, "an integer >= 1")
    if args.varied < 0:
        raise ScenarioError("--varied", args.varied, "an integer >= 0 (0: no varied starts)")
    if args.envelope is not None and args.envelope < 0:  # else acceptance's own check named its --runs
        raise ScenarioError("--envelope", args.envelope, "an integer >= 0 (0: no envelope tier)")
    if args.out is not None:
        check_output_file(args.out, "--out", (".md",))
    if args.figures is not None:
        # written file by file; the folder may hold only what an earlier `repairs --figures` wrote
        check_output_folder(args.figures, NAME, "--figures", legacy=diagnosis_legacy)
    overrides = []
    for item in args.overrides:
        if "=" not in item:
            raise ScenarioError("--set", item, "section.key=value, e.g. simulation.duration=20")
        key, _, text = item.partition("=")
        overrides.append((key.strip(), parse_value(text.strip())))
    apply_overrides({}, overrides)  # the key's form, then every run's scenario, before any run starts
    for _, name, ov in ablation_runs(overrides):
        load_scenario(name, list(ov))
    if args.figures is not None:
        from ...studies.diagnosis import DIAGNOSIS_RUNS

        for name, ov in DIAGNOSIS_RUNS.values():  # the figures' runs too
            load_scenario(name, list(ov))
    progress = None if args.json else ProgressBar("ablation")
    ex = ProcessPoolExecutor(args.workers) if args.workers > 1 else None
    try:
        rows = ablation(overrides, executor=ex, progress=progress)
        text = (
            "## The paper, its literal reading and the repaired default\n\n"
            + paper_comparison_markdown(rows)
            + "\n\n## Repairs\n\n"
            + repairs_markdown()
            + "\n\n## Ablation on the paper scenario\n\n"
            + markdown(rows)
            + "\n"
        )
        if args.varied:
            varied = leave_one_out_varied(args.varied, executor=ex, progress=ProgressBar("varied starts"))
            text += "\n## Leave-one-out on varied starts (20 s runs)\n\n" + varied_markdown(varied) + "\n"
        if args.envelope:
            env = envelope_ablation(args.envelope, workers=args.workers, progress=ProgressBar("envelope"))
            text += (
                "\n## The issue-10 mechanisms on the acceptance envelope (20 s runs)\n\n"
                "Positions ±5 m, yaw ±π, pitch ±0.3 rad, velocities ±0.3, random disturbance phase, "
                "Δ ~ U[0, 0.3] at every sample (`auv-track acceptance`'s Monte-Carlo tier); each mechanism "
                "alone on top of the earlier default (pursuit of p_h + L t) and left out of the default.\n\n"
                + envelope_ablation_markdown(env, args.envelope)
                + "\n"
            )
    finally:
        if ex is not None:
            ex.shutdown()
    if args.out:
        write_text(args.out, text)
    if args.figures:
        from ...studies.diagnosis import write_figures

        record(args.figures, [], NAME, f"auv-track {NAME} --figures")  # each figure is named before it is written
        for path in write_figures(args.figures, kind=NAME):
            print(f"wrote {path}", file=sys.stderr)
    if args.json:
        print_json({label: s for label, s in rows})
    else:
        print(text)
    return 0
