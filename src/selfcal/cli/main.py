"""The ``selfcal`` command: one subcommand per module of this package."""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Sequence

from .. import __version__
from ..errors import InputError
from ._common import (
    EXIT_BROKEN_PIPE,
    EXIT_CODES_HELP,
    EXIT_INPUT,
    EXIT_INTERRUPTED,
    EXTRAS,
    module_label,
    plain_text,
)

# Each module defines ``register(subparsers)``, which adds its parser with ``func=run``.
SUBCOMMANDS = ("calibrate", "demo", "focal", "kruppa", "rotating", "reproduce", "batch",
               "undistort")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="selfcal",
        description="Camera self-calibration: intrinsics from images of an unknown scene.",
        epilog=EXIT_CODES_HELP)
    parser.add_argument("--version", action="version", version=f"selfcal {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in SUBCOMMANDS:
        try:
            module = importlib.import_module(f"{__package__}.{name}")
        except ModuleNotFoundError as exc:  # a subcommand not built yet
            if exc.name != f"{__package__}.{name}":
                raise
            continue
        module.register(sub)
    _plain_help(sub)
    return parser


def _plain_help(sub: argparse._SubParsersAction) -> None:
    """Subcommand descriptions come from docstrings: show them without reST markup."""
    for choice in sub._choices_actions:
        choice.help = plain_text(choice.help)
    for p in sub.choices.values():
        p.description = plain_text(p.description)
        p.epilog = plain_text(p.epilog)
        for action in p._actions:
            action.help = plain_text(action.help)


def _empty_values(parser: argparse.ArgumentParser, args: argparse.Namespace) -> str | None:
    """argparse turns ``--opt=--`` into ``[]`` without calling ``type``: name such an option."""
    sub = next((a for a in parser._actions if isinstance(a, argparse._SubParsersAction)), None)
    chosen = sub.choices.get(args.command) if sub is not None and args.command else None
    for action in (chosen or parser)._actions:
        if action.nargs is None and action.type is not None \
                and getattr(args, action.dest, None) == []:
            return "/".join(action.option_strings) or action.dest
    return None


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``selfcal`` with ``argv`` (default ``sys.argv[1:]``); returns the exit code."""
    command = "selfcal"
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        if not getattr(args, "func", None):
            parser.print_help()
            return 0
        command = f"selfcal {args.command}"
        empty = _empty_values(parser, args)
        if empty:
            print(f"{command}: error: {empty}: expected a value", file=sys.stderr)
            return EXIT_INPUT
        code = int(args.func(args))
        sys.stdout.flush()  # a closed pipe shows here, not at interpreter exit
        return code
    except InputError as exc:
        print(f"{command}: error: {exc}", file=sys.stderr)
        return EXIT_INPUT
    except ImportError as exc:  # an optional dependency missing deep inside
        name = (exc.name or "").split(".")[0]
        if name in EXTRAS:
            text = (f"needs {module_label(name)}: "
                    f"pip install \"selfcal[{EXTRAS[name]}]\"")
        else:
            text = str(exc)
        print(f"{command}: error: {text}", file=sys.stderr)
        return EXIT_INPUT
    except BrokenPipeError:  # the reader closed stdout (``| head``): stop quietly
        _silence_stdout()
        return EXIT_BROKEN_PIPE
    except OSError as exc:  # an unreadable input or an unwritable output path
        print(f"{command}: error: {exc.strerror or exc}: "
              f"{exc.filename or ''}".rstrip(": "), file=sys.stderr)
        return EXIT_INPUT
    except KeyboardInterrupt:
        print(f"{command}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


def _silence_stdout() -> None:
    """Point stdout at /dev/null so that the final flush at exit cannot fail again."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):  # no real file descriptor (tests)
        pass


if __name__ == "__main__":
    sys.exit(main())
