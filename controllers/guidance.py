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
from typing import NamedTuple

from auv_mujoco.core.jit import compiled


class AlongTrack(NamedTuple):
    """The parameters of :func:`along_track_point` (``[controller.guidance]``; the defaults: each part off)."""

    cap: float = math.inf  # how far (m) ahead of p_h the aim point goes (inf: pure path following)
    slope_cot: float = 0.0  # c = cot(chi_max) of the slope lengthening (0: off)
    capture_min: float = 0.0  # L_min (m) of the capture lookahead (0: off)
    cap_inner: float = 0.0  # [inner, outer] (m) of the cap's cross-track ramp
    cap_outer: float = -1.0  # (< 0: off)
    slope_knee: float = math.inf  # |h| (m) beyond which the lengthening grows with slope_cot_far (inf: off)
    slope_cot_far: float = 0.0
    approach_curvature: float = 0.0  # kappa (1/m) of the braking-curve lookahead (0: off)
    approach_curvature_min: float = 0.002  # the least k (1/m) it assumes (> 0: L_eff finite)


@compiled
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


@compiled
def target_point(reference, lookahead, lookahead_rate=0.0):
    """(p_t, p_t', |p_h'|) for a lookahead distance L and its rate (L = 0: p_h)."""
    p, dp, ddp = reference.p, reference.dp, reference.ddp
    speed = math.sqrt(dp[0] * dp[0] + dp[1] * dp[1] + dp[2] * dp[2])
    if lookahead == 0 and lookahead_rate == 0:
        return p, dp, speed
    tx, ty, tz = dp[0] / speed, dp[1] / speed, dp[2] / speed
    along = tx * ddp[0] + ty * ddp[1] + tz * ddp[2]
    g = lookahead / speed
    target = (p[0] + lookahead * tx, p[1] + lookahead * ty, p[2] + lookahead * tz)
    velocity = (
        dp[0] + lookahead_rate * tx + g * (ddp[0] - along * tx),
        dp[1] + lookahead_rate * ty + g * (ddp[1] - along * ty),
        dp[2] + lookahead_rate * tz + g * (ddp[2] - along * tz),
    )
    return target, velocity, speed


@compiled
def speed_scheduled_lookahead(base, gain, surge):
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
    return base + gain * abs(surge)


@compiled
def capture_lookahead(pivot, pivot_rate, cross2, cross_cross_rate, minimum):
    """L^2 = L_min^2 + (P^2 - L_min^2) exp(-|e_perp|^2 / P^2) and its rate L'.

    P is the pivot-safe lookahead (L(t) + k |u_c|, :func:`speed_scheduled_lookahead`).
    What the pivot point asks for is a LOS range rho_e = sqrt(L^2 + |e_perp|^2)
    >= P, not a lookahead L >= P: far from the path |e_perp| alone keeps the
    target ahead of the pivot.  Since exp(-x^2) >= 1 - x^2,

        rho_e^2 = L^2 + |e_perp|^2 >= P^2 + L_min^2 |e_perp|^2 / P^2 >= P^2

    at every offset (for P < L_min, L >= P anyway), while L falls to L_min far
    from the path: the LOS then meets the path at nearly 90 degrees and the
    vehicle closes the cross-track error at its full speed, instead of at the
    along-track law's |p_h'| tan(chi) with chi = atan(|e_perp| / P)
    self-limited by its own speed (docs/diagnosis.md, mode 12).  On the path
    L = P (the lookahead without it).  Smooth in |e_perp|, unlike the
    enclosure circle sqrt(P^2 - |e_perp|^2) whose slope is unbounded where
    the circle touches the path.  With ``cross2`` = |e_perp|^2 and
    ``cross_cross_rate`` = e_perp . e_perp', g = exp(-|e_perp|^2 / P^2),

        L L' = g (P P' + (1 - L_min^2 / P^2) (|e_perp|^2 P' / P - e_perp . e_perp')).
    """
    if pivot <= 0.0:  # no pivot-safe lookahead to keep (P = 0): the shortest one, L_min
        return minimum, 0.0
    p2 = pivot * pivot
    g = math.exp(-cross2 / p2)
    share = 1.0 - minimum * minimum / p2
    L = math.sqrt(minimum * minimum + (p2 - minimum * minimum) * g)
    rate = g * (pivot * pivot_rate + share * (cross2 * pivot_rate / pivot - cross_cross_rate)) / L
    return L, rate


