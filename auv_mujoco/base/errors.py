"""Exceptions that the CLI turns into clean messages and exit codes.

Exit codes (documented in docs/cli.md; no other leaves ``auv-track``):

* 0 -- the run completed;
* 1 -- an unexpected error (a bug, ours or a plugin's, a plugin's ``sys.exit()`` included);
* 2 -- bad input (:class:`ScenarioError`): nothing was simulated;
* 3 -- the run stopped at a failure (:class:`SimulationFailure`): a singular
  transform, a singular LOS gain, a non-finite value, a MuJoCo warning; the
  results up to that sample are still saved;
* 5 -- an operating-system error while working (the disk filled, the output
  folder became unwritable): outputs are written atomically, so the file or
  folder being written is left as it was;
* 4 -- no OpenGL backend (``render``, ``view``);
* 130 -- interrupted (SIGINT or SIGTERM).
"""

from __future__ import annotations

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
