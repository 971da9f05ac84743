"""numba's ``njit`` when numba is installed, the plain function otherwise.

The per-sample functions of the REMUS 100 model are plain scalar/small-array
code: compiled they run ~100x faster, uncompiled (no numba, or
``NUMBA_DISABLE_JIT=1``) they run the same arithmetic in Python.
"""

from __future__ import annotations

try:
    import numba as _numba
except ImportError:  # pragma: no cover - numba is a runtime dependency
    _numba = None

HAVE_NUMBA = _numba is not None


def njit(fn):
    """``numba.njit(cache=True)`` when numba is available."""
    if _numba is None:  # pragma: no cover
        return fn
    return _numba.njit(cache=True)(fn)
