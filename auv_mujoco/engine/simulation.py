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

* ``"compiled"`` (default): ``auv_mujoco.engine.kernel``, the compiled loop, whose
  plant stages are the analytic 5-DOF plant, MuJoCo (``mj_step`` from
  compiled code) and REMUS 100 on the analytic plant.  It calls the
  controller's and the trigger's kernels directly: the built-in ones, or a
  plugin's (``auv_mujoco.engine.loops`` instantiates the loop for them);
* ``"python"``: the loop below over the component interfaces (``Plant``,
  ``Controller``, ``Trigger``); the readable specification, and the loop
  for any component without a compiled kernel (a plain-Python plugin, the
  REMUS 100 MuJoCo plant, sensors, the planned capture).

The engine is picked through the interfaces alone (:func:`compiled_loop`):
``Plant.compiled_loop(scenario)``, ``Controller.kernel_spec()`` and
``Trigger.kernel_spec()`` say whether a compiled kernel computes what the
component's Python method does (``docs/plugins.md``).

The built-in components put the same compiled blocks behind their
interfaces, so the two engines compute the same numbers.  A failure
(singular transform, non-finite value, physics warning) ends the run
cleanly: the results hold every completed sample and the failure's time,
channel and reason.
"""

from __future__ import annotations

import math
import time as _time
from typing import Any, NamedTuple

import numpy as np

from ..base import registry
from ..base.errors import ScenarioError, SimulationFailure
from ..components.actuators import RemusAllocation, TorqueLag
from ..components.plants.base import capture_model
from ..components.sensors import Sensors
from ..components.uncertainty import UncertaintyStream
from ..controllers.saturation import saturate
from ..core.layout import REMUS_SERIES, column_layout
from . import plugins
from .capture import CaptureController, CaptureTrigger, capture_record, latest_arrival, settling_alone, unplanned_by
from .driver import run_single
from .results import Results

ENGINES = ("compiled", "python")


def plant_class(scenario, name: str | None = None):
    """The registered plant class of ``scenario`` (or of ``name``); a plant plugin is probed once
    (``plugins.probe_plant_class``: bad input if it cannot advance one period)."""
    cls = registry.load("plants", name or scenario.plant.name, field="plant.name")
    if name is None or name == scenario.plant.name:
        plugins.probe_plant_class(scenario, cls)
    return cls


def make_plant(scenario, name: str | None = None):
    cls = plant_class(scenario, name)
    return plugins.build("plants", name or scenario.plant.name, lambda: cls(scenario), field="plant.name")


def make_controller(scenario):
    """The scenario's controller, built and (a plugin) probed: ``auv_mujoco.engine.plugins``."""
    cls = registry.load("controllers", scenario.controller.name, field="controller.name")
    params = scenario.controller.params
    controller = plugins.build("controllers", scenario.controller.name, lambda: cls(params, scenario))
    plugins.probe_controller(scenario, controller)
    return controller


def make_trigger(scenario):
    cls = registry.load("triggers", scenario.trigger.name, field="trigger.name")
    params = scenario.trigger.params
    trigger = plugins.build("triggers", scenario.trigger.name, lambda: cls(params, scenario))
    plugins.probe_trigger(scenario, trigger)
    return trigger


def python_only_stage(scenario) -> str | None:
    """The stage of ``scenario`` that the compiled loop does not have (it runs on the Python loop), or None:
    sensors and the paper vehicle's actuator lag.  (The planned capture's controller is a Python wrapper
    without a kernel, so :func:`compiled_loop` leaves it to the Python loop on its own answer;
    ``simulate_predicted`` flies it on the compiled loop through :func:`fly_capture` instead.)"""
    a = scenario.actuators
    if scenario.sensors.active:
        return "sensors"
    if scenario.vehicle_model != "remus100" and a.dynamics == "lagged" and a.torque_time_constant > 0:
        return "actuator lag"
    return None


def capture_mode(scenario, plant_cls=None, controller_cls=None) -> str:
    """``[capture] mode`` as the run flies it, "off" or "planned".  "auto" (the default) is "planned" where
    the controller declares it (``Controller.CAPTURE``: ``paper-v2``) and the plant names an analytic model
    that is its hull (``Plant.capture_hull``: the plans' model hull, :func:`capture_hull`), with no sensors or
    actuator lag between them (the capture was measured on neither); "off" elsewhere, so a baseline or a
    plugin never gets a plan in front of it unasked.  Asked of the components' classes (the given ones: a run
    handed its own controller or plant asks theirs), not of their names."""
    mode = scenario.capture.mode
    if mode != "auto":
        return mode
    cls = controller_cls or registry.load("controllers", scenario.controller.name, field="controller.name")
    if getattr(cls, "CAPTURE", "off") != "planned" or python_only_stage(scenario) is not None:
        return "off"
    return "planned" if plant_hull(scenario, plant_cls) is not None else "off"


