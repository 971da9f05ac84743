"""``auv-track acceptance``: the repaired controller against the acceptance criteria."""

from __future__ import annotations

import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from ..errors import EXIT_OK, EXIT_RUN_FAILED
from ._common import ProgressBar, print_json

NAME = "acceptance"
HELP = ("run the paper scenario (Delta = 0.1 and 3 random-Delta seeds) and varied starts, and check "
        "the acceptance criteria (auv_mujoco.acceptance)")


def add_arguments(p):
    p.add_argument("--per-reference", type=int, default=6, metavar="N",
                   help="varied starts per reference (paper path, helix, line); default 6")
    p.add_argument("--seed", type=int, default=2026, help="seed of the varied starts (default 2026)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="SECTION.KEY=VALUE",
                   help="override applied to every case")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--out", metavar="FILE.md", help="also write the Markdown table here")
    p.add_argument("--json", action="store_true")


def main(args) -> int:
    from ..acceptance import markdown, paper_cases, run_cases, varied_cases
    from ..scenario import parse_value

    overrides = [(k, parse_value(v)) for k, _, v in (o.partition("=") for o in args.overrides)]
    cases = paper_cases() + varied_cases(args.per_reference, args.seed)
    progress = None if args.json else ProgressBar("acceptance")
    if args.workers > 1:
        with ProcessPoolExecutor(args.workers) as ex:
            verdicts = run_cases(cases, overrides, progress=progress, executor=ex)
    else:
        verdicts = run_cases(cases, overrides, progress=progress)
    text = markdown(verdicts)
    if args.out:
        Path(args.out).write_text(text + "\n")
    if args.json:
        print_json([{"case": v.case.name, "passed": v.passed, "failed_checks": v.failed_checks,
                     "summary": v.summary} for v in verdicts])
    else:
        print(text)
    varied = [v for v in verdicts if not v.case.paper]
    paper_ok = all(v.passed for v in verdicts if v.case.paper)
    share = sum(v.passed for v in varied) / max(1, len(varied))
    print(f"paper scenario cases: {'all pass' if paper_ok else 'FAIL'}; varied starts: {share:.0%} pass "
          f"(criterion: >= 90%)", file=sys.stderr)
    return EXIT_OK if paper_ok and share >= 0.9 else EXIT_RUN_FAILED
