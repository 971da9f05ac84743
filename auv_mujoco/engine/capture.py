"""A planned capture (``[capture]``, issue 10): fly a witnessed trajectory onto p_h, then hand over.

The paper's guidance pursues a point on or near p_h. Near the path the last of
the cross-track error then decays at u / L, and L must stay beyond the pivot
point m11 u / d22, so the rate stays below d22 / m11 ~ 1.2 /s at any speed
(docs/diagnosis.md, limit 2). That is why the envelope's median distance
settling stays near 6.5 s. The hull itself can be on p_h at a median of
2.4 s (``reachability.py``, docs/reach.md), but only by a trajectory that does
not pursue: it runs at up to the alpha limit and cuts across to p_h on a timed
manoeuvre.

With ``mode = "planned"`` the loop flies such a trajectory first, where it is
needed (``engage = "late"``, the default): the controller alone is flown at
t = 0 on the model hull (the compiled loop, about 0.1 s), and a start it puts
on p_h by the latest arrival a plan may have (min(``max_horizon``, T_c)) is
left to it, on the compiled loop, bit for bit the run with ``mode = "off"``
(the paper's start is one: 3.5 s against T_c = 5 s).  Elsewhere
(``engage = "always"``: everywhere):

* at t = 0, the compiled planner (``planner.py``: a bounded Gauss-Newton
  solver of ``reachability.ReachProblem``'s arrival residuals) finds
  piecewise-constant torques that put the model hull on p_h, moving with
  it, at the earliest horizon T it reaches by the latest arrival (the model:
  the nominal hull with ``model_delta``, calm water); a plan counts only
  where ``ReachProblem``'s own check passes.  With ``planner =
  "compiled+ipopt"``, a start it finds no plan for by the latest arrival is
  planned by CasADi's IPOPT instead (``ipopt_planner.py``: the same problem
  for minimum time; the ``[ipopt]`` extra), whose runs re-solve by IPOPT
  where the compiled re-solve does not reach p_h.  Where no plan reaches p_h
  by the latest arrival, the search is made once more for the latest
  arrival plus ``arrival_grace`` (0.05 s): the claim is settled by T_c, and
  the errors enter their bands about 0.08 s before the handover (median),
  so a plan handed over just after T_c is still settled by it;
* every ``replan_every`` seconds the torques are solved again from the
  measured state for the time left to T (receding horizon, warm-started from
  the current plan), which corrects what Delta and the disturbance did to the
  flight; below ``min_horizon`` left the last plan is flown to T.  The
  re-solves count the handover's along-track row from ``handover_behind``
  behind p_h (the real hull ended up to 0.024 m further ahead than the
  plan, where the fresh controller brakes and its lookahead halves), try
  the same horizon without it where they miss, and put T off without it;
* the plan's torques go to the actuators as they change (the event trigger
  is bypassed: it would transmit −(1 + mu)(|tau| + j_bar) sign(v_e) instead);
* at T (or at once where |theta| passes ``abort_pitch``) the scenario's
  controller and trigger take over, both reset and on a clock started at T,
  so that the transient bound starts from the errors they take over and the
  trigger's first sample transmits.

A plan ends on the tangent's yaw nearest the yaw at t = 0
(``ReachProblem.free_turns = False``, ``turn_origin``), re-solves included,
so it cannot loop; a re-solve is flown only where it reaches p_h (a path
limit the measured state already exceeds counted from there), else it may
put T off by ``slip``, then by the least a re-solve reaches within that share
(bisection down to ``slip_resolution``), else the current plan is flown on.

The scenario's controller runs beside the plan from t = 0, so that its LOS
errors and bound are logged throughout; it is reset at the handover. A start
whose earliest horizon exceeds ``max_horizon`` or the controller's T_c, and
then their smaller plus ``arrival_grace`` (or for which none is found), is
left to the controller from t = 0, and no re-solve puts the arrival past
the deadline its first plan had.

Where the controller, trigger and plant have compiled kernels (the analytic
5-DOF stage and MuJoCo's), the flight is flown on the compiled loop too
(``simulation.fly_capture``, ``kernel.flight_chunk`` and
``mujoco_flight_chunk``: the plan between re-solves, each re-solve made here
by :meth:`CaptureController.update_plan`), and the rest of the run after the
handover; elsewhere (sensors, a plugin without a kernel) on the Python loop,
through this class's ``compute``.  The model hull is the one the plant names
(``Plant.capture_hull``: MuJoCo's is the roll-constrained body).  The capture
costs about 0.2 s of CPU per engaged 20-s envelope run on either plant
(median; ``benchmarks/bench_capture.py --runs 100``; it was 5.6 s with
``scipy.optimize.least_squares`` as the search and the Python loop).  The
default, ``mode = "off"``, is the paper's loop; the measurements are in
docs/diagnosis.md, mode 23.
"""

