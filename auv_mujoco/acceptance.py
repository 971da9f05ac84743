"""Acceptance of a tracking controller: what the vehicle does, not only its errors.

A run passes when it completes with no bound violation and, after T_c,

* |rho_e - rho_d| <= 0.1 m and |theta_e|, |phi_e| <= 0.1 rad,
* the vehicle does not reverse (u < 0 on at most 1 % of the samples),
* it does not spin: |net yaw turns| < 1 where the reference itself turns
  less than half a turn,
* the trigger saves >= 90 % of the transmissions in every channel,

and, on the paper scenario, its mean distance to p_h is <= 0.3 m.  The
cases: the paper scenario (Delta = 0.1), the random-Delta scenario with
three seeds, and varied cases drawn from stated ranges (initial offsets up
to +-3 m per axis from p_h(0), initial yaw +-0.5 rad about the path's
heading, a helix and a straight line, T_c = 2 s and 10 s).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .scenario import load_scenario
from .simulation import simulate

ERROR_LIMITS = (0.1, 0.1, 0.1)
REVERSE_LIMIT = 0.01
SAVED_LIMIT = 0.9
PAPER_DISTANCE_LIMIT = 0.3
HALF_PI = 0.5 * math.pi

HELIX = {"reference.x": {"offset": 0.0, "rate": 0.0, "terms": [[10.0, 0.04, HALF_PI]]},
         "reference.y": {"offset": 0.0, "rate": 0.0, "terms": [[10.0, 0.04, 0.0]]},
         "reference.z": {"offset": 10.0, "rate": 0.05, "terms": []}}
LINE = {"reference.x": {"offset": 0.0, "rate": 0.5, "terms": []},
        "reference.y": {"offset": 0.0, "rate": 0.3, "terms": []},
        "reference.z": {"offset": 10.0, "rate": 0.05, "terms": []}}


@dataclass(frozen=True)
class Case:
    name: str
    scenario: str = "paper"
    overrides: tuple = ()
    paper: bool = False  # the paper scenario: the distance criterion applies
    notes: str = ""


@dataclass
class Verdict:
    case: Case
    summary: dict
    checks: dict = field(default_factory=dict)  # criterion -> (passed, value)

    @property
    def passed(self) -> bool:
        return all(ok for ok, _ in self.checks.values())

    @property
    def failed_checks(self) -> list[str]:
        return [name for name, (ok, _) in self.checks.items() if not ok]


def paper_cases(random_seeds=(1, 2, 3)) -> list[Case]:
    cases = [Case("paper", paper=True, notes="Section V, Delta = 0.1")]
    cases += [Case(f"paper-random seed {s}", "paper-random", (("simulation.seed", s),), paper=True,
                   notes="every Delta ~ U[0, 1] at each sample") for s in random_seeds]
    return cases


def _reference_start(reference: dict):
    """p_h(0) and the heading of p_h'(0) for a reference given as override tables."""
    p, dp = [], []
    for ax in "xyz":
        table = reference[f"reference.{ax}"]
        p.append(table["offset"] + sum(a * math.sin(ph) for a, w, ph in table["terms"]))
        dp.append(table["rate"] + sum(a * w * math.cos(ph) for a, w, ph in table["terms"]))
    return p, math.atan2(dp[1], dp[0]), math.atan2(-dp[2], math.hypot(dp[0], dp[1]))


def varied_cases(n_per_reference: int = 6, seed: int = 2026) -> list[Case]:
    """Random starts about three references, plus T_c = 2 s and 10 s.

    Offsets ~ U[-3, 3] m per axis from p_h(0); yaw ~ psi_path(0) + U[-0.5, 0.5]
    rad; pitch 0.  Drawn from ``numpy.random.default_rng(seed)``.
    """
    rng = np.random.default_rng(seed)
    paper = load_scenario("paper").to_dict()["reference"]
    references = {"paper path": {f"reference.{ax}": paper[ax] for ax in "xyz"}, "helix": HELIX, "line": LINE}
    cases = []
    for ref_name, ref in references.items():
        p0, heading, _ = _reference_start(ref)
        overrides_ref = tuple(ref.items()) if ref_name != "paper path" else ()
        for i in range(n_per_reference):
            off = rng.uniform(-3.0, 3.0, 3)
            yaw = heading + rng.uniform(-0.5, 0.5)
            eta = [p0[0] + off[0], p0[1] + off[1], p0[2] + off[2], 0.0, yaw]
            cases.append(Case(f"{ref_name} #{i + 1}", "paper",
                              overrides_ref + (("initial.eta", [round(x, 4) for x in eta]),),
                              notes=f"offset ({off[0]:+.2f}, {off[1]:+.2f}, {off[2]:+.2f}) m, "
                                    f"yaw {yaw - heading:+.2f} rad from the path"))
    for tc in (2.0, 10.0):
        cases.append(Case(f"paper, T_c = {tc:g} s", "paper", (("controller.Tc", tc),), notes="Section V start"))
    return cases


