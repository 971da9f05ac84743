"""The earliest arrival on p_h that a trajectory of Eq. (5) witnesses (issue 10, deliverables 3 and 4).

``feasibility.py`` estimates each start's fastest settling from below, one
axis at a time, and leaves the couplings of (5) out: the sway that a turn
at speed induces, the heave of a pitched dive, the restoring moment.  It
cannot say whether a start is within reach of an underactuated hull, only
when it is certainly not.  This module searches from above.  It looks for
actuator commands that bring the vehicle onto p_h:

* piecewise-constant torques tau on ``knots`` equal intervals of [0, T],
  each |tau_i| <= ``actuators.limits``;
* integrated by the plant's own RK4 step (``components/plants/ode.rk4_step``),
  ``substeps`` steps per interval, with the nominal mass and damping (Delta
  as in ``feasibility``: a constant Delta if the scenario has one, else 0)
  and no disturbance.

A horizon T counts as *reached* when the state at T is on p_h and moving
with it: each axis of p(T) - p_h(T) within ``position_tol`` (so |p(T) -
p_h(T)| <= sqrt(3) 0.05 m ~ 0.087 m by default), each of p'(T) - p_h'(T) within
``velocity_tol``, |q(T)|, |r(T)| <= ``rate_tol``, and pitch and yaw within
``angle_tol`` of the tangent's.  Along the way |theta| <= ``pitch_limit``
(the controller's pitch guard), and with ``speed_limits`` also |u| <=
alpha_u's limit and |q|, |r| <= alpha_q's and alpha_r's (the controller's
alpha_limits): a trajectory the repaired controller could in principle fly.
That state is the one the tracking controller holds from then on, so T is
an upper bound on the fastest distance settling at these limits (up to the
tolerances, well inside ``metrics.distance_band``).

The search is bounded nonlinear least squares (``scipy.optimize.least_squares``,
trust-region reflective; bounded variables are what it is made for) of
the arrival errors scaled by their tolerances, with the path limits'
excess as further residuals: T is reached where every scaled residual is
<= 1.  First a horizon among ``horizons`` that is reached (multi-start:
zero torque, then ``restarts`` random commands); then ever shorter horizons,
each ``continuation_step`` shorter and warm-started from the last reached
commands held on its intervals, until one is not reached; then bisection
between the two down to ``resolution``.  A start can also bring its own
first guess (a closed loop's torques up to its settling time), tried where
the search alone finds nothing earlier.  The search is local: a horizon it
does not reach may still be within reach, so the time it returns bounds the
fastest settling from above only, and ``inf`` means "none found".
Every time it returns comes with its commands (:class:`Arrival`), which
:func:`arrival_state` integrates again: a witness, not an estimate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..base.errors import ScenarioError
from ..base.params import from_table, param
from ..components.plants.ode import plant_kernel, rk4_step
from ..controllers.guidance import AlongTrack, along_track_point
from ..controllers.los import los_errors
from ..core.disturbance import NONE as NO_DISTURBANCE
from ..core.jit import compiled
from ..core.reference import ReferenceSample
from ..core.vehicle import effective_parameters, kinematics
from ..schema.scenario import build_scenario


@dataclass(frozen=True)
class ReachParams:
    """The arrival's tolerances, the commands' shape and the search's effort."""

    position_tol: float = param(
        0.05,
        gt=0,
        doc="m: each axis of p(T) - p_h(T); sqrt(3) times it, 0.087 m, is inside metrics.distance_band's 0.1 m",
    )
    velocity_tol: float = param(0.05, gt=0, doc="m/s: each axis of p'(T) - p_h'(T) (NED velocity)")
    rate_tol: float = param(0.05, gt=0, doc="rad/s: |q(T)|, |r(T)|")
    angle_tol: float = param(0.05, gt=0, doc="rad: pitch and yaw off the tangent's at T (the LOS settle band's size)")
    pitch_limit: float = param(
        1.35, gt=0, lt=math.pi / 2, doc="rad: |theta| along the way (the repaired controller's pitch guard)"
    )
    limit_tol: float = param(
        0.01,
        gt=0,
        doc="how far (rad, m/s, rad/s) a path limit may be exceeded, at its peak, between the RK4 steps' checks",
    )
    speed_limits: bool = param(
        True,
        kind="bool",
        doc="also |u| <= alpha_limits[0], |q|, |r| <= alpha_limits[1], [2] along the way (the controller's "
        "limits on its virtual controls); false: the torque limits alone (the hull's own reach)",
    )
    knots: int = param(12, kind="int", ge=2, le=200, doc="piecewise-constant command intervals over [0, T]")
    substeps: int = param(6, kind="int", ge=1, le=200, doc="RK4 steps per interval")
    horizons: tuple = param(
        [6.0, 9.0, 12.0], kind="floats", gt=0, le=1000, doc="s: horizons tried, in order, until one is reached"
    )
    restarts: int = param(
        12, kind="int", ge=0, le=1000, doc="random starting commands per horizon before the next is tried"
    )
    continuation_step: float = param(
        0.1,
        ge=0.01,
        le=0.9,
        doc="share by which each step shortens a reached horizon, warm-started from its commands (small steps "
        "keep the warm start close: a bisection's halving loses it)",
    )
    bisection_restarts: int = param(
        3, kind="int", ge=0, le=1000, doc="random perturbations of the warm start tried per shorter horizon"
    )
    resolution: float = param(0.05, ge=1e-4, doc="s: the bisection stops when the bracket is this narrow")
    max_evaluations: int = param(80, kind="int", ge=10, le=100000, doc="residual evaluations per least-squares solve")
    seed: int = param(0, kind="int", ge=0, doc="seed of the random starting commands")