from __future__ import annotations

import math

import numpy as np

from ..base.errors import ScenarioError, SimulationFailure
from ..controllers.base import ControlOutput
from ..schema.scenario import CaptureParams
from .metrics import distance_settling
from .planner import Planner
from .reachability import NO_LOS, ReachParams, ReachProblem

COMPONENT_FAULTS = ("controller", "trigger", "loop")
"""Failure channels of a component's own fault (``simulation.component_failure``), not of the vehicle."""


def latest_arrival(scenario, params: CaptureParams | None = None) -> float:
    """s: the latest a plan may arrive (and hand over): min(max_horizon, the controller's T_c); a start with no
    plan by then may have one by ``arrival_grace`` later (:meth:`CaptureController.update_plan`)."""
    p = params or scenario.capture
    return min(p.max_horizon, float(getattr(scenario.controller.params, "Tc", math.inf)))


def prediction_duration(scenario, params: CaptureParams | None = None) -> float:
    """s: how long engage = "late"'s prediction flies: the run's duration, at least prediction_window times
    the latest arrival."""
    p = params or scenario.capture
    return max(scenario.simulation.duration, p.prediction_window * latest_arrival(scenario, p))


def settling_alone(
    scenario, controller=None, eta=None, nu=None, params: CaptureParams | None = None, hull=None, *, simulate
) -> float:
    """engage = "late"'s prediction: the distance settling of the controller alone (a fresh copy of
    ``controller``, else the scenario's; the scenario's trigger), flown from (eta, nu) (default: the
    scenario's start) at t = 0 on the model hull (Delta = model_delta) in calm water for
    :func:`prediction_duration`, and stopped once it is off p_h after the latest arrival (``driver.OffPathAfter``,
    the compiled loop); inf where it is not on p_h by the latest arrival or the vehicle stops (the plant, or the
    controller's own failure on a channel u, q, r); -inf where a component's fault ended it (a plugin that
    raised or answered wrongly: channel controller, trigger or loop), which is no reason to plan: the run goes
    as without the capture and reports the fault where it happens.  The compiled loop: a few tens of ms.
    ``hull``: the analytic model the capture plans on (``simulation.capture_hull``; None: the scenario's own).
    ``simulate``: ``simulation.simulate``, handed in by the engine that runs the capture (the capture is a
    layer below the engine and does not import it: pyproject.toml's [tool.importlinter])."""
    import copy

    p = params or scenario.capture
    overrides = prediction_overrides(scenario, p, hull)
    if eta is not None:
        overrides += [("initial.eta", [float(x) for x in eta]), ("initial.nu", [float(x) for x in nu])]
    alone = None
    if controller is not None:
        alone = copy.deepcopy(controller)
        alone.reset()
    try:
        model = scenario.with_overrides(overrides)
    except ScenarioError:  # a measured start the scenario's checks refuse (on the LOS target): plan instead
        return math.inf
    # stopped once it is off p_h after the latest arrival: it is late then, whatever follows (on the compiled
    # loop: a 40-s prediction of a start it does not settle by T_c = 2 s is flown for 4 s)
    latest = latest_arrival(scenario, p)
    results = simulate(model, controller=alone, stop_off_path_after=latest)
    settling = distance_settling(results) if results.completed else None  # a stopped run's is not read
    return in_time_or_late(predicted_settling(results.completed, results.failure, settling), latest)


