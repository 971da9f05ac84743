"""Ocean current: a constant NED velocity with an optional depth profile and a
first-order Gauss-Markov variation of its speed (Fossen 2021, Section 8.3).

The current flows toward ``direction`` (rad from north; PythonVehicleSimulator's
beta_c) in the horizontal plane, with speed

    V_c(t, z) = f(z) (speed + x(t)),   x' = -mu x + w  (white noise),

where f is a piecewise-linear profile of depth (1 where no profile is given)
and x is the Gauss-Markov deviation, sampled exactly at each sample time
(x_{k+1} = e^{-mu dt} x_k + sigma sqrt(1 - e^{-2 mu dt}) N(0, 1), so sigma is
its stationary standard deviation) and held over the sampling period; the
speed is clipped to [speed_min, speed_max].  Plants rotate it into the body
frame with the full attitude and subtract it from the velocity that the hull
and fin forces see (``auv_mujoco.components.vehicles.remus100.remus_rhs``,
``auv_mujoco.components.plants.ode``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..base.errors import ScenarioError
from ..base.params import param

SEED_STREAM = 0xC0DE  # the current's random stream, apart from the uncertainty's and the sensors'


@dataclass(frozen=True)
class CurrentParams:
    speed: float = param(0.0, ge=0, doc="mean current speed V_c (m/s); 0: no current")
    direction: float = param(0.0, doc="direction it flows toward, from north (rad): PythonVehicleSimulator's beta_c")
    profile_depths: tuple = param(
        [], kind="floats", ge=0, doc="depths (m, increasing) of the speed profile; empty: uniform with depth"
    )
    profile_factors: tuple = param(
        [], kind="floats", ge=0, doc="speed factor f(z) at each profile depth (linear between, constant beyond)"
    )
    variation: str = param(
        "none",
        kind="str",
        choices=("none", "gauss-markov"),
        doc="'gauss-markov': first-order Gauss-Markov deviation of the speed (Fossen 2021, 8.3)",
    )
    mu: float = param(0.1, gt=0, doc="Gauss-Markov rate (1/s): correlation time 1/mu; 10 s, a slowly varying current")
    sigma: float = param(0.1, ge=0, doc="stationary standard deviation of the speed deviation (m/s)")
    speed_min: float = param(0.0, ge=0, doc="the varying speed is clipped from below (m/s)")
    speed_max: float = param(2.0, gt=0, doc="the varying speed is clipped from above (m/s)")

    def check(self, prefix):
        if len(self.profile_depths) != len(self.profile_factors):
            raise ScenarioError(
                f"{prefix}.profile_factors",
                list(self.profile_factors),
                f"one factor per profile depth ({len(self.profile_depths)})",
            )
        if any(b <= a for a, b in zip(self.profile_depths, self.profile_depths[1:])):
            raise ScenarioError(f"{prefix}.profile_depths", list(self.profile_depths), "strictly increasing depths")
        if self.speed_min > self.speed_max:
            raise ScenarioError(f"{prefix}.speed_min", self.speed_min, f"at most current.speed_max = {self.speed_max}")

    @property
    def active(self) -> bool:
        return self.speed > 0.0 or self.variation != "none"


class CurrentProcess:
    """The current of one run: ``ned`` is the (north, east, down) velocity at
    profile factor 1 over the present sampling period; :meth:`step` moves it
    to the next period."""

    def __init__(self, params: CurrentParams, dt: float, seed: int):
        self.params = params
        self.dt = dt
        self.profile = np.array([params.profile_depths, params.profile_factors], dtype=float).reshape(2, -1)
        self.seed = seed
        self._decay = math.exp(-params.mu * dt)
        self._kick = params.sigma * math.sqrt(1.0 - self._decay**2)
        self.ned = np.zeros(3)
        self.reset()

    def reset(self):
        self._rng = np.random.default_rng([self.seed, SEED_STREAM])
        self.deviation = 0.0
        self._set_speed()

    def _set_speed(self):
        p = self.params
        speed = p.speed + self.deviation
        if p.variation != "none":
            speed = min(max(speed, p.speed_min), p.speed_max)
        self.speed = speed
        self.ned[0] = speed * math.cos(p.direction)
        self.ned[1] = speed * math.sin(p.direction)
        self.ned[2] = 0.0

    def step(self):
        if self.params.variation == "gauss-markov":
            self.deviation = self._decay * self.deviation + self._kick * self._rng.standard_normal()
            self._set_speed()

    def factor(self, z: float) -> tuple[float, float]:
        """(f(z), f'(z)) of the depth profile."""
        zs, fs = self.profile
        if zs.size == 0:
            return 1.0, 0.0
        if z <= zs[0]:
            return float(fs[0]), 0.0
        for i in range(1, zs.size):
            if z <= zs[i]:
                slope = (fs[i] - fs[i - 1]) / (zs[i] - zs[i - 1])
                return float(fs[i - 1] + slope * (z - zs[i - 1])), float(slope)
        return float(fs[-1]), 0.0
