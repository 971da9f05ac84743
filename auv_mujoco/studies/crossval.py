"""Cross-validation of the MuJoCo plant against the analytic plant.

Two implementations of one vehicle: the analytic plant integrates the body
velocities of Eqs (4)-(5) (or the roll-constrained model) by RK4; MuJoCo
integrates the joint coordinates of an MJCF rigid body with the
hydrodynamics applied as forces (``components/plants/mujoco_plant.py``), also by RK4.
Given identical initial states and identical held inputs they must agree
to integration accuracy wherever they model the same physics:

* ``horizontal``: theta stays 0, so p = -r tan(theta) = 0 and the MuJoCo
  rigid body obeys Eq. (5) exactly;
* ``vertical``: yaw rate and sway 0, so p = 0 again (and the roll line's
  (m33 - m22) v w moment, which the constraint would pass to yaw, is 0);
* ``3d-paper-5dof``: a full 3-D manoeuvre.  A rigid body held at roll 0 has
  p = -r tan(theta), which Eq. (5) drops: this case *quantifies* the
  5-DOF approximation (no tolerance);
* ``3d-roll-constrained``: the same manoeuvre on the analytic plant with
  ``plant.model = "roll-constrained"`` (Fossen's 6-DOF model held at
  roll 0), which must agree with MuJoCo to integration accuracy;
* ``convergence``: the gaps of the agreeing cases at coarser steps shrink
  at RK4's order (ratio 2^4 = 16 per halving of the step);
* ``closed-loop``: the scenario's closed loop (same controller, trigger,
  uncertainty, disturbance) on both plants: mean |errors| and mean distance
  to the reference agree within 5 % (or 0.005 where that is larger).  If the
  scenario's run fails, the failure times must agree instead.

Inputs are held over each sample (ZOH) as in the closed loop; Delta comes
from the scenario's uncertainty stream, the disturbance from the scenario
(switched off in the planar cases, whose out-of-plane channels would leave
the plane).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from ..components.plants.mujoco_plant import MujocoPlant
from ..components.plants.ode import AnalyticPlant
from ..components.uncertainty import UncertaintyStream
from ..engine.simulation import simulate
from ..schema.scenario import controller_alone

POSITION_TOL = 1e-3  # m over 20 s at the default step (issue 4)
ATTITUDE_TOL = 1e-3  # rad, the same bound in angle
RELATIVE_TOL = 0.05  # closed loop: 5 % ...
ABSOLUTE_TOL = 0.005  # ... or 0.005 m / rad where that is larger
ORDER_MIN = 3.5  # RK4 is 4th order; 3.5 leaves room for the pre-asymptotic range
CONVERGENCE_DTS = (0.04, 0.02, 0.01, 0.005)
DURATION = 20.0


def _horizontal(t):
    return (60.0 + 20.0 * math.sin(0.5 * t), 0.0, 15.0 * math.sin(0.3 * t))


def _vertical(t):
    return (60.0 + 20.0 * math.sin(0.5 * t), 2.0 * math.sin(0.4 * t), 0.0)


def _full(t):
    return (60.0 + 20.0 * math.sin(0.5 * t), 2.0 * math.sin(0.4 * t), 15.0 * math.sin(0.3 * t))


@dataclass(frozen=True)
class OpenLoopCase:
    name: str
    description: str
    schedule: object  # t -> (tau_u, tau_q, tau_r), held over each sample
    overrides: tuple  # scenario overrides for both plants
    analytic_model: str  # the analytic plant's plant.model
    agrees: bool  # True: a tolerance applies; False: the gap is what is measured


CASES = (
    OpenLoopCase(
        "horizontal",
        "horizontal plane (tau_q = 0, no disturbance): theta = 0, so p = 0",
        _horizontal,
        (("disturbance.model", "none"),),
        "paper-5dof",
        True,
    ),
    OpenLoopCase(
        "vertical",
        "vertical plane (tau_r = 0, no disturbance): psi constant, v = 0, so p = 0",
        _vertical,
        (("disturbance.model", "none"),),
        "paper-5dof",
        True,
    ),
    OpenLoopCase(
        "3d-paper-5dof",
        "3-D manoeuvre with the scenario's disturbance: Eq. (5) drops "
        "p = -r tan(theta) that the rigid body has (the 5-DOF approximation's gap)",
        _full,
        (),
        "paper-5dof",
        False,
    ),
    OpenLoopCase(
        "3d-roll-constrained",
        "the same 3-D manoeuvre, analytic plant with plant.model = 'roll-constrained' (6-DOF held at roll 0)",
        _full,
        (),
        "roll-constrained",
        True,
    ),
)
NU0 = (0.5, 0.0, 0.0, 0.0, 0.0)  # moving ahead, so that every coupling term is active


def _case(name):
    for case in CASES:
        if case.name == name:
            return case
    raise KeyError(name)


def open_loop(scenario, case, duration=DURATION, dt=None):
    """Drive both plants with the case's inputs; the largest gaps over the run."""
    overrides = list(case.overrides) + [("plant.model", case.analytic_model), ("simulation.duration", duration)]
    if dt is not None:
        overrides.append(("simulation.dt", dt))
    sc = scenario.with_overrides(overrides)
    sim = sc.simulation
    analytic, mj = AnalyticPlant(sc), MujocoPlant(sc)
    sa = analytic.reset(sc.initial.eta, NU0)
    sb = mj.reset(sc.initial.eta, NU0)
    stream = UncertaintyStream(sc.uncertainty.mode, sc.uncertainty.delta, sim.seed)
    pos_gap = att_gap = 0.0
    schedule = case.schedule
    for k in range(sim.n_steps):
        tau = schedule(k * sim.dt)
        delta = stream.draw(k)
        sa = analytic.advance(tau, delta)
        sb = mj.advance(tau, delta)
        ea, eb = sa.eta, sb.eta
        gap = math.sqrt((ea[0] - eb[0]) ** 2 + (ea[1] - eb[1]) ** 2 + (ea[2] - eb[2]) ** 2)
        if gap > pos_gap:
            pos_gap = gap
        gap = max(abs(ea[3] - eb[3]), abs(ea[4] - eb[4]))
        if gap > att_gap:
            att_gap = gap
    mj.close()
    return {
        "max_position_gap_m": pos_gap,
        "max_attitude_gap_rad": att_gap,
        "final_eta_analytic": list(sa.eta),
        "final_eta_mujoco": list(sb.eta),
    }