def in_time_or_late(alone: float, latest: float) -> float:
    """The prediction's answer as every loop gives it: its distance settling where that is by the latest
    arrival, else inf (late; a prediction stopped there, ``driver.OffPathAfter``, knows no more), and -inf
    (a component's fault) as it is."""
    return alone if alone <= latest else math.inf


def prediction_overrides(scenario, params: CaptureParams | None = None, hull: str | None = None) -> list:
    """The prediction's scenario, as overrides of ``scenario``: the controller alone on the model hull (the
    analytic plant of the model ``hull`` the plans are solved on, whatever plant the run flies, :func:`hull_overrides`;
    Delta = model_delta, constant) in calm water, for :func:`prediction_duration`.  One list for a single run's
    prediction (:func:`settling_alone`) and a batch's (``batch._captured_batch``), so that a member's equals its
    single run's."""
    p = params or scenario.capture
    return [("capture.mode", "off"), ("disturbance.scale", 0.0), ("uncertainty.mode", "constant"),
            ("uncertainty.delta", p.model_delta), ("plant.name", "ode"), *hull_overrides(scenario, hull),
            ("simulation.duration", prediction_duration(scenario, p))]  # fmt: skip


def hull_overrides(scenario, hull: str | None) -> list:
    """The overrides that make the analytic plant integrate the model ``hull`` (``vehicle.model``), none where it
    is the scenario's own already (or None): MuJoCo's hull is the roll-constrained body, the paper's Eq. (5)
    is the scenario's default."""
    if hull is None or hull == scenario.vehicle_model:
        return []
    return [("vehicle.model", hull), ("plant.model", hull)]


def predicted_settling(completed: bool, failure: dict | None, settling: float | None) -> float:
    """:func:`settling_alone`'s answer from the prediction's outcome: its distance settling; inf where it is
    not on p_h by the end or the vehicle stopped; -inf where a component's fault ended it."""
    if failure is not None and failure["channel"] in COMPONENT_FAULTS:
        return -math.inf
    return float(settling) if completed and settling is not None else math.inf


def capture_record(engage, alone, planned_arrival=None, handover=None, solves=(), flight_samples=0,
                   planned_by=None) -> dict:  # fmt: skip
    """results.extra["capture"] (and the run's summary): ``engage``; with engage = "late" the controller alone's
    predicted distance settling (None: not predicted, or not on p_h by the latest arrival, or it stopped,
    or a component's fault ended it); the first plan's arrival (None: none found by the latest arrival, or not searched); the handover time (None:
    never); the re-solves ((t, horizon, largest scaled residual) each) and how many of them reached p_h; the
    samples flown on the plan before the handover (0: none; on either loop); with ``planned_by`` (``[capture]
    planner = "compiled+ipopt"``: "compiled", "ipopt" or "none") also which planner made the first plan."""
    record = {
        "engage": engage,
        "controller_alone": alone if alone is not None and math.isfinite(alone) else None,
        "planned_arrival": planned_arrival,
        "handover": handover,
        "solves": len(solves),
        "reached": sum(1 for _, _, err in solves if err <= 1.0),
        "flight_samples": int(flight_samples),
    }
    if planned_by is not None:
        record["planned_by"] = planned_by
    return record


def unplanned_by(p: CaptureParams) -> str | None:
    """:func:`capture_record`'s ``planned_by`` of a run without a plan: "none" with planner = "compiled+ipopt",
    None (not recorded) with the compiled default."""
    return None if p.planner == "compiled" else "none"


