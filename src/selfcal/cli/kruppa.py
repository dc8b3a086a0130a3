"""``selfcal kruppa``: full K of one moving camera from n >= 3 fundamental matrices
(Kruppa's equations, Ma et al. 2001: linear renormalized algorithms or the nonlinear ones).

File formats: FUNDAMENTALS holds one 3x3 matrix ``x2^T F x1 = 0`` (pixels) per 3 lines of
3 numbers, or per line of 9 numbers in row-major order; ``#`` starts a comment, commas are
allowed as separators. Each MATCHES file (one per F, in the same order) holds
``x1 y1 x2 y2`` per line.
"""

from __future__ import annotations

import argparse

import numpy as np

from ..datasets.io import load_matches, load_matrices
from ..errors import InputError
from ..kruppa import calibrate_kruppa
from ._common import EXIT_CODES_HELP, EXIT_FAILED, EXIT_OK, emit_json, xy_argument


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("kruppa", help="calibrate K from fundamental matrices (Kruppa)",
                       description=__doc__, epilog=EXIT_CODES_HELP,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--fundamentals", required=True, metavar="FILE",
                   help="the fundamental matrices (format above)")
    p.add_argument("--motion", default="auto",
                   choices=["auto", "parallel", "perpendicular", "general"],
                   help="motion class of every pair, or auto to classify each F (default)")
    p.add_argument("--matches", nargs="+", metavar="FILE",
                   help="one matches file per F: candidates are then ranked by chirality")
    p.add_argument("--image-size", type=xy_argument("--image-size"), metavar="W,H",
                   help="image width,height in pixels (preconditioning and the prior)")
    p.add_argument("--eigenvalue-selection", default="enumerate",
                   choices=["enumerate", "horizon"],
                   help="perpendicular case: enumerate the 2^n eigenvalue choices (paper) "
                        "or take the eigenvector through both epipoles")
    p.add_argument("--json", action="store_true",
                   help="print the full result (status, K, candidates, diagnostics) as JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:

    Fs = load_matrices(args.fundamentals, "--fundamentals")
    matches = None
    if args.matches:
        if len(args.matches) != len(Fs):
            raise InputError(f"--matches: expected one file per F ({len(Fs)}), got "
                             f"{len(args.matches)}")
        matches = [load_matches(m, "--matches") for m in args.matches]
    cal = calibrate_kruppa(Fs, args.motion, image_size=args.image_size, matches=matches,
                           eigenvalue_selection=args.eigenvalue_selection)
    if args.json:
        emit_json(cal)
    else:
        d = cal.diagnostics
        print(f"status: {cal.status}")
        print(f"method: {cal.method}")
        print(f"motion classes: {', '.join(d.scores.get('motion_classes', []))}")
        print(f"message: {d.message}")
        if cal.K is not None:
            print("K =")
            print(np.array2string(cal.K, precision=4, suppress_small=True))
        print(f"candidates: {len(cal.candidates)}")
    return EXIT_OK if cal else EXIT_FAILED
