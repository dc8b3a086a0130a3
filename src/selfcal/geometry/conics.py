"""Symmetric 3x3 matrices (conics, the IAC and the DIAC) as 6-vectors, and the linear maps on
them that calibration equations are made of.

The 6-vector of a symmetric ``w`` is its upper triangle in row-major order,
``(w11, w12, w13, w22, w23, w33)``.
"""

from __future__ import annotations

import numpy as np

__all__ = ["SYM_INDEX", "bilinear_row", "congruence_rows", "sym_from_vec", "vec_from_sym"]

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
