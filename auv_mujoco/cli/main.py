"""``auv-track``: the command-line interface.

Each subcommand is a module in ``auv_mujoco/cli/commands/`` exposing ``NAME``,
``HELP``, ``add_arguments(parser)`` and ``main(args) -> int``; they are
found by listing that package, so adding a command touches no other file.

Exit codes: 0 completed, 2 bad input (no traceback; found before anything is
simulated or written), 3 a run stopped at a failure (its results are still
saved), 5 an operating-system error while working (an OSError from any
command, after simulating too: the disk filled), 130 interrupted.  See
:mod:`auv_mujoco.base.errors`.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
from concurrent.futures import BrokenExecutor

from .. import __version__
from ..base.errors import EXIT_BAD_INPUT, EXIT_OS_ERROR, ScenarioError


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


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    args._argv = list(sys.argv[1:] if argv is None else argv)  # the command as typed (tune writes it down)
    if not getattr(args, "_main", None):
        parser.print_help()
        return EXIT_BAD_INPUT
    try:
        return int(args._main(args) or 0)
    except ScenarioError as err:
        print(f"auv-track {args.command}: bad input: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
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