@dataclass(frozen=True)
class Arrival:
    """The earliest reached horizon T (inf: none) and the commands (knots x 3, N / N m) that reach it."""

    time: float
    commands: np.ndarray
    error: float  # the largest scaled arrival residual at T (<= 1: reached)


@compiled
def arrival_intervals(pp, s, t, peaks, sums, commands, first, h, substeps, m, d, G, path_limits):
    """The state and time after the command intervals ``first``, ``first`` + 1, ... of ``commands`` from the
    state ``s`` at time ``t`` (RK4 steps of length ``h``, ``substeps`` per interval), with the running
    ``peaks`` (max |theta|, max |u|, max(|q|, |r|)) and ``sums`` (the time integrals of their squared excess
    over ``path_limits``) carried on.  A piece of :func:`arrival_state`, so that a change in one interval's
    command can be integrated from that interval on (:func:`arrival_jacobian`)."""
    pitch, speed, rate = peaks
    e_pitch, e_speed, e_rate = sums
    for i in range(first, commands.shape[0]):
        tau = (commands[i, 0], commands[i, 1], commands[i, 2])
        for _ in range(substeps):
            s = rk4_step(pp, t, s, h, tau, m, d, G, 0.0, t + h)
            t += h
            a, b, c = abs(s[3]), abs(s[5]), max(abs(s[8]), abs(s[9]))
            pitch, speed, rate = max(pitch, a), max(speed, b), max(rate, c)
            e_pitch += h * max(a - path_limits[0], 0.0) ** 2
            e_speed += h * max(b - path_limits[1], 0.0) ** 2
            e_rate += h * max(c - path_limits[2], 0.0) ** 2
    return s, t, (pitch, speed, rate), (e_pitch, e_speed, e_rate)


@compiled
def arrival_state(pp, s0, commands, horizon, substeps, m, d, G, path_limits):
    """The state at ``horizon`` under ``commands`` held piecewise constant (the plant's RK4, no
    disturbance: pp.scale = 0), the peaks (max |theta|, max |u|, max(|q|, |r|)) along the way, and
    the root-mean-square of their excess over ``path_limits`` in time (the smooth measure the search
    minimises; the peaks are what it accepts by)."""
    h = horizon / (commands.shape[0] * substeps)
    s = (s0[0], s0[1], s0[2], s0[3], s0[4], s0[5], s0[6], s0[7], s0[8], s0[9])
    peaks = (abs(s[3]), abs(s[5]), max(abs(s[8]), abs(s[9])))
    s, _, peaks, sums = arrival_intervals(pp, s, 0.0, peaks, (0.0, 0.0, 0.0), commands, 0, h, substeps, m, d, G,
                                          path_limits)  # fmt: skip
    return s, peaks, excess_rms(sums, horizon)


