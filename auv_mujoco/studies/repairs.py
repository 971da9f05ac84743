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

from ..base.params import flat_table
from ..base.tables import markdown_table
from ..engine.simulation import simulate
from ..schema.scenario import CONTROLLER_ALONE, controller_alone, load_scenario
from .acceptance import EARLIER_DEFAULT, judge_envelope, run_cases, run_envelope, varied_cases


@dataclass(frozen=True)
class Repair:
    name: str
    keys: tuple  # controller keys switched together
    departs_from: str  # the paper's text it departs from, or the open choice it settles
    reason: str
    requires: tuple = ()  # names of the repairs it needs (switched on with it in "only: ..." runs)


REPAIRS = (
    Repair(
        "symmetric transform",
        ("bound.transform",),
        "(22)-(24): rho_e < |varpi|, sign(delta(0)) in (23), xi = varpi delta/(varpi - delta) (NOTES 8)",
        "the one-sided bound is negative for a negative initial error and crosses 0; the odd transform "
        "with |delta| < varpi is the usual PPC reading",
    ),
    Repair(
        "exact transient rate",
        ("bound.bound_rate",),
        "(36) needs varpi', which the paper never gives for the self-adjusting part (NOTES 10)",
        "a difference quotient of a bound that jumps by ~1e3 in one sample is a ~1e6 spike in alpha",
    ),
    Repair(
        "decaying release",
        ("bound.release", "bound.release_tau"),
        "the judgment mechanism (Fig. 3, missing) read as: the widening is 0 once saturation ends (NOTES 9)",
        "a bound that snaps back below the current error is a singular transform",
    ),
    Repair(
        "target-ahead LOS",
        ("guidance.los_sign",),
        "(10): e = R^T (p - p_h)",
        "with the printed sign, 'ahead of the target, moving forward' is unstable on the sphere of fixed "
        "LOS errors; the attracting configuration is behind the target, moving backwards",
    ),
    Repair(
        "lookahead point",
        ("guidance.lookahead", "guidance.lookahead_final", "guidance.range_reference", "guidance.rho_d"),
        "the LOS is aimed at p_h itself and rho_e is regulated to 0",
        "Phi_q, Phi_r ~ 1/rho_e and the sway coupling flips the yaw effect for rho_e < m11 u / d22",
    ),
    Repair(
        "virtual-control limits",
        ("virtual_control.alpha_limits",),
        "(36) unbounded alpha",
        "the widening kappa_c1 (exp(kappa_c2 |v_e|) - 1) diverges unless v_e stays small",
    ),
    Repair(
        "scaled initial bound",
        ("bound.bound_init", "bound.bound_init_ratio"),
        "Table 3's lambda_3 = 0.05: varpi(0) ~ 29, varpi'(0) ~ -540",
        "the steep start-up decay feeds delta^2 varpi'/varpi^2 into alpha_u: reverse at once",
    ),
    Repair(
        "pitch guard",
        ("virtual_control.pitch_limit", "virtual_control.pitch_guard_gain"),
        "Assumption 4 takes |theta| < pi/2 for granted",
        "starts with the target far above or below pitch the vehicle through pi/2",
    ),
    Repair(
        "margin guard",
        ("bound.bound_margin",),
        "the judgment mechanism widens the bound only while the actuator saturates (Section VI: it "
        "'can only solve the singularity problem caused by actuator saturation')",
        "a clipped virtual control, the pitch guard or a target behind the vehicle drive |delta| into the bound "
        "without saturating: the widening is lifted so that |delta| <= m varpi whatever the cause",
        requires=("symmetric transform",),
    ),
    Repair(
        "turn-first guidance",
        (
            "virtual_control.turn_first",
            "virtual_control.turn_speed",
            "virtual_control.turn_level_gain",
            "virtual_control.turn_first_bearing",
        ),
        "(36) divides by L_u = cos(theta_e) cos(phi_e) and L_q = cos(phi_e), whatever their sign",
        "for a target behind (L_q <= 0) pitching at theta_e acts the wrong way and surge reverses; surge and "
        "pitch hand over to 'slow ahead, level' until yaw has turned the target in front",
        requires=("target-ahead LOS",),
    ),
    Repair(
        "gain floor",
        ("virtual_control.gain_floor",),
        "(36) is singular where L_v = 0 (the paper assumes it never is)",
        "L_v crosses 0 whenever the target passes abeam; |L_v| >= 0.1 keeps alpha finite (it is clipped anyway)",
    ),
    Repair(
        "along-track guidance",
        (
            "guidance.along_track",
            "guidance.along_track_cap",
            "guidance.along_track_cap_band",
            "guidance.along_track_slope",
            "surge.surge_min",
            "surge.surge_min_scale",
            "surge.surge_min_band",
            "surge.approach_gain",
            "surge.approach_band",
            "surge.surge_min_width",
        ),
        "the LOS aims at p_h (or a point L ahead of it) and surge regulates rho_e",
        "zero LOS errors to a point L ahead of p_h leave the vehicle anywhere on a sphere of radius L, which it "
        "leaves only at the pursuit rate |p_h'|/L; aiming L ahead of the vehicle's own projection and "
        "regulating the along-track error makes (s, theta_e, phi_e) = 0 mean p = p_h",
    ),
    Repair(
        "speed-scheduled lookahead",
        ("guidance.lookahead_speed_gain",),
        "(beyond the lookahead point) a lookahead independent of the speed",
        "the sway coupling puts the hull's pivot point m11 u / d22 ahead of the centre; a LOS target closer "
        "than that reverses the yaw's effect on phi_e (the vehicle orbits): L = L0 + k |alpha_c,u|, k > m11/d22",
    ),
    Repair(
        "capture lookahead",
        ("guidance.capture_lookahead_min",),
        "(beyond the along-track guidance) a lookahead independent of the cross-track distance",
        "the pivot point needs a LOS range rho_e >= P, not a lookahead L >= P: far from the path "
        "L^2 = L_min^2 + P^2 exp(-|e_perp|^2 / P^2) lets the LOS meet the path at nearly 90 degrees, "
        "so that the vehicle closes the cross-track error at its full speed (docs/diagnosis.md, mode 12)",
        requires=("along-track guidance",),
    ),
    Repair(
        "slope knee",
        ("guidance.along_track_slope_knee", "guidance.along_track_slope_far"),
        "(beyond the along-track guidance) one slope lengthening sqrt(L^2 + c^2 h^2) at every vertical offset h",
        "c = cot(chi_max) keeps the LOS inside the pitch guard, but metres above or below the path it also makes "
        "the dive shallower than the guard allows; beyond |h| = 2 m the lengthening grows with c_far = 0.15, "
        "near the path's depth it is the same (docs/diagnosis.md, mode 21)",
        requires=("along-track guidance",),
    ),
    Repair(
        "reversing only in the capture",
        ("surge.reverse_ramp", "surge.surge_creep"),
        "(beyond the along-track guidance) the waiting floor on alpha_u at every t",
        "a vehicle still diving onto the path a little ahead of p_h at T_c backs off along its steep nose, away "
        "from the path; over [T_c - 1 s, T_c] the floor ramps to a creep of 0.4 |p_h'| forward (docs/diagnosis.md, "
        "mode 16)",
        requires=("along-track guidance",),
    ),
    Repair(
        "linear gain",
        ("ell",),
        "Table 3's ell = 1 in xi' = -k(xi) - ell xi ((36), (39), (47)); (52) asks only ell >= lambda_z1^2 / 2",
        "near the end of a capture the predefined-time part k(xi) is weak and ell sets how fast the last of "
        "the LOS errors goes: ell = 2 lands more envelope starts on p_h (docs/diagnosis.md, mode 12)",
    ),
    Repair(
        "turn sense with state",
        ("guidance.turn_window", "guidance.turn_window_band"),
        "(13): phi_e = atan2(y_e, x_e) in (-pi, pi], so yaw always turns the short way",
        "a start ahead of p_h turns back and then onto the path in the same sense (a full loop); keeping "
        "the target's bearing off the path's heading within pi + h of a centre fixed by Delta(0) turns the "
        "long way where the short one would end a turn off, so net yaw turns stay within one of the path's "
        "(docs/diagnosis.md, mode 14)",
        requires=("target-ahead LOS",),
    ),
    Repair(
        "branch release",
        ("guidance.turn_window_release",),
        "(beyond the turn sense with state) a long branch continued while its goal stays in the window",
        "a vehicle whose target has swung round it (steeply pitched, close to the aim point) is left on a "
        "branch that asks for a full loop to a target already ahead; the short way is taken once the target is "
        "within pi/2 of the nose and its goal within pi of the window's centre (docs/diagnosis.md, mode 22)",
        requires=("turn sense with state",),
    ),
    Repair(
        "damped yaw gain",
        ("virtual_control.gain_damping",),
        "(beyond the gain floor) (36) divides by L_r, floored at 0.1, however small it is",
        "steeply pitched with the target below or above, L_r = -(1 + cos(phi_e) tan(theta_e) tan(theta)) ~ 0: "
        "the yaw rate hardly turns phi_e, (36) asks for the rate limit and the vehicle spins, loops at T_c and "
        "reverses; below |L_r| = 0.3 the damped inverse L_r / 0.3^2 lets the pitch level first "
        "(docs/diagnosis.md, mode 22)",
        requires=("gain floor",),
    ),
    Repair(
        "surge filter",
        ("kappa_filter",),
        "Table 3's kappa = 0.1 s of the DSC filter (38) in every channel",
        "at the end of a capture alpha_u falls at ~6 m/s^2; alpha_c trails it by up to kappa |alpha_u'| and the "
        "filter's rate, fed forward by the H-inf law, brakes surge through 0 after T_c; surge's kappa = 0.05 s "
        "halves the lag (docs/diagnosis.md, mode 17)",
    ),
)

