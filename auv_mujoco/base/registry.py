"""Component registry: controllers, triggers and plants found by name.

Components are declared as entry points (groups ``auv_mujoco.controllers``,
``auv_mujoco.triggers``, ``auv_mujoco.plants``), so another installed
package adds one by declaring it in its own ``pyproject.toml``::

    [project.entry-points."auv_mujoco.controllers"]
    my-controller = "my_package.module:MyController"

The built-in table below mirrors this project's own entry points so that a
source checkout that was never installed still finds them; an installed
entry point of the same name wins.

A plugin is someone else's code, so loading one is guarded (:func:`load`):
an entry point that is malformed, whose module raises on import (any
exception, ``SystemExit`` too), whose object is missing or is not a class
with the interface's methods and a ``Params`` dataclass, is refused with a
:class:`PluginError` (bad input, exit 2) that names the plugin, its entry
point and what is wrong.  Only the component a command uses is loaded, so a
broken plugin never takes down a command that does not use it;
:func:`broken` lists the broken ones for ``auv-track params``.
"""

from __future__ import annotations

import dataclasses
import functools
import importlib
import re
import sys
from importlib.metadata import entry_points
from typing import NamedTuple

from .errors import ScenarioError
from .params import nearest

GROUPS = {"controllers": "auv_mujoco.controllers", "triggers": "auv_mujoco.triggers", "plants": "auv_mujoco.plants"}

BUILTIN = {
    "controllers": {
        # "paper" is the alias of the current default version (controllers/versions.py, docs/versions.md)
        "paper": "auv_mujoco.controllers.versions:PaperV2Controller",
        "paper-v0": "auv_mujoco.controllers.versions:PaperV0Controller",
        "paper-v1": "auv_mujoco.controllers.versions:PaperV1Controller",
        "paper-v2": "auv_mujoco.controllers.versions:PaperV2Controller",
        "fixed-time": "auv_mujoco.controllers.fixed_time:FixedTimeController",
        "predefined-pi": "auv_mujoco.controllers.predefined_pi:PredefinedPiController",
    },
    "triggers": {
        "paper": "auv_mujoco.controllers.triggers:DynamicRelativeThresholdTrigger",
        "periodic": "auv_mujoco.controllers.triggers:PeriodicTrigger",
        "fixed-threshold": "auv_mujoco.controllers.triggers:FixedThresholdTrigger",
        "relative-threshold": "auv_mujoco.controllers.triggers:RelativeThresholdTrigger",
        "dynamic-threshold": "auv_mujoco.controllers.triggers:DynamicThresholdTrigger",
    },
    "plants": {
        "ode": "auv_mujoco.components.plants.ode:AnalyticPlant",
        "mujoco": "auv_mujoco.components.plants.mujoco_plant:MujocoPlant",
    },
}


SECTIONS = {"controllers": "controller", "triggers": "trigger", "plants": "plant"}

REQUIRED = {
    # what the engine calls on each kind (controllers/base.py, components/plants/base.py); checked on the class
    "controllers": ("reset", "compute"),
    "triggers": ("reset", "update"),
    "plants": ("reset", "advance"),
}
HAS_PARAMS = ("controllers", "triggers")  # their [controller] / [trigger] table is validated against cls.Params

_TARGET = re.compile(r"^[A-Za-z_]\w*(\.[A-Za-z_]\w*)*:[A-Za-z_]\w*(\.[A-Za-z_]\w*)*$")


class PluginError(ScenarioError):
    """A registered component that cannot be used: bad input (exit 2), naming the plugin, its entry point
    and what is wrong.  ``field`` is the scenario key that chose it (``controller.name``)."""


class Target(NamedTuple):
    """Where a component comes from: its name, the entry point's ``module:attr`` and the distribution
    that declared it (``None``: the built-in table of a source checkout)."""

    kind: str
    name: str
    value: str
    dist: str | None

    @property
    def builtin(self) -> bool:
        return BUILTIN[self.kind].get(self.name) == self.value

    def describe(self) -> str:
        group = GROUPS[self.kind]
        where = f", distribution {self.dist}" if self.dist else ""
        origin = "built-in " if self.builtin else "plugin "
        return f"{origin}{SECTIONS[self.kind]} {self.name!r} (entry point {group}: {self.name} = {self.value}{where})"


