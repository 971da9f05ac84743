"""Atomic output files: each is written beside its destination, then renamed over it.

A reader (or a crash) never sees a half-written table or figure, and
nothing is written outside the destination's folder."""

from __future__ import annotations

import os
from pathlib import Path


def _temporary(path: Path) -> Path:
    return path.with_name(f".{path.name}.{os.getpid()}.tmp")


def write_text(path, text: str) -> Path:
    path = Path(path)
    tmp = _temporary(path)
    try:
        tmp.write_text(text)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


def write_with(path, writer) -> Path:
    """``writer(tmp_path)`` writes the file (a figure, a CSV); it then replaces ``path``."""
    path = Path(path)
    tmp = _temporary(path)
    try:
        writer(tmp)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


def check_out(value, default: str) -> Path:
    """The --out folder (created); a path that is an existing file is bad input."""
    from ..errors import ScenarioError

    out = Path(value) if value else Path(default)
    if out.exists() and not out.is_dir():
        raise ScenarioError("--out", str(out), "a folder (this path is an existing file)")
    return out
