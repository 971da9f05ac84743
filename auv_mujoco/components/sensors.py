"""Measurements: what the controller sees of eta and nu (``[sensors]``).

Per channel, measured = true (delayed by ``delay`` samples) + bias +
Gaussian white noise of standard deviation ``*_noise``, drawn afresh at each
sample from the run's seed.  Everything is off by default, so the controller
sees the plant's state exactly (the paper's reading).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from ..base.params import param

SEED_STREAM = 0x5E45  # the sensors' random stream


@dataclass(frozen=True)
class SensorParams:
    eta_noise: tuple = param(
        [0.0] * 5, kind="floats", length=5, ge=0, doc="std of the noise on [x, y, z, theta, psi] (m, rad)"
    )
    nu_noise: tuple = param(
        [0.0] * 5, kind="floats", length=5, ge=0, doc="std of the noise on [u, v, w, q, r] (m/s, rad/s)"
    )
    eta_bias: tuple = param([0.0] * 5, kind="floats", length=5, doc="constant bias on [x, y, z, theta, psi]")
    nu_bias: tuple = param([0.0] * 5, kind="floats", length=5, doc="constant bias on [u, v, w, q, r]")
    delay: int = param(
        0, kind="int", ge=0, le=100000, doc="measurement delay (samples); before that, the initial state"
    )

    @property
    def active(self) -> bool:
        return self.delay > 0 or any(self.eta_noise + self.nu_noise + self.eta_bias + self.nu_bias)


class Sensors:
    """``measure(eta, nu)`` once per sample returns the measured (eta, nu)."""

    def __init__(self, params: SensorParams, seed: int):
        self.params = params
        self.seed = seed
        self._std = np.array(params.eta_noise + params.nu_noise)
        self._bias = np.array(params.eta_bias + params.nu_bias)
        self.reset()

    def reset(self):
        self._rng = np.random.default_rng([self.seed, SEED_STREAM])
        self._queue = deque()

    def measure(self, eta, nu):
        true = tuple(eta) + tuple(nu)
        self._queue.append(true)
        if len(self._queue) > self.params.delay + 1:
            self._queue.popleft()
        seen = np.array(self._queue[0]) + self._bias + self._std * self._rng.standard_normal(10)
        values = tuple(seen.tolist())
        return values[:5], values[5:]
