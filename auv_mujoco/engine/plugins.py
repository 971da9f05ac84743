"""Components checked where they are built: a plugin is called once on a probe state before a run.

The registry (``auv_mujoco.base.registry``) refuses a plugin that cannot be
loaded.  One that loads can still be unusable: an ``__init__`` that does
not take ``(params, scenario)``, a ``compute`` that returns ``None``, two
numbers instead of three, strings or NaN.  Found during the run, these end
in a traceback deep in the loop or, worse, in a "plant" failure that blames
the wrong component.  So each plugin component is built and called once on
the scenario's initial state (the probe), and its answer checked for shape,
type and finiteness; what is wrong is bad input (exit 2, a
:class:`~auv_mujoco.base.registry.PluginError` naming the plugin, its entry
point and the problem), before anything is simulated.

The built-in components are not probed (their tests check them, and a probe
would cost every run a call).  A plugin is probed once per process.

A plugin that fails later, mid-run, is named: the Python loop checks a
plugin's answers at every sample (:class:`WrongAnswer`), and :func:`blame`
finds the component whose code raised (on the traceback), so the run's
failure (exit 3) names the controller, trigger or plant, not the loop.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable

from ..base import registry
from ..base.errors import ScenarioError, SimulationFailure
from ..controllers.base import ControlOutput

_PROBED: set[tuple[str, str, str]] = set()

PROBE_TORQUE = (0.0, 0.0, 0.0)
"""The torques a plant plugin's probe period is advanced with (at rest: nothing can be singular)."""


class WrongAnswer(Exception):
    """A plugin component's answer mid-run that the loop cannot use (``role``: controller, trigger, plant)."""

    def __init__(self, role: str, problem: str):
        self.role, self.problem = role, problem
        super().__init__(f"{role}: {problem}")


def check_answer(role: str, problem: str | None) -> None:
    if problem:
        raise WrongAnswer(role, problem)


def is_plugin(kind: str, name: str) -> bool:
    """Whether ``name`` is a plugin (not the built-in table's entry)."""
    found = registry.target(kind, name)
    return found is not None and not found.builtin


def _numbers(value, n: int, finite: bool = True, kind: str = "numbers") -> str | None:
    """What is wrong with ``value`` as ``n`` real (finite) numbers, or None."""
    if value is None:
        return "None"
    if isinstance(value, (str, bytes)):
        return f"a string {value!r}"
    try:
        items = list(value)
    except TypeError:
        return f"a {type(value).__name__}, not a sequence"
    if len(items) != n:
        return f"{len(items)} values, not {n}"
    for i, x in enumerate(items):
        if isinstance(x, (str, bytes)) or not isinstance(x, numbers.Real):
            return f"item {i} is {x!r} ({type(x).__name__}), not a real number"
        if finite and not math.isfinite(float(x)):
            return f"item {i} is {float(x)!r}, not finite"
    return None


def control_output_problem(out, diagnostics) -> str | None:
    """What is wrong with a controller's ``compute`` answer (a :class:`ControlOutput`), or None."""
    if out is None:
        return "compute returned None, not a ControlOutput"
    for part in ControlOutput._fields:
        if not hasattr(out, part):
            return f"compute returned a {type(out).__name__} without .{part}, not a ControlOutput"
    for part in ("command", "velocity_error", "target"):
        wrong = _numbers(getattr(out, part), 3)
        if wrong:
            return f"compute returned {part} = {wrong} (3 finite numbers expected)"
    parts = out.diagnostics
    if parts is None or isinstance(parts, (str, bytes)) or len(parts) != len(diagnostics):
        return f"compute returned diagnostics {parts!r}: one 3-tuple per name in DIAGNOSTICS {tuple(diagnostics)}"
    for name, value in zip(diagnostics, parts):
        wrong = _numbers(value, 3)
        if wrong:
            return f"compute returned diagnostic {name} = {wrong} (3 finite numbers expected)"
    return None


def trigger_output_problem(answer) -> str | None:
    """What is wrong with a trigger's ``update`` answer ``(held, fired, internal)``, or None."""
    if answer is None or isinstance(answer, (str, bytes)):
        return f"update returned {answer!r}, not (held, fired, internal)"
    try:
        held, fired, internal = answer
    except (TypeError, ValueError):
        return f"update returned {answer!r}, not three 3-tuples (held, fired, internal)"
    for name, value in (("held", held), ("fired", fired), ("internal", internal)):
        wrong = _numbers(value, 3, finite=name != "fired")
        if wrong:
            return f"update returned {name} = {wrong} (3 {'flags' if name == 'fired' else 'finite numbers'} expected)"
    return None


