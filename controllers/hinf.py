"""H-infinity predefined-time control law, Eqs (43), (44), (47).

    tau_a = T^-1 ( alpha_c' - P - Gamma xi varpi^2 L - (lambda_2^2 / 2) v_e
                   - v_e / (2 Upsilon^2) - k(v_e) )

with the nominal drifts (43) (P_r corrected, NOTES 4) and input gains (44):

    P_u = (m22/m11) v r - (m33/m11) q w - (d11/m11) u
    P_q = ((m33 - m11)/m55) u w - (d55/m55) q - G sin(theta) / m55
    P_r = ((m11 - m22)/m66) u v - (d66/m66) r
    T_u = 1/m11,  T_q = 1/m55,  T_r = 1/m66

The -lambda_2^2/2 v_e - v_e/(2 Upsilon^2) terms make the L2 gain from the
lumped disturbance f to Z = [lambda_1 xi, lambda_2 v_e] at most Upsilon.
"""

from __future__ import annotations

import math

from auv_mujoco.core.jit import compiled

from .predefined_time import k_term


@compiled
def drift(theta, nu, m, d, restoring):
    """(P_u, P_q, P_r) of (43) from the nominal model."""
    u, v, w, q, r = nu
    m11, m22, m33, m55, m66 = m
    p_u = (m22 * v * r - m33 * q * w - d[0] * u) / m11
    p_q = ((m33 - m11) * u * w - d[3] * q - restoring * math.sin(theta)) / m55
    p_r = ((m11 - m22) * u * v - d[4] * r) / m66
    return p_u, p_q, p_r


def input_inverse(m):
    """(T_u^-1, T_q^-1, T_r^-1) of (44)."""
    return m[0], m[3], m[4]


@compiled
def hinf_law(kt, t_inverse, alpha_c_rate, p, gamma, xi, bound, L, v_e, lambda_z2, upsilon):
    return t_inverse * (
        alpha_c_rate
        - p
        - gamma * xi * bound * bound * L
        - (0.5 * lambda_z2 * lambda_z2 + 0.5 / (upsilon * upsilon)) * v_e
        - k_term(kt, v_e)
    )
