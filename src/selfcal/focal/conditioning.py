"""Conditioning of one F or a chunk of them, and the closed-form SVD pieces every method
starts from.

``F_s = D T2^T F T1 D / k``: the principal points moved to the origin (``x = T x_c``), pixels
divided by the conditioning scale ``s`` (``D = diag(s, s, 1)``) so that the focal lengths
are of order 1, and ``k = ||f3||`` of the result (Newsam et al.'s conditioning, end of their
section 3). Entries travel as nine values in row-major order: numpy arrays over a chunk
(elementwise) or Python floats (one F), through a :class:`~selfcal.focal._backend.Backend`.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from . import _svd
from ._backend import NUMPY, SCALAR, Backend

__all__ = ["Conditioned", "condition", "prepare", "prepare_array", "prepare_exact", "rank_residual",
           "singular_values"]


class Conditioned(NamedTuple):
    """A conditioned F with its SVD pieces.

    ``A`` the nine entries, ``dec`` the decomposition with the exact u3, ``flat``:
    ``||f3|| = 0`` after the shift (F is zero, or the epipole of image 1 is at its principal
    point), ``k2`` = ``||f3||^2`` before the division.
    """

    A: tuple
    dec: _svd.Decomposition
    flat: Any
    k2: Any


def condition(xp: Backend, F9: Any, p1x: Any, p1y: Any, p2x: Any, p2y: Any, s: Any
              ) -> tuple[tuple, Any]:
    """The nine entries of ``F_s`` and ``k^2`` (module docstring)."""
    a11, a12, a13, a21, a22, a23, a31, a32, a33 = F9
    # in place where a temporary is this function's own (the entries are the caller's)
    t13 = a11 * p1x
    t13 += a12 * p1y
    t13 += a13
    t23 = a21 * p1x
    t23 += a22 * p1y
    t23 += a23
    t33 = a31 * p1x
    t33 += a32 * p1y
    t33 += a33
    a31 = a31 + p2x * a11 + p2y * a21
    a32 = a32 + p2x * a12 + p2y * a22
    a13, a23, a33 = t13, t23, t33
    a33 += p2x * a13 + p2y * a23
    a13 *= s
    a23 *= s
    k2 = a13 * a13
    k2 += a23 * a23
    k2 += a33 * a33
    inv = xp.div(1.0, xp.sqrt(k2))
    si = s * inv
    ss = s * si
    a13 *= inv
    a23 *= inv
    a33 *= inv
    return (a11 * ss, a12 * ss, a13, a21 * ss, a22 * ss, a23, a31 * si, a32 * si, a33), k2


def prepare(xp: Backend, F9: Any, p1x: Any, p1y: Any, p2x: Any, p2y: Any, s: Any
            ) -> Conditioned:
    """Conditioned entries and their decomposition; u3 is the adj(S) column, exact where
    :func:`selfcal.focal._svd.needs_exact_u3` is False (else see :func:`prepare_exact`)."""
    A, k2 = condition(xp, (F9[0], F9[1], F9[2], F9[3], F9[4], F9[5], F9[6], F9[7], F9[8]),
                      p1x, p1y, p2x, p2y, s)
    flat = xp.logical_not(k2 > 0.0)
    return Conditioned(A, _svd.decompose(xp, A), flat, k2)


def prepare_exact(xp: Backend, F9: Any, p1x: Any, p1y: Any, p2x: Any, p2y: Any, s: Any
                  ) -> Conditioned:
    """:func:`prepare` with the exact u3 everywhere (power steps or LAPACK where needed)."""
    c = prepare(xp, F9, p1x, p1y, p2x, p2y, s)
    dec = _svd.exact_u3(xp, c.A, c.dec, c.flat)
    return c if dec is c.dec else c._replace(dec=dec)


def prepare_array(F: np.ndarray) -> tuple[Backend, Conditioned]:
    """:func:`prepare_exact` for a plain ``(3, 3)`` or ``(N, 3, 3)`` array of F's in centred
    coordinates (principal points at the origin, any pixel unit; no validation): the back
    end (floats for one F) and the conditioned F. For the kernels' array entry points."""
    F = np.asarray(F, dtype=np.float64)
    if F.shape == (3, 3):
        return SCALAR, prepare_exact(SCALAR, F.ravel().tolist(), 0.0, 0.0, 0.0, 0.0, 1.0)
    if F.ndim != 3 or F.shape[1:] != (3, 3):
        raise ValueError(f"expected an array of shape (3, 3) or (N, 3, 3), got {F.shape}")
    F9 = np.ascontiguousarray(F.reshape(-1, 9).T)
    return NUMPY, prepare_exact(NUMPY, F9, 0.0, 0.0, 0.0, 0.0, 1.0)


def rank_residual(xp: Backend, dec: _svd.Decomposition, T: Any) -> Any:
    """Distance of the conditioned F from rank 2: ``s3 sqrt(s1^2 + s2^2) / (s1 s2)``, which
    is ``s3 / s2`` within a factor sqrt(2) (0 for an exact rank-2 F); ``T = s1^2 + s2^2``."""
    return xp.sqrt(xp.div(dec.lam3 * T, dec.c2 - dec.lam3 * T))


def singular_values(xp: Backend, dec: _svd.Decomposition, T: Any) -> tuple[Any, Any, Any]:
    """s1 >= s2 >= s3 of the conditioned F from its invariants (exact for the exact u3)."""
    # tr adj(S) = s1^2 s2^2 + (s1^2 + s2^2) s3^2 and s3^2 = n^T S n
    p = dec.c2 - dec.lam3 * T
    c = xp.sqrt(xp.maximum(T * T - 4.0 * p, 0.0))
    s1sq = 0.5 * (T + c)
    return xp.sqrt(s1sq), xp.sqrt(xp.div(p, s1sq)), xp.sqrt(dec.lam3)
