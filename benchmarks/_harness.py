"""Shared benchmark plumbing: environment record, table printing, JSON output and a
comparison against the committed baseline in ``benchmarks/baselines/<name>.json``.

Every benchmark script builds a list of row dicts, then calls :func:`report`.
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
BASELINES = HERE / "baselines"
RESULTS = HERE / "results"


def environment() -> dict[str, Any]:
    """Versions and machine facts recorded beside every result."""
    import scipy

    import selfcal

    env: dict[str, Any] = {
        "date": time.strftime("%Y-%m-%d %H:%M:%S"),
        "python": sys.version.split()[0],
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "selfcal": selfcal.__version__,
        "machine": platform.machine(),
        "processor": platform.processor() or "unknown",
        "cpus": os.cpu_count(),
    }
    for mod in ("cv2", "poselib"):
        try:
            m = __import__(mod)
            env[mod] = getattr(m, "__version__", "installed")
        except ImportError:
            env[mod] = None
    try:
        env["git"] = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=HERE,
                                    capture_output=True, text=True, timeout=5).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        env["git"] = None
    return env


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        if not np.isfinite(v):
            return "nan"
        return f"{v:.4g}"
    return str(v)


def print_table(rows: list[dict[str, Any]], columns: list[str] | None = None,
                title: str = "") -> str:
    """Print rows as an aligned text table (markdown-compatible); returns the text."""
    if not rows:
        return ""
    cols = columns or list(rows[0])
    cells = [[_fmt(r.get(c, "")) for c in cols] for r in rows]
    widths = [max(len(c), *(len(row[i]) for row in cells)) for i, c in enumerate(cols)]
    lines = []
    if title:
        lines.append(f"\n{title}")
    lines.append("| " + " | ".join(c.ljust(w) for c, w in zip(cols, widths)) + " |")
    lines.append("|" + "|".join("-" * (w + 2) for w in widths) + "|")
    for row in cells:
        lines.append("| " + " | ".join(v.ljust(w) for v, w in zip(row, widths)) + " |")
    text = "\n".join(lines)
    print(text)
    return text


def _jsonable(v: Any) -> Any:
    if isinstance(v, dict):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    if isinstance(v, np.ndarray):
        return _jsonable(v.tolist())
    if isinstance(v, (np.floating, float)):
        return float(v) if np.isfinite(v) else None
    if isinstance(v, np.integer):
        return int(v)
    return v


def report(name: str, tables: dict[str, list[dict[str, Any]]], params: dict[str, Any],
           out: str | None = None, key_fields: dict[str, list[str]] | None = None) -> Path:
    """Print each table, write ``results/latest-<name>.json`` (or ``out``) and, when a
    baseline exists, print the change of every numeric field against it.

    ``key_fields[table]`` names the columns identifying a row (to match baseline rows).
    """
    for title, rows in tables.items():
        print_table(rows, title=title)
    payload = {"benchmark": name, "environment": environment(), "params": params,
               "tables": tables}
    path = Path(out) if out else RESULTS / f"latest-{name}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(_jsonable(payload), indent=2) + "\n")
    print(f"\nwrote {path}")
    base = BASELINES / f"{name}.json"
    if base.is_file() and key_fields:
        old = json.loads(base.read_text())["tables"]
        for title, keys in key_fields.items():
            if title not in old or title not in tables:
                continue
            index = {tuple(r.get(k) for k in keys): r for r in old[title]}
            diffs = []
            for r in _jsonable(tables[title]):
                o = index.get(tuple(r.get(k) for k in keys))
                if not o:
                    continue
                d = {k: r[k] for k in keys}
                for k, v in r.items():
                    if k not in keys and isinstance(v, (int, float)) and isinstance(
                            o.get(k), (int, float)):
                        d[k] = f"{o[k]:.4g} -> {v:.4g}"
                diffs.append(d)
            if diffs:
                print_table(diffs, title=f"{title}: baseline -> now")
    return path
