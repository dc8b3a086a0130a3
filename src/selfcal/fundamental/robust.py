"""Robust estimation of the fundamental matrix from matches that contain outliers.

Convention: ``x2^T F x1 = 0``, pixel coordinates, points as (N, 2) arrays.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from ..errors import InputError
from ..geometry.normalization import homogeneous, normalization_transform
from ..results import Diagnostics, FundamentalResult, Status
from ..validation import (
    RANK_TOL,
    as_count,
    as_point_pair,
    as_positive,
    as_probability,
    as_rng,
    choice,
)
from ._ransac import (
    RansacOutcome,
    RobustFit,
    bounding_box,
    check_float_range,
    conclude_fit,
    iteration_note,
    resolve_method,
    robust_fit,
    run_ransac,
)
from .errors import sampson_distances
from .homography import homography_transfer_error, ransac_homography
from .linear import (
    NORMALIZATIONS,
    seven_point_normalized,
    solve_8pt,
)

__all__ = ["estimate_fundamental"]

METHODS = ("auto", "magsac", "lo-ransac", "8pt")
SAMPLE_SIZE = 7
#: One more than the minimal sample: the inliers must over-determine F (and the final
#: 8-point refit needs 8 of them).
MIN_INLIERS = 8
#: Degeneracy hint: a homography is fitted to the inliers with a threshold this many times the
#: Sampson threshold (at equal confidence the symmetric transfer error of an inlier is about
#: 2.5x its Sampson distance, see :func:`~selfcal.fundamental.homography_transfer_error`;
#: the margin covers images of different scale) ...
PLANE_THRESHOLD_FACTOR = 3.0
#: ... and when it explains at least this fraction of them, F is flagged as unreliable.
PLANE_INLIER_RATIO = 0.9
#: Samples tried for the hint; a dominant homography is found in a few (high inlier ratio).
PLANE_MAX_ITERATIONS = 100


def _plane_hint(x1: np.ndarray, x2: np.ndarray, threshold: float, rng: np.random.Generator,
                cv2: Any = None) -> float | None:
    """Fraction of the F-inliers explained by one homography (None if none can be fitted).

    With OpenCV its USAC homography fit is used (about 0.3 ms for 200 points, against ~20 ms
    for the numpy RANSAC, which would otherwise dominate :func:`estimate_fundamental`); the
    fraction is always measured with our own transfer error.
    """
    if len(x1) < 5:
        return None
    thr = PLANE_THRESHOLD_FACTOR * threshold
    if cv2 is not None:
        H, _ = cv2.findHomography(x1, x2, cv2.USAC_MAGSAC, thr, maxIters=PLANE_MAX_ITERATIONS,
                                  confidence=0.99)
        if H is None or not np.all(np.isfinite(H)):
            return None
        return float(np.mean(homography_transfer_error(H, x1, x2) < thr))
    try:
        outcome = ransac_homography(
            x1, x2, threshold=thr, confidence=0.99, max_iterations=PLANE_MAX_ITERATIONS,
            rng=rng, normalization="isotropic")
    except InputError:
        return None
    if outcome.residuals is None:
        return None
    return float(np.mean(outcome.residuals < thr))


def _random_inlier_probability(x1: np.ndarray, x2: np.ndarray, threshold: float) -> float:
    """Probability that a uniformly random match is a Sampson inlier of a given F: it must
    fall in the band of half-width ``sqrt(2) threshold`` around its epipolar line (the
    Sampson distance is ``d / sqrt(2)`` for a distance ``d`` to the line in images of similar
    scale), ``alpha = 2 D w / A`` over the bounding box (diameter D, area A) of the points of
    the larger image; ORSA's ``alpha`` (Moisan and Stival 2004)."""
    alphas = []
    for x in (x1, x2):
        D, A = bounding_box(x)
        alphas.append(2.0 * D * np.sqrt(2.0) * threshold / A)
    return float(min(alphas))


