"""Predefined-time virtual control, Eq. (36) corrected (NOTES 2-3).

    alpha = L^-1 [ -Phi + varpi^-2 ( delta s varpi' - Gamma^-1 ( k(xi) + ell xi ) ) ]

(s = |delta| or delta, ``transform.py``), which makes
xi' = Gamma varpi^2 L v_e - k(xi) - ell xi, i.e. V1' of (37).  The paper
prints the varpi' term with the wrong sign and ell Gamma^-1 xi outside the
bracket.  ``limit`` optionally clips alpha to a physical range (a repair,
``docs/diagnosis.md``; infinite in the paper's reading).
"""

from __future__ import annotations

import math

from auv_mujoco.core.jit import compiled

from .guidance import cross_track_ramp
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


@compiled
def damped_gain(L, band):
    """The gain (36) divides by, a^2 / L_v where |L_v| < a (``band``), L_v elsewhere.

    Near L_v = 0 the channel has lost its authority over its own error (the
    yaw rate hardly turns phi_e where cos(phi_e) tan(theta_e) tan(theta) ~
    -1: a steep pitch, the target below or above): (36) asks for ever larger
    alpha, which the limit clips, and the yaw spins at its limit.  Inside the
    band the virtual control scales with L_v / a^2 instead of 1 / L_v, the
    damped inverse, continuous at |L_v| = a and going to 0 with L_v, so the
    channel waits for the pitch (levelled by turn-first) to give it back its
    authority (docs/diagnosis.md, mode 22).  ``L`` is the floored gain
    (|L| >= gain_floor > 0; an unfloored L = 0 is returned as it is, for the
    run to stop on it).
    """
    if abs(L) >= band or L == 0.0:
        return L
    return band * band / L


@compiled
def gain_floor(L, floor):
    """L_v with |L_v| >= floor, its sign kept (0 counts as +): the gain used in (36).

    (36) divides by the LOS input gain L_v, which is 0 where the target is
    abeam (L_q = cos(phi_e)), off-axis at 90 deg (L_u = cos(theta_e) cos(phi_e))
    or where cos(phi_e) tan(theta_e) tan(theta) = -1 (L_r).  Below the floor
    the virtual control is computed with +-floor: alpha stays finite (and is
    clipped by ``alpha_limits``) instead of stopping the run.
    """
    return min(L, -floor) if L < 0.0 else max(L, floor)


@compiled
def turn_first_weight(c, c_off, c_on):
    """w = clip((c - c_off) / (c_on - c_off), 0, 1): the share of the LOS law in a channel's alpha.

    ``c`` is the cosine that decides whether the channel can act on its LOS
    error: cos(theta_e) cos(phi_e) (the cosine of the angle between the
    body x-axis and the LOS, for surge) or cos(phi_e) = L_q (for pitch).
    For c <= c_off the target is behind or abeam: pushing rho_e down would
    reverse (L_u > 0) and pitching at theta_e acts the wrong way
    (L_q <= 0); w = 0 hands those channels to ``turn_first_command`` while
    yaw turns towards the target.  For c >= c_on, w = 1: the paper's law.
    """
    return clip((c - c_off) / (c_on - c_off), 0.0, 1.0)


@compiled
def horizontal_bearing_cos(eta, target):
    """cos of the horizontal angle between the heading psi and the target seen from the vehicle.

    The body-frame LOS angles of (13) cannot tell a target "over the top"
    from one ahead: a vehicle pitched at the guard (theta = 1.2 rad) whose
    target lies above and behind it horizontally sees phi_e = 0 (the target
    is in the vertical plane of its nose) and theta_e beyond what the guard
    allows, so yaw gets no error to act on, pitch cannot act, and surge
    waits: it stalls there for good (docs/diagnosis.md, mode 13).  The
    horizontal bearing sees the target behind (cos < 0) whatever the pitch.
    1 where the target is straight above or below (no horizontal direction).
    """
    dx, dy = target[0] - eta[0], target[1] - eta[1]
    h = math.sqrt(dx * dx + dy * dy)
    if h < 1e-9:
        return 1.0
    return (dx * math.cos(eta[4]) + dy * math.sin(eta[4])) / h


@compiled
def turn_first_command(w, alpha_los, alpha_turn):
    """alpha = w alpha_LOS + (1 - w) alpha_turn (``turn_first_weight``).

    While turning (w = 0) surge holds a slow forward speed and pitch levels
    the vehicle (alpha_q = -g theta); the blend is continuous in the LOS
    angles, so the mode switches in and out without a jump in alpha.
    """
    return w * alpha_los + (1.0 - w) * alpha_turn


@compiled
def soft_floor(alpha, floor, width):
    """floor + width log(1 + exp((alpha - floor) / width)): a smooth max(alpha, floor).

    Equal to alpha (to within width e^-((alpha - floor)/width)) well above the
    floor and tending to the floor below it; its derivative is continuous,
    so the DSC filter (38) and the trigger (48) see no kink where the limit
    starts to act (a hard clip of alpha_u at the floor makes v_e chatter
    about 0 while the vehicle waits for p_h, and every sign change of v_e
    is an event of the paper's trigger).  ``width = 0``: the hard max.
    """
    if width == 0.0:
        return max(alpha, floor)
    z = (alpha - floor) / width
    # log(1 + e^z) = max(z, 0) + log(1 + e^-|z|), without overflow
    return floor + width * (max(z, 0.0) + math.log1p(math.exp(-abs(z))))


