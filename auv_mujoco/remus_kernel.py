"""The compiled closed loop for REMUS 100: Fig. 2 with the allocation between the
saturation and the plant.

Per sample: ``kernel.control_sample`` (the paper's controller, the trigger and
the saturation (6), compiled), ``vehicles.remus100.allocate`` (the held torques
to rudder, stern planes and propeller, with their physical saturation, which
feeds the judgment mechanism at the next sample) and
``vehicles.remus100.remus_advance`` (RK4 of the 6-DOF model).  The current's
north, east, down velocity is given per sample (the Gauss-Markov speed is drawn
in Python, ``current.CurrentProcess``).  The log row is the paper's row
followed by ``results.REMUS_SERIES`` (phi, p; the commands; the actual
actuator values), as in the Python loop (``simulation.simulate_python``).

Sensors and the water-speed allocation run on the Python loop
(``simulation.needs_python_loop``).
"""

from __future__ import annotations

import math

import numpy as np

from .controllers import paper as paper_block
from .controllers.triggers import new_state
from .current import CurrentProcess
from .jit import compiled
from .kernel import (
    APPLIED,
    CHANNEL,
    CHUNK,
    CODE,
    PLANT_CHANNEL,
    ROW_WIDTH,
    SAMPLE,
    SATURATED,
    LoopKernel,
    control_sample,
)
from .layout import REMUS_SERIES, column_layout
from .plants import ode
from .plants.remus_ode import full_state
from .results import Results
from .uncertainty import UncertaintyStream
from .vehicles.remus100 import allocate, build_model, remus_advance

PLANT_DIVERGED, PLANT_PITCH = 101, 102
HALF_PI = 0.5 * math.pi


@compiled
def remus_chunk(
    lk, k0, k1, s, cs, ts, saturated, deltas, status, rows, c, mats, currents, profile, u_floor, h, substeps
):
    """Samples k0 ... k1 - 1 of one REMUS run; ``s`` (15) is updated in place, ``currents[k - k0]`` is the
    current over sample k, ``status`` (code, sample, channel) is set at a failure."""
    cmd = np.zeros(3)
    constant = deltas.shape[0] == 1
    for k in range(k0, k1):
        row = rows[k - k0]
        eta = (s[0], s[1], s[2], s[4], s[5])
        nu = (s[6], s[7], s[8], s[10], s[11])
        delta = deltas[0] if constant else deltas[k - k0]
        code, channel = control_sample(lk, k, eta, nu, cs, ts, saturated, delta, row[:ROW_WIDTH])
        if code != paper_block.OK:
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
            status[CODE], status[SAMPLE], status[CHANNEL] = PLANT_DIVERGED, k, PLANT_CHANNEL
            return
        if not abs(s[4]) < HALF_PI:
            status[CODE], status[SAMPLE], status[CHANNEL] = PLANT_PITCH, k, PLANT_CHANNEL
            return


def simulate_remus_compiled(scenario, controller, trigger, progress=None):
    """One REMUS 100 run on the compiled loop; the same Results as the Python loop."""
    import time

    sim = scenario.simulation
    n, dt = sim.n_steps, sim.dt
    # the loop kernel of the paper's controller; its plant entry is unused (REMUS's own plant runs here)
    dummy = ode.plant_kernel(
        scenario.with_overrides(
            [("vehicle.model", "paper-5dof"), ("current.speed", 0.0), ("current.variation", "none")]
        )
    )
    lk = LoopKernel(
        controller.kernel,
        trigger.kernel,
        dummy,
        scenario.reference.kernel,
        tuple(float(x) for x in scenario.actuators.limits),
        float(dt),
        int(n),
    )
    vm = build_model(scenario.remus100, scenario.actuators)
    mats = vm.mats
    current = CurrentProcess(scenario.current, dt, sim.seed)
    layout = column_layout(controller.DIAGNOSTICS, REMUS_SERIES)
    log = np.zeros((n + 1, layout.width))
    s = full_state(scenario, scenario.initial.eta, scenario.initial.nu, scenario.initial.actuators)
    cs = np.zeros((paper_block.STATE_ROWS, 3))
    ts = new_state(lk.trigger)
    saturated = np.zeros(3, dtype=np.bool_)
    status = np.zeros(3, dtype=np.int64)
    uncertainty = UncertaintyStream(scenario.uncertainty.mode, scenario.uncertainty.delta, sim.seed)
    start = time.perf_counter()
    for k0 in range(0, n + 1, CHUNK):
        k1 = min(n + 1, k0 + CHUNK)
        currents = np.empty((k1 - k0, 3))
        for i in range(k1 - k0):
            currents[i] = current.ned
            current.step()
        remus_chunk(
            lk,
            k0,
            k1,
            s,
            cs,
            ts,
            saturated,
            uncertainty.rows(k0, k1)[0],
            status,
            log[k0:k1],
            vm.c,
            mats,
            currents,
            current.profile,
            float(scenario.actuators.allocation_min_speed),
            dt / sim.substeps,
            int(sim.substeps),
        )
        if progress is not None:
            progress(k1, n + 1)
        if status[CODE] != 0:
            break
    wall = time.perf_counter() - start
    code, k, channel = (int(x) for x in status)
    failure = None
    done = n + 1
    if code in (PLANT_DIVERGED, PLANT_PITCH):
        done = k + 1
        reason = (
            f"non-finite (diverged) state {s.tolist()}"
            if code == PLANT_DIVERGED
            else f"pitch theta = {s[4]:.4f} rad reached +-pi/2 (Euler angles singular)"
        )
        failure = {"time": (k + 1) * dt, "channel": "plant", "reason": reason}
    elif code != 0:
        done = k
        failure = {"time": k * dt, "channel": "uqr"[channel], "reason": paper_block.failure_reason(code)}
    if progress is not None:
        progress(done, n + 1)
    return Results(
        log=log[:done],
        layout=layout,
        scenario=scenario.to_dict(),
        failure=failure,
        wall_time_s=wall,
        plant="RemusAnalyticPlant",
        extra={"engine": "compiled"},
    )
