"""Machinery shared by the robust estimators of F and H: one idea in one place.

* :func:`adaptive_iterations` - the number of samples needed for a given confidence;
* :func:`draw_sample` - uniform minimal samples from the caller's Generator;
* :func:`msac_score` - the truncated-quadratic (MSAC) cost that ranks hypotheses;
* :func:`refine` / :func:`final_refit` - iterated least-squares refits on the inliers (the local
  optimization of LO-RANSAC and the final refit);
* :func:`run_ransac` - the hypothesize-and-verify loop itself;
* :func:`resolve_method` - ``"auto"`` -> OpenCV's MAGSAC++ when cv2 imports, else numpy;
* :func:`robust_fit` - either of them, then the final refit and the inlier-count check.

The loop is model-agnostic: it sees a model only through three callables, ``solve_minimal``
(sample indices -> candidate models), ``residuals`` (model -> (N,) distances in pixels, never
NaN) and ``refit`` (boolean mask -> least-squares model or None).

References
----------
.. [1] M. A. Fischler, R. C. Bolles, "Random sample consensus", CACM 24(6), 1981.
.. [2] P. H. S. Torr, A. Zisserman, "MLESAC: A new robust estimator with application to
   estimating image geometry", CVIU 78(1), 2000 (the MSAC score).
.. [3] O. Chum, J. Matas, J. Kittler, "Locally optimized RANSAC", DAGM 2003.
.. [4] K. Lebeda, J. Matas, O. Chum, "Fixing the locally optimized RANSAC", BMVC 2012
   (iterated least squares with a shrinking threshold).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import InputError
from ..results import Status

#: The local optimization starts its iterated least squares at this multiple of the threshold
#: and shrinks geometrically to the threshold (Lebeda et al. 2012, section 3).
LO_START_FACTOR = 3.0
#: Number of shrinking-threshold steps before the refits at the threshold itself.
LO_STEPS = 3
#: At most this many refits at the threshold until the inlier set stops changing.
MAX_REFIT_ROUNDS = 5

Model = Any
SolveMinimal = Callable[[np.ndarray], Sequence[Model]]
Residuals = Callable[[Model], np.ndarray]
Refit = Callable[[np.ndarray], "Model | None"]


def adaptive_iterations(num_inliers: int, num_points: int, sample_size: int,
                        confidence: float, max_iterations: int) -> int:
    """Samples needed to draw one all-inlier sample with probability ``confidence``.

    ``k = log(1 - confidence) / log(1 - w^s)`` with inlier ratio ``w`` and sample size ``s``
    (Fischler and Bolles 1981; Hartley-Zisserman eq. 4.18), clipped to ``[1, max_iterations]``.
    """
    if num_points <= 0:
        return max_iterations
    p_good = (num_inliers / num_points) ** sample_size
    if p_good <= 0.0:
        return max_iterations
    if p_good >= 1.0:
        return 1
    # log1p keeps the denominator accurate when w^s is tiny (many outliers, large samples)
    k = math.log(1.0 - confidence) / math.log1p(-p_good)
    return int(min(max_iterations, max(1, math.ceil(k))))


def draw_sample(rng: np.random.Generator, num_points: int, sample_size: int) -> np.ndarray:
    """``sample_size`` distinct indices in ``range(num_points)``, uniformly."""
    return rng.choice(num_points, size=sample_size, replace=False)


def msac_score(residuals: np.ndarray, threshold: float) -> float:
    """MSAC cost ``sum(min(r^2, threshold^2))`` (lower is better; Torr and Zisserman 2000).

    Unlike the inlier count it prefers, among models with the same inliers, the one that
    fits them more tightly, which also makes the local optimization's choice meaningful.
    """
    return float(np.minimum(residuals * residuals, threshold * threshold).sum())


def refine(model: Model, residuals_of_model: np.ndarray, *, residuals: Residuals, refit: Refit,
           threshold: float, min_refit: int, schedule: Sequence[float] = ()
           ) -> tuple[Model, np.ndarray, float]:
    """Iterated least-squares refits on the inliers; returns the best-scoring model.

    First one refit per threshold in ``schedule`` (each on the points within that threshold of
    the previous refit), then refits at ``threshold`` until the inlier set stops changing, the
    MSAC score stops improving, or :data:`MAX_REFIT_ROUNDS` is reached.

    Returns
    -------
    model, residuals, score
        The best model seen (possibly the input one), its residuals and MSAC score.
    """
    best = (model, residuals_of_model, msac_score(residuals_of_model, threshold))
    current = residuals_of_model
    for thr in schedule:
        mask = current < thr
        if np.count_nonzero(mask) < min_refit:
            break
        candidate = refit(mask)
        if candidate is None:
            break
        current = residuals(candidate)
        score = msac_score(current, threshold)
        if score < best[2]:
            best = (candidate, current, score)
    for _ in range(MAX_REFIT_ROUNDS):
        mask = best[1] < threshold
        if np.count_nonzero(mask) < min_refit:
            break
        candidate = refit(mask)
        if candidate is None:
            break
        r = residuals(candidate)
        score = msac_score(r, threshold)
        if score >= best[2]:
            break
        best = (candidate, r, score)
        if np.array_equal(r < threshold, mask):
            break
    return best


def final_refit(mask: np.ndarray, *, residuals: Residuals, refit: Refit, threshold: float,
                min_refit: int) -> tuple[Model, np.ndarray] | None:
    """Least-squares model on ``mask``, then :func:`refine`d at ``threshold``.

    The first refit is taken unconditionally, so that the returned model always comes from the
    least-squares solver on an inlier set (never from a minimal sample or a foreign library).
    Returns None when there are fewer than ``min_refit`` points or the refit fails.
    """
    if np.count_nonzero(mask) < min_refit:
        return None
    model = refit(mask)
    if model is None:
        return None
    model, r, _ = refine(model, residuals(model), residuals=residuals, refit=refit,
                         threshold=threshold, min_refit=min_refit)
    return model, r


@dataclass(frozen=True)
class RansacOutcome:
    """What :func:`run_ransac` found: the best model (None if no sample gave one)."""

    model: Model | None
    residuals: np.ndarray | None
    num_iterations: int
    num_local_optimizations: int


def run_ransac(*, num_points: int, sample_size: int, solve_minimal: SolveMinimal,
               residuals: Residuals, refit: Refit, min_refit: int, threshold: float,
               confidence: float, max_iterations: int, rng: np.random.Generator,
               local_optimization: bool = True) -> RansacOutcome:
    """Hypothesize-and-verify with MSAC scoring, adaptive stopping and local optimization.

    Each iteration draws one minimal sample, scores every candidate model it yields, and on a
    new best runs the local optimization (:func:`refine` with a threshold shrinking from
    :data:`LO_START_FACTOR` times ``threshold``; Chum et al. 2003, Lebeda et al. 2012) and
    updates the required number of iterations from the best model's inlier ratio
    (:func:`adaptive_iterations`). The final refit is left to the caller
    (:func:`final_refit`), which treats OpenCV's output the same way.
    """
    schedule = (threshold * LO_START_FACTOR ** (np.arange(LO_STEPS, 0, -1) / LO_STEPS)).tolist()
    best_model: Model | None = None
    best_r: np.ndarray | None = None
    best_score = math.inf
    required = max_iterations
    iterations = 0
    local_optimizations = 0
    while iterations < required:
        iterations += 1
        improved = False
        for model in solve_minimal(draw_sample(rng, num_points, sample_size)):
            r = residuals(model)
            score = msac_score(r, threshold)
            if score < best_score:
                best_model, best_r, best_score = model, r, score
                improved = True
        if not improved:
            continue
        if local_optimization:
            local_optimizations += 1
            best_model, best_r, best_score = refine(
                best_model, best_r, residuals=residuals, refit=refit, threshold=threshold,
                min_refit=min_refit, schedule=schedule)
        assert best_r is not None
        required = adaptive_iterations(int(np.count_nonzero(best_r < threshold)), num_points,
                                       sample_size, confidence, max_iterations)
    return RansacOutcome(best_model, best_r, iterations, local_optimizations)


def iteration_note(method: str, iterations: int) -> str:
    """How many samples were drawn, for a diagnostics message."""
    if method == "magsac":
        return "iterations not reported by OpenCV"
    return f"{iterations} iterations"


def resolve_method(method: str, fallback: str) -> tuple[str, Any]:
    """``(method actually used, cv2 module or None)``.

    ``"auto"`` becomes ``"magsac"`` when OpenCV imports and ``fallback`` otherwise; an explicit
    ``"magsac"`` without OpenCV raises ImportError (an environment problem, not bad input).
    OpenCV is imported lazily here because it is an optional extra (``selfcal[images]``).
    """
    if method not in ("auto", "magsac"):
        return method, None
    try:
        import cv2
    except ImportError:
        if method == "magsac":
            raise ImportError(
                f"method='magsac' needs OpenCV (pip install 'selfcal[images]'); "
                f"use method={fallback!r} for the pure-numpy estimator") from None
        return fallback, None
    return "magsac", cv2


@dataclass(frozen=True)
class RobustFit:
    """Outcome of :func:`robust_fit`: a refit model and its inliers, or why there is none."""

    model: Model | None
    inliers: np.ndarray | None
    num_iterations: int
    num_local_optimizations: int
    status: Status
    message: str


def robust_fit(*, method: str, cv2: Any, cv2_estimate: Callable[[], tuple[Any, Any]],
               ransac: Callable[[], RansacOutcome], residuals: Residuals, refit: Refit,
               threshold: float, min_inliers: int, what: str) -> RobustFit:
    """Inliers from OpenCV (``method == "magsac"``) or the numpy loop, then :func:`final_refit`.

    Both paths end the same way, so the returned model always comes from our least-squares
    solver and the inliers from our residuals at ``threshold``, whoever found them first.
    The refit starts from the points that OpenCV marks as inliers *and* whose residual under
    OpenCV's model is below ``threshold``, or from the inliers of the best numpy model.

    Parameters
    ----------
    cv2_estimate
        ``() -> (model, mask)`` calling OpenCV; may raise ``cv2.error`` or return None.
    ransac
        ``() -> RansacOutcome``; may raise InputError when the points admit no normalization.
    what
        Name of the model for messages (``"F"``, ``"H"``).
    """
    iterations = 0
    local_optimizations = 0
    if method == "magsac":
        try:
            model, mask = cv2_estimate()
        except cv2.error as exc:  # OpenCV rejects the data: a data-dependent failure
            return RobustFit(None, None, 0, 0, Status.TOO_FEW_INLIERS,
                             f"magsac: OpenCV failed ({str(exc).strip()})")
        if model is None or mask is None or np.shape(model) != (3, 3):
            return RobustFit(None, None, 0, 0, Status.TOO_FEW_INLIERS,
                             f"magsac: OpenCV found no {what}")
        # keep only what our own test also accepts: a least-squares refit is ruined by a few
        # gross outliers, and OpenCV's inlier criterion is not ours (MAGSAC++ marginalizes
        # over noise scales up to the threshold)
        start = np.asarray(mask).ravel().astype(bool)
        start &= residuals(np.asarray(model, dtype=np.float64)) < threshold
    else:
        try:
            outcome = ransac()
        except InputError as exc:
            return RobustFit(None, None, 0, 0, Status.DEGENERATE, f"{method}: {exc}")
        iterations = outcome.num_iterations
        local_optimizations = outcome.num_local_optimizations
        if outcome.model is None or outcome.residuals is None:
            return RobustFit(None, None, iterations, 0, Status.DEGENERATE,
                             f"{method}: every minimal sample was degenerate, no {what} found")
        start = outcome.residuals < threshold
    fit = final_refit(start, residuals=residuals, refit=refit, threshold=threshold,
                      min_refit=min_inliers)
    inliers = start if fit is None else fit[1] < threshold
    count = int(np.count_nonzero(inliers))
    if fit is None or count < min_inliers:
        return RobustFit(None, inliers, iterations, local_optimizations, Status.TOO_FEW_INLIERS,
                         f"{method}: {count} inliers at {threshold:g} px, at least "
                         f"{min_inliers} are needed to determine {what}")
    return RobustFit(fit[0], inliers, iterations, local_optimizations, Status.OK, "")
