"""Scenario files: frozen, validated dataclasses loaded from TOML.

A scenario is one TOML file under ``models/`` (or anywhere): simulation
settings, initial state, vehicle (Table 2), reference trajectory,
uncertainty, disturbance, actuator limits, controller and trigger (Table 3),
and summary-metric settings.  The ``[controller]`` and ``[trigger]`` tables
are validated against the parameter dataclass of the component their
``name`` selects from the registry, so a plugin brings its own parameters.

Frames and units: NED (x north, y east, z depth positive down), metres,
radians, seconds, newtons.
"""

from __future__ import annotations

import copy
import math
import os
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from ..base import registry
from ..base.errors import ScenarioError
from ..base.params import coerce, from_table, nearest, param, reject_unknown, to_table
from ..components.current import CurrentParams
from ..components.plants.base import capture_model
from ..components.sensors import SensorParams
from ..components.vehicles.remus100 import Remus100Params
from ..components.vehicles.remus100 import check_params as _check_remus
from ..core.layout import column_layout
from ..core.reference import AxisSeries, Reference

SECTIONS = (
    "simulation",
    "initial",
    "vehicle",
    "reference",
    "uncertainty",
    "disturbance",
    "actuators",
    "controller",
    "trigger",
    "metrics",
    "plant",
    "current",
    "sensors",
    "remus100",
    "capture",
)
EMBEDDED = ("paper", "paper-random", "paper-literal", "remus100", "remus100-tracking")
VEHICLE_MODELS = ("paper-5dof", "roll-constrained", "remus100")
COMPONENTS = ("controller", "trigger")  # tables validated against the component their name selects
DEFAULT_SCENARIO = "paper"
MAX_STEPS = 10**8  # sampling intervals per run: ~64 GB of log at 80 columns, far past any real run
# Plant integration steps per run (duration / dt x substeps): ~1e8 is tens of minutes of the analytic
# plant on one core; more is refused up front with the count it would need rather than left to run for hours.
MAX_PLANT_STEPS = 10**8
# Share of this machine's memory that one run's preallocated log may take.
LOG_MEMORY_SHARE = 0.5
# Angles (rad) and time shifts (s) beyond this lose the resolution of one step in float64 (ulp(1e6) ~ 1e-10):
# psi(0) = 1e300 never changed and read as zero turns; a disturbance phase of 1e300 froze the disturbance.
MAX_ANGLE = 1.0e6
MAX_PHASE = 1.0e6
MAX_TERMS = 1000  # sinusoids per reference axis: 200,000 took 105 s for 2 s of simulation
# Masses (kg, kg m^2): a tiny or ill-conditioned mass matrix hung MuJoCo's mj_factorM (m = 1e-20).
MIN_MASS = 1.0e-3
MAX_MASS_RATIO = 1.0e6


# TOML's largest integer (a signed 64-bit one): a run's scenario.toml must hold its seed
MAX_SEED = 2**63 - 1


@dataclass(frozen=True)
class SimulationParams:
    duration: float = param(40.0, gt=0, doc="simulated time (s); Section V: 40 s")
    dt: float = param(0.001, gt=0, doc="control sampling period (s); NOTES 14: 1 ms gives Table 5's 40001 samples")
    seed: int = param(
        0,
        kind="int",
        ge=0,
        le=MAX_SEED,
        doc="seed of every random draw (uncertainty, Monte-Carlo); at most 2^63 - 1, TOML's largest integer "
        "(a run saves its scenario as TOML)",
    )
    substeps: int = param(1, kind="int", ge=1, doc="plant integration steps per sampling period")

    def check(self, prefix):
        if not self.dt <= self.duration:
            raise ScenarioError(f"{prefix}.duration", self.duration, f"at least simulation.dt = {self.dt}")
        n = self.duration / self.dt
        if n < 1.0 - 1e-9:
            raise ScenarioError(f"{prefix}.duration", self.duration, f"at least simulation.dt = {self.dt}")
        if n > MAX_STEPS:
            raise ScenarioError(
                f"{prefix}.dt", self.dt, f"duration / dt at most {MAX_STEPS:.0e} samples (the log is preallocated)"
            )
        if abs(n - round(n)) > 1e-9 * max(1.0, n):
            raise ScenarioError(
                f"{prefix}.duration", self.duration, f"an integer multiple of simulation.dt = {self.dt}"
            )
        steps = round(n) * self.substeps
        if steps > MAX_PLANT_STEPS:
            raise ScenarioError(
                f"{prefix}.substeps",
                self.substeps,
                f"duration / dt x substeps at most {MAX_PLANT_STEPS:.0e} plant steps "
                f"(this would be {steps:.3g}, hours of computing)",
            )

    @property
    def n_steps(self) -> int:
        """Sampling intervals; the run has n_steps + 1 samples (t = 0 ... duration)."""
        return int(round(self.duration / self.dt))


@dataclass(frozen=True)
class InitialParams:
    eta: tuple = param(
        [1.5, 9.5, 9.5, 0.0, 0.0], kind="floats", length=5, doc="[x, y, z, theta, psi] (m, rad); Section V"
    )
    nu: tuple = param([0.0] * 5, kind="floats", length=5, doc="[u, v, w, q, r] (m/s, rad/s); Section V")
    roll: tuple = param(
        [0.0, 0.0],
        kind="floats",
        length=2,
        doc="[phi, p] (rad, rad/s), used by the 6-DOF vehicle.model = 'remus100' only",
    )
    actuators: tuple = param(
        [0.0, 0.0, 0.0],
        kind="floats",
        length=3,
        doc="REMUS [delta_r, delta_s (rad), n (rpm)] at the start (vehicle.model = 'remus100')",
    )

    def check(self, prefix):
        if not abs(self.eta[3]) < math.pi / 2:
            raise ScenarioError(f"{prefix}.eta[3]", self.eta[3], "|theta(0)| < pi/2 (Assumption 4)")
        if not abs(self.eta[4]) <= MAX_ANGLE:
            raise ScenarioError(
                f"{prefix}.eta[4]",
                self.eta[4],
                f"|psi(0)| <= {MAX_ANGLE:g} rad (beyond, float64 cannot resolve one step's turn)",
            )


