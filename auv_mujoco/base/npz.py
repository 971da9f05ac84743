"""Saved ``.npz`` archives: written compressed, read with every header checked before any data is.

:func:`write_npz` writes what ``np.savez_compressed`` writes (a zip of ``.npy`` members, one per array),
at a zlib level of our choosing (:data:`COMPRESS_LEVEL`); numpy's own loaders read it.

:func:`read_npz` reads an archive that may be damaged or hostile (written by anyone, truncated, edited):
each member's ``.npy`` header is parsed (``numpy.lib.format.read_magic`` and
``read_array_header_1_0/2_0``) and its shape, dtype and size are checked against what the caller allows
and against the member's size in the zip directory *before* its data is read, so that a header claiming
3.6 TiB or a small archive that inflates to gigabytes is refused at once, not after the memory is
gone.  Uncompressed archives (written before compression, by ``np.savez``) are read the same way.
A problem raises :class:`DamagedArchive` naming the file, the member and what is wrong.
"""

from __future__ import annotations

import os
import zipfile
import zlib
from collections.abc import Mapping
from pathlib import Path

import numpy as np
from numpy.lib import format as npy_format

# zlib level 1, not numpy's 6, and only for members that compress: on the paper run's 25 MB log, level 6
# on every member costs 0.77 s of CPU for 13.6 MB, level 1 0.48 s for 13.7 MB, and level 1 on the members
# whose first 256 kB shrink by SAMPLE_RATIO (flags, held torques, the uncertainty: ratios 60-230; the
# float64 states shrink by 1.05-1.3 only) 0.20 s for 15.5 MB (benchmarks/npz_compression.py).
COMPRESS_LEVEL = 1
SAMPLE_BYTES = 256 * 1024
SAMPLE_RATIO = 1.5
# the most a read may hold in memory at once: an archive bigger than this is refused, not read
DEFAULT_MAX_BYTES = 8 * 2**30


class DamagedArchive(ValueError):
    """An archive, or one of its members, that cannot be what it claims: ``path``, ``member`` (or None
    for the archive as a whole) and ``reason``."""

    def __init__(self, path, member: str | None, reason: str):
        self.path, self.member, self.reason = str(path), member, reason
        where = f"{self.path}" + (f", entry {member!r}" if member else "")
        super().__init__(f"{where}: {reason}")


def _compresses(a: np.ndarray, level: int) -> bool:
    sample = np.ascontiguousarray(a).reshape(-1).view(np.uint8)[:SAMPLE_BYTES].tobytes()
    return len(sample) < 4096 or len(sample) >= SAMPLE_RATIO * len(zlib.compress(sample, level))


def write_npz(path, arrays: Mapping[str, np.ndarray], level: int = COMPRESS_LEVEL, selective: bool = True) -> None:
    """``arrays`` as ``NAME.npy`` members of a zip at ``path``, as ``np.savez_compressed`` writes them but
    deflated at ``level`` (0: stored, as ``np.savez``), and with ``selective`` only the members whose
    sample compresses by :data:`SAMPLE_RATIO` (the others stored: deflating them costs time for little)."""
    with zipfile.ZipFile(path, mode="w", compression=zipfile.ZIP_DEFLATED, compresslevel=max(level, 1)) as zf:
        for name, value in arrays.items():
            a = np.asanyarray(value)
            deflate = level > 0 and (not selective or a.dtype.hasobject or _compresses(a, level))
            zf.compression = zipfile.ZIP_DEFLATED if deflate else zipfile.ZIP_STORED  # per member
            with zf.open(f"{name}.npy", mode="w", force_zip64=True) as f:
                npy_format.write_array(f, a, allow_pickle=False)


def _available_bytes() -> int:
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return DEFAULT_MAX_BYTES


# what reading a damaged archive raises: NotImplementedError for a zip version or compression method zipfile
# does not implement (one damaged byte can claim either)
READ_ERRORS = (OSError, ValueError, EOFError, zipfile.BadZipFile, zlib.error, NotImplementedError)