def plant_hull(scenario, plant_cls=None) -> str | None:
    """The plant's answer to ``Plant.capture_hull`` (``plants.base.capture_model``; None: it names none)."""
    return capture_model(plant_cls if plant_cls is not None else plant_class(scenario), scenario)


def capture_hull(scenario, plant_cls=None) -> str:
    """The analytic model the capture plans on: the plant's hull (:func:`plant_hull`), else (``mode =
    "planned"`` asked of a plant that names none) the scenario's own ``vehicle.model``."""
    return plant_hull(scenario, plant_cls) or scenario.vehicle_model


def kernel_spec(component):
    """The component's compiled kernel spec, or None (a component without the method has none)."""
    method = getattr(component, "kernel_spec", None)
    return method() if callable(method) else None


class CompiledRun(NamedTuple):
    """What the compiled loop runs: the plant stage (``Plant.LOOPS``) and the components' kernel specs
    (``plant``: the 5-DOF plant's kernel on that stage, else None)."""

    loop: str
    controller: Any
    trigger: Any
    plant: Any = None


def compiled_loop(scenario, plant_cls, controller, trigger) -> CompiledRun | None:
    """The compiled run when every component of the run declares a compiled kernel and the scenario has no
    stage the compiled loop lacks; else None (the Python loop).  Asked through the components' interfaces
    only: ``Plant.compiled_loop`` and ``Plant.kernel_spec``, ``Controller.kernel_spec``, ``Trigger.kernel_spec``."""
    if python_only_stage(scenario) is not None:
        return None
    loop = plant_cls.compiled_loop(scenario) if hasattr(plant_cls, "compiled_loop") else None
    controller_spec, trigger_spec = kernel_spec(controller), kernel_spec(trigger)
    if loop is None or controller_spec is None or trigger_spec is None:
        return None
    plant_spec = None
    if loop == "analytic-5dof":
        plant_spec = plant_cls.kernel_spec(scenario) if hasattr(plant_cls, "kernel_spec") else None
        if plant_spec is None:
            return None
    return CompiledRun(loop, controller_spec, trigger_spec, plant_spec)


def check_engine(engine) -> None:
    if engine not in ENGINES:
        raise ScenarioError("--engine", engine, "one of " + ", ".join(ENGINES))


def resolve_engine(scenario, engine: str = "compiled") -> str:
    """The engine that will run ``scenario``: ``engine``, or "python" where a
    component has no compiled kernel."""
    check_engine(engine)
    if engine == "compiled" and compiled_loop(scenario, plant_class(scenario), *loop_components(scenario)) is None:
        return "python"
    return engine


def control_sample(controller, trigger, limits, k, t, eta, nu, reference, saturated, check=False):
    """Fig. 2 from measurement to actuator for sample k at time t (the Python loop).

    The controller computes its command, the trigger decides what is held,
    saturation (6) clips the held value.  Returns ``(output, held, fired,
    trigger_internal, applied, saturated)``; ``saturated`` feeds the
    judgment mechanism at the next sample.  Shared by :func:`simulate` and
    the MuJoCo control callback (``auv_mujoco.engine.mjcb``).  ``check``: check the controller's and the
    trigger's answers (a plugin's: ``plugins.WrongAnswer`` names the one that is wrong).
    """
    out = controller.compute(t, eta, nu, reference, saturated)
    if check:
        plugins.check_answer("controller", plugins.control_output_problem(out, controller.DIAGNOSTICS))
    answer = trigger.update(k, t, out)
    if check:
        plugins.check_answer("trigger", plugins.trigger_output_problem(answer))
    held, fired, internal = answer
    clipped = [saturate(float(h), lim) for h, lim in zip(held, limits)]
    applied = tuple(a for a, _ in clipped)
    return out, tuple(held), tuple(fired), tuple(internal), applied, tuple(bool(c) for _, c in clipped)


