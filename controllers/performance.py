"""Self-adjusting prescribed performance, Eq. (23), with the judgment mechanism.

    varpi = (s0 + lambda1) / (exp(lambda2 t + lambda3) - 1) + lambda4 rho_inf + W,
    W     = kappa_c1 (exp(kappa_c2 |v_ve|) - 1),   v_ve = v_e if saturated else 0

Readings (NOTES 8-10), each a parameter:

* ``s0``: 1 for the symmetric bound |delta| < varpi (``transform =
  "symmetric"``), sign(delta(0)) as printed for the one-sided reading.
* ``release``: when the actuator leaves saturation, W drops to 0 at once
  (``"instant"``, the literal reading of the judgment mechanism) or decays,
  W <- max(W_target, W e^{-dt/tau}) (``"decay"``).
* ``rate``: varpi' used by the virtual control (36): the exact derivative of
  the transient term only (``"transient"``) or a backward difference of the
  whole varpi over one sample (``"difference"``).
"""

from __future__ import annotations

import math

from auv_mujoco.core.jit import compiled


@compiled
def transient(t, s0, lambda1, lambda2, lambda3):
    """(value, exact time derivative) of the decaying term of (23)."""
    e = math.exp(lambda2 * t + lambda3)
    num = s0 + lambda1
    return num / (e - 1.0), -num * lambda2 * e / ((e - 1.0) * (e - 1.0))


@compiled
def widening(v_ve, kappa1, kappa2):
    """The self-adjusting term kappa_c1 (exp(kappa_c2 |v_ve|) - 1)."""
    return kappa1 * (math.exp(kappa2 * abs(v_ve)) - 1.0)


@compiled
def lambda3_for_initial_bound(delta0_abs, ratio, lambda1, lambda4, rho_inf, s0=1.0):
    """lambda3 such that |varpi(0)| = max(ratio |delta(0)|, 2 lambda4 rho_inf).

    The floor keeps the transient term away from 0 when delta(0) is small.
    ``s0`` is the numerator's sign term of (23): 1 for the symmetric reading;
    sign(delta(0)) for the literal one, whose one-sided bound then starts at
    -max(...) for a negative error, so that (s0 + lambda1) / (e^lambda3 - 1)
    = s0 target - lambda4 rho_inf with e^lambda3 - 1 > 0 either way.
    Used by ``bound_init = "scaled"`` (a repair: Table 3's lambda3 = 0.05
    gives varpi(0) ~ 29 for a 1.7 m error, whose steep decay drives the
    start-up; docs/diagnosis.md).
    """
    target = max(ratio * delta0_abs, 2.0 * lambda4 * rho_inf)
    return math.log1p((s0 + lambda1) / (s0 * target - lambda4 * rho_inf))


@compiled
def margin_widening(w, abs_delta, base, margin):
    """The judgment mechanism generalised: W >= |delta| / m - (transient + floor).

    The paper widens the bound only while the actuator saturates, and only
    saturation is then covered (Section VI says so).  Any other cause that
    lets |delta| approach varpi -- a clipped virtual control, the pitch
    guard, a target behind the vehicle (L_q = cos(phi_e) <= 0), a gust --
    reaches the singular transform just the same (docs/diagnosis.md, modes
    8-9).  Lifting W so that varpi = base + W >= |delta| / m keeps the margin
    |delta| / varpi <= m < 1 at every sample, whatever the cause; with
    ``release = "decay"`` the lifted W then returns as the saturation-driven
    one does.  The transform stays finite: xi <= |delta| / (1 - m).
    ``base`` is the transient term plus lambda4 rho_inf; ``margin`` is m.
    """
    return max(w, abs_delta / margin - base)
