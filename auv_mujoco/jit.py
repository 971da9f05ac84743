"""The compiler for the per-sample blocks: numba's ``njit``, set up once.

Every block of the closed loop (reference, guidance, LOS, bound, transform,
virtual control, filter, H-infinity law, triggers, saturation, uncertainty,
disturbance, plant right-hand side, RK4) is a plain function of floats and
tuples decorated with :func:`compiled`, in the style of poliastro's
``core`` layer: no objects, no I/O.  ``NUMBA_DISABLE_JIT=1`` turns the same
functions back into plain Python (for debugging, coverage, and the test that
compares the two).

Choices:

* ``cache=True``: compiled code is written next to the sources
  (``__pycache__``), or, where the installed package is not writable, to
  numba's per-user cache directory; ``NUMBA_CACHE_DIR`` overrides both
  (CI sets it).  A later process loads it instead of compiling.
* ``error_model="numpy"``: a division by zero gives inf/NaN as IEEE
  arithmetic does, instead of a Python exception.  The closed loop checks
  finiteness where the paper's blocks can be singular and reports a
  failure code (``auv_mujoco.kernel``); under ``NUMBA_DISABLE_JIT`` the same
  conditions raise in Python and are caught at the same place.
* no ``fastmath``: the compiler may not reorder floating-point operations,
  so a batch member and a single run, and the compiled and the Python
  engines, compute the same numbers bit for bit.
"""

from __future__ import annotations

import os

import numba

DISABLED = bool(int(os.environ.get("NUMBA_DISABLE_JIT", "0") or "0"))


def compiled(fn):
    """``numba.njit(cache=True, error_model="numpy")`` (see the module docstring)."""
    return numba.njit(cache=True, error_model="numpy")(fn)


def python_function(fn):
    """The plain-Python function behind a compiled block (itself when JIT is off)."""
    return getattr(fn, "py_func", fn)


class Entry:
    """A compiled block called from Python, many times, with arguments of the same types.

    The dispatcher types every argument at every call, which for a parameter
    NamedTuple of ~80 floats costs ~25 us; the Python loop calls a block
    per sample, so the overload is looked up once (at the first call) and
    called directly after that (~4 us).  Without the compiler it is the
    plain function.
    """

    def __init__(self, fn):
        self.fn = fn
        self.call = self._first

    def _first(self, *args):
        fn = self.fn
        if DISABLED or not hasattr(fn, "overloads"):
            self.call = fn
            return fn(*args)
        result = fn(*args)
        signature = tuple(fn.typeof_pyval(a) for a in args)
        compiled_result = fn.overloads.get(signature)
        if compiled_result is not None:
            self.call = compiled_result.entry_point
        return result

    def __call__(self, *args):
        return self.call(*args)