@compiled
def excess_rms(sums, horizon):
    return (math.sqrt(sums[0] / horizon), math.sqrt(sums[1] / horizon), math.sqrt(sums[2] / horizon))


# the residual layout: 10 arrival errors, 3 root-mean-square path-limit excesses, the handover's 2 LOS errors and
# how far ahead of p_h along the path it is (zero unless asked for), then the 3 path-limit peaks (accepted by, not
# minimised)
N_MINIMISED = 16
LOS = 13
AHEAD = 15
PEAKS = 16
N_RESIDUALS = 19
NO_LOS = (0.0, 0.0, 1.0, 1.0, 1.0, tuple(float(v) for v in AlongTrack()), math.inf, 0.0)
"""``los`` of :func:`scaled_errors` when the LOS errors are not part of the arrival (reach's own search)."""


@compiled
def handover_los(s, goal, los):
    """(theta_e, phi_e, s_along) that the guidance computes at the final state ``s`` towards p_h(T) (``goal``),
    with ``los`` = (1, lookahead L, the LOS sign, theta_e's band, phi_e's band, the along-track aim, the ahead
    tolerance, the behind margin): the controller's own functions (``controllers.guidance.along_track_point``, whose s_along is the
    along-track error, > 0 ahead of p_h, and ``controllers.los.los_errors``)."""
    eta = (s[0], s[1], s[2], s[3], s[4])
    nu = (s[5], s[6], s[7], s[8], s[9])
    reference = ReferenceSample((goal[0], goal[1], goal[2]), (goal[3], goal[4], goal[5]), (goal[9], goal[10], goal[11]))
    target, target_velocity, along, _, _, _ = along_track_point(reference, eta, nu, los[1], 0.0, los[5], 1.0)
    errors, _, _ = los_errors(eta, nu, target, target_velocity, los[2])
    return errors[1], (errors[2] + math.pi) % (2.0 * math.pi) - math.pi, along


@compiled
def scaled_errors(s, peaks, excess, goal, scale, path_limits, limit_tol, los, out):
    """Into ``out``: the arrival errors of the final state ``s`` (:func:`arrival_residuals`' layout)."""
    theta, psi = s[3], s[4]
    velocity = kinematics(theta, psi, s[5], s[6], s[7], s[8], s[9])  # Eq. (4); the NED velocity is its first three
    out[0] = s[0] - goal[0]
    out[1] = s[1] - goal[1]
    out[2] = s[2] - goal[2]
    out[3] = velocity[0] - goal[3]
    out[4] = velocity[1] - goal[4]
    out[5] = velocity[2] - goal[5]
    out[6] = s[8]
    out[7] = s[9]
    out[8] = theta - goal[6]
    # goal[8] = 1: the yaw off the tangent's modulo 2 pi (full turns are free); 0: off goal[7] itself
    out[9] = (psi - goal[7] + math.pi) % (2.0 * math.pi) - math.pi if goal[8] > 0.5 else psi - goal[7]
    for k in range(10):
        out[k] /= scale[k]
    for k in range(3):
        out[10 + k] = excess[k] / limit_tol
        out[PEAKS + k] = max(peaks[k] - path_limits[k], 0.0) / limit_tol
    out[LOS] = 0.0
    out[LOS + 1] = 0.0
    out[AHEAD] = 0.0
    if los[0] > 0.5:
        theta_e, phi_e, along = handover_los(s, goal, los)
        out[LOS] = theta_e / los[3]
        out[LOS + 1] = phi_e / los[4]
        # one-sided: ahead of p_h the controller brakes, and its speed-scheduled lookahead shrinks with its
        # surge command (CaptureParams.handover_ahead); behind it, it speeds up and the lookahead grows
        # (CaptureParams.handover_behind: counted from that far behind p_h)
        out[AHEAD] = max(along + los[7], 0.0) / los[6]
    for k in range(N_RESIDUALS):
        if not math.isfinite(out[k]):
            out[k] = 1e6


