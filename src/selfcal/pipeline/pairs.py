"""One image pair: its two-view geometry, estimated once, and what it says about the focal length.

:func:`analyze_pair` estimates the pair's :class:`~selfcal.twoview.TwoViewGeometry` (robust
F once, robust H once, the configuration once) and hands it to :func:`pair_focal`, which
reads it and computes the closed-form focal length(s) of a pair with parallax, with their
degeneracy diagnostics and std. Everything is carried on in an :class:`ImagePair`: the
geometry for the later stages (tracks, poses, homographies), the :class:`PairReport` for
the user (JSON-ready).

Why a pair is dropped is a value (:class:`PairRejection`), never a message to search.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import Enum
from typing import Any

import numpy as np

from ..errors import InputError
from ..focal import focal_lengths_from_fundamental, shared_focal_from_fundamental
from ..fundamental import fundamental_8pt
from ..kruppa import classify_motion
from ..refinement import estimate_focal_lengths
from ..results import Diagnostics, FocalResult, Status, to_jsonable
from ..twoview import Configuration, TwoViewGeometry, TwoViewOptions, estimate_two_view_geometry
from ..validation import as_rng

__all__ = [
    "ImagePair",
    "PairRejection",
    "PairReport",
    "analyze_pair",
    "focal_pp_sensitivity",
    "maximum_likelihood_focal",
    "pair_focal",
]

#: Bootstrap resamples of the F-inliers for the std of a closed-form focal length.
BOOTSTRAP_SAMPLES = 24
#: Points per bootstrap resample at most (m-out-of-n bootstrap beyond).
BOOTSTRAP_MAX_POINTS = 400
#: A closed form failing on more than this fraction of the resamples is ill-conditioned.
MAX_BOOTSTRAP_FAILURES = 0.5
#: Relative std above which a pair's focal estimate is too uncertain to inform K.
MAX_RELATIVE_STD = 0.25
#: At most this many inliers (a seeded random subset) enter a two-view maximum-likelihood
#: fit, and this many its principal-point sensitivity refits.
ML_MAX_POINTS = 1000
ML_SENSITIVITY_POINTS = 300
#: A closed form declared DEGENERATE with a score of at least this fraction of its threshold
#: is nearly degenerate only: the two-view maximum-likelihood estimate is tried instead.
RESCUE_FRACTION = 0.5


class PairRejection(str, Enum):
    """Why a pair does not inform K (None in :attr:`PairReport.rejection` when it does)."""

    TOO_FEW_MATCHES = "too few matches"
    PURE_TRANSLATION = "pure translation"
    PLANAR_SCENE = "planar scene"
    TOO_LITTLE_MOTION = "too little motion"
    NO_MODEL = "no model"
    DEGENERATE_FOCAL = "degenerate for the focal length"
    IMAGINARY_FOCAL = "imaginary focal length"
    ILL_CONDITIONED = "ill-conditioned"
    OTHER = "other"

    def __str__(self) -> str:
        return self.value


#: The rejection that each configuration without parallax implies.
_CONFIGURATION_REJECTION = {
    Configuration.TOO_FEW_MATCHES: PairRejection.TOO_FEW_MATCHES,
    Configuration.DEGENERATE: PairRejection.NO_MODEL,
    Configuration.PLANAR: PairRejection.PLANAR_SCENE,
    Configuration.PURE_TRANSLATION: PairRejection.PURE_TRANSLATION,
    Configuration.TOO_LITTLE_MOTION: PairRejection.TOO_LITTLE_MOTION,
}


@dataclass(frozen=True)
class PairReport:
    """What happened to one image pair (JSON-ready via :meth:`as_dict`).

    Attributes
    ----------
    i, j : indices of the two images.
    configuration : the pair's :class:`~selfcal.twoview.Configuration`.
    num_matches, num_inliers, homography_inliers, homography_ratio : from the geometry.
    fundamental_status : status of the robust F.
    motion : Ma et al.'s motion class of F (``GENERAL``, ``PARALLEL``, ...) or None.
    method : how the focal length(s) of the pair were computed, "" if not.
    f, f_std : shared focal length and its one-sigma std in px (None if none).
    f1, f2, f1_std, f2_std : per-view focal lengths and stds (varying focal; else None).
    rescued : the estimate is the two-view maximum likelihood of a nearly degenerate pair.
    scores : named scores: the geometry's (:class:`~selfcal.twoview.TwoViewScores`), the
        motion class's (prefixed ``motion_``), the focal solver's (prefixed ``focal_``),
        ``bootstrap_failures``, ``closed_form_status``.
    rejection : why the pair does not inform K (:class:`PairRejection`), or None.
    rejected : the same as a sentence, or None.
    message : one sentence on the pair.
    """

    i: int
    j: int
    configuration: Configuration
    num_matches: int
    num_inliers: int = 0
    fundamental_status: str = ""
    homography_inliers: int = 0
    homography_ratio: float | None = None
    motion: str | None = None
    method: str = ""
    f: float | None = None
    f_std: float | None = None
    f1: float | None = None
    f2: float | None = None
    f1_std: float | None = None
    f2_std: float | None = None
    rescued: bool = False
    scores: Mapping[str, Any] = field(default_factory=dict)
    rejection: PairRejection | None = None
    rejected: str | None = None
    message: str = ""

    @property
    def used(self) -> bool:
        """Whether the pair informs K."""
        return self.rejection is None

    def as_dict(self) -> dict[str, Any]:
        d = {k: to_jsonable(getattr(self, k)) for k in self.__dataclass_fields__}
        d["used"] = self.used
        return d


@dataclass(frozen=True)
class ImagePair:
    """One matched pair and everything estimated of it, carried to the later stages.

    ``index1``, ``index2`` are the feature indices of the matches (for the tracks), or None
    for matches that do not come from features.
    """

    i: int
    j: int
    geometry: TwoViewGeometry
    report: PairReport
    index1: np.ndarray | None = field(default=None, repr=False)
    index2: np.ndarray | None = field(default=None, repr=False)

    @property
    def used(self) -> bool:
        return self.report.used


# ------------------------------------------------------------------------ the pair stage
def _closed_form(F: np.ndarray, pp: tuple[float, float], shared_focal: bool) -> FocalResult:
    if shared_focal:
        return shared_focal_from_fundamental(F, pp)
    return focal_lengths_from_fundamental(F, pp, pp)


def _bootstrap_std(x1: np.ndarray, x2: np.ndarray, pp: tuple[float, float],
                   shared_focal: bool, rng: np.random.Generator) -> tuple[np.ndarray, float]:
    """Std of the closed-form focal length(s) over bootstrap resamples of the inliers.

    Each resample refits F by the normalized 8-point algorithm; the closed form runs once on
    the batch of those F. The std is the normalized median absolute deviation (robust to the
    few resamples that land near a degenerate solution). With more than
    :data:`BOOTSTRAP_MAX_POINTS` inliers each resample draws only that many (an m-out-of-n
    bootstrap) and the std is scaled by ``sqrt(m / n)``. Returns ``(std, failure_fraction)``,
    ``std`` with one entry (shared) or two (``f1``, ``f2``).
    """
    n = len(x1)
    m = min(n, BOOTSTRAP_MAX_POINTS)
    k = 1 if shared_focal else 2
    Fs = []
    for _ in range(BOOTSTRAP_SAMPLES):
        idx = rng.integers(0, n, m)
        try:
            Fs.append(np.asarray(fundamental_8pt(x1[idx], x2[idx]), dtype=np.float64))
        except InputError:
            continue
    if len(Fs) < 3:
        return np.full(k, np.inf), 1.0
    try:
        r = _closed_form(np.array(Fs), pp, shared_focal)
    except InputError:
        return np.full(k, np.inf), 1.0
    ok = np.asarray(r.ok, dtype=bool).reshape(-1)
    failed = 1.0 - ok.sum() / BOOTSTRAP_SAMPLES
    if ok.sum() < 3:
        return np.full(k, np.inf), float(failed)
    if shared_focal:
        v = np.asarray(r.f, dtype=np.float64).reshape(-1, 1)[ok]
    else:
        v = np.column_stack([np.asarray(r.f1, dtype=np.float64).reshape(-1),
                             np.asarray(r.f2, dtype=np.float64).reshape(-1)])[ok]
    med = np.median(v, axis=0)
    mad = 1.4826 * np.median(np.abs(v - med), axis=0) * np.sqrt(m / n)
    return np.maximum(mad, 1e-9), float(failed)


def _degeneracy_score(res: FocalResult, shared_focal: bool) -> float | None:
    sc = res.diagnostics.scores
    if shared_focal:
        v = sc.get("shared_score")
    else:
        a, b = sc.get("class_i"), sc.get("class_ii")
        v = None if a is None or b is None else min(a, b)
    try:
        return None if v is None or not np.isfinite(v) else float(v)
    except TypeError:
        return None


def _status_rejection(status: Status) -> PairRejection:
    if status == Status.IMAGINARY_FOCAL:
        return PairRejection.IMAGINARY_FOCAL
    if status == Status.DEGENERATE:
        return PairRejection.DEGENERATE_FOCAL
    return PairRejection.OTHER


def maximum_likelihood_focal(x1: np.ndarray, x2: np.ndarray, F: np.ndarray,
                             pp: tuple[float, float], *, shared_focal: bool,
                             image_size: tuple[float, float], rng: np.random.Generator,
                             max_points: int = ML_MAX_POINTS) -> FocalResult:
    """Two-view maximum-likelihood focal length(s) on inlier matches of ``F``, with std.

    At most ``max_points`` of the matches (a random subset drawn with ``rng``) are used.
    :func:`selfcal.refinement.estimate_focal_lengths` given the pair's F (nothing is
    estimated again): it starts from the closed form, or from its prior ``1.2 max(w, h)``
    when the closed form is degenerate, and returns DEGENERATE when the data do not
    determine f.
    """
    if len(x1) > max_points:
        keep = np.sort(rng.choice(len(x1), size=max_points, replace=False))
        x1, x2 = x1[keep], x2[keep]
    try:
        return estimate_focal_lengths(x1, x2, pp, pp, shared_focal=shared_focal, rng=rng,
                                      image_size=image_size,
                                      fundamental=(F, np.ones(len(x1), dtype=bool)))
    except InputError as exc:
        return FocalResult(f1=None, f2=None, status=Status.DEGENERATE,
                           diagnostics=Diagnostics(message=str(exc)))


def pair_focal(i: int, j: int, geometry: TwoViewGeometry, *, shared_focal: bool = True,
               rng: np.random.Generator | None = None) -> PairReport:
    """What one pair says about the focal length, read off its two-view geometry.

    Only a pair with parallax (``GENERAL``) constrains f through F: the closed form
    (:mod:`selfcal.focal`) with its degeneracy diagnostics and a bootstrap std, checked by
    the two-view maximum likelihood, or that maximum likelihood when the closed form is
    only nearly degenerate. A ``PURE_ROTATION`` pair carries the focal length of its
    conjugate rotation (for the rotation method); every other configuration is rejected
    with the reason it implies.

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
    rng = np.random.default_rng(0) if rng is None else rng
    g = geometry
    sc = g.scores
    scores: dict[str, Any] = {k: v for k, v in sc.as_dict().items() if v is not None}
    common = dict(i=i, j=j, configuration=g.configuration, num_matches=sc.num_matches,
                  num_inliers=sc.num_inliers, fundamental_status=str(g.fundamental_status),
                  homography_inliers=sc.num_homography_inliers,
                  homography_ratio=sc.homography_ratio)
    label = f"pair ({i}, {j})"

    def rejected(why: PairRejection, reason: str, **kw: Any) -> PairReport:
        return PairReport(**common, scores=scores, rejection=why, rejected=reason,
                          message=f"{label}: {reason}", **kw)

    if g.configuration == Configuration.PURE_ROTATION:
        if not sc.rotation_determines_focal:
            return rejected(PairRejection.DEGENERATE_FOCAL, g.message)
        return PairReport(**common, method="rotation (homography)", f=sc.rotation_focal,
                          scores=scores, message=f"{label}: {g.message}")
    motion = None
    if g.F is not None and g.configuration in (Configuration.GENERAL,
                                               Configuration.PURE_TRANSLATION):
        mres = classify_motion(g.F, image_size=g.image_size)
        motion = str(mres.motion)
        scores.update({f"motion_{k}": v for k, v in mres.diagnostics.scores.items()
                       if np.isscalar(v)})
    if g.configuration != Configuration.GENERAL:
        return rejected(_CONFIGURATION_REJECTION[g.configuration], g.message, motion=motion)
    assert g.F is not None and g.inliers is not None
    pp = g.principal_point
    x1i, x2i = g.inlier_matches()
    try:
        res = _closed_form(g.F, pp, shared_focal)
    except InputError as exc:
        return rejected(PairRejection.OTHER, f"closed-form focal failed: {exc}", motion=motion)
    scores.update({f"focal_{k}": v for k, v in res.diagnostics.scores.items()
                   if np.isscalar(v) or v is None})
    closed = f"{'shared-focal' if shared_focal else 'two-focal'} closed form ({res.method})"
    why: PairRejection | None = None
    reason: str | None = None
    rescued = False
    if res:
        method = closed
        std, failures = _bootstrap_std(x1i, x2i, pp, shared_focal, rng)
        scores["bootstrap_failures"] = failures
        if shared_focal:
            values = dict(f=float(res.f), f_std=float(std[0]))
        else:
            values = dict(f1=float(res.f1), f2=float(res.f2), f1_std=float(std[0]),
                          f2_std=float(std[1]))
        if failures > MAX_BOOTSTRAP_FAILURES:
            why = PairRejection.ILL_CONDITIONED
            reason = (f"ill-conditioned: the closed form fails on {100 * failures:.0f} % of "
                      "bootstrap resamples of the inliers")
        else:
            # A closed form can pass its threshold close to a degenerate configuration and
            # its bootstrap std then understates the error (an orbit is one: coplanar axes,
            # symmetric vergence). The likelihood's curvature is the second opinion.
            ml = maximum_likelihood_focal(x1i, x2i, g.F, pp, shared_focal=shared_focal,
                                          image_size=g.image_size, rng=rng)
            if not ml:
                why = PairRejection.DEGENERATE_FOCAL
                reason = (f"the maximum-likelihood estimate does not determine f "
                          f"({ml.status}: {ml.diagnostics.message})")
            elif shared_focal:
                values["f_std"] = max(values["f_std"], float(ml.f_std))
            else:
                values["f1_std"] = max(values["f1_std"], float(ml.f1_std))
                values["f2_std"] = max(values["f2_std"], float(ml.f2_std))
    else:
        # a near-degenerate closed form: the maximum-likelihood estimate may still pin f down
        score = _degeneracy_score(res, shared_focal)
        threshold_cf = res.diagnostics.scores.get("threshold")
        scores["closed_form_status"] = str(res.status)
        marginal = (res.status == Status.DEGENERATE and score is not None
                    and threshold_cf is not None and score >= RESCUE_FRACTION * threshold_cf)
        if not marginal:
            return rejected(_status_rejection(res.status),
                            f"{res.status}: {res.diagnostics.message}", motion=motion,
                            method=closed)
        ml = maximum_likelihood_focal(x1i, x2i, g.F, pp, shared_focal=shared_focal,
                                      image_size=g.image_size, rng=rng)
        rescued = True
        method = (f"two-view maximum likelihood (the closed form is nearly degenerate: "
                  f"score {score:.3g} < {threshold_cf:g})")
        if not ml:
            return rejected(PairRejection.DEGENERATE_FOCAL,
                            f"{res.status}: {res.diagnostics.message}; the maximum-likelihood "
                            f"estimate does not determine f either ({ml.status}: "
                            f"{ml.diagnostics.message})", motion=motion, method=closed,
                            rescued=True)
        if shared_focal:
            values = dict(f=float(ml.f), f_std=float(ml.f_std))
        else:
            values = dict(f1=float(ml.f1), f2=float(ml.f2), f1_std=float(ml.f1_std),
                          f2_std=float(ml.f2_std))
    if not shared_focal:
        values.update(f=float(np.sqrt(values["f1"] * values["f2"])),
                      f_std=float(np.hypot(values["f1_std"], values["f2_std"]) / 2))
        rel = float(max(values["f1_std"] / values["f1"], values["f2_std"] / values["f2"]))
    else:
        rel = values["f_std"] / values["f"]
    if why is None and (not np.isfinite(rel) or rel > MAX_RELATIVE_STD):
        why = PairRejection.ILL_CONDITIONED
        reason = (f"ill-conditioned: relative std {100 * rel:.0f} % of the focal length "
                  f"exceeds {100 * MAX_RELATIVE_STD:.0f} %")
    msg = (f"{label}: {sc.num_inliers}/{sc.num_matches} F-inliers, f = {values['f']:.1f} "
           f"+- {values['f_std']:.1f} px ({method})")
    if reason:
        msg += f"; dropped: {reason}"
    return PairReport(**common, motion=motion, method=method, scores=scores, rescued=rescued,
                      rejection=why, rejected=reason, message=msg, **values)


