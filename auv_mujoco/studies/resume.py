"""Resumable studies: each finished chunk is kept on disk until the study's outputs are saved.

A study of thousands of runs on a cluster outlives its workers: one is
killed (out of memory, a pre-empted machine), the scheduler goes, the user
presses Ctrl-C.  Before this, everything finished was lost with it.  Now
:func:`auv_mujoco.studies.montecarlo.execute` writes every chunk's result, as
it arrives, into the output folder's ``.resume/`` (one ``.npz`` of its
arrays and one ``.json`` of the rest, each written atomically; never a
pickle, so loading one runs no code), and a rerun of the same command finds
the chunks it already has and submits only the others.

A chunk is found by a hash of its task (the scenario, the runs' draws, the
log stride, the engine): a rerun with any other input computes anew, and
what it finds of an earlier, different study is not used.  A file that
cannot be read (cut short by a full disk, say) is recomputed.  The folder
is removed as soon as every chunk is done, before the outputs are written,
so a completed study leaves no ``.resume/`` and the earlier results in the
output folder are, until then, as they were (a stopped study adds only its
``.resume/`` to them).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import shutil
from pathlib import Path

import numpy as np

from ..base.atomic import SCRATCH, record
from ..base.errors import WorkLost  # noqa: F401  (raised by montecarlo.execute with this folder)

FOLDER = SCRATCH  # the output folder's scratch folder (base.atomic: named in its manifest, all the command's)


def _plain(value):
    if isinstance(value, np.ndarray):
        return {"__array__": value.dtype.str, "shape": list(value.shape), "data": value.ravel().tolist()}
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"{type(value).__name__} in a task")


def task_key(task) -> str:
    """A hash of everything a chunk's result depends on (its task, canonically encoded)."""
    text = json.dumps(task, sort_keys=True, default=_plain, allow_nan=True)
    return hashlib.sha1(text.encode()).hexdigest()[:20]


class Store:
    """The finished chunks of one study in ``folder`` (None: nothing kept); ``kind``: the command whose
    output folder holds it (the folder's own manifest names it, so that the next check of the output
    folder finds it the command's own; the output folder's manifest, and its earlier results, are left
    as they were until the outputs are saved)."""

    def __init__(self, folder, kind: str = "montecarlo"):
        self.folder = None if folder is None else Path(folder)
        self.kind = kind
        self._created_parent = False

    def _paths(self, task) -> tuple[Path, Path]:
        assert self.folder is not None
        key = task_key(task)
        return self.folder / f"chunk-{key}.npz", self.folder / f"chunk-{key}.json"

    def load(self, task):
        """The kept result of ``task``, or None (none kept, or unreadable: computed anew)."""
        if self.folder is None:
            return None
        arrays_path, rest_path = self._paths(task)
        if not (arrays_path.is_file() and rest_path.is_file()):
            return None
        try:
            result = json.loads(rest_path.read_text())
            with np.load(arrays_path, allow_pickle=False) as z:
                for name in z.files:
                    result[name] = z[name]
            for name in result.pop("__none__", []):
                result[name] = None
            return result
        except (OSError, ValueError, KeyError, EOFError) as err:  # damaged: recomputed
            import warnings

            warnings.warn(f"a kept chunk {arrays_path.name} is unreadable ({err}); computing it anew", stacklevel=2)
            return None

    def keep(self, task, result: dict) -> dict:
        """Keep ``result`` of ``task`` and return it as a rerun will load it (the same plain values: a
        resumed study's tables are those of one that ran through); a result that is not plain data is not
        kept, and a failed write only means it is not kept."""
        if self.folder is None:
            return result
        arrays = {k: v for k, v in result.items() if isinstance(v, np.ndarray)}
        rest = {k: v for k, v in result.items() if not isinstance(v, np.ndarray) and v is not None}
        rest["__none__"] = [k for k, v in result.items() if v is None]
        try:
            text = json.dumps(rest, default=_plain, allow_nan=True)
        except TypeError:
            return result
        self._write(task, arrays, text)
        plain = json.loads(text)
        for name in plain.pop("__none__"):
            plain[name] = None
        plain.update(arrays)
        return plain

    def _write(self, task, arrays: dict, text: str) -> None:
        arrays_path, rest_path = self._paths(task)
        folder = self.folder
        assert folder is not None
        try:
            if not folder.parent.exists():
                self._created_parent = True
            record(folder, [], self.kind)  # the folder with a manifest of its own: this command's scratch
            for path, write in (
                (arrays_path, lambda f: np.savez(f, **arrays)),
                (rest_path, lambda f: f.write(text.encode())),
            ):
                partial = path.with_name(f".{path.name}.partial-{os.getpid()}")
                with open(partial, "wb") as f:
                    write(f)
                os.replace(partial, path)  # atomic: a chunk is there whole or not at all
        except OSError:  # a full disk: the study goes on, this chunk is simply not kept
            return

    def clear(self) -> None:
        """Remove the kept chunks (the study computed everything: its outputs are written next); an output
        folder this store created, left empty, goes too, so that a save that then fails leaves the output
        folder as it was."""
        if self.folder is None or not self.folder.is_dir():
            return
        shutil.rmtree(self.folder, ignore_errors=True)
        if self._created_parent:
            with contextlib.suppress(OSError):
                self.folder.parent.rmdir()  # only if empty

    def count(self) -> int:
        return 0 if self.folder is None or not self.folder.is_dir() else len(list(self.folder.glob("chunk-*.json")))
