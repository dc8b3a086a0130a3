"""Homographies between two images: normalized DLT, transfer error, robust estimation.

Convention: ``x2 ~ H x1`` for a pixel ``x1`` in image 1 matching ``x2`` in image 2, points as
(N, 2) arrays. A homography relates the images of a planar scene, or any scene seen by a
purely rotating camera (``H = K2 R K1^-1``), which is where the fundamental matrix is
undefined. Every H returned is scaled so that ``H[2, 2] = 1``, unless ``|H[2, 2]|`` is ~0
(the origin of image 1 maps to infinity), in which case it has unit Frobenius norm and its
largest-magnitude entry positive.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import InputError
from ..geometry.normalization import homogeneous, normalization_transform
from ..results import Diagnostics, HomographyResult, Status
from ..validation import (
    RANK_TOL,
    as_count,
    as_matrix,
    as_point_pair,
    as_positive,
    as_probability,
    as_rng,
    choice,
    unit_max,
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
from .linear import NORMALIZATIONS, canonical_scale, null_space_svd

__all__ = ["estimate_homography", "homography_dlt", "homography_transfer_error"]

METHODS = ("auto", "magsac", "lo-ransac", "dlt")
SAMPLE_SIZE = 4
#: Robust estimation needs one inlier more than a minimal sample, so that the inliers
#: over-determine H (any 4 points in general position are fitted exactly).
MIN_INLIERS = SAMPLE_SIZE + 1
#: ``|H[2, 2]|`` below this (for unit-norm H) counts as 0 and H keeps unit norm.
H33_TOL = 1e-10
#: Minimal samples with three (normalized) points this close to collinear are skipped.
COLLINEAR_TOL = 1e-8
#: A homography (scaled to a unit largest entry) with a larger condition number is singular
#: to double precision: no transfer error through its inverse is meaningful.
MAX_CONDITION = 1e14
_TRIPLES = ((0, 1, 2), (0, 1, 3), (0, 2, 3), (1, 2, 3))


def scale_homography(H: np.ndarray) -> np.ndarray:
    """``H / H[2, 2]``, or unit norm with a deterministic sign when ``H[2, 2]`` is ~0."""
    H = canonical_scale(H)
    return H / H[2, 2] if abs(H[2, 2]) > H33_TOL else H


def dlt_design_matrix(x1h: np.ndarray, x2h: np.ndarray) -> np.ndarray:
    """(2N, 9) matrix of the two independent rows of ``x2 x (H x1) = 0`` per point."""
    n = len(x1h)
    A = np.zeros((2 * n, 9))
    x, y, w = x2h.T
    A[0::2, 3:6] = -w[:, None] * x1h
    A[0::2, 6:9] = y[:, None] * x1h
    A[1::2, 0:3] = w[:, None] * x1h
    A[1::2, 6:9] = -x[:, None] * x1h
    return A


def solve_dlt(x1: np.ndarray, x2: np.ndarray, normalization: str
              ) -> tuple[np.ndarray, np.ndarray]:
    """Unvalidated DLT core: ``(H, singular values of the normalized design matrix)``."""
    T1 = normalization_transform(x1, normalization, "x1")
    T2 = normalization_transform(x2, normalization, "x2")
    s, Vt = null_space_svd(dlt_design_matrix(homogeneous(x1) @ T1.T, homogeneous(x2) @ T2.T))
    # T2 x2 ~ Hn T1 x1  =>  x2 ~ T2^-1 Hn T1 x1
    return scale_homography(np.linalg.solve(T2, Vt[-1].reshape(3, 3) @ T1)), s


def transfer_errors(H: np.ndarray, x1: np.ndarray, x2: np.ndarray) -> np.ndarray:
    """Unvalidated core of :func:`homography_transfer_error`; inf where undefined."""
    try:
        Hinv = np.linalg.inv(H)
    except np.linalg.LinAlgError:
        return np.full(len(x1), np.inf)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        p2 = homogeneous(x1) @ H.T
        p1 = homogeneous(x2) @ Hinv.T
        d2 = np.sum((p2[:, :2] / p2[:, 2:] - x2) ** 2, axis=1)
        d1 = np.sum((p1[:, :2] / p1[:, 2:] - x1) ** 2, axis=1)
        e = np.sqrt(d1 + d2)
    e[~np.isfinite(e)] = np.inf  # a point mapped to infinity is infinitely far
    return e


def homography_dlt(x1: np.ndarray, x2: np.ndarray, normalization: str = "isotropic"
                   ) -> np.ndarray:
    """Homography ``x2 ~ H x1`` by the normalized direct linear transform (DLT).

    Least squares on the algebraic error of ``x2 x (H x1) = 0`` (two rows per point) after a
    normalizing transform of each image; exact for 4 points in general position. Use it on
    outlier-free matches; for raw matches use :func:`estimate_homography`.

    Parameters
    ----------
    x1, x2 : (N, 2) array_like, N >= 4
        Matching pixel coordinates in image 1 and image 2 ((N, 3) homogeneous is accepted).
    normalization : {"isotropic", "non-isotropic", "none"}
        As in :func:`selfcal.geometry.normalization_transform`.

    Returns
    -------
    H : (3, 3) ndarray
        With ``H[2, 2] = 1``, or unit Frobenius norm if ``H[2, 2]`` is ~0.

    Raises
    ------
    InputError
        Fewer than 4 points, shape mismatch, NaN or inf, unknown normalization, or all
        points of one image coincide.

    Notes
    -----
    Degenerate (the solution is not unique) when three of four points are collinear or,
    with more points, when all points of one image lie on a line; a solution is returned
    anyway and :func:`estimate_homography` reports the degeneracy.

    References
    ----------
    .. [1] R. Hartley, A. Zisserman, "Multiple View Geometry in Computer Vision", 2nd ed.,
       2004, Algorithm 4.2.
    .. [2] R. I. Hartley, "In defense of the eight-point algorithm", IEEE TPAMI 19(6), 1997.

    Examples
    --------
    >>> import numpy as np
    >>> from selfcal.fundamental import homography_dlt
    >>> x1 = np.array([[0.0, 0], [100, 0], [100, 100], [0, 100], [50, 20]])
    >>> H = homography_dlt(x1, 2 * x1 + [10, 20])
    >>> np.allclose(H, [[2, 0, 10], [0, 2, 20], [0, 0, 1]])
    True
    """
    x1, x2 = as_point_pair(x1, x2, SAMPLE_SIZE)
    choice(normalization, "normalization", NORMALIZATIONS)
    return solve_dlt(x1, x2, normalization)[0]


def homography_transfer_error(H: np.ndarray, x1: np.ndarray, x2: np.ndarray) -> np.ndarray:
    """Symmetric transfer error of each correspondence under H, in pixels.

    ``sqrt(d(x2, H x1)^2 + d(x1, H^-1 x2)^2)`` with ``d`` the Euclidean distance between
    inhomogeneous points: the square root of Hartley-Zisserman eq. (4.7), per point, so
    that it compares with a pixel threshold. With Gaussian noise sigma on every coordinate
    and a homography close to a similarity of scale 1 its RMS is about ``2 sqrt(2) sigma``.

    Parameters
    ----------
    H : (3, 3) array_like
        Invertible homography with ``x2 ~ H x1`` (any scale).
    x1, x2 : (N, 2) array_like
        Matching pixel coordinates in image 1 and image 2 ((N, 3) homogeneous is accepted).

    Returns
    -------
    (N,) ndarray
        Non-negative distances in pixels; ``inf`` where a point is mapped to infinity.

    Raises
    ------
    InputError
        H not a finite invertible (3, 3) matrix, wrong point shapes, mismatched lengths,
        NaN or inf.

    References
    ----------
    .. [1] R. Hartley, A. Zisserman, "Multiple View Geometry in Computer Vision", 2nd ed.,
       2004, section 4.2.2, eq. (4.7).

    Examples
    --------
    >>> import numpy as np
    >>> from selfcal.fundamental import homography_transfer_error
    >>> H = np.array([[1.0, 0, 5], [0, 1, 0], [0, 0, 1]])  # shift by 5 px in x
    >>> homography_transfer_error(H, [[0.0, 0.0]], [[5.0, 3.0]])  # sqrt(3^2 + 3^2)
    array([4.24264069])
    """
    H = unit_max(as_matrix(H, "H"))  # the transfer error is scale-free in H
    cond = _condition(H)
    if cond > MAX_CONDITION:
        raise InputError(
            f"H: expected an invertible homography, got a singular matrix "
            f"(condition number {cond:.3g})")
    x1, x2 = as_point_pair(x1, x2, 1)
    return transfer_errors(H, x1, x2)


def _homography_4pt(x1n: np.ndarray, x2n: np.ndarray, T1: np.ndarray, T2: np.ndarray
                    ) -> list[np.ndarray]:
    """Minimal solver on 4 normalized points; [] if three are collinear in either image."""
    for i, j, k in _TRIPLES:
        if (abs(np.linalg.det(x1n[[i, j, k]])) < COLLINEAR_TOL
                or abs(np.linalg.det(x2n[[i, j, k]])) < COLLINEAR_TOL):
            return []
    _, Vt = null_space_svd(dlt_design_matrix(x1n, x2n))
    H = np.linalg.solve(T2, Vt[-1].reshape(3, 3) @ T1)
    return [H / np.linalg.norm(H)]


def ransac_homography(x1: np.ndarray, x2: np.ndarray, *, threshold: float, confidence: float,
                      max_iterations: int, rng: np.random.Generator, normalization: str,
                      local_optimization: bool = True) -> RansacOutcome:
    """Numpy RANSAC for H (4-point samples, symmetric transfer error, MSAC, LO).

    Raises InputError (naming x1 or x2) when all points of one image coincide.
    """
    T1 = normalization_transform(x1, normalization, "x1")
    T2 = normalization_transform(x2, normalization, "x2")
    # normalize once for the minimal samples: 4-point DLTs in pixels are badly conditioned
    x1n = homogeneous(x1) @ T1.T
    x2n = homogeneous(x2) @ T2.T

    def refit(mask: np.ndarray) -> np.ndarray | None:
        try:
            return solve_dlt(x1[mask], x2[mask], normalization)[0]
        except InputError:
            return None

    return run_ransac(
        num_points=len(x1), sample_size=SAMPLE_SIZE,
        solve_minimal=lambda idx: _homography_4pt(x1n[idx], x2n[idx], T1, T2),
        residuals=lambda H: transfer_errors(H, x1, x2), refit=refit, min_refit=SAMPLE_SIZE,
        threshold=threshold, confidence=confidence, max_iterations=max_iterations, rng=rng,
        local_optimization=local_optimization)


def _condition(H: np.ndarray) -> float:
    """Condition number of ``H`` scaled to a unit largest entry (inf when singular)."""
    cond = float(np.linalg.cond(unit_max(H)))
    return cond if np.isfinite(cond) else float("inf")


def _random_inlier_probability(x2: np.ndarray, threshold: float) -> float:
    """Probability that a uniformly random match is an inlier of a given H: ``x2`` must fall
    within ``threshold`` of ``H x1``, ``alpha = pi threshold^2 / A`` over the bounding box of
    the points of image 2 (Moisan, Moulon and Monasse 2012)."""
    return float(np.pi * threshold**2 / bounding_box(x2)[1])


def estimate_homography(x1: np.ndarray, x2: np.ndarray, method: str = "auto",
                        threshold: float = 3.0, confidence: float = 0.999,
                        max_iterations: int = 10000,
                        rng: np.random.Generator | int | None = None,
                        normalization: str = "isotropic") -> HomographyResult:
    """Robust homography ``x2 ~ H x1`` from matches that may contain outliers.

    Hypothesize and verify, then refit H by the normalized DLT on the inliers until the
    inlier set is stable. Use it for planar scenes and purely rotating cameras, or to test
    whether a homography explains the matches (then F is unreliable).

    Parameters
    ----------
    x1, x2 : (N, 2) array_like, N >= 4
        Matching pixel coordinates in image 1 and image 2 ((N, 3) homogeneous is accepted).
    method : {"auto", "magsac", "lo-ransac", "dlt"}
        ``"magsac"``: OpenCV's MAGSAC++ (``cv2.findHomography`` with ``cv2.USAC_MAGSAC``)
        for the inlier set, followed by our DLT refit; ``"lo-ransac"``: the pure-numpy
        estimator (4-point samples, MSAC score, adaptive stopping, local optimization by
        iterated DLT with a shrinking threshold); ``"auto"``: ``"magsac"`` if OpenCV is
        installed, else ``"lo-ransac"``; ``"dlt"``: one fit on all points, all of them inliers.
    threshold : float
        Inlier threshold on the symmetric transfer error (:func:`homography_transfer_error`)
        in pixels; about 6 sigma keeps 99 % of inliers with Gaussian noise sigma. OpenCV is
        given it as its (one-sided) reprojection threshold.
    confidence : float in (0, 1)
        Probability of drawing at least one all-inlier sample, for the adaptive count.
    max_iterations : int
        Upper bound on the number of samples.
    rng : numpy.random.Generator, int or None
        Randomness of the numpy estimator. OpenCV uses its own fixed seed, so ``"magsac"``
        is deterministic too but ignores ``rng``.
    normalization : {"isotropic", "non-isotropic", "none"}
        Coordinate normalization of every DLT (see :func:`homography_dlt`).

    Returns
    -------
    HomographyResult
        Truthy on success. ``H`` (``H[2, 2] = 1``) is the DLT on ``inliers``, which are the
        correspondences with transfer error below ``threshold``; ``num_iterations`` counts
        samples (0 for OpenCV, which does not report it, and for ``"dlt"``).
        ``diagnostics.scores`` holds ``method`` (the method used), ``num_inliers``,
        ``inlier_ratio``, ``rms_transfer_error`` and ``median_transfer_error`` (px, over the
        inliers), ``iterations``, ``local_optimizations`` and ``threshold``;
        ``diagnostics.residual`` is the RMS transfer error, ``singular_values`` those of the
        final normalized DLT system and ``condition_number`` is ``s[0] / s[7]`` (large when
        the inliers hardly determine H). Status ``TOO_FEW_INLIERS`` when fewer than 5
        inliers remain (or OpenCV finds none), ``DEGENERATE`` when the inliers do not
        determine H (collinear or coincident points); H is None then.

    Raises
    ------
    InputError
        Fewer than 4 points, shape mismatch, NaN or inf, unknown method or normalization,
        ``threshold <= 0``, ``confidence`` outside (0, 1), ``max_iterations < 1``, bad rng.
    ImportError
        ``method="magsac"`` without OpenCV.

    Notes
    -----
    A direct fit (``"dlt"``) trusts every match; robust methods need one inlier more than
    the minimal sample, so 4 matches always give ``TOO_FEW_INLIERS`` with them.

    References
    ----------
    .. [1] R. Hartley, A. Zisserman, "Multiple View Geometry in Computer Vision", 2nd ed.,
       2004, Algorithms 4.2 and 4.6.
    .. [2] D. Barath, J. Noskova, M. Ivashechkin, J. Matas, "MAGSAC++, a fast, reliable and
       accurate robust estimator", CVPR 2020.
    .. [3] K. Lebeda, J. Matas, O. Chum, "Fixing the locally optimized RANSAC", BMVC 2012.

    Examples
    --------
    >>> import numpy as np
    >>> from selfcal.fundamental import estimate_homography
    >>> rng = np.random.default_rng(0)
    >>> x1 = rng.uniform(0, 640, (60, 2))
    >>> x2 = x1 @ [[0.9, 0.1], [-0.1, 0.9]] + [30, -5]
    >>> x2[:20] = rng.uniform(0, 640, (20, 2))                       # one third outliers
    >>> result = estimate_homography(x1, x2, method="lo-ransac", rng=0)
    >>> bool(result), result.num_inliers
    (True, 40)
    """
    x1, x2 = as_point_pair(x1, x2, SAMPLE_SIZE)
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
            return solve_dlt(x1[mask], x2[mask], normalization)[0]
        except InputError:
            return None

    if used == "dlt":
        fit = RobustFit(None, np.ones(n, dtype=bool), 0, 0, Status.OK, "")
    else:
        fit = robust_fit(
            method=used, cv2=cv2,
            cv2_estimate=lambda: cv2.findHomography(
                x1, x2, cv2.USAC_MAGSAC, threshold, maxIters=max_iterations,
                confidence=confidence),
            ransac=lambda: ransac_homography(
                x1, x2, threshold=threshold, confidence=confidence,
                max_iterations=max_iterations, rng=gen, normalization=normalization),
            residuals=lambda H: transfer_errors(H, x1, x2), refit=refit, threshold=threshold,
            min_inliers=MIN_INLIERS, what="H")
    scores: dict[str, Any] = {
        "method": used, "threshold": threshold,
        "iterations": None if used == "magsac" else fit.num_iterations,
        "local_optimizations": fit.num_local_optimizations}
    if fit.status != Status.OK:
        if fit.inliers is not None:
            scores["num_inliers"] = int(np.count_nonzero(fit.inliers))
        return HomographyResult(
            H=None, status=fit.status, inliers=fit.inliers, num_iterations=fit.num_iterations,
            diagnostics=Diagnostics(message=fit.message, scores=scores))
    final = conclude_fit(
        fit, method=used, solve=lambda m: solve_dlt(x1[m], x2[m], normalization),
        residuals=lambda H: transfer_errors(H, x1, x2), rank_index=7, rank_tol=RANK_TOL,
        what="H", degenerate_because="collinear or repeated points",
        alpha=None if used == "dlt" else _random_inlier_probability(x2, threshold),
        sample_size=SAMPLE_SIZE, models_per_sample=1, num_points=n)
    k = final.num_inliers
    scores["log10_false_alarms"] = final.log10_nfa
    common: dict[str, Any] = {}
    rms = float("inf")
    if final.residuals is not None:
        rms = float(np.sqrt(np.mean(final.residuals**2)))
        scores.update(num_inliers=k, inlier_ratio=k / n, rms_transfer_error=rms,
                      median_transfer_error=float(np.median(final.residuals)))
        common = {"singular_values": final.singular_values,
                  "condition_number": final.condition_number, "residual": rms}
    if final.status == Status.OK and (_condition(final.model) > MAX_CONDITION
                                      or not np.isfinite(rms)):
        # e.g. a tiny cluster of points far from the origin: the fit is singular in pixels
        reason = (f"the fitted homography is numerically singular (condition number "
                  f"{_condition(final.model):.3g}, RMS transfer error {rms:.3g} px)")
        return HomographyResult(
            H=None, status=Status.DEGENERATE, inliers=final.inliers,
            num_iterations=fit.num_iterations,
            diagnostics=Diagnostics(message=reason, configuration="singular homography",
                                    scores=scores, **common))
    if final.status != Status.OK:
        configuration = ("collinear points" if final.status == Status.DEGENERATE
                         and final.residuals is not None else final.configuration)
        return HomographyResult(
            H=None, status=final.status, inliers=final.inliers,
            num_iterations=fit.num_iterations,
            diagnostics=Diagnostics(message=final.message, configuration=configuration,
                                    scores=scores, **common))
    if used == "dlt":
        message = f"dlt: direct fit on all {n} correspondences, RMS transfer error {rms:.3g} px"
    else:
        message = (f"{used}: {k} of {n} correspondences are inliers ({100 * k / n:.1f} %) "
                   f"at {threshold:g} px symmetric transfer error, RMS {rms:.3g} px, "
                   f"{iteration_note(used, fit.num_iterations)}")
    return HomographyResult(H=final.model, status=Status.OK, inliers=final.inliers,
                            num_iterations=fit.num_iterations,
                            diagnostics=Diagnostics(message=message, scores=scores, **common))
