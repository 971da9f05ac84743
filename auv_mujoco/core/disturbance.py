"""External disturbance omega(t) of Section V, in the five dynamic channels.

With NOTES 5's reading of the garbled surge term (the printed
``-0.3(0.3t)cos(0.8t)`` grows without bound, which Assumption 1 forbids):

    w_u = 3 + 0.3 cos t cos 0.4t - 0.3 sin 0.3t cos 0.8t      (N)
    w_v = 0.04 cos 0.1t,   w_w = 0.04 sin 0.1t                 (N)
    w_q = 2 sin 0.8t cos 0.2t,   w_r = 2 sin 0.6t cos 0.4t     (N m)

``phase`` shifts the time argument (Monte-Carlo draws random phases); a
``scale`` multiplies all five channels.
"""

from __future__ import annotations

import math

from .jit import compiled

NONE, PAPER = 0, 1
MODELS = {"none": NONE, "paper": PAPER}


@compiled
def paper_disturbance(t, scale=1.0, phase=0.0):
    """omega = (w_u, w_v, w_w, w_q, w_r) at time t."""
    s = t + phase
    c04 = math.cos(0.4 * s)  # in w_u and w_r
    w_u = 3.0 + 0.3 * math.cos(s) * c04 - 0.3 * math.sin(0.3 * s) * math.cos(0.8 * s)
    w_v = 0.04 * math.cos(0.1 * s)
    w_w = 0.04 * math.sin(0.1 * s)
    w_q = 2.0 * math.sin(0.8 * s) * math.cos(0.2 * s)
    w_r = 2.0 * math.sin(0.6 * s) * c04
    return (scale * w_u, scale * w_v, scale * w_w, scale * w_q, scale * w_r)


@compiled
def disturbance(model, t, scale, phase):
    """omega(t) of the scenario's ``disturbance.model`` (NONE or PAPER)."""
    if model == PAPER:
        return paper_disturbance(t, scale, phase)
    return (0.0, 0.0, 0.0, 0.0, 0.0)
