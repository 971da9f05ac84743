"""The compiler for the per-sample blocks: numba's ``njit``, set up once.

Every block of the closed loop (reference, guidance, LOS, bound, transform,
virtual control, filter, H-infinity law, triggers, saturation, uncertainty,
disturbance, plant right-hand side, RK4) is a plain function of floats and
tuples decorated with :func:`compiled`, in the style of poliastro's
``core`` layer: no objects, no I/O.  ``NUMBA_DISABLE_JIT=1`` turns the same
functions back into plain Python (for debugging, coverage, and the test that
compares the two).

Choices:

* ``cache=True``: a later process loads the compiled code instead of
  compiling it.  numba checks only the source file of each cached function,
  while a compiled block also contains its callees and the constants of
  other modules (the log layout, the parameter flags): so the cache lives
  in a folder named by a hash of all the package's sources
  (:func:`cache_directory`: the modules that hold compiled blocks, whose
  constants compiled code reads too), and any change to them starts a new
  one.  The
  folder is ``NUMBA_CACHE_DIR`` if that is set, else the user's cache folder
  (``platformdirs.user_cache_dir("auv-mujoco")``: ``~/.cache/auv-mujoco``
  on Linux, ``~/Library/Caches`` on macOS, ``%LOCALAPPDATA%`` on Windows),
  never the installed package's own folder, so ``pip uninstall`` leaves
  nothing behind in site-packages; where it is not writable the blocks are
  compiled in every process.  A cache file that cannot be read (truncated,
  damaged, from a numba that pickled it otherwise) or written (a full disk,
  a folder made read-only) is a warning (:class:`CacheWarning`), and the
  block is compiled anew: the damaged entry is removed, so the next process
  caches it again (:func:`tolerate_cache_faults`).
* ``error_model="numpy"``: a division by zero gives inf/NaN as IEEE
  arithmetic does, instead of a Python exception.  The closed loop checks
  finiteness where the paper's blocks can be singular and reports a
  failure code (``auv_mujoco.engine.kernel``); under ``NUMBA_DISABLE_JIT`` the same
  conditions raise in Python and are caught at the same place.
* ``inline="always"`` (:func:`compiled_inline`) only for the wiring that
  passes arrays between blocks (a log row, a run's state): numba counts
  references to arrays, and every call that is not inlined costs an atomic
  increment and decrement per array argument (12 % of the loop in perf
  before; ``benchmarks/bench_floor.py``).  The blocks themselves stay
  separate functions: inlining the controller too gained nothing measurable
  and added 7 s of compilation.
* no ``fastmath``: the compiler may not reorder floating-point operations,
  so a batch member and a single run, and the compiled and the Python
  engines, compute the same numbers bit for bit.
"""

from __future__ import annotations

import functools
import hashlib
import os
import warnings
from pathlib import Path

import numba
from numba.core import caching

DISABLED = bool(int(os.environ.get("NUMBA_DISABLE_JIT", "0") or "0"))
PACKAGE = Path(__file__).resolve().parents[1]  # the package's folder (auv_mujoco/)


def _package_roots() -> list:
    controllers = PACKAGE / "controllers"  # installed as auv_mujoco.controllers; in a checkout beside the package
    return [PACKAGE, controllers if controllers.is_dir() else PACKAGE.parent / "controllers"]


def sources_hash(roots=None) -> str:
    """A hash of the modules under ``roots`` that hold compiled blocks (and of numba's version)."""
    digest = hashlib.sha1()
    for root in roots if roots is not None else _package_roots():
        for path in sorted(root.rglob("*.py")) if root.is_dir() else ():
            if "__pycache__" in path.parts:  # the compiled loops that loops.py writes into the cache itself
                continue
            text = path.read_bytes()
            if b"@compiled" in text or path.name == "jit.py":  # the modules whose code or constants get compiled
                digest.update(path.relative_to(root).as_posix().encode())  # a moved module starts a new cache
                digest.update(text)
    digest.update(numba.__version__.encode())
    return digest.hexdigest()[:16]


