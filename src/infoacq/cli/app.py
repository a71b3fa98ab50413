"""The parser of every registered command, and ``main``: exit statuses and error lines."""

from __future__ import annotations

import argparse
import contextlib
import errno
import os
import sys
from collections.abc import Sequence
from typing import NoReturn

from .. import __version__
from ..errors import InfoacqError
from .commands import COMMANDS
from .signals import _exit_status, _signal_name, _stop_signals_interrupt

__all__ = ["EXIT_USAGE", "build_parser", "main"]

EXIT_USAGE = 2


class _UsageError(Exception):
    """A bad command line (raised instead of argparse's print-usage-and-exit)."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        raise _UsageError(message)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every registered subcommand."""
    parser = _Parser(
        prog="infoacq",
        description="Active information acquisition under arbitrary unknown disturbances"
        " (Wakulicz, Kong & Sukkarieh, ICRA 2021).",
    )
    parser.add_argument("--version", action="version", version=f"infoacq {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for cmd in COMMANDS.values():
        p = sub.add_parser(cmd.name, help=cmd.help, description=cmd.help)
        cmd.configure(p)
        p.set_defaults(_run=cmd.run)
    return parser


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def _fail(message: str) -> int:
    print(f"infoacq: error: {_one_line(message)}", file=sys.stderr)
    return EXIT_USAGE


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status (0 success, 2 user error, 128 + the
    signal's number after SIGINT, SIGTERM or SIGHUP)."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except _UsageError as exc:
        return _fail(str(exc))
    except SystemExit as exc:  # --help, --version
        return int(exc.code or 0) if not isinstance(exc.code, str) else _fail(exc.code)
    try:
        with _stop_signals_interrupt():
            return int(args._run(args))
    except InfoacqError as exc:
        return _fail(str(exc))
    except BrokenPipeError:  # e.g. `infoacq run ... | head`: stop quietly
        with contextlib.suppress(OSError):
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    except FileNotFoundError as exc:
        return _fail(f"{exc.filename or ''}: no such file or directory")
    except OSError as exc:
        return _fail(_os_error_message(exc))
    except KeyboardInterrupt as exc:
        print(f"infoacq: interrupted ({_signal_name(exc)})", file=sys.stderr)
        return _exit_status(exc)


def _os_error_message(exc: OSError) -> str:
    """``<file>: <reason>``; a full disk also says to free space and re-run."""
    from .._atomic import DISK_FULL_HINT

    where = f"{exc.filename}: " if exc.filename else ""
    text = f"{where}{exc.strerror or exc}"
    if exc.errno == errno.ENOSPC and DISK_FULL_HINT not in text:
        text += f"; {DISK_FULL_HINT}"
    return text