@compiled
def waiting_floor(floor, s, scale):
    """floor * clip(s / scale, 0, 1): reversing is allowed only to wait for p_h, ahead of it.

    With the along-track guidance a vehicle ahead of p_h (s > 0) may back off
    slowly while p_h catches up; behind it (s <= 0) reversing never brings it
    closer, and a vehicle pitched at the guard with the path behind its nose
    (t . R e_1 < 0) would otherwise back away for good.  The limit on alpha_u
    rises continuously from ``floor`` (s >= scale) to 0 (s <= 0).
    """
    return floor * clip(s / scale, 0.0, 1.0)


@compiled
def near_path_floor(floor, cross, inner, outer):
    """floor * clip((outer - |e_perp|) / (outer - inner), 0, 1): reversing to wait for p_h only near the path.

    Off the path a vehicle ahead of p_h that backs off to wait moves away
    from the LOS target in front of it (docs/diagnosis.md, mode 13): the
    limit on alpha_u rises continuously from ``floor`` (|e_perp| <= inner)
    to 0 (|e_perp| >= outer), where it waits, at most, with surge stopped.
    """
    return floor * cross_track_ramp(cross, inner, outer)


@compiled
def rendezvous_floor(lower, s, scale, near, weight, speed, rho, lead, limit):
    """The lower limit on alpha_u blended towards the rendezvous speed u_r = |p_h'| rho_e / a off the path.

    ``lead`` = a = (p_t - p_h) . t > 0 is how far the LOS target lies ahead of
    p_h along the tangent, ``rho`` = rho_e = |p_t - p|.  Moving straight at
    u_r towards p_t, the vehicle gets there when p_h does (rho_e / u_r = a /
    |p_h'|).  In the frame of p_h, with the target at (a, 0) and the vehicle
    at (s, d) on its LOS, the velocity u_r (a - s, -d) / rho_e - (|p_h'|, 0)
    is -(|p_h'| / a) (s, d): s and the cross-track offset d decay at the same
    rate |p_h'| / a, so a vehicle ahead of p_h closes on the path while p_h
    catches up instead of backing away from the path (docs/diagnosis.md,
    mode 15).  The limit is

        near lower + (1 - near) w clip(s / scale, 0, 1) min(u_r, limit)

    with ``near`` the cross-track ramp (1 near the path: the waiting floor
    ``lower`` unchanged, to the last bit) and ``weight`` w the turn-first
    weight of surge (0 while the vehicle turns towards the target, which
    then keeps its turning speed).  Behind p_h (s <= 0) the along-track law
    already drives the vehicle forward: ``lower``.
    """
    if s <= 0.0 or near >= 1.0:
        return lower
    u = min(speed * rho / lead, limit) if lead > 0.0 else limit
    return near * lower + (1.0 - near) * weight * clip(s / scale, 0.0, 1.0) * u


CLIMB_RAMP = 0.2  # rad below the pitch guard over which feasible_climb_weight falls from 1 to 0


@compiled
def feasible_climb_weight(eta, target, limit):
    """clip((cos(chi) - cos(limit)) / (cos(limit - 0.2) - cos(limit)), 0, 1), chi the LOS's elevation.

    ``rendezvous_floor`` assumes that the vehicle moves along its LOS.  A
    target steeper above or below than the pitch guard allows cannot be
    followed: driven forward at the guard the vehicle overshoots it
    horizontally, the target swaps sides behind the nose and yaw corkscrews
    (docs/diagnosis.md, mode 15).  1 for a LOS up to 0.2 rad short of the
    guard, 0 beyond the guard.
    """
    dx, dy, dz = target[0] - eta[0], target[1] - eta[1], target[2] - eta[2]
    r = math.sqrt(dx * dx + dy * dy + dz * dz)
    if r < 1e-9:
        return 1.0
    c = math.sqrt(dx * dx + dy * dy) / r
    lo = math.cos(limit)
    return clip((c - lo) / (math.cos(limit - CLIMB_RAMP) - lo), 0.0, 1.0)


@compiled
def capture_floor(lower, t, tc, ramp, creep):
    """The lower limit on alpha_u with reversing confined to the capture (t < T_c).

    Issue 10 asks for no reversing after T_c; the waiting floor (``waiting_floor``)
    still lets a vehicle that is a little ahead of p_h at T_c, typically one still
    diving onto the path from above or below, back off (docs/diagnosis.md,
    modes 15-16).  Over [T_c - ramp, T_c] the limit moves linearly from ``lower`` to
    max(lower, creep), which holds from T_c on, so that surge has the ramp (about
    its time constant m11 / d11) to come out of reverse before T_c.  ``creep`` > 0:
    a limit of exactly 0 leaves u dithering about 0 under the disturbance while
    the vehicle waits for p_h.  A limit already above ``creep`` is kept.  With
    no limit before (``lower`` = -inf: no surge_min and no alpha limit) it
    steps to ``creep`` at T_c.
    """
    g = clip((t - (tc - ramp)) / ramp, 0.0, 1.0)
    if g == 0.0 or (lower == -math.inf and g < 1.0):
        return lower
    held = max(lower, creep)
    return held if g == 1.0 else lower + g * (held - lower)
