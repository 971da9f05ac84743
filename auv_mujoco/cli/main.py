"""``auv-track``: the command-line interface.

Each subcommand is a module in ``auv_mujoco/cli/commands/`` exposing ``NAME``,
``HELP``, ``add_arguments(parser)`` and ``main(args) -> int``; they are
found by listing that package, so adding a command touches no other file.

Exit codes: 0 completed, 2 bad input (no traceback; found before anything is
simulated or written), 3 a run stopped at a failure (its results are still
saved; a study whose worker or scheduler was lost: its finished chunks are
kept, and the same command finishes it), 5 an operating-system error while working (an OSError from any
command, after simulating too: the disk filled), 130 interrupted.  See
:mod:`auv_mujoco.base.errors`.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
from concurrent.futures import BrokenExecutor, CancelledError

from .. import __version__
from ..base.errors import EXIT_BAD_INPUT, EXIT_OS_ERROR, EXIT_RUN_FAILED, INTERRUPTED, ScenarioError, WorkLost


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # argparse's own usage errors are bad input too: exit 2
        self.print_usage(sys.stderr)
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message}\n")


def commands():
    from . import commands as pkg

    found = []
    for info in sorted(pkgutil.iter_modules(pkg.__path__), key=lambda i: i.name):
        if info.name.startswith("_"):
            continue
        module = importlib.import_module(f"{pkg.__name__}.{info.name}")
        if hasattr(module, "NAME"):
            found.append(module)
    order = {"run": 0}
    return sorted(found, key=lambda m: (order.get(m.NAME, 1), m.NAME))


def build_parser():
    parser = _Parser(
        prog="auv-track",
        description="Event-triggered predefined-time H-infinity AUV tracking (analytic and MuJoCo plants).",
    )
    parser.add_argument("--version", action="version", version=f"auv-mujoco {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for module in commands():
        p = sub.add_parser(module.NAME, help=module.HELP, description=module.HELP)
        module.add_arguments(p)
        p.set_defaults(_main=module.main)
    return parser


def _tolerant_streams() -> None:
    """Print what the terminal's encoding cannot show as escapes (``PYTHONIOENCODING=ascii``, a C locale)
    instead of failing on the first non-ASCII character of a table (UnicodeEncodeError)."""
    for stream in (sys.stdout, sys.stderr):
        reconfigure = getattr(stream, "reconfigure", None)
        if reconfigure is not None:
            try:
                reconfigure(errors="backslashreplace")
            except (ValueError, OSError):  # a closed or unusual stream: leave it
                pass


def check_environment() -> None:
    """Environment variables that numba reads as it is imported, checked first: a bad one made the import
    raise (``NUMBA_NUM_THREADS=0``: ValueError) in whatever command imported it first, with a traceback."""
    import os

    threads = os.environ.get("NUMBA_NUM_THREADS", "").strip()
    if threads and not (threads.isdigit() and int(threads) >= 1):
        raise ScenarioError("NUMBA_NUM_THREADS", threads, "an integer >= 1 (numba's threads), or unset")
    disabled = os.environ.get("NUMBA_DISABLE_JIT", "").strip()
    if disabled and disabled not in ("0", "1"):
        raise ScenarioError("NUMBA_DISABLE_JIT", disabled, "0 or 1 (1: run the compiled blocks as Python), or unset")


def _on_interrupt(signum, frame):
    """Ctrl-C: remembered (``errors.INTERRUPTED``), then raised as Python does.  Remembered because a
    library may swallow the KeyboardInterrupt (numba compiling the MuJoCo callback did: the run then
    finished and replaced the earlier results with exit 0); the writers check the flag."""
    INTERRUPTED.set()
    raise KeyboardInterrupt


def main(argv=None) -> int:
    import signal
    import threading

    _tolerant_streams()
    previous = None
    if threading.current_thread() is threading.main_thread() and signal.getsignal(signal.SIGINT) in (
        signal.default_int_handler,
        _on_interrupt,
    ):
        INTERRUPTED.clear()
        previous = signal.signal(signal.SIGINT, _on_interrupt)
    try:
        return _main(argv)
    finally:
        if previous is not None:  # called in-process (a test, a script): leave Python's handler as it was
            signal.signal(signal.SIGINT, previous)
            INTERRUPTED.clear()


def _main(argv) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "_main", None):
        parser.print_help()
        return EXIT_BAD_INPUT
    try:
        check_environment()
        # an interrupt after the last write finds the work done: exit 0 (exit 130 promises the earlier results)
        return int(args._main(args) or 0)
    except ScenarioError as err:
        print(f"auv-track {args.command}: bad input: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except WorkLost as err:  # a study's worker or scheduler was lost, or it was interrupted: what finished is kept
        print(f"auv-track {args.command}: stopped: {err}", file=sys.stderr)
        return 130 if err.why == "interrupted" else EXIT_RUN_FAILED
    except CancelledError as err:  # a study without resume (reproduce) whose dask scheduler went: its tasks
        print(
            f"auv-track {args.command}: stopped: the executor cancelled its tasks ({err or 'scheduler lost'})",
            file=sys.stderr,
        )
        return EXIT_RUN_FAILED
    except BrokenExecutor as err:  # a worker process died: the system killed it (out of memory, say)
        print(
            f"auv-track {args.command}: a worker process died before its runs were done ({err}); the operating "
            "system may have killed it (out of memory: try fewer --workers or a smaller --chunk). Not bad input; "
            "outputs are written atomically, so any earlier results there are unchanged",
            file=sys.stderr,
        )
        return EXIT_OS_ERROR
    except BrokenPipeError:  # e.g. `auv-track run --json | head`: the reader left, not an error of ours
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except OSError as err:  # after BrokenPipeError, its subclass: e.g. the disk filled while the results were written
        where = f": {err.filename}" if err.filename else ""
        print(
            f"auv-track {args.command}: operating-system error: {err.strerror or err}{where} (not bad input; "
            "outputs are written atomically, so any earlier results there are unchanged)",
            file=sys.stderr,
        )
        return EXIT_OS_ERROR


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
