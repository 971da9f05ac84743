"""The 5-DOF underactuated AUV of Section II: kinematics (4), dynamics (5).

State ``(x, y, z, theta, psi, u, v, w, q, r)``, NED (z is depth, positive
down), roll held at 0 (Remark 1).  Kinematics (4) is J(eta) nu for the ZY
Euler sequence; dynamics (5) is Fossen's model with diagonal M and D, roll
removed and the roll rate p set to 0 (NOTES, "Checked and consistent"):

    m11 u' = tau_u + w_u + m22 v r - m33 w q - d11 u
    m22 v' =         w_v - m11 u r - d22 v
    m33 w' =         w_w + m11 u q - d33 w
    m55 q' = tau_q + w_q - G sin(theta) - d55 q + (m33 - m11) u w
    m66 r' = tau_r + w_r - d66 r + (m11 - m22) u v

with the uncertain parameters m_j(1 + Dm_j), d_j(1 + Dd_j), G(1 + Dg) of
Eq. (8) (``effective_parameters``).  Compiled scalar functions of floats
and tuples (``auv_mujoco.core.jit``).
"""

from __future__ import annotations

import math

from .jit import compiled


@compiled
def effective_parameters(m, d, restoring, delta):
    """(m, d, G) of the uncertain plant, Eq. (8) / NOTES 12; ``delta`` holds
    (Dm_1, Dm_2, Dm_3, Dm_5, Dm_6, Dd_1, Dd_2, Dd_3, Dd_5, Dd_6, Dg)."""
    m_eff = (
        m[0] * (1.0 + delta[0]),
        m[1] * (1.0 + delta[1]),
        m[2] * (1.0 + delta[2]),
        m[3] * (1.0 + delta[3]),
        m[4] * (1.0 + delta[4]),
    )
    d_eff = (
        d[0] * (1.0 + delta[5]),
        d[1] * (1.0 + delta[6]),
        d[2] * (1.0 + delta[7]),
        d[3] * (1.0 + delta[8]),
        d[4] * (1.0 + delta[9]),
    )
    return m_eff, d_eff, restoring * (1.0 + delta[10])


@compiled
def paper_model(s, tau, omega, m, d, G):
    """State rate (eta', nu') of Eqs (4)-(5), in one function (it runs 4 times a step)."""
    x, y, z, theta, psi, u, v, w, q, r = s
    m11, m22, m33, m55, m66 = m
    d11, d22, d33, d55, d66 = d
    ct = math.cos(theta)
    st = math.sin(theta)
    cp = math.cos(psi)
    sp = math.sin(psi)
    return (
        u * cp * ct + w * st * cp - v * sp,  # (4)
        u * sp * ct + w * st * sp + v * cp,
        -u * st + w * ct,
        q,
        r / ct,
        (tau[0] + omega[0] + m22 * v * r - m33 * w * q - d11 * u) / m11,  # (5)
        (omega[1] - m11 * u * r - d22 * v) / m22,
        (omega[2] + m11 * u * q - d33 * w) / m33,
        (tau[1] + omega[3] - G * st - d55 * q + (m33 - m11) * u * w) / m55,
        (tau[2] + omega[4] - d66 * r + (m11 - m22) * u * v) / m66,
    )


@compiled
def kinematics(theta, psi, u, v, w, q, r):
    """eta' = J(eta) nu, Eq. (4) (the first five rates of :func:`paper_model`)."""
    rates = paper_model(
        (0.0, 0.0, 0.0, theta, psi, u, v, w, q, r),
        (0.0, 0.0, 0.0),
        (0.0, 0.0, 0.0, 0.0, 0.0),
        (1.0, 1.0, 1.0, 1.0, 1.0),
        (0.0, 0.0, 0.0, 0.0, 0.0),
        0.0,
    )
    return rates[0], rates[1], rates[2], rates[3], rates[4]


@compiled
def roll_constrained_dynamics(theta, u, v, w, q, r, tau, omega, m, d, G, m44):
    """nu' of Fossen's 6-DOF rigid body (diagonal M, D at the CG) held at roll 0.

    A body whose orientation is R_z(psi) R_y(theta) has the roll rate
    p = -r tan(theta), which Eq. (5) drops.  Lagrange's equations for the
    five coordinates (x, y, z, psi, theta), with the kinetic energy
    T = (m11 u^2 + m22 v^2 + m33 w^2 + m44 p^2 + m55 q^2 + m66 r^2) / 2 of
    the body-frame velocities, are the surge, sway, heave and pitch lines of
    Kirchhoff's equations and the combination cos(theta) (yaw) - sin(theta)
    (roll); the roll line itself is carried by the constraint moment
    (derivation in docs/roll-constrained.md).  There is no roll damping or
    roll disturbance in the paper, so none here.  At theta = 0 (horizontal
    plane), and in the vertical plane (r = v = 0, no yaw moment), this is
    Eq. (5); otherwise the p terms, the roll inertia m44 sin^2(theta) that a
    yaw rate at pitch theta drags along, and the roll line's Munk moment
    (m33 - m22) v w, passed to yaw through the constraint, are what Eq. (5)
    leaves out.
    """
    m11, m22, m33, m55, m66 = m
    d11, d22, d33, d55, d66 = d
    st = math.sin(theta)
    ct = math.cos(theta)
    tt = st / ct
    p = -r * tt
    du = (tau[0] + omega[0] + m22 * v * r - m33 * w * q - d11 * u) / m11
    dv = (omega[1] - m11 * u * r + m33 * w * p - d22 * v) / m22
    dw = (omega[2] + m11 * u * q - m22 * v * p - d33 * w) / m33
    dq = (tau[1] + omega[3] - G * st - d55 * q + (m33 - m11) * u * w + (m66 - m44) * r * p) / m55
    # cos(theta) * yaw line - sin(theta) * roll line, with p' = -r' tan(theta) - r q / cos^2(theta)
    yaw = tau[2] + omega[4] - d66 * r - (m55 - m44) * p * q - (m22 - m11) * u * v
    roll = -(m66 - m55) * q * r - (m33 - m22) * v * w
    dr = (ct * ct * yaw - st * ct * roll - m44 * tt * r * q) / (m66 * ct * ct + m44 * st * st)
    return du, dv, dw, dq, dr