@compiled
def braking_lookahead(lookahead, lookahead_rate, qx, qy, qx_rate, qy_rate, kx, ky, curvature, least):
    """L_eff = max(L, x / sqrt(2 k x - k^2 L^2)) and its rate: the LOS's approach to the path on a braking curve.

    x = |e_perp,h| is the horizontal cross-track distance, (kx, ky) the path's
    horizontal curvature vector dt/ds (towards the centre of its turn), and
    k = kappa - (e_perp,h . (kx, ky)) / x the curvature the vehicle has left
    to turn back with on its side of the path: a vehicle outside the turn
    eases the turn (kappa + |kappa_path|), one inside it tightens it (only
    kappa - |kappa_path|); k is kept >= ``least`` > 0 so that L_eff stays finite.
    The LOS meets the path at tan(chi) = x / L_eff: x / L within k L^2 of the
    path (the LOS unchanged), sqrt(2 k x - k^2 L^2) beyond, the course of a
    vehicle that turns back onto the path at curvature k relative to it and
    arrives along it (the switching curve of the time-optimal capture of a
    double integrator, e'' = k V^2: the approach rate V sin(chi) it can still
    brake from x), matched to the LOS with value and slope at x = k L^2
    (L_eff is C^1 there).  A lookahead shrinking in time approaches at
    tan(chi) = x / L(t): too steep while L is short (the overshoot), too
    shallow while it is long (the slow tail); the braking curve approaches as
    fast as the turn back allows at every x (docs/remus100.md).  With
    S = sqrt(2 k x - k^2 L^2), k taken as quasi-static,

        L_eff' = k (x - k L^2) x' / S^3 + k^2 x L L' / S^3,   x' = e_perp,h . e_perp,h' / x.
    """
    x2 = qx * qx + qy * qy
    if x2 == 0.0:
        return lookahead, lookahead_rate
    x = math.sqrt(x2)
    k = max(curvature - (qx * kx + qy * ky) / x, least)
    if x <= k * lookahead * lookahead:
        return lookahead, lookahead_rate
    s2 = 2.0 * k * x - k * k * lookahead * lookahead
    s3 = s2 * math.sqrt(s2)
    x_rate = (qx * qx_rate + qy * qy_rate) / x
    rate = (k * (x - k * lookahead * lookahead) * x_rate + k * k * x * lookahead * lookahead_rate) / s3
    return x / math.sqrt(s2), rate


