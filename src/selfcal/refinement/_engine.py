"""The refinement loop shared by the public functions: robust solve, inlier re-selection,
refit, covariance. Private; the inputs are validated by the callers."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import partial
from typing import Any

import numpy as np
from scipy.special import chdtri

from ..tracks import Tracks
from ._bundle import IntrinsicsModel, Problem, covariance, solve
from ._init import MIN_RESECTION_POINTS, homogeneous_points, rays, resect, triangulate_tracks
from ._schur import solve_schur
from ._two_view import TwoViewProblem, covariance_two_view, solve_two_view

#: 1.4826 * median(|r|) estimates sigma of a zero-mean Gaussian (normal consistency).
MAD_TO_SIGMA = 1.482602218505602
#: Square root of the 99.9 % quantile of chi-square with 1 dof: the inlier test on the signed
#: two-view geometric error ``|e| ~ sigma |N(0, 1)|``.
CHI1_999 = 3.2905267314919255
#: Probability of the inlier tests under Gaussian noise.
INLIER_QUANTILE = 0.999
#: The Huber scale as a multiple of the estimated noise: inliers are (almost) never
#: down-weighted, so the robust fit on the inliers is the least-squares (ML) fit.
HUBER_SIGMAS = 3.0
#: At most this many refits after re-selecting the inliers (two views).
MAX_RESELECTIONS = 3
#: Tracks: each refit removes at most the worst observation of each inconsistent point, so
#: a point with several bad observations needs several rounds.
MAX_TRACK_RESELECTIONS = 6
#: Re-selection stops when it changes at most this fraction of the inliers (the fit is then
#: on the previous set, which is what is reported).
SETTLED_FRACTION = 0.01
#: Noise estimates below this (px) are rounding error (noise-free data).
SIGMA_FLOOR = 1e-9
#: A view left with fewer inlier observations than this (of at least as many) after a fit
#: is resected from the current points with all its observations before the inliers are
#: re-selected: with (almost) none of them in the fit its pose would stay where it was,
#: and its observations could never come back.
MIN_VIEW_INLIERS = MIN_RESECTION_POINTS


@dataclass
class Outcome:
    """What a refinement produced (before it is packed into a public result)."""

    Ks: list[np.ndarray]
    theta: np.ndarray
    names: tuple[str, ...]
    R: np.ndarray
    t: np.ndarray
    X: np.ndarray  # (N, 4) homogeneous or (N, 3) directions
    points_ok: np.ndarray  # (N,)
    active: np.ndarray  # (M,) inlier observations (two-view: (N,) correspondences)
    cov_theta: np.ndarray
    cov_camera: np.ndarray
    sigma: float
    dof: int
    condition: float
    singular: bool
    rms_error: float
    initial_rms_error: float
    nfev: int
    passes: int
    converged: bool
    message: str
    loss_scale: float
    threshold: float
    rotation_only: bool
    extra: dict[str, Any] = field(default_factory=dict)


def _settled(new: np.ndarray, old: np.ndarray) -> bool:
    """True when re-selection changed at most :data:`SETTLED_FRACTION` of the inliers (a
    few borderline points flipping do not justify another fit)."""
    changed = int(np.count_nonzero(new != old))
    return changed <= SETTLED_FRACTION * max(int(np.count_nonzero(old)), 1)


def _trimmed_sigma(e: np.ndarray, iterations: int = 5) -> float:
    """Noise of signed geometric errors ``e`` among outliers: the MAD estimate iterated on
    the errors within the 99.9 % bound of the previous estimate (the truncation changes the
    median of ``|N(0, 1)|`` by 0.1 %, negligible). Independent of which correspondences an
    earlier (tighter or looser) selection kept."""
    a = np.abs(e)
    sigma = _robust_sigma(a)
    for _ in range(iterations):
        inside = a[a <= CHI1_999 * sigma]
        if inside.size < 3:
            break
        new = _robust_sigma(inside)
        if abs(new - sigma) <= 1e-3 * sigma:
            sigma = new
            break
        sigma = new
    return sigma


def _robust_sigma(r: np.ndarray) -> float:
    return max(MAD_TO_SIGMA * float(np.median(np.abs(r))), SIGMA_FLOOR) if r.size else 1.0


def refine_two_view(x1: np.ndarray, x2: np.ndarray, intr: IntrinsicsModel, R0: np.ndarray,
                    t0: np.ndarray, *, active: np.ndarray | None, loss: str,
                    loss_scale: float | None, inlier_threshold: float | None,
                    max_nfev: int, min_points: int) -> Outcome | str:
    """Points-eliminated two-view refinement with inlier re-selection.

    Returns an :class:`Outcome`, or a message when too few correspondences remain.
    """
    N = len(x1)
    act = np.ones(N, dtype=bool) if active is None else active.copy()
    full = TwoViewProblem(x1, x2, intr, R0, t0)
    c = full.x0()
    e0 = full.residuals(c)
    initial_rms = float(np.sqrt(np.mean(e0[act] ** 2) / 2.0))
    scale = loss_scale if loss_scale is not None else HUBER_SIGMAS * _robust_sigma(e0[act])
    nfev = 0
    passes = 0
    converged = True
    message = ""
    thr = float("nan")
    for passes in range(1, MAX_RESELECTIONS + 2):  # noqa: B007
        if act.sum() < min_points:
            return (f"{int(act.sum())} inlier correspondences remain, at least {min_points} "
                    "are needed")
        sub, c_sub = full.with_points(act, c)
        sol = solve_two_view(sub, c_sub, loss=loss, f_scale=scale, max_nfev=max_nfev)
        nfev += sol.nfev
        converged = sol.status > 0
        message = sol.message
        # re-base the charts at the solution, on every correspondence
        full, c = sub.with_points(np.ones(len(sub.x1), dtype=bool), sol.c)
        full = TwoViewProblem(x1, x2, full.intr, full.R0, full.t0)
        e = full.residuals(c)
        sigma_hat = _trimmed_sigma(e)
        thr = inlier_threshold if inlier_threshold is not None else CHI1_999 * sigma_hat
        new = np.abs(e) <= thr
        if loss_scale is None:
            scale = HUBER_SIGMAS * sigma_hat
        if _settled(new, act) or passes > MAX_RESELECTIONS:
            break
        act = new
    if act.sum() < min_points:
        return f"{int(act.sum())} inlier correspondences remain, at least {min_points} needed"
    sub, c_sub = full.with_points(act, c)
    cov, sigma, dof, cond, singular = covariance_two_view(sub, c_sub)
    e = sub.residuals(c_sub)
    R, t = sub.pose(c_sub)
    theta = c_sub[:intr.size]
    Ks = intr.matrices(theta)
    # points: exact triangulation of the corrected correspondences
    y1, y2 = full.corrected(c)
    X = homogeneous_points(rays(Ks[0], y1), rays(Ks[1], y2), R, t)
    Rs = np.stack([np.eye(3), R])
    ts = np.stack([np.zeros(3), t])
    return Outcome(Ks=Ks, theta=theta.copy(), names=intr.names, R=Rs, t=ts, X=X,
                   points_ok=act.copy(), active=act, cov_theta=cov[:intr.size, :intr.size],
                   cov_camera=cov, sigma=sigma, dof=dof, condition=cond, singular=singular,
                   rms_error=float(np.sqrt(np.mean(e**2) / 2.0)), initial_rms_error=initial_rms,
                   nfev=nfev, passes=passes, converged=converged, message=message,
                   loss_scale=float(scale), threshold=float(thr), rotation_only=False)


def _leave_one_out(tracks: Tracks, obs: np.ndarray, Ks: list[np.ndarray], R: np.ndarray,
                   t: np.ndarray, rotation_only: bool) -> np.ndarray:
    """For each inconsistent point, the observation whose removal leaves the most consistent
    track: every observation of ``obs`` (indices into ``tracks``, grouped by point) is left
    out in turn, the point re-triangulated from the others with the cameras fixed, and the
    one giving the smallest sum of squared residuals of the others is returned per point.
    (Removing the observation with the largest residual instead fails when a bad
    observation drags the point towards itself.) ``obs`` must be sorted by point."""
    pts = tracks.point[obs]
    uniq, first, counts = np.unique(pts, return_index=True, return_counts=True)
    rows_v, rows_p, rows_xy, owner, left = [], [], [], [], []
    pid = 0
    for u, f0, c in zip(uniq, first, counts):
        group = obs[f0:f0 + c]  # obs is sorted by point
        for i in group:
            keep = group[group != i]
            rows_v.append(tracks.view[keep])
            rows_p.append(np.full(len(keep), pid))
            rows_xy.append(tracks.xy[keep])
            owner.append(u)
            left.append(i)
            pid += 1
    v = np.concatenate(rows_v)
    p = np.concatenate(rows_p)
    xy = np.concatenate(rows_xy)
    sub = Tracks(v, p, xy, tracks.num_views, pid)
    X, _ = triangulate_tracks(sub, Ks, R, t, np.ones(tracks.num_views, bool), rotation_only)
    Xh = X if not rotation_only else np.column_stack([X, np.zeros(len(X))])
    Y = np.einsum("mij,mj->mi", R[v], Xh[p, :3]) + Xh[p, 3:] * t[v]
    K = np.stack(Ks)[v]
    proj = np.einsum("mij,mj->mi", K, Y)
    with np.errstate(divide="ignore", invalid="ignore"):
        r = proj[:, :2] / proj[:, 2:] - xy
    r2 = np.where(np.isfinite(r), r, 1e12)
    S = np.bincount(p, weights=np.sum(r2 * r2, axis=1), minlength=pid)
    owner_a = np.array(owner)
    left_a = np.array(left)
    out = []
    for u in uniq:
        sel = np.nonzero(owner_a == u)[0]
        out.append(left_a[sel[np.argmin(S[sel])]])
    return np.array(out, dtype=np.int64)


def _reselect(point: np.ndarray, r2: np.ndarray, act: np.ndarray, N: int,
              rotation_only: bool, threshold: float | None, choose=None
              ) -> tuple[np.ndarray, float, float]:
    """New inlier mask over observations, robust noise estimate and the threshold used.

    A point seen ``k`` times by the fit leaves ``d = 2k - 3`` residual dof (``2k - 2`` for
    ray directions), so its sum of squares is ``sigma^2 chi2_d``. The noise is
    ``sigma^2 = median_j(S_j / median(chi2_{d_j}))`` over the points; a point whose ``S_j``
    exceeds the 99.9 % quantile loses one observation (``choose(indices)``: by
    :func:`_leave_one_out`; both when it has only two); an observation left out of the fit
    comes back when its own residual is within the 99.9 % bound of ``sigma^2 chi2_2``.
    With an explicit ``threshold`` every observation is tested against it alone (px).
    """
    k = np.bincount(point[act], minlength=N)
    S = np.bincount(point[act], weights=r2[act], minlength=N)
    d = 2 * k - (2 if rotation_only else 3)
    fit = k >= 2
    dd = np.maximum(d[fit], 1).astype(np.float64)
    sigma2 = float(np.median(S[fit] / chdtri(dd, 0.5))) if fit.any() else 1.0
    sigma2 = max(sigma2, SIGMA_FLOOR**2)
    if threshold is not None:
        return r2 <= threshold**2, float(np.sqrt(sigma2)), float(threshold)
    bound = chdtri(np.maximum(d, 1).astype(np.float64), 1.0 - INLIER_QUANTILE) * sigma2
    new = act.copy()
    bad_points = np.nonzero(fit & (S > bound))[0]
    if bad_points.size:
        pair_points = bad_points[k[bad_points] <= 2]
        new[np.isin(point, pair_points)] = False
        many = bad_points[k[bad_points] > 2]
        if many.size:
            idx = np.nonzero(np.isin(point, many) & act)[0]
            idx = idx[np.argsort(point[idx], kind="stable")]
            if choose is None:  # the largest residual of each point
                order = np.lexsort((-r2[idx], point[idx]))
                firsts = np.ones(len(idx), dtype=bool)
                firsts[1:] = point[idx][order][1:] != point[idx][order][:-1]
                new[idx[order][firsts]] = False
            else:
                new[choose(idx)] = False
    obs_bound = chdtri(2.0, 1.0 - INLIER_QUANTILE) * sigma2
    new |= ~act & (r2 <= obs_bound)
    return new, float(np.sqrt(sigma2)), float(np.sqrt(obs_bound))


def _per_point_counts(tracks_point: np.ndarray, act: np.ndarray, N: int) -> np.ndarray:
    return np.bincount(tracks_point[act], minlength=N)


def _resect_lost_views(tracks: Tracks, act: np.ndarray, Ks: list[np.ndarray], R: np.ndarray,
                       t: np.ndarray, X: np.ndarray, resected: set[int]
                       ) -> tuple[np.ndarray, np.ndarray]:
    """Resect (once each) the views 1.. with fewer than :data:`MIN_VIEW_INLIERS` inlier
    observations, from the current points with all their observations, starting from the
    view's own pose and from every other view's (:func:`~._init.resect`).

    Without it a view whose initial pose is far off (a weak pair in the chained
    initialization: few shared points, some of them wrong) loses all its observations at
    the first re-selection, its pose is then constrained by nothing and the normal
    equations are singular (status DEGENERATE), or it drags the solution away."""
    V = tracks.num_views
    n_act = np.bincount(tracks.view[act], minlength=V)
    n_all = np.bincount(tracks.view, minlength=V)
    lost = [v for v in range(1, V) if n_act[v] < MIN_VIEW_INLIERS <= n_all[v]
            and v not in resected]
    if not lost:
        return R, t
    R, t = R.copy(), t.copy()
    for v in lost:
        resected.add(v)
        sel = tracks.view == v
        # its points from the other views' inliers alone: the fit may have pulled them
        # towards the wrong pose while the view's observations were still in it
        keep = act & (tracks.view != v)
        others = Tracks(tracks.view[keep], tracks.point[keep], tracks.xy[keep], V,
                        tracks.num_points)
        Xo, ok = triangulate_tracks(others, Ks, R, t, np.arange(V) != v)
        Xs = np.where(ok[tracks.point[sel], None], Xo[tracks.point[sel]], X[tracks.point[sel]])
        Xs = Xs * np.sign(np.where(Xs[:, 3:] == 0, 1.0, Xs[:, 3:]))
        starts = [(R[v], t[v])] + [(R[u], t[u]) for u in range(V) if u != v]
        Rv, tv, med = resect(Ks[v], Xs, tracks.xy[sel], starts)
        if np.isfinite(med):  # (the scale view's |t| is re-fixed to 1 by the next problem)
            R[v], t[v] = Rv, tv
    return R, t


def refine_tracks(tracks: Tracks, intr: IntrinsicsModel, R0: np.ndarray, t0: np.ndarray,
                  X0: np.ndarray, *, rotation_only: bool, scale_view: int, loss: str,
                  loss_scale: float | None, inlier_threshold: float | None, max_nfev: int,
                  min_observations: int, reduced: bool = False) -> Outcome | str:
    """Bundle adjustment over tracks with per-observation inlier re-selection: the full
    problem (sparse Jacobian) or, with ``reduced``, the points eliminated by the Schur
    complement (:func:`~._schur.solve_schur`)."""
    N = tracks.num_points
    M = len(tracks.view)
    act = np.ones(M, dtype=bool)
    counts = _per_point_counts(tracks.point, act, N)
    act &= counts[tracks.point] >= 2
    R, t, X = R0.copy(), t0.copy(), X0.copy()
    theta = intr.theta0.copy()
    full = Problem(tracks.view, tracks.point, tracks.xy, intr, R, t, X, rotation_only,
                   scale_view)
    r0 = full.residuals(full.x0()).reshape(-1, 2)
    initial_rms = float(np.sqrt(np.mean(np.sum(r0[act] ** 2, axis=1))))
    scale = loss_scale if loss_scale is not None else HUBER_SIGMAS * _robust_sigma(r0[act])
    nfev = 0
    converged = True
    message = ""
    thr_used = float("nan")
    passes = 0
    sub: Problem | None = None
    resected: set[int] = set()
    for passes in range(1, MAX_TRACK_RESELECTIONS + 2):  # noqa: B007
        if act.sum() < min_observations:
            return f"{int(act.sum())} inlier observations remain, at least " \
                   f"{min_observations} are needed"
        model = intr.at(theta)
        sub = Problem(tracks.view[act], tracks.point[act], tracks.xy[act], model, R, t, X,
                      rotation_only, scale_view)
        fit = solve_schur if reduced else solve
        sol = fit(sub, sub.x0(), loss=loss, f_scale=scale, max_nfev=max_nfev)
        nfev += sol.nfev
        converged = sol.status > 0
        message = sol.message
        st = sub.decode(sol.x)
        theta, R, t = st["theta"].copy(), st["R"], st["t"]
        X = st["X"][:, :3] if rotation_only else st["X"]
        # points without two inlier observations: re-triangulate from all their observations
        counts = _per_point_counts(tracks.point, act, N)
        stale = counts < 2
        if stale.any():
            Ks = intr.matrices(theta)
            Xn, okn = triangulate_tracks(tracks, Ks, R, t, np.ones(tracks.num_views, bool),
                                         rotation_only)
            X = X.copy()
            X[stale & okn] = Xn[stale & okn]
        if not rotation_only:
            R, t = _resect_lost_views(tracks, act, intr.matrices(theta), R, t, X,
                                      resected)
        model = intr.at(theta)
        full = Problem(tracks.view, tracks.point, tracks.xy, model, R, t, X, rotation_only,
                       scale_view)
        r = full.residuals(full.x0()).reshape(-1, 2)
        choose = partial(_leave_one_out, tracks, Ks=intr.matrices(theta), R=R, t=t,
                         rotation_only=rotation_only)
        new, sigma_hat, thr_used = _reselect(tracks.point, np.sum(r * r, axis=1), act, N,
                                             rotation_only, inlier_threshold, choose)
        cnew = _per_point_counts(tracks.point, new, N)
        new &= cnew[tracks.point] >= 2
        if loss_scale is None:
            scale = HUBER_SIGMAS * sigma_hat
        if np.array_equal(new, act) or passes > MAX_TRACK_RESELECTIONS:
            break
        act = new
    model = intr.at(theta)
    sub = Problem(tracks.view[act], tracks.point[act], tracks.xy[act], model, R, t, X,
                  rotation_only, scale_view)
    x = sub.x0()
    cv = covariance(sub, x)
    r = sub.residuals(x).reshape(-1, 2)
    counts = _per_point_counts(tracks.point, act, N)
    return Outcome(Ks=intr.matrices(theta), theta=theta, names=intr.names, R=R, t=t, X=X,
                   points_ok=counts >= 2, active=act, cov_theta=cv.intrinsics(intr.size),
                   cov_camera=cv.camera, sigma=cv.sigma, dof=cv.dof, condition=cv.condition,
                   singular=cv.singular,
                   rms_error=float(np.sqrt(np.mean(np.sum(r * r, axis=1)))),
                   initial_rms_error=initial_rms, nfev=nfev, passes=passes,
                   converged=converged, message=message, loss_scale=float(scale),
                   threshold=thr_used, rotation_only=rotation_only)
