"""The profile likelihood of the focal length: the bundle adjustment's cost re-minimised over
every pose and point (and radial term) at each fixed f.

Where the views determine f the profile is a sharp valley whose curvature is the inverse
variance; along a critical motion sequence (a pure translation, a rotation about the optical
axis, an orbit with coplanar optical axes) it is flat, or has a second valley as low as the
first. Unlike the covariance at the optimum, the profile sees that globally.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..results import Calibration
from ..tracks import Tracks
from .incremental import adjust_at_focal

__all__ = ["FocalProfile", "focal_profile"]

#: Default half-width of the profile grid, in log f (0.35: f / 1.42 to f * 1.42).
PROFILE_SPAN = 0.35
#: Default number of grid points over that span (plus three each side at 1, 2, 3 sigmas).
PROFILE_POINTS = 7
#: A flat profile: the cost at both ends of the grid is within this many units of chi-square
#: (sigma^2) of the minimum.
FLAT_DELTA_CHI2 = 4.0
#: A second valley is as good as the first when its minimum is within this many units.
SECOND_MINIMUM_DELTA_CHI2 = 4.0
#: Evaluation cap of each fixed-f adjustment.
PROFILE_EVALUATIONS = 20


@dataclass(frozen=True)
class FocalProfile:
    """The cost of the best reconstruction at each fixed focal length.

    Attributes
    ----------
    f : (K,) ndarray
        Focal lengths (px), increasing.
    cost : (K,) ndarray
        Sum of squared reprojection errors (px^2) over the inlier observations of the
        optimum, minimised over the poses and points at each f.
    sigma : float
        Noise per coordinate at the minimum, ``sqrt(min cost / dof)``.
    dof : int
    f_best : float
        The focal length of the lowest cost (refined by the parabola through its
        neighbours).
    f_std : float
        ``sigma / sqrt(a)`` with ``a`` the curvature of the cost at the minimum (the parabola
        through the points within 9 units of chi-square); inf when the profile is flat.
    interval : (lo, hi)
        Where the cost is within one unit of chi-square of its minimum (linear
        interpolation); an end is None when the profile does not rise that far on that side
        of the grid.
    flat, second_minimum : bool
        The cost does not rise by :data:`FLAT_DELTA_CHI2` at either end of the grid; another
        local minimum, away from the best one, is within :data:`SECOND_MINIMUM_DELTA_CHI2`.
    """

    f: np.ndarray
    cost: np.ndarray
    sigma: float
    dof: int
    f_best: float
    f_std: float
    interval: tuple[float | None, float | None]
    flat: bool
    second_minimum: bool

    @property
    def delta_chi2(self) -> np.ndarray:
        """``(cost - min cost) / sigma^2`` at each f."""
        return (self.cost - self.cost.min()) / max(self.sigma**2, 1e-300)

    @property
    def determined(self) -> bool:
        """Whether the profile pins f: one valley that rises on both sides."""
        return not self.flat and not self.second_minimum and np.isfinite(self.f_std) \
            and self.interval[0] is not None and self.interval[1] is not None

    def as_list(self) -> list[list[float]]:
        """``[[f, cost], ...]`` (the ``focal_profile`` of the JSON output)."""
        return [[float(a), float(b)] for a, b in zip(self.f, self.cost)]


#: The bundle-adjustment models whose focal length the profile follows: the pinhole and the
#: radial ones (their radial terms are re-minimised at each f with the poses and points).
PROFILED_MODELS = ("f", "f+k1", "f+k1k2")


def _start(cal: Calibration, tracks: Tracks) -> tuple[Tracks, np.ndarray, np.ndarray,
                                                      np.ndarray, np.ndarray,
                                                      tuple[float, ...]]:
    """The inlier observations of points with two of them, and the optimum's poses,
    homogeneous points, per-view K and radial terms (InputError for a result this does not
    apply to)."""
    sc = cal.diagnostics.scores
    if not cal or sc.get("model") not in PROFILED_MODELS or sc.get("points_are_directions"):
        raise InputError("calibration: expected the truthy result of refine_calibration for "
                         f"a model of {PROFILED_MODELS} in general motion (poses and 3-D "
                         f"points), got status {cal.status}, model {sc.get('model')!r}, "
                         f"motion {sc.get('motion')!r}")
    inl = np.asarray(sc["inliers"], dtype=bool)
    if len(inl) != len(tracks.view):
        raise InputError(f"tracks: expected the {len(inl)} observations the calibration was "
                         f"fitted to, got {len(tracks.view)}")
    assert cal.points is not None and cal.poses is not None and cal.K is not None
    P = np.asarray(cal.points, dtype=np.float64)
    finite = np.all(np.isfinite(P), axis=1)
    keep = inl & finite[tracks.point]
    sub = tracks.select_observations(keep)
    counts = np.bincount(sub.point, minlength=sub.num_points)
    ok = counts >= 2
    sub = sub.select_points(ok)
    X = np.column_stack([P[ok], np.ones(int(ok.sum()))])
    R = np.stack([r for r, _ in cal.poses])
    t = np.stack([v for _, v in cal.poses])
    Ks = np.array(cal.Ks if cal.Ks is not None else [cal.K] * len(R), dtype=np.float64)
    return sub, R, t, X, Ks, cal.distortion


def focal_profile(tracks: Tracks, calibration: Calibration, *, span: float = PROFILE_SPAN,
                  num_points: int = PROFILE_POINTS,
                  max_iterations: int = PROFILE_EVALUATIONS) -> FocalProfile:
    """The profile of the focal length around a bundle adjustment's optimum.

    Parameters
    ----------
    tracks : Tracks
        The observations given to :func:`~selfcal.refinement.refine_calibration`.
    calibration : Calibration
        Its truthy result for model ``"f"``, ``"f+k1"`` or ``"f+k1k2"`` in general motion
        (poses and points); the radial terms are re-minimised at each f.
    span : float
        Half-width of the grid in ``log f``.
    num_points : int
        Grid points over ``[f e^-span, f e^span]``, plus ``f`` and ``f`` at 1, 2 and 3
        reported standard deviations on each side.
    max_iterations : int
        Evaluation cap of each fixed-f adjustment (warm started from its neighbour).

    Returns
    -------
    FocalProfile

    Raises
    ------
    InputError
        A falsy calibration, one of another model (a free principal point, per-view focal
        lengths) or of a pure rotation, or tracks that are
        not the ones it was fitted to.

    Notes
    -----
    Every adjustment uses the inlier observations of the optimum with a least-squares loss,
    so that the costs are comparable; each starts from the solution at the neighbouring f on
    its way out from the optimum. ``Delta chi^2 = (C(f) - C_min) / sigma^2`` is then the
    profile log-likelihood ratio (times two) of Gaussian noise.
    """
    sub, R, t, X, Ks, radial = _start(calibration, tracks)
    V = sub.num_views
    f0 = float(Ks[0, 0, 0])
    sd = float((calibration.std or {}).get("f", np.nan))
    rel = sd / f0 if np.isfinite(sd) and sd > 0 else 0.01
    logs = np.linspace(-span, span, num_points)
    fine = np.log1p(np.array([-3, -2, -1, 1, 2, 3]) * min(rel, 0.1))
    grid = np.unique(np.round(np.concatenate([[0.0], logs, fine]), 12))
    costs = np.full(len(grid), np.nan)
    m = len(sub.view)
    dof = max(2 * m - (6 * (V - 1) - 1) - 3 * sub.num_points - len(radial), 1)
    scale_view = int(np.argmax(np.linalg.norm(t[1:], axis=1)) + 1) if V > 1 else 1
    centre = int(np.argmin(np.abs(grid)))

    def solve(k: int, start: tuple[tuple[float, ...], np.ndarray, np.ndarray, np.ndarray]
              ) -> tuple[tuple[float, ...], np.ndarray, np.ndarray, np.ndarray]:
        scaled = Ks.copy()
        scaled[:, 0, 0] *= np.exp(grid[k])
        scaled[:, 1, 1] *= np.exp(grid[k])
        Rk, tk, Xk, kk, res = adjust_at_focal(sub, list(scaled), *start, scale_view=scale_view,
                                              loss="linear", max_nfev=max_iterations)
        costs[k] = float(np.sum(res * res))
        return tuple(float(v) for v in kk), Rk, tk, Xk

    at_optimum = solve(centre, (radial, R, t, X))
    for direction in (1, -1):  # outwards, each from its neighbour's solution
        state = at_optimum
        for k in range(centre + direction, len(grid) if direction > 0 else -1, direction):
            state = solve(k, state)
    f = f0 * np.exp(grid)
    return _summarize(f, costs, dof)


def _summarize(f: np.ndarray, cost: np.ndarray, dof: int) -> FocalProfile:
    """Minimum, curvature, interval and shape of a profile."""
    i = int(np.argmin(cost))
    cmin = float(cost[i])
    sigma = float(np.sqrt(cmin / dof))
    s2 = max(sigma**2, 1e-300)
    d = (cost - cmin) / s2
    near = d <= 9.0
    # the parabola through the points of the central valley
    lo = i
    while lo > 0 and near[lo - 1]:
        lo -= 1
    hi = i
    while hi < len(f) - 1 and near[hi + 1]:
        hi += 1
    f_best, f_std = float(f[i]), float("inf")
    if hi - lo >= 2:
        a, b, _ = np.polyfit(f[lo:hi + 1] - f[i], cost[lo:hi + 1], 2)
        if a > 0:
            f_best = float(f[i] - b / (2 * a))
            f_std = float(sigma / np.sqrt(a))
    elif 0 < i < len(f) - 1:
        # only the neighbours: their second difference
        h1, h2 = f[i] - f[i - 1], f[i + 1] - f[i]
        a = 2 * ((cost[i + 1] - cmin) / h2 + (cost[i - 1] - cmin) / h1) / (h1 + h2)
        if a > 0:
            f_std = float(sigma / np.sqrt(a))

    def crossing(side: int) -> float | None:
        k = i
        while 0 <= k + side < len(f):
            if d[k + side] >= 1.0:
                w = (1.0 - d[k]) / (d[k + side] - d[k])
                return float(f[k] + w * (f[k + side] - f[k]))
            k += side
        return None

    interval = (crossing(-1), crossing(1))
    flat = bool(d[0] < FLAT_DELTA_CHI2 and d[-1] < FLAT_DELTA_CHI2)
    # another local minimum outside the central valley, nearly as low
    second = False
    for k in range(1, len(f) - 1):
        if lo <= k <= hi:
            continue
        if cost[k] <= cost[k - 1] and cost[k] <= cost[k + 1] and d[k] < SECOND_MINIMUM_DELTA_CHI2:
            second = True
    for k in (0, len(f) - 1):  # a valley still falling at the end of the grid
        if not lo <= k <= hi and d[k] < SECOND_MINIMUM_DELTA_CHI2:
            inner = k + 1 if k == 0 else k - 1
            if cost[k] < cost[inner]:
                second = True
    return FocalProfile(f=f, cost=cost, sigma=sigma, dof=int(dof), f_best=f_best, f_std=f_std,
                        interval=interval, flat=flat, second_minimum=second)
