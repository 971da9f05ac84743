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

The Monte-Carlo tier (issue 10) runs the envelope of initial conditions the
default is validated on (:data:`ENVELOPE_DRAWS`: positions +-5 m per axis
about the paper's start, yaw +-pi, pitch +-0.3 rad, initial velocities
+-0.3, a random disturbance phase, Delta redrawn in U[0, 0.3] at every
sample) as batches, and judges them against the issue's targets
(:func:`judge_envelope`): no run stops; |p - p_h| <= 0.1 m for all
t >= 2 T_c in >= 99 % of the runs, with a median distance settling time
<= T_c; no bound violation; reversing after T_c <= 1 % in every run; net
yaw turns within +-1 of the path's own.  :func:`envelope_boundary` says
where, by the start's geometry, the distance target is met.  The paper
scenario is compared with the earlier default (:data:`EARLIER_DEFAULT`,
run live from the options that are kept): mean errors, distance, >= 99 %
of transmissions saved.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..base.intervals import DEFAULT_LEVEL, median_interval, wilson_interval
from ..base.tables import markdown_table
from ..engine.simulation import simulate
from ..schema.scenario import controller_alone, load_scenario
from . import montecarlo as mc
from .feasibility import settling_estimates
from .montecarlo import RUN_COLUMNS

ERROR_LIMITS = (0.1, 0.1, 0.1)
REVERSE_LIMIT = 0.01
SAVED_LIMIT = 0.9
PAPER_DISTANCE_LIMIT = 0.3
HALF_PI = 0.5 * math.pi

HELIX = {
    "reference.x": {"offset": 0.0, "rate": 0.0, "terms": [[10.0, 0.04, HALF_PI]]},
    "reference.y": {"offset": 0.0, "rate": 0.0, "terms": [[10.0, 0.04, 0.0]]},
    "reference.z": {"offset": 10.0, "rate": 0.05, "terms": []},
}
LINE = {
    "reference.x": {"offset": 0.0, "rate": 0.5, "terms": []},
    "reference.y": {"offset": 0.0, "rate": 0.3, "terms": []},
    "reference.z": {"offset": 10.0, "rate": 0.05, "terms": []},
}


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
    cases += [
        Case(
            f"paper-random seed {s}",
            "paper-random",
            (("simulation.seed", s),),
            paper=True,
            notes="every Delta ~ U[0, 1] at each sample",
        )
        for s in random_seeds
    ]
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
            cases.append(
                Case(
                    f"{ref_name} #{i + 1}",
                    "paper",
                    overrides_ref + (("initial.eta", [round(x, 4) for x in eta]),),
                    notes=f"offset ({off[0]:+.2f}, {off[1]:+.2f}, {off[2]:+.2f}) m, "
                    f"yaw {yaw - heading:+.2f} rad from the path",
                )
            )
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

    cells = []
    for v in verdicts:
        s = v.summary
        a = s["max_abs_error_after_tc"]
        status = "yes" if v.passed else "**no**: " + ", ".join(v.failed_checks)
        if not s["completed"]:
            f = s["failure"]
            status += f" (t = {f['time']:.3f} s, channel {f['channel']}: {f['reason']})"
        saved = min((s["saved"][c] or 0.0) for c in "uqr")
        cells.append(
            [
                v.case.name,
                status,
                f"{fmt(a['rho'])} / {fmt(a['theta'])} / {fmt(a['phi'])}",
                fmt(s["distance_to_reference"]["mean"]),
                fmt(s["reverse_fraction_after_tc"], ".1%"),
                f"{fmt(s['net_yaw_turns'], '+.2f')} ({fmt(s['reference_turns'], '+.2f')})",
                f"{saved:.1%}",
                v.case.notes,
            ]
        )
    header = [
        "case",
        "pass",
        "max |δρ| / |θe| / |φe| after T_c",
        "mean dist (m)",
        "reverse",
        "yaw turns (path)",
        "min saved",
        "notes",
    ]
    lines = markdown_table(header, cells)
    n = len(verdicts)
    ok = sum(v.passed for v in verdicts)
    lines.append("")
    lines.append(f"{ok} of {n} cases pass.")
    return "\n".join(lines)