def _ransac_fundamental(x1: np.ndarray, x2: np.ndarray, *, threshold: float, confidence: float,
                        max_iterations: int, rng: np.random.Generator, normalization: str,
                        refit: Callable[[np.ndarray], np.ndarray | None]) -> RansacOutcome:
    """Numpy LO-RANSAC loop for F (7-point samples, Sampson distance, MSAC, LO).

    Raises InputError (naming x1 or x2) when all points of one image coincide.
    """
    T1 = normalization_transform(x1, normalization, "x1")
    T2 = normalization_transform(x2, normalization, "x2")
    # normalize once for the minimal samples; the refits normalize their own inlier sets
    x1n = homogeneous(x1) @ T1.T
    x2n = homogeneous(x2) @ T2.T

    def solve_minimal(idx: np.ndarray) -> list[np.ndarray]:
        out = []
        for Fn in seven_point_normalized(x1n[idx], x2n[idx]):
            F = T2.T @ Fn @ T1
            out.append(F / np.linalg.norm(F))
        return out

    return run_ransac(
        num_points=len(x1), sample_size=SAMPLE_SIZE, solve_minimal=solve_minimal,
        residuals=lambda F: sampson_distances(F, x1, x2), refit=refit, min_refit=MIN_INLIERS,
        threshold=threshold, confidence=confidence, max_iterations=max_iterations, rng=rng)


