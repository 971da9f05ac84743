"""The compiled closed loop: Fig. 2 for chunks of samples of N runs, on every compiled plant.

    ┌──────────── reference p_h(t), p_h', p_h'' ────────────┐
    │                                                        v
    │   ┌────────┐  eta, nu   ┌─────────────────────────────────────────┐ command tau_a, v_e
    │   │ plant  │ ─────────> │ controller kernel (controller_step)     │ ──────────┐
    │   │        │            └─────────────────────────────────────────┘           v
    │   │        │ <── applied tau_s ── saturation (6) <── held tau_bar ── trigger kernel (trigger_step)
    │   └────────┘                          │ saturated? (judgment mechanism, next sample)
    └───────────────────────────────────────┘

:func:`control_sample` is the one per-sample function from measurement to
actuator: the controller's kernel, the trigger's kernel, the saturation (6)
and the log row.  Three chunk runners put a plant after it:
:func:`run_chunk` (the analytic 5-DOF plant, ``plants.ode.advance``, N runs),
:func:`run_mujoco_chunk` (``mj_step`` called from compiled code,
``plants.mujoco_kernel.advance``) and :func:`remus_chunk` (REMUS 100: the
allocation to fins and propeller, then its 6-DOF RK4).  A single run is
N = 1; a batch is the same function over its runs, so a batch member
equals the single run bit for bit.

**This module is also a template.**  The block between the ``bindings``
markers below names the controller's and the trigger's kernels and the
controller's output layout; the built-in components use this module as it
is.  A component that brings its own compiled kernel
(``controllers.base.ControllerKernelSpec``, ``TriggerKernelSpec``) gets a
copy of this module with its own bindings (``auv_mujoco.engine.loops.loop_module``),
so that its kernel is called directly by the same loop, compiled and
cached like the built-in one.  So: absolute imports only, and nothing here
may depend on the module's own name.

Failures are reported per run as (code, sample, channel) in ``status``;
the messages are built in Python (:meth:`LoopState.failure`).  A run that
failed is skipped by later chunks.

The Python loop (``simulation.simulate_python``) drives the same blocks
through the component interfaces: the readable specification, and the loop
for components without a compiled kernel.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from auv_mujoco.components.plants import ode
from auv_mujoco.components.plants.mujoco_kernel import advance as mujoco_advance
from auv_mujoco.components.vehicles.remus100 import allocate, remus_advance
from auv_mujoco.controllers.saturation import saturate
from auv_mujoco.core.jit import compiled, compiled_inline
from auv_mujoco.core.reference import ReferenceKernel, reference_sample

# ---- bindings: the components' compiled kernels (loops.loop_module writes a copy with its own) ----
# isort: off
from auv_mujoco.controllers.paper import COMMAND as CONTROLLER_COMMAND
from auv_mujoco.controllers.paper import OUTPUT_WIDTH as CONTROLLER_WIDTH
from auv_mujoco.controllers.paper import VELOCITY_ERROR as CONTROLLER_VELOCITY_ERROR
from auv_mujoco.controllers.paper import paper_control as controller_step
from auv_mujoco.controllers.triggers import trigger_update as trigger_step
from auv_mujoco.components.plants.ode import advance as plant_step
# isort: on
# ---- end bindings ----

# Columns of a log row (results.column_layout of the controller's diagnostics): the controller's output
# vector (target, diagnostics, command: CONTROLLER_WIDTH) sits at CONTROLLER.
TIME, ETA, NU, REFERENCE, CONTROLLER = 0, 1, 6, 11, 14
HELD = CONTROLLER + CONTROLLER_WIDTH
APPLIED, TRIGGERED, MU, SATURATED, UNCERTAINTY = HELD + 3, HELD + 6, HELD + 9, HELD + 12, HELD + 15
ROW_WIDTH = UNCERTAINTY + 11
COMMAND = CONTROLLER + CONTROLLER_COMMAND
VELOCITY_ERROR = CONTROLLER + CONTROLLER_VELOCITY_ERROR  # < CONTROLLER: the controller has no v_e (zeros)

# status columns and the failure codes: a controller's own are 1 ... 99 (0 is OK), the plant's 100 + its code
OK = 0
STOPPED = -1  # set by the engine, never by a component (a component's failure codes are 1 to 99, docs/plugins.md):
# the run was stopped once its question was answered (driver.OffPathAfter, the capture's prediction)
CODE, SAMPLE, CHANNEL = 0, 1, 2
MUJOCO_WARNING, ARITHMETIC = 150, 200
REMUS_DIVERGED, REMUS_PITCH = 100 + ode.DIVERGED, 100 + ode.PITCH_LIMIT  # the same meanings as the 5-DOF plant's
PLANT_CHANNEL = 3
STOPPED_REASON = "stopped by the engine: off p_h after the time the run was asked about"
HALF_PI = 0.5 * math.pi


class LoopKernel(NamedTuple):
    """Everything the compiled loop reads that is shared by the runs of a batch."""

    controller: Any  # the controller kernel's parameters (ControllerKernelSpec.params)
    trigger: Any  # the trigger kernel's parameters (TriggerKernelSpec.params)
    plant: Any  # the 5-DOF plant kernel's parameters (PlantKernelSpec.params; ode.PlantKernel built in)
    reference: ReferenceKernel
    limits: tuple
    dt: float
    n_steps: int
    clock_start: int  # the sample the controller's and trigger's clock starts at (0; a capture's handover)


def loop_kernel(scenario, controller_spec, trigger_spec, plant=None, clock_start: int = 0) -> LoopKernel:
    """The kernel parameters of a scenario from its components' kernel specs (``plant``: the 5-DOF
    plant's parameters, by default the scenario's; a plant with its own kernel leaves them unread).
    ``clock_start``: the controller and the trigger run on a clock started at this sample (the planned
    capture's handover, ``simulation.simulate_capture``); the reference, the plant, the disturbance and
    Delta keep the run's time."""
    sim = scenario.simulation
    return LoopKernel(
        controller_spec.params,
        trigger_spec.params,
        plant if plant is not None else ode.plant_kernel(scenario),
        scenario.reference.kernel,
        tuple(float(x) for x in scenario.actuators.limits),
        float(sim.dt),
        int(sim.n_steps),
        int(clock_start),
    )


@compiled_inline
def controller_sample(lk, cs, t, clock, eta, nu, saturated, row):
    """The controller's kernel at time t on its own ``clock``: (p_h(t) and its derivatives, code, channel), its
    output written into ``row``'s controller columns."""
    ref = reference_sample(lk.reference, t)
    code, channel = controller_step(
        lk.controller,
        cs,
        clock,
        eta,
        nu,
        ref,
        (saturated[0], saturated[1], saturated[2]),
        row[CONTROLLER : CONTROLLER + CONTROLLER_WIDTH],
    )
    return ref, code, channel


@compiled_inline
def control_sample(lk, k, eta, nu, cs, ts, saturated, delta, row):
    """Sample k of one run from measurement to actuator: controller, trigger,
    saturation (6), log row.  ``saturated`` (3) holds the previous sample's
    clipping flags and becomes this sample's; ``delta`` (11) is the
    uncertainty over the sample.  Returns (code, channel); a controller
    failure leaves ``row`` unfinished (the sample is not logged)."""
    t = k * lk.dt
    # the controller's clock: t itself (t - 0.0) unless a capture handed over at clock_start (the Python
    # loop's t - handover, the same two products)
    clock = t - lk.clock_start * lk.dt
    ref, code, channel = controller_sample(lk, cs, t, clock, eta, nu, saturated, row)
    if code != OK:
        return code, channel
    command = (row[COMMAND], row[COMMAND + 1], row[COMMAND + 2])
    if VELOCITY_ERROR >= CONTROLLER:
        velocity_error = (row[VELOCITY_ERROR], row[VELOCITY_ERROR + 1], row[VELOCITY_ERROR + 2])
    else:
        velocity_error = (0.0, 0.0, 0.0)
    held, fired, internal = trigger_step(lk.trigger, ts, k - lk.clock_start, clock, command, velocity_error)
    log_sample(lk, t, eta, nu, ref, held, fired, internal, saturated, delta, row)
    return OK, 0


@compiled_inline
def log_sample(lk, t, eta, nu, ref, held, fired, internal, saturated, delta, row):
    """The rest of a sample's log row after the controller's columns: time, state, p_h, the held torques and
    their saturation (6) into the applied ones, the trigger's flags and values, the clipping flags
    (``saturated`` (3) becomes this sample's), Delta."""
    row[TIME] = t
    for i in range(5):
        row[ETA + i] = eta[i]
        row[NU + i] = nu[i]
    for i in range(3):
        tau_s, clipped = saturate(held[i], lk.limits[i])
        saturated[i] = clipped
        row[REFERENCE + i] = ref.p[i]
        row[HELD + i] = held[i]
        row[APPLIED + i] = tau_s
        row[TRIGGERED + i] = 1.0 if fired[i] else 0.0
        row[MU + i] = internal[i]
        row[SATURATED + i] = 1.0 if clipped else 0.0
    for i in range(11):
        row[UNCERTAINTY + i] = delta[i]


@compiled_inline
def plant_sample(lk, k, s, eta, nu, phase, row):
    """The analytic plant from sample k to k + 1 under the logged row's applied torques and Delta (``s`` (10)
    updated in place); returns the plant's code (``ode.OK``: none)."""
    tau, delta_k = logged_inputs(row)
    new, plant_code = plant_step(lk.plant, eta + nu, 0.0, k, tau, delta_k, phase)
    for i in range(10):
        s[i] = new[i]
    return plant_code


@compiled_inline
def logged_inputs(row):
    """The applied torques and the 11 Delta values of a logged row (what the plant holds over the period)."""
    tau = (row[APPLIED], row[APPLIED + 1], row[APPLIED + 2])
    d = row[UNCERTAINTY : UNCERTAINTY + 11]
    return tau, (d[0], d[1], d[2], d[3], d[4], d[5], d[6], d[7], d[8], d[9], d[10])


@compiled_inline
def closed_loop_sample(lk, k, s, cs, ts, saturated, phase, delta, row):
    """Sample k of one run on the analytic plant: :func:`control_sample`, then
    the plant from sample k to k + 1 (``s`` (10) is updated in place).  A plant
    failure comes after the sample is logged."""
    eta = (s[0], s[1], s[2], s[3], s[4])
    nu = (s[5], s[6], s[7], s[8], s[9])
    code, channel = control_sample(lk, k, eta, nu, cs, ts, saturated, delta, row)
    if code != OK or k >= lk.n_steps:
        return code, channel
    plant_code = plant_sample(lk, k, s, eta, nu, phase, row)
    if plant_code != ode.OK:
        return 100 + plant_code, PLANT_CHANNEL
    return OK, 0


@compiled
def run_chunk(lk, k0, k1, states, controller_states, trigger_states, saturated, phases, deltas, status, rows):
    """Samples k0 ... k1 - 1 of every run not failed yet, on the analytic 5-DOF plant.

    Per run r: ``states[r]`` (10), ``controller_states[r]``, ``trigger_states[r]``,
    ``saturated[r]`` (3), ``phases[r]`` the disturbance phase, ``deltas[r]``
    the uncertainty rows of these samples (one row: constant over them),
    ``status[r]`` (code, sample, channel), ``rows[r, k - k0]`` the log rows.
    """
    constant = deltas.shape[1] == 1
    for r in range(states.shape[0]):
        if status[r, CODE] != OK:
            continue
        # run r's views, made once per chunk rather than once per sample (a view costs an atomic
        # reference-count pair; the measured gain came from inlining, jit.compiled_inline)
        s, cs, ts, sat, run_deltas, run_rows = (
            states[r],
            controller_states[r],
            trigger_states[r],
            saturated[r],
            deltas[r],
            rows[r],
        )
        for k in range(k0, k1):
            delta = run_deltas[0] if constant else run_deltas[k - k0]
            try:
                code, channel = closed_loop_sample(lk, k, s, cs, ts, sat, phases[r], delta, run_rows[k - k0])
            except Exception:  # only without the compiler (NUMBA_DISABLE_JIT): Python raises where IEEE gives inf
                code, channel = ARITHMETIC, 0
            if code != OK:
                status[r, CODE] = code
                status[r, SAMPLE] = k
                status[r, CHANNEL] = channel
                break


@compiled_inline
def planned_torque(plan, start, horizon, t, i):
    """Channel i of a capture plan's piecewise-constant torques at time t (``capture.CaptureController
    .planned_torque``, the same arithmetic): knot int((t - start) K / horizon), held at the ends."""
    knots = plan.shape[0]
    j = min(knots - 1, max(0, int((t - start) * knots / horizon)))
    return plan[j, i]


FLY, HAND_OVER, LAST_SAMPLE = 0, 1, 2
"""What :func:`flight_sample` leaves to its chunk: the plant's step, the handover at k, or nothing (the last sample)."""


@compiled_inline
def flight_sample(lk, plan, start, horizon, abort_pitch, k, k0, s, cs, saturated, deltas, rows):
    """Sample k of a planned capture's flight (one run), up to the plant: the controller's kernel runs beside
    the plan for its log (its command replaced by the plan's torque, as ``capture.CaptureController.compute``
    has it), the trigger is bypassed (each channel transmits where the held torque changes:
    ``capture.CaptureTrigger``; the trigger's own state is untouched, as at a reset), then saturation (6) into
    the sample's logged row.  ``plan`` (K x 3, N / N m) starts at ``start`` and lasts ``horizon`` s; ``rows``
    and ``deltas`` are the chunk's, which starts at k0 (rows[0] is sample k0 - 1's row where k0 > 0: its held
    torque is the one before).  Returns :data:`HAND_OVER` where |theta| > ``abort_pitch`` or the controller's
    kernel fails beside the plan (the handover is due at k; the controller is fresh from sample k),
    :data:`LAST_SAMPLE` at the run's last sample, else :data:`FLY`."""
    if abs(s[3]) > abort_pitch:
        return HAND_OVER
    offset = 1 if k0 > 0 else 0
    row, previous = rows[k - k0 + offset], rows[k - k0 + offset - 1]
    delta = deltas[0] if deltas.shape[0] == 1 else deltas[k - k0]
    t = k * lk.dt
    eta = (s[0], s[1], s[2], s[3], s[4])
    nu = (s[5], s[6], s[7], s[8], s[9])
    ref, code, channel = controller_sample(lk, cs, t, t, eta, nu, saturated, row)
    if code != OK:
        return HAND_OVER
    held = (
        planned_torque(plan, start, horizon, t, 0),
        planned_torque(plan, start, horizon, t, 1),
        planned_torque(plan, start, horizon, t, 2),
    )
    fired = (k == 0 or held[0] != previous[HELD], k == 0 or held[1] != previous[HELD + 1],
             k == 0 or held[2] != previous[HELD + 2])  # fmt: skip
    for i in range(3):
        row[COMMAND + i] = held[i]
    log_sample(lk, t, eta, nu, ref, held, fired, (0.0, 0.0, 0.0), saturated, delta, row)
    return LAST_SAMPLE if k >= lk.n_steps else FLY


@compiled
def flight_chunk(lk, plan, start, horizon, abort_pitch, k0, k1, s, cs, saturated, phase, deltas, status, rows):
    """Samples k0 ... k1 - 1 of a planned capture's flight on the analytic 5-DOF plant: :func:`flight_sample`,
    then the plant.  Returns the sample the flight stopped before: k1, or the first k where the handover is
    due, or the plant's failure's (``status``)."""
    for k in range(k0, k1):
        due = flight_sample(lk, plan, start, horizon, abort_pitch, k, k0, s, cs, saturated, deltas, rows)
        if due == HAND_OVER:
            return k
        if due == FLY:
            row = rows[k - k0 + (1 if k0 > 0 else 0)]
            plant_code = plant_sample(lk, k, s, (s[0], s[1], s[2], s[3], s[4]), (s[5], s[6], s[7], s[8], s[9]),
                                      phase, row)  # fmt: skip
            if plant_code != ode.OK:
                status[CODE], status[SAMPLE], status[CHANNEL] = 100 + plant_code, k, PLANT_CHANNEL
                return k + 1
    return k1


@compiled
def mujoco_flight_chunk(lk, mk, mj_step, hp, plan, start, horizon, abort_pitch, k0, k1, s, cs, saturated, deltas,
                        status, rows):  # fmt: skip
    """:func:`flight_chunk` on the MuJoCo plant (``plants.mujoco_kernel.advance``, as :func:`run_mujoco_chunk`
    steps it): the capture flown on MuJoCo, planned on its roll-constrained hull."""
    for k in range(k0, k1):
        due = flight_sample(lk, plan, start, horizon, abort_pitch, k, k0, s, cs, saturated, deltas, rows)
        if due == HAND_OVER:
            return k
        if due == FLY:
            tau, delta_k = logged_inputs(rows[k - k0 + (1 if k0 > 0 else 0)])
            new, warned = mujoco_advance(mk, mj_step, hp, k, tau, delta_k)
            for i in range(10):
                s[i] = new[i]
            plant_code = ode.state_check(new)
            if warned or plant_code != ode.OK:
                status[CODE] = MUJOCO_WARNING if warned else 100 + plant_code
                status[SAMPLE], status[CHANNEL] = k, PLANT_CHANNEL
                return k + 1
    return k1


@compiled
def run_mujoco_chunk(
    lk, mk, mj_step, hp, k0, k1, states, controller_states, trigger_states, saturated, deltas, status, rows
):
    """:func:`run_chunk` for one run on the MuJoCo plant (``plants.mujoco_kernel.advance``)."""
    if status[0, CODE] != OK:
        return
    constant = deltas.shape[1] == 1
    s = states[0]
    for k in range(k0, k1):
        delta = deltas[0, 0] if constant else deltas[0, k - k0]
        row = rows[0, k - k0]
        eta = (s[0], s[1], s[2], s[3], s[4])
        nu = (s[5], s[6], s[7], s[8], s[9])
        code, channel = control_sample(
            lk, k, eta, nu, controller_states[0], trigger_states[0], saturated[0], delta, row
        )
        if code == OK and k < lk.n_steps:
            tau, delta_k = logged_inputs(row)
            new, warned = mujoco_advance(mk, mj_step, hp, k, tau, delta_k)
            for i in range(10):
                s[i] = new[i]
            plant_code = ode.state_check(new)
            if warned:
                code = MUJOCO_WARNING
            elif plant_code != ode.OK:
                code = 100 + plant_code
            channel = PLANT_CHANNEL
        if code != OK:
            status[0, CODE] = code
            status[0, SAMPLE] = k
            status[0, CHANNEL] = channel
            return


@compiled
def remus_chunk(
    lk, k0, k1, s, cs, ts, saturated, deltas, status, rows, c, mats, currents, profile, u_floor, h, substeps
):
    """Samples k0 ... k1 - 1 of one REMUS 100 run: :func:`control_sample`, the allocation of the applied
    torques to rudder, stern planes and propeller (``vehicles.remus100.allocate``: their physical saturation
    feeds the judgment mechanism at the next sample), then RK4 of the 6-DOF model
    (``vehicles.remus100.remus_advance``).  ``s`` (15) is updated in place, ``currents[k - k0]`` is the
    current over sample k, ``status`` (code, sample, channel) is set at a failure.  The log row is the
    paper's row followed by ``results.REMUS_SERIES`` (phi, p; the commands; the actual actuator values)."""
    cmd = np.zeros(3)
    constant = deltas.shape[0] == 1
    for k in range(k0, k1):
        row = rows[k - k0]
        eta = (s[0], s[1], s[2], s[4], s[5])
        nu = (s[6], s[7], s[8], s[10], s[11])
        delta = deltas[0] if constant else deltas[k - k0]
        code, channel = control_sample(lk, k, eta, nu, cs, ts, saturated, delta, row[:ROW_WIDTH])
        if code != OK:
            status[CODE], status[SAMPLE], status[CHANNEL] = code, k, channel
            return
        d_r, d_s, n, s_u, s_q, s_r, X, M, N = allocate(
            c, row[APPLIED], row[APPLIED + 1], row[APPLIED + 2], nu[0], nu[1], nu[2], u_floor
        )
        saturated[0] = saturated[0] or s_u
        saturated[1] = saturated[1] or s_q
        saturated[2] = saturated[2] or s_r
        row[APPLIED], row[APPLIED + 1], row[APPLIED + 2] = X, M, N
        for i in range(3):
            row[SATURATED + i] = 1.0 if saturated[i] else 0.0
        row[ROW_WIDTH], row[ROW_WIDTH + 1] = s[3], s[9]
        row[ROW_WIDTH + 2], row[ROW_WIDTH + 3], row[ROW_WIDTH + 4] = d_r, d_s, n
        row[ROW_WIDTH + 5], row[ROW_WIDTH + 6], row[ROW_WIDTH + 7] = s[12], s[13], s[14]
        if k >= lk.n_steps:
            return
        cmd[0], cmd[1], cmd[2] = d_r, d_s, n
        remus_advance(s, cmd, h, substeps, c, mats, currents[k - k0], profile)
        total = 0.0
        for i in range(15):
            total += s[i]
        if total - total != 0.0:
            status[CODE], status[SAMPLE], status[CHANNEL] = REMUS_DIVERGED, k, PLANT_CHANNEL
            return
        if not abs(s[4]) < HALF_PI:
            status[CODE], status[SAMPLE], status[CHANNEL] = REMUS_PITCH, k, PLANT_CHANNEL
            return


class LoopState:
    """The per-run arrays the chunk runners advance, for N runs: the plant states (10: the 5-DOF plants'),
    and the controller's and trigger's states as their kernel specs declare them."""

    def __init__(self, controller_spec, trigger_spec, eta0, nu0, phases, plant_reason=ode.failure_reason):
        n = len(phases)
        self.states = np.ascontiguousarray(
            np.concatenate([np.asarray(eta0, float).reshape(n, 5), np.asarray(nu0, float).reshape(n, 5)], axis=1)
        )
        self.controller = np.zeros((n,) + tuple(controller_spec.state_shape))
        initial = np.asarray(trigger_spec.initial_state, dtype=float)
        self.trigger = np.tile(initial, (n,) + (1,) * initial.ndim)
        self.saturated = np.zeros((n, 3), dtype=np.bool_)
        self.phases = np.ascontiguousarray(phases, dtype=float)
        self.status = np.zeros((n, 3), dtype=np.int64)
        self.controller_reason = controller_spec.failure_reason
        self.plant_reason = plant_reason

    def run(self, lk, k0, k1, deltas, rows):
        run_chunk(
            lk,
            k0,
            k1,
            self.states,
            self.controller,
            self.trigger,
            self.saturated,
            self.phases,
            deltas,
            self.status,
            rows,
        )

    @property
    def n(self) -> int:
        return self.phases.shape[0]

    def failure(self, r: int, dt: float):
        """Run r's failure as ``Results.failure`` (None if it has not failed)."""
        code, k, channel = (int(x) for x in self.status[r])
        if code == 0:
            return None
        if code == STOPPED:
            return {"time": k * dt, "channel": "engine", "reason": STOPPED_REASON}
        if code == ARITHMETIC:
            return {
                "time": k * dt,
                "channel": "plant",
                "reason": "arithmetic error in plain Python (NUMBA_DISABLE_JIT): a value became non-finite",
            }
        if code == MUJOCO_WARNING:
            return {"time": (k + 1) * dt, "channel": "plant", "reason": "MuJoCo warning"}
        if code >= 100:
            return {
                "time": (k + 1) * dt,
                "channel": "plant",
                "reason": self.plant_reason(code - 100, self.states[r].tolist()),
            }
        return {"time": k * dt, "channel": "uqr"[channel], "reason": self.controller_reason(code)}