@compiled
def sideslip_aim(eta, nu, target, target_velocity, gain, limit):
    """(p_t, p_t'): the LOS target turned about the vehicle by -k beta, beta = atan2(v, u) (sideslip compensation).

    The LOS errors (10)-(16) steer the nose (the heading psi) at p_t, but the
    vehicle moves along its course psi + beta: a vehicle that slips sideways
    in a turn (v = -m11 u r / d22 of the nominal model, or the drift of a
    current in the measured ground velocity) settles with its nose on the LOS
    and its course off it, a cross-track offset of about L tan(beta) from the
    path (docs/remus100.md: 0.26 m for REMUS 100 at L = 2.5 m, beta = 0.09
    rad).  Turning the target by -k beta in the horizontal plane about the
    vehicle's position p,

        p_t,xy  <- p_xy  + R(-k beta) (p_t,xy  - p_xy)
        p_t',xy <- p'_xy + R(-k beta) (p_t',xy - p'_xy),   p' = R nu_lin (Eq. 4)

    puts the course on the LOS instead (k = 1), the sideslip compensation of
    LOS guidance (Fossen, Handbook of Marine Craft Hydrodynamics and Motion
    Control, 2nd ed. 2021, Section 12.4: psi_d = chi_d - beta).  beta is the
    measured one, taken as quasi-static (its rate is left out of p_t', which
    would need v'), and clipped to +-``limit``; u <= 0 counts as u = 0, so a
    vehicle that is not moving forward gets beta = +-limit by the sign of v
    (the compensation is meant for vehicles under way).  The range rho_e is
    unchanged.  ``gain`` = 0 returns the target as it is (off).
    """
    if gain == 0.0:
        return target, target_velocity
    x, y, z, theta, psi = eta
    u, v, w = nu[0], nu[1], nu[2]
    beta = min(max(math.atan2(v, max(u, 0.0)), -limit), limit)
    c, s = math.cos(gain * beta), math.sin(gain * beta)
    ct, st, cp, sp = math.cos(theta), math.sin(theta), math.cos(psi), math.sin(psi)
    px = u * cp * ct - v * sp + w * cp * st
    py = u * sp * ct + v * cp + w * sp * st
    dx, dy = target[0] - x, target[1] - y
    vx, vy = target_velocity[0] - px, target_velocity[1] - py
    # R(-a) (dx, dy) in NED's (north, east): the bearing atan2(dy, dx) decreases by a
    return (
        (x + c * dx + s * dy, y - s * dx + c * dy, target[2]),
        (px + c * vx + s * vy, py - s * vx + c * vy, target_velocity[2]),
    )


@compiled
def reverse_mirror(surge, band):
    """c = clip(1 + 2 u / band, -1, 1) for u < 0, else 1: the cross-track sense of the aim (``along_track_point``).

    Moving forwards (u >= 0) the along-track LOS is unchanged (c = 1); backing
    up faster than ``band`` it is mirrored (c = -1), so that the tail, not
    the nose, closes on the path; at u = -band / 2 the nose aims along the
    tangent (c = 0), where the cross-track error does not change.
    """
    if surge >= 0.0:
        return 1.0
    return max(-1.0, 1.0 + 2.0 * surge / band)


@compiled
def reference_speed(reference):
    """|p_h'|."""
    dp = reference.dp
    return math.sqrt(dp[0] * dp[0] + dp[1] * dp[1] + dp[2] * dp[2])


@compiled
def reference_lead(reference, target):
    """(|p_h'|, a): the reference's speed and how far ``target`` lies ahead of p_h along t = p_h' / |p_h'|."""
    p, dp = reference.p, reference.dp
    speed = reference_speed(reference)
    lead = ((target[0] - p[0]) * dp[0] + (target[1] - p[1]) * dp[1] + (target[2] - p[2]) * dp[2]) / speed
    return speed, lead


@compiled
def cross_track_ramp(cross, inner, outer):
    """clip((outer - |e_perp|) / (outer - inner), 0, 1): 1 within ``inner`` of the path, 0 beyond ``outer``."""
    return min(max((outer - cross) / (outer - inner), 0.0), 1.0)


@compiled
def cross_track_cap(cap, cross, cross_cross_rate, inner, outer):
    """cap :func:`cross_track_ramp` and its rate (``along_track_point``)."""
    ramp = cross_track_ramp(cross, inner, outer)
    if 0.0 < ramp < 1.0:
        return cap * ramp, -cap * cross_cross_rate / (cross * (outer - inner))
    return cap * ramp, 0.0


