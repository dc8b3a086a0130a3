"""Coordinate normalizations for estimating F and H (Hartley 1997, "In defense of the eight-point
algorithm"): isotropic (centroid to the origin, mean distance sqrt(2)) and non-isotropic
(principal axes of the point cloud scaled to unit variance)."""

from __future__ import annotations

import numpy as np

from ..errors import InputError

__all__ = ["homogeneous", "image_transform", "normalization_transform"]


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
    from .intrinsics import image_center

    cx, cy = image_center(image_size)
    s = 2.0 / max(float(image_size[0]), float(image_size[1]))
    return np.array([[s, 0.0, -s * cx], [0.0, s, -s * cy], [0.0, 0.0, 1.0]])
