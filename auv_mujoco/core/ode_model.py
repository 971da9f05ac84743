"""The analytic plant's model of the paper's vehicle, below both of its plants (``ode``: RK4 in calm water;
``paper_current``: in a current): what the compiled plant reads from the scenario (:class:`PlantKernel`),
the state rate of Eq. (5) or of the roll-constrained model (:func:`rhs`) and the state check with its
codes.  ``plants.ode`` re-exports every name (their documented home); they live here so that
``paper_current`` needs nothing from ``ode``, whose :class:`~auv_mujoco.components.plants.ode.AnalyticPlant` builds it.
"""

from __future__ import annotations

from typing import NamedTuple

from .disturbance import MODELS as DISTURBANCE_MODELS
from .jit import compiled
from .vehicle import kinematics, paper_model, roll_constrained_dynamics

PAPER_5DOF, ROLL_CONSTRAINED = 0, 1
MODELS = {"paper-5dof": PAPER_5DOF, "roll-constrained": ROLL_CONSTRAINED}
HALF_PI = 1.5707963267948966
OK, DIVERGED, PITCH_LIMIT = 0, 1, 2


class PlantKernel(NamedTuple):
    """What the compiled plant reads from the scenario."""

    model: int  # PAPER_5DOF or ROLL_CONSTRAINED
    m44: float  # roll inertia of the roll-constrained model
    disturbance: int  # disturbance.MODELS
    scale: float  # disturbance.scale
    m: tuple  # nominal m11, m22, m33, m55, m66 (Table 2)
    d: tuple  # nominal d11, d22, d33, d55, d66
    restoring: float  # rho g Delta GM_L
    dt: float
    substeps: int


def plant_kernel(scenario) -> PlantKernel:
    sim = scenario.simulation
    return PlantKernel(
        MODELS[scenario.vehicle_model],
        float(scenario.plant.m44),
        DISTURBANCE_MODELS[scenario.disturbance.model],
        float(scenario.disturbance.scale),
        tuple(scenario.vehicle.m),
        tuple(scenario.vehicle.d),
        float(scenario.vehicle.restoring),
        float(sim.dt),
        int(sim.substeps),
    )


@compiled
def rhs(pp, s, tau, omega, m, d, G):
    """State rate (eta', nu') of the plant model for the stage's omega."""
    if pp.model == PAPER_5DOF:
        return paper_model(s, tau, omega, m, d, G)
    x, y, z, theta, psi, u, v, w, q, r = s
    return kinematics(theta, psi, u, v, w, q, r) + roll_constrained_dynamics(
        theta, u, v, w, q, r, tau, omega, m, d, G, pp.m44
    )


@compiled
def state_check(s):
    """OK, DIVERGED (a non-finite entry, or a sum past 1e308) or PITCH_LIMIT (|theta| >= pi/2, Assumption 4)."""
    total = s[0] + s[1] + s[2] + s[3] + s[4] + s[5] + s[6] + s[7] + s[8] + s[9]
    if total - total != 0.0:
        return DIVERGED
    if not abs(s[3]) < HALF_PI:
        return PITCH_LIMIT
    return OK


def failure_reason(code, s) -> str:
    """The message of a plant failure code for the state ``s`` it was found in."""
    if code == DIVERGED:
        return f"non-finite (diverged) state {tuple(s)}"
    return f"pitch theta = {s[3]:.4f} rad reached +-pi/2 (Assumption 4)"
