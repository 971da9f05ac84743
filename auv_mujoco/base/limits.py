"""Named limits on the size of work, checked before anything is simulated.

A typo (a CSV whose last time is 1e5 s, a grid of a million points, a
strip count of 1e9) must not become hours of computing or a machine out of
memory: each command checks the size of what it was asked to do against
these limits first and refuses, with exit 2, what is over one, naming the
input, the size and the limit.  Each default is set far past any real use,
and each is raised (or lowered) by an environment variable
``AUV_MUJOCO_<NAME>`` (``AUV_MUJOCO_OPENLOOP_STEPS=50000000``), for the rare
job that really is that large.  ``docs/cli.md`` lists them.
"""

from __future__ import annotations

import os
from typing import NamedTuple

from .errors import ScenarioError


class Limit(NamedTuple):
    name: str
    default: int
    reason: str

    @property
    def variable(self) -> str:
        return f"AUV_MUJOCO_{self.name.upper()}"

    def value(self) -> int:
        """The limit in force: the environment variable if set (an integer >= 1), else the default."""
        text = os.environ.get(self.variable)
        if text is None or not text.strip():
            return self.default
        try:
            value = int(float(text)) if float(text).is_integer() else None
        except (ValueError, OverflowError):
            value = None
        if value is None or value < 1:
            raise ScenarioError(self.variable, text, "an integer >= 1 (the limit's default: " + f"{self.default})")
        return value

    def check(self, size: int, field: str, value, what: str, source=None) -> None:
        """Refuse ``size`` (of ``what``) over the limit, naming ``field = value``."""
        limit = self.value()
        if size > limit:
            raise ScenarioError(
                field,
                value,
                f"{what}: {size:.4g}, more than the limit of {limit:.4g} ({self.reason}; set "
                f"{self.variable} to raise it)",
                source,
            )


OPENLOOP_STEPS = Limit(
    "openloop_steps",
    10**7,
    "the open loop steps the plant from Python, 7-34 us of CPU a period (REMUS 100, the paper's plant; measured "
    "under load): 1e7 periods are 1-6 min",
)
CROSSFLOW_STRIPS = Limit(
    "crossflow_strips",
    10_000,
    "REMUS 100's cross-flow drag sums strips + 1 points at every evaluation: PVS uses 20, and the sum's "
    "error falls as 1/strips^2, so 10,000 strips is far past any change in the result",
)
GRID_POINTS = Limit(
    "grid_points",
    10_000,
    "every point of a sweep's grid is a validated scenario built before the first run (~1 ms each) and a "
    "row of the table",
)
WORKERLESS_SECONDS = Limit(
    "workerless_seconds",
    60,
    "a distributed study with no worker for this long stops (exit 3, the finished chunks kept) instead of "
    "waiting forever for a worker that was killed",
)

LIMITS = (OPENLOOP_STEPS, CROSSFLOW_STRIPS, GRID_POINTS, WORKERLESS_SECONDS)
