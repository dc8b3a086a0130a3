"""selfcal batch: calibrate many sequences (one camera each) from a manifest, on Dask.

MANIFEST is a CSV with the columns name,path (a folder of images, one video, or image files
separated by ';'; relative to the manifest's folder) and optionally prior_focal,
principal_point, camera_model, max_frames. One JSON line per sequence is appended to RESULTS
as its task finishes; a rerun skips the names already there. By default an embedded Dask
LocalCluster runs one single-threaded worker per core; --scheduler uses a running cluster."""

from __future__ import annotations

import argparse
import sys

from ..batch import BatchOptions, run_batch
from ..pipeline.features import DEFAULT_MAX_SIDE
from ._common import (
    EXIT_CODES_HELP,
    EXIT_FAILED,
    EXIT_INPUT,
    EXIT_OK,
    integer_at_least,
    number_in,
)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "batch", help="calibrate many sequences from a manifest, on Dask (resumable)",
        description=__doc__, epilog=EXIT_CODES_HELP + ". Exit code 3 here: some task raised "
        "or timed out (its row says why); calibration verdicts such as DEGENERATE are results.",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("manifest", metavar="MANIFEST", help="CSV with columns name,path[,...]")
    p.add_argument("--out", "-o", required=True, metavar="RESULTS",
                   help="JSON Lines file the rows are appended to (created if absent)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=integer_at_least(1), default=None, metavar="N",
                       help="workers of the embedded LocalCluster (default: one per core)")
    where.add_argument("--scheduler", metavar="ADDRESS", default=None,
                       help="a running Dask scheduler, e.g. tcp://host:8786 (its workers need "
                            "selfcal and must see the manifest's paths)")
    p.add_argument("--timeout", type=number_in(0.0, open_low=True), default=None, metavar="SECONDS",
                   help="stop a task after this long; its row gets status TIMEOUT")
    p.add_argument("--retry-failed", action="store_true",
                   help="also rerun the sequences whose row is ERROR or TIMEOUT")
    p.add_argument("--max-side", type=integer_at_least(1), default=None, metavar="PX",
                   help="downscale images so that the longer side is at most PX for feature "
                        "detection (default: that of selfcal calibrate)")
    p.add_argument("--report", metavar="HTML", default=None,
                   help="write a static HTML page, one row per sequence with its plot")
    p.add_argument("--seed", type=int, default=0, help="random seed of every task (default 0)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:

    options = BatchOptions(max_side=args.max_side or DEFAULT_MAX_SIDE, seed=args.seed,
                           timeout=args.timeout)
    try:
        summary = run_batch(args.manifest, args.out, options=options, workers=args.workers,
                            scheduler=args.scheduler, report=args.report,
                            retry_failed=args.retry_failed,
                            progress=False if args.quiet else None)
    except ImportError as exc:
        print(f"selfcal batch: error: {exc}", file=sys.stderr)
        return EXIT_INPUT
    print(summary.format())
    if args.report:
        print(f"report: {args.report}")
    return EXIT_FAILED if summary.num_failed or summary.missing else EXIT_OK
