"""``auv-track acceptance``: the repaired controller against the acceptance criteria."""

from __future__ import annotations

import sys
from concurrent.futures import ProcessPoolExecutor

from ...base.atomic import check_output_file, write_text
from ...base.errors import EXIT_OK, EXIT_RUN_FAILED, ScenarioError
from ...base.intervals import DEFAULT_LEVEL
from ...engine.metrics import json_float
from ._common import ProgressBar, print_json
from ._study import check_seed

NAME = "acceptance"
HELP = (
    "run the paper scenario (Delta = 0.1 and 3 random-Delta seeds), varied starts and the Monte-Carlo "
    "envelope tier, and check the acceptance criteria (auv_mujoco.studies.acceptance)"
)


def add_arguments(p):
    p.add_argument(
        "--per-reference",
        type=int,
        default=6,
        metavar="N",
        help="varied starts per reference (paper path, helix, line); default 6",
    )
    p.add_argument("--seed", type=int, default=2026, help="seed of the varied starts (default 2026)")
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="SECTION.KEY=VALUE",
        help="override applied to every case",
    )
    p.add_argument(
        "--mc-runs",
        type=int,
        default=1000,
        metavar="N",
        help="random starts of the Monte-Carlo envelope tier (default 1000; 0: skip the tier)",
    )
    p.add_argument("--mc-seed", type=int, default=2026, help="study seed of the envelope tier (default 2026)")
    p.add_argument(
        "--mc-duration", type=float, default=None, metavar="S", help="length (s) of each envelope run (default 20)"
    )
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--out", metavar="FILE.md", help="also write the Markdown table here")
    p.add_argument("--json", action="store_true")


def main(args) -> int:
    from ...schema.scenario import apply_overrides, load_scenario, parse_value
    from ...studies import acceptance as acc
    from ...studies.acceptance import markdown, paper_cases, run_cases, varied_cases

    if args.per_reference < 1:
        raise ScenarioError("--per-reference", args.per_reference, "an integer >= 1")
    if args.workers < 1:
        raise ScenarioError("--workers", args.workers, "an integer >= 1")
    check_seed(args.seed)
    if args.out is not None:
        check_output_file(args.out, "--out", (".md",))
    overrides = []
    for item in args.overrides:
        if "=" not in item:
            raise ScenarioError("--set", item, "section.key=value, e.g. simulation.duration=20")
        key, _, text = item.partition("=")
        overrides.append((key.strip(), parse_value(text.strip())))
    apply_overrides({}, overrides)
    if args.mc_runs < 0:
        raise ScenarioError("--mc-runs", args.mc_runs, "an integer >= 0 (0: no Monte-Carlo tier)")
    check_seed(args.mc_seed)
    duration = acc.ENVELOPE_DURATION if args.mc_duration is None else args.mc_duration
    if not duration > 0:
        raise ScenarioError("--mc-duration", args.mc_duration, "a duration > 0 s")
    cases = paper_cases() + varied_cases(args.per_reference, args.seed)
    for case in cases:  # every case's scenario is valid before any run starts
        load_scenario(case.scenario, list(case.overrides) + overrides)
    progress = None if args.json else ProgressBar("acceptance")
    if args.workers > 1:
        with ProcessPoolExecutor(args.workers) as ex:
            verdicts = run_cases(cases, overrides, progress=progress, executor=ex)
    else:
        verdicts = run_cases(cases, overrides, progress=progress)
    text = markdown(verdicts)
    baseline, _, _ = acc.paper_baseline_check(overrides)
    baseline_ok = all(ok for ok, _, _ in baseline.values())
    text += "\n\n" + acc.paper_baseline_markdown(baseline)
    envelope_ok = True
    envelope_report = None
    if args.mc_runs:
        mc_progress = None if args.json else ProgressBar("envelope")
        scenario, table = acc.run_envelope(
            args.mc_runs, args.mc_seed, overrides, duration, workers=args.workers, progress=mc_progress
        )
        Tc = scenario.controller.params.Tc
        checks = acc.judge_envelope(table, Tc)
        intervals = acc.envelope_intervals(table, Tc)
        boundary = acc.envelope_boundary(table, scenario, Tc)
        envelope_ok = all(ok for ok, _, _ in checks.values())
        draws = ", ".join(f"{k} ±{v:.3g}" for k, v in acc.ENVELOPE_DRAWS.items())
        envelope_report = {
            "runs": args.mc_runs,
            "seed": args.mc_seed,
            "duration": duration,
            "Tc": Tc,
            # JSON has no inf: null where a median or a bound is "not settled" / unbounded
            "checks": {
                k: {
                    "passed": ok,
                    "value": json_float(v) if isinstance(v, float) else v,
                    "target": t,
                    "interval": [json_float(x) for x in intervals[k]] if k in intervals else None,
                }
                for k, (ok, v, t) in checks.items()
            },
            "interval_level": DEFAULT_LEVEL,
            "boundary": boundary,
        }
        text += (
            f"\n\n## Monte-Carlo envelope tier\n\n{args.mc_runs} random starts (seed {args.mc_seed}; draws "
            f"{draws} about the paper's start, a random disturbance phase, Δ ~ U[0, 0.3] at every sample; "
            f"{duration:g} s runs, T_c = {Tc:g} s):\n\n"
            + acc.envelope_markdown(checks, boundary, args.mc_runs, Tc, intervals=intervals)
        )
    if args.out:
        header = (
            "# Acceptance of the repaired default\n\nGenerated by `auv-track acceptance "
            f"--per-reference {args.per_reference} --seed {args.seed} --mc-runs {args.mc_runs} "
            f"--mc-seed {args.mc_seed}`: the paper scenario, three random-Δ "
            f"seeds and {len(cases) - 4} varied starts, the paper scenario against the earlier default, and "
            "the Monte-Carlo envelope tier; criteria in `auv_mujoco/studies/acceptance.py` and "
            "[diagnosis.md](diagnosis.md).\n\n"
        )
        write_text(args.out, header + text + "\n")
    if args.json:
        print_json(
            {
                "cases": [
                    {"case": v.case.name, "passed": v.passed, "failed_checks": v.failed_checks, "summary": v.summary}
                    for v in verdicts
                ],
                "paper_vs_earlier_default": {
                    k: {"passed": ok, "default": a, "earlier": b} for k, (ok, a, b) in baseline.items()
                },
                "envelope": envelope_report,
            }
        )
    else:
        print(text)
    varied = [v for v in verdicts if not v.case.paper]
    paper_ok = all(v.passed for v in verdicts if v.case.paper)
    share = sum(v.passed for v in varied) / max(1, len(varied))
    print(
        f"paper scenario cases: {'all pass' if paper_ok else 'FAIL'}; varied starts: {share:.0%} pass "
        f"(criterion: >= 90%); paper scenario vs the earlier default: {'as good' if baseline_ok else 'WORSE'}"
        + ("" if not args.mc_runs else f"; envelope tier: {'all targets met' if envelope_ok else 'targets MISSED'}"),
        file=sys.stderr,
    )
    return EXIT_OK if paper_ok and share >= 0.9 and baseline_ok and envelope_ok else EXIT_RUN_FAILED
