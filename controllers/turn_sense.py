"""Turn sense with state: the yaw channel's regulated error phi_r = phi_e + 2 pi n (issue 10, mode 14).

The LOS angle phi_e = atan2(y_e, x_e) of (13) lies in (-pi, pi]: regulating
it to 0 always turns the short way towards the target.  A start ahead of
p_h turns back (the target behind, phi_e ~ +-pi), drives back to meet p_h,
then turns onto the path again, and the short way of that second turn is,
by the geometry, the sense of the first: one full loop, net yaw turns
+-1 off the path's own (docs/diagnosis.md, mode 14).

With the heading offset Delta = psi - chi_p (chi_p = atan2 of the path
tangent's horizontal part), unwrapped sample to sample, the target's
bearing off the path's heading is G = Delta + phi_r (the heading the yaw
channel drives to, up to the pitch coupling of the body-frame angles).
The rule keeps |G| <= W (the ``turn_window``, pi < W < 2 pi): while the
short way keeps the goal in the window, phi_r = phi_e (the paper's);
where it would take the heading beyond +-W, phi_r is the long way,
phi_e - 2 pi round(G / 2 pi); once on a long branch (|phi_r| > pi) phi_r
is unwrapped against its previous value, so it is continuous until it
comes back through +-pi onto the principal branch.  Switching away from a
long branch needs G to move by 2 W - 2 pi: hysteresis, no chatter.
phi_r differs from phi_e by a constant multiple of 2 pi, so L_r and
Phi_r of (14) are unchanged.
"""

from __future__ import annotations

import math

from auv_mujoco.core.jit import compiled

TWO_PI = 2.0 * math.pi


@compiled
def unwrap_to(angle, previous):
    """angle + 2 pi k nearest to ``previous`` (ties: the smaller k)."""
    return angle + TWO_PI * math.floor((previous - angle) / TWO_PI + 0.5)


@compiled
def heading_offset(psi, dp, previous, first):
    """Delta = psi - atan2(p_h,y', p_h,x'), unwrapped against ``previous`` (first sample: in (-pi, pi])."""
    raw = psi - math.atan2(dp[1], dp[0])
    return unwrap_to(raw, 0.0 if first else previous)


@compiled
def window_centre(offset, band):
    """c = 0 for |Delta(0)| <= b, else pi sign(Delta(0)): the centre of the window on Delta + phi_r.

    With Delta(0) in [-pi, pi] the heading ends on the path's at some
    Delta(T) = 2 pi k; net yaw turns within one of the path's own need
    |2 pi k - Delta(0)| < 2 pi, which k = 0 always meets and k = sign(Delta(0))
    meets unless |Delta(0)| is within the final misalignment b of 0.  The
    window of half-width pi + h around c holds exactly those k (h < pi).
    """
    if abs(offset) <= band:
        return 0.0
    return math.pi if offset > 0.0 else -math.pi


@compiled
def yaw_branch(phi_e, offset, previous, window, release=0.0):
    """The regulated yaw error phi_r = phi_e + 2 pi n for the heading offset Delta (``offset``).

    ``previous`` is the last sample's phi_r (0 at the first).  See the
    module docstring for the rule; |offset + phi_r| <= window whenever
    |offset| <= window.

    ``release`` = R > 0 leaves a long branch for the short way once the
    target is within R of the nose the short way (|phi_e| < R) and the short
    way's goal is within a half turn of the window's centre (|Delta + phi_e|
    <= pi, a margin of h inside the window: no chatter at its edge).  A long
    branch is there to keep the goal in the window; continued after the
    short way no longer leaves it, it turns a full loop to a target already
    ahead (docs/diagnosis.md, mode 22).  0: off (a long branch is continued
    while its goal is in the window).
    """
    if abs(previous) > math.pi:  # on a long branch: continue it while its goal stays in the window
        continued = unwrap_to(phi_e, previous)
        released = abs(phi_e) < release and abs(offset + phi_e) <= math.pi
        if abs(offset + continued) <= window and not released:
            return continued
    if abs(offset + phi_e) <= window:  # the short way
        return phi_e
    return phi_e - TWO_PI * math.floor((offset + phi_e) / TWO_PI + 0.5)
