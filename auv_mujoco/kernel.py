"""The compiled closed loop: Fig. 2 for whole runs, or chunks of samples, of N runs.

    ┌──────────── reference p_h(t), p_h', p_h'' ────────────┐
    │                                                        v
    │   ┌────────┐  eta, nu   ┌─────────────────────────────────────────┐ command tau_a, v_e
    │   │ plant  │ ─────────> │ controller: LOS -> PPC bound -> transform│ ──────────┐
    │   │ RK4 of │            │  -> virtual control -> DSC filter -> H∞  │           │
    │   │ (4)-(5)│            └─────────────────────────────────────────┘           v
    │   │        │ <── applied tau_s ── saturation (6) <── held tau_bar ── event trigger (48)-(51)
    │   └────────┘                          │ saturated? (judgment mechanism, next sample)
    └───────────────────────────────────────┘

:func:`closed_loop_sample` wires the compiled blocks for one sample of one
run (``controllers.paper.paper_control``, ``controllers.triggers.
trigger_update``, ``controllers.saturation.saturate``,
``plants.ode.advance``); :func:`run_chunk` runs samples k0 ... k1 - 1 of N
runs and writes each sample's log row into a recorder buffer.  A single run
is N = 1; a batch is the same function over its runs, so a batch member
equals the single run bit for bit.  What to keep of the rows (the full log,
every n-th row, reductions) is the caller's choice (``simulation``,
``batch``).

Failures are reported per run as (code, sample, channel) in ``status``;
the messages are built in Python (:func:`failure_dict`).  A run that failed
is skipped by later chunks.

The Python loop (``simulation.simulate(..., engine="python")``) drives the
same blocks through the component interfaces; it is what runs plugins.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .controllers import paper as paper_block
from .controllers.saturation import saturate
from .controllers.triggers import TriggerKernel, new_state, trigger_update
from .jit import compiled, compiled_inline
from .layout import column_layout
from .plants import ode
from .reference import ReferenceKernel, reference_sample

# Columns of a log row (results.column_layout of the paper controller's diagnostics).
TIME, ETA, NU, REFERENCE, CONTROLLER = 0, 1, 6, 11, 14
HELD = CONTROLLER + paper_block.OUTPUT_WIDTH
APPLIED, TRIGGERED, MU, SATURATED, UNCERTAINTY = HELD + 3, HELD + 6, HELD + 9, HELD + 12, HELD + 15
ROW_WIDTH = UNCERTAINTY + 11
COMMAND = CONTROLLER + paper_block.COMMAND
VELOCITY_ERROR = CONTROLLER + paper_block.VELOCITY_ERROR

# status columns and the plant's failure codes (the controller's are paper.OK ... NONFINITE + 5)
CODE, SAMPLE, CHANNEL = 0, 1, 2
PLANT_DIVERGED, PLANT_PITCH, MUJOCO_WARNING, ARITHMETIC = 100 + ode.DIVERGED, 100 + ode.PITCH_LIMIT, 150, 200
PLANT_CHANNEL = 3
CHUNK = 4096
"""Samples per call of the compiled kernel in a single run (progress is reported between calls)."""


class LoopKernel(NamedTuple):
    """Everything the compiled loop reads that is shared by the runs of a batch."""

    controller: paper_block.PaperKernel
    trigger: TriggerKernel
    plant: ode.PlantKernel
    reference: ReferenceKernel
    limits: tuple
    dt: float
    n_steps: int


def loop_kernel(scenario, controller, trigger) -> LoopKernel:
    """The kernel parameters of a scenario whose components all have a compiled kernel."""
    layout = column_layout(controller.DIAGNOSTICS)
    assert layout.width == ROW_WIDTH and layout.slice("held").start == HELD, "log layout and kernel disagree"
    sim = scenario.simulation
    return LoopKernel(
        controller.kernel,
        trigger.kernel,
        ode.plant_kernel(scenario),
        scenario.reference.kernel,
        tuple(float(x) for x in scenario.actuators.limits),
        float(sim.dt),
        int(sim.n_steps),
    )


@compiled_inline
def control_sample(lk, k, eta, nu, cs, ts, saturated, delta, row):
    """Sample k of one run from measurement to actuator: controller, trigger,
    saturation (6), log row.  ``saturated`` (3) holds the previous sample's
    clipping flags and becomes this sample's; ``delta`` (11) is the
    uncertainty over the sample.  Returns (code, channel); a controller
    failure leaves ``row`` unfinished (the sample is not logged)."""
    t = k * lk.dt
    ref = reference_sample(lk.reference, t)
    code, channel = paper_block.paper_control(
        lk.controller,
        cs,
        t,
        eta,
        nu,
        ref,
        (saturated[0], saturated[1], saturated[2]),
        row[CONTROLLER : CONTROLLER + paper_block.OUTPUT_WIDTH],
    )
    if code != paper_block.OK:
        return code, channel
    command = (row[COMMAND], row[COMMAND + 1], row[COMMAND + 2])
    velocity_error = (row[VELOCITY_ERROR], row[VELOCITY_ERROR + 1], row[VELOCITY_ERROR + 2])
    held, fired, internal = trigger_update(lk.trigger, ts, k, t, command, velocity_error)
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
    return paper_block.OK, 0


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
    if code != paper_block.OK or k >= lk.n_steps:
        return code, channel
    tau, delta_k = logged_inputs(row)
    new, plant_code = ode.advance(lk.plant, eta + nu, 0.0, k, tau, delta_k, phase)
    for i in range(10):
        s[i] = new[i]
    if plant_code != ode.OK:
        return 100 + plant_code, PLANT_CHANNEL
    return paper_block.OK, 0


@compiled
def run_chunk(lk, k0, k1, states, controller_states, trigger_states, saturated, phases, deltas, status, rows):
    """Samples k0 ... k1 - 1 of every run not failed yet.

    Per run r: ``states[r]`` (10), ``controller_states[r]``, ``trigger_states[r]``,
    ``saturated[r]`` (3), ``phases[r]`` the disturbance phase, ``deltas[r]``
    the uncertainty rows of these samples (one row: constant over them),
    ``status[r]`` (code, sample, channel), ``rows[r, k - k0]`` the log rows.
    """
    constant = deltas.shape[1] == 1
    for r in range(states.shape[0]):
        if status[r, CODE] != paper_block.OK:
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
            if code != paper_block.OK:
                status[r, CODE] = code
                status[r, SAMPLE] = k
                status[r, CHANNEL] = channel
                break


class LoopState:
    """The per-run arrays :func:`run_chunk` advances, for N runs."""

    def __init__(self, lk: LoopKernel, eta0, nu0, phases):
        n = len(phases)
        self.states = np.ascontiguousarray(
            np.concatenate([np.asarray(eta0, float).reshape(n, 5), np.asarray(nu0, float).reshape(n, 5)], axis=1)
        )
        self.controller = np.zeros((n, paper_block.STATE_ROWS, 3))
        self.trigger = np.tile(new_state(lk.trigger), (n, 1, 1))
        self.saturated = np.zeros((n, 3), dtype=np.bool_)
        self.phases = np.ascontiguousarray(phases, dtype=float)
        self.status = np.zeros((n, 3), dtype=np.int64)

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

    def done(self, n_samples: int) -> np.ndarray:
        """Samples logged per run: all, k for a controller failure at k, k + 1 for a plant failure."""
        code, k = self.status[:, CODE], self.status[:, SAMPLE]
        return np.where(code == 0, n_samples, np.where(code >= 100, k + 1, k)).astype(np.int64)

    def failure(self, r: int, dt: float):
        """Run r's failure as ``Results.failure`` (None if it has not failed)."""
        code, k, channel = (int(x) for x in self.status[r])
        if code == 0:
            return None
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
                "reason": ode.failure_reason(code - 100, self.states[r].tolist()),
            }
        return {"time": k * dt, "channel": "uqr"[channel], "reason": paper_block.failure_reason(code)}


def uncertainty_block(stream_rows) -> np.ndarray:
    """(N, K, 11) contiguous float array of the Delta rows of K samples."""
    return np.ascontiguousarray(stream_rows, dtype=float)
