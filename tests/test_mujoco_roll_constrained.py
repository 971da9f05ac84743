"""roll_constrained_dynamics against Lagrange's equations derived here by sympy.

Independent of the hand derivation in docs/roll-constrained.md: the
generalized coordinates (x, y, z, psi, theta), the body velocities
nu = (R^T p', -psi' sin(theta), theta', psi' cos(theta)), the kinetic energy
T = nu^T diag(m11, m22, m33, m44, m55, m66) nu / 2 and the generalized
forces J^T (body wrench) give M(q) q'' = Q - (d/dt dT/dq' - dT/dq)|_{q''=0};
nu' follows by the chain rule.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy  # a test extra: the independent symbolic derivation

from auv_mujoco.core.vehicle import paper_model, roll_constrained_dynamics

M = (25.0, 17.5, 30.0, 22.5, 15.0)
D = (30.0, 30.0, 30.0, 20.0, 20.0)
M44 = 5.0
G = 5.0


@pytest.fixture(scope="module")
def lagrange():
    psi, th = sympy.symbols("psi theta")
    qd = sympy.symbols("xd yd zd psid thd")
    m1, m2, m3, m4, m5, m6 = sympy.symbols("m1:7")
    cp, sp, ct, st = sympy.cos(psi), sympy.sin(psi), sympy.cos(th), sympy.sin(th)
    R = sympy.Matrix([[cp * ct, -sp, cp * st], [sp * ct, cp, sp * st], [-st, 0, ct]])
    nu1 = R.T * sympy.Matrix(qd[:3])
    nu = list(nu1) + [-qd[3] * st, qd[4], qd[3] * ct]
    T = sympy.Rational(1, 2) * sum(mi * vi**2 for mi, vi in zip((m1, m2, m3, m4, m5, m6), nu))
    q = (None, None, None, psi, th)
    dT_dqd = [sympy.diff(T, v) for v in qd]
    mass = sympy.Matrix(5, 5, lambda i, j: sympy.diff(dT_dqd[i], qd[j]))
    # d/dt dT/dq' with q'' = 0, minus dT/dq (x, y, z do not appear in T)
    bias = sympy.Matrix(
        [
            sum(sympy.diff(dT_dqd[i], q[j]) * qd[j] for j in (3, 4)) - (sympy.diff(T, q[i]) if q[i] is not None else 0)
            for i in range(5)
        ]
    )
    args = (psi, th) + qd + (m1, m2, m3, m4, m5, m6)
    return sympy.lambdify(args, mass, "numpy"), sympy.lambdify(args, bias, "numpy")


def _reference(lagrange, psi, th, nu, tau, omega):
    mass_f, bias_f = lagrange
    u, v, w, q, r = nu
    cp, sp, ct, st = math.cos(psi), math.sin(psi), math.cos(th), math.sin(th)
    R = np.array([[cp * ct, -sp, cp * st], [sp * ct, cp, sp * st], [-st, 0, ct]])
    qd = tuple(R @ (u, v, w)) + (r / ct, q)
    masses = M[:3] + (M44,) + M[3:]
    # body wrench: forces (tau_u, 0, 0) + omega - D nu; roll 0; pitch with restoring
    F = (tau[0] + omega[0] - D[0] * u, omega[1] - D[1] * v, omega[2] - D[2] * w)
    K, Mq, N = 0.0, tau[1] + omega[3] - D[3] * q - G * st, tau[2] + omega[4] - D[4] * r
    Q = np.concatenate([R @ F, [-st * K + ct * N, Mq]])
    qdd = np.linalg.solve(
        np.array(mass_f(psi, th, *qd, *masses), float), Q - np.array(bias_f(psi, th, *qd, *masses), float).ravel()
    )
    # nu' by the chain rule: nu1 = R^T p', q = theta', r = psi' cos(theta)
    psid, thd = qd[3], qd[4]
    dR = (
        np.array([[-sp * ct, -cp, -sp * st], [cp * ct, -sp, cp * st], [0, 0, 0]]) * psid
        + np.array([[-cp * st, 0, cp * ct], [-sp * st, 0, sp * ct], [-ct, 0, -st]]) * thd
    )
    nu1_dot = R.T @ qdd[:3] + dR.T @ np.array(qd[:3])
    return tuple(nu1_dot) + (qdd[4], qdd[3] * ct - psid * st * thd)


def test_matches_lagrange_equations(lagrange):
    rng = np.random.default_rng(4)
    for _ in range(20):
        psi, th = rng.uniform(-3, 3), rng.uniform(-1.3, 1.3)
        nu = tuple(rng.uniform(-2, 2, 5))
        tau = tuple(rng.uniform(-50, 50, 3))
        omega = tuple(rng.uniform(-3, 3, 5))
        got = roll_constrained_dynamics(th, *nu, tau, omega, M, D, G, M44)
        want = _reference(lagrange, psi, th, nu, tau, omega)
        # two exact formulas; 1e-9 relative is round-off with 1/cos(theta) up to ~4
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9)


def _eq5(theta, u, v, w, q, r, tau, omega, m, d, G):
    """nu' of Eq. (5) as printed in the paper, written out here (no code of the package)."""
    m11, m22, m33, m55, m66 = m
    d11, d22, d33, d55, d66 = d
    return (
        (tau[0] + omega[0] + m22 * v * r - m33 * w * q - d11 * u) / m11,
        (omega[1] - m11 * u * r - d22 * v) / m22,
        (omega[2] + m11 * u * q - d33 * w) / m33,
        (tau[1] + omega[3] - G * math.sin(theta) - d55 * q + (m33 - m11) * u * w) / m55,
        (tau[2] + omega[4] - d66 * r + (m11 - m22) * u * v) / m66,
    )


def test_paper_model_dynamics_is_eq_5():
    """The last five rates of vehicle.paper_model (the analytic plant's) are Eq. (5) at any state."""
    rng = np.random.default_rng(6)
    for _ in range(20):
        th, psi = rng.uniform(-1.3, 1.3), rng.uniform(-3, 3)
        nu = tuple(rng.uniform(-2, 2, 5))
        tau, omega = tuple(rng.uniform(-50, 50, 3)), tuple(rng.uniform(-3, 3, 5))
        got = paper_model((1.0, -2.0, 3.0, th, psi) + nu, tau, omega, M, D, G)[5:]
        np.testing.assert_allclose(got, _eq5(th, *nu, tau, omega, M, D, G), rtol=1e-13, atol=1e-13)


def test_reduces_to_eq_5_without_roll_rate():
    """theta = 0 (horizontal plane), or r = v = 0 with no yaw moment (the vertical plane, which it keeps),
    makes p = -r tan(theta) = 0 and removes the roll line's (m33 - m22) v w moment that the constraint
    passes to yaw: Eq. (5) exactly.  (With theta != 0 a yaw moment meets the inertia
    m66 cos^2 + m44 sin^2 instead of m66: that is a 3-D effect.)"""
    rng = np.random.default_rng(5)
    for th, zero_r in ((0.0, False), (0.7, True)):
        nu = list(rng.uniform(-2, 2, 5))
        if zero_r:
            nu[1] = nu[4] = 0.0
        tau, omega = list(rng.uniform(-50, 50, 3)), list(rng.uniform(-3, 3, 5))
        if zero_r:
            tau[2] = omega[4] = 0.0
        args = (tuple(tau), tuple(omega), M, D, G)
        a = roll_constrained_dynamics(th, *nu, *args, M44)
        b = _eq5(th, *nu, *args)
        np.testing.assert_allclose(a, b, rtol=1e-13, atol=1e-13)
