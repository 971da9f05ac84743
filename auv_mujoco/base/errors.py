"""Exceptions that the CLI turns into clean messages and exit codes.

Exit codes (documented in docs/cli.md; no other leaves ``auv-track``):

* 0 -- the run completed;
* 1 -- an unexpected error (a bug, ours or a plugin's, a plugin's ``sys.exit()`` included);
* 2 -- bad input (:class:`ScenarioError`): nothing was simulated;
* 3 -- the run stopped at a failure (:class:`SimulationFailure`): a singular
  transform, a singular LOS gain, a non-finite value, a MuJoCo warning; the
  results up to that sample are still saved;
  a study whose worker or scheduler was lost, or that was interrupted, stops
  with exit 3 too (:class:`WorkLost`): its finished chunks are kept, and
  rerunning the same command finishes it;
* 5 -- an operating-system error while working (the disk filled, the output
  folder became unwritable): outputs are written atomically, so the file or
  folder being written is left as it was;
* 4 -- no OpenGL backend (``render``, ``view``);
* 130 -- interrupted (SIGINT or SIGTERM).
"""

from __future__ import annotations

import threading
from pathlib import Path

EXIT_OK = 0
EXIT_INTERNAL = 1  # an unexpected error: a bug (ours, or a plugin's), never bad input
EXIT_BAD_INPUT = 2
EXIT_RUN_FAILED = 3
EXIT_NO_GL = 4  # render / view: no OpenGL backend (or display) that works; the message names what to install
EXIT_OS_ERROR = 5
EXIT_INTERRUPTED = 130  # SIGINT or SIGTERM


class ScenarioError(ValueError):
    """A scenario field is missing, of the wrong type or out of range.

    ``field`` is the dotted key (``controller.lambda1``), ``value`` the
    offending value and ``allowed`` a human-readable description of the
    allowed range or choices.
    """

    def __init__(self, field: str, value, allowed: str, source: str | None = None):
        self.field = field
        self.value = value
        self.allowed = allowed
        self.source = source
        where = f" in {source}" if source else ""
        super().__init__(f"{field} = {value!r}{where}: {allowed}")

    def __reduce__(self):
        # picklable with its fields, so that one raised in a worker process reaches the CLI as itself
        # (exit 2) instead of breaking the pool
        return (type(self), (self.field, self.value, self.allowed, self.source))


class OutputFolderError(ScenarioError):
    """An output folder holds files that the writer did not write (its manifest does not name them, or names
    another command): refused before anything is written, and nothing in it is changed."""


class SimulationFailure(Exception):
    """A run stopped at a singular or non-finite quantity.

    ``channel`` is ``"u"``, ``"q"``, ``"r"`` (the controlled channel whose
    quantity failed) or ``"plant"``; ``time`` is filled in by the loop.
    """

    def __init__(self, channel: str, reason: str, time: float | None = None):
        self.channel = channel
        self.reason = reason
        self.time = time
        super().__init__(f"t = {time} s, channel {channel}: {reason}")

    def __reduce__(self):
        return (type(self), (self.channel, self.reason, self.time))

    def as_dict(self) -> dict:
        return {"time": self.time, "channel": self.channel, "reason": self.reason}


class WorkLost(RuntimeError):
    """A study stopped before all its chunks were done (a worker or the scheduler was lost, or the work
    was interrupted): ``done`` of ``total`` chunks are kept in ``folder`` for a rerun."""

    def __init__(self, why: str, done: int, total: int, folder: Path | None):
        self.why, self.done, self.total, self.folder = why, done, total, folder
        kept = (
            f"the {done} finished chunk(s) of {total} are kept in {folder}/: rerun the same command to finish "
            "the study without redoing them"
            if folder is not None and done
            else f"{done} of {total} chunks had finished"
        )
        super().__init__(f"{why}; {kept}" if total else why)

    def __reduce__(self):
        return (type(self), (self.why, self.done, self.total, self.folder))


INTERRUPTED = threading.Event()
"""Set by the CLI's SIGINT handler (:func:`auv_mujoco.cli.main.main`) when Ctrl-C arrives, before it raises
KeyboardInterrupt: if that exception is swallowed on its way up (a library that catches it while it
compiles or inside a C callback), the interrupt is still known, and the atomic writers refuse to replace
earlier results after it (:func:`check_not_interrupted`)."""


def check_not_interrupted() -> None:
    """Raise KeyboardInterrupt if an interrupt arrived (exit 130; nothing is replaced)."""
    if INTERRUPTED.is_set():
        raise KeyboardInterrupt
