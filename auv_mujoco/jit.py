"""numba's ``njit(cache=True)`` for the per-sample functions of the REMUS 100 model.

They are plain scalar/small-array code: compiled they run ~100x faster;
``NUMBA_DISABLE_JIT=1`` runs the same arithmetic as plain Python.
"""

from __future__ import annotations

import numba


def njit(fn):
    """``numba.njit(cache=True)(fn)``."""
    return numba.njit(cache=True)(fn)
