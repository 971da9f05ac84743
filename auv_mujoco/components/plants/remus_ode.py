"""The analytic plant for ``vehicle.model = "remus100"``: the 6-DOF REMUS 100
(:mod:`auv_mujoco.components.vehicles.remus100`) integrated by fixed-step RK4, compiled.

Its input is the actuator command (delta_r, delta_s, n) (rad, rad, rpm),
held over the sampling period (ZOH); the actuators follow it with their
first-order lags.  The current (:mod:`auv_mujoco.components.current`) is held over the
period and moves to its next value after it.  The Plant interface's
uncertainty ``delta`` (Eq. 8) is the paper vehicle's and is ignored here:
REMUS's own equations are the plant.

``state`` gives the controller's 5-DOF view eta = (x, y, z, theta, psi),
nu = (u, v, w, q, r); ``state.full`` the 15 entries (eta, nu of 6 DOF and
the actual delta_r, delta_s, n).
"""

from __future__ import annotations

import math

import numpy as np

from ...base.errors import SimulationFailure
from ..current import CurrentProcess
from ..vehicles.remus100 import build_model, remus_advance
from .base import Plant, PlantState

HALF_PI = 0.5 * math.pi


def full_state(scenario, eta, nu, actuators=(0.0, 0.0, 0.0)) -> np.ndarray:
    """The 15-entry state from a 5-DOF (eta, nu) and ``initial.roll`` = (phi, p),
    or from a 6-DOF (eta, nu) as given; a -0.0 given is +0.0, the zero the MuJoCo plant's frame flip
    gives (``remus_mujoco.ned_state``), so that both plants see the same angle of attack at rest."""
    eta, nu = tuple(eta), tuple(nu)
    if len(eta) == 5:
        phi, p = scenario.initial.roll
        x, y, z, theta, psi = eta
        u, v, w, q, r = nu
        eta, nu = (x, y, z, phi, theta, psi), (u, v, w, p, q, r)
    return np.array(eta + nu + tuple(actuators), dtype=float) + 0.0


def view5(s) -> tuple:
    """(eta, nu) of the paper's 5-DOF channels from a full state."""
    return (s[0], s[1], s[2], s[4], s[5]), (s[6], s[7], s[8], s[10], s[11])


class RemusAnalyticPlant(Plant):
    """REMUS 100 behind the :class:`Plant` interface; ``advance(cmd, delta)``."""

    inputs = ("delta_r", "delta_s", "n")

    def __init__(self, scenario, xp=None):
        self.scenario = scenario
        self.dt = scenario.simulation.dt
        self.substeps = scenario.simulation.substeps
        self.h = self.dt / self.substeps
        self.model = build_model(scenario.remus100, scenario.actuators)
        self.c = self.model.c
        self.mats = self.model.mats
        self.current = CurrentProcess(scenario.current, self.dt, scenario.simulation.seed)
        self._cmd = np.zeros(3)
        self._s = np.zeros(15)
        self._t0 = 0.0
        self._k = 0
        self._state = None

    def reset(self, eta, nu, t=0.0, actuators=None):
        actuators = self.scenario.initial.actuators if actuators is None else actuators
        self._s = full_state(self.scenario, eta, nu, actuators)
        self._t0 = t
        self._k = 0
        self.current.reset()
        self._state = None
        return self.state

    @property
    def state(self):
        if self._state is None:
            s = self._s.tolist()
            eta, nu = view5(s)
            self._state = PlantState(self._t0 + self._k * self.dt, eta, nu, tuple(s))
        return self._state

    def advance(self, cmd, delta=None):
        c = self._cmd
        c[0], c[1], c[2] = cmd
        remus_advance(self._s, c, self.h, self.substeps, self.c, self.mats, self.current.ned, self.current.profile)
        self._k += 1
        self.current.step()
        s = self._s.tolist()
        total = sum(s)
        if total - total != 0.0:
            raise SimulationFailure("plant", f"non-finite (diverged) state {s}")
        if not abs(s[4]) < HALF_PI:
            raise SimulationFailure("plant", f"pitch theta = {s[4]:.4f} rad reached +-pi/2 (Euler angles singular)")
        eta, nu = view5(s)
        self._state = PlantState(self._t0 + self._k * self.dt, eta, nu, tuple(s))
        return self._state