@compiled
def scaled_commands(x, limits):
    commands = np.empty(x.shape)
    for i in range(x.shape[0]):
        for j in range(3):
            commands[i, j] = x[i, j] * limits[j]
    return commands


@compiled
def arrival_residuals(pp, s0, x, limits, horizon, substeps, m, d, G, goal, scale, path_limits, limit_tol, los, out):
    """Into ``out``: the arrival errors of the commands ``x * limits`` (x: knots x 3 in [-1, 1]) scaled by
    their tolerances (position, NED velocity (4), q, r, pitch and yaw off the tangent's), then the path
    limits' excess (|theta|, |u|, max(|q|, |r|)) scaled by ``limit_tol``: first its root mean square in time (what
    the search minimises: smooth), then its peak (what it accepts by; not minimised, :func:`arrival_jacobian`
    leaves it out); the LOS errors at the handover and how far it is ahead of p_h along the path (``los``:
    :func:`handover_los`, or :data:`NO_LOS`) sit between the two.  ``goal`` = (p_h(T), p_h'(T), theta, psi, 1 if psi is taken modulo 2 pi else 0, p_h''(T))."""
    s, peaks, excess = arrival_state(pp, s0, scaled_commands(x, limits), horizon, substeps, m, d, G, path_limits)
    scaled_errors(s, peaks, excess, goal, scale, path_limits, limit_tol, los, out)


@compiled
def arrival_jacobian(pp, s0, x, limits, horizon, substeps, m, d, G, goal, scale, path_limits, limit_tol, los, jac):
    """Forward differences of :func:`arrival_residuals` in each command (backward at the bound +1).  A change
    in interval i's command leaves the flight before it as it was, so each difference is integrated from
    interval i's start, kept from the unperturbed flight (the same numbers as a flight from 0, in half the
    steps on average)."""
    n = x.shape[0]
    h = horizon / (n * substeps)
    commands = scaled_commands(x, limits)
    # the unperturbed flight, interval by interval: each interval's starting state, time and running measures
    states = np.empty((n + 1, 10))
    times = np.empty(n + 1)
    measures = np.empty((n + 1, 6))
    s = (s0[0], s0[1], s0[2], s0[3], s0[4], s0[5], s0[6], s0[7], s0[8], s0[9])
    t = 0.0
    peaks = (abs(s[3]), abs(s[5]), max(abs(s[8]), abs(s[9])))
    sums = (0.0, 0.0, 0.0)
    for i in range(n + 1):
        for k in range(10):
            states[i, k] = s[k]
        times[i] = t
        measures[i, 0], measures[i, 1], measures[i, 2] = peaks
        measures[i, 3], measures[i, 4], measures[i, 5] = sums
        if i < n:
            s, t, peaks, sums = arrival_intervals(pp, s, t, peaks, sums, commands[i : i + 1], 0, h, substeps, m, d,
                                                  G, path_limits)  # fmt: skip
    base = np.empty(N_RESIDUALS)
    moved = np.empty(N_RESIDUALS)
    scaled_errors(s, peaks, excess_rms(sums, horizon), goal, scale, path_limits, limit_tol, los, base)
    col = 0
    for i in range(n):
        row = states[i]
        start = (row[0], row[1], row[2], row[3], row[4], row[5], row[6], row[7], row[8], row[9])
        peaks0 = (measures[i, 0], measures[i, 1], measures[i, 2])
        sums0 = (measures[i, 3], measures[i, 4], measures[i, 5])
        for j in range(3):
            step = 1e-6 if x[i, j] + 1e-6 <= 1.0 else -1e-6
            commands[i, j] = (x[i, j] + step) * limits[j]
            s, _, peaks, sums = arrival_intervals(pp, start, times[i], peaks0, sums0, commands, i, h, substeps, m, d,
                                                  G, path_limits)  # fmt: skip
            scaled_errors(s, peaks, excess_rms(sums, horizon), goal, scale, path_limits, limit_tol, los, moved)
            for k in range(N_MINIMISED):
                jac[k, col] = (moved[k] - base[k]) / step
            commands[i, j] = x[i, j] * limits[j]
            col += 1


