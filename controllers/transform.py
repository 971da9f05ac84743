"""Error transform, Eq. (24), in both readings (NOTES 8), and Gamma of (30).

* symmetric (the usual PPC reading): xi = varpi delta / (varpi - |delta|);
  odd in delta, singular only at |delta| = varpi;
  xi' = Gamma (varpi^2 delta' - delta |delta| varpi'),  Gamma = 1/(varpi - |delta|)^2.
* literal, as printed: xi = varpi delta / (varpi - delta);
  xi' = Gamma (varpi^2 delta' - delta^2 varpi'),  Gamma = 1/(varpi - delta)^2
  (the sign of the varpi' term corrected, NOTES 2).

``margin`` is the denominator; the transform is singular where it reaches
0 (and, for the literal reading, beyond it where it changes sign).
"""

from __future__ import annotations

from auv_mujoco.core.jit import compiled


@compiled
def transform(delta, bound, symmetric):
    """(xi, Gamma, s, margin) where s multiplies delta * varpi' in xi'."""
    s = abs(delta) if symmetric else delta
    margin = bound - s
    return bound * delta / margin, 1.0 / (margin * margin), s, margin


@compiled
def transform_rate(delta, delta_rate, bound, bound_rate, gamma, s):
    """xi' for given delta' and varpi' (the chain rule of (29), corrected)."""
    return gamma * (bound * bound * delta_rate - delta * s * bound_rate)
