"""The closed loop of the paper's Fig. 2: one run, by the compiled kernel or by the Python loop.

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

Two engines run this loop:

* ``"compiled"`` (default): ``auv_mujoco.kernel``, the compiled blocks wired
  in one compiled function, for the built-in controllers, triggers and the
  analytic plant;
* ``"python"``: the loop below over the component interfaces (``Plant``,
  ``Controller``, ``Trigger``); it runs any registered component, a plain-
  Python plugin included (``docs/plugins.md``), and is chosen automatically
  when a component has no compiled kernel (the MuJoCo plant, a plugin).

The built-in components put the same compiled blocks behind their
interfaces, so the two engines compute the same numbers.  A failure
(singular transform, non-finite value, physics warning) ends the run
cleanly: the results hold every completed sample and the failure's time,
channel and reason.
"""

from __future__ import annotations

import time as _time

import numpy as np

from . import registry
from .actuators import RemusAllocation, TorqueLag
from .capture import CaptureController, CaptureTrigger, capture_record, latest_arrival, settling_alone
from .controllers.paper import PaperController
from .controllers.saturation import saturate
from .controllers.triggers import CompiledTrigger
from .errors import ScenarioError, SimulationFailure
from .kernel import CHUNK, MUJOCO_WARNING, LoopState, loop_kernel
from .layout import REMUS_SERIES, column_layout
from .plants.ode import AnalyticPlant
from .remus_kernel import simulate_remus_compiled
from .results import Results
from .sensors import Sensors
from .uncertainty import UncertaintyStream

ENGINES = ("compiled", "python")


def make_plant(scenario, name: str | None = None):
    cls = registry.load("plants", name or scenario.plant.name, field="plant.name")
    return cls(scenario)


def make_controller(scenario):
    cls = registry.load("controllers", scenario.controller.name, field="controller.name")
    return cls(scenario.controller.params, scenario)


def make_trigger(scenario):
    cls = registry.load("triggers", scenario.trigger.name, field="trigger.name")
    return cls(scenario.trigger.params, scenario)


def has_kernel(plant_cls, controller_cls, trigger_cls) -> bool:
    """True if the compiled loop implements all three components (a subclass
    that overrides the per-sample method is a new component: Python loop)."""
    compiled_plant = issubclass(plant_cls, AnalyticPlant) and plant_cls.advance is AnalyticPlant.advance
    if not compiled_plant and plant_cls.__name__ == "MujocoPlant":
        from .plants.mujoco_plant import MujocoPlant  # mujoco: imported where a MuJoCo plant runs (start-up)

        compiled_plant = issubclass(plant_cls, MujocoPlant) and plant_cls.advance is MujocoPlant.advance
    return (
        issubclass(controller_cls, PaperController)
        and controller_cls.compute is PaperController.compute
        and issubclass(trigger_cls, CompiledTrigger)
        and trigger_cls.update is CompiledTrigger.update
        and compiled_plant
    )


def scenario_classes(scenario):
    return (
        registry.load("plants", scenario.plant.name, field="plant.name"),
        registry.load("controllers", scenario.controller.name, field="controller.name"),
        registry.load("triggers", scenario.trigger.name, field="trigger.name"),
    )


def resolve_engine(scenario, engine: str = "compiled") -> str:
    """The engine that will run ``scenario``: ``engine``, or "python" where a
    component has no compiled kernel."""
    if engine not in ENGINES:
        raise ScenarioError("--engine", engine, "one of " + ", ".join(ENGINES))
    if engine == "compiled" and (not has_kernel(*scenario_classes(scenario)) or needs_python_loop(scenario)):
        return "python"
    return engine


def needs_python_loop(scenario) -> bool:
    """Issue 13's blocks that the compiled loops do not have yet: sensors, REMUS 100 on MuJoCo or with
    the water-speed allocation (the analytic REMUS plant has its own compiled loop, ``remus_kernel``),
    the current on the paper vehicle, the paper vehicle's actuator lag, and the planned capture (capture.py)."""
    a = scenario.actuators
    if scenario.sensors.active or scenario.capture.mode != "off":  # the capture's search runs in Python
        return True
    if scenario.vehicle_model == "remus100":  # the analytic REMUS plant has a compiled loop (remus_kernel)
        return scenario.plant.name != "ode" or a.allocation_speed != "measured"
    return scenario.current.active or (a.dynamics == "lagged" and a.torque_time_constant > 0)


