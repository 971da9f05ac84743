"""The closed loop of the paper's Fig. 2, one sampling period at a time.

    ┌──────────── reference p_h(t), p_h', p_h'' ────────────┐
    │                                                        v
    │   ┌────────┐  eta, nu   ┌─────────────────────────────────────────┐ command tau_a, v_e
    │   │ plant  │ ─────────> │ controller: LOS -> PPC bound -> transform│ ──────────┐
    │   │ (ODE / │            │  -> virtual control -> DSC filter -> H∞  │           │
    │   │ MuJoCo)│            └─────────────────────────────────────────┘           v
    │   │        │ <── applied tau_s ── saturation (6) <── held tau_bar ── event trigger (48)-(51)
    │   └────────┘                          │ saturated? (judgment mechanism, next sample)
    └───────────────────────────────────────┘

At each sample t_k = k dt (k = 0 ... N, N = duration / dt): the controller
runs, the trigger decides whether the held command changes, saturation acts
on the held value, and the plant advances one period with that value held.
The loop never asks which plant or controller it drives.

A failure (singular transform, non-finite value, physics warning) ends the
run cleanly: the results hold every completed sample and the failure's
time, channel and reason.
"""

from __future__ import annotations

import time as _time

import numpy as np

from . import registry
from .actuators import RemusAllocation, TorqueLag
from .errors import SimulationFailure
from .results import REMUS_SERIES, Results, column_layout
from .sensors import Sensors
from .uncertainty import UncertaintyStream
from .xp import SCALAR


def make_plant(scenario, name: str | None = None, xp=SCALAR):
    cls = registry.load("plants", name or scenario.plant.name, field="plant.name")
    return cls(scenario, xp=xp)


def make_controller(scenario, xp=SCALAR, n_runs=None):
    cls = registry.load("controllers", scenario.controller.name, field="controller.name")
    if n_runs is None:
        return cls(scenario.controller.params, scenario, xp)
    return cls(scenario.controller.params, scenario, xp, n_runs=n_runs)


def make_trigger(scenario, xp=SCALAR):
    cls = registry.load("triggers", scenario.trigger.name, field="trigger.name")
    return cls(scenario.trigger.params, scenario, xp)


def control_sample(controller, trigger, limits, k, t, eta, nu, reference, saturated):
    """Fig. 2 from measurement to actuator for sample k at time t.

    The controller computes its command, the trigger decides what is held,
    saturation (6) clips the held value.  Returns ``(output, held, fired,
    trigger_internal, applied, saturated)``; ``saturated`` feeds the
    judgment mechanism at the next sample.  Shared by :func:`simulate` and
    the MuJoCo control callback (``auv_mujoco.mjcb``).
    """
    out = controller.compute(t, eta, nu, reference, saturated)
    held, fired, internal = trigger.update(k, t, out)
    h_u, h_q, h_r = held
    lim_u, lim_q, lim_r = limits
    a_u = lim_u if h_u > lim_u else (-lim_u if h_u < -lim_u else h_u)
    a_q = lim_q if h_q > lim_q else (-lim_q if h_q < -lim_q else h_q)
    a_r = lim_r if h_r > lim_r else (-lim_r if h_r < -lim_r else h_r)
    return out, held, fired, internal, (a_u, a_q, a_r), (a_u != h_u, a_q != h_q, a_r != h_r)


def simulate(scenario, plant=None, controller=None, trigger=None, progress=None) -> Results:
    """Run the scenario's closed loop; return a :class:`Results` (never raises
    :class:`SimulationFailure`: it is recorded in ``results.failure``)."""
    plant = plant if plant is not None else make_plant(scenario)
    controller = controller if controller is not None else make_controller(scenario)
    trigger = trigger if trigger is not None else make_trigger(scenario)
    sim = scenario.simulation
    dt, n = sim.dt, sim.n_steps
    limits = scenario.actuators.limits
    uncertainty = UncertaintyStream(scenario.uncertainty.mode, scenario.uncertainty.delta, sim.seed)
    reference = scenario.reference
    # REMUS: the held torques are allocated to propeller and fins, which saturate physically
    allocation = RemusAllocation(scenario, getattr(plant, "current", None)) \
        if getattr(plant, "inputs", None) == ("delta_r", "delta_s", "n") else None
    sensors = Sensors(scenario.sensors, sim.seed) if scenario.sensors.active else None
    lag = TorqueLag(scenario) if (allocation is None and scenario.actuators.dynamics == "lagged"
                                  and scenario.actuators.torque_time_constant > 0) else None
    layout = column_layout(controller.DIAGNOSTICS, REMUS_SERIES if allocation is not None else ())
    log = np.zeros((n + 1, layout.width))
    state = plant.reset(scenario.initial.eta, scenario.initial.nu, 0.0)
    controller.reset()
    trigger.reset()
    saturated = (False, False, False)
    failure = None
    done = 0
    start = _time.perf_counter()
    tick = max(1, (n + 1) // 100)
    k = 0
    try:
        for k in range(n + 1):
            t = k * dt
            ref = reference.sample(SCALAR, t)
            eta_m, nu_m = (state.eta, state.nu) if sensors is None else sensors.measure(state.eta, state.nu)
            out, held, fired, internal, applied, saturated = control_sample(
                controller, trigger, limits, k, t, eta_m, nu_m, ref, saturated)
            delta = uncertainty.draw(k)
            extra = ()
            if lag is not None:
                applied = lag(applied)
            if allocation is not None:
                command, applied, physical = allocation(applied, nu_m, state.full)
                saturated = tuple(a or b for a, b in zip(saturated, physical))
                s = state.full
                extra = (s[3], s[9]) + command + s[12:15]
            log[k] = ((t,) + state.eta + state.nu + ref.p + out.target
                      + sum(out.diagnostics, ()) + out.command + held + applied
                      + fired + internal + saturated + delta + extra)
            done = k + 1
            if k < n:
                state = plant.advance(applied if allocation is None else command, delta)
            if progress is not None and k % tick == 0:
                progress(k + 1, n + 1)
    except SimulationFailure as err:
        err.time = k * dt if err.channel != "plant" else (k + 1) * dt
        failure = err.as_dict()
    except (ArithmeticError, ValueError) as err:
        failure = {"time": k * dt, "channel": "plant", "reason": f"{type(err).__name__}: {err}"}
    wall = _time.perf_counter() - start
    if progress is not None:
        progress(done, n + 1)
    return Results(log=log[:done], layout=layout, scenario=scenario.to_dict(), failure=failure,
                   wall_time_s=wall, plant=type(plant).__name__)
