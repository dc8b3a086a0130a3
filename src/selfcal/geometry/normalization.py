"""Coordinate normalizations for estimating F and H (Hartley 1997, "In defense of the eight-point
algorithm"): isotropic (centroid to the origin, mean distance sqrt(2)) and non-isotropic
(principal axes of the point cloud scaled to unit variance)."""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..validation import unit_max
from .intrinsics import image_center

__all__ = ["homogeneous", "image_transform", "normalization_transform",
           "pixel_scale_from_fundamentals", "pixel_scale_from_homographies", "scale_transform",
           "transform_fundamental", "transform_homography"]


def homogeneous(x: np.ndarray) -> np.ndarray:
    """Append a column of ones: (N, d) -> (N, d+1)."""
    x = np.asarray(x, dtype=np.float64)
    return np.concatenate([x, np.ones(x.shape[:-1] + (1,))], axis=-1)


def normalization_transform(x: np.ndarray, method: str = "isotropic", name: str = "points"
                            ) -> np.ndarray:
    """3x3 transform T such that ``T @ [x; 1]`` is well conditioned for a DLT.

    Parameters
    ----------
    x : (N, 2) array
        Pixel coordinates.
    method : {"isotropic", "non-isotropic", "none"}
        ``"isotropic"`` moves the centroid to the origin and scales the mean distance to
        sqrt(2). ``"non-isotropic"`` (Hartley's second variant, compared in Ma et al.
        section 4) rotates to the principal axes of the points and scales each axis to unit
        standard deviation.
    name : str
        What the points are called in error messages (``"x1"``, say).

    Raises
    ------
    InputError
        If the points are all coincident (or collinear for the non-isotropic variant).
    """
    x = np.asarray(x, dtype=np.float64)
    if method == "none":
        return np.eye(3)
    c = x.mean(axis=0)
    d = x - c
    if method == "isotropic":
        mean_dist = np.mean(np.linalg.norm(d, axis=1))
        if mean_dist <= 1e-12 * max(1.0, np.abs(c).max()):
            raise InputError(f"{name}: all points coincide; no normalization exists")
        s = np.sqrt(2.0) / mean_dist
        return np.array([[s, 0, -s * c[0]], [0, s, -s * c[1]], [0, 0, 1.0]])
    if method == "non-isotropic":
        cov = d.T @ d / len(x)
        evals, evecs = np.linalg.eigh(cov)
        if evals[0] <= 1e-12 * max(evals[1], 1e-300):
            raise InputError(f"{name}: collinear; the non-isotropic normalization is singular")
        W = np.diag(1.0 / np.sqrt(evals)) @ evecs.T
        T = np.eye(3)
        T[:2, :2] = W
        T[:2, 2] = -W @ c
        return T
    raise InputError(
        f"normalization: expected 'isotropic', 'non-isotropic' or 'none', got {method!r}")


def image_transform(image_size: tuple[float, float]) -> np.ndarray:
    """``T`` moving the image centre to the origin and the longer side to ``[-1, 1]``.

    The preconditioning of every solver that works from F or H alone (no points): a pixel
    transform ``x' = T x`` maps ``K' = T K``, ``F' = T^-T F T^-1`` and ``H' = T H T^-1``.
    """
    cx, cy = image_center(image_size)
    s = 2.0 / max(float(image_size[0]), float(image_size[1]))
    return np.array([[s, 0.0, -s * cx], [0.0, s, -s * cy], [0.0, 0.0, 1.0]])


def scale_transform(L: float) -> np.ndarray:
    """``T = diag(1/L, 1/L, 1)``: pixel units of typical size ``L`` become ~1."""
    return np.diag([1.0 / L, 1.0 / L, 1.0])


def pixel_scale_from_fundamentals(Fs: np.ndarray) -> float:
    """Rough pixel scale ``L`` of pixel fundamental matrices (no image size given).

    For ``F = K^-T E K^-1`` with focal length and principal point of size ``L`` pixels the
    upper-left 2x2 block of F is ~``1/L^2`` of its norm, so ``L ~ sqrt(|F| / |F[:2, :2]|)``
    (median over the matrices, 1 when undefined). Only used to precondition.
    """
    vals = []
    for F in Fs:
        F = unit_max(np.asarray(F, dtype=np.float64))
        top = np.linalg.norm(F[:2, :2])
        if top > 0:
            vals.append(np.sqrt(np.linalg.norm(F) / top))
    L = float(np.median(vals)) if vals else 1.0
    return L if np.isfinite(L) and 0 < L < 1e150 else 1.0


def pixel_scale_from_homographies(Hs: np.ndarray) -> float:
    """Rough pixel scale ``L`` of pixel homographies ``K R K^-1``: the translation-like
    entries ``H[:2, 2]`` are ~``L`` and the perspective entries ``H[2, :2]`` ~``1/L`` (in units
    of ``H[2, 2]``), so ``L ~ sqrt(|H[:2, 2]| / |H[2, :2]|)``; median, 1 when undefined."""
    vals = []
    for H in Hs:
        H = unit_max(np.asarray(H, dtype=np.float64))
        a = np.linalg.norm(H[:2, 2])
        b = np.linalg.norm(H[2, :2])
        if a > 0 and b > 0:
            vals.append(np.sqrt(a) / np.sqrt(b))
    L = float(np.median(vals)) if vals else 1.0
    return L if np.isfinite(L) and 0 < L < 1e150 else 1.0


def transform_fundamental(F: np.ndarray, T: np.ndarray) -> np.ndarray:
    """``F' ~ T^-T F T^-1`` (the same pixel transform ``x' = T x`` in both images), unit
    Frobenius norm.

    F and ``T^-1`` are scaled to unit largest entry first, so any finite scale of F (and any
    non-singular T) works without overflow. Raises InputError when the transformed matrix is
    zero or not finite (a transform far outside the range of float64 for this F).
    """
    Ti = unit_max(np.linalg.inv(T))
    Fp = Ti.T @ unit_max(np.asarray(F, dtype=np.float64)) @ Ti
    return _unit_frobenius(Fp, "F")


def transform_homography(H: np.ndarray, T: np.ndarray) -> np.ndarray:
    """``H' ~ T H T^-1`` (the same pixel transform in both images), unit Frobenius norm;
    scale-free like :func:`transform_fundamental`."""
    Ti = unit_max(np.linalg.inv(T))
    Hp = unit_max(T) @ unit_max(np.asarray(H, dtype=np.float64)) @ Ti
    return _unit_frobenius(Hp, "H")


def _unit_frobenius(M: np.ndarray, name: str) -> np.ndarray:
    M = unit_max(M)
    n = np.linalg.norm(M)
    if not np.isfinite(n) or n == 0:
        raise InputError(f"{name}: the preconditioned matrix is zero or not finite (the "
                         "image size or pixel scale is outside what float64 can represent "
                         "for this matrix)")
    return M / n
