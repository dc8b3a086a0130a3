"""A static HTML page of a batch: one table row per sequence with its plot.

The plots are :func:`selfcal.pipeline.plot.plot_calibration` figures of each row, written as
PNG files into a folder beside the page (``report_files/`` for ``report.html``) so the page
stays small with thousands of sequences. Without matplotlib the page has no plots and says so.
"""

from __future__ import annotations

import html
import re
import warnings
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import fields
from pathlib import Path
from typing import Any

import numpy as np

from ..pipeline import ImageCalibration, PairReport
from ..pipeline.plot import plot_calibration
from ..results import Diagnostics, Status
from .results import row_focal
from .summary import latest_rows, summarize

__all__ = ["calibration_from_row", "write_report"]

_STATUS_COLOURS = {"OK": "#e6f4ea", "ERROR": "#fce8e6", "TIMEOUT": "#fce8e6"}


def _known(cls: type, d: Mapping[str, Any]) -> dict[str, Any]:
    names = {f.name for f in fields(cls)}
    return {k: v for k, v in d.items() if k in names}


def calibration_from_row(row: Mapping[str, Any]) -> ImageCalibration | None:
    """Rebuild the :class:`~selfcal.pipeline.ImageCalibration` of a result row (for plotting);
    None for an ``ERROR``/``TIMEOUT`` row, which holds no calibration."""
    try:
        status = Status(row.get("status"))
    except ValueError:
        return None
    d = _known(ImageCalibration, row)
    d["status"] = status
    d["pairs"] = tuple(PairReport(**_known(PairReport, p)) for p in row.get("pairs") or ())
    if d.get("K") is not None:
        d["K"] = np.asarray(d["K"], dtype=np.float64)
    if d.get("Ks") is not None:
        d["Ks"] = tuple(np.asarray(K, dtype=np.float64) for K in d["Ks"])
    for key in ("principal_point", "principal_point_std", "image_size", "field_of_view_deg",
                "images", "exif", "f_per_image", "f_std_per_image"):
        if isinstance(d.get(key), list):
            d[key] = tuple(d[key])
    if isinstance(row.get("diagnostics"), Mapping):
        d["diagnostics"] = Diagnostics(**_known(Diagnostics, row["diagnostics"]))
    d.setdefault("principal_point", (0.0, 0.0))
    d.setdefault("reason", "")
    return ImageCalibration(**d)


def _slug(name: str, k: int) -> str:
    return f"{k:05d}-" + (re.sub(r"[^A-Za-z0-9._-]+", "_", name)[:60] or "sequence")


def _fmt(value: Any, spec: str) -> str:
    return "" if value is None else format(value, spec)


def _plot(row: Mapping[str, Any], path: Path) -> bool:

    cal = calibration_from_row(row)
    if cal is None:
        return False
    try:
        plot_calibration(cal, path)
    except Exception as exc:  # one bad figure must not lose the page
        warnings.warn(f"report: no plot for {row['name']!r}: {exc}", stacklevel=2)
        return False
    return True


def write_report(names: Sequence[str], rows: Iterable[Mapping[str, Any]], path: str | Path,
                 *, plots: bool = True) -> Path:
    """Write the HTML report of the sequences ``names`` from their result rows.

    One table row per sequence, in manifest order: status, focal length and std, principal
    point, number of images, size, wall time, reason, and the plot of its pairs (needs
    matplotlib; ``plots=False`` leaves them out). A sequence without a row is listed as
    missing. Returns the path of the page.
    """
    path = Path(path)
    rows = list(rows)
    by_name = latest_rows(rows)
    summary = summarize(names, rows)
    folder = path.with_name(path.stem + "_files")
    note = ""
    if plots:
        try:
            import matplotlib  # noqa: F401
        except ImportError:
            plots = False
            note = ("No plots: matplotlib is not installed (pip install 'selfcal[plot]').")
    else:
        note = "Plots were not requested."
    if plots:
        folder.mkdir(parents=True, exist_ok=True)
    body = []
    for k, name in enumerate(names):
        row = by_name.get(name)
        if row is None:
            body.append(f"<tr><td>{html.escape(name)}</td><td>missing</td>"
                        + "<td></td>" * 7 + "</tr>")
            continue
        status = str(row.get("status", "?"))
        f, s = row_focal(row)
        pp = row.get("principal_point")
        size = row.get("image_size")
        img = ""
        if plots:
            png = folder / (_slug(name, k) + ".png")
            if _plot(row, png):
                rel = f"{folder.name}/{png.name}"
                img = (f'<a href="{html.escape(rel)}"><img src="{html.escape(rel)}" '
                       f'loading="lazy" width="480" alt="plot of {html.escape(name)}"></a>')
        colour = _STATUS_COLOURS.get(status, "#fef7e0")
        body.append(
            f'<tr style="background:{colour}"><td>{html.escape(name)}</td>'
            f"<td>{html.escape(status)}</td>"
            f"<td>{_fmt(f, '.1f')}{' &plusmn; ' + _fmt(s, '.1f') if s is not None else ''}</td>"
            f"<td>{'' if not pp else html.escape(f'({pp[0]:.1f}, {pp[1]:.1f})')}</td>"
            f"<td>{len(row.get('images') or ())}</td>"
            f"<td>{'' if not size else f'{size[0]}x{size[1]}'}</td>"
            f"<td>{_fmt(row.get('wall_time_s'), '.1f')}</td>"
            f"<td>{html.escape(str(row.get('reason', '')))}</td><td>{img}</td></tr>")
    counts = ", ".join(f"{html.escape(k)}: {v}" for k, v in sorted(summary.counts.items()))
    page = f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>selfcal batch report</title>
<style>
body {{ font-family: sans-serif; margin: 1.5em; }}
table {{ border-collapse: collapse; }}
td, th {{ border: 1px solid #ccc; padding: 4px 8px; vertical-align: top; font-size: 90%; }}
th {{ background: #f1f3f4; }}
</style></head><body>
<h1>selfcal batch report</h1>
<pre>{html.escape(summary.format())}</pre>
<p>{len(names)} sequences; {counts}.{(' ' + html.escape(note)) if note else ''}</p>
<table>
<tr><th>name</th><th>status</th><th>f (px)</th><th>principal point (px)</th><th>images</th>
<th>size</th><th>wall time (s)</th><th>reason</th><th>plot</th></tr>
{chr(10).join(body)}
</table></body></html>
"""
    path.write_text(page, encoding="utf-8")
    return path