def control_sample(controller, trigger, limits, k, t, eta, nu, reference, saturated):
    """Fig. 2 from measurement to actuator for sample k at time t (the Python loop).

    The controller computes its command, the trigger decides what is held,
    saturation (6) clips the held value.  Returns ``(output, held, fired,
    trigger_internal, applied, saturated)``; ``saturated`` feeds the
    judgment mechanism at the next sample.  Shared by :func:`simulate` and
    the MuJoCo control callback (``auv_mujoco.mjcb``).
    """
    out = controller.compute(t, eta, nu, reference, saturated)
    held, fired, internal = trigger.update(k, t, out)
    clipped = [saturate(float(h), lim) for h, lim in zip(held, limits)]
    applied = tuple(a for a, _ in clipped)
    return out, tuple(held), tuple(fired), tuple(internal), applied, tuple(bool(c) for _, c in clipped)


def simulate(scenario, plant=None, controller=None, trigger=None, progress=None, engine: str = "compiled") -> Results:
    """Run the scenario's closed loop; return a :class:`Results` (never raises
    :class:`SimulationFailure`: it is recorded in ``results.failure``).

    ``engine``: "compiled" (the default; falls back to "python" for a
    component without a compiled kernel) or "python".  ``results.extra
    ["engine"]`` says which one ran.
    """
    if engine not in ENGINES:
        raise ScenarioError("--engine", engine, "one of " + ", ".join(ENGINES))
    plant_cls, controller_cls, trigger_cls = (
        type(plant) if plant is not None else None,
        type(controller) if controller is not None else None,
        type(trigger) if trigger is not None else None,
    )
    defaults = scenario_classes(scenario)
    classes = tuple(c if c is not None else d for c, d in zip((plant_cls, controller_cls, trigger_cls), defaults))
    alone = None
    if scenario.capture.mode == "planned" and scenario.capture.engage == "late":
        alone = settling_alone(scenario, controller, simulate=simulate)
        if alone <= latest_arrival(scenario):  # the controller alone is on p_h in time: the loop without capture
            results = simulate(
                scenario.with_overrides([("capture.mode", "off")]), plant, controller, trigger, progress, engine
            )
            results.scenario = scenario.to_dict()
            results.extra["capture"] = capture_record("late", alone)
            return results
    if engine == "compiled" and has_kernel(*classes) and not needs_python_loop(scenario):
        controller = controller if controller is not None else make_controller(scenario)
        trigger = trigger if trigger is not None else make_trigger(scenario)
        if scenario.vehicle_model == "remus100":
            return simulate_remus_compiled(scenario, controller, trigger, progress)
        if classes[0].__name__ == "MujocoPlant":
            return simulate_compiled_mujoco(
                scenario, plant if plant is not None else make_plant(scenario), controller, trigger, progress
            )
        return simulate_compiled(scenario, controller, trigger, progress)
    plant = plant if plant is not None else make_plant(scenario)
    controller, trigger = loop_components(scenario, controller, trigger, alone)
    results = simulate_python(scenario, plant, controller, trigger, progress)
    if scenario.capture.mode == "planned":  # when the capture handed over, and its solves
        results.extra["capture"] = controller.record()
    return results


def loop_components(scenario, controller=None, trigger=None, alone=None):
    """The controller and trigger a Python loop runs: the given ones or the scenario's, behind the planned
    capture where ``capture.mode = "planned"`` (``capture.py``; ``alone``: its engage = "late" prediction
    for the scenario's start, if already made)."""
    controller = controller if controller is not None else make_controller(scenario)
    trigger = trigger if trigger is not None else make_trigger(scenario)
    if scenario.capture.mode == "planned":
        controller = CaptureController(controller, scenario, alone=alone, simulate=simulate)
        trigger = CaptureTrigger(trigger, controller)
    return controller, trigger


def _single_run_kernel(scenario, controller, trigger):
    """What a compiled single run needs: (loop kernel, log layout, log (1, n + 1, width), the run's
    LoopState, its uncertainty stream)."""
    sim = scenario.simulation
    lk = loop_kernel(scenario, controller, trigger)
    layout = column_layout(controller.DIAGNOSTICS)
    log = np.zeros((1, sim.n_steps + 1, layout.width))
    state = LoopState(lk, [scenario.initial.eta], [scenario.initial.nu], [float(scenario.disturbance.phase)])
    return lk, layout, log, state, UncertaintyStream(scenario.uncertainty.mode, scenario.uncertainty.delta, sim.seed)


def simulate_compiled(scenario, controller, trigger, progress=None) -> Results:
    """One run by ``kernel.run_chunk`` (N = 1), its full log recorded."""
    n, dt = scenario.simulation.n_steps, scenario.simulation.dt
    lk, layout, log, state, uncertainty = _single_run_kernel(scenario, controller, trigger)
    start = _time.perf_counter()
    for k0 in range(0, n + 1, CHUNK):
        k1 = min(n + 1, k0 + CHUNK)
        state.run(lk, k0, k1, uncertainty.rows(k0, k1), log[:, k0:k1])
        if progress is not None:
            progress(k1, n + 1)
        if state.status[0, 0] != 0:
            break
    wall = _time.perf_counter() - start
    done = int(state.done(n + 1)[0])
    if progress is not None:
        progress(done, n + 1)
    return Results(
        log=log[0, :done],
        layout=layout,
        scenario=scenario.to_dict(),
        failure=state.failure(0, dt),
        wall_time_s=wall,
        plant="AnalyticPlant",
        extra={"engine": "compiled"},
    )


