"""Predefined-time first-order filter (dynamic surface control), Eqs (38)-(40).

    kappa alpha_c' + alpha_c = alpha_n,   alpha_n = kappa k(e_c) + alpha,   e_c = alpha - alpha_c

i.e. alpha_c' = e_c / kappa + k(e_c), with alpha_c(0) = alpha(0).  Its
derivative is what the H-infinity law (47) uses in place of alpha' (NOTES
7), so the virtual control is never differentiated.  Advanced by forward
Euler over one sampling period.
"""

from __future__ import annotations

from auv_mujoco.core.jit import compiled

from .predefined_time import k_term


@compiled
def filter_rate(kt, alpha, alpha_c, kappa):
    """alpha_c' of (38)-(39)."""
    e_c = alpha - alpha_c
    return e_c / kappa + k_term(kt, e_c)