def open_loop_case(scenario, case, duration=DURATION):
    res = open_loop(scenario, case, duration)
    out = {
        "name": case.name,
        "description": case.description,
        "duration_s": duration,
        "dt_s": scenario.simulation.dt,
        "substeps": scenario.simulation.substeps,
        "analytic_model": case.analytic_model,
        **res,
    }
    if case.agrees:
        out["tolerance"] = {"position_m": POSITION_TOL, "attitude_rad": ATTITUDE_TOL}
        out["passed"] = bool(res["max_position_gap_m"] <= POSITION_TOL and res["max_attitude_gap_rad"] <= ATTITUDE_TOL)
    else:
        out["tolerance"] = None
        out["passed"] = None  # a measurement, not a check
    return out


def convergence(scenario, case, dts=CONVERGENCE_DTS, duration=DURATION):
    """Gap vs step: rows (dt, gap, observed order log2(gap(2 dt) / gap(dt)))."""
    rows = []
    for dt in dts:
        res = open_loop(scenario, case, duration, dt=dt)
        row = {
            "dt_s": dt,
            "max_position_gap_m": res["max_position_gap_m"],
            "max_attitude_gap_rad": res["max_attitude_gap_rad"],
            "order": None,
        }
        if rows and rows[-1]["max_position_gap_m"] > 0 and row["max_position_gap_m"] > 0:
            row["order"] = math.log(rows[-1]["max_position_gap_m"] / row["max_position_gap_m"]) / math.log(
                rows[-1]["dt_s"] / dt
            )
        rows.append(row)
    orders = [r["order"] for r in rows if r["order"] is not None]
    return {
        "name": case.name,
        "rows": rows,
        "min_order": min(orders) if orders else None,
        "order_required": ORDER_MIN,
        "passed": bool(orders) and min(orders) >= ORDER_MIN,
    }