NEW = (
    "margin guard",
    "turn-first guidance",
    "gain floor",
    "along-track guidance",
    "speed-scheduled lookahead",
    "capture lookahead",
    "slope knee",
    "linear gain",
    "reversing only in the capture",
    "turn sense with state",
    "branch release",
    "damped yaw gain",
    "surge filter",
)
"""The issue-10 mechanisms (never stop; land on p_h), measured on the Monte-Carlo envelope."""


def controller_values(scenario_name) -> dict:
    """The scenario's controller table, its nested tables' keys dotted (``guidance.lookahead``)."""
    return flat_table(load_scenario(scenario_name).to_dict()["controller"])


def _values(scenario_name, keys):
    table = controller_values(scenario_name)
    return [(f"controller.{k}", table[k]) for k in keys]


def _required(rep):
    """The repairs ``rep`` needs, and what they need in turn (in REPAIRS order)."""
    by_name = {r.name: r for r in REPAIRS}
    names, todo = set(), list(rep.requires)
    while todo:
        name = todo.pop()
        if name not in names:
            names.add(name)
            todo.extend(by_name[name].requires)
    return [r for r in REPAIRS if r.name in names]


def _dependents(rep):
    """The repairs that need ``rep``, directly or through another (in REPAIRS order)."""
    return [r for r in REPAIRS if rep in _required(r)]