# ---------------------------------------------------------------- the Monte-Carlo tier (issue 10)
ENVELOPE_DRAWS = {"position": 5.0, "pitch": 0.3, "yaw": math.pi, "velocity": 0.3}
"""The envelope of initial conditions: +-5 m per axis about the paper's start, yaw +-pi, pitch +-0.3 rad,
every initial velocity +-0.3 (m/s, rad/s), and a random disturbance phase (the Monte-Carlo default)."""
ENVELOPE_OVERRIDES = (("uncertainty.mode", "random"), ("uncertainty.delta", 0.3))
"""Delta redrawn in U[0, 0.3] at every sample."""
ENVELOPE_DURATION = 20.0
"""s: long enough that 'for all t >= 2 T_c' has 10 s of data at the default T_c = 5 s."""
DISTANCE_SHARE = 0.99

# The earlier default (pursuit of p_h + L t, no never-stop mechanism): the paper-scenario baseline
# that the new default must match, run live from the options that are kept.
EARLIER_DEFAULT = (
    ("controller.guidance.along_track", False),
    ("controller.guidance.lookahead", 3.0),
    ("controller.guidance.lookahead_final", 1.0),
    ("controller.guidance.lookahead_tau", 5.0),
    ("controller.guidance.lookahead_speed_gain", 0.0),
    ("controller.surge.surge_min", -math.inf),
    ("controller.surge.surge_min_scale", math.inf),
    ("controller.surge.approach_gain", 0.0),
    ("controller.bound.bound_margin", 1.0),
    ("controller.virtual_control.turn_first", [-math.inf, -math.inf]),
    ("controller.virtual_control.gain_floor", 0.0),
    ("controller.ell", 1.0),
    ("controller.virtual_control.pitch_limit", 1.2),
    ("controller.surge.reverse_ramp", math.inf),
    ("controller.guidance.turn_window", [math.inf, math.inf]),
    ("controller.kappa_filter", [0.1, 0.1, 0.1]),
    ("controller.guidance.along_track_slope_knee", math.inf),
    ("controller.guidance.turn_window_release", 0.0),
    ("controller.virtual_control.gain_damping", [0.0, 0.0, 0.0]),
)