def handover_los_parameters(controller, scenario, p: CaptureParams | None = None) -> tuple:
    """``reachability.handover_los``'s parameters for the controller the capture hands over to: its along-track
    guidance (the kernel spec's ``params.guidance``, asked through the interface), the lookahead it holds while
    tracking (its base L plus the speed gain times |p_h'(0)|: alpha_c,u is about the path's speed then),
    ``metrics.settle_band``'s theta and phi, and ``p``'s (default: the scenario's ``[capture]``)
    handover_ahead (the row counting from p_h: :class:`CaptureController`'s re-solves count from handover_behind
    behind it); NO_LOS for a controller without such guidance."""
    method = getattr(controller, "kernel_spec", None)
    spec = method() if callable(method) else None
    guidance = getattr(getattr(spec, "params", None), "guidance", None)
    if guidance is None or not getattr(guidance, "along_track", False):
        return NO_LOS
    speed = float(np.linalg.norm(scenario.reference.sample(0.0).dp))
    lookahead = float(guidance.lookahead) + float(guidance.lookahead_speed_gain) * speed
    band = scenario.metrics.settle_band
    aim = tuple(float(v) for v in guidance.aim)
    return (
        1.0,
        lookahead,
        float(guidance.sign),
        float(band[1]),
        float(band[2]),
        aim,
        float((p or scenario.capture).handover_ahead),
        0.0,  # the along-track row counts from p_h itself; the capture's re-solves add handover_behind
    )


def capture_problem(
    scenario, controller, p: CaptureParams | None = None, hull: str | None = None, params: ReachParams | None = None
) -> ReachProblem:
    """The arrival problem the capture plans on: the model hull (the analytic model ``hull``, None: the
    scenario's own; Delta = model_delta, constant; calm water, as every ``ReachProblem``), ending on the
    tangent's yaw nearest the start's (no loops), path limits counted from the measured state (re-solves start
    from where the real hull is), and, with handover_los, the LOS errors of ``controller`` (the one handed
    over to) at the arrival; ``params``: its discretisation (None: reach's, with ``p``'s restarts)."""
    p = p or scenario.capture
    overrides = [("uncertainty.mode", "constant"), ("uncertainty.delta", p.model_delta)]
    other = hull_overrides(scenario, hull)
    if other:  # another model than the run's plant: the analytic plant integrates it
        overrides += [("plant.name", "ode"), *other]
    model = scenario.with_overrides(overrides)
    problem = ReachProblem(model, params or ReachParams(restarts=p.restarts))
    problem.free_turns = False
    problem.limits_from_start = True
    problem.los = handover_los_parameters(controller, scenario, p) if p.handover_los else NO_LOS
    return problem


def capture_planner(problem, p: CaptureParams):
    """The planner of ``problem`` with the capture's settings (``[capture]``): the compiled one
    (``planner.Planner``), and with ``planner = "compiled+ipopt"`` IPOPT behind it where it finds no first plan
    (``ipopt_planner.FallbackPlanner``)."""
    compiled = Planner(problem, target=p.arrival_box, restarts=p.restarts, first_horizon=p.max_horizon,
                       budget=p.max_evaluations, horizon_growth=p.horizon_growth,
                       shorten_iterations=p.shorten_iterations, retry=p.retry_horizon,
                       first_step=p.shorten_first_step, resolution=p.shorten_resolution,
                       surge_switches=p.surge_switches, dives=p.dive_guesses, second=p.second_chain)  # fmt: skip
    if p.planner == "compiled":
        return compiled
    from .ipopt_planner import FallbackPlanner, IpoptPlanner

    return FallbackPlanner(compiled, IpoptPlanner(problem, target=p.arrival_box))


