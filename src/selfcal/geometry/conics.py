"""Symmetric 3x3 matrices (conics, the IAC and the DIAC) as 6-vectors, and the linear maps on
them that calibration equations are made of.

The 6-vector of a symmetric ``w`` is its upper triangle in row-major order,
``(w11, w12, w13, w22, w23, w33)``; every linear row here acts on that vector.
"""

from __future__ import annotations

import numpy as np

from .rotation import hat

__all__ = ["SYM_INDEX", "bilinear_row", "congruence_rows", "kruppa_rows", "null_vector",
           "positive_trace", "sym_from_vec", "vec_from_sym"]

#: Index pairs of the 6-vector of a symmetric matrix.
SYM_INDEX = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))
_ROWS = np.array([i for i, _ in SYM_INDEX])
_COLS = np.array([j for _, j in SYM_INDEX])


def vec_from_sym(S: np.ndarray) -> np.ndarray:
    """``(S11, S12, S13, S22, S23, S33)`` of a symmetric matrix (its symmetric part)."""
    S = 0.5 * (S + S.T)
    return S[_ROWS, _COLS].copy()


def sym_from_vec(v: np.ndarray) -> np.ndarray:
    """The symmetric 3x3 matrix of a 6-vector (inverse of :func:`vec_from_sym`)."""
    S = np.zeros((3, 3))
    S[_ROWS, _COLS] = v
    S[_COLS, _ROWS] = v
    return S


def bilinear_row(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Row ``r`` with ``r @ vec_from_sym(w) == x^T w y`` for every symmetric ``w``.

    Works on stacks: ``x, y`` of shape (..., 3) give rows of shape (..., 6).
    """
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    diag = _ROWS == _COLS
    out = x[..., _ROWS] * y[..., _COLS]
    out = out + np.where(diag, 0.0, x[..., _COLS] * y[..., _ROWS])
    return out


def congruence_rows(G: np.ndarray) -> np.ndarray:
    """6x6 matrix ``L`` with ``vec(G w G^T) = L vec(w)`` for symmetric ``w``."""
    return bilinear_row(G[_ROWS], G[_COLS])


def null_vector(M: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Right singular vector of the smallest singular value of ``M``, and all its singular
    values (padded with exact zeros when ``M`` has fewer rows than columns)."""
    _, s, Vt = np.linalg.svd(M)
    if M.shape[0] < M.shape[1]:
        s = np.concatenate([s, np.zeros(M.shape[1] - M.shape[0])])
    return Vt[-1], s


def positive_trace(v: np.ndarray) -> np.ndarray:
    """Flip the sign of a symmetric 6-vector so that its matrix has a positive trace (a
    null vector is defined up to sign; a DIAC has a positive trace)."""
    return -v if v[0] + v[3] + v[5] < 0 else v


def kruppa_rows(F: np.ndarray, e: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The two halves of the matrix Kruppa equation as linear rows on a symmetric ``w``.

    Rows ``P, Q`` (3, 6) with ``P vec(w) = U^T F w F^T U`` and ``Q vec(w) = U^T e^ w e^T U``
    as the (1,1), (2,2) and (1,2) entries, where ``U = (u1, u2)`` is an orthonormal basis of
    the plane orthogonal to the unit left epipole ``e`` (``F^T e = 0``). This is Ma et al.
    2001, eq. (7) with ``xi_i = F^T u_i`` and ``eta_i = e^T u_i``; the other entries vanish
    identically because ``e^T F = 0``. The Kruppa equation ``F w F^T = lambda^2 e^ w e^T``
    (eq. 10) reads ``P w = lambda^2 Q w``.

    Parameters
    ----------
    F : (3, 3) array
        Fundamental matrix ``x2^T F x1 = 0`` (unvalidated; any scale, ``P`` scales with
        ``|F|^2``).
    e : (3,) array
        Unit left epipole (:func:`selfcal.geometry.epipoles`, second element).
    """
    U = np.linalg.svd(np.asarray(e, dtype=np.float64)[None, :])[2][1:]  # orthonormal to e
    xi = U @ F  # rows xi_i^T = u_i^T F
    eta = U @ hat(e)  # rows eta_i^T = u_i^T e^
    pairs = ((0, 0), (1, 1), (0, 1))
    P = np.array([bilinear_row(xi[i], xi[j]) for i, j in pairs])
    Q = np.array([bilinear_row(eta[i], eta[j]) for i, j in pairs])
    return P, Q
