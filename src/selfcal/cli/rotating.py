"""``selfcal rotating``: full K of a camera rotating about its centre, from inter-image
homographies (Hartley's linear algorithm with det H = 1; principal point and skew included).

File format: HOMOGRAPHIES holds one 3x3 matrix ``x_j ~ H x_i`` (pixels) per 3 lines of 3
numbers, or per line of 9 numbers in row-major order; ``#`` starts a comment, commas are
allowed as separators. At least two homographies with different rotation axes.
"""

from __future__ import annotations

import argparse

import numpy as np

from ..datasets.io import load_matrices
from ..rotation import calibrate_rotating
from ._common import EXIT_CODES_HELP, EXIT_FAILED, EXIT_OK, emit_json, xy_argument


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("rotating", help="calibrate K of a purely rotating camera (Hartley)",
                       description=__doc__, epilog=EXIT_CODES_HELP,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--homographies", required=True, metavar="FILE",
                   help="the homographies (format above)")
    p.add_argument("--image-size", type=xy_argument("--image-size"), metavar="W,H",
                   help="image width,height in pixels (preconditioning)")
    p.add_argument("--json", action="store_true",
                   help="print the full result (status, K, diagnostics) as JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:

    Hs = load_matrices(args.homographies, "--homographies")
    cal = calibrate_rotating(Hs, image_size=args.image_size)
    if args.json:
        emit_json(cal)
    else:
        print(f"status: {cal.status}")
        print(f"message: {cal.diagnostics.message}")
        if cal.K is not None:
            print("K =")
            print(np.array2string(cal.K, precision=4, suppress_small=True))
    return EXIT_OK if cal else EXIT_FAILED
