"""The repairs that make the paper's controller track, and their ablation.

Each repair (or reading of an open choice, NOTES 7-10) is a set of
``[controller]`` values; "off" is the paper's reading, as in
``models/paper-literal.toml``, "on" is the value in ``models/paper.toml``
(the repaired default).  :func:`ablation` measures each one alone (on top
of the literal reading) and each one left out (from the repaired default),
and :func:`markdown` writes the table that ``docs/diagnosis.md`` and the
README show (``auv-track repairs``).
"""

from __future__ import annotations

from dataclasses import dataclass

from .scenario import load_scenario
from .simulation import simulate


@dataclass(frozen=True)
class Repair:
    name: str
    keys: tuple  # controller keys switched together
    departs_from: str  # the paper's text it departs from, or the open choice it settles
    reason: str


REPAIRS = (
    Repair("symmetric transform", ("transform",),
           "(22)-(24): rho_e < |varpi|, sign(delta(0)) in (23), xi = varpi delta/(varpi - delta) (NOTES 8)",
           "the one-sided bound is negative for a negative initial error and crosses 0; the odd transform "
           "with |delta| < varpi is the usual PPC reading"),
    Repair("exact transient rate", ("bound_rate",),
           "(36) needs varpi', which the paper never gives for the self-adjusting part (NOTES 10)",
           "a difference quotient of a bound that jumps by ~1e3 in one sample is a ~1e6 spike in alpha"),
    Repair("decaying release", ("release", "release_tau"),
           "the judgment mechanism (Fig. 3, missing) read as: the widening is 0 once saturation ends (NOTES 9)",
           "a bound that snaps back below the current error is a singular transform"),
    Repair("target-ahead LOS", ("los_sign",),
           "(10): e = R^T (p - p_h)",
           "with the printed sign, 'ahead of the target, moving forward' is unstable on the sphere of fixed "
           "LOS errors; the attracting configuration is behind the target, moving backwards"),
    Repair("lookahead point", ("lookahead", "lookahead_final", "range_reference", "rho_d"),
           "the LOS is aimed at p_h itself and rho_e is regulated to 0",
           "Phi_q, Phi_r ~ 1/rho_e and the sway coupling flips the yaw effect for rho_e < m11 u / d22"),
    Repair("shrinking lookahead", ("lookahead_tau",),
           "(beyond the lookahead point) a constant lookahead L",
           "pursuit of a point L ahead closes the offset from p_h with time constant L/|p_h'|; a shorter L "
           "once captured brings the vehicle onto p_h"),
    Repair("virtual-control limits", ("alpha_limits",),
           "(36) unbounded alpha",
           "the widening kappa_c1 (exp(kappa_c2 |v_e|) - 1) diverges unless v_e stays small"),
    Repair("scaled initial bound", ("bound_init", "bound_init_ratio"),
           "Table 3's lambda_3 = 0.05: varpi(0) ~ 29, varpi'(0) ~ -540",
           "the steep start-up decay feeds delta^2 varpi'/varpi^2 into alpha_u: reverse at once"),
    Repair("pitch guard", ("pitch_limit", "pitch_guard_gain"),
           "Assumption 4 takes |theta| < pi/2 for granted",
           "starts with the target far above or below pitch the vehicle through pi/2"),
)


def _values(scenario_name, keys):
    table = load_scenario(scenario_name).to_dict()["controller"]
    return [(f"controller.{k}", table[k]) for k in keys]


def ablation_runs(scenario_overrides=()):
    """(label, scenario name, overrides) of every ablation run."""
    runs = [("paper's reading (all off)", "paper-literal", ()), ("repaired default (all on)", "paper", ())]
    for rep in REPAIRS:
        runs.append((f"only: {rep.name}", "paper-literal", tuple(_values("paper", rep.keys))))
    for rep in REPAIRS:
        runs.append((f"all but: {rep.name}", "paper", tuple(_values("paper-literal", rep.keys))))
    return [(label, name, tuple(ov) + tuple(scenario_overrides)) for label, name, ov in runs]


def _run(args):
    label, name, overrides = args
    return label, simulate(load_scenario(name, list(overrides))).summary()


def ablation(scenario_overrides=(), executor=None, progress=None):
    runs = ablation_runs(scenario_overrides)
    mapper = executor.map if executor is not None else map
    out = []
    for i, item in enumerate(mapper(_run, runs)):
        out.append(item)
        if progress:
            progress(i + 1, len(runs), item[0])
    return out


def markdown(rows) -> str:
    def f(x, spec=".3g"):
        return "–" if x is None else format(x, spec)

    lines = ["| configuration | outcome | mean \\|δρ\\| / \\|θe\\| / \\|φe\\| | mean dist to p_h (m) | "
             "reversing after T_c | net yaw turns | min saved |",
             "|---|---|---|---|---|---|---|"]
    for label, s in rows:
        if s["completed"]:
            outcome = "completes"
        else:
            fl = s["failure"]
            outcome = f"fails at t = {fl['time']:.3f} s ({fl['channel']}): {fl['reason']}"
        m = s["mean_abs_error"]
        saved = min((s["saved"][c] or 0.0) for c in "uqr")
        lines.append(f"| {label} | {outcome} | {f(m['rho'])} / {f(m['theta'])} / {f(m['phi'])} | "
                     f"{f(s['distance_to_reference']['mean'])} | {f(s['reverse_fraction_after_tc'], '.1%')} | "
                     f"{f(s['net_yaw_turns'], '+.2f')} | {saved:.1%} |")
    return "\n".join(lines)