@dataclass(frozen=True)
class VehicleParams:
    model: str = param(
        "paper-5dof",
        kind="str",
        choices=VEHICLE_MODELS,
        doc="the plant's vehicle: 'paper-5dof' is Eq. (5); 'roll-constrained' Fossen's 6-DOF rigid "
        "body held at roll 0; 'remus100' the 6-DOF REMUS 100 with fins and propeller "
        "(models/remus100/README.md). m, d, restoring stay the controller's nominal model",
    )
    m: tuple = param(
        [25.0, 17.5, 30.0, 22.5, 15.0],
        kind="floats",
        length=5,
        gt=0,
        doc="[m11, m22, m33, m55, m66] (kg, kg m^2), rigid body plus added mass; Table 2",
    )
    d: tuple = param(
        [30.0, 30.0, 30.0, 20.0, 20.0],
        kind="floats",
        length=5,
        ge=0,
        doc="[d11, d22, d33, d55, d66] linear damping; Table 2",
    )
    restoring: float = param(5.0, ge=0, doc="rho g Delta GM_L (N m): pitch restoring G = restoring sin(theta); Table 2")

    def check(self, prefix):
        low, high = min(self.m), max(self.m)
        if low < MIN_MASS or high / low > MAX_MASS_RATIO:
            raise ScenarioError(
                f"{prefix}.m",
                list(self.m),
                f"every mass >= {MIN_MASS:g} and max / min <= {MAX_MASS_RATIO:g} (a positive, "
                "well-conditioned mass matrix; MuJoCo cannot factorise a degenerate one)",
            )


@dataclass(frozen=True)
class UncertaintyParams:
    mode: str = param(
        "constant",
        kind="str",
        choices=("none", "constant", "random"),
        doc="NOTES 12: how the plant's parameters depart from the nominal model",
    )
    delta: float = param(
        0.1, ge=0, le=10, doc="constant Delta, or the upper end of U[0, delta] for random; Table 2: 0.1"
    )


@dataclass(frozen=True)
class DisturbanceParams:
    model: str = param("paper", kind="str", choices=("none", "paper"), doc="Section V disturbance (NOTES 5)")
    scale: float = param(1.0, ge=0, doc="multiplies every disturbance channel")
    phase: float = param(
        0.0,
        ge=-MAX_PHASE,
        le=MAX_PHASE,
        doc="time shift of the disturbance (s); Monte-Carlo draws it; bounded so that "
        "t + phase still resolves one sampling period in float64",
    )


@dataclass(frozen=True)
class ActuatorParams:
    limits: tuple = param(
        [200.0, 240.0, 240.0],
        kind="floats",
        length=3,
        gt=0,
        doc="[tau_u (N), tau_q (N m), tau_r (N m)] symmetric saturation (6); Section V",
    )
    dynamics: str = param(
        "lagged",
        kind="str",
        choices=("lagged", "ideal"),
        doc="'lagged': first-order actuators with the time constants below; 'ideal': "
        "commands act at once (time constants ignored)",
    )
    fin_limit: float = param(
        0.2617993877991494,
        gt=0,
        le=1.5,
        doc="REMUS rudder and stern-plane angle limit (rad); PythonVehicleSimulator: 15 deg",
    )
    rpm_limit: float = param(1525.0, gt=0, doc="REMUS propeller limit (rpm); PythonVehicleSimulator: 1525")
    fin_time_constant: float = param(0.1, ge=0, doc="REMUS fin time constant T_delta (s); PythonVehicleSimulator")
    rpm_time_constant: float = param(1.0, ge=0, doc="REMUS propeller time constant T_n (s); PythonVehicleSimulator")
    torque_time_constant: float = param(
        0.0,
        ge=0,
        doc="the paper vehicle's actuators with dynamics = 'lagged': "
        "a first-order lag (s) on the applied torques, per sample; "
        "0: the paper's torques act at once",
    )
    allocation_speed: str = param(
        "measured",
        kind="str",
        choices=("measured", "water"),
        doc="REMUS allocation: invert the fin and thrust maps at the measured velocity "
        "('measured', what the controller sees: ground-relative) or at the "
        "water-relative one ('water', as a DVL in water-track mode would give it; "
        "the true current is subtracted)",
    )
    allocation_min_speed: float = param(
        0.1,
        gt=0,
        doc="REMUS allocation: the fins' effectiveness is taken at "
        "no less than this speed (m/s), so that at rest the "
        "inversion stays finite (and saturates)",
    )


@dataclass(frozen=True)
class MetricsParams:
    settle_band: tuple = param(
        [0.1, 0.05, 0.05],
        kind="floats",
        length=3,
        gt=0,
        doc="[rho (m), theta, phi (rad)]: settling time is the last time |error| exceeds it",
    )
    distance_band: float = param(
        0.1,
        gt=0,
        doc="distance (m) to p_h: distance_to_reference.settling_time is the "
        "last time |p - p_h| exceeds it (issue 10: 0.1 m)",
    )


@dataclass(frozen=True)
class PlantParams:
    name: str = param("ode", kind="str", doc="plant backend: 'ode' (analytic, Eqs 4-5) or 'mujoco'")
    model: str = param(
        "paper-5dof",
        kind="str",
        choices=("paper-5dof", "roll-constrained"),
        doc="the earlier name of vehicle.model for the paper's vehicle (used when vehicle.model "
        "is left at 'paper-5dof'): 'paper-5dof' is Eq. (5) (roll rate dropped); "
        "'roll-constrained' is Fossen's 6-DOF rigid body held at roll 0 (p = -r tan(theta) kept)",
    )
    m44: float = param(
        5.0,
        gt=0,
        doc="roll inertia incl. added mass (kg m^2), used only by 'roll-constrained' "
        "(not in Table 2; of the order of m55 / 4 for a slender hull)",
    )


# [capture]: flown by auv_mujoco/engine/capture.py, described here with the other sections (the schema imports
# no controller wrapper)
CAPTURE_MODES = ("auto", "off", "planned")
CAPTURE_ENGAGE = ("always", "late")
CAPTURE_PLANNERS = ("compiled", "compiled+ipopt")
CONTROLLER_ALONE = (("capture.mode", "off"),)
"""The override that runs the scenario's controller from t = 0, without the planned capture in front of it."""


