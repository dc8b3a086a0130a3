"""What every subcommand shares: exit codes, JSON output, reading matrices and points."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from ..results import to_jsonable

#: Exit codes (documented in ``selfcal --help``).
EXIT_OK = 0
EXIT_INPUT = 2
EXIT_FAILED = 3

EXIT_CODES_HELP = ("exit codes: 0 ok, 2 bad input (unreadable file, wrong shape, bad option), "
                   "3 estimation ran and failed (degenerate configuration, ...)")


def to_json(obj: Any) -> str:
    """JSON text of results, numpy values and nested containers (NaN/inf -> null)."""
    if hasattr(obj, "as_dict"):
        obj = obj.as_dict()
    return json.dumps(to_jsonable(obj), indent=2, allow_nan=False)


def emit_json(obj: Any, path: str | None = "-") -> None:
    text = to_json(obj)
    if path in (None, "-"):
        sys.stdout.write(text + "\n")
    else:
        Path(path).write_text(text + "\n")


def parse_xy(text: str, name: str) -> tuple[float, float]:
    """``"X,Y"`` -> (X, Y)."""
    try:
        x, y = (float(v) for v in text.split(","))
    except ValueError:
        raise InputError(f"{name}: expected 'X,Y', got {text!r}") from None
    return x, y


def xy_argument(name: str):
    """argparse ``type=`` for an ``X,Y`` pair (argparse turns the error into exit code 2)."""

    def convert(text: str) -> tuple[float, float]:
        try:
            return parse_xy(text, name)
        except InputError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None

    return convert


def load_table(path: str, name: str) -> np.ndarray:
    """A whitespace/comma separated numeric table (``#`` comments), as a 2-D float array."""
    p = Path(path)
    if not p.is_file():
        raise InputError(f"{name}: no such file {path!r}")
    try:
        text = p.read_text().replace(",", " ")
        rows = [line.split("#")[0].split() for line in text.splitlines()]
        rows = [r for r in rows if r]
        arr = np.array([[float(v) for v in r] for r in rows], dtype=np.float64)
    except (ValueError, UnicodeDecodeError) as exc:
        raise InputError(f"{name}: could not read numbers from {path!r} ({exc})") from None
    if arr.ndim != 2 or arr.size == 0:
        raise InputError(f"{name}: expected rows of equal length in {path!r}")
    return arr


def load_matrices(path: str, name: str) -> np.ndarray:
    """3x3 matrices from a file: either one matrix per 3 lines of 3 numbers, or one matrix per
    line of 9 numbers in row-major order. Returns (N, 3, 3)."""
    arr = load_table(path, name)
    if arr.shape[1] == 9:
        return arr.reshape(-1, 3, 3)
    if arr.shape[1] == 3 and arr.shape[0] % 3 == 0:
        return arr.reshape(-1, 3, 3)
    raise InputError(f"{name}: expected lines of 9 numbers or blocks of 3 lines of 3 numbers "
                     f"in {path!r}, got a table of shape {arr.shape}")


def load_matches(path: str, name: str = "matches") -> tuple[np.ndarray, np.ndarray]:
    """Matches ``x1 y1 x2 y2`` per line -> (x1, x2) as (N, 2) arrays."""
    arr = load_table(path, name)
    if arr.shape[1] != 4:
        raise InputError(f"{name}: expected 4 numbers per line (x1 y1 x2 y2), got {arr.shape[1]}")
    return arr[:, :2], arr[:, 2:]