def judge(case: Case, summary: dict) -> Verdict:
    v = Verdict(case, summary)
    v.checks["completed"] = (summary["completed"], summary["failure"])
    v.checks["no bound violation"] = (summary["bound_violations"] == 0, summary["bound_violations"])
    after = summary["max_abs_error_after_tc"]
    for key, limit in zip(("rho", "theta", "phi"), ERROR_LIMITS):
        value = after[key]
        v.checks[f"|{key}| after T_c <= {limit:g}"] = (value is not None and value <= limit, value)
    rev = summary["reverse_fraction_after_tc"]
    v.checks["no reversing"] = (rev is not None and rev <= REVERSE_LIMIT, rev)
    if abs(summary["reference_turns"]) < 0.5:
        turns = summary["net_yaw_turns"]
        v.checks["no spinning"] = (turns is not None and abs(turns) < 1.0, turns)
    saved = min(summary["saved"][c] if summary["saved"][c] is not None else 0.0 for c in "uqr")
    v.checks[f"saved >= {SAVED_LIMIT:.0%}"] = (saved >= SAVED_LIMIT, saved)
    if case.paper:
        d = summary["distance_to_reference"]["mean"]
        v.checks[f"mean distance <= {PAPER_DISTANCE_LIMIT} m"] = (d is not None and d <= PAPER_DISTANCE_LIMIT, d)
    return v


def run_case(case: Case, extra_overrides=()) -> Verdict:
    scenario = load_scenario(case.scenario, list(case.overrides) + list(extra_overrides))
    return judge(case, simulate(scenario).summary())


def run_cases(cases, extra_overrides=(), progress=None, executor=None) -> list[Verdict]:
    if executor is None:
        out = []
        for i, case in enumerate(cases):
            out.append(run_case(case, extra_overrides))
            if progress:
                progress(i + 1, len(cases), case.name)
        return out
    futures = [executor.submit(run_case, case, tuple(extra_overrides)) for case in cases]
    out = []
    for i, f in enumerate(futures):
        out.append(f.result())
        if progress:
            progress(i + 1, len(cases), out[-1].case.name)
    return out


def markdown(verdicts) -> str:
    def fmt(x, spec=".3g"):
        return "–" if x is None else format(x, spec)

    lines = ["| case | pass | max |δρ| / |θe| / |φe| after T_c | mean dist (m) | reverse | yaw turns (path) | "
             "min saved | notes |", "|---|---|---|---|---|---|---|---|"]
    for v in verdicts:
        s = v.summary
        a = s["max_abs_error_after_tc"]
        status = "yes" if v.passed else "**no**: " + ", ".join(v.failed_checks)
        if not s["completed"]:
            f = s["failure"]
            status += f" (t = {f['time']:.3f} s, channel {f['channel']}: {f['reason']})"
        saved = min((s["saved"][c] or 0.0) for c in "uqr")
        lines.append(f"| {v.case.name} | {status} | {fmt(a['rho'])} / {fmt(a['theta'])} / {fmt(a['phi'])} | "
                     f"{fmt(s['distance_to_reference']['mean'])} | {fmt(s['reverse_fraction_after_tc'], '.1%')} | "
                     f"{fmt(s['net_yaw_turns'], '+.2f')} ({fmt(s['reference_turns'], '+.2f')}) | {saved:.1%} | "
                     f"{v.case.notes} |")
    n = len(verdicts)
    ok = sum(v.passed for v in verdicts)
    lines.append("")
    lines.append(f"{ok} of {n} cases pass.")
    return "\n".join(lines)