def controller_alone(scenario: "Scenario") -> "Scenario":
    """``scenario`` with ``[capture] mode = "auto"`` read as "off" (an explicit "planned" is kept): for the
    studies that measure the controller itself (its repairs, gains, triggers, the plants' agreement, the
    paper's study), where a plan flown in front of it would hide what they measure and exist for one of the
    controllers compared only (paper-v2 carries the capture, the baselines do not)."""
    return scenario if scenario.capture.mode != "auto" else scenario.with_overrides(CONTROLLER_ALONE)


def raw_controller_alone(raw: dict) -> dict:
    """:func:`controller_alone` of a raw scenario table (in place; returned)."""
    if raw.get("capture", {}).get("mode", "auto") == "auto":
        apply_overrides(raw, CONTROLLER_ALONE)
    return raw


@dataclass(frozen=True)
class CaptureParams:
    mode: str = param(
        "auto",
        kind="str",
        choices=CAPTURE_MODES,
        doc="'off': the scenario's controller from t = 0 (the paper's loop); 'planned': a witnessed trajectory "
        "onto p_h first, re-solved every replan_every s, then the controller (auv_mujoco/engine/capture.py); "
        "'auto': 'planned' in front of a controller version that carries the capture (paper-v2, the default: "
        "Controller.CAPTURE) on a plant that names an analytic model as its hull, which the plans are solved on "
        "(Plant.capture_hull: the paper vehicle in calm water on the analytic plant, its own model, or on MuJoCo, "
        "the roll-constrained one; without sensors or actuator lag), else 'off' (baselines, plugins, "
        "paper-v0/v1, REMUS 100, a current)",
    )
    engage: str = param(
        "late",
        kind="str",
        choices=CAPTURE_ENGAGE,
        doc="'late': plan only where the controller alone, flown at t = 0 on the model hull (model_delta, calm "
        "water) from the measured start, would not be on p_h by the latest arrival (min(max_horizon, T_c)); "
        "elsewhere the controller runs from t = 0 as with mode = 'off' (a start it settles in time keeps the "
        "paper's loop; docs/diagnosis.md, mode 23); 'always': plan at every start",
    )
    prediction_window: float = param(
        2.0,
        ge=1,
        le=100,
        doc="engage = 'late''s prediction flies the controller alone for at least this times the latest arrival "
        "(min(max_horizon, T_c)), however short the run: a run shorter than its settling otherwise engages the "
        "capture where the full run would not (a 2-s run of the paper's start, which settles at 3.5 s).  2: the "
        "acceptance criterion's 'on p_h for t >= 2 T_c'; a run at least this long predicts over its own duration",
    )
    replan_every: float = param(
        0.25,
        gt=0,
        le=100,
        doc="s between re-solves of the plan from the measured state (receding horizon), each warm-started "
        "from the last: about ten over a 3-s capture (the value measured in docs/diagnosis.md, mode 23; not tuned)",
    )
    min_horizon: float = param(
        0.1,
        ge=0,
        le=100,
        doc="s: no re-solve when less than this is left to T; the last plan is flown to T.  The last 0.6 s flown "
        "open loop (the value before issue 28's measurement) left the real hull about 0.04 m ahead of p_h at the "
        "handover under Delta, where the fresh controller brakes (surge's alpha_u 0.05 m/s against the path's "
        "0.40) and theta_e, phi_e leave their band for about 0.5 s: pt-study, T_c = 2 s, first 100 draws: 42 % "
        "settled within T_c at 0.6 s, 67 % at 0.25 s, 70 % at 0.1 s (docs/diagnosis.md, mode 23)",
    )
    max_horizon: float = param(
        6.0,
        gt=0,
        le=1000,
        doc="s: a start whose earliest horizon found is later, or later than the controller's T_c (and than their "
        "smaller plus arrival_grace), is left to the controller from t = 0, and no re-solve puts T beyond that "
        "deadline (the default's median distance settling on "
        "the envelope is about 6.6 s; and reversing belongs to the capture, which the controller allows only "
        "before T_c)",
    )
    slip: tuple = param(
        [0.01, 0.03, 0.1, 0.3],
        kind="floats",
        ge=0,
        le=10,
        doc="shares of the time left by which a re-solve that does not reach p_h by T may put T off, tried in "
        "order (Delta and the disturbance can leave the plan's T out of reach); where none reaches, the last plan "
        "is flown on.  The small shares first: [0.1, 0.3] put T off by 0.2-0.3 s where less would do (envelope "
        "seed 7, first 100 starts on MuJoCo: 19 runs handed over more than 0.05 s after their first plan's "
        "arrival, 6.4 s in all, mean distance settling 2.743 s; with [0.01, 0.03, 0.1, 0.3] 11 runs, 4.1 s, "
        "2.720 s; [0.03, 0.1, 0.3] 18, 4.9 s, 2.728 s; docs/diagnosis.md, mode 23)",
    )
    slip_resolution: float = param(
        0.02,
        gt=0,
        le=100,
        doc="s: where a slip reaches p_h after a smaller one (or T itself) missed, T is put off by the shortest "
        "horizon between the two that a re-solve reaches, found by bisection down to this (each a re-solve warm "
        "from the last that reached: a few more re-solves, only where T is put off); 100: by the slip's own "
        "share, as before.  A slip that reaches often does so with room to spare (envelope start 5 on MuJoCo: "
        "1.03 missed, 1.1 reached at 0.005 of the tolerances; the earliest is near 1.04).  Chosen on envelope "
        "seed 7, first 100 starts on MuJoCo, by the mean distance settling: 2.720 s without, 2.706 s at 0.05, "
        "2.699 s at 0.02, 2.702 s at 0.01 (the lateness of the late handovers in all: 4.1 / 2.2 / 1.5 / 1.4 s; "
        "docs/diagnosis.md, mode 23)",
    )
    abort_pitch: float = param(
        1.45,
        gt=0,
        lt=math.pi / 2,
        doc="rad: beyond this |theta| the controller takes over at once (its pitch guard acts on alpha_q; the "
        "plans keep |theta| <= 1.35 on the model hull, and the real one can pitch past it)",
    )
    model_delta: float = param(
        0.15,
        ge=0,
        lt=1,
        doc="Delta of the model hull the plans are solved on: 0.15, the mean of the envelope's U[0, 0.3]",
    )
    max_evaluations: int = param(
        4000,
        kind="int",
        ge=10,
        le=1000000,
        doc="the first plan's watchdog (auv_mujoco/engine/planner.py): residual evaluations, a Jacobian counted "
        "as half a flight per interval; about 0.035 ms each in calm water, so 4000 bound a search stage at about "
        "0.15 s of CPU (the envelope's first 100 starts: the first chain takes a median 2655, its largest 4006; "
        "with second_chain, which has a budget of its own, 4463 and 6330 in all: benchmarks/bench_capture.py "
        "--starts 100). An evaluation budget rather than a wall-time limit, so that a plan is the same on every machine and executor",
    )
    resolve_evaluations: int = param(
        300,
        kind="int",
        ge=10,
        le=1000000,
        doc="a re-solve's watchdog, as max_evaluations: a re-solve starts from the flown plan and is done in a "
        "few Jacobians where it reaches p_h at all",
    )
    arrival_box: float = param(
        0.8,
        gt=0,
        le=1,
        doc="a solve stops once every arrival residual is within this share of its tolerance (reach's check "
        "accepts 1): the margin left for Delta and the disturbance (the issue-28 prototype's 0.8; not tuned)",
    )
    handover_los: bool = param(
        True,
        kind="bool",
        doc="the controller's own LOS errors theta_e, phi_e at the handover are arrival residuals too, scaled by "
        "metrics.settle_band (so the controller takes over inside its settling band); false: the arrival's "
        "position, velocity and attitude alone (before issue 28: about 0.1 rad at the handover)",
    )
    handover_ahead: float = param(
        0.0125,
        gt=0,
        doc="m: with handover_los, the handover is at most this (times arrival_box: 0.01 m) ahead of p_h along the "
        "path, a one-sided arrival residual ('inf': none).  Ahead of p_h the controller's surge law brakes hard (0.14 "
        "m/s commanded at 0.02 m ahead, p_h at 0.40 m/s), its speed-scheduled lookahead shrinks with that command "
        "(0.53 -> 0.26 m), and the LOS errors the arrival had inside their band leave it: at T_c = 2 s all 34 of "
        "1000 pt-study draws that handed over by T_c and settled late were 0.019-0.034 m ahead (docs/diagnosis.md, "
        "mode 23)",
    )
    handover_behind: float = param(
        0.01,
        ge=0,
        le=0.04,
        doc="m: with handover_los, the re-solves' one-sided along-track row counts from this far behind p_h: they "
        "hand the model hull over at most handover_ahead * arrival_box - handover_behind ahead of p_h (0.01 - 0.01: "
        "at or behind it; 0: at most 0.01 m ahead). A re-solve that does not reach with the margin is tried "
        "once more without it, from where it ended, and T is put off without it; the first plan counts from p_h, "
        "so the arrival time stays as without it. The real hull under Delta and the disturbance handed over 0.01-0.024 m further ahead than the plan, "
        "where the surge law brakes (alpha_u 0.12-0.21 m/s, p_h at 0.40) and the lookahead, 0.125 m + |alpha_u|, "
        "shrinks to half, so theta_e, phi_e left their band: 6 of the 8 late handovers at T_c = 2 s. pt-study, "
        "T_c = 2 s, 1000 draws: 97.8 % settled within T_c at 0, 98.6 % at 0.01 (8 more, none lost; seed 1: 96.6 -> "
        "97.0 %); 0.02 and 0.03 gained fewer (docs/diagnosis.md, mode 23). At most 0.04 m, the arrival box's "
        "along-track reach (position_tol 0.05 m times 0.8)",
    )
    arrival_grace: float = param(
        0.05,
        ge=0,
        le=1,
        doc="s: where the first plan's search finds none by the latest arrival (min(max_horizon, T_c)), it is "
        "made once more for the latest arrival plus this, and that run's re-solves may put T off up to it.  The "
        "claim is settled by T_c, not handed over by it: the distance and LOS errors enter their bands a median "
        "0.08 s before the handover (pt-study, T_c = 2 s).  A start planned by the latest arrival flies as "
        "without it, and engage = 'late' still asks whether the controller alone is on p_h by the latest arrival "
        "itself.  pt-study, T_c = 2 s, 1000 draws: 98.6 % settled within T_c at 0, 99.7 % at 0.05 (11 more, none "
        "lost; seed 1: 97.0 -> 98.0 %); of the 14 draws without a plan at 0, 4 settle at 0.02, 7 at 0.03, 11 at "
        "0.05, 8 at 0.08, 7 at 0.1: a later deadline finds later plans (docs/diagnosis.md, mode 23)",
    )
    shorten_first_step: float = param(
        0.1,
        gt=0,
        lt=1,
        doc="the first plan's shortening: its first step, as a share of the horizon reached (auv_mujoco/engine/"
        "planner.py: a step grows by half after each shorter horizon reached and halves after each miss); 0.2 "
        "overshot: with shorten_resolution 0.05 and shorten_iterations 15 the envelope tier's median distance "
        "settling was 2.56 s, with 0.1, 0.01 and 18 it is 2.49 s (auv-track acceptance, 1000 starts)",
    )
    shorten_resolution: float = param(
        0.01,
        gt=0,
        le=1,
        doc="s: the first plan's shortening stops once its step is below this: the arrival is at most about "
        "this later than the shortest horizon the warm-started solves reach; 0.01 against 0.05 (first step 0.1) moved the "
        "envelope's first 200 starts from 2.64 to 2.56 s of median distance settling for 0.05 s more CPU per "
        "run, 0.005 gained nothing more (2.50 against 2.49 s on the 1000)",
    )
    restarts: int = param(
        2,
        kind="int",
        ge=0,
        le=1000,
        doc="random starting commands tried at the latest arrival after zero torque, where zero torque reaches "
        "nothing (fixed seed: the same plan on every executor)",
    )
    retry_horizon: float = param(
        1.25,
        ge=0,
        le=100,
        doc="where the first plan's search from max_horizon ends beyond the latest arrival, it is made once more "
        "from this times the latest arrival (0: not): shortening from 6 s to 2 s loses its warm start on the way",
    )
    second_chain: float = param(
        1.1,
        ge=0,
        le=100,
        doc="where the first plan's search from max_horizon finds a plan by the latest arrival, a second shortening "
        "from zero torque on this times its arrival (a budget of max_evaluations of its own; 0: none), and the "
        "earlier of the two is flown: where a shortening ends depends on the path its first horizon set "
        "(auv_mujoco/engine/planner.py).  Chosen on envelope seed 7's first 100 starts: the median first-plan "
        "arrival 2.64 s without, 2.54 s at 1.1, 2.56-2.60 s at the other factors from 1.02 to 2 (MuJoCo's hull; Eq. (5): 2.62 -> 2.55 s), "
        "for about 0.07 s of CPU per first plan (docs/diagnosis.md, mode 23)",
    )
    surge_switches: tuple = param(
        [0.6, 0.4, 0.25],
        kind="floats",
        gt=0,
        lt=1,
        doc="where neither the search from max_horizon nor its retry finds a first plan by the latest arrival, "
        "it is searched once more at the latest arrival itself (a budget of max_evaluations of its own), from "
        "zero torque and from bang-bang surge guesses: -1 up to each of these shares of the horizon and +1 "
        "after, then +1 first (pitch and yaw at zero); [] : not.  A start ahead of p_h must back off first, "
        "which no plan shortened from a longer horizon does: of the 35 pt-study draws of 200 the compiled "
        "planner left without a plan at T_c = 2 s, zero torque at 2 s itself reached 10, these guesses 31 "
        "(docs/diagnosis.md, mode 23).  Every start the earlier stages serve flies as before",
    )
    dive_guesses: bool = param(
        True,
        kind="bool",
        doc="where the surge guesses find no first plan by the latest arrival either, it is searched once more "
        "there (a budget of max_evaluations of its own) from dive guesses: the mean of IPOPT's plans for four "
        "starts 1.8-2.5 m above p_h (nose-down, dive, pitch back) and its bang-bang form, each also mirrored "
        "(auv_mujoco/engine/planner.py, dive_guesses).  At T_c = 2 s all 24 pt-study draws of 1000 the "
        "earlier stages left without a plan start 1.6-2.5 m above p_h(0); this stage plans 10 of them and 9 "
        "then settle by 2 s (docs/diagnosis.md, mode 23).  false: not.  Every start the earlier stages serve "
        "flies as before",
    )
    planner: str = param(
        "compiled",
        kind="str",
        choices=CAPTURE_PLANNERS,
        doc="'compiled': the first plan and every re-solve by the compiled planner (auv_mujoco/engine/planner.py, "
        "no dependency); 'compiled+ipopt': where the compiled planner finds no first plan by the latest arrival, "
        "CasADi's IPOPT solves the same problem for minimum time (auv_mujoco/engine/ipopt_planner.py; needs the "
        "[ipopt] extra, casadi), and that run's re-solves fall back to IPOPT where the compiled one does not "
        "reach p_h; every start the compiled planner serves flies as with 'compiled', bit for bit.  'compiled' "
        "by default: casadi is 277 MB and an optional extra, and a change of the default is a new controller "
        "version (docs/diagnosis.md, mode 23, has the measurement)",
    )
    horizon_growth: tuple = param(
        [1.0, 1.5, 2.0],
        kind="floats",
        ge=1,
        le=100,
        doc="the first plan's horizons, as multiples of max_horizon, tried in order until one is reached "
        "and then shortened (reach's horizons 6, 9, 12 s): a start that 6 s does not reach from zero torque is "
        "often reached on 9 s and shortened below T_c from there (52 of 60 envelope starts with [1] alone, 59 "
        "with [1, 1.5, 2]: benchmarks/bench_capture.py)",
    )
    shorten_iterations: int = param(
        18,
        kind="int",
        ge=1,
        le=1000,
        doc="Jacobians per solve while the first plan's horizon is shortened, each warm-started from the last "
        "reached plan: 8 leaves the arrival about 0.14 s later on the envelope's median (2.74 s against 2.60 s) "
        "for 0.05 s less CPU (benchmarks/bench_capture.py); 18 against 15, with the finer shortening, 2.49 "
        "against 2.51 s on the envelope tier's 1000 starts",
    )


