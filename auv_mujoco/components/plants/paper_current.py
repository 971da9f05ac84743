"""The paper's vehicle in an ocean current (``[current]``), on the analytic plant.

The hull's forces act on the water-relative velocity: nu_r = nu - nu_c with
nu_c = R^T v_c(z), R = R_z(psi) R_y(theta), and nu' = nu_c' + f(nu_r), f
the vehicle model's rate (``plants.ode.rhs``: Eq. (5) or the
roll-constrained model) and nu_c' = nu_c x omega + R^T v_c'(z) z', omega =
(-r tan(theta), q, r) the body's angular velocity at that attitude.  The
current (``auv_mujoco.components.current``) is held over each sampling period.  RK4 as
in ``plants.ode``, driven from Python (the compiled loop has no current on the
paper vehicle yet: ``AnalyticPlant.compiled_loop`` says so).
"""

from __future__ import annotations

import math

from ...base.errors import SimulationFailure
from ...core.disturbance import disturbance
from ...core.ode_model import OK, failure_reason, plant_kernel, rhs, state_check
from ...core.vehicle import effective_parameters
from ..current import CurrentProcess
from .base import Plant, PlantState


def rate_in_current(pp, current, s, tau, omega, m, d, G):
    """State rate of the paper vehicle with the hull seeing nu - nu_c."""
    x, y, z, theta, psi, u, v, w, q, r = s
    f, df = current.factor(z)
    cn, ce, cd = current.ned.tolist()
    ct, st, cp, sp = math.cos(theta), math.sin(theta), math.cos(psi), math.sin(psi)
    a = cp * cn + sp * ce
    bu, bv, bw = ct * a - st * cd, -sp * cn + cp * ce, st * a + ct * cd  # R^T v_c at factor 1
    uc, vc, wc = f * bu, f * bv, f * bw
    k = rhs(pp, (x, y, z, theta, psi, u - uc, v - vc, w - wc, q, r), tau, omega, m, d, G)
    zdot = k[2] + f * cd
    p = -r * st / ct
    return (
        k[0] + f * cn,
        k[1] + f * ce,
        zdot,
        k[3],
        k[4],
        k[5] + vc * r - wc * q + df * zdot * bu,
        k[6] + wc * p - uc * r + df * zdot * bv,
        k[7] + uc * q - vc * p + df * zdot * bw,
        k[8],
        k[9],
    )


class PaperCurrentPlant(Plant):
    """The paper's vehicle in a current behind the :class:`Plant` interface."""

    def __init__(self, scenario):
        self.kernel = plant_kernel(scenario)
        self.dt = scenario.simulation.dt
        self.phase = float(scenario.disturbance.phase)
        self.current = CurrentProcess(scenario.current, self.dt, scenario.simulation.seed)
        self._t0 = 0.0
        self._k = 0
        self._s: tuple = ()

    def reset(self, eta, nu, t=0.0):
        self._t0 = float(t)
        self._k = 0
        self._s = tuple(float(x) for x in eta) + tuple(float(x) for x in nu)
        self.current.reset()
        return self.state

    @property
    def state(self):
        s = self._s
        return PlantState(self._t0 + self._k * self.dt, s[:5], s[5:])

    def advance(self, tau, delta):
        pp = self.kernel
        tau = tuple(float(x) for x in tau)
        m, d, G = effective_parameters(pp.m, pp.d, pp.restoring, tuple(float(x) for x in delta))
        t = self._t0 + self._k * self.dt
        h = self.dt / pp.substeps
        s = self._s
        for _ in range(pp.substeps):
            h2 = 0.5 * h
            om0 = disturbance(pp.disturbance, t, pp.scale, self.phase)
            om1 = disturbance(pp.disturbance, t + h2, pp.scale, self.phase)
            om2 = disturbance(pp.disturbance, t + h, pp.scale, self.phase)
            k1 = rate_in_current(pp, self.current, s, tau, om0, m, d, G)
            k2 = rate_in_current(pp, self.current, tuple(a + h2 * b for a, b in zip(s, k1)), tau, om1, m, d, G)
            k3 = rate_in_current(pp, self.current, tuple(a + h2 * b for a, b in zip(s, k2)), tau, om1, m, d, G)
            k4 = rate_in_current(pp, self.current, tuple(a + h * b for a, b in zip(s, k3)), tau, om2, m, d, G)
            s = tuple(a + h / 6.0 * (b1 + 2.0 * (b2 + b3) + b4) for a, b1, b2, b3, b4 in zip(s, k1, k2, k3, k4))
            t += h
        code = state_check(s)
        if code != OK:
            raise SimulationFailure("plant", failure_reason(code, s))
        self._k += 1
        self._s = s
        self.current.step()
        return self.state
