"""Geometric error measures of a fundamental matrix on correspondences, in pixels.

Convention: ``x2^T F x1 = 0``; points as (N, 2) pixel arrays. Both functions are vectorized
over the N correspondences, scale-invariant in F, and never return NaN: a correspondence whose
epipolar line is undefined (the point is at the epipole) gets 0 when it satisfies the
constraint exactly and ``inf`` otherwise.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..geometry.normalization import homogeneous
from ..validation import as_matrix, as_point_pair, unit_max

__all__ = ["sampson_error", "symmetric_epipolar_error"]


def _safe_ratio(num: np.ndarray, den: np.ndarray) -> np.ndarray:
    """``|num| / den`` with 0/0 -> 0 and x/0 -> inf (no NaN, no warnings)."""
    num = np.abs(num)
    out = np.where(num == 0.0, 0.0, np.inf)
    np.divide(num, den, out=out, where=den > 0.0)
    return out


def epipolar_terms(F: np.ndarray, x1: np.ndarray, x2: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unvalidated: algebraic residuals ``x2^T F x1`` and the lines ``F x1``, ``F^T x2``."""
    x1h = homogeneous(x1)
    x2h = homogeneous(x2)
    l2 = x1h @ F.T  # epipolar lines in image 2
    l1 = x2h @ F  # epipolar lines in image 1
    return np.einsum("ij,ij->i", x2h, l2), l1, l2


def sampson_distances(F: np.ndarray, x1: np.ndarray, x2: np.ndarray) -> np.ndarray:
    """Unvalidated core of :func:`sampson_error`."""
    r, l1, l2 = epipolar_terms(F, x1, x2)
    den = l2[:, 0] ** 2 + l2[:, 1] ** 2 + l1[:, 0] ** 2 + l1[:, 1] ** 2
    return _safe_ratio(r, np.sqrt(den))


def _nonzero(F: object) -> np.ndarray:
    A = as_matrix(F, "F")
    if not A.any():
        raise InputError("F: expected a non-zero matrix, got zeros (every match would look "
                         "exact)")
    return unit_max(A)  # both measures are scale-free in F: no overflow for any scale


def sampson_error(F: np.ndarray, x1: np.ndarray, x2: np.ndarray) -> np.ndarray:
    """Sampson distance of each correspondence to F: first-order geometric error, in pixels.

    The distance in R^4 from ``(x1, x2)`` to the nearest pair that satisfies the epipolar
    constraint exactly, to first order (Hartley-Zisserman eq. 11.9):
    ``|x2^T F x1| / sqrt((F x1)_1^2 + (F x1)_2^2 + (F^T x2)_1^2 + (F^T x2)_2^2)``.
    This is the *square root* of the Sampson error as written in Hartley-Zisserman, so it
    is a distance in pixels that can be compared with an inlier threshold directly. Under
    Gaussian pixel noise of standard deviation sigma on every coordinate it is close to the
    absolute value of an N(0, sigma^2) variable.

    Parameters
    ----------
    F : (3, 3) array_like
        Fundamental matrix with ``x2^T F x1 = 0`` (any scale).
    x1, x2 : (N, 2) array_like
        Matching pixel coordinates in image 1 and image 2 ((N, 3) homogeneous is accepted).

    Returns
    -------
    (N,) ndarray
        Non-negative distances in pixels; 0 for exact correspondences.

    Raises
    ------
    InputError
        Wrong shapes, mismatched lengths, no points, NaN or inf, or the zero matrix (every
        match would look exact). Any other 3x3 matrix is measured as given, so that
        candidate or rank-3 estimates can be scored too.

    See Also
    --------
    symmetric_epipolar_error : distances to the epipolar lines in both images.

    References
    ----------
    .. [1] P. D. Sampson, "Fitting conic sections to very scattered data", CGIP 18, 1982.
    .. [2] R. Hartley, A. Zisserman, "Multiple View Geometry in Computer Vision", 2nd ed.,
       2004, section 11.4.3, eq. (11.9).

    Examples
    --------
    >>> import numpy as np
    >>> from selfcal.fundamental import sampson_error
    >>> F = np.array([[0.0, 0, 0], [0, 0, -1], [0, 1, 0]])  # pure x-translation
    >>> sampson_error(F, [[10.0, 5.0]], [[30.0, 7.0]])       # |y2 - y1| / sqrt(2)
    array([1.41421356])
    """
    F = _nonzero(F)
    x1, x2 = as_point_pair(x1, x2, 1)
    return sampson_distances(F, x1, x2)


def symmetric_epipolar_error(F: np.ndarray, x1: np.ndarray, x2: np.ndarray) -> np.ndarray:
    """Root of the summed squared distances of each point to the other's epipolar line.

    ``sqrt(d(x2, F x1)^2 + d(x1, F^T x2)^2)`` in pixels: the square root of the symmetric
    epipolar distance of Hartley-Zisserman eq. (11.10). It is larger than the Sampson
    distance (about ``2 * sampson_error`` when both images have similar scale), so a
    threshold for one does not transfer to the other.

    Parameters
    ----------
    F : (3, 3) array_like
        Fundamental matrix with ``x2^T F x1 = 0`` (any scale).
    x1, x2 : (N, 2) array_like
        Matching pixel coordinates in image 1 and image 2 ((N, 3) homogeneous is accepted).

    Returns
    -------
    (N,) ndarray
        Non-negative distances in pixels; 0 for exact correspondences.

    Raises
    ------
    InputError
        Wrong shapes, mismatched lengths, no points, NaN or inf, or the zero matrix (every
        match would look exact). Any other 3x3 matrix is measured as given, so that
        candidate or rank-3 estimates can be scored too.

    References
    ----------
    .. [1] R. Hartley, A. Zisserman, "Multiple View Geometry in Computer Vision", 2nd ed.,
       2004, section 11.4.3, eq. (11.10).

    Examples
    --------
    >>> import numpy as np
    >>> from selfcal.fundamental import symmetric_epipolar_error
    >>> F = np.array([[0.0, 0, 0], [0, 0, -1], [0, 1, 0]])  # horizontal epipolar lines
    >>> symmetric_epipolar_error(F, [[10.0, 5.0]], [[30.0, 8.0]])  # sqrt(3^2 + 3^2)
    array([4.24264069])
    """
    F = _nonzero(F)
    x1, x2 = as_point_pair(x1, x2, 1)
    r, l1, l2 = epipolar_terms(F, x1, x2)
    d2 = _safe_ratio(r, np.hypot(l2[:, 0], l2[:, 1]))
    d1 = _safe_ratio(r, np.hypot(l1[:, 0], l1[:, 1]))
    return np.hypot(d1, d2)