def simulate(scenario, plant=None, controller=None, trigger=None, progress=None, engine: str = "compiled",
             stop_off_path_after: float | None = None) -> Results:  # fmt: skip
    """Run the scenario's closed loop; return a :class:`Results` (never raises
    :class:`SimulationFailure`: it is recorded in ``results.failure``).

    ``engine``: "compiled" (the default; falls back to "python" for a
    component without a compiled kernel) or "python".  ``results.extra
    ["engine"]`` says which one ran.  ``stop_off_path_after`` (s; the
    compiled loop of a run without the capture): the run is stopped once it
    is off p_h (``metrics.distance_band``) after this time, its failure
    then on channel "engine" (``driver.OffPathAfter``: the capture's
    prediction, which asks only whether it is on p_h by then).
    """
    check_engine(engine)
    alone = None
    classes = (None if plant is None else type(plant), None if controller is None else type(controller))
    if capture_mode(scenario, *classes) == "planned" and scenario.capture.engage == "late":
        alone = settling_alone(scenario, controller, hull=capture_hull(scenario, classes[0]), simulate=simulate)
        if alone <= latest_arrival(scenario):  # the controller alone is on p_h in time: the loop without capture
            results = simulate(
                scenario.with_overrides([("capture.mode", "off")]), plant, controller, trigger, progress, engine
            )
            results.scenario = scenario.to_dict()
            results.extra["capture"] = capture_record("late", alone, planned_by=unplanned_by(scenario.capture))
            return results
    return simulate_predicted(scenario, alone, plant, controller, trigger, progress, engine, stop_off_path_after)


def simulate_predicted(scenario, alone, plant=None, controller=None, trigger=None, progress=None,
                       engine: str = "compiled", stop_off_path_after: float | None = None) -> Results:  # fmt: skip
    """:func:`simulate` of a scenario whose engage = "late" prediction ``alone`` (``capture.settling_alone``) is
    known and late, or None (not asked: no capture, or engage = "always"); a batch's engaged members, whose
    prediction the batch made for all of them at once (``batch._captured_batch``)."""
    check_engine(engine)
    plant_cls = type(plant) if plant is not None else plant_class(scenario)
    planned = capture_mode(scenario, plant_cls, None if controller is None else type(controller)) == "planned"
    hull = capture_hull(scenario, plant_cls) if planned else None
    controller, trigger = loop_components(scenario, controller, trigger, alone, planned, hull)
    if planned and engine == "compiled":
        off = scenario.with_overrides([("capture.mode", "off")])
        after = compiled_loop(off, plant_cls, controller.inner, trigger.inner)
        if after is not None and after.loop in FLIGHT_LOOPS:
            if after.loop == "mujoco-5dof":
                plant = plant if plant is not None else make_plant(scenario)
            return simulate_capture(scenario, off, after, controller, plant, progress)
    chosen = compiled_loop(scenario, plant_cls, controller, trigger) if engine == "compiled" else None
    if chosen is not None:
        module = loop_for(controller, chosen, scenario)
        if chosen.loop == "mujoco-5dof":
            plant = plant if plant is not None else make_plant(scenario)
        return run_single(
            chosen, scenario, module, controller, plant, progress, stop_off_path_after=stop_off_path_after
        )
    plant = plant if plant is not None else make_plant(scenario)
    results = simulate_python(scenario, plant, controller, trigger, progress)
    if planned:  # when the capture handed over, and its solves
        flown = 0 if controller.plan is None else results.samples
        if controller.handover is not None:
            flown = first_sample_at(controller.handover, scenario.simulation.dt, 0)
        results.extra["capture"] = controller.record(flown)
    return results


FLIGHT_LOOPS = ("analytic-5dof", "mujoco-5dof")
"""The compiled loop's plant stages that fly a planned capture (``kernel.flight_chunk``, ``mujoco_flight_chunk``)."""


def simulate_capture(scenario, off, after: CompiledRun, capture, plant=None, progress=None) -> Results:
    """A planned capture whose controller, trigger and plant have compiled kernels (``after``, on a stage of
    :data:`FLIGHT_LOOPS`; ``plant``: the MuJoCo stage's plant): the capture's flight on the compiled loop up
    to the handover (:func:`fly_capture`: the
    plan's torques, the controller beside them for its log), then the rest of the run on the compiled loop,
    the controller and the trigger fresh on a clock started at the handover, as the Python loop has them
    (``kernel.loop_kernel``'s ``clock_start``).  A start with no plan is the compiled ``mode = "off"`` run (the
    capture leaves such a start to the controller from t = 0), reported in ``extra["capture"]``.  Bit for bit
    the Python loop's run (``engine = "python"``; tests/test_capture.py)."""
    module = loop_for(capture.inner, after, scenario)
    flown = fly_capture(scenario, after, module, capture, plant, progress)
    if flown is None:  # no plan: the controller from t = 0
        results = run_single(after, off, module, capture.inner, plant, progress)
        flight = 0
    elif isinstance(flown, Results):  # the run ended (or failed) during the flight
        results, flight = flown, len(flown.log)
    else:
        k, state, head, wall = flown
        capture.handover = k * scenario.simulation.dt
        results = run_single(after, scenario, module, capture.inner, plant, progress, handover=(k, state, head))
        results.wall_time_s += wall
        flight = k
    results.scenario = scenario.to_dict()
    results.extra["capture"] = capture.record(flight)
    return results


