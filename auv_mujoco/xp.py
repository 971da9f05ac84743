"""Array namespaces: one code path for single runs and batches.

Every per-sample block (LOS errors, performance bound, transform, virtual
control, filter, H-infinity law, triggers, plant right-hand side) is written
against a small namespace ``xp`` instead of ``math`` or ``numpy`` directly.
:data:`SCALAR` maps it to Python floats and the ``math`` module (a single run
is dominated by per-call overhead, and ``math.sin`` costs ~40 ns where
``np.sin`` on a float costs ~1 us); :data:`ARRAY` maps it to numpy, so that
the same functions advance N independent runs at once (``auv_mujoco.batch``).

Only operations that both namespaces implement identically are listed here;
a block that needs another one adds it to both.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np


def _where(condition, a, b):
    return a if condition else b


def _clip(x, lo, hi):
    return lo if x < lo else (hi if x > hi else x)


def _sign(x):
    return (x > 0) - (x < 0)


def _isfinite(x):
    return math.isfinite(x)


SCALAR = SimpleNamespace(
    name="scalar",
    sin=math.sin,
    cos=math.cos,
    tan=math.tan,
    exp=math.exp,
    log1p=math.log1p,
    sqrt=math.sqrt,
    atan2=math.atan2,
    abs=abs,
    copysign=math.copysign,
    sign=_sign,
    where=_where,
    clip=_clip,
    minimum=min,
    maximum=max,
    isfinite=_isfinite,
)

ARRAY = SimpleNamespace(
    name="array",
    sin=np.sin,
    cos=np.cos,
    tan=np.tan,
    exp=np.exp,
    log1p=np.log1p,
    sqrt=np.sqrt,
    atan2=np.arctan2,
    abs=np.abs,
    copysign=np.copysign,
    sign=np.sign,
    where=np.where,
    clip=np.clip,
    minimum=np.minimum,
    maximum=np.maximum,
    isfinite=np.isfinite,
)