def _writable(folder: Path) -> bool:
    try:
        folder.mkdir(parents=True, exist_ok=True)
        probe = folder / f".probe-{os.getpid()}"
        probe.write_bytes(b"")
        probe.unlink()
        return True
    except OSError:
        return False


APP = "auv-mujoco"  # the per-user cache folder's name (platformdirs)


def user_cache_root() -> Path:
    """Where this package's compiled code is cached when ``NUMBA_CACHE_DIR`` is not set."""
    import platformdirs

    return Path(platformdirs.user_cache_dir(APP, appauthor=False)) / "numba"


def cache_directory():
    """Where compiled blocks are cached (None: nowhere writable); see the module docstring."""
    name = f"auv_mujoco-{sources_hash()}"
    override = os.environ.get("NUMBA_CACHE_DIR")
    folder = (Path(override) if override else user_cache_root()) / name
    return folder if _writable(folder) else None


class CacheWarning(UserWarning):
    """A compiled-code cache file could not be read or written: the block is compiled anew."""


def _warn(what: str, path, err: BaseException) -> None:
    warnings.warn(
        f"the compiled-code cache {what} {path} ({type(err).__name__}: {err}); compiling anew "
        f"(the cache folder is {CACHE}, NUMBA_CACHE_DIR moves it)",
        CacheWarning,
        stacklevel=3,
    )


def tolerate_cache_faults() -> None:
    """Make numba's on-disk cache fall back to compiling on a file it cannot read or write.

    numba unpickles its index (.nbi) and data (.nbc) files as they are: a truncated one raises
    ``UnpicklingError`` (or EOFError, ValueError ...) at every later start.  ``Cache.load_overload``
    is wrapped so that such a file is a :class:`CacheWarning`, the entry's index is removed (the next
    compilation writes it anew) and the block compiled; ``Cache.save_overload``, so that a cache that
    cannot be written (a full disk, a read-only folder) is a warning and the compiled code is used
    uncached.  numba has no option for either (0.58 ... 0.62), hence the wrap; done once.
    """
    cache = caching.Cache
    if getattr(cache.load_overload, "_auv_tolerant", False):
        return
    load, save = cache.load_overload, cache.save_overload

    @functools.wraps(load)
    def load_overload(self, sig, target_context):
        try:
            return load(self, sig, target_context)
        except Exception as err:  # any way a damaged file can fail to unpickle
            index = getattr(getattr(self, "_cache_file", None), "_index_path", None)
            block = getattr(getattr(self, "_py_func", None), "__qualname__", "a block")
            _warn(f"file for {block} is damaged, in", self._cache_path, err)
            if index:
                try:
                    os.unlink(index)
                except OSError:
                    pass
            return None

    @functools.wraps(save)
    def save_overload(self, sig, data):
        try:
            return save(self, sig, data)
        except Exception as err:  # OSError (full, read-only), or an index the load above could not remove
            _warn("cannot be written, in", self._cache_path, err)
            return None

    load_overload._auv_tolerant = True  # type: ignore[attr-defined]
    setattr(cache, "load_overload", load_overload)
    setattr(cache, "save_overload", save_overload)


CACHE = None if DISABLED else cache_directory()
if CACHE is not None:
    tolerate_cache_faults()
    setattr(numba.config, "CACHE_DIR", str(CACHE))  # read when each cached function is decorated, below


def compiled(fn):
    """``numba.njit(cache=True, error_model="numpy")`` (see the module docstring)."""
    return numba.njit(cache=CACHE is not None, error_model="numpy")(fn)


def compiled_inline(fn):
    """:func:`compiled`, and inlined into its callers by numba (``inline="always"``).

    For the wiring between blocks that passes arrays (a log row, a run's
    state): a call to a compiled function that is not inlined costs an
    atomic reference-count increment and decrement per array argument, and
    those calls were 12 % of the closed loop's time (perf); inlined, numba
    prunes most of the pairs (6 % after).
    """
    return numba.njit(cache=CACHE is not None, error_model="numpy", inline="always")(fn)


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

    def __getstate__(self):
        # the looked-up overload is a compiled closure, which does not pickle: a copy looks it up again
        return {"fn": self.fn}

    def __setstate__(self, state):
        self.fn = state["fn"]
        self.call = self._first
