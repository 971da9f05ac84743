"""Component registry: controllers, triggers and plants found by name.

Components are declared as entry points (groups ``auv_mujoco.controllers``,
``auv_mujoco.triggers``, ``auv_mujoco.plants``), so another installed
package adds one by declaring it in its own ``pyproject.toml``::

    [project.entry-points."auv_mujoco.controllers"]
    my-controller = "my_package.module:MyController"

The built-in table below mirrors this project's own entry points so that a
source checkout that was never installed still finds them; an installed
entry point of the same name wins.
"""

from __future__ import annotations

import functools
import importlib
import sys
from importlib.metadata import entry_points

from .errors import ScenarioError
from .params import nearest

GROUPS = {"controllers": "auv_mujoco.controllers", "triggers": "auv_mujoco.triggers", "plants": "auv_mujoco.plants"}

BUILTIN = {
    "controllers": {
        # "paper" is the alias of the current default version (controllers/versions.py, docs/versions.md)
        "paper": "auv_mujoco.controllers.versions:PaperV1Controller",
        "paper-v0": "auv_mujoco.controllers.versions:PaperV0Controller",
        "paper-v1": "auv_mujoco.controllers.versions:PaperV1Controller",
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


@functools.lru_cache(maxsize=16)
def _installed(group: str, search_path: tuple) -> tuple:
    """(name, target) of the entry points of ``group`` installed on ``search_path``.

    Reading them scans the metadata of every installed distribution (~5 ms
    for 460 of them, per group), and a run looks up three components: the
    answer is kept per ``sys.path``, so a path changed at run time (a
    plugin's folder added) is scanned anew.
    """
    return tuple((ep.name, ep.value) for ep in entry_points(group=group))


def _targets(kind: str) -> dict[str, str]:
    targets = dict(BUILTIN[kind])
    targets.update(_installed(GROUPS[kind], tuple(sys.path)))
    return targets


def names(kind: str) -> list[str]:
    return sorted(_targets(kind))


def plant_names() -> list[str]:
    return names("plants")


def load(kind: str, name: str, field: str | None = None, source=None):
    """The class registered as ``name`` in ``kind``; a clear error otherwise."""
    targets = _targets(kind)
    if not isinstance(name, str) or name not in targets:  # a list or table given as a name is unhashable
        allowed = "one of " + ", ".join(sorted(targets)) + nearest(str(name), targets)
        raise ScenarioError(field or kind, name, allowed, source)
    module, _, attr = targets[name].partition(":")
    return getattr(importlib.import_module(module), attr)