@dataclass(frozen=True)
class Component:
    """A registry component: its name and its validated parameters."""

    name: str
    params: object


@dataclass(frozen=True)
class Scenario:
    simulation: SimulationParams
    initial: InitialParams
    vehicle: VehicleParams
    reference: Reference
    uncertainty: UncertaintyParams
    disturbance: DisturbanceParams
    actuators: ActuatorParams
    controller: Component
    trigger: Component
    metrics: MetricsParams = field(default_factory=MetricsParams)
    plant: PlantParams = field(default_factory=PlantParams)
    current: CurrentParams = field(default_factory=CurrentParams)
    sensors: SensorParams = field(default_factory=SensorParams)
    remus100: Remus100Params = field(default_factory=Remus100Params)
    capture: CaptureParams = field(default_factory=CaptureParams)
    source: str = "<defaults>"

    @property
    def vehicle_model(self) -> str:
        """vehicle.model, or the older plant.model when vehicle.model is left at its default."""
        return self.vehicle.model if self.vehicle.model != "paper-5dof" else self.plant.model

    def to_dict(self) -> dict:
        out: dict[str, Any] = {}
        for name in SECTIONS:
            value = getattr(self, name)
            if name == "reference":
                out[name] = {
                    ax: {"offset": s.offset, "rate": s.rate, "terms": [list(t) for t in s.terms]}
                    for ax, s in (("x", value.x), ("y", value.y), ("z", value.z))
                }
            elif isinstance(value, Component):
                out[name] = {"name": value.name, **to_table(value.params)}
            else:
                out[name] = to_table(value)
        return out

    def with_overrides(self, overrides) -> "Scenario":
        raw = self.to_dict()
        apply_overrides(raw, overrides)
        return build_scenario(raw, source=self.source)


