"""Concurrent selfcal processes on this machine: do they oversubscribe the cores?

Run: ``python benchmarks/concurrency.py [--copies N] [--out PATH]``. For each command, the
wall time of one process, then of ``N`` (default 4) started together, and their ratio
(issue target: four within 2.5x of one on two cores, where 2x is the ideal); and the wall
time of ``selfcal reproduce ma-fig5 --trials 100`` (target: under 60 s). The library's own
numerics run with one BLAS thread (``selfcal.threads``, threadpoolctl), whatever the caller's
environment says, so the commands run with the environment as it is.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _harness import report  # noqa: E402


def _selfcal() -> list[str]:
    exe = shutil.which("selfcal")
    return [exe] if exe else [sys.executable, "-m", "selfcal"]


def _wall(commands: list[list[str]]) -> float:
    """Seconds from starting every command together to the last one's end."""
    t0 = time.perf_counter()
    procs = [subprocess.Popen(c, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
             for c in commands]
    codes = [p.wait() for p in procs]
    if any(codes):
        raise SystemExit(f"a command failed (exit codes {codes}): {commands[0]}")
    return time.perf_counter() - t0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--copies", type=int, default=4, help="processes started together")
    ap.add_argument("--out", default=None, help="JSON output path")
    args = ap.parse_args(argv)
    base = _selfcal()
    rows: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory() as tmp:
        jobs = {
            "selfcal reproduce ma-fig5 --trials 20":
                lambda k: base + ["reproduce", "ma-fig5", "--trials", "20", "--quiet",
                                  "--out", os.path.join(tmp, f"fig5-{k}")],
            "selfcal calibrate (bundled example)": lambda k: base + ["calibrate", "--quiet"],
        }
        for name, cmd in jobs.items():
            one = _wall([cmd(0)])
            many = _wall([cmd(k) for k in range(args.copies)])
            rows.append({"command": name, "copies": args.copies, "one_s": one,
                         "together_s": many, "ratio": many / one,
                         "target_ratio": 2.5})
        t100 = _wall([base + ["reproduce", "ma-fig5", "--trials", "100", "--quiet", "--out",
                              os.path.join(tmp, "fig5-100")]])
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    report("concurrency", {"concurrent processes": rows,
                           "one long reproduction": [{
                               "command": "selfcal reproduce ma-fig5 --trials 100",
                               "seconds": t100, "target_s": 60.0}]},
           params={"copies": args.copies, "cpus": os.cpu_count(),
                   "load_average_1min_after": load},
           out=args.out, key_fields={"concurrent processes": ["command"]})
    return 0


if __name__ == "__main__":
    sys.exit(main())
