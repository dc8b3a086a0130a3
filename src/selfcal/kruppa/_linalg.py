"""Private linear-algebra helpers shared by :mod:`selfcal.kruppa`, :mod:`selfcal.rotation` and
:mod:`selfcal.degeneracy`.

The 6-vector of a symmetric 3x3 matrix ``w`` is its upper triangle in row-major order,
``(w11, w12, w13, w22, w23, w33)``; every linear row in this package acts on that vector.

Preconditioning: a pixel transform ``x' = T x`` with upper-triangular ``T`` (scale and shift)
maps ``K' = T K``, ``w' = T w T^T``, ``F' = T^-T F T^-1`` and ``H' = T H T^-1``; the solvers
work on the primed quantities and return ``K = T^-1 K'``, which is upper triangular again.
"""

from __future__ import annotations

import numpy as np

from ..geometry import epipoles, image_transform, intrinsics_from_diac, is_positive_definite  # noqa: F401
from ..geometry.conics import (  # noqa: F401  (re-exported for this package)
    SYM_INDEX,
    bilinear_row,
    congruence_rows,
    sym_from_vec,
    vec_from_sym,
)

__all__: list[str] = []

def perp_basis(e: np.ndarray) -> np.ndarray:
    """Two orthonormal rows spanning the plane orthogonal to the (non-zero) vector ``e``."""
    e = np.asarray(e, dtype=np.float64)
    return np.linalg.svd(e[None, :])[2][1:]


def unit_left_epipole(F: np.ndarray) -> np.ndarray:
    """Unit ``e2`` with ``F^T e2 = 0``: Ma's ``T'/||T'||`` (:func:`selfcal.geometry.epipoles`)."""
    return epipoles(F)[1]


def unit_right_epipole(F: np.ndarray) -> np.ndarray:
    """Unit ``e1`` with ``F e1 = 0`` (:func:`selfcal.geometry.epipoles`)."""
    return epipoles(F)[0]


def null_vector(M: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Right singular vector of the smallest singular value, and all singular values."""
    _, s, Vt = np.linalg.svd(M)
    if M.shape[0] < M.shape[1]:  # pad: the missing singular values are exact zeros
        s = np.concatenate([s, np.zeros(M.shape[1] - M.shape[0])])
    return Vt[-1], s


def positive_trace(v: np.ndarray) -> np.ndarray:
    """Flip the sign of a symmetric 6-vector so that its matrix has a positive trace."""
    return -v if v[0] + v[3] + v[5] < 0 else v


def scale_transform(L: float) -> np.ndarray:
    """``T = diag(1/L, 1/L, 1)``: pixel units of typical size ``L`` become ~1."""
    return np.diag([1.0 / L, 1.0 / L, 1.0])


def transform_from_intrinsics(K: np.ndarray) -> np.ndarray:
    """Scale-and-shift ``T`` taking ``K``'s principal point to 0 and its mean focal to 1."""
    f = 0.5 * (abs(K[0, 0]) + abs(K[1, 1]))
    return np.array([[1.0 / f, 0.0, -K[0, 2] / f], [0.0, 1.0 / f, -K[1, 2] / f],
                     [0.0, 0.0, 1.0]])


def pixel_scale_from_fundamentals(Fs: np.ndarray) -> float:
    """Rough pixel scale ``L`` of pixel fundamental matrices (no image size given).

    For ``F = K^-T E K^-1`` with focal length and principal point of size ``L`` pixels the
    upper-left 2x2 block of F is ~``1/L^2`` of its norm, so ``L ~ sqrt(|F| / |F[:2, :2]|)``
    (median over the matrices, 1 when undefined). Only used to precondition.
    """
    vals = []
    for F in Fs:
        top = np.linalg.norm(F[:2, :2])
        if top > 0:
            vals.append(np.sqrt(np.linalg.norm(F) / top))
    return float(np.median(vals)) if vals else 1.0


def pixel_scale_from_homographies(Hs: np.ndarray) -> float:
    """Rough pixel scale ``L`` of pixel homographies ``K R K^-1``: the translation-like
    entries ``H[:2, 2]`` are ~``L`` and the perspective entries ``H[2, :2]`` ~``1/L`` (in units
    of ``H[2, 2]``), so ``L ~ sqrt(|H[:2, 2]| / |H[2, :2]|)``; median, 1 when undefined."""
    vals = []
    for H in Hs:
        a = np.linalg.norm(H[:2, 2])
        b = np.linalg.norm(H[2, :2])
        if a > 0 and b > 0:
            vals.append(np.sqrt(a / b))
    return float(np.median(vals)) if vals else 1.0


def transform_fundamental(F: np.ndarray, T: np.ndarray) -> np.ndarray:
    """``F' = T^-T F T^-1`` (the same ``T`` in both images), unit Frobenius norm."""
    Ti = np.linalg.inv(T)
    Fp = Ti.T @ F @ Ti
    return Fp / np.linalg.norm(Fp)


def intrinsics_from_preconditioned(w: np.ndarray, T: np.ndarray) -> np.ndarray | None:
    """``K = T^-1 K'`` with ``K' K'^T = w`` (upper Cholesky), or None if ``w`` is not PD."""
    if not is_positive_definite(w):
        return None
    Kp = intrinsics_from_diac(w)
    K = np.linalg.solve(T, Kp)
    return K / K[2, 2]