def _all_but(rep):
    """(label, overrides) of the default with ``rep`` left out (and the repairs that need it)."""
    dependents = _dependents(rep)
    keys = rep.keys + tuple(k for r in dependents for k in r.keys)
    label = f"all but: {rep.name}" + (
        f" (and {', '.join(r.name for r in dependents)}, which needs it)" if dependents else ""
    )
    return label, _values("paper-literal", keys)


def ablation_runs(scenario_overrides=()):
    """(label, scenario name, overrides) of every ablation run."""
    runs = [("paper's reading (all off)", "paper-literal", ()), ("repaired default (all on)", "paper", ())]
    for rep in REPAIRS:
        required = _required(rep)
        keys = rep.keys + tuple(k for r in required for k in r.keys)
        label = f"only: {rep.name}" + (f" (+ {', '.join(r.name for r in required)})" if required else "")
        runs.append((label, "paper-literal", tuple(_values("paper", keys))))
    for rep in REPAIRS:
        label, overrides = _all_but(rep)
        runs.append((label, "paper", tuple(overrides)))
    return [(label, name, tuple(ov) + tuple(scenario_overrides)) for label, name, ov in runs]


def _run(args):
    label, name, overrides = args
    return label, simulate(controller_alone(load_scenario(name, list(overrides)))).summary()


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

    cells = []
    for label, s in rows:
        if s["completed"]:
            outcome = "completes"
        else:
            fl = s["failure"]
            outcome = f"fails at t = {fl['time']:.3f} s ({fl['channel']}): {fl['reason']}"
        m = s["mean_abs_error"]
        saved = min((s["saved"][c] or 0.0) for c in "uqr")
        cells.append(
            [
                label,
                outcome,
                f"{f(m['rho'])} / {f(m['theta'])} / {f(m['phi'])}",
                f(s["distance_to_reference"]["mean"]),
                f(s["reverse_fraction_after_tc"], ".1%"),
                f(s["net_yaw_turns"], "+.2f"),
                f"{saved:.1%}",
            ]
        )
    header = [
        "configuration",
        "outcome",
        "mean \\|δρ\\| / \\|θe\\| / \\|φe\\|",
        "mean dist to p_h (m)",
        "reversing after T_c",
        "net yaw turns",
        "min saved",
    ]
    return "\n".join(markdown_table(header, cells))


