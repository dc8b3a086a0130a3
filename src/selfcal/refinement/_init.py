"""Initial poses and points for the bundle adjustment, from initial intrinsics and tracks.

* Two views in general position: the essential matrix of the calibrated rays ``K^-1 x``
  (linear 8-point on normalized coordinates, projected to the essential manifold), the pose
  of :func:`selfcal.geometry.relative_pose_from_essential` (chirality), then triangulation.
* More views: views are added one at a time, each to the already-posed view it shares most
  points with; its pose relative to that view comes from their essential matrix, and the
  length of the new baseline from the depths of the points already triangulated (median
  ratio). No PnP is needed.
* Pure rotation (no baseline): the rotation between two views from their rays (Kabsch), and
  each point as a unit ray direction.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from ..errors import InputError
from ..fundamental.homography import solve_dlt
from ..fundamental.linear import solve_8pt
from ..geometry import homogeneous, poses_from_essential
from ..tracks import Tracks
from ._bundle import exp_so3, intrinsics_model, safe_depth
from ._observations import Initial
from ._two_view import TwoViewProblem, solve_two_view

#: Relative poses of view pairs, ``(i, j) -> (R, t)`` with ``X_j = R X_i + t``.
PairPoses = Mapping[tuple[int, int], tuple[np.ndarray, np.ndarray]]

#: Fewest shared points for an essential matrix between two views.
MIN_PAIR_POINTS = 8
#: A pair is homography-like (pure rotation or planar scene) when the homography's noise
#: estimate is below this multiple of the fundamental matrix's (see :func:`pair_motion`).
ROTATION_RATIO = 3.0
#: Evaluation cap of the Gold Standard F fit behind the noise estimate of a pair.
GOLD_STANDARD_EVALUATIONS = 20
#: Noise estimates below this (px) are rounding error.
NOISE_FLOOR = 1e-6
#: Resection (:func:`resect`): its Huber scale is this many robust sigmas of the current
#: reprojection errors, ...
RESECTION_SIGMAS = 3.0
#: ... tightened in this many stages of at most this many evaluations each.
RESECTION_STAGES = 3
RESECTION_EVALUATIONS = 50
#: A resected pose must have at least this fraction of its points in front of it.
RESECTION_FRONT = 0.9
#: Fewest triangulated points a view must see to be resected.
MIN_RESECTION_POINTS = 6


def rays(K: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Normalized image coordinates ``K^-1 [x; 1]`` (N, 3), last coordinate 1."""
    m = np.linalg.solve(K, np.column_stack([x, np.ones(len(x))]).T).T
    return m / m[:, 2:]


def essential_linear(m1: np.ndarray, m2: np.ndarray) -> np.ndarray:
    """Essential matrix ``m2^T E m1 = 0`` from rays (N, 3, last coordinate 1): the normalized
    8-point algorithm (:func:`selfcal.fundamental.linear.solve_8pt`) on their first two
    coordinates, projected to the essential manifold (singular values 1, 1, 0)."""
    U, _, Vt = np.linalg.svd(solve_8pt(m1[:, :2], m2[:, :2], "isotropic")[0])
    return U @ np.diag([1.0, 1.0, 0.0]) @ Vt


def rotation_between(m1: np.ndarray, m2: np.ndarray) -> np.ndarray:
    """Rotation with ``m2 ~ R m1`` for rays: least squares on unit rays (Kabsch, by scipy's
    ``Rotation.align_vectors``)."""
    a = m1 / np.linalg.norm(m1, axis=1, keepdims=True)
    b = m2 / np.linalg.norm(m2, axis=1, keepdims=True)
    return Rotation.align_vectors(b, a)[0].as_matrix()


