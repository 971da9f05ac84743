"""Actuator saturation, Eq. (6): tau_s = clip(tau, -tau_max, tau_max).

Applied to the held (event-triggered) command.  Returns the applied value
and whether it was clipped, which the judgment mechanism of (23) reads at
the next sample.
"""

from __future__ import annotations

from auv_mujoco.core.jit import compiled

from .virtual_control import clip


@compiled
def saturate(tau, limit):
    applied = clip(tau, -limit, limit)
    return applied, applied != tau
