"""The state check of an mjData after a step, shared by the paper vehicle's and REMUS 100's MuJoCo plants
(``mujoco_plant``, ``remus_mujoco``) and the compiled MuJoCo loop's driver (``simulation``); a leaf, so that
``remus_mujoco`` needs nothing from ``mujoco_plant``, which builds it."""

from __future__ import annotations

import math

import mujoco

from ...base.errors import SimulationFailure

HALF_PI = 0.5 * math.pi


def check_data(data, warnings, messages=()) -> None:
    """SimulationFailure on a MuJoCo warning, a non-finite state or |theta| >= pi/2."""
    if warnings.any():
        info = data.warning.lastinfo
        names = [f"{mujoco.mjtWarning(i).name} (index {info[i]})" for i in range(len(warnings)) if warnings[i]]
        text = f": {' '.join(m.strip() for m in messages)}" if messages else ""
        raise SimulationFailure("plant", "MuJoCo warning " + ", ".join(names) + text)
    s = data.qpos.tolist() + data.qvel.tolist()
    for value in s:
        if value - value != 0.0:  # inf or nan
            raise SimulationFailure("plant", f"non-finite state qpos, qvel = {s}")
    if not abs(s[4]) < HALF_PI:
        raise SimulationFailure("plant", f"pitch theta = {s[4]:.4f} rad reached +-pi/2 (Assumption 4)")