def two_view_depths(m1: np.ndarray, m2: np.ndarray, R: np.ndarray, t: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Least-squares depths of rays ``m1``, ``m2`` for ``z2 m2 = R z1 m1 + t``.

    Returns ``(num1, num2, den)`` with ``z1 = num1 / den``, ``z2 = num2 / den`` (``den`` = 0
    for parallel rays, points at infinity), so the homogeneous point in view 1 is
    ``(num1 m1, den)``. Exact when the rays meet (e.g. optimally corrected pairs).
    """
    a = -(m1 @ R.T)
    b = m2
    aa = np.einsum("ij,ij->i", a, a)
    bb = np.einsum("ij,ij->i", b, b)
    ab = np.einsum("ij,ij->i", a, b)
    at = a @ t
    bt = b @ t
    return bb * at - ab * bt, aa * bt - ab * at, aa * bb - ab * ab


def pose_from_essential(E: np.ndarray, m1: np.ndarray, m2: np.ndarray
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The pose of the four of ``E`` that puts most rays in front of both cameras.

    Same choice as :func:`selfcal.geometry.relative_pose_from_essential` (chirality), by
    the closed-form two-ray depths instead of a DLT per point and pose.
    """
    best = None
    for R, t in poses_from_essential(E):
        n1, n2, d = two_view_depths(m1, m2, R, t)
        front = (n1 * d > 0) & (n2 * d > 0)
        if best is None or front.sum() > best[2].sum():
            best = (R, t, front)
    assert best is not None
    return best


def homogeneous_points(m1: np.ndarray, m2: np.ndarray, R: np.ndarray, t: np.ndarray
                       ) -> np.ndarray:
    """Unit homogeneous points (N, 4) in view 1's frame from two rays per point."""
    n1, _, d = two_view_depths(m1, m2, R, t)
    X = np.column_stack([n1[:, None] * m1, d])
    X[np.sign(d) < 0] *= -1.0
    nrm = np.linalg.norm(X, axis=1, keepdims=True)
    return np.where(nrm > 0, X / np.where(nrm > 0, nrm, 1.0), [0.0, 0.0, 1.0, 0.0])


def homography_sampson(H: np.ndarray, x1: np.ndarray, x2: np.ndarray) -> np.ndarray:
    """First-order geometric error (px) of each correspondence to ``x2 ~ H x1``: the
    Sampson distance of the two DLT equations (Hartley-Zisserman section 4.2.6)."""
    h1, h2, h3 = H
    X = homogeneous(x1)
    a, b, c = X @ h1, X @ h2, X @ h3
    u, v = x2[:, 0], x2[:, 1]
    e = np.stack([u * c - a, v * c - b], axis=1)  # (N, 2)
    J = np.zeros((len(x1), 2, 4))
    J[:, 0, 0] = u * h3[0] - h1[0]
    J[:, 0, 1] = u * h3[1] - h1[1]
    J[:, 0, 2] = c
    J[:, 1, 0] = v * h3[0] - h2[0]
    J[:, 1, 1] = v * h3[1] - h2[1]
    J[:, 1, 3] = c
    JJ = J @ J.transpose(0, 2, 1)
    det = JJ[:, 0, 0] * JJ[:, 1, 1] - JJ[:, 0, 1] ** 2
    q = (JJ[:, 1, 1] * e[:, 0] ** 2 - 2 * JJ[:, 0, 1] * e[:, 0] * e[:, 1]
         + JJ[:, 0, 0] * e[:, 1] ** 2)
    d2 = np.divide(q, det, out=np.full_like(q, 1e12), where=np.abs(det) > 1e-300)
    return np.sqrt(np.maximum(d2, 0.0))


def pair_motion(K1: np.ndarray, K2: np.ndarray, x1: np.ndarray, x2: np.ndarray
                ) -> dict[str, object]:
    """Relative pose of two views, and whether one homography explains them as well as F.

    Noise estimates (px, per coordinate), independent of the initial intrinsics: for F the
    maximum-likelihood (Gold Standard) two-view fit, over two focal lengths and the pose
    (7 parameters, the points eliminated), one dof per correspondence,
    ``s_F^2 = sum e^2 / (N - 7)`` (the 8-point F's Sampson errors overestimate the noise
    several times with few, wide-angle points); for H the DLT homography's first-order
    geometric (Sampson) errors, two dof per correspondence,
    ``s_H^2 = sum d_H^2 / (2 N - 8)`` (unlike transfer errors they are not inflated where H
    stretches the image, e.g. points far outside a rotated view). The pair is
    homography-like (a pure rotation, or a planar scene) when ``s_H <= ROTATION_RATIO * s_F``
    (or both are at the rounding level). On Ma et al.'s protocol at 2 px (600 pairs each)
    the ratio ``s_H / s_F`` stays within 0.97..2.6 for pure rotations and has its 1 %
    quantile at 2.6..3.0 with translation (T/R = 1); all pairs must pass.
    """
    N = len(x1)
    m1 = rays(K1, x1)
    m2 = rays(K2, x2)
    R, t, _ = pose_from_essential(essential_linear(m1, m2), m1, m2)
    gold = TwoViewProblem(x1, x2, intrinsics_model("f1f2", [K1, K2]), R, t)
    e = solve_two_view(gold, gold.x0(), max_nfev=GOLD_STANDARD_EVALUATIONS, tol=1e-6).residuals
    s_F = float(np.sqrt(e @ e / max(N - 7, 1)))
    dH = homography_sampson(solve_dlt(x1, x2, "isotropic")[0], x1, x2)
    s_H = float(np.sqrt(dH @ dH / max(2 * N - 8, 1)))
    return {"R": R, "t": t, "R_rotation": rotation_between(m1, m2), "s_F": s_F, "s_H": s_H,
            "homography_like": bool(s_H <= ROTATION_RATIO * s_F + NOISE_FLOOR)}


def triangulate_tracks(tracks: Tracks, Ks: list[np.ndarray], R: np.ndarray, t: np.ndarray,
                       posed: np.ndarray, rotation_only: bool = False
                       ) -> tuple[np.ndarray, np.ndarray]:
    """Multi-view DLT of every point seen in at least two posed views, on rays.

    Returns ``(X, ok)``: (N, 4) unit homogeneous points (or (N, 3) unit directions for a pure
    rotation) and the mask of points that could be triangulated.
    """
    N = tracks.num_points
    use = posed[tracks.view]
    v, j, xy = tracks.view[use], tracks.point[use], tracks.xy[use]
    counts = np.bincount(j, minlength=N)
    ok = counts >= 2
    m = np.empty((len(v), 3))
    for view in np.unique(v):
        sel = v == view
        m[sel] = rays(Ks[view], xy[sel])
    if rotation_only:
        d = np.einsum("mji,mj->mi", R[v], m / np.linalg.norm(m, axis=1, keepdims=True))
        S = np.zeros((N, 3))
        np.add.at(S, j, d)
        nrm = np.linalg.norm(S, axis=1, keepdims=True)
        X = np.where(nrm > 0, S / np.where(nrm > 0, nrm, 1.0), [0.0, 0.0, 1.0])
        return X, ok
    P = np.concatenate([R, t[:, :, None]], axis=2)[v]  # (m, 3, 4)
    rows = np.stack([m[:, 0, None] * P[:, 2] - P[:, 0], m[:, 1, None] * P[:, 2] - P[:, 1]], 1)
    rows /= np.maximum(np.linalg.norm(rows, axis=2, keepdims=True), 1e-300)
    slot = np.zeros(len(v), dtype=np.int64)
    order = np.argsort(j, kind="stable")
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    slot[order] = np.arange(len(v)) - np.repeat(starts, counts)
    A = np.zeros((N, 2 * max(int(counts.max()), 1), 4))
    A[j, 2 * slot] = rows[:, 0]
    A[j, 2 * slot + 1] = rows[:, 1]
    X = np.linalg.svd(A)[2][:, -1, :]
    X[~ok] = [0.0, 0.0, 1.0, 1.0]
    X /= np.linalg.norm(X, axis=1, keepdims=True)
    return X, ok


def _depth_in(R: np.ndarray, t: np.ndarray, X: np.ndarray) -> np.ndarray:
    """Depth ``z`` of homogeneous points in a camera, for ``X_4 > 0`` normalization."""
    Xe = X * np.sign(np.where(X[:, 3:] == 0, 1.0, X[:, 3:]))
    with np.errstate(divide="ignore", invalid="ignore"):
        return (Xe[:, :3] @ R[2] + Xe[:, 3] * t[2]) / Xe[:, 3]


def initialize(tracks: Tracks, init: Initial, motion: str,
               pair_poses: PairPoses | None = None
               ) -> tuple[list[tuple[str, np.ndarray, np.ndarray, np.ndarray]],
                          dict[str, object]]:
    """Candidate initializations ``(kind, R, t, X)`` in order of preference, and notes.

    ``pair_poses`` maps view pairs ``(i, j)`` to relative poses ``(R, t)`` with
    ``X_j = R X_i + t`` already estimated (e.g. by
    :meth:`selfcal.twoview.TwoViewGeometry.with_pose`); the chained initialization uses
    them instead of estimating an essential matrix of its own.

    ``kind`` is ``"rotation"`` (``t = 0``, ``X`` unit directions) or ``"general"`` (``X``
    unit homogeneous points); poses are in the gauge of view 0 (not yet scaled). With
    ``motion="auto"`` and every chained pair homography-like, both are returned, rotation
    first: the caller keeps the rotation model when it fits as well as F (a planar scene
    with a baseline is homography-like too, and does not).

    Raises
    ------
    InputError
        When a view shares fewer than :data:`MIN_PAIR_POINTS` points with every other view
        and no initial poses are given.
    """
    V = tracks.num_views
    Ks = init.Ks
    notes: dict[str, object] = {}
    all_views = np.ones(V, dtype=bool)
    if init.poses is not None:
        R0w, t0w = init.poses[0]
        R = np.stack([Rv @ R0w.T for Rv, _ in init.poses])
        t = np.stack([tv - (Rv @ R0w.T) @ t0w for Rv, tv in init.poses])
        norms = np.linalg.norm(t, axis=1)
        rotation_only = motion == "rotation" or (
            motion == "auto" and norms.max() <= 1e-9 * max(1.0, np.abs(t0w).max()))
        if rotation_only:
            t = np.zeros_like(t)
            X, _ = triangulate_tracks(tracks, Ks, R, t, all_views, True)
            notes["initialization"] = "given rotations"
            return [("rotation", R, t, X)], notes
        if init.points is not None:
            X = np.column_stack([init.points @ R0w.T + t0w, np.ones(len(init.points))])
            X /= np.linalg.norm(X, axis=1, keepdims=True)
            notes["initialization"] = "given poses and points"
        else:
            X, _ = triangulate_tracks(tracks, Ks, R, t, all_views)
            notes["initialization"] = "given poses, triangulated points"
        return [("general", R, t, X)], notes

    pair_info = _chain_pairs(tracks, Ks, motion, pair_poses or {})
    notes["pair_motion"] = [{"pair": i["pair"], "homography_like": i["homography_like"],
                             "s_F": i["s_F"], "s_H": i["s_H"], "source": i["source"]}
                            for i in pair_info]
    notes["noise_estimate_F"] = max(float(i["s_F"]) for i in pair_info)
    homography_like = all(bool(i["homography_like"]) for i in pair_info)
    out = []
    if motion == "rotation" or (motion == "auto" and homography_like):
        R = np.tile(np.eye(3), (V, 1, 1))
        for info in pair_info:
            p, v = info["pair"]
            R[v] = info["R_rotation"] @ R[p]
        t = np.zeros((V, 3))
        X, _ = triangulate_tracks(tracks, Ks, R, t, all_views, True)
        out.append(("rotation", R, t, X))
    if motion != "rotation":
        out.append(("general", *_compose_general(tracks, Ks, pair_info)))
    notes["initialization"] = "pairwise essential matrices (or rotations), chained from view 0"
    return out, notes


def _known_pose(pair_poses: PairPoses, p: int, v: int
                ) -> tuple[np.ndarray, np.ndarray] | None:
    """The given relative pose ``X_v = R X_p + t`` of views ``p``, ``v``, or None."""
    if (p, v) in pair_poses:
        R, t = pair_poses[(p, v)]
        return np.asarray(R, dtype=np.float64), np.asarray(t, dtype=np.float64)
    if (v, p) in pair_poses:
        R, t = pair_poses[(v, p)]
        R = np.asarray(R, dtype=np.float64)
        return R.T, -R.T @ np.asarray(t, dtype=np.float64)
    return None


def _pair_info(Kp: np.ndarray, Kv: np.ndarray, xp: np.ndarray, xv: np.ndarray, motion: str,
               known: tuple[np.ndarray, np.ndarray] | None) -> dict[str, object]:
    """The relative motion of one chained pair. The homography-versus-F noise comparison
    (:func:`pair_motion`) is only needed to choose the model (``motion="auto"``); with the
    motion given, the pose is the known one or that of the pair's essential matrix."""
    if motion == "auto" and known is None:
        info = pair_motion(Kp, Kv, xp, xv)
        info["source"] = "essential matrix of the tracks"
        return info
    mp, mv = rays(Kp, xp), rays(Kv, xv)
    if known is not None:
        R, t = known
        source = "given"
    else:
        R, t, _ = pose_from_essential(essential_linear(mp, mv), mp, mv)
        source = "essential matrix of the tracks"
    n = np.linalg.norm(t)
    # a known pose of a rotating pair is its rotation; otherwise the rays' best rotation
    R_rot = R if known is not None or motion == "general" else rotation_between(mp, mv)
    return {"R": R, "t": t / n if n > 0 else t, "R_rotation": R_rot, "s_F": 0.0,
            "s_H": np.nan, "homography_like": motion == "rotation", "source": source}


def _chain_pairs(tracks: Tracks, Ks: list[np.ndarray], motion: str, pair_poses: PairPoses
                 ) -> list[dict[str, object]]:
    """Add views one at a time to the posed view they share most points with."""
    V = tracks.num_views
    vis = np.zeros((V, tracks.num_points), dtype=bool)
    vis[tracks.view, tracks.point] = True
    shared = vis.astype(np.int64) @ vis.T.astype(np.int64)
    posed = np.zeros(V, dtype=bool)
    posed[0] = True
    pair_info = []
    while not posed.all():
        cand = shared[np.ix_(posed, ~posed)]
        best = np.unravel_index(np.argmax(cand), cand.shape)
        p = np.nonzero(posed)[0][best[0]]
        v = np.nonzero(~posed)[0][best[1]]
        if cand[best] < MIN_PAIR_POINTS:
            raise InputError(
                f"observations: view {v} shares {cand[best]} points with the views posed so "
                f"far (at least {MIN_PAIR_POINTS} are needed to initialize its pose); pass "
                "initial poses")
        _, xp, xv = tracks.pair(p, v)
        info = _pair_info(Ks[p], Ks[v], xp, xv, motion, _known_pose(pair_poses, int(p), int(v)))
        info.update(pair=(int(p), int(v)))
        pair_info.append(info)
        posed[v] = True
    return pair_info


def _pose_residuals(p: np.ndarray, K: np.ndarray, X: np.ndarray, xy: np.ndarray,
                    R0: np.ndarray, t0: np.ndarray) -> np.ndarray:
    dR, _ = exp_so3(p[None, :3])
    R = dR[0] @ R0
    Y = X[:, :3] @ R.T + X[:, 3:] * (t0 + p[3:])
    z = safe_depth(Y[:, 2])
    pred = np.stack([K[0, 0] * Y[:, 0] / z + K[0, 2], K[1, 1] * Y[:, 1] / z + K[1, 2]], 1)
    return (pred - xy).ravel()


def resect(K: np.ndarray, X: np.ndarray, xy: np.ndarray, starts: list[tuple[np.ndarray,
           np.ndarray]]) -> tuple[np.ndarray, np.ndarray, float]:
    """Pose ``(R, t)`` of one camera from homogeneous points ``X`` (n, 4) (world frame,
    ``X_4 >= 0``) and their pixels ``xy`` (n, 2), intrinsics ``K`` fixed: robust (Huber)
    least squares on the reprojection error from each start pose, the scale of the loss
    tightened to :data:`RESECTION_SIGMAS` robust sigmas in :data:`RESECTION_STAGES`
    stages; of the results with at least :data:`RESECTION_FRONT` of the points in front of
    the camera, the one with the smallest median error wins. Returns ``(R, t, median error
    in px)``, the median infinite when no start gave a pose with the points in front."""
    best = None
    for R0, t0 in starts:
        p = np.zeros(6)
        e = np.linalg.norm(_pose_residuals(p, K, X, xy, R0, t0).reshape(-1, 2), axis=1)
        for _ in range(RESECTION_STAGES):
            scale = max(RESECTION_SIGMAS * 1.4826 * float(np.median(e)), 0.5)
            sol = least_squares(_pose_residuals, p, args=(K, X, xy, R0, t0), loss="huber",
                                f_scale=scale, x_scale="jac", max_nfev=RESECTION_EVALUATIONS,
                                method="trf")
            p = sol.x
            e = np.linalg.norm(sol.fun.reshape(-1, 2), axis=1)
        dR, _ = exp_so3(p[None, :3])
        R, t = dR[0] @ R0, t0 + p[3:]
        front = float(np.mean(X[:, :3] @ R[2] + X[:, 3] * t[2] > 0))
        # the projection does not see which side of the camera a point is on: a pose
        # with the points behind it is not a solution (a near-planar scene has one)
        med = float(np.median(e)) if front >= RESECTION_FRONT else np.inf
        if best is None or med < best[2]:
            best = (R, t, med)
    assert best is not None
    return best


def _compose_general(tracks: Tracks, Ks: list[np.ndarray], pair_info: list[dict[str, object]]
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Compose the chained relative poses, fixing each new baseline's length by the depths
    of the points already triangulated (median ratio); the first baseline has length 1."""
    V = tracks.num_views
    R = np.tile(np.eye(3), (V, 1, 1))
    t = np.zeros((V, 3))
    done = np.zeros(V, dtype=bool)
    done[0] = True
    for k, info in enumerate(pair_info):
        p, v = info["pair"]
        Rpv, tpv = info["R"], info["t"]
        R[v] = Rpv @ R[p]
        if k == 0:
            t[v] = tpv
        else:
            Xw, ok = triangulate_tracks(tracks, Ks, R, t, done)
            ids, xp, xv = tracks.pair(p, v)
            Xl = homogeneous_points(rays(Ks[p], xp), rays(Ks[v], xv), Rpv, tpv)
            z_world = _depth_in(R[p], t[p], Xw[ids])
            z_local = _depth_in(np.eye(3), np.zeros(3), Xl)
            good = ok[ids] & np.isfinite(z_world) & np.isfinite(z_local) & (z_world > 0) & (
                z_local > 0)
            s = float(np.median(z_world[good] / z_local[good])) if good.sum() >= 3 else 1.0
            t[v] = Rpv @ t[p] + s * tpv
        done[v] = True
    X, _ = triangulate_tracks(tracks, Ks, R, t, np.ones(V, dtype=bool))
    return R, t, X
