"""Bougnoux's closed-form focal lengths (1998), the reference two-focal method.

Derived here from the Kruppa equations ``F w1* F^T ~ [e2]x w2* [e2]x^T`` (``w* = K K^T``
the dual image of the absolute conic, ``F e1 = 0``, ``F^T e2 = 0``) with the principal
points at the origin, so ``w_k* = f_k^2 I~ + i3 i3^T``, ``I~ = diag(1, 1, 0)``. Contracting
both sides with ``i3`` on the left and ``g = i3 x e2`` on the right kills the right-hand side
(``[e2]x^T i3 = -e2 x i3`` is orthogonal to ``[e2]x^T g`` in the image plane, and its third
component is zero), leaving one equation in ``f1`` alone::

    f1^2 = - F33 (g . f3) / (r3^T I~ F^T g),        g = i3 x e2
    f2^2 = - F33 (h . r3) / (f3^T I~ F h),          h = i3 x e1

(``f3`` the third column, ``r3`` the third row of F; the second line is the first applied to
``F^T``, which swaps the cameras). Both carry the factor ``F33``: on Newsam's class (i)
(``F33 = 0``, coplanar optical axes) they give ``0`` or ``0 / 0``, and on class (ii) the
denominators vanish too; that is why, as a plain formula, it returns 0 or NaN without saying
why. Here it runs behind the same conditioning and the same degeneracy classification as
:mod:`selfcal.focal.newsam`, so those configurations get a status instead.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ._backend import Backend
from ._svd import Decomposition
from .conditioning import prepare_array

__all__ = ["bougnoux_closed_form", "bougnoux_focal_squared"]


def bougnoux_closed_form(xp: Backend, A: tuple, dec: Decomposition) -> tuple[Any, Any]:
    """``(f1^2, f2^2)`` of a conditioned F (principal points at the origin), see above.

    The epipoles are the singular vectors of the smallest singular value: ``e2 = u3`` and
    ``e1 ~ cof(F)^T u3 = v3`` (exact also for a rank-3 F).
    """
    a11, a12, a13, a21, a22, a23, a31, a32, a33 = A
    nx, ny, nz = dec.n
    # g = i3 x e2 = (-e2y, e2x, 0)
    g1, g2 = -ny, nx
    t1 = g1 * a11 + g2 * a21
    t2 = g1 * a12 + g2 * a22
    f1sq = -xp.div(a33 * (g1 * a13 + g2 * a23), a31 * t1 + a32 * t2)
    # e1 = cof(F)^T u3 (unnormalized: the formula is homogeneous in e1); only its x, y enter.
    # cof(F) column j = (column j+1) x (column j+2)
    e1x = (nx * (a22 * a33 - a32 * a23) + ny * (a32 * a13 - a12 * a33)
           + nz * (a12 * a23 - a22 * a13))
    e1y = (nx * (a23 * a31 - a33 * a21) + ny * (a33 * a11 - a13 * a31)
           + nz * (a13 * a21 - a23 * a11))
    h1, h2 = -e1y, e1x
    p1 = h1 * a11 + h2 * a12
    p2 = h1 * a21 + h2 * a22
    f2sq = -xp.div(a33 * (h1 * a31 + h2 * a32), a13 * p1 + a23 * p2)
    return f1sq, f2sq


def bougnoux_focal_squared(F: np.ndarray) -> tuple[Any, Any]:
    """``(f1^2, f2^2)`` by Bougnoux's formula for a plain ``(3, 3)`` or ``(N, 3, 3)`` array.

    Parameters
    ----------
    F : (3, 3) or (N, 3, 3) ndarray
        Fundamental matrices in centred coordinates (principal points at the origin), any
        pixel unit ``u``. Not validated.

    Returns
    -------
    f1_squared, f2_squared : float or (N,) ndarray
        In ``u^2``; 0, NaN or negative on the degenerate classes and under noise, without a
        reason: :func:`selfcal.focal_lengths_from_fundamental` with ``method="bougnoux"``
        gives a status.
    """
    xp, c = prepare_array(F)
    with np.errstate(all="ignore"):
        return bougnoux_closed_form(xp, c.A, c.dec)