class CaptureController:
    """The scenario's controller behind a planned capture (the module docstring); the controller interface."""

    def __init__(self, inner, scenario, params: CaptureParams | None = None, alone: float | None = None,
                 hull: str | None = None, *, simulate):  # fmt: skip
        self.inner = inner
        self.simulate = simulate  # the engine's simulate, for engage = "late"'s prediction (settling_alone)
        self.p = params or scenario.capture
        self.DIAGNOSTICS = inner.DIAGNOSTICS
        self.hull = hull  # the analytic model the plans are solved on (simulation.capture_hull; None: the scenario's)
        self.problem = capture_problem(scenario, inner, self.p, hull)
        # the re-solves hand over from handover_behind behind p_h; the first plan counts from p_h itself, so
        # that its horizon, the arrival time, is the one it would be without the margin
        self.first_los = self.problem.los
        self.resolve_los = (*self.first_los[:7], self.p.handover_behind) if self.first_los[0] > 0.5 else self.first_los
        self.planner = capture_planner(self.problem, self.p)
        self.knots = self.problem.params.knots
        self.scenario = scenario
        self.latest = latest_arrival(scenario, self.p)  # the latest arrival; the controller alone in time by then
        self.known_alone = alone  # engage = "late": the prediction, if the caller has made it already
        self.reset()

    def reset(self) -> None:
        self.inner.reset()
        self.plan: tuple[float, float, np.ndarray] | None = None  # (start, horizon, torques knots x 3)
        self.end = -math.inf  # T: the planned arrival, and the handover
        self.handover: float | None = None
        self.next_solve = 0.0
        self.active = False
        self.solves: list[tuple[float, float, float]] = []  # (t, horizon, largest scaled residual)
        self.searched = False
        self.first_horizon = math.inf
        self.alone: float | None = None  # engage = "late": the controller alone's predicted distance settling
        self.deadline = self.latest  # the latest planned arrival (and handover): + arrival_grace where needed

    def record(self, flight_samples: int = 0) -> dict:
        """What the capture did (saved in results.extra["capture"]; :func:`capture_record`): ``flight_samples``
        the samples flown on the plan (the run's, where it ended before a handover)."""
        first = self.first_horizon if self.first_horizon <= self.deadline else None
        by = unplanned_by(self.p)  # the compiled default's record stays as it was
        if by is not None and first is not None:
            by = self.planner.planned_by or "none"
        return capture_record(self.p.engage, self.alone, first, self.handover, self.solves, flight_samples, by)

    def planned_torque(self, t) -> tuple[float, float, float]:
        start, horizon, torques = self.plan  # type: ignore[misc]
        i = min(self.knots - 1, max(0, int((t - start) * self.knots / horizon)))
        return (float(torques[i, 0]), float(torques[i, 1]), float(torques[i, 2]))

    def update_plan(self, t, eta, nu):
        """The plan at sample time t from the measured (eta, nu): the first search at the first call (with
        engage = "late" only where the controller alone is late), a re-solve where one is due (the module
        docstring); called before each sample is computed (``compute``, ``simulation.fly_capture``)."""
        state = np.concatenate([np.asarray(eta, float), np.asarray(nu, float)])
        if not self.searched:  # the first sample: the earliest arrival the search finds
            self.searched = True
            if self.p.engage == "late":
                known = self.known_alone is not None and t == 0.0
                self.alone = (
                    self.known_alone
                    if known
                    else settling_alone(self.scenario, self.inner, eta, nu, self.p, self.hull, simulate=self.simulate)
                )
                if self.alone <= self.latest:  # the controller is on p_h in time by itself: no capture
                    return
            self.problem.turn_origin = float(eta[4])  # every plan ends within pi of the yaw at t = 0
            horizon, commands, err = self.planner.earliest(state, self.latest, start=t)
            if horizon > self.latest and self.p.arrival_grace > 0.0:  # none in time: settled by it, handed over later
                self.deadline = self.latest + self.p.arrival_grace
                horizon, commands, err = self.planner.earliest(state, self.deadline, start=t)
            self.first_horizon = horizon
            if horizon <= self.deadline:
                self.plan = (t, horizon, commands)
                self.solves.append((t, horizon, err))
                self.end = t + horizon
                self.next_solve = t + self.p.replan_every
            return
        left = self.end - t
        flying = self.plan is not None and self.handover is None  # no re-solve once the controller has taken over
        if flying and t >= self.next_solve - 1e-9 and left > self.p.min_horizon:
            self.next_solve += self.p.replan_every
            middles = t + (np.arange(self.knots) + 0.5) * left / self.knots
            x0 = np.clip((np.array([self.planned_torque(s) for s in middles]) / self.problem.limits).ravel(), -1, 1)
            missed = left  # the longest horizon a re-solve missed (T itself is the first tried)
            for slip in (0.0, *self.p.slip):
                horizon = min(left * (1.0 + slip), self.deadline - t)
                if slip > 0.0 and horizon <= left:
                    break  # the deadline leaves no room to put T off
                x_from = x0
                for los in self.resolve_rows(slip):
                    x, err = self.resolve_with(los, state, horizon, x_from, t)
                    x_from = x
                    self.solves.append((t, horizon, err))
                    if err <= 1.0:
                        break
                if err <= 1.0:  # reached: fly it, and arrive at t + horizon
                    if slip > 0.0:
                        x, horizon = self.earliest_slip(state, missed, horizon, x, t)
                    self.plan = (t, horizon, x * self.problem.limits)
                    self.end = t + horizon
                    break
                missed = horizon

    def earliest_slip(self, state, missed, reached, x, t):
        """(scaled commands, horizon): where T is put off, the shortest horizon between the longest one that
        missed and the one that ``reached`` (with commands ``x``) that a re-solve still reaches, by bisection
        down to ``slip_resolution`` (each try warm from the last reached commands; the knots are shares of the
        horizon, so they carry over): a slip puts T off by its share of the time left, where less may do."""
        while reached - missed > self.p.slip_resolution:
            middle = 0.5 * (missed + reached)
            trial, err = self.resolve_with(self.first_los, state, middle, x, t)
            self.solves.append((t, middle, err))
            if err <= 1.0:
                x, reached = trial, middle
            else:
                missed = middle
        return x, reached

    def resolve_with(self, los, state, horizon, x0, t):
        """One re-solve (the planner's ``resolve``) with the handover rows ``los``: the problem holds them for
        that solve only, and the first plan's rows (``first_los``) at every other time, so that a check of the
        first plan against ``problem`` is the first plan's own."""
        self.problem.los = los
        try:
            return self.planner.resolve(state, horizon, x0, start=t, budget=self.p.resolve_evaluations)
        finally:
            self.problem.los = self.first_los

    def resolve_rows(self, slip: float) -> tuple:
        """The handover rows a re-solve tries, in order, at ``slip``: the margin behind p_h is a preference, the
        arrival time is not, so where the re-solve with it does not reach, the same horizon is tried without it
        (warm from where that try ended), and T is put off without it (trying both at every slip, each from the
        same guess, cost 0.17 s more at the p99 and settled no more draws)."""
        if slip > 0.0 or self.resolve_los == self.first_los:
            return (self.first_los,)
        return (self.resolve_los, self.first_los)

    def compute(self, t, eta, nu, reference, saturated):
        self.update_plan(t, eta, nu)
        pitched_over = abs(eta[3]) > self.p.abort_pitch
        if self.handover is None and self.plan is not None and (t >= self.end or pitched_over):
            self.handover = t  # the controller takes over, reset, on its own clock from here
            self.inner.reset()
        clock = t - self.handover if self.handover is not None else t
        try:
            out = self.inner.compute(clock, eta, nu, reference, saturated)
        except SimulationFailure:
            if self.handover is not None or self.plan is None:
                raise  # the controller's own failure while it is in control
            # its check failed beside the plan (its bound is not what flies the hull): it takes over at once,
            # reset, as at T or the pitch abort (kernel.flight_chunk hands over at the same sample)
            self.handover = t
            self.inner.reset()
            out = self.inner.compute(0.0, eta, nu, reference, saturated)
        self.active = self.plan is not None and self.handover is None
        if self.active:
            return ControlOutput(self.planned_torque(t), out.velocity_error, out.diagnostics, out.target)
        return out


class CaptureTrigger:
    """The scenario's trigger, bypassed while the capture flies its plan: the plan's torque is held and
    transmitted on each channel where it changes (the trigger interface).  At the handover the trigger is
    reset and runs on the controller's clock, so its first sample transmits."""

    def __init__(self, inner, capture: CaptureController):
        self.inner, self.capture = inner, capture
        self.reset()

    def reset(self) -> None:
        self.inner.reset()
        self.previous: tuple | None = None
        self.handover_sample: int | None = None

    def update(self, k, t, output):
        if self.capture.active:
            command = tuple(float(c) for c in output.command)
            fired = tuple(self.previous is None or command[i] != self.previous[i] for i in range(3))
            self.previous = command
            return command, fired, (0.0, 0.0, 0.0)
        handover = self.capture.handover
        if handover is None:  # no plan: the scenario's trigger from t = 0
            return self.inner.update(k, t, output)
        if self.handover_sample is None:
            self.inner.reset()
            self.handover_sample = k
        return self.inner.update(k - self.handover_sample, t - handover, output)
