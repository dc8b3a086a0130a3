"""``selfcal demo``: simulate a camera, estimate F from noisy, contaminated matches, and say
what was found against the truth."""

from __future__ import annotations

import argparse

import numpy as np

from ._common import EXIT_FAILED, EXIT_OK, emit_json


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("demo", help="simulate two views and self-calibrate them",
                       description=__doc__)
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--focal", type=float, default=1000.0, help="true focal length, px")
    p.add_argument("--points", type=int, default=200, help="number of scene points")
    p.add_argument("--noise", type=float, default=1.0, help="pixel noise sigma")
    p.add_argument("--outliers", type=float, default=0.2, help="fraction of outliers")
    p.add_argument("--json", action="store_true", help="print JSON instead of a summary")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    # solvers load here, not at import, so that `selfcal --help` stays fast
    from ..fundamental import estimate_fundamental, sampson_error
    from ..geometry import intrinsics
    from ..simulation import add_noise, add_outliers, general_motion
    from ..validation import as_rng

    rng = as_rng(args.seed)
    size = (1024, 768)
    K = intrinsics(args.focal, (size[0] / 2, size[1] / 2))
    scene = general_motion(rng, n_points=args.points, K1=K, image_size=size)
    x1 = add_noise(scene.project(0), args.noise, rng)
    x2 = add_noise(scene.project(1), args.noise, rng)
    x1, x2, truth = add_outliers(x1, x2, args.outliers, size, rng)
    # a Sampson distance of 1 sigma keeps only ~68 % of the inliers; 2.5 sigma keeps ~99 %
    fit = estimate_fundamental(x1, x2, threshold=max(2.5 * args.noise, 0.5), rng=rng)
    report: dict = {"status": fit.status, "truth": {"K": K, "inliers": int(truth.sum())},
                    "fundamental": fit.F, "inliers": fit.num_inliers,
                    "diagnostics": fit.diagnostics}
    if fit:
        found = fit.inliers
        report["inlier_recall"] = float((found & truth).sum() / truth.sum())
        report["inlier_precision"] = float((found & truth).sum() / max(found.sum(), 1))
        report["median_sampson_px_true_inliers"] = float(
            np.median(sampson_error(fit.F, x1[truth], x2[truth])))
    if args.json:
        emit_json(report)
    else:
        print(f"simulated: f = {args.focal:g} px, {args.points} points, "
              f"{args.noise:g} px noise, {args.outliers:.0%} outliers, image {size[0]}x{size[1]}")
        print(f"fundamental matrix: {fit.status} ({fit.diagnostics.message})")
        if fit:
            print(f"  inliers found {fit.num_inliers} of {len(x1)} (true {truth.sum()}); "
                  f"recall {report['inlier_recall']:.3f}, "
                  f"precision {report['inlier_precision']:.3f}")
            print(f"  median Sampson error on true inliers: "
                  f"{report['median_sampson_px_true_inliers']:.3f} px")
            print(np.array2string(fit.F, precision=6, suppress_small=False))
    return EXIT_OK if fit else EXIT_FAILED
