"""What every subcommand shares: exit codes, JSON output, argument types, output checks."""

from __future__ import annotations

import argparse
import importlib
import json
import math
import re
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ..datasets.io import check_output_path, load_matches, load_matrices, write_text_atomic
from ..errors import InputError
from ..results import to_jsonable

__all__ = [
    "EXIT_CODES_HELP",
    "EXIT_FAILED",
    "EXIT_INPUT",
    "EXIT_INTERRUPTED",
    "EXIT_OK",
    "check_outputs",
    "emit_json",
    "load_matches",
    "load_matrices",
    "parse_xy",
    "plain_text",
    "require_extra",
    "to_json",
    "warn",
    "xy_argument",
]

#: Exit codes (documented in ``selfcal --help``).
EXIT_OK = 0
EXIT_INPUT = 2
EXIT_FAILED = 3
#: Ctrl-C: 128 + SIGINT, the shell convention.
EXIT_INTERRUPTED = 130
#: stdout closed by the reader (``| head``): 128 + SIGPIPE, the shell convention.
EXIT_BROKEN_PIPE = 141

EXIT_CODES_HELP = ("exit codes: 0 ok, 2 bad input (unreadable file, wrong shape, bad option, "
                   "missing optional dependency), 3 estimation ran and failed (degenerate "
                   "configuration, ...), 130 interrupted")

#: Optional dependency (import name) -> the extra that installs it.
EXTRAS = {"cv2": "images", "PIL": "images", "tqdm": "images", "matplotlib": "plot"}


def to_json(obj: Any) -> str:
    """JSON text of results, numpy values and nested containers (NaN/inf -> null)."""
    if hasattr(obj, "as_dict"):
        obj = obj.as_dict()
    return json.dumps(to_jsonable(obj), indent=2, allow_nan=False)


def emit_json(obj: Any, path: str | None = "-") -> None:
    """Print JSON to stdout (``path`` None or ``"-"``) or write it atomically to ``path``."""
    text = to_json(obj)
    if path in (None, "-"):
        sys.stdout.write(text + "\n")
    else:
        write_text_atomic(Path(path), text + "\n")


def parse_xy(text: str, name: str) -> tuple[float, float]:
    """``"X,Y"`` -> (X, Y), finite numbers."""
    try:
        x, y = (float(v) for v in text.split(","))
    except ValueError:
        raise InputError(f"{name}: expected 'X,Y', got {text!r}") from None
    if not (abs(x) < float("inf") and abs(y) < float("inf")):
        raise InputError(f"{name}: expected finite numbers 'X,Y', got {text!r}")
    return x, y


def xy_argument(name: str):
    """argparse ``type=`` for an ``X,Y`` pair (argparse turns the error into exit code 2)."""

    def convert(text: str) -> tuple[float, float]:
        try:
            return parse_xy(text, name)
        except InputError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None

    return convert


def check_outputs(args: argparse.Namespace, options: dict[str, str]) -> None:
    """Check every output path given (``options``: attribute -> flag) before any work.

    ``-`` (stdout) is always fine. Raises :class:`InputError` naming the flag; two flags
    naming one file are refused too.
    """
    seen: dict[Path, str] = {}
    for attr, flag in options.items():
        value = getattr(args, attr, None)
        if value is None or value == "-":
            continue
        path = check_output_path(value, flag)
        key = path.resolve()
        if key in seen:
            raise InputError(f"{flag}: {value!r} is also the file of {seen[key]}")
        seen[key] = flag


def require_extra(module: str, purpose: str) -> None:
    """Refuse up front (exit 2) when an optional dependency is missing, naming its extra."""
    try:
        importlib.import_module(module)
    except ImportError:
        raise InputError(f"{purpose} needs {module_label(module)}: "
                         f"pip install \"selfcal[{EXTRAS.get(module, 'all')}]\"") from None


def module_label(module: str) -> str:
    return {"cv2": "OpenCV", "PIL": "Pillow"}.get(module, module)


def warn(command: str, text: str) -> None:
    """One warning line on stderr."""
    print(f"selfcal {command}: warning: {text}", file=sys.stderr)


_ROLE = re.compile(r":[a-z]+(?::[a-z]+)?:`(~?)([^`<]*?)(?:\s*<[^>]*>)?`")


def plain_text(text: str | None) -> str | None:
    """Docstring text for ``--help``: reST roles and literals as plain words.

    ``:func:`~selfcal.pipeline.calibrate_images``` -> ``calibrate_images``, ````x```` -> ``x``.
    """
    if not text:
        return text

    def role(m: re.Match[str]) -> str:
        target = m.group(2).strip()
        return target.rsplit(".", 1)[-1] if m.group(1) else target

    return _ROLE.sub(role, text).replace("``", "")


def integer_at_least(minimum: int) -> Callable[[str], int]:
    """An argparse ``type``: a whole number of at least ``minimum``."""

    def convert(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"expected at least {minimum}, got {value}")
        return value

    return convert


def number_in(low: float, high: float = float("inf"), *,
              open_low: bool = False) -> Callable[[str], float]:
    """An argparse ``type``: a finite number in ``[low, high)`` (``(low, high)`` with
    ``open_low``)."""

    def convert(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
        bad_low = value <= low if open_low else value < low
        if not math.isfinite(value) or bad_low or value >= high:
            lo = f"{'>' if open_low else '>='} {low:g}"
            hi = "" if high == float("inf") else f" and < {high:g}"
            raise argparse.ArgumentTypeError(f"expected a number {lo}{hi}, got {text!r}")
        return value

    return convert
