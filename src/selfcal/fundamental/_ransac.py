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


#: A model is accepted only when its number of false alarms (Moisan and Stival 2004) is below
#: this: the expected number of models that uniformly random matches would support as well,
#: over every hypothesis tried. 1 is the a contrario convention ("meaningful").
MAX_FALSE_ALARMS = 1.0


def log10_false_alarms(num_points: int, num_inliers: int, sample_size: int,
                       models_per_sample: int, alpha: float) -> float:
    """``log10 NFA`` of a model with ``num_inliers`` of ``num_points`` matches (ORSA).

    ``NFA = m (n - s) C(n, k) C(k, s) alpha^(k - s)``: ``m`` models per minimal sample of
    size ``s``, ``n - s`` possible inlier counts, ``C(n, k) C(k, s)`` ways of choosing the
    inliers and the sample among them, and ``alpha`` the probability that a uniformly random
    match falls within the threshold of a given model (Moisan and Stival 2004, eq. 9;
    Moisan, Moulon and Monasse 2012 for homographies). Below 0 (NFA < 1): random matches
    would not be expected to support any model this well.
    """
    n, k, s = num_points, num_inliers, sample_size
    if k <= s or n <= s:
        return math.inf
    a = min(max(alpha, 1e-300), 1.0)
    log_comb = (math.lgamma(n + 1) - math.lgamma(k + 1) - math.lgamma(n - k + 1)
                + math.lgamma(k + 1) - math.lgamma(s + 1) - math.lgamma(k - s + 1))
    return (math.log10(models_per_sample * (n - s)) + log_comb / math.log(10)
            + (k - s) * math.log10(a))


def bounding_box(x: np.ndarray) -> tuple[float, float]:
    """``(diameter, area)`` of the axis-aligned bounding box of (N, 2) points (area >= 1 px^2,
    so that a degenerate box still gives a finite probability)."""
    ext = x.max(axis=0) - x.min(axis=0)
    return float(np.hypot(*ext)), float(max(ext[0] * ext[1], 1.0))


#: Coordinates this far from the origin, in units of their spread, cannot carry a pixel-space
#: model: with float64's 2.2e-16 the rounding error of ``x2^T F x1`` is ~eps (M / d)^2 d px
#: for magnitude M and spread d, i.e. 0.01 px at M / d = 1e6 and 100 px at 1e8.
def check_float_range(x1: np.ndarray, x2: np.ndarray, threshold: float) -> None:
    """Raise InputError when float64 cannot resolve ``threshold`` pixels at these coordinates.

    The bound ``eps (M / d)^2 d`` (``M`` largest coordinate, ``d`` mean distance to the
    centroid) estimates the rounding error of the epipolar or transfer residual of a model in
    pixel coordinates; where it exceeds the threshold the inliers and the model are noise.
    """
    worst, spread = 0.0, 0.0
    for x in (x1, x2):
        d = float(np.mean(np.linalg.norm(x - x.mean(axis=0), axis=1)))
        M = float(np.abs(x).max())
        if d > 0 and np.finfo(np.float64).eps * (M / d) ** 2 * d > worst:
            worst, spread = np.finfo(np.float64).eps * (M / d) ** 2 * d, d
    if worst > threshold:
        raise InputError(
            f"x1, x2: coordinates up to {max(np.abs(x1).max(), np.abs(x2).max()):.3g} px from "
            f"the origin with a spread of {spread:.3g} px: float64 resolves a pixel-space "
            f"model only to ~{worst:.3g} px, above the {threshold:g} px threshold; subtract a "
            "common offset from both images first")


@dataclass(frozen=True)
class FinalFit:
    """The inlier set of a :class:`RobustFit` refitted and judged once (F and H alike).

    ``status`` OK with ``model``; ``DEGENERATE`` when the inliers admit no fit or do not
    determine the model (``singular_values[rank_index] ~ 0``); ``TOO_FEW_INLIERS`` when
    uniformly random matches would support a model as well (``log10_nfa >= 0``).
    """

    model: Model | None
    status: Status
    message: str
    configuration: str | None
    inliers: np.ndarray
    num_inliers: int
    residuals: np.ndarray | None  # of the inliers, under ``model``
    singular_values: np.ndarray | None
    condition_number: float | None
    log10_nfa: float | None


def conclude_fit(fit: RobustFit, *, method: str, solve: Callable[[np.ndarray], tuple[Any, Any]],
                 residuals: Residuals, rank_index: int, rank_tol: float, what: str,
                 degenerate_because: str, alpha: float | None, sample_size: int,
                 models_per_sample: int, num_points: int) -> FinalFit:
    """Refit ``fit.inliers`` with ``solve`` (mask -> ``(model, singular values)``), measure
    the inliers and decide OK / DEGENERATE / TOO_FEW_INLIERS.

    ``alpha`` is the probability that a random match is an inlier of a given model (None for
    a direct fit on all points, which is not tested for significance).
    """
    mask = fit.inliers
    assert mask is not None
    k = int(np.count_nonzero(mask))
    try:  # the singular values of the final system tell whether the inliers determine it
        model_all, s = solve(mask)
    except InputError as exc:
        return FinalFit(None, Status.DEGENERATE, f"{method}: {exc}", None, mask, k, None, None,
                        None, None)
    model = model_all if fit.model is None else fit.model
    r_in = residuals(model)[mask]
    cond = float(s[0] / s[rank_index]) if s[rank_index] > 0 else float("inf")
    nfa = None if alpha is None else log10_false_alarms(num_points, k, sample_size,
                                                        models_per_sample, alpha)
    common = dict(inliers=mask, num_inliers=k, residuals=r_in, singular_values=s,
                  condition_number=cond, log10_nfa=nfa)
    if s[rank_index] <= rank_tol * s[0]:
        return FinalFit(None, Status.DEGENERATE,
                        f"{method}: the {k} inliers do not determine {what} ({rank_index + 1}th "
                        f"singular value {s[rank_index]:.2g} of the final system ~ 0): "
                        f"{degenerate_because}", f"rank-deficient {what} system", **common)
    if nfa is not None and nfa >= math.log10(MAX_FALSE_ALARMS):
        return FinalFit(None, Status.TOO_FEW_INLIERS,
                        f"{method}: {k} of {num_points} matches support {what}, but uniformly "
                        f"random matches would do as well at this threshold (number of false "
                        f"alarms 10^{nfa:.1f} >= {MAX_FALSE_ALARMS:g}; a random match is an "
                        f"inlier with probability {alpha:.2g}): no significant {what}",
                        "not significant", **common)
    return FinalFit(model, Status.OK, "", None, **common)