def repairs_markdown() -> str:
    lit, on = controller_values("paper-literal"), controller_values("paper")
    cells = (
        [rep.name, "; ".join(f"`{k}`: {lit[k]} → {on[k]}" for k in rep.keys), rep.departs_from, rep.reason]
        for rep in REPAIRS
    )
    return "\n".join(markdown_table(["repair", "keys (off → on)", "departs from", "why"], cells))


def leave_one_out_varied(n_per_reference=6, seed=2026, duration=20.0, executor=None, progress=None):
    """Pass rate over varied starts (``acceptance.varied_cases``) of the repaired
    default and of the default with each repair left out.

    Runs are shortened to ``duration`` (failures and captures happen in the
    first seconds; the criteria after T_c still have 15 s of data).
    """
    cases = varied_cases(n_per_reference=n_per_reference, seed=seed)
    configs = [("repaired default (all on)", [])]
    configs += [_all_but(rep) for rep in REPAIRS]
    rows = []
    for i, (label, overrides) in enumerate(configs):
        verdicts = run_cases(
            cases, overrides + [("simulation.duration", duration)] + list(CONTROLLER_ALONE), executor=executor
        )
        rows.append((label, verdicts))
        if progress:
            progress(i + 1, len(configs), label)
    return rows


def varied_markdown(rows) -> str:
    cells = []
    for label, verdicts in rows:
        ok = sum(v.passed for v in verdicts)
        bad = "; ".join(
            f"{v.case.name} ({', '.join(v.failed_checks[:2])}{', ...' if len(v.failed_checks) > 2 else ''})"
            for v in verdicts
            if not v.passed
        )
        cells.append([label, f"{ok} / {len(verdicts)}", bad or "–"])
    return "\n".join(
        markdown_table(["configuration", "varied starts passing", "failing cases (criteria missed)"], cells)
    )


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

    cells = []
    for key, label, unit in (("rho", "mean ρ_e error", "m"), ("theta", "mean θ_e", "rad"), ("phi", "mean φ_e", "rad")):
        cells.append(
            [
                f"{label} ({unit})",
                f"{PAPER_TABLE4[key]:.6f}",
                cell(literal, num(literal["mean_abs_error"][key], ".4g")),
                cell(repaired, num(repaired["mean_abs_error"][key], ".4g")),
            ]
        )
    for ch in "uqr":
        ours = f"{repaired['triggers'][ch]} ({num(repaired['saved'][ch], '.2%')})"
        cells.append(
            [
                f"triggers τ_{ch} of {repaired['samples']} (saved)",
                f"{PAPER_TABLE5[ch]} ({1 - PAPER_TABLE5[ch] / 40001:.2%})",
                cell(literal, str(literal["triggers"][ch])),
                cell(repaired, ours),
            ]
        )
    d = repaired["distance_to_reference"]
    cells.append(
        [
            "mean distance to p_h (m)",
            "–",
            cell(literal, num(literal["distance_to_reference"]["mean"], ".3g")),
            cell(repaired, num(d["mean"], ".3g")),
        ]
    )
    cells.append(
        [
            "reversing after T_c / net yaw turns",
            "–",
            "–",
            f"{num(repaired['reverse_fraction_after_tc'], '.1%')} / {num(repaired['net_yaw_turns'], '+.2f')} "
            f"(path {num(repaired['reference_turns'], '+.2f')})",
        ]
    )
    header = ["quantity (paper scenario, Δ = 0.1)", "paper", "ours, literal reading", "ours, repaired default"]
    return "\n".join(markdown_table(header, cells))


