"""Outputs written atomically: a reader sees the old file (or folder) or the new one, never a mix.

* :func:`replacing` -- one file: written to a temporary file in the same
  folder (same file system, same suffix so that writers that pick a format
  by extension still do), then ``os.replace``-d over the target.  An
  exception, ``KeyboardInterrupt`` included, removes the temporary file and
  leaves the old target untouched.
* :func:`folder` -- a whole output folder (a run's ``results.npz``,
  ``scenario.toml``, ``summary.json``): written into a temporary sibling
  folder, then swapped in with one ``renameat2(RENAME_EXCHANGE)`` where the
  kernel has it (Linux >= 3.15), else two renames.  An earlier folder is
  replaced as a whole, so its stale ``figures/`` and video go with it; the
  caller is told.  Two concurrent writers to one folder leave one of the
  two complete results.
* :func:`check_output_folder` / :func:`check_output_file` -- run before
  anything is simulated: the path is usable (a folder, not a file; its
  parent writable; an existing folder holds only what the command itself
  writes), else :class:`~auv_mujoco.base.errors.ScenarioError` (exit 2).

An :class:`OSError` raised while writing (the disk filled) is re-raised naming
the target (``DIR/results.npz``), not the temporary path that is gone by
then; the CLI reports it with exit 5 (:func:`auv_mujoco.cli.main.main`).

A process killed with SIGKILL mid-write may leave a hidden
``.NAME.partial-*`` sibling; it is never read, and a later write of the same
target removes it once it is an hour old (a younger one may be a concurrent
writer's).
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import errno
import os
import shutil
import tempfile
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path

from .errors import ScenarioError, check_not_interrupted

PARTIAL = ".partial-"


def _temp_name(target: Path) -> str:
    return f".{target.name}{PARTIAL}"


@contextlib.contextmanager
def _naming_target(tmp: Path, target: Path) -> Iterator[None]:
    """An OSError raised inside, as a reader should see it: naming ``target`` (or the file inside it) where
    it named the temporary path ``tmp``, or nothing (a write that ran out of space names no file)."""
    try:
        yield
    except OSError as err:
        where = target if err.filename is None else _inside(err.filename, tmp, target)
        if where is None:
            raise  # it names another path: as it is
        raise OSError(err.errno, err.strerror or str(err), str(where)) from err  # errno picks the subclass


def _inside(name, tmp: Path, target: Path) -> Path | None:
    """``name``'s place under ``target`` if it is ``tmp`` or a path inside it, else None."""
    try:
        return target / Path(os.fsdecode(name)).relative_to(tmp)
    except (TypeError, ValueError):
        return None


@contextlib.contextmanager
def replacing(path, mode: int = 0o644) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success move it over ``path``."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=_temp_name(target), suffix=target.suffix, dir=target.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        with _naming_target(tmp_path, target):
            yield tmp_path
        check_not_interrupted()  # an interrupt that something swallowed still keeps the earlier file
        os.chmod(tmp_path, mode)
        os.replace(tmp_path, target)
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp_path.unlink()


def write_text(path, text: str) -> Path:
    with replacing(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)


def write_bytes(path, data: bytes) -> Path:
    with replacing(path) as tmp:
        tmp.write_bytes(data)
    return Path(path)


_RENAME_EXCHANGE = 2
_AT_FDCWD = -100