def run_envelope(
    n_runs: int,
    seed: int = 2026,
    extra_overrides=(),
    duration: float = ENVELOPE_DURATION,
    workers=None,
    executor=None,
    progress=None,
):
    """The Monte-Carlo tier's runs: (scenario, table of montecarlo.rows)."""
    overrides = list(ENVELOPE_OVERRIDES) + [("simulation.duration", duration)] + list(extra_overrides)
    scenario = load_scenario("paper", overrides)
    ranges = mc.parse_draws([f"{k}={v!r}" for k, v in ENVELOPE_DRAWS.items()])
    # one chunk per worker: a small study is dominated by the per-sample overhead, not by N
    chunk = max(1, -(-n_runs // max(1, workers or 2)))
    study = mc.run_montecarlo(
        scenario,
        n_runs,
        ranges,
        seed,
        executor=executor,
        workers=workers,
        chunk_size=min(chunk, mc.DEFAULT_CHUNK),
        progress=progress,
    )
    return scenario, mc.rows(study.runs, study.summaries)


def _num(x):
    return math.inf if x is None or x == "" else float(x)


def _distance_settling(table) -> np.ndarray:
    """Each run's distance settling time (inf: not settled, or stopped)."""
    return np.array([_num(r["distance_to_reference.settling_time"]) if r["completed"] else math.inf for r in table])


def envelope_intervals(table, Tc: float, level: float = DEFAULT_LEVEL) -> dict:
    """criterion -> (low, high): the ``level`` confidence intervals of the tier's two statistical
    criteria (:mod:`auv_mujoco.base.intervals`): the share within 0.1 m of p_h from 2 T_c on (Wilson) and
    the median distance settling time (order statistics)."""
    settle = _distance_settling(table)
    return {
        "|p - p_h| <= 0.1 m for all t >= 2 T_c": wilson_interval(int(np.sum(settle <= 2.0 * Tc)), len(settle), level),
        "median distance settling time <= T_c": median_interval(settle, level),
    }


def judge_envelope(table, Tc: float) -> dict:
    """criterion -> (passed, measured value, target) over the tier's runs (issue 10, deliverable 3)."""
    n = len(table)
    stopped = [r for r in table if not r["completed"]]
    settle = _distance_settling(table)
    share = float(np.mean(settle <= 2.0 * Tc)) if n else 0.0
    median = float(np.median(settle)) if n else math.inf
    violations = sum(int(r["bound_violations"]) for r in table)
    reverse = max(
        (
            _num(r["reverse_fraction_after_tc"]) if r["reverse_fraction_after_tc"] is not None else 0.0
            for r in table
            if r["completed"]
        ),
        default=0.0,
    )
    turns = max(
        (abs(float(r["net_yaw_turns"]) - float(r["reference_turns"])) for r in table if r["completed"]), default=0.0
    )
    return {
        "no run stops": (not stopped, len(stopped), "0 runs"),
        "|p - p_h| <= 0.1 m for all t >= 2 T_c": (share >= DISTANCE_SHARE, share, f">= {DISTANCE_SHARE:.0%} of runs"),
        "median distance settling time <= T_c": (median <= Tc, median, f"<= {Tc:g} s"),
        "no bound violation": (violations == 0, violations, "0 samples"),
        "reversing after T_c <= 1 % in every run": (reverse <= REVERSE_LIMIT, reverse, "<= 1 %"),
        "net yaw turns within +-1 of the path's": (turns <= 1.0, turns, "<= 1 turn"),
    }


def fastest_settling(table, scenario) -> np.ndarray:
    """Each start's actuator-limited estimate of the fastest possible settling (``feasibility``)."""

    def columns(prefix):  # the initial state's columns of montecarlo.rows
        names = [c for c in RUN_COLUMNS if c.startswith(prefix)]
        return np.asarray([[r[c] for c in names] for r in table], float).reshape(-1, len(names))

    return settling_estimates(scenario, columns("eta0."), columns("nu0."))


def envelope_boundary(table, scenario, Tc: float) -> list[dict]:
    """Share of runs meeting the distance criterion by initial distance, along-track offset, nose angle
    and the start's fastest possible settling time at the actuator limits (:func:`fastest_settling`)."""
    fastest = np.minimum(fastest_settling(table, scenario), 999.0)  # inf: out of reach within the run
    geo = [(*mc.initial_geometry(r, scenario), f) for r, f in zip(table, fastest)]
    ok = [mc.distance_settled(r, Tc) for r in table]
    out = []
    for name, k, edges in (
        ("initial distance |p(0) - p_h(0)| (m)", 0, (0, 2, 4, 6, 8, 10)),
        ("initial along-track offset s(0) (m; > 0 ahead of p_h)", 1, (-8, -4, -2, 0, 2, 4, 8)),
        ("initial angle between the nose and p_h(0) (rad)", 2, (0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.2)),
        (
            "fastest possible settling at the actuator limits, estimated (s; >= 2 T_c: out of reach)",
            3,
            (0, 1, 2, 3, 2 * Tc, 1000),
        ),
    ):
        for lo, hi in zip(edges[:-1], edges[1:]):
            sel = [o for g, o in zip(geo, ok) if lo <= g[k] < hi]
            out.append(
                {"by": name, "range": (lo, hi), "runs": len(sel), "share": (sum(sel) / len(sel)) if sel else None}
            )
    return out


def envelope_markdown(checks, boundary, n_runs, Tc, stopped_channels=None, intervals=None) -> str:
    def val(x):
        if isinstance(x, float):
            return "∞ (not settled)" if math.isinf(x) else f"{x:.3g}"
        return str(x)

    def percent(x):
        return f"{100 * x:.1f} %"

    intervals = intervals or {}
    level = f"{100 * DEFAULT_LEVEL:g} % interval"
    cells = []
    for name, (ok, value, target) in checks.items():
        is_share = "share" in name or name.startswith("|p")
        shown = percent(value) if is_share else val(value)
        if name.startswith("reversing"):
            shown = f"max {100 * value:.2f} %"
        span = "–"
        if name in intervals:
            lo, hi = intervals[name]
            span = f"{percent(lo)} – {percent(hi)}" if is_share else f"{val(lo)} – {val(hi)}"
        cells.append([name, target, shown, span, "yes" if ok else "**no**"])
    lines = markdown_table([f"criterion ({n_runs} random starts)", "target", "measured", level, "met"], cells)
    if intervals:
        lines += [
            "",
            f"The {level}s are those of the quantity over the envelope's distribution of starts, of which "
            f"these {n_runs} are a sample (`auv_mujoco/base/intervals.py`: Wilson's score interval for the share, "
            "order statistics for the median): where a target lies inside its interval, this many runs cannot "
            "tell whether the envelope meets it; where it lies outside, they can. The other criteria are worst "
            "cases over the runs and carry no interval.",
        ]
    lines += [
        "",
        f"Where the distance criterion (|p - p_h| <= 0.1 m for all t >= 2 T_c = {2 * Tc:g} s) is met, by the "
        "start's geometry:",
        "",
    ]
    lines += markdown_table(
        ["start", "range", "runs", "share meeting it"],
        (
            [
                b["by"],
                f"[{b['range'][0]:g}, {b['range'][1]:g})",
                b["runs"],
                "–" if b["share"] is None else f"{100 * b['share']:.1f} %",
            ]
            for b in boundary
        ),
    )
    return "\n".join(lines)


def paper_baseline_check(extra_overrides=()) -> tuple[dict, dict, dict]:
    """The paper scenario with the default and with the earlier default; criterion -> (passed, ours, earlier)."""
    new = simulate(load_scenario("paper", list(extra_overrides))).summary()
    # the pins last: the user's --set reaches both runs, but never moves the earlier default's own options;
    # the earlier default is a controller configuration: run alone, as it was measured (behind paper-v2's
    # capture its bound check fails beside the plan at 0.42 s and it takes over there; docs/diagnosis.md, mode 23)
    old = simulate(controller_alone(load_scenario("paper", list(extra_overrides) + list(EARLIER_DEFAULT)))).summary()
    checks = {}
    for key in ("rho", "theta", "phi"):
        a, b = new["mean_abs_error"][key], old["mean_abs_error"][key]
        checks[f"mean |delta_{key}|"] = (a is not None and b is not None and a <= b, a, b)
    a, b = new["distance_to_reference"]["mean"], old["distance_to_reference"]["mean"]
    checks["mean distance to p_h (m)"] = (a is not None and a <= b, a, b)
    a, b = new["distance_to_reference"]["settling_time"], old["distance_to_reference"]["settling_time"]
    checks["distance settling time (s)"] = (a is not None and (b is None or a <= b), a, b)
    saved = min(new["saved"][c] or 0.0 for c in "uqr")
    checks["min saved >= 99 %"] = (saved >= 0.99, saved, min(old["saved"][c] or 0.0 for c in "uqr"))
    return checks, new, old


def paper_baseline_markdown(checks) -> str:
    cells = []
    for name, (ok, a, b) in checks.items():
        fa = "–" if a is None else (f"{a:.2%}" if "saved" in name else f"{a:.4g}")
        fb = "–" if b is None else (f"{b:.2%}" if "saved" in name else f"{b:.4g}")
        cells.append([name, fa, fb, "yes" if ok else "**no**"])
    header = [
        "paper scenario (Δ = 0.1)",
        "default",
        "earlier default (pursuit, no never-stop mechanism)",
        "at least as good",
    ]
    return "\n".join(markdown_table(header, cells))