def _dist_name(ep) -> str | None:
    dist = getattr(ep, "dist", None)
    try:
        return dist.name if dist is not None else None
    except Exception:  # a distribution whose metadata has no Name: still a usable entry point
        return None


@functools.lru_cache(maxsize=16)
def _installed(group: str, search_path: tuple) -> tuple:
    """(name, target, distribution) of the entry points of ``group`` installed on ``search_path``.

    Reading them scans the metadata of every installed distribution (~5 ms
    for 460 of them, per group), and a run looks up three components: the
    answer is kept per ``sys.path``, so a path changed at run time (a
    plugin's folder added) is scanned anew.
    """
    return tuple((ep.name, ep.value, _dist_name(ep)) for ep in entry_points(group=group))


def _found(kind: str) -> dict[str, Target]:
    found = {name: Target(kind, name, value, None) for name, value in BUILTIN[kind].items()}
    for name, value, dist in _installed(GROUPS[kind], tuple(sys.path)):
        found[name] = Target(kind, name, value, dist)
    return found


def _targets(kind: str) -> dict[str, str]:
    return {name: t.value for name, t in _found(kind).items()}


def target(kind: str, name: str) -> Target | None:
    """Where the component ``name`` of ``kind`` comes from (None: no such name)."""
    return _found(kind).get(name)


def names(kind: str) -> list[str]:
    return sorted(_targets(kind))


def plant_names() -> list[str]:
    return names("plants")


def load(kind: str, name: str, field: str | None = None, source=None):
    """The class registered as ``name`` in ``kind``; a clear error otherwise (:class:`PluginError` for a
    registered one that cannot be used)."""
    targets = _found(kind)
    if not isinstance(name, str) or name not in targets:  # a list or table given as a name is unhashable
        allowed = "one of " + ", ".join(sorted(targets)) + nearest(str(name), targets)
        raise ScenarioError(field or kind, name, allowed, source)
    found = targets[name]
    cls = _load_target(found, field or f"{SECTIONS[kind]}.name", source)
    return cls


def plugin_error(found: Target, what: str, field: str | None = None, source=None) -> PluginError:
    """The bad-input error for the component at ``found``: ``what`` is what is wrong with it."""
    return PluginError(field or f"{SECTIONS[found.kind]}.name", found.name, f"{found.describe()}: {what}", source)


def raised(err: BaseException) -> str:
    """``TypeError: message`` of an exception a plugin raised (``SystemExit(7)`` too: it must not exit)."""
    text = str(err)
    return f"{type(err).__name__}: {text}" if text else type(err).__name__


def _load_target(found: Target, field: str, source):
    fail = functools.partial(plugin_error, found, field=field, source=source)
    if not _TARGET.match(found.value.replace(" ", "")):
        raise fail("a malformed entry point: 'module.path:ClassName' is allowed")
    module, _, attr = found.value.replace(" ", "").partition(":")
    try:
        obj = importlib.import_module(module)
    except (Exception, SystemExit) as err:  # a plugin's module may raise anything, even sys.exit(): refuse it
        raise fail(f"importing {module} raised {raised(err)}") from None
    for part in attr.split("."):
        if not hasattr(obj, part):
            raise fail(f"{module} has no attribute {attr!r}")
        obj = getattr(obj, part)
    if not isinstance(obj, type):
        raise fail(f"{attr} is a {type(obj).__name__}, not a class")
    missing = [m for m in REQUIRED[found.kind] if not callable(getattr(obj, m, None))]
    if found.kind in HAS_PARAMS and not dataclasses.is_dataclass(getattr(obj, "Params", None)):
        missing.append("Params (a dataclass of its parameters)")
    if missing:
        raise fail(f"the class {attr} lacks " + ", ".join(missing))
    return obj


def broken(kind: str) -> dict[str, PluginError]:
    """The components of ``kind`` that cannot be loaded, each with its error."""
    bad = {}
    for name in names(kind):
        try:
            load(kind, name)
        except PluginError as err:
            bad[name] = err
    return bad
