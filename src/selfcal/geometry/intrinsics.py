"""Intrinsic matrices and the (dual) image of the absolute conic.

Conventions: ``K = [[fx, s, cx], [0, fy, cy], [0, 0, 1]]`` in pixels. The image of the
absolute conic (IAC) is ``omega = K^-T K^-1``; its dual (DIAC) is ``omega^-1 = K K^T``.
Ma et al. write ``A`` for the calibration matrix with ``det A = 1`` (SL(3)); convert with
:func:`normalize_sl3` and back to ``K[2, 2] = 1`` with :func:`normalize_intrinsics`.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..validation import as_matrix, as_positive, as_vector

__all__ = [
    "diac_from_intrinsics",
    "image_center",
    "iac_from_intrinsics",
    "intrinsics",
    "intrinsics_error",
    "intrinsics_from_diac",
    "intrinsics_from_iac",
    "intrinsics_from_preconditioned",
    "implausible_intrinsics",
    "is_positive_definite",
    "normalize_intrinsics",
    "normalize_sl3",
]

#: The prior focal length in units of the longer image side, ``f = 1.2 max(w, h)`` (about a
#: 45-degree field of view; COLMAP's default). Used only as a start or a declared fallback.
PRIOR_FOCAL_FACTOR = 1.2

#: Physically plausible pinhole intrinsics (:func:`implausible_intrinsics`): focal lengths
#: between these multiples of the longer image side (fields of view of ~157 to ~0.6 degrees),
MIN_FOCAL_FACTOR = 0.1
MAX_FOCAL_FACTOR = 100.0
#: aspect ratio fy / fx within [1 / MAX_ASPECT, MAX_ASPECT] (anamorphic lenses reach 2),
MAX_ASPECT = 3.0
#: |skew| at most this fraction of the focal length (real sensors: ~0),
MAX_SKEW = 0.5
#: and the principal point at most this many longer image sides from the image centre.
MAX_PRINCIPAL_OFFSET = 1.0

_FLIP = np.eye(3)[::-1]  # exchange matrix J: J L J is upper triangular when L is lower


def image_center(image_size: tuple[float, float]) -> tuple[float, float]:
    """Centre of a ``(width, height)`` image, ``((w - 1) / 2, (h - 1) / 2)``.

    selfcal's pixel convention is OpenCV's: the centre of the top-left pixel is (0, 0)
    (COLMAP puts it at (0.5, 0.5); :func:`selfcal.datasets.write_colmap_cameras` converts).
    """
    w, h = as_vector(image_size, "image_size", 2)
    if w <= 0 or h <= 0:
        raise InputError(f"image_size: expected a positive (width, height), got {(w, h)}")
    return (float(w) - 1.0) / 2.0, (float(h) - 1.0) / 2.0


def intrinsics(f: float, principal_point: tuple[float, float] = (0.0, 0.0), *,
               aspect: float = 1.0, skew: float = 0.0) -> np.ndarray:
    """``K`` with ``fx = f``, ``fy = aspect * f``, skew ``s`` and principal point ``(cx, cy)``."""
    f = as_positive(f, "f")
    aspect = as_positive(aspect, "aspect")
    cx, cy = as_vector(principal_point, "principal_point", 2)
    return np.array([[f, float(skew), cx], [0.0, aspect * f, cy], [0.0, 0.0, 1.0]])


def diac_from_intrinsics(K: np.ndarray) -> np.ndarray:
    """Dual image of the absolute conic ``omega^-1 = K K^T``."""
    K = as_matrix(K, "K")
    return K @ K.T


def iac_from_intrinsics(K: np.ndarray) -> np.ndarray:
    """Image of the absolute conic ``omega = K^-T K^-1``."""
    K = as_matrix(K, "K")
    Ki = np.linalg.inv(K)
    return Ki.T @ Ki


def is_positive_definite(S: np.ndarray) -> bool:
    """True when the symmetric part of ``S`` is positive definite."""
    S = np.asarray(S, dtype=np.float64)
    if not np.all(np.isfinite(S)):
        return False
    try:
        np.linalg.cholesky(0.5 * (S + S.T))
    except np.linalg.LinAlgError:
        return False
    return True


def intrinsics_from_diac(diac: np.ndarray) -> np.ndarray:
    """Upper-triangular ``K`` with positive diagonal and ``K[2, 2] = 1`` from ``K K^T``.

    The DIAC is only defined up to a positive scale, which is removed. An upper-triangular
    Cholesky factor is obtained from the ordinary one by conjugating with the exchange matrix.

    Raises
    ------
    InputError
        If ``diac`` is not symmetric positive definite (a calibrator that may produce such a
        matrix checks :func:`is_positive_definite` first and reports a status instead).
    """
    S = as_matrix(diac, "diac")
    S = 0.5 * (S + S.T)
    try:
        L = np.linalg.cholesky(_FLIP @ S @ _FLIP)
    except np.linalg.LinAlgError:
        eig = np.linalg.eigvalsh(S)
        raise InputError(
            "diac: expected a positive definite matrix K K^T, got eigenvalues "
            f"{np.array2string(eig, precision=4)}") from None
    K = _FLIP @ L @ _FLIP
    return K / K[2, 2]


def intrinsics_from_preconditioned(w: np.ndarray, T: np.ndarray) -> np.ndarray | None:
    """``K = T^-1 K'`` with ``K' K'^T = w`` (upper Cholesky), or None if ``w`` is not positive
    definite or ``K`` is not finite.

    ``w`` is a DIAC found in coordinates ``x' = T x`` (a scale-and-shift ``T``, upper
    triangular); ``K'`` maps back to pixels as ``K = T^-1 K'``, upper triangular again.
    """
    if not is_positive_definite(w):
        return None
    Kp = intrinsics_from_diac(w)
    K = np.linalg.solve(T, Kp)
    if not np.all(np.isfinite(K)) or K[2, 2] == 0:
        return None
    K = K / K[2, 2]
    return K if np.all(np.isfinite(K)) else None


def implausible_intrinsics(K: np.ndarray, image_size: tuple[float, float] | None = None
                           ) -> str | None:
    """Why ``K`` cannot be a real pinhole camera, or None when it can.

    The gate every self-calibration result passes before it is returned as OK: equations
    solved from noise, random or critical data (an orbit, unrelated F) produce a positive
    definite DIAC whose K has a focal length of a few pixels, an aspect ratio of 100 or a
    principal point far outside the image. Tested: finite entries, positive focal lengths,
    aspect ``fy / fx`` within :data:`MAX_ASPECT`, ``|skew| <= MAX_SKEW * f``; with
    ``image_size`` also ``f`` between :data:`MIN_FOCAL_FACTOR` and :data:`MAX_FOCAL_FACTOR`
    times the longer side and the principal point within :data:`MAX_PRINCIPAL_OFFSET` longer
    sides of the centre.
    """
    K = np.asarray(K, dtype=np.float64)
    if not np.all(np.isfinite(K)) or K[2, 2] == 0:
        return "K is not finite"
    K = K / K[2, 2]
    fx, fy, s = K[0, 0], K[1, 1], K[0, 1]
    if fx <= 0 or fy <= 0:
        return f"non-positive focal length (fx = {fx:.3g}, fy = {fy:.3g})"
    if not 1.0 / MAX_ASPECT <= fy / fx <= MAX_ASPECT:
        return f"aspect ratio fy / fx = {fy / fx:.3g} outside [1/{MAX_ASPECT:g}, {MAX_ASPECT:g}]"
    f = float(np.sqrt(fx * fy))
    if abs(s) > MAX_SKEW * f:
        return f"skew {s:.3g} larger than {MAX_SKEW:g} f (f = {f:.3g})"
    if image_size is None:
        return None
    w, h = as_vector(image_size, "image_size", 2)
    L = float(max(w, h))
    if not MIN_FOCAL_FACTOR * L <= f <= MAX_FOCAL_FACTOR * L:
        return (f"focal length {f:.3g} px outside [{MIN_FOCAL_FACTOR:g}, {MAX_FOCAL_FACTOR:g}] "
                f"x the longer image side {L:g} px")
    cx, cy = image_center((w, h))
    off = float(np.hypot(K[0, 2] - cx, K[1, 2] - cy))
    if off > MAX_PRINCIPAL_OFFSET * L:
        return (f"principal point ({K[0, 2]:.4g}, {K[1, 2]:.4g}) is {off / L:.3g} image sides "
                f"from the centre (> {MAX_PRINCIPAL_OFFSET:g})")
    return None


def intrinsics_from_iac(iac: np.ndarray) -> np.ndarray:
    """``K`` from the image of the absolute conic ``omega = K^-T K^-1`` (see above)."""
    w = as_matrix(iac, "iac")
    if not is_positive_definite(w):
        raise InputError("iac: expected a positive definite matrix K^-T K^-1")
    return intrinsics_from_diac(np.linalg.inv(0.5 * (w + w.T)))


def normalize_sl3(A: np.ndarray) -> np.ndarray:
    """Scale ``A`` so that ``det A = 1``, as Ma et al. choose their calibration matrix.

    Works for any non-singular matrix, also a batch (N, 3, 3); a negative determinant becomes
    +1 because the real cube root keeps the sign.
    """
    A = as_matrix(A, "A", batch=True)
    top = np.abs(A).max(axis=(-2, -1), keepdims=True)
    if np.any(top == 0):
        raise InputError("A: expected a non-singular matrix, got the zero matrix")
    A = A / top  # any scale: the determinant of the scaled matrix cannot overflow
    d = np.linalg.det(A)
    if np.any(np.abs(d) < 1e-300) or not np.all(np.isfinite(d)):
        raise InputError("A: expected a non-singular matrix, got det = 0")
    return A / np.cbrt(d)[..., None, None]


def normalize_intrinsics(K: np.ndarray) -> np.ndarray:
    """Scale ``K`` so that ``K[2, 2] = 1`` (from Ma et al.'s SL(3) ``A``, say)."""
    K = as_matrix(K, "K")
    if abs(K[2, 2]) < 1e-300:
        raise InputError("K: expected K[2, 2] != 0")
    return K / K[2, 2]


def intrinsics_error(K_true: np.ndarray, K_est: np.ndarray) -> float:
    """Ma et al. section 4's error ``||A - A_est|| / ||A|| * 100`` (Frobenius, K33 = 1), in %."""
    A = normalize_intrinsics(K_true)
    B = normalize_intrinsics(K_est)
    return float(np.linalg.norm(A - B) / np.linalg.norm(A) * 100.0)