def _exchange(a: Path, b: Path) -> bool:
    """Atomically swap two paths (Linux renameat2); False where unsupported."""
    name = ctypes.util.find_library("c")
    if not name:
        return False
    try:
        libc = ctypes.CDLL(name, use_errno=True)
        fn = libc.renameat2
    except (OSError, AttributeError):
        return False
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    if fn(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    err = ctypes.get_errno()
    # unsupported here (old kernel, file system), or the target vanished (another writer is swapping):
    # the caller falls back or retries
    if err in (errno.ENOSYS, errno.EINVAL, errno.EOPNOTSUPP, errno.ENOENT):
        return False
    raise OSError(err, os.strerror(err), str(b))


STALE_AFTER_S = 3600.0  # a partial sibling this old is a killed writer's, not a concurrent one's


def _remove_stale_partials(target: Path) -> None:
    import time

    for p in target.parent.glob(_temp_name(target) + "*"):
        with contextlib.suppress(OSError):
            if time.time() - p.stat().st_mtime > STALE_AFTER_S:
                shutil.rmtree(p) if p.is_dir() else p.unlink()


@contextlib.contextmanager
def folder(path, report: Callable[[str], None] | None = None) -> Iterator[Path]:
    """Yield a temporary sibling folder; on success it becomes ``path`` as a unit.

    ``report`` (if given) is called with a message when an earlier folder
    is replaced.
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    _remove_stale_partials(target)
    tmp = Path(tempfile.mkdtemp(prefix=_temp_name(target), dir=target.parent))
    try:
        with _naming_target(tmp, target):
            yield tmp
        check_not_interrupted()  # an interrupt that something swallowed still keeps the earlier folder
        os.chmod(tmp, 0o755)
        replaced = _swap_in(tmp, target)
        if replaced is not None and report is not None:
            gone = sorted(p.name for p in replaced.iterdir() if p.name not in {q.name for q in target.iterdir()})
            note = f" (removed its stale {', '.join(gone)})" if gone else ""
            report(f"replaced the earlier results in {target}/{note}")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _swap_in(tmp: Path, target: Path) -> Path | None:
    """Move ``tmp`` to ``target``; return the old folder (now at ``tmp``) or None."""
    for _ in range(100):
        if not target.exists():
            try:
                os.rename(tmp, target)
                return None
            except OSError as err:
                if err.errno not in (errno.EEXIST, errno.ENOTEMPTY):
                    raise
                continue  # another writer got there first: swap with it
        if _exchange(tmp, target):
            return tmp
        if not target.exists():
            continue
        # no renameat2: move the old one aside, then ours in (a reader may see neither for an instant)
        aside = Path(tempfile.mkdtemp(prefix=_temp_name(target), dir=target.parent))
        os.rmdir(aside)
        try:
            os.rename(target, aside)
        except FileNotFoundError:
            continue
        try:
            os.rename(tmp, target)
        except OSError:
            os.rename(aside, tmp)
            continue
        os.rename(aside, tmp)
        return tmp
    raise OSError(errno.EBUSY, "could not replace the folder (too many concurrent writers)", str(target))


def _writable_dir(d: Path) -> str | None:
    """None if files can be created in ``d``, else the reason."""
    try:
        fd, probe = tempfile.mkstemp(prefix=".auv-write-check-", dir=d)
    except OSError as err:
        return err.strerror or str(err)
    os.close(fd)
    os.unlink(probe)
    return None


def _existing_ancestor(p: Path) -> Path:
    p = p.absolute()
    while not p.exists():
        p = p.parent
    return p


def check_output_folder(path, field: str = "--out", known: Iterable[str] | None = ()) -> Path:
    """Refuse (exit 2) an output folder that cannot be written as a unit.

    ``known``: the names the command writes there; an existing folder may
    hold only those (and an earlier run's ``figures/`` and videos), so that
    replacing it never deletes anything the command did not write.  None:
    the folder is written file by file (not replaced), anything may be there.
    """
    text = str(path)
    if not text.strip():
        raise ScenarioError(field, text, "a folder path (an empty path is not one)")
    p = Path(text)
    if p.exists() and not p.is_dir():
        raise ScenarioError(field, text, "a folder (this path is a file)")
    if known is not None and p.exists() and p.resolve() in (Path.cwd().resolve(), *Path.cwd().resolve().parents):
        raise ScenarioError(
            field, text, "a folder of its own (not the working directory or one above it); it is replaced as a whole"
        )
    anc = _existing_ancestor(p if not p.exists() else p.parent)
    if not anc.is_dir():
        raise ScenarioError(field, text, f"a path under a folder ({anc} is a file)")
    why = _writable_dir(anc)
    if why:
        raise ScenarioError(field, text, f"a writable location ({anc}: {why})")
    if p.is_dir() and known is not None:
        allowed = set(known) | {"figures"}
        other = sorted(
            q.name
            for q in p.iterdir()
            if q.name not in allowed and not q.name.endswith(".mp4") and PARTIAL not in q.name
        )
        if other:
            shown = ", ".join(other[:5]) + (", ..." if len(other) > 5 else "")
            raise ScenarioError(
                field,
                text,
                "a new or empty folder, or one this command wrote earlier "
                f"(it holds {shown}, which replacing it would delete)",
            )
    return p


def check_output_file(path, field: str = "--out", suffixes: Iterable[str] | None = None) -> Path:
    """Refuse (exit 2) an output file path that cannot be written."""
    text = str(path)
    if not text.strip():
        raise ScenarioError(field, text, "a file path (an empty path is not one)")
    p = Path(text)
    if p.is_dir() or text.endswith(("/", os.sep)):
        raise ScenarioError(field, text, "a file path (this is a folder)")
    if suffixes is not None:
        suffixes = tuple(suffixes)
        if p.suffix.lower() not in suffixes:
            raise ScenarioError(field, text, "a file name ending in " + " or ".join(suffixes))
    anc = _existing_ancestor(p.parent)
    if not anc.is_dir():
        raise ScenarioError(field, text, f"a path under a folder ({anc} is a file)")
    why = _writable_dir(anc)
    if why:
        raise ScenarioError(field, text, f"a writable location ({anc}: {why})")
    return p


__all__ = ["replacing", "write_text", "write_bytes", "folder", "check_output_folder", "check_output_file"]
