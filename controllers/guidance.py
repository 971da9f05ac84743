"""The LOS target point: the reference itself or a lookahead point on its tangent.

The paper aims the LOS at p_h.  With a lookahead distance L(t) > 0 the target is

    p_t  = p_h + L t,                    t = p_h' / |p_h'|
    p_t' = p_h' + L' t + L (I - t t^T) p_h'' / |p_h'|

(the derivative uses p_h'', bounded by Assumption 3).  Regulating rho_e to
rho_d = L then makes (L, 0, 0) mean "on p_h, heading along the path"
(``docs/diagnosis.md``: it keeps rho_e, and with it Phi_q, Phi_r ~ 1/rho_e,
away from 0).  Singular where the reference stops (|p_h'| = 0).
"""

from __future__ import annotations

import math


def lookahead_distance(t, initial, final, tau):
    """L(t) = final + (initial - final) exp(-t / tau) and L'(t).

    A lookahead that shrinks once the LOS errors have settled: the pursuit
    of a point L ahead closes the remaining offset from p_h with time
    constant ~ L / |p_h'| (docs/diagnosis.md), so a long L at start-up
    (robust capture) and a short one later (close tracking) gets both.
    ``tau = inf`` keeps L constant.
    """
    if tau == math.inf or initial == final:
        return initial, 0.0
    e = math.exp(-t / tau)
    return final + (initial - final) * e, -(initial - final) * e / tau


def target_point(xp, reference, lookahead, lookahead_rate=0.0):
    """(p_t, p_t', |p_h'|) for a lookahead distance L and its rate (L = 0: p_h)."""
    p, dp, ddp = reference.p, reference.dp, reference.ddp
    speed = xp.sqrt(dp[0] * dp[0] + dp[1] * dp[1] + dp[2] * dp[2])
    if not hasattr(lookahead, "shape") and lookahead == 0 and lookahead_rate == 0:  # (a batch's L is an array)
        return p, dp, speed
    tx, ty, tz = dp[0] / speed, dp[1] / speed, dp[2] / speed
    along = tx * ddp[0] + ty * ddp[1] + tz * ddp[2]
    g = lookahead / speed
    target = (p[0] + lookahead * tx, p[1] + lookahead * ty, p[2] + lookahead * tz)
    velocity = (dp[0] + lookahead_rate * tx + g * (ddp[0] - along * tx),
                dp[1] + lookahead_rate * ty + g * (ddp[1] - along * ty),
                dp[2] + lookahead_rate * tz + g * (ddp[2] - along * tz))
    return target, velocity, speed


def speed_scheduled_lookahead(xp, base, gain, surge):
    """L = L(t) + k |u_c| (u_c: the filtered surge command alpha_c,u of the previous sample).

    The sway coupling v ~ -m11 u r / d22 puts the point of the hull that
    moves along its heading (the pivot point) m11 u / d22 ahead of the
    centre; for rho_e below it the yaw rate acts on phi_e with the wrong sign
    (docs/diagnosis.md, mode 5).  A lookahead that grows with the speed,
    k >= m11 / d22, keeps the LOS target ahead of the pivot at every speed
    (the orbiting of mode 10 otherwise), so that L(t) itself can shrink to
    a short L_final: the residual of the pursuit, L |t - b|, decays at the
    rate |p_h'| / L.  The scheduled part is quasi-static: its rate is left
    out of L' (and so of p_t' and Phi_u), because k alpha_c' would feed the
    DSC filter's fast rate e_c / kappa_c back into alpha_u with a loop gain
    of about k / kappa_c >> 1.
    """
    return base + gain * xp.abs(surge)