def nearest_branch(angle: float, origin: float) -> float:
    """``angle`` plus the whole turns that put it within pi of ``origin`` (a yaw on the branch nearest it)."""
    return origin + (angle - origin + math.pi) % (2.0 * math.pi) - math.pi


class ReachProblem:
    """One scenario's arrival problem: the plant, its limits and the reference."""

    def __init__(self, scenario, params: ReachParams | None = None):
        if scenario.vehicle_model not in ("paper-5dof", "roll-constrained"):
            raise ScenarioError(
                "vehicle.model", scenario.vehicle_model, "the paper's vehicle (paper-5dof or roll-constrained)"
            )
        self.params = params or ReachParams()
        self.scenario = scenario
        # calm water: the disturbance model itself off, not only scaled to zero (a zero scale still evaluated
        # Section V's omega(t), a dozen sines and cosines, at three stages of every RK4 step of every flight)
        self.pp = plant_kernel(scenario)._replace(scale=0.0, disturbance=NO_DISTURBANCE)
        delta = scenario.uncertainty.delta if scenario.uncertainty.mode == "constant" else 0.0
        m, d, G = effective_parameters(
            scenario.vehicle.m, scenario.vehicle.d, scenario.vehicle.restoring, (delta,) * 11
        )
        self.m, self.d, self.G = tuple(float(x) for x in m), tuple(float(x) for x in d), float(G)
        self.limits = np.array(scenario.actuators.limits, float)
        alpha = scenario.to_dict()["controller"].get("virtual_control", {}).get("alpha_limits")  # None: without them
        speeds = (
            (float(alpha[0]), float(max(alpha[1], alpha[2])))
            if self.params.speed_limits and alpha is not None
            else (math.inf, math.inf)
        )
        p = self.params
        self.path_limits = np.array([p.pitch_limit, *speeds])
        # True: the arrival's yaw is the tangent's modulo 2 pi, so a trajectory may turn full circles on
        # the way; False: the branch nearest turn_origin (None: the start's yaw), as the capture's plans
        # (capture.py) hold it at the yaw of t = 0 for every re-solve
        self.free_turns = True
        self.turn_origin: float | None = None
        # False: a path limit counts in full from 0; True: a limit the start already exceeds counts from the
        # start's value (the capture re-solves from a measured state the real hull may have pitched past the
        # model's limit with, and no plan from there could otherwise be accepted)
        self.limits_from_start = False
        # the LOS errors at the handover as arrival residuals (the capture's planner sets them: handover_los)
        self.los = NO_LOS
        self.scale = np.array([p.position_tol] * 3 + [p.velocity_tol] * 3 + [p.rate_tol] * 2 + [p.angle_tol] * 2)

    def target(self, horizon: float):
        """p_h(T), p_h'(T) and the tangent's pitch and yaw."""
        row = self.scenario.reference.series(np.array([horizon]))[0]
        p, v = np.asarray(row[0], float), np.asarray(row[1], float)
        return p, v, -math.atan2(v[2], math.hypot(v[0], v[1])), math.atan2(v[1], v[0])

    def _arguments(self, state0, horizon, start=0.0):
        p, v, theta_path, psi_path = self.target(start + horizon)
        if not self.free_turns:  # the tangent's yaw on the branch nearest turn_origin's: no full turn on the way
            psi_path = nearest_branch(psi_path, float(state0[4]) if self.turn_origin is None else self.turn_origin)
        a = self.scenario.reference.series(np.array([start + horizon]))[0][2]
        goal = np.array([*p, *v, theta_path, psi_path, 1.0 if self.free_turns else 0.0, *a])
        return (self.pp, state0, self.limits, float(horizon), self.params.substeps, self.m, self.d, self.G,
                goal, self.scale, self.path_limits, self.params.limit_tol, self.los)  # fmt: skip

    @property
    def minimised(self) -> int:
        """How many residuals the least squares minimise: the 13 before the handover's rows, or with them."""
        return N_MINIMISED if self.los[0] > 0.5 else LOS

    def all_residuals(self, x, args):
        """The scaled residuals of :func:`arrival_residuals` for the flat scaled commands ``x``."""
        out = np.empty(N_RESIDUALS)
        pp, s0, limits, *rest = args
        arrival_residuals(pp, s0, x.reshape(-1, 3), limits, *rest, out)
        return out

    def residuals(self, x, args):
        """What the least squares minimise: all but the peaks."""
        return self.all_residuals(x, args)[: self.minimised]

    def jacobian(self, x, args):
        jac = np.empty((N_MINIMISED, x.size))
        pp, s0, limits, *rest = args
        arrival_jacobian(pp, s0, x.reshape(-1, 3), limits, *rest, jac)
        return jac[: self.minimised]

    def solve(self, state0, horizon, x0, start=0.0, max_evaluations=None):
        """(scaled commands, largest scaled residual) of one least-squares solve on ``horizon``, from
        ``state0`` at time ``start`` (the dynamics do not depend on time in calm water; p_h does)."""
        from scipy.optimize import least_squares

        args = self._arguments(state0, horizon, start)
        sol = least_squares(
            self.residuals, x0, jac=self.jacobian, bounds=(-1.0, 1.0), args=(args,),
            max_nfev=max_evaluations or self.params.max_evaluations, xtol=1e-12, ftol=1e-12, gtol=1e-12,
        )  # fmt: skip
        return sol.x, self.error(self.all_residuals(sol.x, args), state0)

    @staticmethod
    def start_peaks(state0) -> tuple[float, float, float]:
        """What the start itself holds of the path limits' quantities: |theta|, |u| and max(|q|, |r|)."""
        return abs(state0[3]), abs(state0[5]), max(abs(state0[8]), abs(state0[9]))

    def start_limits(self, state0) -> np.ndarray:
        """The path limits (|theta|, |u|, max(|q|, |r|)) a plan from ``state0`` is held to: ``path_limits``, and with
        ``limits_from_start`` a limit the start already exceeds counted from the start's own value."""
        limits = np.array(self.path_limits, float)
        return np.maximum(limits, self.start_peaks(state0)) if self.limits_from_start else limits

    def start_excess(self, state0) -> np.ndarray:
        """What the start already exceeds the path limits by, scaled by limit_tol (zeros without
        ``limits_from_start``): the peaks' residuals count from there (:meth:`error`, the compiled planner).
        Not start_limits minus the limits: a limit may be inf (none), and inf - inf is nan."""
        if not self.limits_from_start:
            return np.zeros(3)
        excess = np.array(self.start_peaks(state0), float) - np.array(self.path_limits, float)
        return np.maximum(excess, 0.0) / self.params.limit_tol

    def check(self, state0, horizon, x, start=0.0) -> float:
        """This problem's own check of the scaled commands ``x`` flown on ``horizon`` from ``state0`` at time
        ``start``: the largest scaled residual (<= 1: reached), whichever planner made them."""
        return self.error(self.all_residuals(np.ravel(x), self._arguments(state0, horizon, start)), state0)

    def error(self, residuals, state0) -> float:
        """The largest scaled residual of :func:`arrival_residuals` (<= 1: reached), with ``limits_from_start``
        the path limits' peaks counted from the start's own excess over them."""
        if not self.limits_from_start:
            return float(np.max(np.abs(residuals)))
        start = self.start_excess(state0)
        peaks = [max(residuals[PEAKS + k] - start[k], 0.0) for k in range(3)]
        return float(max(np.max(np.abs(residuals[:10])), np.max(np.abs(residuals[LOS:PEAKS])), *peaks))

    def earliest(self, eta0, nu0, warm=None) -> Arrival:
        """The search of the module docstring for one start.  ``warm`` = (T, commands (knots x 3)): a horizon
        known to be reachable and commands that nearly reach it, such as a closed loop's own torques up to its
        settling time; tried only where the search alone finds nothing earlier than T (a local search can
        miss what the controller found)."""
        p = self.params
        state0 = np.concatenate([np.asarray(eta0, float), np.asarray(nu0, float)])
        rng = np.random.default_rng(p.seed)
        size = 3 * p.knots
        best = None
        for horizon in p.horizons:
            for k in range(p.restarts + 1):
                x0 = np.zeros(size) if k == 0 else rng.uniform(-1.0, 1.0, size)
                x, err = self.solve(state0, horizon, x0)
                if err <= 1.0:
                    best = self._shorten(state0, horizon, x, err, rng)
                    break
            if best is not None:
                break
        if warm is not None and math.isfinite(warm[0]) and warm[0] > 0.0 and (best is None or warm[0] < best.time):
            x, err = self.solve(state0, float(warm[0]), np.clip(np.ravel(warm[1] / self.limits), -1.0, 1.0))
            if err <= 1.0:
                found = self._shorten(state0, float(warm[0]), x, err, rng)
                best = found if best is None or found.time < best.time else best
        return best if best is not None else Arrival(math.inf, np.zeros((p.knots, 3)), math.inf)

    def _shorten(self, state0, hi, x, err, rng) -> Arrival:
        """From the reached horizon ``hi`` (commands ``x``): shorter horizons by ``continuation_step`` each,
        warm-started from the last reached commands (held on the shorter horizon's intervals), until one is
        not reached; then bisection between the two down to ``resolution``."""
        p = self.params
        lo = 0.0
        while hi * (1.0 - p.continuation_step) > p.resolution:
            shorter = hi * (1.0 - p.continuation_step)
            found = self._attempt(state0, shorter, x, rng)
            if found is None:
                lo = shorter
                break
            hi, (x, err) = shorter, found
        while hi - lo > p.resolution:
            mid = 0.5 * (lo + hi)
            found = self._attempt(state0, mid, x, rng)
            if found is None:
                lo = mid
            else:
                hi, (x, err) = mid, found
        return Arrival(hi, x.reshape(-1, 3) * self.limits, err)

    def _attempt(self, state0, horizon, x, rng):
        """(commands, residual) reached on ``horizon`` from ``x`` or one of ``bisection_restarts`` perturbations
        of it; None if none reaches it."""
        for k in range(self.params.bisection_restarts + 1):
            x0 = x if k == 0 else np.clip(x + rng.normal(0.0, 0.3, x.size), -1.0, 1.0)
            x_new, err = self.solve(state0, horizon, x0)
            if err <= 1.0:
                return x_new, err
        return None


