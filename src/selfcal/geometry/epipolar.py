"""Two-view primitives: epipoles, F <-> E, F from cameras, poses from E, triangulation and
chirality. Conventions: ``x2^T F x1 = 0``; pose ``cam2_from_cam1 = (R, t)`` with
``X2 = R X1 + t``; cameras ``P = K [R | t]``; pixel coordinates."""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..validation import as_float_array, as_matrix, as_point_pair, as_vector
from .normalization import homogeneous
from .rotation import hat

__all__ = [
    "chirality_mask",
    "depths",
    "epipoles",
    "essential_from_fundamental",
    "fundamental_from_essential",
    "fundamental_from_pose",
    "fundamental_from_projections",
    "poses_from_essential",
    "projection_matrix",
    "relative_pose_from_essential",
    "triangulate_points",
]


def _null_vector(M: np.ndarray) -> np.ndarray:
    return np.linalg.svd(M)[2][-1]


def epipoles(F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit homogeneous epipoles ``(e1, e2)`` with ``F e1 = 0`` and ``F^T e2 = 0``.

    ``e1`` lies in image 1 (the image of camera 2's centre), ``e2`` in image 2. They are not
    dehomogenized because either may be at infinity (pure sideways translation). For a
    noisy F of rank 3 they are the right/left singular vectors of the smallest singular value.
    """
    F = as_matrix(F, "F")
    U, _, Vt = np.linalg.svd(F)
    return Vt[-1], U[:, -1]


def essential_from_fundamental(F: np.ndarray, K1: np.ndarray, K2: np.ndarray) -> np.ndarray:
    """``E = K2^T F K1``: the essential matrix of calibrated rays ``K^-1 x``."""
    return as_matrix(K2, "K2").T @ as_matrix(F, "F") @ as_matrix(K1, "K1")


def fundamental_from_essential(E: np.ndarray, K1: np.ndarray, K2: np.ndarray) -> np.ndarray:
    """``F = K2^-T E K1^-1``."""
    E = as_matrix(E, "E")
    return np.linalg.inv(as_matrix(K2, "K2")).T @ E @ np.linalg.inv(as_matrix(K1, "K1"))


def fundamental_from_pose(K1: np.ndarray, K2: np.ndarray, R: np.ndarray, t: np.ndarray
                          ) -> np.ndarray:
    """``F = K2^-T [t]_x R K1^-1`` for ``X2 = R X1 + t``, scaled to unit Frobenius norm."""
    E = hat(as_vector(t, "t", 3)) @ as_matrix(R, "R")
    F = fundamental_from_essential(E, K1, K2)
    n = np.linalg.norm(F)
    if n == 0:
        raise InputError("t: expected a non-zero translation (F is undefined for t = 0)")
    return F / n


def projection_matrix(K: np.ndarray, R: np.ndarray | None = None,
                      t: np.ndarray | None = None) -> np.ndarray:
    """``P = K [R | t]`` (identity pose by default)."""
    K = as_matrix(K, "K")
    R = np.eye(3) if R is None else as_matrix(R, "R")
    t = np.zeros(3) if t is None else as_vector(t, "t", 3)
    return K @ np.hstack([R, t[:, None]])


def fundamental_from_projections(P1: np.ndarray, P2: np.ndarray) -> np.ndarray:
    """F of two finite cameras: ``F = [e2]_x P2 P1^+`` with ``e2 = P2 C1`` (unit norm)."""
    P1 = as_matrix(P1, "P1", (3, 4))
    P2 = as_matrix(P2, "P2", (3, 4))
    C1 = _null_vector(P1)
    e2 = P2 @ C1
    F = hat(e2) @ P2 @ np.linalg.pinv(P1)
    n = np.linalg.norm(F)
    if n < 1e-12 * np.linalg.norm(P2):
        raise InputError("P1, P2: the camera centres coincide; F is undefined")
    return F / n


def poses_from_essential(E: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """The four ``(R, t)`` (``t`` unit) compatible with ``E ~ [t]_x R``.

    The scale and sign of E are free, so ``t`` comes in both signs and R in its twisted pair.
    """
    E = as_matrix(E, "E")
    U, _, Vt = np.linalg.svd(E)
    if np.linalg.det(U) < 0:
        U = -U
    if np.linalg.det(Vt) < 0:
        Vt = -Vt
    W = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    Ra = U @ W @ Vt
    Rb = U @ W.T @ Vt
    t = U[:, 2]
    return [(Ra, t), (Ra, -t), (Rb, t), (Rb, -t)]


def triangulate_points(P1: np.ndarray, P2: np.ndarray, x1: np.ndarray, x2: np.ndarray
                       ) -> np.ndarray:
    """Linear (DLT) triangulation: (N, 3) points from two cameras and matching pixels.

    Each row of the 4x4 system is normalized before the SVD so that the two views weigh alike.
    Points at infinity (last homogeneous coordinate ~ 0) come back as ``inf``.
    """
    P1 = as_matrix(P1, "P1", (3, 4))
    P2 = as_matrix(P2, "P2", (3, 4))
    x1, x2 = as_point_pair(x1, x2, 1)
    A = np.empty((len(x1), 4, 4))
    A[:, 0] = x1[:, :1] * P1[2] - P1[0]
    A[:, 1] = x1[:, 1:2] * P1[2] - P1[1]
    A[:, 2] = x2[:, :1] * P2[2] - P2[0]
    A[:, 3] = x2[:, 1:2] * P2[2] - P2[1]
    A /= np.linalg.norm(A, axis=2, keepdims=True)
    Xh = np.linalg.svd(A)[2][:, -1, :]
    with np.errstate(divide="ignore", invalid="ignore"):
        X = Xh[:, :3] / Xh[:, 3:]
    X[~np.isfinite(X)] = np.inf
    return X


def depths(P: np.ndarray, X: np.ndarray) -> np.ndarray:
    """Signed depth of points ``X`` (N, 3) in front of camera ``P`` (Hartley-Zisserman 6.2.3).

    ``depth = sign(det M) * w / ||m3||`` for ``P = [M | p4]`` and ``w = (P [X; 1])_3``; it is
    positive exactly for points in front of the camera, whatever the scale and sign of P.
    """
    P = as_matrix(P, "P", (3, 4))
    X = as_float_array(X, "X")
    if X.ndim != 2 or X.shape[1] != 3:
        raise InputError(f"X: expected an array of shape (N, 3), got shape {X.shape}")
    M = P[:, :3]
    w = homogeneous(X) @ P[2]
    return np.sign(np.linalg.det(M)) * w / np.linalg.norm(M[2])


def chirality_mask(P1: np.ndarray, P2: np.ndarray, X: np.ndarray) -> np.ndarray:
    """Boolean mask of points in front of both cameras (finite, positive depth in each): the
    chirality test of Ma et al. Theorem 4 (Hartley 1998)."""
    X = as_float_array(X, "X")
    if X.ndim != 2 or X.shape[1] != 3:
        raise InputError(f"X: expected an array of shape (N, 3), got shape {X.shape}")
    finite = np.all(np.isfinite(X), axis=1)
    Xf = np.where(finite[:, None], X, 0.0)
    return finite & (depths(P1, Xf) > 0) & (depths(P2, Xf) > 0)


def relative_pose_from_essential(E: np.ndarray, x1: np.ndarray, x2: np.ndarray,
                                 K1: np.ndarray | None = None, K2: np.ndarray | None = None
                                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The one of the four poses of :func:`poses_from_essential` that puts most points in front.

    Parameters
    ----------
    E : (3, 3) essential matrix of rays ``K^-1 x``.
    x1, x2 : (N, 2) pixel coordinates (normalized image coordinates when K1, K2 are None).
    K1, K2 : intrinsics of the two cameras, identity by default.

    Returns
    -------
    R, t : the pose ``X2 = R X1 + t`` with ``|t| = 1``.
    in_front : (N,) bool mask of points in front of both cameras for that pose.
    """
    x1, x2 = as_point_pair(x1, x2, 1)
    K1 = np.eye(3) if K1 is None else as_matrix(K1, "K1")
    K2 = np.eye(3) if K2 is None else as_matrix(K2, "K2")
    P1 = projection_matrix(K1)
    best = None
    for R, t in poses_from_essential(E):
        P2 = projection_matrix(K2, R, t)
        mask = chirality_mask(P1, P2, triangulate_points(P1, P2, x1, x2))
        if best is None or mask.sum() > best[2].sum():
            best = (R, t, mask)
    assert best is not None
    return best