def read_npz(
    path,
    kinds: Mapping[str, str] | None = None,
    default_kinds: str = "fiub",
    max_bytes: int | None = None,
) -> dict[str, np.ndarray]:
    """Every member of the archive at ``path``, each checked before it is read.

    ``kinds``: per member name, the dtype kinds allowed (``"f"`` float, ``"i"``/``"u"`` integer, ``"b"``
    bool, ``"U"`` text; numpy's ``dtype.kind``); other members take ``default_kinds``.  Object arrays
    (pickles) are never read.  ``max_bytes``: the most the arrays may hold together (default: the
    smaller of :data:`DEFAULT_MAX_BYTES` and half the memory now free).
    """
    p = Path(path)
    limit = max_bytes if max_bytes is not None else min(DEFAULT_MAX_BYTES, _available_bytes() // 2)
    kinds = kinds or {}
    out: dict[str, np.ndarray] = {}
    try:
        zf = zipfile.ZipFile(p)
    except READ_ERRORS as err:
        raise DamagedArchive(p, None, f"not a readable zip archive ({type(err).__name__}: {err})") from None
    with zf:
        infos = zf.infolist()
        total = 0
        plan: list[tuple[str, zipfile.ZipInfo, tuple, int]] = []
        for info in infos:
            name = info.filename[:-4] if info.filename.endswith(".npy") else info.filename
            if not info.filename.endswith(".npy") or "/" in name:
                raise DamagedArchive(p, info.filename, "not a .npy entry (a results archive holds only arrays)")
            if name in out or any(name == q for q, _, _, _ in plan):
                raise DamagedArchive(p, name, "appears twice")
            try:
                with zf.open(info) as f:
                    version = npy_format.read_magic(f)
                    if version == (1, 0):
                        shape, fortran, dtype = npy_format.read_array_header_1_0(f, max_header_size=10000)
                    elif version in ((2, 0), (3, 0)):
                        shape, fortran, dtype = npy_format.read_array_header_2_0(f, max_header_size=10000)
                    else:
                        raise ValueError(f"unknown .npy format version {version}")
                    header_len = f.tell()
            except (*READ_ERRORS, SyntaxError) as err:  # SyntaxError: a header's dict literal
                raise DamagedArchive(p, name, f"a damaged .npy header ({type(err).__name__}: {err})") from None
            allowed = kinds.get(name, default_kinds)
            if dtype.hasobject or dtype.kind not in allowed or dtype.fields is not None:
                what = {"f": "float", "i": "integer", "u": "unsigned", "b": "bool", "U": "text"}
                raise DamagedArchive(
                    p,
                    name,
                    f"dtype {dtype} ({'object/pickled' if dtype.hasobject else dtype.kind}); allowed: "
                    + ", ".join(what.get(k, k) for k in allowed),
                )
            if any(n < 0 for n in shape):
                raise DamagedArchive(p, name, f"a negative shape {shape}")
            count = 1
            for n in shape:
                count *= int(n)
            nbytes = count * dtype.itemsize
            if nbytes != info.file_size - header_len:
                raise DamagedArchive(
                    p,
                    name,
                    f"its header claims shape {shape} of {dtype} ({nbytes} bytes), but the entry holds "
                    f"{info.file_size - header_len} bytes of data",
                )
            total += nbytes
            if total > limit:
                raise DamagedArchive(
                    p,
                    name,
                    f"the archive's arrays need {total} bytes or more, beyond the {limit} bytes allowed "
                    "(half the free memory, at most 8 GiB)",
                )
            plan.append((name, info, (shape, fortran, dtype), header_len))
        for name, info, (shape, fortran, dtype), header_len in plan:
            try:
                with zf.open(info) as f:
                    f.seek(header_len) if f.seekable() else f.read(header_len)
                    data = f.read(count_bytes(shape, dtype))
            except READ_ERRORS as err:
                raise DamagedArchive(p, name, f"damaged data ({type(err).__name__}: {err})") from None
            if len(data) != count_bytes(shape, dtype):
                raise DamagedArchive(p, name, "truncated data")
            a = np.frombuffer(data, dtype=dtype)
            a = a.reshape(shape[::-1]).transpose() if fortran else a.reshape(shape)
            out[name] = a
    return out


def count_bytes(shape, dtype) -> int:
    n = 1
    for s in shape:
        n *= int(s)
    return n * np.dtype(dtype).itemsize


__all__ = ["write_npz", "read_npz", "DamagedArchive", "COMPRESS_LEVEL"]