def _close(a, b):
    if a is None or b is None:
        return a is None and b is None
    return abs(a - b) <= max(RELATIVE_TOL * max(abs(a), abs(b)), ABSOLUTE_TOL)


def closed_loop(scenario, analytic_model=None, progress=None):
    """The scenario's closed loop on both plants; summaries compared."""
    # the controller alone on both plants: the comparison is of the plants, not of plans flown in front of it
    base = controller_alone(scenario)
    base = base if analytic_model is None else base.with_overrides([("plant.model", analytic_model)])
    runs = {}
    for name in ("ode", "mujoco"):
        sc = base.with_overrides([("plant.name", name)])
        runs[name] = simulate(sc, progress=progress)
    a, b = runs["ode"], runs["mujoco"]
    sa, sb = a.summary(), b.summary()
    out = {
        "name": "closed-loop" + ("" if analytic_model is None else f"-{analytic_model}"),
        "analytic_model": base.plant.model,
        "samples": {"ode": a.samples, "mujoco": b.samples},
        "completed": {"ode": a.completed, "mujoco": b.completed},
        "failure": {"ode": a.failure, "mujoco": b.failure},
        "wall_time_s": {"ode": a.wall_time_s, "mujoco": b.wall_time_s},
    }
    n = min(a.samples, b.samples)
    ea, eb = a["eta"][:n], b["eta"][:n]
    out["max_position_gap_m"] = float(((ea[:, :3] - eb[:, :3]) ** 2).sum(axis=1).max() ** 0.5) if n else None
    out["max_attitude_gap_rad"] = float(abs(ea[:, 3:] - eb[:, 3:]).max()) if n else None
    checks = {}
    if a.completed and b.completed:
        for key in ("rho", "theta", "phi"):
            va, vb = sa["mean_abs_error"][key], sb["mean_abs_error"][key]
            checks[f"mean_abs_error.{key}"] = {"ode": va, "mujoco": vb, "passed": _close(va, vb)}
        va, vb = sa["distance_to_reference"]["mean"], sb["distance_to_reference"]["mean"]
        checks["distance_to_reference.mean"] = {"ode": va, "mujoco": vb, "passed": _close(va, vb)}
    elif not a.completed and not b.completed:
        ta, tb = a.failure["time"], b.failure["time"]
        dt = scenario.simulation.dt
        checks["failure_time"] = {
            "ode": ta,
            "mujoco": tb,
            "passed": abs(ta - tb) <= max(RELATIVE_TOL * max(ta, tb), 10 * dt),
        }
    else:
        checks["completed"] = {"ode": a.completed, "mujoco": b.completed, "passed": False}
    out["tolerance"] = {"relative": RELATIVE_TOL, "absolute": ABSOLUTE_TOL}
    out["checks"] = checks
    out["passed"] = all(c["passed"] for c in checks.values())
    return out, runs


