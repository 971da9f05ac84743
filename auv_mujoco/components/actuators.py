"""Actuators between the controller and the plant (Fig. 2's saturation block, extended).

The paper's vehicle takes (tau_u, tau_q, tau_r) directly, clipped to
``actuators.limits`` (Eq. 6, in ``simulation.control_sample``).  REMUS 100
has a propeller, a rudder and stern planes: :class:`RemusAllocation` maps the
held (tau_u, tau_q, tau_r) to (delta_r, delta_s, n) by inverting the thrust
and fin maps at the measured speed (``vehicles.remus100.allocate``); a
command at its physical limit marks that channel saturated, which feeds the
controller's judgment mechanism at the next sample, as Eq. (6) does.
"""

from __future__ import annotations

from .vehicles.remus100 import allocate, build_model, rotation_zyx


class RemusAllocation:
    """``__call__(tau, nu_measured, full_state) -> (cmd, delivered, saturated)``.

    With ``actuators.allocation_speed = "water"`` and the plant's ``current``, the maps are inverted at
    nu - nu_c (the true current rotated into the body frame), else at the measured nu."""

    def __init__(self, scenario, current=None):
        self.c = build_model(scenario.remus100, scenario.actuators).c
        self.U_floor = scenario.actuators.allocation_min_speed
        self.current = current if scenario.actuators.allocation_speed == "water" else None

    def __call__(self, tau, nu, full=None):
        u, v, w = nu[0], nu[1], nu[2]
        if self.current is not None and full:
            R = rotation_zyx(full[3], full[4], full[5])
            f, _ = self.current.factor(full[2])
            c = f * (R.T @ self.current.ned)
            u, v, w = u - c[0], v - c[1], w - c[2]
        d_r, d_s, n, s_u, s_q, s_r, X, M, N = allocate(self.c, tau[0], tau[1], tau[2], u, v, w, self.U_floor)
        return (d_r, d_s, n), (X, M, N), (bool(s_u), bool(s_q), bool(s_r))


class TorqueLag:
    """The paper vehicle's lagged actuators: tau_a,k+1 = tau_a,k + (1 - exp(-dt / T)) (tau_k - tau_a,k),
    the exact first-order lag of a held input, sampled (the plant holds tau_a over the period)."""

    def __init__(self, scenario):
        import math

        T = scenario.actuators.torque_time_constant
        self.gain = 1.0 - math.exp(-scenario.simulation.dt / T)
        self.state = (0.0, 0.0, 0.0)

    def __call__(self, tau):
        g = self.gain
        self.state = tuple(a + g * (b - a) for a, b in zip(self.state, tau))
        return self.state
