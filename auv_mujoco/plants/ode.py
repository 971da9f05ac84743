"""The analytic plant: Eqs (4)-(5) integrated by fixed-step RK4.

Over each sampling period the applied torques and Delta are held (ZOH);
the disturbance omega(t) is evaluated at each RK4 stage's time.  The period
is split into ``simulation.substeps`` RK4 steps.  ``solve_ivp`` serves as
the accuracy reference in the tests (``tests/test_plant.py``).
"""

from __future__ import annotations

from ..disturbance import DISTURBANCES
from ..errors import SimulationFailure
from ..vehicle import effective_parameters, kinematics, paper_dynamics
from ..xp import SCALAR
from .base import Plant, PlantState


def make_rhs(xp, scenario):
    """f(t, state, tau, m, d, G) -> state' for the scenario's vehicle model."""
    disturbance = DISTURBANCES[scenario.disturbance.model]
    scale = scenario.disturbance.scale
    phase = scenario.disturbance.phase
    model = scenario.plant.model
    if model == "roll-constrained":
        from ..vehicle import roll_constrained_dynamics

        m44 = scenario.plant.m44

        def dynamics(theta, u, v, w, q, r, tau, omega, m, d, G):
            return roll_constrained_dynamics(xp, theta, u, v, w, q, r, tau, omega, m, d, G, m44)
    else:
        def dynamics(theta, u, v, w, q, r, tau, omega, m, d, G):
            return paper_dynamics(xp, theta, u, v, w, q, r, tau, omega, m, d, G)

    # RK4's two mid-point stages, and one step's end and the next one's start,
    # share a time: a one-entry cache halves the disturbance evaluations.
    cache = [None, None]

    def rhs(t, s, tau, m, d, G):
        x, y, z, theta, psi, u, v, w, q, r = s
        if cache[0] is t or cache[0] == t:
            omega = cache[1]
        else:
            omega = disturbance(xp, t, scale, phase)
            cache[0], cache[1] = t, omega
        return kinematics(xp, theta, psi, u, v, w, q, r) + dynamics(theta, u, v, w, q, r, tau, omega, m, d, G)

    return rhs


def rk4_step(rhs, t, s, h, tau, m, d, G):
    k1 = rhs(t, s, tau, m, d, G)
    h2 = 0.5 * h
    s2 = tuple(a + h2 * b for a, b in zip(s, k1))
    k2 = rhs(t + h2, s2, tau, m, d, G)
    s3 = tuple(a + h2 * b for a, b in zip(s, k2))
    k3 = rhs(t + h2, s3, tau, m, d, G)
    s4 = tuple(a + h * b for a, b in zip(s, k3))
    k4 = rhs(t + h, s4, tau, m, d, G)
    h6 = h / 6.0
    return tuple(a + h6 * (b1 + 2.0 * (b2 + b3) + b4) for a, b1, b2, b3, b4 in zip(s, k1, k2, k3, k4))


class AnalyticPlant(Plant):
    """Eqs (4)-(5) with model uncertainty, disturbance and ZOH inputs."""

    def __init__(self, scenario, xp=SCALAR):
        self.xp = xp
        self.dt = scenario.simulation.dt
        self.substeps = scenario.simulation.substeps
        self.h = self.dt / self.substeps
        self.m = scenario.vehicle.m
        self.d = scenario.vehicle.d
        self.restoring = scenario.vehicle.restoring
        self.rhs = make_rhs(xp, scenario)
        self._t = 0.0
        self._s = None
        self._k = 0

    def reset(self, eta, nu, t=0.0):
        self._t0 = t
        self._k = 0
        self._t = t
        self._s = tuple(eta) + tuple(nu)
        return self.state

    @property
    def state(self):
        s = self._s
        return PlantState(self._t, s[:5], s[5:])

    def advance(self, tau, delta):
        m, d, G = effective_parameters(self.m, self.d, self.restoring, delta)
        s = self._s
        t = self._t
        h = self.h
        for _ in range(self.substeps):
            s = rk4_step(self.rhs, t, s, h, tau, m, d, G)
            t = t + h
        self._k += 1
        # Time from the sample count, not accumulated: no drift over 40000 steps.
        self._t = self._t0 + self._k * self.dt
        if self.xp is SCALAR:
            for value in s:
                if value - value != 0.0:  # inf or nan, cheaper than math.isfinite per entry
                    raise SimulationFailure("plant", f"non-finite state {s}")
            if not abs(s[3]) < 1.5707963267948966:
                raise SimulationFailure("plant", f"pitch theta = {s[3]:.4f} rad reached +-pi/2 (Assumption 4)")
        self._s = s
        return self.state