def _axis(raw, name, source):
    if not isinstance(raw, dict):
        raise ScenarioError(name, raw, "a table {offset, rate, terms}", source)
    reject_unknown(raw, ("offset", "rate", "terms"), name, source)
    num = {"kind": "float", "gt": None, "ge": None, "lt": None, "le": None, "choices": None, "length": None}
    offset = coerce(f"{name}.offset", raw.get("offset", 0.0), num, source)
    rate = coerce(f"{name}.rate", raw.get("rate", 0.0), num, source)
    terms = raw.get("terms", [])
    if not isinstance(terms, list):
        raise ScenarioError(f"{name}.terms", terms, "a list of [amplitude, omega, phase]", source)
    if len(terms) > MAX_TERMS:
        raise ScenarioError(f"{name}.terms", f"<{len(terms)} terms>", f"at most {MAX_TERMS} terms per axis", source)
    parsed = []
    for i, term in enumerate(terms):
        if (
            not isinstance(term, list)
            or len(term) != 3
            or any(isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x) for x in term)
        ):
            raise ScenarioError(f"{name}.terms[{i}]", term, "[amplitude, omega, phase], three finite numbers", source)
        if not abs(term[2]) <= MAX_PHASE:
            raise ScenarioError(f"{name}.terms[{i}]", term, f"a phase within +-{MAX_PHASE:g} rad", source)
        parsed.append(tuple(float(x) for x in term))
    return AxisSeries(offset, rate, tuple(parsed))


