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
    "is_positive_definite",
    "normalize_intrinsics",
    "normalize_sl3",
]

#: The prior focal length in units of the longer image side, ``f = 1.2 max(w, h)`` (about a
#: 45-degree field of view; COLMAP's default). Used only as a start or a declared fallback.
PRIOR_FOCAL_FACTOR = 1.2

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
    A = np.asarray(A, dtype=np.float64)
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
