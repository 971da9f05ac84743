"""Outputs written atomically, and never over anything their writer did not write.

* :func:`replacing` -- one file: written to a temporary file in the same
  folder (same file system, same suffix so that writers that pick a format
  by extension still do), then ``os.replace``-d over the target.  An
  exception, ``KeyboardInterrupt`` included, removes the temporary file and
  leaves the old target untouched.  A symbolic link is followed.
* :func:`folder` -- a whole output folder (a run's ``results.npz``,
  ``scenario.toml``, ``summary.json``): written into a temporary sibling
  folder with a ``manifest.json`` naming its writer's kind and every file, then
  swapped in with one ``renameat2(RENAME_EXCHANGE)`` where the kernel has it
  (Linux >= 3.15), else two renames.  An earlier folder of the same kind is
  replaced as a whole (with the outputs derived from it, :data:`DERIVED_KINDS`:
  a run's ``figures/`` and video); the caller is told.  Two concurrent writers
  to one folder leave one of the two complete results.
* :func:`record` / :func:`note` -- a folder written file by file (``reproduce``,
  ``openloop``, ``robustness``): each name goes into its manifest before the
  file is written, so a writer killed half-way leaves nothing unnamed.
* :func:`check_output_folder` / :func:`check_output_file` -- run before
  anything is simulated: the path is usable (a folder, not a file; writable;
  names the file system can hold; a symbolic link that leads somewhere), and an
  existing folder holds only what writers of the command's kind wrote there
  (:func:`foreign_entries`, its sub-folders with manifests of their own
  included), else :class:`~auv_mujoco.base.errors.ScenarioError` /
  :class:`~auv_mujoco.base.errors.OutputFolderError` (exit 2).  :func:`folder`
  checks again on entry and just before the swap, so the library's ``save()``
  keeps the rule too.

An :class:`OSError` raised while writing (the disk filled) is re-raised naming
the target (``DIR/results.npz``), not the temporary path that is gone by
then; the CLI reports it with exit 5 (:func:`auv_mujoco.cli.main.main`).

A process killed with SIGKILL mid-write may leave a hidden
``.NAME.partial-*`` sibling; it is never read, and a later write of the same
target removes it once it is an hour old (a younger one may be a concurrent
writer's).  Inside a folder such a file counts as foreign (its name could be
anyone's): the folder is refused until it is removed.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import errno
import json
import os
import shutil
import tempfile
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path

from .errors import OutputFolderError, ScenarioError, check_not_interrupted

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
    """Yield a temporary path beside ``path``; on success move it over ``path`` (a symbolic link is
    followed: the file it names is replaced, the link stays)."""
    target = _real_target(Path(path), "path")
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
def folder(
    path,
    report: Callable[[str], None] | None = None,
    *,
    kind: str,
    command: str | None = None,
    field: str = "directory",
    legacy: Legacy = (),
) -> Iterator[Path]:
    """Yield a temporary sibling folder; on success it becomes ``path`` as a unit, with a manifest naming
    ``kind`` (``command``: the command that wrote it, default ``kind``) and every file written.

    An existing folder holding anything a ``kind`` writer did not write (:func:`check_output_folder`) is
    refused with :class:`~auv_mujoco.base.errors.OutputFolderError` before anything is written, and again
    just before it would be replaced (what appeared meanwhile is not deleted either).  A symbolic link is
    followed: the folder it names is replaced, the link stays.  ``report`` (if given) is called with a
    message when an earlier folder is replaced.
    """
    target = _real_target(Path(path), field)
    check_output_folder(target, kind, field, legacy)
    target.parent.mkdir(parents=True, exist_ok=True)
    _remove_stale_partials(target)
    tmp = Path(tempfile.mkdtemp(prefix=_temp_name(target), dir=target.parent))
    try:
        with _naming_target(tmp, target):
            yield tmp
            (tmp / MANIFEST).write_text(_manifest_doc(kind, command, _files_written(tmp, kind)), encoding="utf-8")
        check_not_interrupted()  # an interrupt that something swallowed still keeps the earlier folder
        os.chmod(tmp, 0o755)
        if target.is_dir():
            check_output_folder(target, kind, field, legacy)
        note(target, kind, is_folder=True)  # a run's figures/ in the run's folder: named in its manifest
        replaced = _swap_in(tmp, target)
        if replaced is not None and report is not None:
            gone = sorted(p.name for p in replaced.iterdir() if p.name not in {q.name for q in target.iterdir()})
            note_text = f" (removed its stale {', '.join(gone)})" if gone else ""
            report(f"replaced the earlier results in {target}/{note_text}")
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


# ------------------------------------------------------------------ the output-folder policy
MANIFEST = "manifest.json"
# a command's scratch folder inside its output folder (a stopped study's finished chunks, studies/resume.py):
# made with a manifest of its own naming the command, everything in it is that command's (its files come
# and go as chunks finish, a killed writer's partials included), and it goes with the folder when the
# outputs are saved; the output folder's own manifest is not touched until then
SCRATCH = ".resume"
MANIFEST_FORMAT = "auv-mujoco output folder"
MANIFEST_VERSION = 1
# A folder of the key's kind may also hold the outputs of these kinds, derived from its own data: a run
# folder its figures/ and its video (stale once the run is replaced, so they go with it, and the message
# says so); a study folder its runs' folders and its figures.  Anything else is another command's.
DERIVED_KINDS: dict[str, tuple[str, ...]] = {
    "run": ("figures", "render"),
    "reproduce": ("run", "figures"),
}
# room a name needs beyond itself: the temporary sibling ".NAME.partial-XXXXXXXX" (+ a suffix of up to 8)
_TEMP_ROOM = 1 + len(PARTIAL) + 8 + 8


class _Invalid:
    """A ``manifest.json`` that is not ours: a foreign file like any other."""


_INVALID = _Invalid()


def _allowed(kind: str) -> set[str]:
    return {kind, *DERIVED_KINDS.get(kind, ())}


def read_manifest(directory) -> dict | None:
    """The folder's manifest ({"format", "version", "kind", "command", "files": {relative name: kind}}),
    or None where it has none or one that is not ours."""
    m = _manifest(Path(directory))
    return m if isinstance(m, dict) else None


def _manifest(d: Path) -> dict | _Invalid | None:
    f = d / MANIFEST
    try:
        if f.is_symlink() or (f.exists() and not f.is_file()):
            return _INVALID
        if not f.exists():
            return None
        m = json.loads(f.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError):
        return _INVALID
    files = m.get("files") if isinstance(m, dict) else None
    if not (
        isinstance(m, dict)
        and m.get("format") == MANIFEST_FORMAT
        and isinstance(m.get("kind"), str)
        and isinstance(files, dict)
        and all(isinstance(k, str) and isinstance(v, str) for k, v in files.items())
    ):
        return _INVALID
    return m


def _command(m: dict) -> str:
    return str(m.get("command") or f"auv-track {m['kind']}")


Legacy = Iterable[str] | Callable[[str], bool]


def _legacy_test(legacy: Legacy) -> Callable[[str], bool]:
    return legacy if callable(legacy) else frozenset(legacy).__contains__


def foreign_entries(directory, kind: str, legacy: Legacy = ()) -> list[str]:
    """What folder ``directory`` holds that a writer of ``kind`` did not write (relative names, ``/`` after a
    folder's; a folder written by another command is one entry).  ``legacy``: the names (or a test of a
    relative name) that a folder without a manifest, written before manifests existed, may hold."""
    d = Path(directory)
    m = _manifest(d)
    found: list[str] = []
    if isinstance(m, dict) and m["kind"] != kind:
        return [f"(the results of `{_command(m)}`)"]
    if m is _INVALID:
        found.append(MANIFEST + " (not an auv-track manifest)")
    files: dict[str, str] = m["files"] if isinstance(m, dict) else {}
    is_legacy = _legacy_test(legacy) if m is None else (lambda name: False)
    allowed = _allowed(kind)

    def owned(rel: str) -> bool:
        return files.get(rel) in allowed or is_legacy(rel)

    def walk(sub: Path, rel: str) -> None:
        try:
            entries = sorted(os.scandir(sub), key=lambda e: e.name)
        except OSError as err:
            found.append(f"{rel or '.'} (unreadable: {err.strerror})")
            return
        if not entries and rel and not owned(rel):
            found.append(rel)
        for e in entries:
            r = rel + e.name
            if r == MANIFEST or _is_write_probe(e):  # a killed writer's .NAME.partial-* is refused too: its name
                continue  # could be anyone's
            if r == SCRATCH and e.is_dir(follow_symlinks=False):
                own = _manifest(Path(e.path))
                if isinstance(own, dict) and own["kind"] in allowed:
                    continue
            if e.is_dir(follow_symlinks=False):
                own = _manifest(Path(e.path))
                if own is not None:  # a folder of its own (a study's run): checked by its own manifest
                    owner = files.get(r + "/")
                    if owner is None and is_legacy(r + "/") and isinstance(own, dict):
                        owner = own["kind"]
                    if owner not in allowed:
                        found.append(r + "/")
                    else:
                        found.extend(r + "/" + x for x in foreign_entries(e.path, owner))
                elif files.get(r + "/") in allowed and not os.listdir(e.path):
                    continue  # an empty folder it wrote
                else:
                    walk(Path(e.path), r + "/")
            elif not owned(r):
                found.append(r)

    walk(d, "")
    return found


def _manifest_doc(kind: str, command: str | None, files: dict[str, str]) -> str:
    doc = {
        "format": MANIFEST_FORMAT,
        "version": MANIFEST_VERSION,
        "kind": kind,
        "command": command or kind,
        "files": dict(sorted(files.items())),
    }
    return json.dumps(doc, indent=2) + "\n"


def _files_written(d: Path, kind: str) -> dict[str, str]:
    """Every file a writer put in ``d`` (relative names), a folder with a manifest of its own as one entry."""
    files: dict[str, str] = {}
    for sub, dirs, names in os.walk(d):
        rel = Path(sub).relative_to(d).as_posix()
        rel = "" if rel == "." else rel + "/"
        for name in list(dirs):
            own = _manifest(Path(sub) / name)
            if isinstance(own, dict):
                files[rel + name + "/"] = own["kind"]
                dirs.remove(name)
            elif not os.listdir(Path(sub) / name):
                files[rel + name + "/"] = kind
        files.update({rel + name: kind for name in names if rel + name != MANIFEST})
    return files


def record(directory, names: Iterable[str], kind: str, command: str | None = None) -> None:
    """Add ``names`` (relative; a folder's ending in ``/``) to the folder's manifest as written by ``kind``,
    before they are written, so that a writer killed half-way leaves no file the manifest does not name.
    Creates the folder and its manifest where there is none; refuses (OutputFolderError) a folder whose
    manifest is another command's."""
    d = _real_target(Path(directory), "directory")
    d.mkdir(parents=True, exist_ok=True)
    m = _manifest(d)
    if m is _INVALID or (isinstance(m, dict) and kind not in _allowed(m["kind"])):
        raise OutputFolderError(
            "directory",
            str(directory),
            f"a folder {kind} results may be written into (its {MANIFEST} is another command's)",
        )
    # a folder without a manifest has passed check_output_folder (its files are an earlier version's of
    # this command): they are adopted, so that the next check finds them named
    owner, files = (m["kind"], m["files"]) if isinstance(m, dict) else (kind, _files_written(d, kind))
    new = {n: kind for n in names if n not in files}
    if m is None or new:
        files.update(new)
        cmd = m.get("command") if isinstance(m, dict) else command
        write_text(d / MANIFEST, _manifest_doc(owner, cmd, files))


def note(path, kind: str, is_folder: bool = False) -> None:
    """Record the file (or folder) ``path`` in its folder's manifest where that folder is a results folder
    that ``kind``'s outputs belong in (a video of a run in the run's folder); elsewhere nothing."""
    p = Path(path)
    m = _manifest(p.parent)
    if isinstance(m, dict) and kind in _allowed(m["kind"]):
        record(p.parent, [p.name + ("/" if is_folder else "")], kind)


WRITE_PROBE = ".auv-write-check-"


def _is_write_probe(entry: os.DirEntry) -> bool:
    """``entry`` is another command's :func:`_writable_dir` probe: an empty file of that name, there for the
    instant between its creation and its removal (two commands checking one folder at once see each other's),
    or left by a command killed in that instant."""
    try:
        return entry.name.startswith(WRITE_PROBE) and entry.is_file(follow_symlinks=False) and not entry.stat().st_size
    except OSError:
        return True  # removed while looked at: it was one


def _writable_dir(d: Path) -> str | None:
    """None if files can be created in ``d``, else the reason."""
    if not os.access(d, os.W_OK | os.X_OK):
        return "not writable (permission denied)"
    try:
        fd, probe = tempfile.mkstemp(prefix=WRITE_PROBE, dir=d)
    except OSError as err:
        return err.strerror or str(err)
    os.close(fd)
    with contextlib.suppress(FileNotFoundError):  # a concurrent command replaced the folder, probe and all
        os.unlink(probe)
    return None


def _existing_ancestor(p: Path) -> Path:
    p = p.absolute()
    while not (p.exists() or p.is_symlink()):
        p = p.parent
    return p


def _name_max(d: Path) -> tuple[int, int]:
    try:
        return os.pathconf(d, "PC_NAME_MAX"), os.pathconf(d, "PC_PATH_MAX")
    except (OSError, ValueError):
        return 255, 4096


def _check_names(text: str, field: str, what: str) -> None:
    """Exit 2 for a name the file system cannot hold (checked before any other look at the path: a look
    at a too-long name raises)."""
    p = Path(text).absolute()
    anc = Path(p.anchor)
    for part in p.parts[1:]:  # the deepest ancestor that exists, found without touching too-long names
        if len(os.fsencode(part)) > 255:
            break
        try:
            if not (anc / part).is_dir():
                break
        except OSError:
            break
        anc = anc / part
    name_max, path_max = _name_max(anc)
    for part in p.parts[1:]:
        if len(os.fsencode(part)) > name_max - _TEMP_ROOM:
            raise ScenarioError(
                field,
                text,
                f"a {what} whose names are at most {name_max - _TEMP_ROOM} bytes each (the file system allows "
                f"{name_max}; a temporary sibling's name needs {_TEMP_ROOM} more)",
            )
    if len(os.fsencode(str(p))) > path_max - 2 * name_max:
        raise ScenarioError(field, text, f"a {what} path of at most {path_max - 2 * name_max} bytes")


def _real_target(p: Path, field: str) -> Path:
    """Follow a symbolic link (never replace it): the folder it names; a dangling one is refused."""
    if p.is_symlink():
        if not p.exists():
            raise ScenarioError(
                field,
                str(p),
                f"an existing folder or a new path (this is a link to {os.readlink(p)}, which does not exist)",
            )
        return p.resolve()
    return p


def check_output_folder(path, kind: str, field: str = "--out", legacy: Legacy = ()) -> Path:
    """Refuse (exit 2), before any work, an output folder that cannot be written, or that holds anything a
    writer of ``kind`` did not write; return the path.

    The rule (docs/cli.md, "Output folders"): each folder the commands write holds a ``manifest.json``
    naming the command and the files it wrote.  An existing folder is accepted only if everything in it
    is named there, by this kind or a kind whose outputs belong with it (:data:`DERIVED_KINDS`); its
    folders with a manifest of their own (a study's runs) are checked by theirs.  A folder without a
    manifest may hold only ``legacy`` names (the files an earlier version of the command wrote).  A
    symbolic link is followed; a dangling one is refused.  Nothing is changed here.
    """
    text = str(path)
    if not text.strip():
        raise ScenarioError(field, text, "a folder path (an empty path is not one)")
    _check_names(text, field, "folder")
    p = Path(text)
    real = _real_target(p, field)
    if real.exists() and not real.is_dir():
        raise ScenarioError(field, text, "a folder (this path is a file)")
    if real.exists() and real.resolve() in (Path.cwd().resolve(), *Path.cwd().resolve().parents):
        raise ScenarioError(
            field, text, "a folder of its own (not the working directory or one above it); it is replaced as a whole"
        )
    anc = _existing_ancestor(real.parent if real.exists() else real)
    if not anc.is_dir():
        raise ScenarioError(field, text, f"a path under a folder ({anc} is a file)")
    for d in (anc, real) if real.is_dir() else (anc,):
        why = _writable_dir(d)
        if why:
            raise ScenarioError(field, text, f"a writable location ({d}: {why})")
    if real.is_dir():
        other = foreign_entries(real, kind, legacy)
        if other:
            other = [x[1:-1] if x.startswith("(") else x.replace("/(", "/ (") for x in other]
            shown = ", ".join(other[:5]) + (f", ... ({len(other)} in all)" if len(other) > 5 else "")
            raise OutputFolderError(
                field,
                text,
                f"a new or empty folder, or one `auv-track` wrote {kind} results into (it holds {shown}, "
                "which this command did not write; nothing in it was changed)",
            )
    return p


def check_output_file(path, field: str = "--out", suffixes: Iterable[str] | None = None) -> Path:
    """Refuse (exit 2) an output file path that cannot be written."""
    text = str(path)
    if not text.strip():
        raise ScenarioError(field, text, "a file path (an empty path is not one)")
    _check_names(text, field, "file")
    p = Path(text)
    if p.is_symlink() and not p.exists():
        raise ScenarioError(field, text, f"a file path (this is a link to {os.readlink(p)}, which does not exist)")
    if p.exists() and not (p.is_file() or p.is_dir()):
        raise ScenarioError(field, text, "a regular file path (this is a device, pipe or socket)")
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


__all__ = [
    "replacing",
    "write_text",
    "write_bytes",
    "folder",
    "check_output_folder",
    "check_output_file",
    "record",
    "note",
    "read_manifest",
    "foreign_entries",
    "MANIFEST",
]
