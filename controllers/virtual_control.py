"""Predefined-time virtual control, Eq. (36) corrected (NOTES 2-3).

    alpha = L^-1 [ -Phi + varpi^-2 ( delta s varpi' - Gamma^-1 ( k(xi) + ell xi ) ) ]

(s = |delta| or delta, ``transform.py``), which makes
xi' = Gamma varpi^2 L v_e - k(xi) - ell xi, i.e. V1' of (37).  The paper
prints the varpi' term with the wrong sign and ell Gamma^-1 xi outside the
bracket.  ``limit`` optionally clips alpha to a physical range (a repair,
``docs/diagnosis.md``; infinite in the paper's reading).
"""

from __future__ import annotations

from auv_mujoco.jit import compiled

from .predefined_time import k_term


@compiled
def clip(x, lo, hi):
    """x limited to [lo, hi] (NaN passes through, as the comparisons are false)."""
    return lo if x < lo else (hi if x > hi else x)


@compiled
def virtual_control(kt, delta, bound, bound_rate, xi, gamma, s, L, Phi, ell, limit):
    alpha = (-Phi + (delta * s * bound_rate - (k_term(kt, xi) + ell * xi) / gamma) / (bound * bound)) / L
    return clip(alpha, -limit, limit)


@compiled
def pitch_guard(alpha_q, theta, limit, gain):
    """Keep the pitch-rate command inside [-g (limit + theta), g (limit - theta)].

    Assumption 4 takes |theta| < pi/2 for granted; a start with the target
    behind and below (L_q = cos(phi_e) < 0) can pitch the vehicle through
    it (docs/diagnosis.md).  Since theta' = q (4), this bounds theta by
    +-limit once q follows alpha_q.
    """
    return clip(alpha_q, -gain * (limit + theta), gain * (limit - theta))
