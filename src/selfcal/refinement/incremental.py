"""Incremental registration of many views at one assumed K: the start of a multi-view bundle
adjustment when chaining pairwise essential matrices is not enough (rings, long sequences).

A seed pair is posed from its essential matrix (``E = K^T F K``, or the pose given for it),
its tracks are triangulated, and the view that sees most triangulated points is added next by
resection (P3P RANSAC by OpenCV when it is installed, then robust least squares on the
reprojection error), until no view sees enough points. Each view that cannot be registered is
reported with the reason.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse
from scipy.sparse.csgraph import connected_components

from ..tracks import Tracks
from ._bundle import Problem, fixed_intrinsics
from ._init import (
    MIN_PAIR_POINTS,
    PairPoses,
    _known_pose,
    essential_linear,
    pose_from_essential,
    rays,
    resect,
    triangulate_tracks,
    two_view_depths,
)
from ._schur import solve_schur

__all__ = ["Registration", "adjust_at_focal", "adjust_poses_and_points", "register_views"]

#: Fewest triangulated points a view must see to be registered.
MIN_REGISTRATION_POINTS = 12
#: The registration threshold is at least this many robust sigmas of the seed pair's
#: reprojection errors at the assumed K.
THRESHOLD_SIGMAS = 3.0
#: The seed pair is chosen among this many pairs sharing most points ...
SEED_CANDIDATES = 10
#: ... by points times their median triangulation angle, capped at this (degrees).
SEED_ANGLE_DEG = 5.0
#: A registered view must reproject at least this fraction of those points within the
#: threshold.
MIN_REGISTRATION_INLIERS = 0.5


@dataclass(frozen=True)
class Registration:
    """Poses of the views registered at one K (``X_v = R_v X_0 + t_v`` in the seed's frame).

    Attributes
    ----------
    R, t : (V, 3, 3), (V, 3)
        Poses (identity and zero for views not registered).
    registered : (V,) bool
    order : tuple of int
        Views in the order they were registered (the seed pair first).
    unregistered : dict
        View id -> why it could not be registered.
    """

    R: np.ndarray
    t: np.ndarray
    registered: np.ndarray
    order: tuple[int, ...]
    unregistered: dict[int, str]


def _reprojection(K: np.ndarray, R: np.ndarray, t: np.ndarray, X: np.ndarray,
                  xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Reprojection error (px) and depth of homogeneous points ``X`` (n, 4) in one view."""
    Xe = X * np.sign(np.where(X[:, 3:] == 0, 1.0, X[:, 3:]))
    Y = Xe[:, :3] @ R.T + Xe[:, 3:] * t
    z = Y[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        p = np.stack([K[0, 0] * Y[:, 0] / z + K[0, 2], K[1, 1] * Y[:, 1] / z + K[1, 2]], 1)
    e = np.linalg.norm(p - xy, axis=1)
    return np.where(np.isfinite(e), e, np.inf), z * np.sign(Xe[:, 3])


def _good_points(tracks: Tracks, K: np.ndarray, R: np.ndarray, t: np.ndarray,
                 registered: np.ndarray, threshold: float) -> tuple[np.ndarray, np.ndarray]:
    """Triangulated points (N, 4) and the mask of those seen by two registered views, in
    front of all of them and within ``threshold`` px in each."""
    Ks = [K] * tracks.num_views
    X, ok = triangulate_tracks(tracks, Ks, R, t, registered)
    use = registered[tracks.view] & ok[tracks.point]
    bad = np.zeros(tracks.num_points, dtype=bool)
    for v in np.nonzero(registered)[0]:
        sel = use & (tracks.view == v)
        if not sel.any():
            continue
        e, z = _reprojection(K, R[v], t[v], X[tracks.point[sel]], tracks.xy[sel])
        bad[tracks.point[sel][(e > threshold) | (z <= 0)]] = True
    return X, ok & ~bad


def adjust_poses_and_points(tracks: Tracks, Ks: list[np.ndarray], R: np.ndarray,
                            t: np.ndarray, X: np.ndarray, *, scale_view: int = 1,
                            loss: str = "huber", f_scale: float = 2.0, max_nfev: int = 50
                            ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Bundle adjustment of the poses and points alone, the intrinsics held at ``Ks``
    (Schur-complement Levenberg-Marquardt). View 0 is the world frame and ``scale_view``
    has a unit translation. Returns ``(R, t, X, residuals (M, 2))``."""
    R, t, X, _, res = adjust_at_focal(tracks, Ks, (), R, t, X, scale_view=scale_view,
                                      loss=loss, f_scale=f_scale, max_nfev=max_nfev)
    return R, t, X, res


def adjust_at_focal(tracks: Tracks, Ks: list[np.ndarray], radial: tuple[float, ...],
                    R: np.ndarray, t: np.ndarray, X: np.ndarray, *, scale_view: int = 1,
                    loss: str = "huber", f_scale: float = 2.0, max_nfev: int = 50
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`adjust_poses_and_points` with the radial terms ``radial`` (``(k1,)`` or
    ``(k1, k2)`` starts; empty for a pinhole) adjusted too, the focal lengths and principal
    points held at ``Ks``. Returns ``(R, t, X, radial terms, residuals (M, 2))``."""
    s = float(np.linalg.norm(t[scale_view]))
    t = t / s
    X = np.column_stack([X[:, :3], X[:, 3] * s])  # the same points in the rescaled world
    X = X / np.linalg.norm(X, axis=1, keepdims=True)
    p = Problem(tracks.view, tracks.point, tracks.xy, fixed_intrinsics(Ks, radial), R, t, X,
                False, scale_view)
    sol = solve_schur(p, p.x0(), loss=loss, f_scale=f_scale, max_nfev=max_nfev, tol=1e-8)
    st = p.decode(sol.x)
    return st["R"], st["t"], st["X"], st["theta"], sol.residuals


def _pnp(K: np.ndarray, X: np.ndarray, xy: np.ndarray, threshold: float,
         rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray] | None:
    """P3P RANSAC (OpenCV, when installed) on finite points; None without OpenCV or
    without a pose."""
    try:
        import cv2
    except ImportError:
        return None
    fin = np.abs(X[:, 3]) > 1e-9 * np.linalg.norm(X[:, :3], axis=1)
    if fin.sum() < 6:
        return None
    P = (X[fin, :3] / X[fin, 3:]).astype(np.float64)
    cv2.setRNGSeed(int(rng.integers(2**31 - 1)))
    ok, rvec, tvec, inl = cv2.solvePnPRansac(
        P, xy[fin].astype(np.float64), K.astype(np.float64), None,
        reprojectionError=float(threshold), iterationsCount=1000, confidence=0.999,
        flags=cv2.SOLVEPNP_P3P)
    if not ok or inl is None or len(inl) < 6:
        return None
    R, _ = cv2.Rodrigues(rvec)
    return R, tvec.ravel()


def _largest_component(adjacent: np.ndarray) -> np.ndarray:
    """Mask of the views in the largest connected component (most views, then most edges)
    of the view graph ``adjacent`` (V, V) bool."""
    n_comp, labels = connected_components(scipy.sparse.csr_matrix(adjacent), directed=False)
    sizes = np.bincount(labels, minlength=n_comp)
    edges = np.array([adjacent[np.ix_(labels == c, labels == c)].sum() for c in range(n_comp)])
    best = max(range(n_comp), key=lambda c: (sizes[c], edges[c]))
    return labels == best


def _seed_pair(tracks: Tracks, K: np.ndarray, shared: np.ndarray, known: PairPoses
               ) -> tuple[int, int, np.ndarray, np.ndarray] | None:
    """The pair to start from: of the :data:`SEED_CANDIDATES` pairs sharing most points, the
    one with the most points times their median triangulation angle (capped at
    :data:`SEED_ANGLE_DEG`): many points and a baseline."""
    iu, ju = np.triu_indices(len(shared), 1)
    counts = shared[iu, ju].copy()
    # only pairs in the largest connected part of the view graph: a seed cut off from the
    # other views registers nothing more
    part = _largest_component(shared >= MIN_REGISTRATION_POINTS)
    counts[~(part[iu] & part[ju])] = 0
    best, best_score = None, 0.0
    for k in np.argsort(-counts, kind="stable")[:SEED_CANDIDATES]:
        a, b = int(iu[k]), int(ju[k])
        if counts[k] < MIN_PAIR_POINTS:
            break
        _, xa, xb = tracks.pair(a, b)
        ma, mb = rays(K, xa), rays(K, xb)
        pose = _known_pose(known, a, b)
        if pose is None:
            Rab, tab, _ = pose_from_essential(essential_linear(ma, mb), ma, mb)
        else:
            Rab, tab = pose
        # the angle between the two rays of each point, seen in view a's frame
        da = ma / np.linalg.norm(ma, axis=1, keepdims=True)
        c_b = -Rab.T @ tab  # centre of b in a's frame
        n1, _, den = two_view_depths(ma, mb, Rab, tab)
        with np.errstate(divide="ignore", invalid="ignore"):
            P = da * (n1 / den * np.linalg.norm(ma, axis=1))[:, None]
        to_b = P - c_b
        cosang = np.einsum("ij,ij->i", P, to_b) / (
            np.linalg.norm(P, axis=1) * np.linalg.norm(to_b, axis=1))
        ang = np.degrees(np.arccos(np.clip(cosang[np.isfinite(cosang)], -1.0, 1.0)))
        med = float(np.median(ang)) if len(ang) else 0.0
        score = counts[k] * min(med, SEED_ANGLE_DEG)
        if score > best_score:
            best, best_score = (a, b, Rab, tab), score
    return best


def register_views(tracks: Tracks, K: np.ndarray, *, pair_poses: PairPoses | None = None,
                   threshold: float = 4.0, min_points: int = MIN_REGISTRATION_POINTS,
                   rng: np.random.Generator | None = None) -> Registration:
    """Register views one at a time at the intrinsics ``K``.

    Parameters
    ----------
    tracks : Tracks
    K : (3, 3) array
        The intrinsics assumed for every view.
    pair_poses : mapping ``(i, j) -> (R, t)``, optional
        Relative poses already estimated for some pairs (at this K); the seed pair is the
        one of them with the most shared points (any pair when none is given: its pose comes
        from the essential matrix of its tracks).
    threshold : float
        Reprojection error (px) within which an observation supports a point or a pose.
    min_points : int
        Fewest triangulated points a view must see to be registered.
    rng : Generator, optional
        Seeds OpenCV's RANSAC.

    Returns
    -------
    Registration
    """
    gen = np.random.default_rng(0) if rng is None else rng
    V = tracks.num_views
    vis = np.zeros((V, tracks.num_points), dtype=bool)
    vis[tracks.view, tracks.point] = True
    shared = vis.astype(np.int64) @ vis.T.astype(np.int64)
    np.fill_diagonal(shared, 0)
    known = pair_poses or {}
    R = np.tile(np.eye(3), (V, 1, 1))
    t = np.zeros((V, 3))
    unregistered: dict[int, str] = {}
    registered = np.zeros(V, dtype=bool)
    seed = _seed_pair(tracks, K, shared, known)
    if seed is None:
        return Registration(R, t, registered, (), {v: "no pair of views shares "
                            f"{MIN_PAIR_POINTS} points with parallax" for v in range(V)})
    a, b, Rab, tab = seed
    R[b], t[b] = Rab, tab / max(np.linalg.norm(tab), 1e-300)
    # the seed's calibrated reconstruction at K, adjusted: at a K far from the truth the
    # essential matrix fits the matches poorly, and the threshold follows what K allows
    two, _ = tracks.select_views(np.isin(np.arange(V), [a, b])).compact_views()
    X2, _ = triangulate_tracks(two, [K, K], np.stack([R[a], R[b]]), np.stack([t[a], t[b]]),
                               np.ones(2, dtype=bool))
    R2, t2, _, res = adjust_poses_and_points(two, [K, K], np.stack([R[a], R[b]]),
                                             np.stack([t[a], t[b]]), X2)
    R[b], t[b] = R2[1], t2[1]
    e = np.linalg.norm(res, axis=1)
    threshold = max(threshold, THRESHOLD_SIGMAS * 1.4826 * float(np.median(e)))
    registered[[a, b]] = True
    order = [a, b]
    X, good = _good_points(tracks, K, R, t, registered, threshold)
    failed: set[int] = set()
    while True:
        counts = np.bincount(tracks.view[good[tracks.point]], minlength=V)
        counts[registered] = -1
        counts[list(failed)] = -1
        v = int(np.argmax(counts))
        if counts[v] < min_points:
            break
        sel = (tracks.view == v) & good[tracks.point]
        Xv, xv = X[tracks.point[sel]], tracks.xy[sel]
        Xv = Xv * np.sign(np.where(Xv[:, 3:] == 0, 1.0, Xv[:, 3:]))
        guess = _pnp(K, Xv, xv, threshold, gen)
        # without P3P, the registered views that share most points with v are the starts
        near = sorted(np.nonzero(registered)[0], key=lambda u: -shared[v, u])[:3]
        starts = [guess] if guess is not None else [(R[u], t[u]) for u in near]
        Rv, tv, _ = resect(K, Xv, xv, starts)
        e, z = _reprojection(K, Rv, tv, Xv, xv)
        frac = float(np.mean((e <= threshold) & (z > 0)))
        if frac < MIN_REGISTRATION_INLIERS:
            failed.add(v)
            unregistered[v] = (f"resection from {int(sel.sum())} points leaves only "
                               f"{100 * frac:.0f} % within {threshold:g} px")
            continue
        R[v], t[v] = Rv, tv
        registered[v] = True
        order.append(v)
        X, good = _good_points(tracks, K, R, t, registered, threshold)
    for v in range(V):
        if not registered[v] and v not in unregistered:
            n = int(np.bincount(tracks.view[good[tracks.point]], minlength=V)[v])
            unregistered[v] = (f"it sees {n} triangulated points (at least {min_points} "
                               "are needed)")
    return Registration(R, t, registered, tuple(order), unregistered)