def repairs_markdown() -> str:
    lines = ["| repair | keys (off → on) | departs from | why |", "|---|---|---|---|"]
    lit = load_scenario("paper-literal").to_dict()["controller"]
    on = load_scenario("paper").to_dict()["controller"]
    for rep in REPAIRS:
        keys = "; ".join(f"`{k}`: {lit[k]} → {on[k]}" for k in rep.keys)
        lines.append(f"| {rep.name} | {keys} | {rep.departs_from} | {rep.reason} |")
    return "\n".join(lines)


def leave_one_out_varied(n_per_reference=6, seed=2026, duration=20.0, executor=None, progress=None):
    """Pass rate over varied starts (``acceptance.varied_cases``) of the repaired
    default and of the default with each repair left out.

    Runs are shortened to ``duration`` (failures and captures happen in the
    first seconds; the criteria after T_c still have 15 s of data).
    """
    from .acceptance import run_cases, varied_cases

    cases = varied_cases(n_per_reference=n_per_reference, seed=seed)
    configs = [("repaired default (all on)", [])]
    configs += [(f"all but: {rep.name}", _values("paper-literal", rep.keys)) for rep in REPAIRS]
    rows = []
    for i, (label, overrides) in enumerate(configs):
        verdicts = run_cases(cases, overrides + [("simulation.duration", duration)], executor=executor)
        rows.append((label, verdicts))
        if progress:
            progress(i + 1, len(configs), label)
    return rows


def varied_markdown(rows) -> str:
    lines = ["| configuration | varied starts passing | failing cases (criteria missed) |", "|---|---|---|"]
    for label, verdicts in rows:
        ok = sum(v.passed for v in verdicts)
        bad = "; ".join(f"{v.case.name} ({', '.join(v.failed_checks[:2])}"
                        f"{', ...' if len(v.failed_checks) > 2 else ''})" for v in verdicts if not v.passed)
        lines.append(f"| {label} | {ok} / {len(verdicts)} | {bad or '–'} |")
    return "\n".join(lines)


PAPER_TABLE4 = {"rho": 0.236180, "theta": 0.124622, "phi": 0.093847}  # Table 4, proposed method
PAPER_TABLE5 = {"u": 1169, "q": 1201, "r": 1527}  # Table 5, triggers of 40001 samples


def paper_comparison_markdown(rows) -> str:
    """The paper's Table 4/5 values beside the literal reading and the repaired default."""
    by_label = dict(rows)
    literal = by_label["paper's reading (all off)"]
    repaired = by_label["repaired default (all on)"]

    def num(x, spec):  # a metric is None where it cannot be computed (no sample after T_c)
        return "–" if x is None else format(x, spec)

    def cell(s, value):
        if not s["completed"]:
            f = s["failure"]
            return f"fails at t = {f['time']:.3f} s ({f['channel']})"
        return value

    lines = ["| quantity (paper scenario, Δ = 0.1) | paper | ours, literal reading | ours, repaired default |",
             "|---|---|---|---|"]
    for key, label, unit in (("rho", "mean ρ_e error", "m"), ("theta", "mean θ_e", "rad"),
                             ("phi", "mean φ_e", "rad")):
        lines.append(f"| {label} ({unit}) | {PAPER_TABLE4[key]:.6f} | "
                     f"{cell(literal, num(literal['mean_abs_error'][key], '.4g'))} | "
                     f"{cell(repaired, num(repaired['mean_abs_error'][key], '.4g'))} |")
    for ch in "uqr":
        ours = f"{repaired['triggers'][ch]} ({num(repaired['saved'][ch], '.2%')})"
        lines.append(f"| triggers τ_{ch} of {repaired['samples']} (saved) | {PAPER_TABLE5[ch]} "
                     f"({1 - PAPER_TABLE5[ch] / 40001:.2%}) | {cell(literal, str(literal['triggers'][ch]))} | "
                     f"{cell(repaired, ours)} |")
    d = repaired["distance_to_reference"]
    lines.append(f"| mean distance to p_h (m) | – | "
                 f"{cell(literal, num(literal['distance_to_reference']['mean'], '.3g'))} | "
                 f"{cell(repaired, num(d['mean'], '.3g'))} |")
    lines.append(f"| reversing after T_c / net yaw turns | – | – | {num(repaired['reverse_fraction_after_tc'], '.1%')} / "
                 f"{num(repaired['net_yaw_turns'], '+.2f')} (path {num(repaired['reference_turns'], '+.2f')}) |")
    return "\n".join(lines)