def plant_state_problem(state, method: str) -> str | None:
    """What is wrong with a plant's ``reset`` / ``advance`` answer (a PlantState), or None."""
    if state is None:
        return f"{method} returned None, not a PlantState"
    for part in ("t", "eta", "nu"):
        if not hasattr(state, part):
            return f"{method} returned a {type(state).__name__} without .{part}, not a PlantState"
    for part in ("eta", "nu"):
        wrong = _numbers(getattr(state, part), 5)
        if wrong:
            return f"{method} returned {part} = {wrong} (5 finite numbers expected)"
    wrong = _numbers((state.t,), 1)
    return f"{method} returned t = {wrong}" if wrong else None


def _call(found, what: str, fn: Callable, field=None):
    """``fn()``; what a plugin raises (SystemExit too) becomes a PluginError naming it."""
    try:
        return fn()
    except (ScenarioError, SimulationFailure):
        raise
    except (Exception, SystemExit) as err:
        raise registry.plugin_error(found, f"{what} raised {registry.raised(err)}", field) from None


def build(kind: str, name: str, construct: Callable, field=None):
    """``construct()``, whose exception names the component (built-in or plugin) that raised it."""
    found = registry.target(kind, name)
    if found is None:  # a name the registry does not hold: it was refused before this
        return construct()
    signature = "Cls(scenario)" if kind == "plants" else "Cls(params, scenario)"
    return _call(found, f"constructing it as {signature}", construct, field)


def _needs_probe(kind: str, name: str):
    found = registry.target(kind, name)
    if found is None or found.builtin or (kind, name, found.value) in _PROBED:
        return None
    _PROBED.add((kind, name, found.value))
    return found


def probe_controller(scenario, controller) -> None:
    found = _needs_probe("controllers", scenario.controller.name)
    if found is None:
        return
    diagnostics = getattr(controller, "DIAGNOSTICS", ())
    if not isinstance(diagnostics, tuple) or not all(isinstance(d, str) for d in diagnostics):
        raise registry.plugin_error(found, f"DIAGNOSTICS = {diagnostics!r}, not a tuple of names")
    reference = scenario.reference.sample(0.0)
    initial = scenario.initial

    def once():
        return controller.compute(0.0, initial.eta, initial.nu, reference, (False, False, False))

    _probe(found, controller, "compute", once, lambda out: control_output_problem(out, diagnostics))


def _probe(found, component, method: str, once: Callable, problem: Callable) -> None:
    """Reset ``component``, call ``once()`` (its ``method`` at t = 0) and check the answer with ``problem``;
    reset it again for the run.  A SimulationFailure is the component's own failure at the start, which the
    run reports (exit 3)."""
    try:
        _call(found, "reset", component.reset)
        answer = _call(found, f"{method} at t = 0 (the probe)", once)
    except SimulationFailure:
        return
    wrong = problem(answer)
    if wrong:
        raise registry.plugin_error(found, f"on the probe at t = 0, {wrong}")
    _call(found, "reset", component.reset)


def probe_trigger(scenario, trigger) -> None:
    found = _needs_probe("triggers", scenario.trigger.name)
    if found is None:
        return
    output = ControlOutput((1.0, 1.0, 1.0), (0.0, 0.0, 0.0), (), (0.0, 0.0, 0.0))

    _probe(found, trigger, "update", lambda: trigger.update(0, 0.0, output), trigger_output_problem)


def probe_plant_class(scenario, cls) -> None:
    """Build a plant plugin and advance it one period at rest from the initial state."""
    found = _needs_probe("plants", scenario.plant.name)
    if found is None:
        return
    plant = build("plants", scenario.plant.name, lambda: cls(scenario))
    try:
        initial = scenario.initial
        state = _call(found, "reset (the probe)", lambda: plant.reset(initial.eta, initial.nu, 0.0))
        wrong = plant_state_problem(state, "reset")
        if not wrong:
            state = _call(found, "advance (the probe)", lambda: plant.advance(PROBE_TORQUE, (0.0,) * 11))
            wrong = plant_state_problem(state, "advance")
        if wrong:
            raise registry.plugin_error(found, f"on the probe from the initial state, {wrong}")
    except SimulationFailure:
        return
    finally:
        close = getattr(plant, "close", None)
        if callable(close):
            close()


def describe(kind: str, name: str, obj) -> str:
    """The component ``obj`` for a failure message: its registry entry if it was built from it."""
    found = registry.target(kind, name)
    if found is not None:
        try:
            if type(obj) is registry.load(kind, name):
                return found.describe()
        except ScenarioError:
            pass
    return f"{registry.SECTIONS[kind]} {type(obj).__module__}.{type(obj).__qualname__}"


def blame(err: BaseException, components: dict) -> str | None:
    """Which of ``components`` ({"controller": obj, ...}) raised ``err``: the innermost frame on its
    traceback whose ``self`` is one of them; None if none did (the loop itself)."""
    found = None
    tb = err.__traceback__
    while tb is not None:
        me = tb.tb_frame.f_locals.get("self")
        for role, obj in components.items():
            if me is obj and obj is not None:
                found = role
        tb = tb.tb_next
    return found
