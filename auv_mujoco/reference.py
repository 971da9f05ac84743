"""The reference trajectory p_h(t) and its first two derivatives (Assumption 3).

Each axis is ``offset + rate*t + sum_i A_i sin(omega_i t + phase_i)``; the
paper's Section V trajectory is

    x_h = 10 sin(0.04 t),  y_h = 10 cos(0.02 t),  z_h = sin(0.02 t) + 10 cos(0.02 t)

(a cosine is a sine with phase pi/2).  Derivatives are analytic.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple


@dataclass(frozen=True)
class AxisSeries:
    offset: float
    rate: float
    terms: tuple[tuple[float, float, float], ...]

    def __post_init__(self):
        # (omega, phase, A, A omega, A omega^2) per term: the derivatives' factors, computed once
        object.__setattr__(self, "_factors", tuple((w, ph, a, a * w, a * w * w) for a, w, ph in self.terms))

    def evaluate(self, xp, t):
        """(value, first derivative, second derivative) at t."""
        p = self.offset + self.rate * t
        dp = self.rate + 0.0 * t
        ddp = 0.0 * t
        for omega, phase, amplitude, rate_amplitude, acceleration_amplitude in self._factors:
            arg = omega * t + phase
            s = xp.sin(arg)
            p = p + amplitude * s
            dp = dp + rate_amplitude * xp.cos(arg)
            ddp = ddp - acceleration_amplitude * s
        return p, dp, ddp


class ReferenceSample(NamedTuple):
    """p_h, its velocity and acceleration at one instant (NED, m)."""

    p: tuple
    dp: tuple
    ddp: tuple


@dataclass(frozen=True)
class Reference:
    x: AxisSeries
    y: AxisSeries
    z: AxisSeries

    def sample(self, xp, t) -> ReferenceSample:
        x, dx, ddx = self.x.evaluate(xp, t)
        y, dy, ddy = self.y.evaluate(xp, t)
        z, dz, ddz = self.z.evaluate(xp, t)
        return ReferenceSample((x, y, z), (dx, dy, dz), (ddx, ddy, ddz))