def crossval(
    scenario, closed=True, convergence_cases=("horizontal", "vertical", "3d-roll-constrained"), progress=None
) -> dict:
    """Every case; JSON-safe.  ``passed`` is the conjunction of the checks."""
    report: dict[str, Any] = {"scenario": scenario.source, "open_loop": [], "convergence": [], "closed_loop": None}
    for case in CASES:
        report["open_loop"].append(open_loop_case(scenario, case))
        if progress:
            progress(case.name)
    for name in convergence_cases:
        report["convergence"].append(convergence(scenario, _case(name)))
        if progress:
            progress(f"convergence {name}")
    report["closed_loop_roll_constrained"] = None
    if closed:
        report["closed_loop"], _ = closed_loop(scenario)
        if progress:
            progress("closed loop")
        # The same, with the analytic plant on MuJoCo's physics: how much of the closed-loop
        # gap is the 5-DOF approximation (reported, not checked: event times may still differ).
        report["closed_loop_roll_constrained"], _ = closed_loop(scenario, analytic_model="roll-constrained")
        if progress:
            progress("closed loop, roll-constrained")
    verdicts = [c["passed"] for c in report["open_loop"] if c["passed"] is not None]
    verdicts += [c["passed"] for c in report["convergence"]]
    if report["closed_loop"] is not None:
        verdicts.append(report["closed_loop"]["passed"])
    report["passed"] = all(verdicts)
    return report


def format_report(report) -> str:
    lines = [f"cross-validation of the MuJoCo plant against the analytic plant ({report['scenario']})", ""]
    lines.append(f"{'open loop, 20 s':24s} {'model':>17s} {'max |dp| (m)':>13s} {'max |dang| (rad)':>17s}  verdict")
    for c in report["open_loop"]:
        verdict = (
            "measured (no tolerance)"
            if c["passed"] is None
            else (
                ("PASS" if c["passed"] else "FAIL") + f" (<= {c['tolerance']['position_m']:g} m, "
                f"{c['tolerance']['attitude_rad']:g} rad)"
            )
        )
        lines.append(
            f"{c['name']:24s} {c['analytic_model']:>17s} {c['max_position_gap_m']:13.3e} "
            f"{c['max_attitude_gap_rad']:17.3e}  {verdict}"
        )
    for conv in report["convergence"]:
        lines.append("")
        lines.append(f"convergence, {conv['name']}: gap vs step (RK4: order 4; required >= {conv['order_required']})")
        lines.append(f"{'dt (s)':>10s} {'max |dp| (m)':>14s} {'max |dang| (rad)':>17s} {'order':>7s}")
        for r in conv["rows"]:
            order = "-" if r["order"] is None else f"{r['order']:.2f}"
            lines.append(
                f"{r['dt_s']:10g} {r['max_position_gap_m']:14.3e} {r['max_attitude_gap_rad']:17.3e} {order:>7s}"
            )
        lines.append("PASS" if conv["passed"] else "FAIL")
    cl = report["closed_loop"]
    if cl is not None:
        lines.append("")
        lines.append(
            f"closed loop (analytic model {cl['analytic_model']}): completed ode {cl['completed']['ode']}, "
            f"mujoco {cl['completed']['mujoco']}; max |dp| {cl['max_position_gap_m']:.3e} m, "
            f"max |dang| {cl['max_attitude_gap_rad']:.3e} rad"
        )
        for key, c in cl["checks"].items():
            lines.append(
                f"  {key:30s} ode {c['ode']:>12.6g}  mujoco {c['mujoco']:>12.6g}  "
                + ("PASS" if c["passed"] else "FAIL")
            )
        lines.append(f"  (within {cl['tolerance']['relative']:.0%} or {cl['tolerance']['absolute']:g})")
    rc = report.get("closed_loop_roll_constrained")
    if rc is not None:
        lines.append(
            f"closed loop with the roll-constrained analytic model (reported): max |dp| "
            f"{rc['max_position_gap_m']:.3e} m, max |dang| {rc['max_attitude_gap_rad']:.3e} rad; "
            + ", ".join(
                f"{k} {c['ode']:.6g} vs {c['mujoco']:.6g}"
                for k, c in rc["checks"].items()
                if isinstance(c["ode"], float)
            )
        )
    lines.append("")
    lines.append("ALL PASS" if report["passed"] else "SOME CHECKS FAILED")
    return "\n".join(lines)
