"""The command line: ``main(argv) -> int``, a thin layer over the Python API.

Each command lives in ``pio_inspect/commands/<name>.py`` and exposes ``register(subparsers)``, which
adds its parser and sets ``run(args) -> int`` as the handler. This module only dispatches and turns
controlled errors into one line on standard error:

    pio-inspect: error: <file: what, where, what to do>

Exit status (docs/cli.md): 0 success (a detected PIO is a success), 1 failure, 2 usage error
(argparse's own, and a handler's :class:`~pio_inspect.commands._output.UsageError` for an option's
value), 3 result produced from damaged input, 4 a PIO was found and ``--fail-on-pio`` was given.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from parsers import LogError

from . import __version__
from .commands import _output
from .errors import PioInspectError

__all__ = ["main"]

#: Command modules, in the order ``--help`` lists them.
COMMAND_MODULES: tuple[str, ...] = (
    "info",
    "analyse",
    "whatif",
    "optimise",
    "hq",
    "score",
    "history",
    "batch",
    "watch",
    "fly",
)


class _Parser(argparse.ArgumentParser):
    """argparse, with its usage errors in our one-line form (exit status 2)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.print_usage(sys.stderr)
        sys.stderr.write(f"pio-inspect: error: {message}\n")
        raise SystemExit(_output.EXIT_USAGE)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="pio-inspect",
        description="Find pilot-induced oscillations in flight logs and predict whether a "
        "phase-compensating corrector (PCD) would have prevented them.",
    )
    parser.add_argument("--version", action="version", version=f"pio-inspect {__version__}")
    parser.add_argument(
        "--traceback",
        action="store_true",
        help="on an internal error, show the Python traceback (for bug reports)",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name in COMMAND_MODULES:
        module = importlib.import_module(f"pio_inspect.commands.{name}")
        module.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit status (never raises for controlled errors)."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version, usage errors
        return int(exc.code) if isinstance(exc.code, int) else _output.EXIT_USAGE
    if args.command is None:
        parser.print_help(sys.stderr)
        return _output.EXIT_USAGE
    try:
        status: int = args.handler(args)
    except _output.UsageError as exc:
        _output.error(str(exc))
        return _output.EXIT_USAGE
    except (LogError, PioInspectError) as exc:
        _output.error(str(exc))
        return _output.EXIT_FAILURE
    except KeyboardInterrupt:
        _output.error("interrupted.")
        return 130
    except BrokenPipeError:
        return _output.EXIT_FAILURE
    except Exception as exc:  # the one place a bug becomes a message, not a traceback
        if args.traceback:
            raise
        _output.error(
            f"internal error ({type(exc).__name__}: {exc}); this is a bug in pio-inspect, "
            "please report it with the output of the same command run with --traceback."
        )
        return _output.EXIT_FAILURE
    return status


if __name__ == "__main__":
    raise SystemExit(main())