def simulate_compiled_mujoco(scenario, plant, controller, trigger, progress=None) -> Results:
    """One run on the MuJoCo plant by ``plants.mujoco_kernel.run_mujoco_chunk``: the
    compiled closed loop calls mj_step, MuJoCo calls the compiled hydrodynamics."""
    from .plants.mujoco_check import check_data  # mujoco: imported where a MuJoCo plant runs (start-up)
    from .plants.mujoco_kernel import run_mujoco_chunk

    n, dt = scenario.simulation.n_steps, scenario.simulation.dt
    lk, layout, log, state, uncertainty = _single_run_kernel(scenario, controller, trigger)
    plant.reset(scenario.initial.eta, scenario.initial.nu, 0.0)
    stepper = plant.stepper
    start = _time.perf_counter()
    with plant.hooks():
        for k0 in range(0, n + 1, CHUNK):
            k1 = min(n + 1, k0 + CHUNK)
            run_mujoco_chunk(
                lk,
                stepper.kernel,
                stepper.mj_step,
                stepper.hp,
                k0,
                k1,
                state.states,
                state.controller,
                state.trigger,
                state.saturated,
                uncertainty.rows(k0, k1),
                state.status,
                log[:, k0:k1],
            )
            if progress is not None:
                progress(k1, n + 1)
            if state.status[0, 0] != 0:
                break
    wall = _time.perf_counter() - start
    done = int(state.done(n + 1)[0])
    failure = state.failure(0, dt)
    if failure is not None and failure["channel"] == "plant":
        try:  # the plant's own message (MuJoCo's warning text, the state that failed)
            check_data(plant.data, plant._warnings, plant._messages if state.status[0, 0] == MUJOCO_WARNING else ())
        except SimulationFailure as err:
            failure["reason"] = err.reason
    if progress is not None:
        progress(done, n + 1)
    return Results(
        log=log[0, :done],
        layout=layout,
        scenario=scenario.to_dict(),
        failure=failure,
        wall_time_s=wall,
        plant="MujocoPlant",
        extra={"engine": "compiled"},
    )


def simulate_python(scenario, plant, controller, trigger, progress=None) -> Results:
    """One run by the Python loop over the component interfaces."""
    sim = scenario.simulation
    dt, n = sim.dt, sim.n_steps
    limits = scenario.actuators.limits
    uncertainty = UncertaintyStream(scenario.uncertainty.mode, scenario.uncertainty.delta, sim.seed)
    reference = scenario.reference
    # REMUS: the held torques are allocated to propeller and fins, which saturate physically
    allocation = (
        RemusAllocation(scenario, getattr(plant, "current", None))
        if getattr(plant, "inputs", None) == ("delta_r", "delta_s", "n")
        else None
    )
    sensors = Sensors(scenario.sensors, sim.seed) if scenario.sensors.active else None
    lag = (
        TorqueLag(scenario)
        if (
            allocation is None
            and scenario.actuators.dynamics == "lagged"
            and scenario.actuators.torque_time_constant > 0
        )
        else None
    )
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
            ref = reference.sample(t)
            eta_m, nu_m = (state.eta, state.nu) if sensors is None else sensors.measure(state.eta, state.nu)
            out, held, fired, internal, applied, saturated = control_sample(
                controller, trigger, limits, k, t, eta_m, nu_m, ref, saturated
            )
            delta = uncertainty.draw(k)
            extra = ()
            if lag is not None:
                applied = lag(applied)
            if allocation is not None:
                command, applied, physical = allocation(applied, nu_m, state.full)
                saturated = tuple(a or b for a, b in zip(saturated, physical))
                s = state.full
                extra = (s[3], s[9]) + command + s[12:15]
            log[k] = (
                (t,)
                + tuple(state.eta)
                + tuple(state.nu)
                + ref.p
                + tuple(out.target)
                + sum((tuple(d) for d in out.diagnostics), ())
                + tuple(out.command)
                + held
                + applied
                + fired
                + internal
                + saturated
                + delta
                + extra
            )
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
    return Results(
        log=log[:done],
        layout=layout,
        scenario=scenario.to_dict(),
        failure=failure,
        wall_time_s=wall,
        plant=type(plant).__name__,
        extra={"engine": "python"},
    )