def first_sample_at(t: float, dt: float, k: int) -> int:
    """The first sample k' >= k whose time k' dt (the loop's own product) is at least t."""
    if not math.isfinite(t):
        return 1 << 62
    k1 = max(k, int(t / dt) - 2)
    while k1 * dt < t:
        k1 += 1
    return k1


def fly_capture(scenario, after: CompiledRun, module, capture, plant=None, progress=None):
    """The capture's flight on the compiled loop (``kernel.flight_chunk``, on MuJoCo
    ``kernel.mujoco_flight_chunk`` with ``plant``'s mjData), from t = 0 to the handover: the plan is flown in
    chunks between re-solves, each re-solve made in Python (``capture.update_plan``, the compiled planner) from
    the state where it is due, as the Python loop makes it sample by sample.  Returns None where the capture
    has no plan at t = 0; the Results where the run ended or failed during the flight; else (k, the plant's
    state at k (10), the log rows of samples 0 ... k - 1, the loop's wall time), the handover due at sample k."""
    eta0, nu0 = scenario.initial.eta, scenario.initial.nu
    if after.loop == "mujoco-5dof":  # the start as the Python loop has it: MuJoCo's own (qpos, qvel) read back
        state = plant.reset(eta0, nu0, 0.0)
        eta0, nu0 = tuple(state.eta), tuple(state.nu)
    capture.reset()
    capture.update_plan(0.0, eta0, nu0)
    if capture.plan is None:
        return None
    if after.loop == "mujoco-5dof":
        with plant.hooks():
            return _fly(scenario, after, module, capture, eta0, nu0, progress, plant)
    return _fly(scenario, after, module, capture, eta0, nu0, progress)


def _fly(scenario, after: CompiledRun, module, capture, eta0, nu0, progress, plant=None):
    """:func:`fly_capture`'s chunks from (eta0, nu0), on the analytic stage or (``plant``) MuJoCo's."""
    sim = scenario.simulation
    dt, n_samples = sim.dt, sim.n_steps + 1
    start = _time.perf_counter()
    if plant is None:
        lk = module.loop_kernel(scenario, after.controller, after.trigger, plant=after.plant.params)
        run = module.LoopState(after.controller, after.trigger, [eta0], [nu0], [float(scenario.disturbance.phase)],
                               after.plant.failure_reason)  # fmt: skip
    else:
        lk = module.loop_kernel(scenario, after.controller, after.trigger)
        run = module.LoopState(after.controller, after.trigger, [eta0], [nu0], [float(scenario.disturbance.phase)])
    layout = column_layout(capture.inner.DIAGNOSTICS)
    log = np.zeros((n_samples, layout.width))
    uncertainty = UncertaintyStream(scenario.uncertainty.mode, scenario.uncertainty.delta, sim.seed)
    p = capture.p
    k, resolving = 0, True
    while True:
        plan_start, horizon, torques = capture.plan
        end = first_sample_at(capture.end, dt, k)  # the handover: t >= T
        solve = first_sample_at(capture.next_solve - 1e-9, dt, k + 1) if resolving else n_samples
        k1 = min(end, solve, n_samples)
        rows = log[k - 1 : k1] if k > 0 else log[:k1]
        plan = np.ascontiguousarray(torques, float), float(plan_start), float(horizon), float(p.abort_pitch), k, k1
        if plant is None:
            stop = module.flight_chunk(lk, *plan, run.states[0], run.controller[0], run.saturated[0],
                                       float(run.phases[0]), uncertainty.rows(k, k1)[0], run.status[0], rows)  # fmt: skip
        else:
            stepper = plant.stepper
            stop = module.mujoco_flight_chunk(lk, stepper.kernel, stepper.mj_step, stepper.hp, *plan,
                                              run.states[0], run.controller[0], run.saturated[0],
                                              uncertainty.rows(k, k1)[0], run.status[0], rows)  # fmt: skip
        if progress is not None:
            progress(stop, n_samples)
        s = run.states[0]
        failed = run.status[0, 0] != 0
        if failed or (stop == k1 == n_samples):  # the run failed, or ended, during the flight
            return Results(log=log[:stop], layout=layout, scenario=scenario.to_dict(),
                           failure=run.failure(0, dt), wall_time_s=_time.perf_counter() - start,
                           plant="AnalyticPlant" if plant is None else "MujocoPlant",
                           extra={"engine": "compiled"})  # fmt: skip
        if stop < k1 or stop == end or abs(s[3]) > p.abort_pitch:  # the handover is due (T, or pitched over)
            return stop, tuple(float(x) for x in s), log, _time.perf_counter() - start
        scheduled = capture.next_solve
        capture.update_plan(stop * dt, tuple(s[:5]), tuple(s[5:]))
        resolving = capture.next_solve != scheduled  # none was due: none will be (less than min_horizon left)
        k = stop


