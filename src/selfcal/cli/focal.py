"""``selfcal focal``: focal lengths from one fundamental matrix (Newsam et al. 1996), or from
matches through a robustly estimated F.

    selfcal focal --fundamental F.txt --principal-point1 X,Y [--principal-point2 X,Y]
                  [--shared-focal] [--method M] [--json]
    selfcal focal --matches M.txt [--principal-point1 X,Y] [--principal-point2 X,Y]
                  [--shared-focal] [--json]

Two focal lengths by default (f1: camera of x1, f2: camera of x2, x2^T F x1 = 0);
--shared-focal for one camera with one focal length. Methods: newsam (default) or bougnoux for
two focal lengths, newsam or sturm for a shared one. A degenerate configuration (coplanar
optical axes, pure translation, ...) or an imaginary focal length is reported with its reason
and exit code 3, never as a number.

File formats: FILE for --fundamental holds 3x3 matrices (3 lines of 3 numbers, or one line of
9 numbers, row-major; several matrices give one result each); --matches holds x1 y1 x2 y2
per line, pixels. '#' starts a comment, commas may separate numbers. Principal points
default to the image centre given by --image-size; with --matches and neither, to the centre
of each image's bounding box of the matches (a guess, reported in the output).
"""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from ..datasets.io import load_matches, load_matrices
from ..errors import InputError
from ..focal import focal_lengths_from_fundamental, shared_focal_from_fundamental
from ..fundamental import estimate_fundamental
from ..geometry import image_center
from ..results import Status
from ._common import EXIT_CODES_HELP, EXIT_FAILED, EXIT_OK, emit_json, xy_argument


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("focal", help="focal lengths from one fundamental matrix (Newsam)",
                       description=__doc__, epilog=EXIT_CODES_HELP,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--fundamental", metavar="FILE", help="fundamental matrix file")
    src.add_argument("--matches", metavar="FILE",
                     help="matches x1 y1 x2 y2; F is estimated robustly first")
    p.add_argument("--principal-point1", type=xy_argument("--principal-point1"),
                   metavar="X,Y", help="principal point of the camera of x1 (pixels)")
    p.add_argument("--principal-point2", type=xy_argument("--principal-point2"),
                   metavar="X,Y",
                   help="principal point of the camera of x2 (default: --principal-point1)")
    p.add_argument("--image-size", type=xy_argument("--image-size"), metavar="W,H",
                   help="image width,height: principal points default to the centre")
    p.add_argument("--shared-focal", action="store_true",
                   help="one focal length shared by both cameras")
    p.add_argument("--method", default="newsam", choices=["newsam", "bougnoux", "sturm"],
                   help="newsam (default) or bougnoux for two focal lengths, newsam or "
                        "sturm with --shared-focal")
    p.add_argument("--scale", type=float, metavar="PX",
                   help="conditioning scale in pixels (default: half the image diagonal "
                        "implied by the principal points)")
    p.add_argument("--threshold", type=float, help="degeneracy threshold on the scores")
    p.add_argument("--estimator", default="auto", choices=["auto", "magsac", "lo-ransac", "8pt"],
                   help="robust F estimator for --matches (default auto)")
    p.add_argument("--inlier-threshold", type=float, default=1.0, metavar="PX",
                   help="Sampson-distance inlier threshold for --matches (default 1 px)")
    p.add_argument("--seed", type=int, default=0, help="seed of the robust estimator")
    p.add_argument("--json", action="store_true",
                   help="print status, estimates and diagnostics as JSON")
    p.set_defaults(func=run)


def _principal_points(args: argparse.Namespace, x1: np.ndarray | None, x2: np.ndarray | None
                      ) -> tuple[tuple[float, float], tuple[float, float], str]:

    if args.principal_point1 is not None:
        pp1 = args.principal_point1
        source = "given"
    elif args.image_size is not None:
        pp1 = image_center(args.image_size)
        source = "image centre"
    elif x1 is not None:
        pp1 = tuple(0.5 * (x1.min(axis=0) + x1.max(axis=0)))
        source = "bounding-box centre of the matches (a guess)"
    else:
        raise InputError("--principal-point1: expected the principal point (X,Y) or "
                         "--image-size W,H with --fundamental")
    if args.principal_point2 is not None:
        pp2 = args.principal_point2
    elif args.principal_point1 is None and args.image_size is None and x2 is not None:
        pp2 = tuple(0.5 * (x2.min(axis=0) + x2.max(axis=0)))
    else:
        pp2 = pp1
    return (float(pp1[0]), float(pp1[1])), (float(pp2[0]), float(pp2[1])), source


def _summary(result: Any, shared: bool) -> list[str]:
    lines = []
    if result.is_batch:
        for i, st in enumerate(result.status):
            if shared:
                est = f"f = {result.f[i]:.6g} px" if result.ok[i] else "-"
            else:
                est = (f"f1 = {result.f1[i]:.6g} px, f2 = {result.f2[i]:.6g} px"
                       if result.ok[i] else "-")
            lines.append(f"[{i}] {st}: {est} ({result.diagnostics.message[i]})")
        return lines
    lines.append(f"status: {result.status}")
    if result:
        if shared:
            lines.append(f"f = {result.f:.6g} px")
        else:
            lines.append(f"f1 = {result.f1:.6g} px (camera of x1)")
            lines.append(f"f2 = {result.f2:.6g} px (camera of x2)")
    lines.append(f"message: {result.diagnostics.message}")
    return lines


def run(args: argparse.Namespace) -> int:

    allowed = ("newsam", "sturm") if args.shared_focal else ("newsam", "bougnoux")
    if args.method not in allowed:
        raise InputError(f"--method: expected one of {', '.join(allowed)}"
                         f"{' with --shared-focal' if args.shared_focal else ''}, got "
                         f"{args.method!r}")
    extra: dict[str, Any] = {}
    x1 = x2 = None
    if args.fundamental:
        Fs = load_matrices(args.fundamental, "--fundamental")
        F: np.ndarray = Fs[0] if len(Fs) == 1 else Fs
    else:

        x1, x2 = load_matches(args.matches, "--matches")
        fr = estimate_fundamental(x1, x2, method=args.estimator,
                                  threshold=args.inlier_threshold, rng=args.seed)
        extra["fundamental"] = {
            "status": fr.status, "F": fr.F, "num_inliers": fr.num_inliers,
            "num_matches": len(x1), "message": fr.diagnostics.message,
            "configuration": fr.diagnostics.configuration}
        if not fr:
            return _emit(args, None, extra, fr.status,
                         f"fundamental matrix: {fr.diagnostics.message}")
        assert fr.F is not None
        F = fr.F
    pp1, pp2, source = _principal_points(args, x1, x2)
    extra["principal_points"] = {"principal_point1": pp1, "principal_point2": pp2,
                                 "source": source}
    kw = {"method": args.method, "scale": args.scale, "threshold": args.threshold}
    if args.shared_focal:
        result = shared_focal_from_fundamental(F, pp1, **kw) if pp2 == pp1 else \
            shared_focal_from_fundamental(F, pp1, principal_point2=pp2, **kw)
    else:
        result = focal_lengths_from_fundamental(F, pp1, pp2, **kw)
    fconf = extra.get("fundamental", {}).get("configuration")
    if fconf == "dominant plane or pure rotation":
        # F fits but does not carry the epipolar geometry: a number would be meaningless
        return _emit(args, result, extra, Status.DEGENERATE,
                     "the matches are explained by a homography (dominant plane or pure "
                     "rotation): F, and so the focal lengths, are not determined")
    return _emit(args, result, extra, None, None)


def _emit(args: argparse.Namespace, result: Any, extra: dict[str, Any], status: Any,
          reason: str | None) -> int:
    if result is None:
        out: dict[str, Any] = {"status": status, "f1": None, "f2": None, "f": None,
                               "diagnostics": {"message": reason}, "method": args.method}
        ok = False
    else:
        out = result.as_dict()
        ok = bool(result)
        if status is not None:  # overridden by the F stage
            out.update(status=status, f1=None, f2=None, f=None, focal_status=out["status"])
            out["diagnostics"]["message"] = reason
            ok = False
    out.update(extra)
    if args.json:
        emit_json(out)
    elif result is None or status is not None:
        print(f"status: {status}")
        print(f"message: {reason}")
    else:
        pp = extra["principal_points"]
        print("\n".join(_summary(result, args.shared_focal)))
        print(f"principal points: {pp['principal_point1']}, {pp['principal_point2']} "
              f"({pp['source']})")
    return EXIT_OK if ok else EXIT_FAILED
