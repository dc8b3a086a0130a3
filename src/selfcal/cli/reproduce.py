"""``selfcal reproduce``: regenerate one of the papers' experiments as a PNG, a CSV and a
table (seeded and deterministic)."""

from __future__ import annotations

import argparse
import re
from pathlib import Path

from ..errors import InputError
from ._common import EXIT_OK, emit_json


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("reproduce", help="reproduce a figure or table of the papers",
                       description=__doc__)
    p.add_argument("experiment", nargs="?", help="experiment name (see --list)")
    p.add_argument("--list", action="store_true", help="name every experiment and stop")
    p.add_argument("--trials", type=int, default=None, help="trials per point (default: the "
                   "paper's, usually 100)")
    p.add_argument("--seed", type=int, default=0, help="base random seed (default 0)")
    p.add_argument("--out", default="reproduce-out", help="folder for the PNG and CSV")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..reproduce import EXPERIMENTS, run_experiment, write_csv, write_plot

    if args.list or not args.experiment:
        def natural(name: str) -> list:  # ma-fig3 before ma-fig10
            return [int(p) if p.isdigit() else p for p in re.split(r"(\d+)", name)]

        for name in sorted(EXPERIMENTS, key=natural):
            _, desc, trials = EXPERIMENTS[name]
            print(f"{name:18s} {desc} [{trials} trials]")
        return EXIT_OK
    if args.trials is not None and args.trials < 1:
        raise InputError(f"--trials: expected a positive number, got {args.trials}")
    result = run_experiment(args.experiment, args.trials, args.seed)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    write_csv(result, out / f"{result.experiment}.csv")
    plotted = write_plot(result, out / f"{result.experiment}.png")
    if args.json:
        emit_json(result.as_dict())
        return EXIT_OK
    rows = result.table()
    print(result.title)
    if rows:
        cols = list(rows[0])
        print(" | ".join(cols))
        for r in rows:
            print(" | ".join(f"{v:.3g}" if isinstance(v, float) else str(v) for v in r.values()))
    if result.paper_claim:
        print(f"paper: {result.paper_claim}")
    if result.notes:
        print(f"notes: {result.notes}")
    print(f"wrote {out / (result.experiment + '.csv')}"
          + (f" and {out / (result.experiment + '.png')}" if plotted else ""))
    return EXIT_OK
