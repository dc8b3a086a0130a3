"""Two-view geometry: robust F once, robust H once, the configuration once, the pose once.

:func:`estimate_two_view_geometry` answers, for one pair of matched images, everything later
stages ask of the pair, and :class:`TwoViewGeometry` carries the answer down: the fundamental
matrix and the homography with their inlier masks, one :class:`Configuration` decided from
them with its :class:`TwoViewScores`, and the relative pose once intrinsics are known
(:meth:`TwoViewGeometry.with_pose`). COLMAP's ``TwoViewGeometry`` (estimated by
``EstimateUncalibratedTwoViewGeometry``) is the model: a later stage reads what an earlier one
found, it never re-estimates it.

The configuration decision
--------------------------
In this order (:func:`decide_configuration`):

1. fewer than ``min_matches`` matches: ``TOO_FEW_MATCHES``;
2. a homography explains at least ``homography_ratio`` of the F-inliers (or of all matches
   when F failed): the matches carry no usable parallax. Then ``K^-1 H K`` is tested for a
   rotation (:func:`rotation_consistency`): a conjugate rotation by at least
   ``min_rotation_deg`` is ``PURE_ROTATION`` (``H = K R K^-1``; the rotation method applies),
   by less ``TOO_LITTLE_MOTION``; no focal length makes it a rotation: ``PLANAR`` (a plane
   seen from two centres, ``H = K (R + t n^T / d) K^-1``: F-based calibration is impossible);
3. no fundamental matrix and no dominant homography: ``DEGENERATE`` (nothing explains the
   matches);
4. fewer than ``min_inliers`` F-inliers: ``TOO_FEW_MATCHES``;
5. a skew-symmetric F (no rotation) explains the F-inliers as well as the general F
   (:func:`translation_noise_ratio` at most ``translation_noise_ratio``): ``PURE_TRANSLATION``
   (``R = I``; any focal length explains it). A statistical test, not a threshold on how
   skew F looks: forward motion with a few degrees of pan has an F that is nearly
   skew-symmetric, and still determines f;
6. otherwise ``GENERAL``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from enum import Enum
from typing import Any

import numpy as np
from scipy.optimize import least_squares, minimize_scalar

from ..errors import InputError
from ..fundamental import estimate_fundamental, estimate_homography
from ..fundamental.errors import epipolar_terms
from ..geometry import (
    essential_from_fundamental,
    hat,
    homogeneous,
    image_center,
    image_transform,
    intrinsics,
    normalization_transform,
    relative_pose_from_essential,
)
from ..results import FundamentalResult, HomographyResult, Status, to_jsonable
from ..validation import (
    as_count,
    as_matrix,
    as_point_pair,
    as_positive,
    as_probability,
    as_rng,
)

__all__ = [
    "Configuration",
    "TwoViewGeometry",
    "TwoViewOptions",
    "TwoViewScores",
    "decide_configuration",
    "estimate_two_view_geometry",
    "rotation_consistency",
    "skew_fraction",
    "translation_noise_ratio",
]


#: Noise estimates below this (px) are rounding error.
NOISE_FLOOR = 1e-9
#: The pure-translation test compares the models on the matches within this many F
#: thresholds of F (the F-inliers alone are truncated at the threshold, which favours F).
LOOSE_INLIER_FACTOR = 3.0
#: A conjugate rotation determines f when its residual at half or twice the best f exceeds
#: this (see :attr:`TwoViewScores.rotation_focal_contrast`).
ROTATION_FOCAL_CONTRAST = 0.01


class Configuration(str, Enum):
    """What one pair of views can tell (:func:`decide_configuration`)."""

    #: 3-D parallax: F holds the pair's geometry (and constraints on K).
    GENERAL = "GENERAL"
    #: A plane seen from two centres: one homography explains the matches, F is undefined.
    PLANAR = "PLANAR"
    #: No baseline: the homography is a conjugate rotation ``K R K^-1``.
    PURE_ROTATION = "PURE_ROTATION"
    #: No rotation: F is skew-symmetric and says nothing about the focal length.
    PURE_TRANSLATION = "PURE_TRANSLATION"
    #: A conjugate rotation by less than ``min_rotation_deg``: near-duplicate views.
    TOO_LITTLE_MOTION = "TOO_LITTLE_MOTION"
    #: Too few matches or F-inliers to decide.
    TOO_FEW_MATCHES = "TOO_FEW_MATCHES"
    #: Neither a fundamental matrix nor a homography explains the matches.
    DEGENERATE = "DEGENERATE"

    def __str__(self) -> str:
        return self.value


@dataclass(frozen=True)
class TwoViewOptions:
    """Every threshold of the two-view stage, each with one documented default.

    Attributes
    ----------
    threshold : float
        Inlier threshold of F, Sampson distance in px (1 px at the resolution of the
        features).
    homography_threshold_factor : float
        The homography's symmetric-transfer threshold in multiples of ``threshold`` (an
        inlier's transfer error is about 2.3x its Sampson distance at equal confidence).
    min_matches : int
        Fewer matches than this: the pair is not analysed.
    min_inliers : int
        Fewer F-inliers than this: ``TOO_FEW_MATCHES``.
    homography_ratio : float
        A homography explaining at least this fraction of the F-inliers leaves no usable
        parallax (planar scene, rotation or too little motion).
    rotation_tolerance : float
        ``K^-1 H K`` (det 1) is a rotation when its singular values are within this of 1.
    min_rotation_deg : float
        A conjugate rotation by less than this is ``TOO_LITTLE_MOTION``.
    translation_noise_ratio : float
        The matches are those of a pure translation (``R = I``) when the best skew-symmetric
        F explains the F-inliers about as well as the general F: the ratio of their noise
        estimates (:func:`translation_noise_ratio`, each with its own degrees of freedom)
        at most this. Measured at 1 px over 30 seeded scenes of 100 points each: pure
        translations 0.78-1.04; forward motion with a 1-degree pan 1.46-2.07 (a pan seen
        through a narrow field of view looks much like a translation, hence no more).
    """

    threshold: float = 1.0
    homography_threshold_factor: float = 3.0
    min_matches: int = 30
    min_inliers: int = 25
    homography_ratio: float = 0.8
    rotation_tolerance: float = 0.01
    min_rotation_deg: float = 1.0
    translation_noise_ratio: float = 1.25

    def __post_init__(self) -> None:
        for name in ("threshold", "homography_threshold_factor", "rotation_tolerance",
                     "min_rotation_deg", "translation_noise_ratio"):
            as_positive(getattr(self, name), f"TwoViewOptions.{name}")
        for name in ("min_matches", "min_inliers"):
            if as_count(getattr(self, name), f"TwoViewOptions.{name}") < 8:
                raise InputError(f"TwoViewOptions.{name}: expected an integer >= 8 (the "
                                 f"8-point minimum), got {getattr(self, name)!r}")
        as_probability(self.homography_ratio, "TwoViewOptions.homography_ratio", closed=True)
        if self.homography_ratio == 0:
            raise InputError("TwoViewOptions.homography_ratio: expected a fraction in (0, 1], "
                             "got 0")


@dataclass(frozen=True)
class TwoViewScores:
    """The numbers behind a :class:`Configuration` (None where not computed).

    Attributes
    ----------
    num_matches : int
    num_inliers : int
        Inliers of the robust F (0 without F).
    num_homography_inliers : int
        Inliers of the robust homography (0 without H).
    homography_ratio : float or None
        Fraction of the F-inliers (of all matches when F failed) that H explains.
    rotation_residual, rotation_focal, rotation_angle_deg : float or None
        :func:`rotation_consistency` of H, computed when H dominates.
    rotation_focal_contrast : float or None
        The smallest rotation residual at half and at twice ``rotation_focal``: below
        ``rotation_tolerance`` every focal length makes H a rotation (a rotation about the
        optical axis, or too small a one), so the rotation does not determine f.
    skew_fraction : float or None
        :func:`skew_fraction` of F, computed for F with enough inliers.
    translation_noise_ratio : float or None
        :func:`translation_noise_ratio` of the F-inliers.
    rms_sampson_error : float or None
        RMS Sampson distance (px) of the F-inliers.
    """

    num_matches: int
    num_inliers: int = 0
    num_homography_inliers: int = 0
    homography_ratio: float | None = None
    rotation_residual: float | None = None
    rotation_focal: float | None = None
    rotation_angle_deg: float | None = None
    rotation_focal_contrast: float | None = None
    skew_fraction: float | None = None
    translation_noise_ratio: float | None = None
    rms_sampson_error: float | None = None

    @property
    def rotation_determines_focal(self) -> bool:
        """Whether the conjugate rotation pins f down (see ``rotation_focal_contrast``)."""
        c = self.rotation_focal_contrast
        return c is not None and c > ROTATION_FOCAL_CONTRAST

    def as_dict(self) -> dict[str, Any]:
        return to_jsonable(self)


@dataclass(frozen=True)
class TwoViewGeometry:
    """Everything one pair of views says, estimated once (:func:`estimate_two_view_geometry`).

    Attributes
    ----------
    configuration : Configuration
    F : (3, 3) ndarray or None
        Robust fundamental matrix, ``x2^T F x1 = 0``, unit Frobenius norm.
    H : (3, 3) ndarray or None
        Robust homography, ``x2 ~ H x1``.
    inliers, homography_inliers : (N,) bool ndarray or None
        Inlier masks of F and H over the matches.
    scores : TwoViewScores
    message : str
        One sentence on the decision.
    fundamental_status, homography_status : Status
        Statuses of the two robust fits.
    x1, x2 : (N, 2) ndarray
        The matches (pixels) the geometry was estimated from.
    principal_point : (cx, cy)
        Principal point assumed by the rotation test.
    image_size : (width, height)
    K1, K2 : (3, 3) ndarray or None
        Intrinsics the pose was computed with (:meth:`with_pose`).
    R, t : ndarray or None
        Relative pose ``X2 = R X1 + t`` (``|t| = 1``; ``t = 0`` for a pure rotation), once
        ``K1``, ``K2`` are known; None before, and for configurations without a pose.
    pose_inliers : (N,) bool ndarray or None
        F-inliers in front of both cameras for that pose.
    """

    configuration: Configuration
    F: np.ndarray | None
    H: np.ndarray | None
    inliers: np.ndarray | None = field(repr=False)
    homography_inliers: np.ndarray | None = field(repr=False)
    scores: TwoViewScores
    message: str
    fundamental_status: Status
    homography_status: Status
    x1: np.ndarray = field(repr=False)
    x2: np.ndarray = field(repr=False)
    principal_point: tuple[float, float]
    image_size: tuple[float, float]
    K1: np.ndarray | None = field(default=None, repr=False)
    K2: np.ndarray | None = field(default=None, repr=False)
    R: np.ndarray | None = field(default=None, repr=False)
    t: np.ndarray | None = field(default=None, repr=False)
    pose_inliers: np.ndarray | None = field(default=None, repr=False)

    @property
    def status(self) -> Status:
        """OK when the configuration was decided; TOO_FEW_INLIERS / DEGENERATE otherwise."""
        if self.configuration == Configuration.TOO_FEW_MATCHES:
            return Status.TOO_FEW_INLIERS
        if self.configuration == Configuration.DEGENERATE:
            return Status.DEGENERATE
        return Status.OK

    def __bool__(self) -> bool:
        return self.status == Status.OK

    @property
    def has_parallax(self) -> bool:
        """Whether F holds 3-D structure (``GENERAL``): the pair constrains K through F."""
        return self.configuration == Configuration.GENERAL

    @property
    def num_inliers(self) -> int:
        return self.scores.num_inliers

    def inlier_matches(self) -> tuple[np.ndarray, np.ndarray]:
        """The matches that support the configuration's model: F-inliers, or H-inliers for
        ``PURE_ROTATION``."""
        mask = self.model_inliers()
        if mask is None:
            return self.x1[:0], self.x2[:0]
        return self.x1[mask], self.x2[mask]

    def model_inliers(self) -> np.ndarray | None:
        """Inlier mask of the model the configuration rests on (H for a pure rotation)."""
        if self.configuration == Configuration.PURE_ROTATION:
            return self.homography_inliers
        return self.inliers

    def with_pose(self, K1: Any, K2: Any = None) -> TwoViewGeometry:
        """This geometry with the relative pose for intrinsics ``K1`` (and ``K2``, default
        ``K1``).

        ``GENERAL``: the pose of ``E = K2^T F K1`` that puts most F-inliers in front of both
        cameras (:func:`selfcal.geometry.relative_pose_from_essential`). ``PURE_ROTATION``:
        the rotation nearest to ``K2^-1 H K1`` (scaled to det 1), ``t = 0``. Other
        configurations have no pose (``R``, ``t`` stay None).
        """
        K1 = as_matrix(K1, "K1")
        K2 = K1 if K2 is None else as_matrix(K2, "K2")
        R = t = front = None
        if self.configuration == Configuration.GENERAL and self.F is not None:
            x1, x2 = self.inlier_matches()
            E = essential_from_fundamental(self.F, K1, K2)
            R, t, front_in = relative_pose_from_essential(E, x1, x2, K1, K2)
            front = np.zeros(len(self.x1), dtype=bool)
            front[np.flatnonzero(self.inliers)] = front_in
        elif self.configuration == Configuration.PURE_ROTATION and self.H is not None:
            M = np.linalg.solve(K2, self.H @ K1)
            U, _, Vt = np.linalg.svd(M * np.sign(np.linalg.det(M)))
            R = U @ np.diag([1.0, 1.0, np.linalg.det(U @ Vt)]) @ Vt
            t = np.zeros(3)
            front = None if self.homography_inliers is None else self.homography_inliers.copy()
        return dataclasses.replace(self, K1=K1, K2=K2, R=R, t=t, pose_inliers=front)


# ------------------------------------------------------------------------------- scores
def skew_fraction(F: np.ndarray, image_size: tuple[float, float]) -> float:
    """``|F + F^T| / (2 |F|)`` after mapping both images to ``[-1, 1]`` by the same transform.

    0 for the F of a pure translation seen by one camera (``F ~ K^-T [t]_x K^-1`` is
    skew-symmetric), whatever the translation direction and focal length; the same affine
    normalization of both images keeps that property and makes the number scale-free.
    """
    T = image_transform(image_size)
    Ti = np.linalg.inv(T)
    Fn = Ti.T @ np.asarray(F, dtype=np.float64) @ Ti
    return float(np.linalg.norm(Fn + Fn.T) / (2.0 * np.linalg.norm(Fn)))


def _signed_sampson(F: np.ndarray, x1: np.ndarray, x2: np.ndarray) -> np.ndarray:
    """Signed Sampson distances (px) of the matches to ``F`` (smooth, for least squares)."""
    r, l1, l2 = epipolar_terms(F, x1, x2)
    den = np.sqrt(l2[:, 0] ** 2 + l2[:, 1] ** 2 + l1[:, 0] ** 2 + l1[:, 1] ** 2)
    return r / np.maximum(den, 1e-300)


def translation_noise_ratio(F: np.ndarray, x1: np.ndarray, x2: np.ndarray) -> float:
    """How much worse a pure translation explains the matches than the general ``F``.

    A camera that only translates (``R = I``, the same K in both views) has a
    skew-symmetric fundamental matrix ``F_t = [e]_x`` in pixels, ``e`` the epipole common to
    both images (2 degrees of freedom against F's 7). ``e`` is fitted to the matches (linear
    least squares on ``e . (x1 x x2) = 0`` in one similarity-normalized frame, which keeps
    ``F_t`` skew-symmetric, then Gauss-Newton on the Sampson distances), and the noise
    estimates ``s^2 = sum d^2 / (N - p)`` of the Sampson distances of each model (``p`` its
    parameters) are compared: ``s_t / s_F``, both floored at :data:`NOISE_FLOOR` px. About 1
    for a pure translation; above 1 when the camera rotates.

    ``x1``, ``x2`` should be the matches that F explains within a loose bound (a few times
    its inlier threshold), so that the median sees the noise of both models alike.
    """
    x1 = np.asarray(x1, dtype=np.float64)
    x2 = np.asarray(x2, dtype=np.float64)
    n = len(x1)
    if n < 8:
        return float("nan")
    T = normalization_transform(np.vstack([x1, x2]), "isotropic")  # one frame, both images
    h1, h2 = homogeneous(x1) @ T.T, homogeneous(x2) @ T.T
    e = np.linalg.svd(np.cross(h1, h2), full_matrices=False)[2][-1]

    def distances(ev: np.ndarray) -> np.ndarray:
        return _signed_sampson(T.T @ hat(ev / np.linalg.norm(ev)) @ T, x1, x2)

    sol = least_squares(distances, e, method="lm", max_nfev=100)

    def sigma(d: np.ndarray, p: int) -> float:
        return max(float(np.sqrt(d @ d / (n - p))), NOISE_FLOOR)

    d_F = _signed_sampson(np.asarray(F, dtype=np.float64), x1, x2)
    return sigma(distances(sol.x), 2) / sigma(d_F, 7)


def rotation_consistency(H: np.ndarray, principal_point: tuple[float, float],
                         image_size: tuple[float, float]) -> tuple[float, float, float, float]:
    """How well ``H`` is a conjugate rotation ``K R K^-1`` for ``K = K(f, principal_point)``.

    Searches the focal length ``f`` (0.1 to 10 times the image diagonal, log scale, then a
    bounded scalar refinement) that makes the singular values of ``K^-1 H K`` (scaled to
    det 1) closest to 1.

    Returns
    -------
    residual : float
        ``max |sigma_i - 1|`` at the best f (0 for an exact conjugate rotation).
    focal : float
        That f in px.
    angle_deg : float
        The angle of the nearest rotation.
    contrast : float
        The smaller residual at ``f / 2`` and ``2 f``: how sharply the rotation determines
        f (0 for a rotation about the optical axis, which is a rotation for every f).
    """
    H = np.asarray(H, dtype=np.float64)
    diag = float(np.hypot(*image_size))

    def conjugate(f: float) -> np.ndarray | None:
        K = intrinsics(f, principal_point)
        M = np.linalg.solve(K, H @ K)
        d = np.linalg.det(M)
        if not np.isfinite(d) or abs(d) < 1e-300:
            return None
        return M / np.cbrt(d)

    def residual(logf: float) -> float:
        M = conjugate(float(np.exp(logf)))
        if M is None:
            return np.inf
        return float(np.max(np.abs(np.linalg.svd(M, compute_uv=False) - 1.0)))

    grid = np.log(diag) + np.linspace(np.log(0.1), np.log(10.0), 61)
    vals = np.array([residual(g) for g in grid])
    k = int(np.argmin(vals))
    lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, len(grid) - 1)]
    opt = minimize_scalar(residual, bounds=(lo, hi), method="bounded", options={"xatol": 1e-6})
    logf = float(opt.x) if opt.fun <= vals[k] else float(grid[k])
    f = float(np.exp(logf))
    M = conjugate(f)
    if M is None:
        return float(np.inf), f, 0.0, 0.0
    U, _, Vt = np.linalg.svd(M)
    R = U @ Vt
    angle = float(np.degrees(np.arccos(np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0))))
    contrast = min(residual(logf - np.log(2.0)), residual(logf + np.log(2.0)))
    return float(min(opt.fun, vals[k])), f, angle, float(contrast)


# ---------------------------------------------------------------------------- decision
def decide_configuration(x1: np.ndarray, x2: np.ndarray, fit: FundamentalResult,
                         hfit: HomographyResult, principal_point: tuple[float, float],
                         image_size: tuple[float, float], options: TwoViewOptions
                         ) -> tuple[Configuration, TwoViewScores, str]:
    """The one configuration decision of a pair (module docstring) from its two robust fits,
    its scores and message."""
    num_matches = len(x1)
    F = fit.F if fit else None
    nf = fit.num_inliers if fit else 0
    nh = hfit.num_inliers if hfit else 0
    ratio: float | None = None
    if hfit and fit and nf > 0:
        ratio = float(np.count_nonzero(hfit.inliers & fit.inliers) / nf)
    elif hfit:
        ratio = float(nh / num_matches)
    rms = fit.diagnostics.scores.get("rms_sampson_error") if fit else None
    base = dict(num_matches=num_matches, num_inliers=nf, num_homography_inliers=nh,
                homography_ratio=ratio, rms_sampson_error=None if rms is None else float(rms))
    pct = f"{100 * ratio:.0f} %" if ratio is not None else "?"
    if hfit and ratio is not None and ratio >= options.homography_ratio:
        res, focal, angle, contrast = rotation_consistency(hfit.H, principal_point, image_size)
        scores = TwoViewScores(**base, rotation_residual=res, rotation_focal=focal,
                               rotation_angle_deg=angle, rotation_focal_contrast=contrast)
        if res <= options.rotation_tolerance:
            if angle < options.min_rotation_deg:
                return (Configuration.TOO_LITTLE_MOTION, scores,
                        f"too little motion: a homography close to a rotation by {angle:.2f} deg "
                        f"explains {pct} of the matches")
            what = ("" if scores.rotation_determines_focal else
                    "; it is a rotation for every focal length (about the optical axis), so "
                    "it does not determine f")
            return (Configuration.PURE_ROTATION, scores,
                    f"pure rotation: a homography explains {pct} of the F-inliers and is a "
                    f"conjugate rotation by {angle:.1f} deg for f = {focal:.0f} px (residual "
                    f"{res:.3f}){what}")
        return (Configuration.PLANAR, scores,
                f"planar scene: a homography explains {pct} of the F-inliers and is no "
                f"conjugate rotation (residual {res:.3f}), so F does not determine the "
                "intrinsics")
    if F is None:
        return (Configuration.DEGENERATE, TwoViewScores(**base),
                f"no fundamental matrix ({fit.status}: {fit.diagnostics.message}) and no "
                "dominant homography")
    if nf < options.min_inliers:
        return (Configuration.TOO_FEW_MATCHES, TwoViewScores(**base),
                f"too few inliers ({nf} < {options.min_inliers})")
    sk = skew_fraction(F, image_size)
    # the matches F explains within a loose bound: both models' noise seen alike
    loose = np.abs(_signed_sampson(F, x1, x2)) <= LOOSE_INLIER_FACTOR * options.threshold
    ratio_t = translation_noise_ratio(F, x1[loose], x2[loose])
    scores = TwoViewScores(**base, skew_fraction=sk, translation_noise_ratio=ratio_t)
    if ratio_t <= options.translation_noise_ratio:
        return (Configuration.PURE_TRANSLATION, scores,
                f"pure translation: a skew-symmetric F (no rotation) explains the F-inliers "
                f"as well as the general F (noise ratio {ratio_t:.3g} <= "
                f"{options.translation_noise_ratio:g}; |F + F^T| / 2|F| = {sk:.3g}), and "
                "every focal length explains a pure translation")
    return (Configuration.GENERAL, scores,
            f"{nf}/{num_matches} F-inliers with 3-D parallax")


def estimate_two_view_geometry(x1: Any, x2: Any, *, image_size: tuple[float, float],
                               principal_point: tuple[float, float] | None = None,
                               options: TwoViewOptions | None = None,
                               rng: np.random.Generator | int | None = None
                               ) -> TwoViewGeometry:
    """Robust F once, robust H once and the configuration of one pair of matched images.

    Parameters
    ----------
    x1, x2 : (N, 2) or (N, 1, 2) arrays
        Putative matches in pixels (outliers allowed).
    image_size : (width, height)
        Size of the images (both the same camera's), for the scale-free scores.
    principal_point : (cx, cy), optional
        Principal point assumed by the rotation test; the image centre by default.
    options : TwoViewOptions, optional
        Thresholds (defaults documented there).
    rng : Generator, int or None
        Seeds both robust fits.

    Returns
    -------
    TwoViewGeometry
        Truthy when a configuration was decided (``configuration`` holds it; only
        ``GENERAL`` constrains K through F). Falsy with ``TOO_FEW_MATCHES`` /
        ``DEGENERATE`` when the matches support no model. Call
        :meth:`TwoViewGeometry.with_pose` once K is known for the relative pose.

    Raises
    ------
    InputError
        Bad matches (shapes, NaN), a bad image size or principal point, bad options.

    Examples
    --------
    >>> import numpy as np
    >>> from selfcal.simulation import general_motion
    >>> from selfcal.twoview import estimate_two_view_geometry
    >>> scene = general_motion(0)                       # f = 800 px, 640 x 480, 100 points
    >>> x1, x2 = scene.project(0), scene.project(1)
    >>> g = estimate_two_view_geometry(x1, x2, image_size=scene.image_size, rng=0)
    >>> g.configuration.value, g.num_inliers
    ('GENERAL', 100)
    >>> g = g.with_pose(scene.Ks[0], scene.Ks[1])
    >>> R, t = scene.relative_pose(0, 1)
    >>> bool(np.allclose(g.R, R, atol=1e-6)), bool(np.allclose(g.t, t / np.linalg.norm(t)))
    (True, True)
    """
    opts = TwoViewOptions() if options is None else options
    if not isinstance(opts, TwoViewOptions):
        raise InputError(f"options: expected TwoViewOptions, got {type(opts).__name__}")
    x1, x2 = as_point_pair(x1, x2, 0)  # no match at all is TOO_FEW_MATCHES, not an error
    try:
        w, h = (float(v) for v in image_size)
    except (TypeError, ValueError):
        raise InputError(f"image_size: expected (width, height), got {image_size!r}") from None
    if not (np.isfinite(w) and np.isfinite(h) and w > 0 and h > 0):
        raise InputError(f"image_size: expected positive finite (width, height), got "
                         f"{image_size!r}")
    size = (w, h)
    pp = image_center(size) if principal_point is None else principal_point
    try:
        pp = (float(pp[0]), float(pp[1]))
    except (TypeError, ValueError, IndexError):
        raise InputError(f"principal_point: expected (x, y), got {principal_point!r}") from None
    if not (np.isfinite(pp[0]) and np.isfinite(pp[1])):
        raise InputError(f"principal_point: expected finite numbers, got {principal_point!r}")
    gen = as_rng(rng)
    n = len(x1)
    common = dict(x1=x1, x2=x2, principal_point=pp, image_size=size)
    if n < opts.min_matches:
        return TwoViewGeometry(
            configuration=Configuration.TOO_FEW_MATCHES, F=None, H=None, inliers=None,
            homography_inliers=None, scores=TwoViewScores(num_matches=n),
            message=f"too few matches ({n} < {opts.min_matches})",
            fundamental_status=Status.TOO_FEW_INLIERS, homography_status=Status.TOO_FEW_INLIERS,
            **common)
    fit = estimate_fundamental(x1, x2, threshold=opts.threshold, rng=gen)
    hfit = estimate_homography(x1, x2, threshold=opts.homography_threshold_factor *
                               opts.threshold, rng=gen)
    F = fit.F if fit else None
    config, scores, message = decide_configuration(x1, x2, fit, hfit, pp, size, opts)
    return TwoViewGeometry(
        configuration=config, F=F, H=hfit.H if hfit else None,
        inliers=fit.inliers if fit else None,
        homography_inliers=hfit.inliers if hfit else None, scores=scores, message=message,
        fundamental_status=fit.status, homography_status=hfit.status, **common)