def estimate_fundamental(x1: np.ndarray, x2: np.ndarray, method: str = "auto",
                         threshold: float = 1.0, confidence: float = 0.999,
                         max_iterations: int = 10000,
                         rng: np.random.Generator | int | None = None,
                         normalization: str = "isotropic") -> FundamentalResult:
    """Robust fundamental matrix ``x2^T F x1 = 0`` from matches that may contain outliers.

    Finds the inliers by hypothesize-and-verify, then refits F by the normalized 8-point
    algorithm on the inliers until the inlier set is stable, so F is the same kind of
    estimate whichever method found the inliers. The entry point for raw feature matches;
    for clean matches :func:`fundamental_8pt` is enough.

    Parameters
    ----------
    x1, x2 : (N, 2) array_like, N >= 8
        Matching pixel coordinates in image 1 and image 2 ((N, 3) homogeneous is accepted).
    method : {"auto", "magsac", "lo-ransac", "8pt"}
        ``"magsac"``: OpenCV's MAGSAC++ (``cv2.findFundamentalMat`` with
        ``cv2.USAC_MAGSAC``) for the inlier set; ``"lo-ransac"``: the pure-numpy estimator
        (7-point samples, Sampson distance, MSAC score, adaptive stopping, local
        optimization by iterated 8-point fits with a shrinking threshold on every new best);
        ``"auto"``: ``"magsac"`` if OpenCV is installed, else ``"lo-ransac"``; ``"8pt"``:
        one fit on all points, all of them inliers.
    threshold : float
        Inlier threshold on the Sampson distance (:func:`sampson_error`) in pixels; about
        2.6 sigma keeps 99 % of inliers with Gaussian noise sigma on every coordinate.
        OpenCV is given the same number.
    confidence : float in (0, 1)
        Probability of drawing at least one all-inlier sample, for the adaptive count
        ``log(1 - confidence) / log(1 - w^7)`` at inlier ratio ``w``.
    max_iterations : int
        Upper bound on the number of samples.
    rng : numpy.random.Generator, int or None
        Randomness of the numpy estimators (also of the degeneracy hint). OpenCV uses its
        own fixed seed, so ``"magsac"`` is deterministic too, but ignores ``rng``.
    normalization : {"isotropic", "non-isotropic", "none"}
        Coordinate normalization of every 8-point fit and of the 7-point samples (see
        :func:`fundamental_8pt`).

    Returns
    -------
    FundamentalResult
        Truthy on success. ``F`` (unit norm, largest entry positive) is the 8-point fit on
        ``inliers``, the correspondences with Sampson distance below ``threshold``;
        ``num_iterations`` counts samples (0 for OpenCV, which does not report it, and for
        ``"8pt"``). ``diagnostics.scores`` holds ``method`` (the one used), ``num_inliers``,
        ``inlier_ratio``, ``rms_sampson_error`` and ``median_sampson_error`` (px, over the
        inliers), ``iterations``, ``local_optimizations``, ``threshold`` and
        ``homography_inlier_ratio`` (the degeneracy hint below; None on failure).
        ``diagnostics.residual`` is the RMS Sampson error, ``singular_values`` those of the
        final normalized 8-point system (9, smallest last) and ``condition_number`` is
        ``s[0] / s[7]``, large when the inliers hardly determine F.
        Status ``TOO_FEW_INLIERS`` (F None) when fewer than 8 inliers remain or OpenCV finds
        no F; ``DEGENERATE`` (F None) when every sample was degenerate or the inliers do not
        determine F (8th singular value ~0, e.g. an exactly planar scene).

    Raises
    ------
    InputError
        Fewer than 8 points, shape mismatch, NaN or inf, unknown method or normalization,
        ``threshold <= 0``, ``confidence`` outside (0, 1), ``max_iterations < 1``, bad rng.
    ImportError
        ``method="magsac"`` without OpenCV.

    Notes
    -----
    Degeneracy hint: when a homography explains at least 90 % of the inliers (within 3
    times the threshold in symmetric transfer error), the scene is (dominantly) planar or
    the camera barely translated, and F is unreliable even though it fits (Hartley-Zisserman
    section 11.9; Chum et al. 2005). The status stays OK, but ``diagnostics.configuration``
    is ``"dominant plane or pure rotation"`` and the message says so; check for a homography
    (:func:`estimate_homography`) before using such an F for calibration.

    References
    ----------
    .. [1] R. I. Hartley, "In defense of the eight-point algorithm", IEEE TPAMI 19(6), 1997.
    .. [2] R. Hartley, A. Zisserman, "Multiple View Geometry in Computer Vision", 2nd ed.,
       2004, Algorithms 11.4 and 4.4 (the RANSAC and its adaptive count).
    .. [3] K. Lebeda, J. Matas, O. Chum, "Fixing the locally optimized RANSAC", BMVC 2012.
    .. [4] D. Barath, J. Noskova, M. Ivashechkin, J. Matas, "MAGSAC++, a fast, reliable and
       accurate robust estimator", CVPR 2020.
    .. [5] O. Chum, T. Werner, J. Matas, "Two-view geometry estimation unaffected by a
       dominant plane", CVPR 2005.

    Examples
    --------
    >>> import numpy as np
    >>> from selfcal.fundamental import estimate_fundamental
    >>> rng = np.random.default_rng(0)
    >>> X = rng.uniform([-1, -1, 4], [1, 1, 8], (80, 3))
    >>> x1 = 500 * X[:, :2] / X[:, 2:] + 320
    >>> X2 = X + [0.5, 0.1, 0.0]
    >>> x2 = 500 * X2[:, :2] / X2[:, 2:] + 320
    >>> x2[:20] = rng.uniform(0, 640, (20, 2))                       # a quarter outliers
    >>> result = estimate_fundamental(x1, x2, method="lo-ransac", rng=0)
    >>> bool(result), bool(result.inliers[20:].all()), int(result.inliers[:20].sum()) < 3
    (True, True, True)
    """
    x1, x2 = as_point_pair(x1, x2, MIN_INLIERS)
    choice(method, "method", METHODS)
    choice(normalization, "normalization", NORMALIZATIONS)
    threshold = as_positive(threshold, "threshold")
    confidence = as_probability(confidence, "confidence")
    max_iterations = as_count(max_iterations, "max_iterations")
    gen = as_rng(rng)
    check_float_range(x1, x2, threshold)
    used, cv2 = resolve_method(method, "lo-ransac")
    n = len(x1)

    def refit(mask: np.ndarray) -> np.ndarray | None:
        try:
            return solve_8pt(x1[mask], x2[mask], normalization)[0]
        except InputError:  # the inlier subset admits no normalization: not a usable fit
            return None

    if used == "8pt":
        fit = RobustFit(None, np.ones(n, dtype=bool), 0, 0, Status.OK, "")
    else:
        fit = robust_fit(
            method=used, cv2=cv2,
            cv2_estimate=lambda: cv2.findFundamentalMat(
                x1, x2, cv2.USAC_MAGSAC, threshold, confidence, max_iterations),
            ransac=lambda: _ransac_fundamental(
                x1, x2, threshold=threshold, confidence=confidence,
                max_iterations=max_iterations, rng=gen, normalization=normalization,
                refit=refit),
            residuals=lambda F: sampson_distances(F, x1, x2), refit=refit,
            threshold=threshold, min_inliers=MIN_INLIERS, what="F")
    scores: dict[str, Any] = {
        "method": used, "threshold": threshold,
        "iterations": None if used == "magsac" else fit.num_iterations,
        "local_optimizations": fit.num_local_optimizations, "homography_inlier_ratio": None}
    if fit.status != Status.OK:
        if fit.inliers is not None:
            scores["num_inliers"] = int(np.count_nonzero(fit.inliers))
        return FundamentalResult(
            F=None, status=fit.status, inliers=fit.inliers, num_iterations=fit.num_iterations,
            diagnostics=Diagnostics(message=fit.message, scores=scores))
    final = conclude_fit(
        fit, method=used, solve=lambda m: solve_8pt(x1[m], x2[m], normalization),
        residuals=lambda F: sampson_distances(F, x1, x2), rank_index=7, rank_tol=RANK_TOL,
        what="F", degenerate_because="planar scene, pure rotation or repeated points",
        alpha=None if used == "8pt" else _random_inlier_probability(x1, x2, threshold),
        sample_size=SAMPLE_SIZE, models_per_sample=3, num_points=n)
    mask, k = final.inliers, final.num_inliers
    scores["log10_false_alarms"] = final.log10_nfa
    common: dict[str, Any] = {}
    if final.residuals is not None:
        rms = float(np.sqrt(np.mean(final.residuals**2)))
        scores.update(num_inliers=k, inlier_ratio=k / n, rms_sampson_error=rms,
                      median_sampson_error=float(np.median(final.residuals)))
        common = {"singular_values": final.singular_values,
                  "condition_number": final.condition_number, "residual": rms}
    if final.status != Status.OK:
        return FundamentalResult(
            F=None, status=final.status, inliers=mask, num_iterations=fit.num_iterations,
            diagnostics=Diagnostics(message=final.message, configuration=final.configuration,
                                    scores=scores, **common))
    F = final.model
    if used == "8pt":
        message = f"8pt: direct fit on all {n} correspondences, RMS Sampson error {rms:.3g} px"
    else:
        message = (f"{used}: {k} of {n} correspondences are inliers ({100 * k / n:.1f} %) at "
                   f"{threshold:g} px Sampson distance, RMS {rms:.3g} px, "
                   f"{iteration_note(used, fit.num_iterations)}")
    configuration = None
    ratio = _plane_hint(x1[mask], x2[mask], threshold, gen, cv2)
    scores["homography_inlier_ratio"] = ratio
    if ratio is not None and ratio >= PLANE_INLIER_RATIO:
        configuration = "dominant plane or pure rotation"
        message += (f"; warning: a homography explains {100 * ratio:.0f} % of the inliers "
                    "(dominant plane or pure rotation), F is unreliable")
    return FundamentalResult(
        F=F, status=Status.OK, inliers=mask, num_iterations=fit.num_iterations,
        diagnostics=Diagnostics(message=message, configuration=configuration, scores=scores,
                                **common))