def _component(raw, section, kind, source):
    if raw is not None and not isinstance(raw, dict):
        raise ScenarioError(section, raw, "a table with a name, e.g. [" + section + '] name = "paper"', source)
    raw = dict(raw or {})
    if "name" not in raw:
        raise ScenarioError(f"{section}.name", None, "required: one of " + ", ".join(registry.names(kind)), source)
    name = raw.pop("name")
    cls = registry.load(kind, name, field=f"{section}.name", source=source)
    return Component(name, from_table(cls.Params, raw, section, source))


def build_scenario(raw: dict, source: str = "<dict>") -> Scenario:
    """Validate a raw scenario dict (as parsed from TOML) into a Scenario."""
    if not isinstance(raw, dict):
        raise ScenarioError("<scenario>", raw, "a TOML document", source)
    reject_unknown(raw, SECTIONS, "", source)
    ref_raw = raw.get("reference")
    if not isinstance(ref_raw, dict):
        raise ScenarioError("reference", ref_raw, "required: tables reference.x, reference.y, reference.z", source)
    reject_unknown(ref_raw, ("x", "y", "z"), "reference", source)
    for ax in "xyz":
        if ax not in ref_raw:
            raise ScenarioError(f"reference.{ax}", None, "required: a table {offset, rate, terms}", source)
    reference = Reference(*(_axis(ref_raw[ax], f"reference.{ax}", source) for ax in "xyz"))
    scenario = Scenario(
        simulation=from_table(SimulationParams, raw.get("simulation"), "simulation", source),
        initial=from_table(InitialParams, raw.get("initial"), "initial", source),
        vehicle=from_table(VehicleParams, raw.get("vehicle"), "vehicle", source),
        reference=reference,
        uncertainty=from_table(UncertaintyParams, raw.get("uncertainty"), "uncertainty", source),
        disturbance=from_table(DisturbanceParams, raw.get("disturbance"), "disturbance", source),
        actuators=from_table(ActuatorParams, raw.get("actuators"), "actuators", source),
        controller=_component(raw.get("controller"), "controller", "controllers", source),
        trigger=_component(raw.get("trigger"), "trigger", "triggers", source),
        metrics=from_table(MetricsParams, raw.get("metrics"), "metrics", source),
        plant=from_table(PlantParams, raw.get("plant"), "plant", source),
        current=from_table(CurrentParams, raw.get("current"), "current", source),
        sensors=from_table(SensorParams, raw.get("sensors"), "sensors", source),
        remus100=from_table(Remus100Params, raw.get("remus100"), "remus100", source),
        capture=from_table(CaptureParams, raw.get("capture"), "capture", source),
        source=source,
    )
    if (
        scenario.vehicle.model != "paper-5dof"
        and scenario.plant.model != "paper-5dof"
        and scenario.vehicle.model != scenario.plant.model
    ):
        raise ScenarioError(
            "plant.model",
            scenario.plant.model,
            f"the same as vehicle.model = {scenario.vehicle.model!r} (or left at 'paper-5dof')",
            source,
        )
    if scenario.vehicle_model == "remus100":
        check_remus(scenario.remus100, "remus100", source)
        if scenario.capture.mode == "planned":  # the capture's search solves the paper vehicle's Eq. (5)
            raise ScenarioError(
                "capture.mode",
                scenario.capture.mode,
                "'off' or 'auto' for vehicle.model = 'remus100' (paper-5dof or roll-constrained only)",
                source,
            )
    if scenario.plant.name not in registry.plant_names():
        raise ScenarioError("plant.name", scenario.plant.name, "one of " + ", ".join(registry.plant_names()), source)
    check_capture_planner(scenario, source)
    check_reference_sampling(scenario, source)
    check_moving_reference(scenario, source)
    check_log_memory(scenario, source)
    # Components may check themselves against the whole scenario (e.g. a
    # trigger period that must be a multiple of dt).
    for comp, section in ((scenario.controller, "controller"), (scenario.trigger, "trigger")):
        check = getattr(comp.params, "check_scenario", None)
        if check is not None:
            check(scenario, section)
    return scenario


def check_capture_planner(scenario, source) -> None:
    """``capture.planner = "compiled+ipopt"``: :func:`check_ipopt_planner`, before anything is simulated."""
    if scenario.capture.planner != "compiled":
        # the model the capture plans on, as the engine resolves it (simulation.capture_hull): the plant's hull
        # (MuJoCo's is the roll-constrained body, which IPOPT's does not write), else the scenario's own
        plant_cls = registry.load("plants", scenario.plant.name, field="plant.name", source=source)
        model = capture_model(plant_cls, scenario) or scenario.vehicle_model
        guidance = getattr(scenario.controller.params, "guidance", None)
        if getattr(guidance, "approach_curvature", 0.0) > 0.0:
            # casadi_handover_los writes the along-track aim without the braking-curve lookahead
            raise ScenarioError(
                "capture.planner",
                scenario.capture.planner,
                "'compiled' with controller.guidance.approach_curvature > 0 (the IPOPT planner's handover does "
                "not write the braking-curve lookahead)",
                source,
            )
        check_ipopt_planner(model, scenario.capture.planner, source)


def check_ipopt_planner(vehicle_model: str, value: str = "compiled+ipopt", source: str | None = None) -> None:
    """The IPOPT planner needs casadi (the [ipopt] extra) and the paper vehicle's Eq. (5), the model it writes
    in CasADi: bad input naming ``capture.planner`` otherwise (the scenario's check, and the planner's own)."""
    from importlib.util import find_spec

    if find_spec("casadi") is None:
        raise ScenarioError(
            "capture.planner",
            value,
            "'compiled' (casadi is not installed; 'compiled+ipopt' needs `pip install 'auv-mujoco[ipopt]'`)",
            source,
        )
    if vehicle_model != "paper-5dof":
        raise ScenarioError(
            "capture.planner",
            value,
            f"'compiled' for a capture planned on the {vehicle_model!r} hull (vehicle.model, or MuJoCo's "
            "roll-constrained one: the IPOPT planner solves paper-5dof's Eq. (5))",
            source,
        )


