"""The reference trajectory p_h(t) and its first two derivatives (Assumption 3).

Each axis is ``offset + rate*t + sum_i A_i sin(omega_i t + phase_i)``; the
paper's Section V trajectory is

    x_h = 10 sin(0.04 t),  y_h = 10 cos(0.02 t),  z_h = sin(0.02 t) + 10 cos(0.02 t)

(a cosine is a sine with phase pi/2).  Derivatives are analytic.  The
per-sample evaluation is compiled (:func:`reference_sample`); the axis
terms travel as an array of (omega, phase, A, A omega, A omega^2) rows.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from .jit import Entry, compiled, compiled_inline


class ReferenceSample(NamedTuple):
    """p_h, its velocity and acceleration at one instant (NED, m)."""

    p: tuple
    dp: tuple
    ddp: tuple


class ReferenceKernel(NamedTuple):
    """The three axes for the compiled evaluation."""

    offset: tuple  # (x, y, z)
    rate: tuple
    factors: np.ndarray  # (3, n_max, 5): omega, phase, A, A omega, A omega^2
    n_terms: tuple  # terms per axis


@compiled_inline
def axis_sample(t, offset, rate, factors, n_terms):
    """(value, first derivative, second derivative) of one axis at t."""
    p = offset + rate * t
    dp = rate + 0.0 * t
    ddp = 0.0 * t
    for j in range(n_terms):
        omega, phase, amplitude = factors[j, 0], factors[j, 1], factors[j, 2]
        arg = omega * t + phase
        s = math.sin(arg)
        p = p + amplitude * s
        dp = dp + factors[j, 3] * math.cos(arg)
        ddp = ddp - factors[j, 4] * s
    return p, dp, ddp


@compiled
def reference_sample(rk, t):
    """p_h(t), p_h'(t), p_h''(t) (Assumption 3)."""
    x, dx, ddx = axis_sample(t, rk.offset[0], rk.rate[0], rk.factors[0], rk.n_terms[0])
    y, dy, ddy = axis_sample(t, rk.offset[1], rk.rate[1], rk.factors[1], rk.n_terms[1])
    z, dz, ddz = axis_sample(t, rk.offset[2], rk.rate[2], rk.factors[2], rk.n_terms[2])
    return ReferenceSample((x, y, z), (dx, dy, dz), (ddx, ddy, ddz))


@compiled
def reference_series(rk, times):
    """(p_h, p_h', p_h'') at each of ``times``, shape (n, 3, 3)."""
    out = np.empty((times.shape[0], 3, 3))
    for i in range(times.shape[0]):
        ref = reference_sample(rk, times[i])
        for j in range(3):
            out[i, 0, j] = ref.p[j]
            out[i, 1, j] = ref.dp[j]
            out[i, 2, j] = ref.ddp[j]
    return out


@dataclass(frozen=True)
class AxisSeries:
    offset: float
    rate: float
    terms: tuple[tuple[float, float, float], ...]

    def factors(self) -> list:
        """(omega, phase, A, A omega, A omega^2) per term: the derivatives' factors."""
        return [(w, ph, a, a * w, a * w * w) for a, w, ph in self.terms]

    def evaluate(self, t):
        """(value, first derivative, second derivative) at t."""
        rows = np.array(self.factors(), float).reshape(-1, 5)
        return axis_sample(float(t), float(self.offset), float(self.rate), rows, len(self.terms))


@dataclass(frozen=True)
class Reference:
    x: AxisSeries
    y: AxisSeries
    z: AxisSeries
    # the axes for the compiled evaluation, and its entry point (set in __post_init__)
    kernel: ReferenceKernel = field(init=False, repr=False, compare=False)
    _sample: Entry = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        axes = (self.x, self.y, self.z)
        n_max = max(1, max(len(a.terms) for a in axes))
        factors = np.zeros((3, n_max, 5))
        for i, a in enumerate(axes):
            if a.terms:
                factors[i, : len(a.terms)] = a.factors()
        kernel = ReferenceKernel(
            tuple(float(a.offset) for a in axes),
            tuple(float(a.rate) for a in axes),
            factors,
            tuple(len(a.terms) for a in axes),
        )
        object.__setattr__(self, "kernel", kernel)
        object.__setattr__(self, "_sample", Entry(reference_sample))

    def sample(self, t) -> ReferenceSample:
        return self._sample(self.kernel, float(t))

    def series(self, times) -> np.ndarray:
        """(p_h, p_h', p_h'') at each time, shape (n, 3, 3)."""
        return reference_series(self.kernel, np.ascontiguousarray(np.atleast_1d(times), dtype=float))

    def positions(self, times) -> np.ndarray:
        """p_h at each time, shape (n, 3)."""
        return self.series(times)[:, 0]