def loop_for(controller, chosen: CompiledRun, scenario):
    """The compiled loop (``loops.loop_module``) for the run's kernels; a spec it cannot call is bad input
    (exit 2) naming the components."""
    from .loops import KernelSpecError, loop_module

    try:
        return loop_module(chosen.controller, chosen.trigger, controller.DIAGNOSTICS, chosen.plant)
    except KernelSpecError as err:
        raise ScenarioError(
            "controller.name / trigger.name / plant.name",
            f"{scenario.controller.name} / {scenario.trigger.name} / {scenario.plant.name}",
            f"components whose kernel_spec names top-level compiled functions ({err})",
        ) from err


def loop_components(scenario, controller=None, trigger=None, alone=None, planned=None, hull=None):
    """The controller and trigger a Python loop runs: the given ones or the scenario's, behind the planned
    capture where :func:`capture_mode` is "planned" (``planned``: already asked; ``capture.py``; ``alone``:
    its engage = "late" prediction for the scenario's start, if already made; ``hull``: the model it plans
    on, :func:`capture_hull`, if already asked)."""
    if planned is None:
        planned = capture_mode(scenario, None, None if controller is None else type(controller)) == "planned"
    controller = controller if controller is not None else make_controller(scenario)
    trigger = trigger if trigger is not None else make_trigger(scenario)
    if planned:
        hull = hull or capture_hull(scenario)
        controller = CaptureController(controller, scenario, alone=alone, hull=hull, simulate=simulate)
        trigger = CaptureTrigger(trigger, controller)
    return controller, trigger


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
    # a plugin's answers are checked at every sample (a wrong one is named, not a crash of the loop)
    check = plugins.is_plugin("controllers", scenario.controller.name) or plugins.is_plugin(
        "triggers", scenario.trigger.name
    )
    check_plant = plugins.is_plugin("plants", scenario.plant.name)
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
                controller, trigger, limits, k, t, eta_m, nu_m, ref, saturated, check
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
                if check_plant:
                    plugins.check_answer("plant", plugins.plant_state_problem(state, "advance"))
            if progress is not None and k % tick == 0:
                progress(k + 1, n + 1)
    except SimulationFailure as err:
        err.time = k * dt if err.channel != "plant" else (k + 1) * dt
        failure = err.as_dict()
    except (Exception, SystemExit) as err:  # a component's own error (a plugin's SystemExit too): exit 3, named
        failure = component_failure(err, scenario, k * dt, controller, trigger, plant)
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


def component_failure(err, scenario, t, controller, trigger, plant) -> dict:
    """The failure record of an exception in the Python loop, naming the component whose code raised it
    (``plugins.blame``) or whose answer was wrong (``plugins.WrongAnswer``); an arithmetic error of the
    loop's own code stays the plant's, as before."""
    components = {"controller": controller, "trigger": trigger, "plant": plant}
    role: str | None
    if isinstance(err, plugins.WrongAnswer):
        role, what = err.role, f"answered wrongly: {err.problem}"
    else:
        role, what = plugins.blame(err, components), f"raised {registry.raised(err)}"
    if role is None and isinstance(err, (ArithmeticError, ValueError)):
        return {"time": t, "channel": "plant", "reason": f"{type(err).__name__}: {err}"}
    if role is None:
        return {"time": t, "channel": "loop", "reason": f"the Python loop {what}"}
    kinds = {"controller": "controllers", "trigger": "triggers", "plant": "plants"}
    name = getattr(scenario, role).name
    return {"time": t, "channel": role, "reason": f"{plugins.describe(kinds[role], name, components[role])} {what}"}