def check_remus(params, prefix, source):
    try:
        _check_remus(params, prefix)
    except ScenarioError as err:
        raise ScenarioError(err.field, err.value, err.allowed, source) from None


def check_reference_sampling(scenario: Scenario, source) -> None:
    """A reference sinusoid faster than the sampling's Nyquist frequency (pi / dt) cannot be tracked or logged."""
    nyquist = math.pi / scenario.simulation.dt
    for ax in "xyz":
        for i, (_, omega, _) in enumerate(getattr(scenario.reference, ax).terms):
            if abs(omega) > nyquist:
                raise ScenarioError(
                    f"reference.{ax}.terms[{i}]",
                    omega,
                    f"|omega| <= pi / simulation.dt = {nyquist:.4g} rad/s (the Nyquist frequency of the sampling)",
                    source,
                )


def check_moving_reference(scenario: Scenario, source) -> None:
    """Refuse station keeping (a reference that never moves) and a start on the LOS target.

    The LOS guidance of Eq. (12) steers towards the target point: its angles
    are undefined where the vehicle is on it (rho_e = 0), and a look-ahead
    point needs the path's tangent p_h' / |p_h'|.  A fixed reference (zero
    velocity throughout) is station keeping, which the paper's controller
    does not address: refused here with that reason rather than ending in a
    division by zero at t = 0.
    """
    ref = scenario.reference
    static = all(axis.rate == 0 and all(a == 0 or w == 0 for a, w, _ in axis.terms) for axis in (ref.x, ref.y, ref.z))
    if static:
        raise ScenarioError(
            "reference",
            "a fixed point (zero velocity)",
            "a moving reference: station keeping is not supported (the along-track and lookahead "
            "guidance need the path's direction p_h' / |p_h'|, undefined at rest, and pursuing a "
            "fixed point drives rho_e to 0, where the LOS angles of Eq. (12) and the gains "
            "~ 1/rho_e are singular); give one axis a rate or a sinusoid, e.g. "
            "reference.x.rate = 0.1",
            source,
        )
    # p_h(0) and p_h'(0), from the series' definition (reference.py): offset + rate t + sum A sin(w t + phase)
    axes = (ref.x, ref.y, ref.z)
    p0 = tuple(a.offset + sum(amp * math.sin(ph) for amp, _, ph in a.terms) for a in axes)
    v0 = tuple(a.rate + sum(amp * w * math.cos(ph) for amp, w, ph in a.terms) for a in axes)
    params = scenario.controller.params  # the paper's controller keeps L(0) in [controller.guidance]
    look = getattr(getattr(params, "guidance", params), "lookahead", 0.0) or 0.0
    speed = math.sqrt(sum(v * v for v in v0))
    target = tuple(p + look * v / speed for p, v in zip(p0, v0)) if speed > 0 else p0
    gap = math.dist(scenario.initial.eta[:3], target)
    if gap <= 1e-9 * max(1.0, max(abs(x) for x in target)):
        raise ScenarioError(
            "initial.eta",
            list(scenario.initial.eta),
            f"a start off the LOS target point {list(target)} at t = 0 (on it, rho_e = 0 and the "
            "LOS angles of Eq. (12) are undefined)",
            source,
        )


def log_bytes(scenario: Scenario) -> int:
    """Bytes of the run's preallocated log (samples x columns x 8)."""
    cls = registry.load("controllers", scenario.controller.name)
    width = column_layout(getattr(cls, "DIAGNOSTICS", ())).width
    return (scenario.simulation.n_steps + 1) * width * 8


def _physical_memory() -> int | None:
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        return None


def check_log_memory(scenario: Scenario, source) -> None:
    """Refuse up front a run whose log cannot fit in memory, saying how much it would need."""
    need, have = log_bytes(scenario), _physical_memory()
    if have is not None and need > LOG_MEMORY_SHARE * have:
        sim = scenario.simulation
        raise ScenarioError(
            "simulation.duration",
            sim.duration,
            f"a run whose log fits in memory: {sim.n_steps + 1} samples need "
            f"{need / 2**30:.1f} GiB, more than {LOG_MEMORY_SHARE:.0%} of this machine's "
            f"{have / 2**30:.1f} GiB (shorten the run or raise simulation.dt)",
            source,
        )


STUDY_LOG_COPIES = 2
"""A study's logs are held twice at the end: the chunks' arrays and the gathered (runs, samples, width) one."""


