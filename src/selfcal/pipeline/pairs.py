"""One image pair: robust F, the homography check, motion class, closed-form focal lengths.

Every stage is a small function on arrays so that it can be tested alone; :func:`analyze_pair`
chains them and returns a :class:`PairReport` (JSON-ready, what the user sees) together with
the arrays the later stages need (:class:`PairWork`).

The homography check
--------------------
A homography ``x2 ~ H x1`` is fitted to all matches. When it explains at least
:data:`HOMOGRAPHY_RATIO` of the F-inliers, the matches carry no (usable) parallax and F does
not determine the intrinsics. Two configurations give that, and they need different methods:

* a **pure rotation**, ``H = K R K^-1``: H is conjugate to a rotation for the true K, so for
  the principal point and the best focal length ``f`` the matrix ``K^-1 H K`` (scaled to
  det 1) has all three singular values 1 (:func:`rotation_consistency`); the pair goes to the
  rotation method;
* a **planar scene** seen from two centres, ``H = K (R + t n^T / d) K^-1``: no focal length
  makes ``K^-1 H K`` a rotation (its singular values spread by about ``|t| / d``); F-based
  calibration is refused.

Pure translation (``R = I``; rectified stereo) is recognised from F itself: ``F`` is then
skew-symmetric for any shared K (its symmetric part vanishes), and any focal length explains
it.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import InputError
from ..geometry import image_transform
from ..results import Status

__all__ = [
    "HOMOGRAPHY_RATIO",
    "PairReport",
    "PairWork",
    "analyze_pair",
    "focal_pp_sensitivity",
    "homography_check",
    "maximum_likelihood_focal",
    "rotation_consistency",
    "skew_fraction",
]

#: Fewer matches than this: the pair is not analysed.
MIN_MATCHES = 30
#: Fewer F-inliers than this: the pair is dropped.
MIN_INLIERS = 25
#: H explains at least this fraction of the F-inliers -> no usable parallax (planar/rotation).
HOMOGRAPHY_RATIO = 0.8
#: Symmetric transfer threshold of the homography check, in multiples of the F threshold
#: (an inlier's transfer error is about 2.3x its Sampson distance at equal confidence).
HOMOGRAPHY_THRESHOLD_FACTOR = 3.0
#: ``K^-1 H K`` (det 1) is a rotation when its singular values are within this of 1 ...
ROTATION_TOL = 0.01
#: ... and it is informative when the rotation angle exceeds this many degrees.
MIN_ROTATION_DEG = 1.0
#: F is that of a pure translation when ``|F + F^T| / (2 |F|)`` (image-normalized) is below this.
TRANSLATION_TOL = 0.03
#: Bootstrap resamples of the F-inliers for the std of a closed-form focal length.
BOOTSTRAP_SAMPLES = 24
#: Points per bootstrap resample at most (m-out-of-n bootstrap beyond).
BOOTSTRAP_MAX_POINTS = 400
#: Relative std above which a pair's focal estimate is too uncertain to inform K.
MAX_RELATIVE_STD = 0.25
#: At most this many inliers (a seeded random subset) enter a two-view maximum-likelihood
#: fit, and this many its principal-point sensitivity refits.
ML_MAX_POINTS = 1000
ML_SENSITIVITY_POINTS = 300
#: A closed form declared DEGENERATE with a score of at least this fraction of its threshold
#: is nearly degenerate only: the two-view maximum-likelihood estimate is tried instead.
RESCUE_FRACTION = 0.5


@dataclass(frozen=True)
class PairReport:
    """What happened to one image pair (JSON-ready via :meth:`as_dict`).

    Attributes
    ----------
    i, j : indices of the two images.
    num_matches : putative matches (ratio test and mutual check).
    num_inliers : inliers of the robust F (0 when no F).
    fundamental_status : status of :func:`~selfcal.fundamental.estimate_fundamental`.
    homography_inliers : inliers of the robust homography.
    homography_ratio : fraction of the F-inliers the homography explains (None: not computed).
    verdict : ``"general"`` (3-D parallax), ``"planar"`` (planar scene), ``"rotation"``
        (pure rotation), ``"translation"`` (pure translation), ``"small motion"``
        (near-duplicate views) or ``"unknown"`` (no F and no H).
    motion : Ma et al.'s motion class of F (``GENERAL``, ``PARALLEL``, ...) or None.
    method : how the focal length(s) of the pair were computed, "" if not.
    focal, focal_std : shared focal length and its one-sigma std in px (None if none).
    focal1, focal2 : per-view focal lengths for a varying-focal estimate (None otherwise).
    scores : named degeneracy and quality scores (documented in :func:`analyze_pair`).
    rejected : why the pair does not inform K, or None when it does.
    message : one sentence on the pair.
    """

    i: int
    j: int
    num_matches: int
    num_inliers: int = 0
    fundamental_status: str = ""
    homography_inliers: int = 0
    homography_ratio: float | None = None
    verdict: str = "unknown"
    motion: str | None = None
    method: str = ""
    focal: float | None = None
    focal_std: float | None = None
    focal1: float | None = None
    focal2: float | None = None
    scores: Mapping[str, Any] = field(default_factory=dict)
    rejected: str | None = None
    message: str = ""

    @property
    def used(self) -> bool:
        """Whether the pair informs K."""
        return self.rejected is None

    def as_dict(self) -> dict[str, Any]:
        from ..results import to_jsonable

        d = {k: to_jsonable(getattr(self, k)) for k in self.__dataclass_fields__}
        d["used"] = self.used
        return d


@dataclass(frozen=True)
class PairWork:
    """Arrays of one pair for the later stages (not part of the JSON report)."""

    F: np.ndarray | None = None
    H: np.ndarray | None = None
    f_inliers: np.ndarray | None = None
    h_inliers: np.ndarray | None = None
    index1: np.ndarray | None = None
    index2: np.ndarray | None = None
    x1: np.ndarray | None = None
    x2: np.ndarray | None = None


# ---------------------------------------------------------------------------- stage tests
def skew_fraction(F: np.ndarray, image_size: tuple[int, int]) -> float:
    """``|F + F^T| / (2 |F|)`` after mapping both images to ``[-1, 1]`` by the same transform.

    0 for the F of a pure translation seen by one camera (``F ~ K^-T [t]_x K^-1`` is
    skew-symmetric), whatever the translation direction and focal length; the same affine
    normalization of both images keeps that property and makes the number scale-free.
    """
    T = image_transform(image_size)
    Ti = np.linalg.inv(T)
    Fn = Ti.T @ F @ Ti
    return float(np.linalg.norm(Fn + Fn.T) / (2.0 * np.linalg.norm(Fn)))


def rotation_consistency(H: np.ndarray, principal_point: tuple[float, float],
                         image_size: tuple[int, int]) -> dict[str, float]:
    """How well ``H`` is a conjugate rotation ``K R K^-1`` for ``K = K(f, principal_point)``.

    Searches the focal length ``f`` (0.1 to 10 times the image diagonal, log scale, then a
    bounded scalar refinement) that makes the singular values of ``K^-1 H K`` (scaled to
    det 1) closest to 1.

    Returns
    -------
    dict
        ``rotation_residual``: ``max |sigma_i - 1|`` at the best f (0 for an exact conjugate
        rotation); ``rotation_focal``: that f in px; ``rotation_angle_deg``: the angle of the
        nearest rotation.
    """
    from scipy.optimize import minimize_scalar

    H = np.asarray(H, dtype=np.float64)
    cx, cy = principal_point
    diag = float(np.hypot(*image_size))

    def residual(logf: float) -> float:
        f = np.exp(logf)
        K = np.array([[f, 0.0, cx], [0.0, f, cy], [0.0, 0.0, 1.0]])
        Ki = np.array([[1.0 / f, 0.0, -cx / f], [0.0, 1.0 / f, -cy / f], [0.0, 0.0, 1.0]])
        M = Ki @ H @ K
        d = np.linalg.det(M)
        if not np.isfinite(d) or abs(d) < 1e-300:
            return np.inf
        M = M / np.cbrt(d)
        sv = np.linalg.svd(M, compute_uv=False)
        return float(np.max(np.abs(sv - 1.0)))

    grid = np.log(diag) + np.linspace(np.log(0.1), np.log(10.0), 61)
    vals = np.array([residual(g) for g in grid])
    k = int(np.argmin(vals))
    lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, len(grid) - 1)]
    opt = minimize_scalar(residual, bounds=(lo, hi), method="bounded",
                          options={"xatol": 1e-6})
    logf = float(opt.x) if opt.fun <= vals[k] else float(grid[k])
    f = float(np.exp(logf))
    K = np.array([[f, 0.0, cx], [0.0, f, cy], [0.0, 0.0, 1.0]])
    M = np.linalg.inv(K) @ H @ K
    M = M / np.cbrt(np.linalg.det(M))
    U, _, Vt = np.linalg.svd(M)
    R = U @ Vt
    angle = float(np.degrees(np.arccos(np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0))))
    return {"rotation_residual": float(min(opt.fun, vals[k])), "rotation_focal": f,
            "rotation_angle_deg": angle}


def homography_check(H: np.ndarray | None, ratio: float | None,
                     principal_point: tuple[float, float], image_size: tuple[int, int]
                     ) -> tuple[str, dict[str, float]]:
    """Verdict of the homography check: ``"general"``, ``"planar"``, ``"rotation"`` or
    ``"small motion"``, with the scores of :func:`rotation_consistency` when H dominates."""
    if H is None or ratio is None or ratio < HOMOGRAPHY_RATIO:
        return "general", {}
    rc = rotation_consistency(H, principal_point, image_size)
    if rc["rotation_residual"] <= ROTATION_TOL:
        if rc["rotation_angle_deg"] < MIN_ROTATION_DEG:
            return "small motion", rc
        return "rotation", rc
    return "planar", rc


# ------------------------------------------------------------------------ the pair stage
def _focal_closed_form(F: np.ndarray, pp: tuple[float, float], shared: bool
                       ) -> Any:
    from .. import focal as focal_module

    if shared:
        return focal_module.shared_focal_from_fundamental(F, pp)
    return focal_module.focal_lengths_from_fundamental(F, pp, pp)


def _bootstrap_std(x1: np.ndarray, x2: np.ndarray, pp: tuple[float, float], shared: bool,
                   rng: np.random.Generator) -> tuple[np.ndarray, float]:
    """Std of the closed-form focal length(s) over bootstrap resamples of the inliers.

    Each resample refits F by the normalized 8-point algorithm; the closed form runs once on
    the batch of those F. The std is the normalized median absolute deviation (robust to the
    few resamples that land near a degenerate solution). With more than
    :data:`BOOTSTRAP_MAX_POINTS` inliers each resample draws only that many (an m-out-of-n
    bootstrap) and the std is scaled by ``sqrt(m / n)``. Returns ``(std, failure_fraction)``,
    ``std`` with one entry (shared) or two (``f1``, ``f2``).
    """
    from ..fundamental import fundamental_8pt

    n = len(x1)
    m = min(n, BOOTSTRAP_MAX_POINTS)
    k = 1 if shared else 2
    Fs = []
    for _ in range(BOOTSTRAP_SAMPLES):
        idx = rng.integers(0, n, m)
        try:
            Fb = fundamental_8pt(x1[idx], x2[idx])
        except InputError:
            continue
        Fs.append(np.asarray(getattr(Fb, "F", Fb), dtype=np.float64))
    if len(Fs) < 3:
        return np.full(k, np.inf), 1.0
    try:
        r = _focal_closed_form(np.array(Fs), pp, shared)
    except InputError:
        return np.full(k, np.inf), 1.0
    ok = np.asarray(r.ok, dtype=bool).reshape(-1)
    failed = 1.0 - ok.sum() / BOOTSTRAP_SAMPLES
    if ok.sum() < 3:
        return np.full(k, np.inf), float(failed)
    if shared:
        v = np.asarray(r.f, dtype=np.float64).reshape(-1, 1)[ok]
    else:
        v = np.column_stack([np.asarray(r.f1, dtype=np.float64).reshape(-1),
                             np.asarray(r.f2, dtype=np.float64).reshape(-1)])[ok]
    med = np.median(v, axis=0)
    mad = 1.4826 * np.median(np.abs(v - med), axis=0) * np.sqrt(m / n)
    return np.maximum(mad, 1e-9), float(failed)


def analyze_pair(i: int, j: int, x1: np.ndarray, x2: np.ndarray, *,
                 principal_point: tuple[float, float], image_size: tuple[int, int],
                 shared_focal: bool = True, threshold: float = 1.0,
                 index1: np.ndarray | None = None, index2: np.ndarray | None = None,
                 rng: np.random.Generator | None = None) -> tuple[PairReport, PairWork]:
    """Analyse one pair of matched images.

    Stages: robust F (:func:`~selfcal.fundamental.estimate_fundamental`, Sampson threshold
    ``threshold`` px); robust H and the homography check (:func:`homography_check`); the
    pure-translation test (:func:`skew_fraction`); Ma et al.'s motion class
    (:func:`~selfcal.kruppa.classify_motion`); the closed-form focal length(s) with their
    degeneracy diagnostics (:mod:`selfcal.focal`) and a bootstrap std, or the two-view
    maximum-likelihood estimate when the closed form is only nearly degenerate.

    Parameters
    ----------
    i, j : int
        Image indices (for the report).
    x1, x2 : (N, 2) arrays
        Putative matches in full-resolution pixels.
    principal_point : (cx, cy)
        Principal point assumed for both images.
    image_size : (width, height)
    shared_focal : bool
        One focal length for both images (else one per image).
    threshold : float
        Inlier threshold of F in px (Sampson distance); H uses
        :data:`HOMOGRAPHY_THRESHOLD_FACTOR` times it.
    index1, index2 : (N,) int arrays, optional
        Feature indices of the matches (kept for the tracks).
    rng : numpy Generator

    Returns
    -------
    report : PairReport
        ``scores`` may hold ``homography_ratio``, ``rotation_residual``, ``rotation_focal``,
        ``rotation_angle_deg``, ``skew_fraction``, the motion-class scores of
        :func:`~selfcal.kruppa.classify_motion` (prefixed ``motion_``), the focal solver's
        own scores (prefixed ``focal_``), ``bootstrap_failures`` (fraction of bootstrap
        resamples whose closed form failed), ``rms_sampson_error``, and for a nearly
        degenerate closed form ``closed_form_status`` and ``rescued`` (the estimate is the
        two-view maximum likelihood of :func:`maximum_likelihood_focal`).
    work : PairWork

    Notes
    -----
    The focal length of a pair is the closed form when the closed form succeeds, with the
    larger of its bootstrap std and the two-view maximum-likelihood std; the pair is dropped
    when the maximum-likelihood estimate finds f undetermined (a closed form can pass its
    threshold close to a degenerate configuration, as on an orbit). When it is DEGENERATE
    with a score of at least :data:`RESCUE_FRACTION` of its threshold (nearly degenerate
    only), the two-view maximum-likelihood estimate with its covariance std is used instead,
    and the pair is still dropped when that does not determine f either. A pair whose
    relative std exceeds :data:`MAX_RELATIVE_STD` is dropped as ill-conditioned.
    """
    from ..fundamental import estimate_fundamental, estimate_homography

    rng = np.random.default_rng(0) if rng is None else rng
    n = len(x1)
    base = {"i": i, "j": j, "num_matches": n}
    work_idx = {"index1": index1, "index2": index2, "x1": x1, "x2": x2}
    if n < MIN_MATCHES:
        return (PairReport(**base, rejected=f"too few matches ({n} < {MIN_MATCHES})",
                           message=f"pair ({i}, {j}): only {n} matches"), PairWork(**work_idx))
    fit = estimate_fundamental(x1, x2, threshold=threshold, rng=rng)
    hfit = estimate_homography(x1, x2, threshold=HOMOGRAPHY_THRESHOLD_FACTOR * threshold,
                               rng=rng)
    scores: dict[str, Any] = {}
    F = fit.F if fit else None
    H = hfit.H if hfit else None
    f_in = fit.inliers if fit else None
    h_in = hfit.inliers if hfit else None
    nf = fit.num_inliers if fit else 0
    nh = hfit.num_inliers if hfit else 0
    if fit:
        scores["rms_sampson_error"] = fit.diagnostics.scores.get("rms_sampson_error")
    ratio: float | None = None
    if H is not None and f_in is not None and nf > 0:
        ratio = float(np.count_nonzero(h_in & f_in) / nf)
    elif H is not None:
        ratio = float(nh / n)
    scores["homography_ratio"] = ratio
    verdict, rc = homography_check(H, ratio, principal_point, image_size)
    scores.update(rc)
    work = PairWork(F=F, H=H, f_inliers=f_in, h_inliers=h_in, **work_idx)
    common = dict(base, num_inliers=nf, fundamental_status=str(fit.status),
                  homography_inliers=nh, homography_ratio=ratio)
    pct = f"{100 * ratio:.0f} %" if ratio is not None else "?"
    if verdict == "planar":
        reason = (f"planar scene: a homography explains {pct} of the F-inliers and is no "
                  f"conjugate rotation (residual {rc['rotation_residual']:.3f}), so F does "
                  "not determine the intrinsics")
        return PairReport(**common, verdict="planar", scores=scores, rejected=reason,
                          message=f"pair ({i}, {j}): {reason}"), work
    if verdict == "rotation":
        msg = (f"pure rotation: a homography explains {pct} of the F-inliers and is a "
               f"conjugate rotation by {rc['rotation_angle_deg']:.1f} deg for "
               f"f = {rc['rotation_focal']:.0f} px (residual {rc['rotation_residual']:.3f})")
        return PairReport(**common, verdict="rotation", method="rotation (homography)",
                          focal=rc["rotation_focal"],
                          scores=scores, rejected=None if hfit else "no homography",
                          message=f"pair ({i}, {j}): {msg}"), work
    if verdict == "small motion":
        reason = (f"too little motion: a homography close to a rotation by "
                  f"{rc['rotation_angle_deg']:.2f} deg explains {pct} of the matches")
        return PairReport(**common, verdict="small motion", scores=scores, rejected=reason,
                          message=f"pair ({i}, {j}): {reason}"), work
    if F is None:
        reason = f"no fundamental matrix ({fit.status}: {fit.diagnostics.message})"
        return PairReport(**common, verdict="unknown", scores=scores, rejected=reason,
                          message=f"pair ({i}, {j}): {reason}"), work
    if nf < MIN_INLIERS:
        reason = f"too few inliers ({nf} < {MIN_INLIERS})"
        return PairReport(**common, verdict="general", scores=scores, rejected=reason,
                          message=f"pair ({i}, {j}): {reason}"), work
    sk = skew_fraction(F, image_size)
    scores["skew_fraction"] = sk
    motion = None
    try:
        from ..kruppa import classify_motion

        mres = classify_motion(F, image_size=image_size)
        motion = str(mres.motion)
        for k, v in mres.diagnostics.scores.items():
            if np.isscalar(v):
                scores[f"motion_{k}"] = v
    except ImportError:  # pragma: no cover - the kruppa module is part of selfcal
        pass
    if sk < TRANSLATION_TOL:
        reason = (f"pure translation: F is skew-symmetric (|F + F^T| / 2|F| = {sk:.3g}), "
                  "which every focal length explains")
        return PairReport(**common, verdict="translation", motion=motion, scores=scores,
                          rejected=reason, message=f"pair ({i}, {j}): {reason}"), work
    x1i, x2i = x1[f_in], x2[f_in]
    try:
        res = _focal_closed_form(F, principal_point, shared_focal)
    except InputError as exc:
        reason = f"closed-form focal failed: {exc}"
        return PairReport(**common, verdict="general", motion=motion, scores=scores,
                          rejected=reason, message=f"pair ({i}, {j}): {reason}"), work
    for k, v in res.diagnostics.scores.items():
        if np.isscalar(v) or v is None:
            scores[f"focal_{k}"] = v
    closed = f"{'shared-focal' if shared_focal else 'two-focal'} closed form ({res.method})"
    values: dict[str, Any]
    if res:
        method = closed
        std, failures = _bootstrap_std(x1i, x2i, principal_point, shared_focal, rng)
        scores["bootstrap_failures"] = failures
        if shared_focal:
            values = dict(focal=float(res.f), focal_std=float(std[0]))
        else:
            values = dict(focal1=float(res.f1), focal2=float(res.f2))
            scores["focal1_std"], scores["focal2_std"] = float(std[0]), float(std[1])
        rejected = None
        if failures > 0.5:
            rejected = (f"ill-conditioned: the closed form fails on {100 * failures:.0f} % of "
                        "bootstrap resamples of the inliers")
        else:
            # A closed form can pass its threshold close to a degenerate configuration and
            # its bootstrap std then understates the error (an orbit is one: coplanar axes,
            # symmetric vergence). The likelihood's curvature is the second opinion.
            ml = maximum_likelihood_focal(x1i, x2i, principal_point, shared_focal,
                                          image_size, threshold, rng)
            if not ml:
                rejected = (f"the maximum-likelihood estimate does not determine f "
                            f"({ml.status}: {ml.diagnostics.message})")
            elif shared_focal:
                values["focal_std"] = max(values["focal_std"], float(ml.f_std))
            else:
                scores["focal1_std"] = max(scores["focal1_std"], float(ml.f1_std))
                scores["focal2_std"] = max(scores["focal2_std"], float(ml.f2_std))
    else:
        # a near-degenerate closed form: the maximum-likelihood estimate may still pin f down
        score = _degeneracy_score(res, shared_focal)
        threshold_cf = res.diagnostics.scores.get("threshold")
        scores["closed_form_status"] = str(res.status)
        marginal = (res.status == Status.DEGENERATE and score is not None
                    and threshold_cf is not None and score >= RESCUE_FRACTION * threshold_cf)
        if not marginal:
            reason = f"{res.status}: {res.diagnostics.message}"
            return PairReport(**common, verdict="general", motion=motion, method=closed,
                              scores=scores, rejected=reason,
                              message=f"pair ({i}, {j}): {reason}"), work
        ml = maximum_likelihood_focal(x1i, x2i, principal_point, shared_focal, image_size,
                                      threshold, rng)
        scores["rescued"] = True
        method = (f"two-view maximum likelihood (the closed form is nearly degenerate: "
                  f"score {score:.3g} < {threshold_cf:g})")
        if not ml:
            reason = (f"{res.status}: {res.diagnostics.message}; the maximum-likelihood "
                      f"estimate does not determine f either ({ml.status}: "
                      f"{ml.diagnostics.message})")
            return PairReport(**common, verdict="general", motion=motion, method=closed,
                              scores=scores, rejected=reason,
                              message=f"pair ({i}, {j}): {reason}"), work
        if shared_focal:
            values = dict(focal=float(ml.f), focal_std=float(ml.f_std))
        else:
            values = dict(focal1=float(ml.f1), focal2=float(ml.f2))
            scores["focal1_std"], scores["focal2_std"] = float(ml.f1_std), float(ml.f2_std)
        rejected = None
    if not shared_focal:
        s1, s2 = scores["focal1_std"], scores["focal2_std"]
        values.update(focal=float(np.sqrt(values["focal1"] * values["focal2"])),
                      focal_std=float(np.hypot(s1, s2) / 2))
        rel = float(max(s1 / values["focal1"], s2 / values["focal2"]))
    else:
        rel = values["focal_std"] / values["focal"]
    if rejected is None and (not np.isfinite(rel) or rel > MAX_RELATIVE_STD):
        rejected = (f"ill-conditioned: relative std {100 * rel:.0f} % of the focal length "
                    f"exceeds {100 * MAX_RELATIVE_STD:.0f} %")
    msg = (f"pair ({i}, {j}): {nf}/{n} F-inliers, f = {values['focal']:.1f} "
           f"+- {values['focal_std']:.1f} px ({method})")
    if rejected:
        msg += f"; dropped: {rejected}"
    return PairReport(**common, verdict="general", motion=motion, method=method,
                      scores=scores, rejected=rejected, message=msg, **values), work


def _degeneracy_score(res: Any, shared: bool) -> float | None:
    sc = res.diagnostics.scores
    if shared:
        v = sc.get("shared_score")
    else:
        a, b = sc.get("class_i"), sc.get("class_ii")
        v = None if a is None or b is None else min(a, b)
    try:
        return None if v is None or not np.isfinite(v) else float(v)
    except TypeError:
        return None


def maximum_likelihood_focal(x1: np.ndarray, x2: np.ndarray, pp: tuple[float, float],
                             shared: bool, image_size: tuple[int, int], threshold: float,
                             rng: np.random.Generator, max_points: int = ML_MAX_POINTS
                             ) -> Any:
    """Two-view maximum-likelihood focal length(s) on inlier matches, with their std.

    At most ``max_points`` of the matches (a random subset drawn with ``rng``) are used.

    :func:`selfcal.refinement.estimate_focal_lengths` with ``method="8pt"`` (the matches are
    already the inliers of the robust F); it starts from the closed form, or from its prior
    ``1.2 max(w, h)`` when the closed form is degenerate, and returns DEGENERATE when the
    data do not determine f.
    """
    from ..refinement import estimate_focal_lengths

    if len(x1) > max_points:
        keep = np.sort(rng.choice(len(x1), size=max_points, replace=False))
        x1, x2 = x1[keep], x2[keep]
    try:
        return estimate_focal_lengths(x1, x2, pp, pp, shared, True, rng,
                                      image_size=image_size, method="8pt",
                                      threshold=threshold)
    except InputError as exc:
        from ..results import Diagnostics, FocalResult

        return FocalResult(f1=None, f2=None, status=Status.DEGENERATE,
                           diagnostics=Diagnostics(message=str(exc)))


def focal_pp_sensitivity(report: PairReport, work: PairWork, pp: tuple[float, float],
                         delta: float, shared: bool, image_size: tuple[int, int],
                         threshold: float) -> float | None:
    """How far the pair's focal length moves when the assumed principal point moves by
    ``delta`` px: ``hypot(df/dx, df/dy) * delta`` by finite differences of the method that
    produced the estimate (central differences of the closed form; for a maximum-likelihood
    estimate, forward differences of refits on one fixed subset of
    :data:`ML_SENSITIVITY_POINTS` inliers). None when it cannot be computed."""
    if not report.used or report.focal is None or work.F is None:
        return None

    def value(q: tuple[float, float]) -> float | None:
        if report.scores.get("rescued"):
            assert work.x1 is not None and work.x2 is not None and work.f_inliers is not None
            r = maximum_likelihood_focal(work.x1[work.f_inliers], work.x2[work.f_inliers], q,
                                         shared, image_size, threshold,
                                         np.random.default_rng(0),
                                         max_points=ML_SENSITIVITY_POINTS)
        else:
            try:
                r = _focal_closed_form(work.F, q, shared)
            except InputError:
                return None
        if not r:
            return None
        return float(r.f) if shared else float(np.sqrt(r.f1 * r.f2))

    if report.scores.get("rescued"):
        base = value(pp)
        ends = [value((pp[0] + delta, pp[1])), value((pp[0], pp[1] + delta))]
        if base is None or ends[0] is None or ends[1] is None:
            return None
        return float(np.hypot(ends[0] - base, ends[1] - base))
    diffs = []
    for dx, dy in ((delta, 0.0), (0.0, delta)):
        hi, lo = value((pp[0] + dx, pp[1] + dy)), value((pp[0] - dx, pp[1] - dy))
        if hi is None or lo is None:
            return None
        diffs.append(0.5 * (hi - lo))
    return float(np.hypot(*diffs))