def envelope_ablation(n_runs=100, seed=2026, duration=20.0, workers=None, progress=None):
    """Each issue-10 mechanism alone (on the earlier default) and left out (of the default), on
    ``n_runs`` starts of the acceptance envelope (``acceptance.run_envelope``).  Returns
    [(label, checks of acceptance.judge_envelope)]."""
    earlier = dict(EARLIER_DEFAULT)
    by_name = {rep.name: rep for rep in REPAIRS}
    configs = [("earlier default (none of them)", list(EARLIER_DEFAULT)), ("default (all of them)", [])]
    for name in NEW:
        keys = [f"controller.{k}" for k in by_name[name].keys]
        on = dict(_values("paper", by_name[name].keys))
        configs.append(
            (
                f"only: {name}",
                [(k, on[k]) if k in on else (k, v) for k, v in earlier.items()]
                + [(k, on[k]) for k in keys if k not in earlier],
            )
        )
    for name in NEW:
        keys = [f"controller.{k}" for k in by_name[name].keys]
        off = dict(_values("paper-literal", by_name[name].keys))
        # leaving out the along-track guidance falls back to the pursuit of the earlier default
        extra = (
            [(k, v) for k, v in EARLIER_DEFAULT if k.startswith("controller.guidance.lookahead")]
            if name == "along-track guidance"
            else []
        )
        configs.append((f"all but: {name}", [(k, off[k]) for k in keys] + extra))
    rows = []
    for i, (label, overrides) in enumerate(configs):
        scenario, table = run_envelope(n_runs, seed, overrides + list(CONTROLLER_ALONE), duration, workers=workers)
        rows.append((label, judge_envelope(table, scenario.controller.params.Tc)))
        if progress:
            progress(i + 1, len(configs), label)
    return rows


def envelope_ablation_markdown(rows, n_runs) -> str:
    cells = []
    for label, c in rows:
        v = [c[k][1] for k in c]
        med = "∞" if v[2] == float("inf") else f"{v[2]:.3g}"
        cells.append([label, v[0], f"{100 * v[1]:.1f} %", med, v[3], f"{100 * v[4]:.1f} %", f"{v[5]:.2f}"])
    header = [
        f"configuration ({n_runs} envelope starts)",
        "runs stopped",
        "within 0.1 m for t >= 2 T_c",
        "median distance settling (s)",
        "bound violations",
        "max reversing after T_c",
        "max extra yaw turns",
    ]
    return "\n".join(markdown_table(header, cells))
