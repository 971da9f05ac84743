"""``auv-track``: the command-line interface.

Each subcommand is a module in ``auv_mujoco/cli/commands/`` exposing ``NAME``,
``HELP``, ``add_arguments(parser)`` and ``main(args) -> int``; they are
found by listing that package, so adding a command touches no other file.

Exit codes (:mod:`auv_mujoco.base.errors`; docs/cli.md lists them for users): 0 completed; 1 an
unexpected error (a bug: the message says where to report it); 2 bad input (no traceback; found before
anything is simulated or written); 3 a run stopped at a failure (its results are still saved); 4 no
OpenGL backend (render, view); 5 an operating-system error while working (an OSError from any command,
after simulating too: the disk filled; the file being written is left as it was); 130 interrupted
(SIGINT, and SIGTERM, handled the same way: temporary files are removed).  No other code leaves: a
plugin's ``sys.exit(7)`` is reported as the plugin's error, exit 1.  A study whose worker or
scheduler was lost stops with exit 3 and keeps its finished chunks: the same command finishes it.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import pkgutil
import sys
from concurrent.futures import BrokenExecutor, CancelledError

from .. import __version__
from ..base.errors import (
    EXIT_BAD_INPUT,
    EXIT_INTERNAL,
    EXIT_INTERRUPTED,
    EXIT_NO_GL,
    EXIT_OK,
    EXIT_OS_ERROR,
    EXIT_RUN_FAILED,
    INTERRUPTED,
    ScenarioError,
    WorkLost,
)

EXIT_CODES = (EXIT_OK, EXIT_INTERNAL, EXIT_BAD_INPUT, EXIT_RUN_FAILED, EXIT_NO_GL, EXIT_OS_ERROR, EXIT_INTERRUPTED)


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
    # argparse's own usage errors (an unknown option, a bad choice) exit with status 2 and name the option:
    # EXIT_BAD_INPUT, which tests/test_cli.py checks stays so
    parser = argparse.ArgumentParser(
        prog="auv-track",
        description="Event-triggered predefined-time H-infinity AUV tracking (analytic and MuJoCo plants).",
    )
    parser.add_argument("--version", action="version", version=f"auv-mujoco {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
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


_MAIN_PID: list[int] = []  # the process that installed the handler (a forked worker inherits it)


def _terminate(signum, frame):
    """SIGTERM (``kill``, a batch system's time limit) as SIGINT: the same cleanup, no ``.partial-*`` left.
    In a forked worker process, which inherits the handler, SIGTERM is what it always was: the end."""
    import os
    import signal

    if _MAIN_PID and os.getpid() != _MAIN_PID[-1]:
        signal.signal(signum, signal.SIG_DFL)
        os.kill(os.getpid(), signum)
        return
    INTERRUPTED.set()
    raise KeyboardInterrupt


@contextlib.contextmanager
def _sigterm_as_sigint():
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():  # main() called from a thread: as it is
        yield
        return
    import os

    _MAIN_PID.append(os.getpid())
    previous = signal.signal(signal.SIGTERM, _terminate)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)
        _MAIN_PID.pop()


def pool_race_hook(previous):
    """``threading.excepthook`` less CPython's process-pool race (gh-107219, fixed in 3.12): when a worker dies
    with futures already cancelled (a study interrupted, its workers killed), the pool's manager thread sets
    an exception on a cancelled future and prints InvalidStateError's traceback, after the command has said
    what it kept.  That one is dropped; every other thread's exception goes to ``previous``."""

    def hook(args):
        from concurrent.futures import InvalidStateError

        if isinstance(args.exc_value, InvalidStateError) and type(args.thread).__name__ == "_ExecutorManagerThread":
            return
        previous(args)

    return hook


def main(argv=None) -> int:
    import threading

    _tolerant_streams()
    excepthook = threading.excepthook
    threading.excepthook = pool_race_hook(excepthook)
    try:
        return _interruptible(argv)
    finally:
        threading.excepthook = excepthook


def _interruptible(argv) -> int:
    import signal
    import threading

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
    args._argv = list(sys.argv[1:] if argv is None else argv)  # the command as typed (tune writes it down)
    if not getattr(args, "_main", None):
        parser.print_help()
        return EXIT_BAD_INPUT
    with _sigterm_as_sigint():
        return _run(args)


def _run(args) -> int:
    try:
        check_environment()
        # an interrupt after the last write finds the work done: exit 0 (exit 130 promises the earlier results)
        code = int(args._main(args) or 0)
        if code not in EXIT_CODES:  # a command's own code outside the documented set: a bug of ours
            print(f"auv-track {args.command}: internal error: exit code {code}", file=sys.stderr)
            return EXIT_INTERNAL
        return code
    except SystemExit as err:  # sys.exit() in a plugin (or a library) mid-command: its code means nothing here
        print(
            f"auv-track {args.command}: something it called (a plugin?) called sys.exit({err.code!r}) before the "
            f"command was done; reported as exit {EXIT_INTERNAL} (an unexpected error)",
            file=sys.stderr,
        )
        return EXIT_INTERNAL
    except ScenarioError as err:
        print(f"auv-track {args.command}: bad input: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except WorkLost as err:  # a study's worker or scheduler was lost, or it was interrupted: what finished is kept
        print(f"auv-track {args.command}: stopped: {err}", file=sys.stderr)
        return EXIT_INTERRUPTED if err.why == "interrupted" else EXIT_RUN_FAILED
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
            "the outputs it was working towards were not written, and what was there before is as it was",
            file=sys.stderr,
        )
        return EXIT_OS_ERROR
    except BrokenPipeError:  # e.g. `auv-track run --json | head`: the reader left, not an error of ours
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except OSError as err:  # after BrokenPipeError, its subclass: e.g. the disk filled while the results were written
        # only what was being written is known to be unchanged: a command may have saved other outputs first
        # (render --save-run, a study's runs), and said so
        kept = (
            f"{err.filename} was not written; what was there before is as it was"
            if err.filename
            else "the output being written was not; what was there before is as it was"
        )
        where = f": {err.filename}" if err.filename else ""
        print(
            f"auv-track {args.command}: operating-system error: {err.strerror or err}{where} (not bad input; {kept})",
            file=sys.stderr,
        )
        return EXIT_OS_ERROR


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
