"""Actuator saturation, Eq. (6): tau_s = clip(tau, -tau_max, tau_max).

Applied to the held (event-triggered) command.  Returns the applied value
and whether it was clipped, which the judgment mechanism of (23) reads at
the next sample.
"""

from __future__ import annotations


def saturate(xp, tau, limit):
    applied = xp.clip(tau, -limit, limit)
    return applied, xp.abs(tau) > limit