def earliest_arrivals(scenario, eta0, nu0, params: ReachParams | None = None, warm=None) -> list:
    """:class:`Arrival` of each start (rows of eta0, nu0); ``warm``: None or one (T, commands) or None per start."""
    problem = ReachProblem(scenario, params)
    warm = [None] * len(eta0) if warm is None else warm
    return [
        problem.earliest(e, n, w) for e, n, w in zip(np.asarray(eta0, float), np.asarray(nu0, float), warm)
    ]  # fmt: skip


def held_commands(times, torques, horizon: float, knots: int) -> np.ndarray:
    """The mean of a logged torque history (``times``, rows of ``torques``) over each of ``knots`` equal
    intervals of [0, horizon]: a closed loop's commands as a warm start."""
    times, torques = np.asarray(times, float), np.asarray(torques, float)
    edges = np.linspace(0.0, horizon, knots + 1)
    out = np.zeros((knots, 3))
    for k in range(knots):
        inside = (times >= edges[k]) & (times < edges[k + 1]) & np.all(np.isfinite(torques), axis=1)
        if np.any(inside):
            out[k] = torques[inside].mean(axis=0)
    return out


def reach_chunk(task: dict, progress=None) -> dict:
    """:func:`earliest_arrivals` of a chunk of starts; a plain function of plain data, so any executor can
    ship it (``montecarlo.run_chunk``'s convention, for ``montecarlo.execute``; ``progress`` is not used:
    a chunk is a few starts)."""
    scenario = build_scenario(task["scenario"], source=task.get("source", "<reach>"))
    params = from_table(ReachParams, task.get("params") or {}, "reach")
    warm = [
        None if w is None else (w[0], np.asarray(w[1], float)) for w in task.get("warm") or [None] * len(task["eta0"])
    ]
    arrivals = earliest_arrivals(scenario, task["eta0"], task["nu0"], params, warm)
    return {"id": task["id"], "time": [a.time for a in arrivals], "error": [a.error for a in arrivals]}
