"""selfcal demo: simulate a camera moving around a scene, estimate F from noisy, contaminated
matches, self-calibrate the focal length, and compare with the truth.

The last line is the focal length found, in the format of selfcal calibrate:
focal length: F +- S px."""

from __future__ import annotations

import argparse

import numpy as np

from ..fundamental import estimate_fundamental, sampson_error
from ..geometry import image_center, intrinsics
from ..refinement import estimate_focal_lengths
from ..simulation import add_noise, add_outliers, general_motion
from ..validation import as_rng
from ._common import EXIT_FAILED, EXIT_OK, emit_json, integer_at_least, number_in

#: The fewest scene points a fundamental matrix and its inlier test can use.
MIN_POINTS = 16


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("demo", help="simulate two views and self-calibrate them",
                       description=__doc__,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--seed", type=int, default=0,
                   help="random seed, non-negative (default 0)")
    p.add_argument("--focal", type=number_in(0.0, open_low=True), default=1000.0,
                   help="true focal length, px (default 1000)")
    p.add_argument("--points", type=integer_at_least(MIN_POINTS), default=200,
                   help=f"number of scene points (default 200, at least {MIN_POINTS})")
    p.add_argument("--noise", type=number_in(0.0), default=1.0,
                   help="pixel noise sigma (default 1)")
    p.add_argument("--outliers", type=number_in(0.0, 1.0), default=0.2,
                   help="fraction of outliers, 0 <= x < 1 (default 0.2)")
    p.add_argument("--json", action="store_true", help="print JSON instead of a summary")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    # solvers load here, not at import, so that `selfcal --help` stays fast

    rng = as_rng(args.seed)
    size = (1024, 768)
    pp = image_center(size)
    K = intrinsics(args.focal, pp)
    scene = general_motion(rng, num_points=args.points, K1=K, image_size=size)
    x1 = add_noise(scene.project(0), args.noise, rng)
    x2 = add_noise(scene.project(1), args.noise, rng)
    x1, x2, truth = add_outliers(x1, x2, args.outliers, size, rng)
    # a Sampson distance of 1 sigma keeps only ~68 % of the inliers; 2.5 sigma keeps ~99 %
    threshold = max(2.5 * args.noise, 0.5)
    fit = estimate_fundamental(x1, x2, threshold=threshold, rng=rng)
    report: dict = {"status": fit.status, "truth": {"K": K, "inliers": int(truth.sum())},
                    "fundamental": fit.F, "inliers": fit.num_inliers,
                    "diagnostics": fit.diagnostics}
    if fit:
        assert fit.F is not None and fit.inliers is not None
        found = fit.inliers
        report["inlier_recall"] = float((found & truth).sum() / truth.sum())
        report["inlier_precision"] = float((found & truth).sum() / max(found.sum(), 1))
        report["median_sampson_px_true_inliers"] = float(
            np.median(sampson_error(fit.F, x1[truth], x2[truth])))
    # self-calibration: one shared focal length, principal point at the image centre
    focal = estimate_focal_lengths(x1, x2, pp, pp, rng=rng, image_size=size,
                                   threshold=threshold)
    report["focal"] = {"status": focal.status, "f": focal.f, "f_std": focal.f_std,
                       "f_true": args.focal, "message": focal.diagnostics.message}
    if args.json:
        emit_json(report)
    else:
        print(f"simulated: f = {args.focal:g} px, {args.points} points, "
              f"{args.noise:g} px noise, {args.outliers:.0%} outliers, image {size[0]}x{size[1]}")
        print(f"fundamental matrix: {fit.status} ({fit.diagnostics.message})")
        if fit and fit.F is not None:
            print(f"  inliers found {fit.num_inliers} of {len(x1)} (true {truth.sum()}); "
                  f"recall {report['inlier_recall']:.3f}, "
                  f"precision {report['inlier_precision']:.3f}")
            print(f"  median Sampson error on true inliers: "
                  f"{report['median_sampson_px_true_inliers']:.3f} px")
            print(np.array2string(fit.F, precision=6, suppress_small=False))
        if focal:
            std = focal.f_std if focal.f_std is not None else float("nan")
            err = focal.f - args.focal
            print(f"self-calibration: {focal.status}; truth f = {args.focal:g} px, error "
                  f"{err:+.1f} px ({100 * err / args.focal:+.2f} %, "
                  f"{abs(err) / std:.1f} std)")
            print(f"focal length: {focal.f:.1f} +- {std:.1f} px")
        else:
            print(f"self-calibration: {focal.status} ({focal.diagnostics.message})")
    return EXIT_OK if (fit and focal) else EXIT_FAILED