def study_log_bytes(scenario: Scenario, runs: int, log_every: int | None) -> int:
    """Bytes a study of ``runs`` runs keeps of its logs (every ``log_every``-th sample; None: no logs)."""
    if not log_every:
        return 0
    cls = registry.load("controllers", scenario.controller.name)
    width = column_layout(getattr(cls, "DIAGNOSTICS", ())).width
    return STUDY_LOG_COPIES * runs * (scenario.simulation.n_steps // int(log_every) + 1) * width * 8


def check_study_log_memory(need: int, log_every, source=None) -> None:
    """Refuse up front a study whose logs (``need`` bytes, :func:`study_log_bytes`) cannot fit in memory,
    as :func:`check_log_memory` does for one run (``montecarlo --runs 3000 --log-every 1`` took 8 GB in
    30 s before this)."""
    have = _physical_memory()
    if have is not None and need > LOG_MEMORY_SHARE * have:
        raise ScenarioError(
            "--log-every",
            log_every,
            f"a study whose logs fit in memory: they need {need / 2**30:.1f} GiB, more than "
            f"{LOG_MEMORY_SHARE:.0%} of this machine's {have / 2**30:.1f} GiB (log every more samples, "
            "or fewer --runs)",
            source,
        )


NESTING = "nested less deeply (arrays and tables nested hundreds deep exhaust the parser's recursion)"


def parse_value(text: str):
    """A --set value parsed as TOML; a bare word is taken as a string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except RecursionError:  # tomllib parses nested arrays and tables by recursion
        raise ScenarioError("--set", text[:80] + ("..." if len(text) > 80 else ""), NESTING) from None
    except tomllib.TOMLDecodeError:
        if text and all(c.isalnum() or c in "-_./" for c in text):
            return text
        raise ScenarioError("--set", text, "a TOML value (number, string, boolean, list)") from None


def apply_overrides(raw: dict, overrides) -> dict:
    """Apply ``section.key=value`` strings (or (key, value) pairs) in place.

    Setting a component's ``name`` (``trigger.name=periodic``) to another
    component drops the old one's parameters, which the new one would reject
    as unknown keys; keys set earlier in the same call are kept.
    """
    set_here: dict[str, list] = {}
    for item in overrides or ():
        if isinstance(item, str):
            if "=" not in item:
                raise ScenarioError("--set", item, "section.key=value")
            key, text = item.split("=", 1)
            value = parse_value(text.strip())
        else:
            key, value = item
        path = key.strip().split(".")
        if len(path) < 2 or not all(path):
            raise ScenarioError("--set", item, "section.key=value, e.g. controller.Tc=2")
        if path[0] not in SECTIONS:
            raise ScenarioError(key, value, "unknown section" + nearest(path[0], SECTIONS))
        if len(path) == 2 and path[0] in COMPONENTS and path[1] == "name":
            table = raw.get(path[0])
            if isinstance(table, dict) and table.get("name") != value:
                raw[path[0]] = {}
                for earlier, v in set_here.get(path[0], ()):  # keys set here, nested tables included
                    _set(raw[path[0]], earlier, v, key)
        set_here.setdefault(path[0], []).append((path[1:], value))
        _set(raw, path, value, key)
    return raw


def _set(node: dict, path, value, key) -> None:
    """node[path[0]][path[1]]... = value, making the tables on the way."""
    for part in path[:-1]:
        nxt = node.setdefault(part, {})
        if not isinstance(nxt, dict):
            raise ScenarioError(key, value, f"{part} is not a table")
        node = nxt
    node[path[-1]] = value


def embedded_path(name: str):
    return resources.files("auv_mujoco.models").joinpath(f"{name}.toml")


def read_toml(source, depth: int = 0, chain: tuple = ()) -> tuple[dict, str]:
    """Parse a scenario source: None (the default), an embedded name or a path.

    ``chain``: the files already being read through ``extends`` (a cycle is reported as one).
    """
    if source is None:
        source = DEFAULT_SCENARIO
    text_source = str(source)
    path = Path(text_source)
    # is_file, not exists: a directory named "paper" in the working directory must not shadow
    # the embedded scenario (read_text on it raised IsADirectoryError, a traceback)
    if not path.is_file() and text_source.removesuffix(".toml") in EMBEDDED:
        ref = embedded_path(text_source.removesuffix(".toml"))
        label = f"<embedded {text_source.removesuffix('.toml')}.toml>"
        text = ref.read_text()
    else:
        if not path.is_file():
            raise ScenarioError(
                "--scenario",
                text_source,
                "an existing TOML file or one of the embedded scenarios: " + ", ".join(EMBEDDED),
            )
        label = str(path)
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as err:
            raise ScenarioError("--scenario", text_source, f"a readable UTF-8 TOML file ({err})") from None
    try:
        raw = tomllib.loads(text)
    except RecursionError:  # tomllib parses nested arrays and tables by recursion
        raise ScenarioError("<toml>", label, f"TOML {NESTING}") from None
    except tomllib.TOMLDecodeError as err:
        message = str(err)
        if "end of document" in message:  # tomllib names no line there (an unclosed [ or "); we do
            message += f" (line {text.count(chr(10)) + (not text.endswith(chr(10)))}, the last)"
        raise ScenarioError("<toml>", label, f"malformed TOML: {message}") from None
    base = raw.pop("extends", None)
    if base is not None:
        # ``extends = "paper"``: start from that scenario (embedded name or a
        # path relative to this file) and overlay this file's tables.
        if not isinstance(base, str):
            raise ScenarioError("extends", base, "the name or path of a base scenario", label)
        embedded = base.removesuffix(".toml") in EMBEDDED and not (path.parent / base).is_file()
        if not embedded and not base.endswith(".toml"):
            # extends reads only scenario files: not any file on the machine
            raise ScenarioError(
                "extends",
                base,
                "an embedded scenario (" + ", ".join(EMBEDDED) + ") or the path of a .toml scenario file",
                label,
            )
        base_path = base if embedded else str(path.parent / base)
        key = f"<embedded {base.removesuffix('.toml')}.toml>" if embedded else str(Path(base_path).resolve())
        here = label if label.startswith("<") else str(path.resolve())
        if key in chain + (here,):
            cycle = " -> ".join((*chain, here, key))
            raise ScenarioError(
                "extends", base, f"a base that does not extend this file again (a cycle: {cycle})", label
            )
        if depth > 8:
            raise ScenarioError("extends", base, "at most 8 levels of extends", label)
        parent, _ = read_toml(base_path, depth + 1, chain + (here,))
        raw = deep_merge(parent, raw)
    return raw, label


def deep_merge(base: dict, top: dict) -> dict:
    out = copy.deepcopy(base)
    for key, value in top.items():
        if (
            key in COMPONENTS
            and isinstance(value, dict)
            and isinstance(out.get(key), dict)
            and "name" in value
            and value["name"] != out[key].get("name")
        ):
            # another component than the base's: the base's parameters are not its own
            out[key] = copy.deepcopy(value)
        elif isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = deep_merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def load_scenario(source=None, overrides=()) -> Scenario:
    """Load, override and validate a scenario (None: the embedded default)."""
    raw, label = read_toml(source)
    raw = copy.deepcopy(raw)
    apply_overrides(raw, overrides)
    return build_scenario(raw, source=label)


def dump_toml(data: dict) -> str:
    """Serialise a scenario dict (tables of scalars and lists) as TOML, keys in their order.

    tomli-w writes it: the TOML writer made for tomllib's reader, which escapes every string TOML requires
    (the hand-written writer before it passed a newline or a control character through as invalid TOML) and
    writes inf and nan.  It puts each array element on a line of its own.
    """
    import tomli_w  # on use: results load without it

    return tomli_w.dumps(data)


__all__ = ["Scenario", "Component", "load_scenario", "build_scenario", "apply_overrides", "dump_toml", "read_toml"]