def analyze_pair(i: int, j: int, x1: np.ndarray, x2: np.ndarray, *,
                 image_size: tuple[float, float],
                 principal_point: tuple[float, float] | None = None,
                 shared_focal: bool = True, options: TwoViewOptions | None = None,
                 index1: np.ndarray | None = None, index2: np.ndarray | None = None,
                 rng: np.random.Generator | int | None = None) -> ImagePair:
    """Analyse one pair of matched images: its geometry once, then its focal length.

    :func:`~selfcal.twoview.estimate_two_view_geometry` (``options`` hold every threshold)
    followed by :func:`pair_focal`.

    Parameters
    ----------
    i, j : int
        Image indices (for the report).
    x1, x2 : (N, 2) arrays
        Putative matches in full-resolution pixels.
    image_size : (width, height)
    principal_point : (cx, cy), optional
        Principal point assumed for both images (default: the image centre).
    shared_focal : bool
        One focal length for both images (else one per image).
    options : TwoViewOptions, optional
    index1, index2 : (N,) int arrays, optional
        Feature indices of the matches (kept for the tracks).
    rng : Generator, int or None
        Seeds the robust estimators and the bootstrap (None: seed 0, reproducible).

    Returns
    -------
    ImagePair
    """
    rng = as_rng(0 if rng is None else rng)
    geometry = estimate_two_view_geometry(x1, x2, image_size=image_size,
                                          principal_point=principal_point, options=options,
                                          rng=rng)
    report = pair_focal(i, j, geometry, shared_focal=shared_focal, rng=rng)
    return ImagePair(i=i, j=j, geometry=geometry, report=report, index1=index1, index2=index2)


def focal_pp_sensitivity(pair: ImagePair, pp: tuple[float, float], delta: float, *,
                         shared_focal: bool) -> float | None:
    """How far the pair's focal length moves when the assumed principal point moves by
    ``delta`` px: ``hypot(df/dx, df/dy) * delta`` by finite differences of the method that
    produced the estimate (central differences of the closed form; for a maximum-likelihood
    estimate, forward differences of refits on one fixed subset of
    :data:`ML_SENSITIVITY_POINTS` inliers). None when it cannot be computed."""
    report, g = pair.report, pair.geometry
    if not report.used or report.f is None or g.F is None:
        return None
    F = g.F

    def value(q: tuple[float, float]) -> float | None:
        if report.rescued:
            x1i, x2i = g.inlier_matches()
            r = maximum_likelihood_focal(x1i, x2i, F, q, shared_focal=shared_focal,
                                         image_size=g.image_size,
                                         rng=np.random.default_rng(0),
                                         max_points=ML_SENSITIVITY_POINTS)
        else:
            try:
                r = _closed_form(F, q, shared_focal)
            except InputError:
                return None
        if not r:
            return None
        return float(r.f) if shared_focal else float(np.sqrt(r.f1 * r.f2))

    if report.rescued:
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
