"""The results file of a batch: JSON Lines, one row per sequence, appended as tasks finish.

Only the client process writes it, one complete line per :func:`append_row` call (a single
``write`` on a file opened for appending, then flush and fsync), so an interrupted batch
leaves every finished row intact and at most one torn last line, which
:func:`read_results` skips and a rerun repeats.
"""

from __future__ import annotations

import json
import os
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ..results import to_jsonable

__all__ = ["append_row", "read_results", "row_focal"]


def read_results(path: str | Path) -> list[dict[str, Any]]:
    """The rows of a results file in file order ([] when it does not exist).

    A line that is not a JSON object with a ``name`` (a torn last line of an interrupted
    run) is skipped with a warning, so its sequence runs again.
    """
    path = Path(path)
    if not path.is_file():
        return []
    rows = []
    with path.open(encoding="utf-8") as fh:
        for k, line in enumerate(fh, start=1):
            if not line.strip():
                continue
            try:
                row = json.loads(line)
            except json.JSONDecodeError:
                row = None
            if not isinstance(row, dict) or "name" not in row:
                warnings.warn(f"{path}: line {k} is not a result row; ignored (its sequence "
                              "will run again)", stacklevel=2)
                continue
            rows.append(row)
    return rows


def append_row(path: str | Path, row: Mapping[str, Any]) -> None:
    """Append ``row`` as one JSON line, durably (one write, flush, fsync).

    A torn last line left by an earlier interrupted run is first terminated, so the new row
    starts on a line of its own.
    """
    text = json.dumps(to_jsonable(dict(row)), allow_nan=False) + "\n"
    fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
    try:
        size = os.fstat(fd).st_size
        if size:
            with open(path, "rb") as fh:
                fh.seek(size - 1)
                if fh.read(1) != b"\n":
                    text = "\n" + text
        data = text.encode("utf-8")
        written = os.write(fd, data)
        while written < len(data):  # a regular file takes it in one go; be safe anyway
            written += os.write(fd, data[written:])
        os.fsync(fd)
    finally:
        os.close(fd)


def row_focal(row: Mapping[str, Any]) -> tuple[float | None, float | None]:
    """``(f, f_std)`` of a row (px), ``(None, None)`` when it has none."""
    if row.get("f") is None:
        return None, None
    return float(row["f"]), None if row.get("f_std") is None else float(row["f_std"])