@compiled
def along_track_point(reference, eta, nu, lookahead, lookahead_rate, aim, mirror=1.0):
    """The LOS target of path-following guidance and the along-track error that surge regulates.

    ``aim`` (:class:`AlongTrack`) holds the parameters named below (cap, slope_cot, ...);
    ``mirror`` is the cross-track sense of the aim, which changes with the measured surge.

    With t = p_h' / |p_h'| and the vehicle's position error e = p - p_h,

        s    = e . t                       (along-track error: > 0 ahead of p_h)
        p_t  = p_h + (min(s, cap) + L) t   (L ahead of the vehicle's projection on the tangent)
        p_t' = p_h' + (s' + L') t + (min(s, cap) + L) t',   t' = (I - t t^T) p_h'' / |p_h'|
        s'   = (R nu_lin - p_h') . t + e . t' = u L_s + Phi_s
        L_s  = t . R e_1,   Phi_s = v t . R e_2 + w t . R e_3 - |p_h'| + e . t'

    (s' = 0 in p_t' where s > cap).  The pitch and yaw channels aim at p_t:
    p_t - p = L t - e_perp for s <= cap, so rho_e = sqrt(L^2 + |e_perp|^2) >= L
    never reaches 0, and theta_e = phi_e = 0 means heading along the tangent
    towards it: the cross-track error e_perp decays at the rate u / L (u the
    vehicle's speed, which may exceed |p_h'| while it catches up), not at
    |p_h'| / L as in the pursuit of p_h + L t.  Surge regulates s to 0
    (delta_u = s, input gain L_s, drift Phi_s), so that (s, theta_e, phi_e) =
    0 means p = p_h heading along the path.  ``cap`` limits how far ahead of
    p_h the aim point goes: a vehicle ahead of p_h by more than ``cap`` aims
    at p_h + (cap + L) t, behind it, and turns back instead of waiting for
    p_h to arrive (inf: pure path following).  R nu_lin is Eq. (4).

    ``slope_cot`` = c = cot(chi_max) lengthens the lookahead with the
    vertical cross-track error h (the z part of e_perp), L_eff =
    sqrt(L^2 + c^2 h^2) (and L_eff' = (L L' + c^2 h h') / L_eff, exact): the
    LOS then climbs or dives at no more than about chi_max, so that a target
    far above or below never asks for more pitch than the pitch guard allows
    (a start 3-5 m above the path otherwise aims almost straight down and
    stalls at the guard).  Horizontally the yaw has no such limit, and a
    longer lookahead would only slow the capture (rate u / L).

    ``slope_knee`` = k (m) bends the slope lengthening at |h| = k: beyond it
    the lengthening grows with ``slope_cot_far`` = c_f instead (c_f < c steepens),
    L_eff^2 = L^2 + c^2 k^2 + c_f^2 (h^2 - k^2) (continuous at the knee; its
    rate is exact on either side and jumps there), so that a start metres
    above or below the path aims more steeply, as steeply as the pitch guard
    allows, while within k of the path's depth the lookahead is the same to
    the last bit (docs/diagnosis.md, mode 21); inf: off.

    ``capture_min`` = L_min > 0 shortens the lookahead P (the pivot-safe,
    speed-scheduled L) far from the path (:func:`capture_lookahead`), before
    the slope lengthening; 0: off (L = P).

    ``approach_curvature`` = kappa > 0 lengthens the lookahead so that the LOS
    approaches the path on a braking curve (:func:`braking_lookahead`), after
    the capture lookahead and before the slope lengthening; 0: off.

    ``cap_outer`` > ``cap_inner`` >= 0 shrinks the cap with the cross-track
    distance, cap_eff = cap clip((outer - |e_perp|) / (outer - inner), 0, 1)
    (rate -cap |e_perp|' / (outer - inner) on the ramp, |e_perp|' =
    e_perp . e_perp' / |e_perp|): near the path a vehicle a little ahead of
    p_h waits for it, far from it a vehicle ahead aims at p_h + L t and
    turns back at once (docs/diagnosis.md, mode 13); ``cap_outer`` < 0: off.

    ``mirror`` = c in [-1, 1] scales the cross-track part of the aim,
    p_t = p_h + a t + (1 - c) e_perp, so p_t - p = (a - s) t - c e_perp
    (and p_t' gains (1 - c) e_perp'; c is taken as quasi-static): c = 1 is
    the law above; c = -1 reflects the target across the vehicle's line
    along t, for a vehicle backing up (:func:`reverse_mirror`): pointing the
    nose at the target beyond the path while moving backwards drives the
    offset away from the path at |u| / L, pointing it away from the path
    brings the tail onto it at the same rate.
    Returns ``(p_t, p_t', s, L_s, Phi_s, |e_perp|)``.
    """
    cap, slope_cot, capture_min, cap_inner, cap_outer, slope_knee, slope_cot_far, brake, brake_min = aim
    p, dp, ddp = reference.p, reference.dp, reference.ddp
    x, y, z, theta, psi = eta
    u, v, w = nu[0], nu[1], nu[2]
    speed = math.sqrt(dp[0] * dp[0] + dp[1] * dp[1] + dp[2] * dp[2])
    tx, ty, tz = dp[0] / speed, dp[1] / speed, dp[2] / speed
    along = tx * ddp[0] + ty * ddp[1] + tz * ddp[2]
    dtx, dty, dtz = (ddp[0] - along * tx) / speed, (ddp[1] - along * ty) / speed, (ddp[2] - along * tz) / speed
    ex, ey, ez = x - p[0], y - p[1], z - p[2]
    s = ex * tx + ey * ty + ez * tz
    ct, st, cp, sp = math.cos(theta), math.sin(theta), math.cos(psi), math.sin(psi)
    gain = tx * cp * ct + ty * sp * ct - tz * st
    drift = (
        v * (ty * cp - tx * sp) + w * (tx * cp * st + ty * sp * st + tz * ct) - speed + ex * dtx + ey * dty + ez * dtz
    )
    s_rate = u * gain + drift
    # the vertical part of e_perp = e - s t and its rate e_perp' = (p' - p_h') - s' t - s t' (p' = R nu_lin, Eq. (4))
    qz = ez - s * tz
    qz_rate = -u * st + w * ct - dp[2] - s_rate * tz - s * dtz
    cap_rate = 0.0
    qx, qy = ex - s * tx, ey - s * ty
    qx_rate = u * cp * ct - v * sp + w * cp * st - dp[0] - s_rate * tx - s * dtx
    qy_rate = u * sp * ct + v * cp + w * sp * st - dp[1] - s_rate * ty - s * dty
    if capture_min > 0.0 or cap_outer >= 0.0:
        cross2 = qx * qx + qy * qy + qz * qz
        cross_cross_rate = qx * qx_rate + qy * qy_rate + qz * qz_rate
        if capture_min > 0.0:
            lookahead, lookahead_rate = capture_lookahead(
                lookahead, lookahead_rate, cross2, cross_cross_rate, capture_min
            )
        if cap_outer >= 0.0:
            cap, cap_rate = cross_track_cap(cap, math.sqrt(cross2), cross_cross_rate, cap_inner, cap_outer)
    if brake > 0.0:  # approach_curvature: the braking curve
        kx, ky = dtx / speed, dty / speed
        lookahead, lookahead_rate = braking_lookahead(
            lookahead, lookahead_rate, qx, qy, qx_rate, qy_rate, kx, ky, brake, brake_min
        )
    if slope_cot > 0.0:
        c2 = slope_cot * slope_cot
        if abs(qz) <= slope_knee:
            extra, extra_rate = c2 * qz * qz, c2 * qz * qz_rate
        else:
            f2 = slope_cot_far * slope_cot_far
            extra = c2 * slope_knee * slope_knee + f2 * (qz * qz - slope_knee * slope_knee)
            extra_rate = f2 * qz * qz_rate
        eff = math.sqrt(lookahead * lookahead + extra)
        lookahead_rate = (lookahead * lookahead_rate + extra_rate) / eff
        lookahead = eff
    held = s > cap
    a = (cap if held else s) + lookahead
    a_rate = (cap_rate if held else s_rate) + lookahead_rate
    k = 1.0 - mirror
    target = (p[0] + a * tx + k * qx, p[1] + a * ty + k * qy, p[2] + a * tz + k * qz)
    velocity = (
        dp[0] + a_rate * tx + a * dtx + k * qx_rate,
        dp[1] + a_rate * ty + a * dty + k * qy_rate,
        dp[2] + a_rate * tz + a * dtz + k * qz_rate,
    )
    return target, velocity, s, gain, drift, math.sqrt(qx * qx + qy * qy + qz * qz)
