"""What a batch produced, at a glance: counts by status, focal uncertainty, slowest sequences."""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .results import row_focal

__all__ = ["SLOWEST", "BatchSummary", "latest_rows", "summarize"]

#: How many of the slowest sequences the summary lists.
SLOWEST = 5


@dataclass(frozen=True)
class BatchSummary:
    """The rows of the manifest's sequences in the results file, summarised.

    Attributes
    ----------
    num_tasks : int
        Rows of the manifest.
    num_run : int
        Rows this run wrote.
    num_skipped : int
        Sequences skipped because the results file already had their row.
    counts : Mapping[str, int]
        Sequences by status (``OK``, ``DEGENERATE``, ..., ``ERROR``, ``TIMEOUT``).
    missing : tuple of str
        Sequences of the manifest without a row (the run was interrupted).
    median_f_std, median_relative_f_std : float or None
        Median over the ``OK`` rows of the focal length's std (px) and of std / f.
    slowest : tuple of (name, seconds)
        The :data:`SLOWEST` longest tasks, longest first.
    """

    num_tasks: int
    num_run: int
    num_skipped: int
    counts: Mapping[str, int]
    missing: tuple[str, ...]
    median_f_std: float | None
    median_relative_f_std: float | None
    slowest: tuple[tuple[str, float], ...]

    @property
    def num_failed(self) -> int:
        """Rows whose task raised or timed out (not a calibration verdict such as DEGENERATE)."""
        return int(self.counts.get("ERROR", 0) + self.counts.get("TIMEOUT", 0))

    def format(self) -> str:
        """The table ``selfcal batch`` prints at the end."""
        lines = [f"selfcal batch: {self.num_tasks} sequences: {self.num_run} run now, "
                 f"{self.num_skipped} already in the results"
                 + (f", {len(self.missing)} missing" if self.missing else "")]
        width = max([len(s) for s in self.counts] + [6])
        lines.append(f"  {'status':<{width}}  count")
        for status, n in sorted(self.counts.items(), key=lambda kv: (-kv[1], kv[0])):
            lines.append(f"  {status:<{width}}  {n:5d}")
        if self.median_f_std is not None:
            lines.append(f"median focal std over OK rows: {self.median_f_std:.1f} px "
                         f"({100 * (self.median_relative_f_std or 0.0):.1f} % of f)")
        if self.slowest:
            lines.append("slowest sequences:")
            for name, seconds in self.slowest:
                lines.append(f"  {seconds:8.1f} s  {name}")
        if self.missing:
            lines.append("missing (rerun to complete): " + ", ".join(self.missing[:10])
                         + (" ..." if len(self.missing) > 10 else ""))
        return "\n".join(lines)


def latest_rows(rows: Iterable[Mapping[str, Any]]) -> dict[str, Mapping[str, Any]]:
    """The last row of every name (a name written twice keeps its latest result)."""
    return {row["name"]: row for row in rows}


def summarize(names: Sequence[str], rows: Iterable[Mapping[str, Any]], *, num_run: int = 0,
              num_skipped: int = 0) -> BatchSummary:
    """Summarise the rows of the sequences ``names`` (rows of other names are ignored)."""
    by_name = latest_rows(rows)
    mine = [by_name[n] for n in names if n in by_name]
    counts = Counter(str(r.get("status", "?")) for r in mine)
    stds, rel = [], []
    for r in mine:
        f, s = row_focal(r)
        if r.get("status") == "OK" and f is not None and s is not None:
            stds.append(s)
            rel.append(s / f)
    timed = sorted(((str(r["name"]), float(r["wall_time_s"])) for r in mine
                    if r.get("wall_time_s") is not None), key=lambda t: -t[1])
    return BatchSummary(
        num_tasks=len(names), num_run=num_run, num_skipped=num_skipped, counts=dict(counts),
        missing=tuple(n for n in names if n not in by_name),
        median_f_std=float(np.median(stds)) if stds else None,
        median_relative_f_std=float(np.median(rel)) if rel else None,
        slowest=tuple(timed[:SLOWEST]))
