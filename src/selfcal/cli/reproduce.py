"""``selfcal reproduce``: regenerate one of the papers' experiments as a table, and with
``--out DIR`` a PNG and a CSV (seeded and deterministic).

The linear systems are solved in pixels by default (``--frame pixels``, the papers' reading);
``--frame preconditioned`` solves them where the calibrators do by default (image centre to
0, longer side to [-1, 1]), which maps the paper's camera to the identity. Nothing is written
to disk without ``--out``."""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

from ..errors import InputError
from ..reproduce import EXPERIMENTS, Progress, run_experiment, write_csv, write_plot
from ._common import EXIT_OK, emit_json


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("reproduce", help="reproduce a figure or table of the papers",
                       description=__doc__)
    p.add_argument("experiment", nargs="?", help="experiment name (see --list)")
    p.add_argument("--list", action="store_true", help="name every experiment and stop")
    p.add_argument("--trials", type=int, default=None, help="trials per point (default: the "
                   "experiment's, usually 100)")
    p.add_argument("--seed", type=int, default=0, help="base random seed (default 0)")
    p.add_argument("--seeds", type=int, default=1, help="run this many seeds (seed, seed+1, "
                   "...) and report each mean's spread over them (default 1)")
    p.add_argument("--frame", choices=("pixels", "preconditioned"), default="pixels",
                   help="coordinates of the linear systems (default pixels, the papers')")
    p.add_argument("--intrinsics", metavar="FX,FY,CX,CY", default=None,
                   help="true camera of Ma et al.'s protocol (default 250,250,250,250, the "
                   "paper's A; the image stays 500x500)")
    p.add_argument("--pairing", choices=("reference", "consecutive"), default="reference",
                   help="image pairs: each view with view 0 (default) or with the one before")
    p.add_argument("--no-refine", action="store_true",
                   help="skip the maximum-likelihood curve (beyond the papers; the slow part)")
    p.add_argument("--out", metavar="DIR", default=None,
                   help="write DIR/EXPERIMENT.png and DIR/EXPERIMENT.csv (default: no files)")
    p.add_argument("--json", metavar="PATH", nargs="?", const="-", default=None,
                   help="write the result as JSON to PATH ('-' or no PATH: stdout, no table)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def _natural(name: str) -> list:  # ma-fig3 before ma-fig10
    return [int(p) if p.isdigit() else p for p in re.split(r"(\d+)", name)]


def run(args: argparse.Namespace) -> int:

    if not args.experiment and args.json in EXPERIMENTS:  # "--json ma-fig5": JSON to stdout
        args.experiment, args.json = args.json, "-"
    if args.list or not args.experiment:
        for name in sorted(EXPERIMENTS, key=_natural):
            _, desc, trials = EXPERIMENTS[name]
            print(f"{name:22s} {desc} [{trials} trials]")
        return EXIT_OK
    if args.trials is not None and args.trials < 1:
        raise InputError(f"--trials: expected a positive number, got {args.trials}")
    out = Path(args.out) if args.out else None
    if out is not None:  # fail before the work, not after
        out.mkdir(parents=True, exist_ok=True)
    to_stdout = args.json == "-"
    show = not (args.quiet or to_stdout) and bool(getattr(sys.stderr, "isatty", bool)())
    result = run_experiment(args.experiment, args.trials, args.seed, frame=args.frame,
                            intrinsics=args.intrinsics, pairing=args.pairing,
                            seeds=args.seeds, refine=not args.no_refine,
                            progress=Progress(show, args.experiment))
    written = []
    if out is not None:
        write_csv(result, out / f"{result.experiment}.csv")
        written.append(out / f"{result.experiment}.csv")
        if write_plot(result, out / f"{result.experiment}.png"):
            written.append(out / f"{result.experiment}.png")
    if args.json is not None:
        emit_json(result.as_dict(), args.json)
        if to_stdout:
            return EXIT_OK
    rows = result.table()
    print(result.title + f"  [frame {args.frame}, pairing {args.pairing}]")
    if rows:
        cols = list(rows[0])
        print(" | ".join(cols))
        for r in rows:
            print(" | ".join(f"{v:.3g}" if isinstance(v, float) else str(v) for v in r.values()))
    if result.paper_claim:
        print(f"paper: {result.paper_claim}")
    if result.notes:
        print(f"notes: {result.notes}")
    if written:
        print("wrote " + " and ".join(str(p) for p in written))
    return EXIT_OK
