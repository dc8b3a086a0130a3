"""Linear solvers for the fundamental matrix: the normalized 8-point and the 7-point algorithm.

Convention: ``x2^T F x1 = 0`` for a pixel ``x1`` in image 1 matching ``x2`` in image 2, points
given as (N, 2) arrays (or (N, 3) homogeneous, which are dehomogenized). Every F returned has
unit Frobenius norm and a deterministic sign: its largest-magnitude entry is positive.

These are the solvers only; :func:`selfcal.fundamental.estimate_fundamental` wraps them with
robust estimation and diagnostics.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..geometry.normalization import homogeneous, normalization_transform
from ..validation import RANK_TOL, as_point_pair, as_vector, choice

__all__ = ["fundamental_7pt", "fundamental_8pt"]

NORMALIZATIONS = ("isotropic", "non-isotropic", "none")
#: A root of the 7-point cubic counts as real when ``|imag| <= IMAG_TOL * max(1, |real|)``:
#: a double real root perturbed by rounding splits into a pair with tiny imaginary parts.
IMAG_TOL = 1e-8


def canonical_scale(M: np.ndarray) -> np.ndarray:
    """``M / ||M||_F`` with the sign that makes its largest-magnitude entry positive."""
    M = M / np.linalg.norm(M)
    return -M if M.flat[int(np.argmax(np.abs(M)))] < 0 else M


def epipolar_design_matrix(x1h: np.ndarray, x2h: np.ndarray) -> np.ndarray:
    """(N, 9) matrix ``A`` with ``A @ F.ravel() == [x2_i^T F x1_i]`` (row-major ``F``)."""
    return (x2h[:, :, None] * x1h[:, None, :]).reshape(len(x1h), 9)


def null_space_svd(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """All 9 singular values (smallest last) and the (9, 9) ``Vt`` of an (M, 9) matrix.

    Rows of zeros are appended when M < 9, so the implicit zero singular values are explicit
    and ``Vt[-1]`` is always a null vector.
    """
    if A.shape[0] < 9:
        A = np.vstack([A, np.zeros((9 - A.shape[0], 9))])
    elif A.shape[0] > 27:
        # the triangular factor has the same singular values and right vectors, and the
        # SVD then never forms the tall (M, 9) left factor: ~1.5x faster, equally stable
        A = np.linalg.qr(A, mode="r")
    _, s, Vt = np.linalg.svd(A, full_matrices=False)
    return s, Vt


def enforce_rank2(F: np.ndarray) -> np.ndarray:
    """Closest rank-2 matrix in the Frobenius norm (Hartley-Zisserman section 11.1.1)."""
    U, s, Vt = np.linalg.svd(F)
    s[2] = 0.0
    return (U * s) @ Vt


def solve_8pt(x1: np.ndarray, x2: np.ndarray, normalization: str,
              weights: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Unvalidated 8-point core: ``(F, singular values of the normalized design matrix)``.

    Raises InputError (naming x1 or x2) when the normalization is undefined for the points.
    """
    T1 = normalization_transform(x1, normalization, "x1")
    T2 = normalization_transform(x2, normalization, "x2")
    A = epipolar_design_matrix(homogeneous(x1) @ T1.T, homogeneous(x2) @ T2.T)
    if weights is not None:
        A = A * np.sqrt(weights)[:, None]  # minimizes sum w_i (x2_i^T F x1_i)^2
    s, Vt = null_space_svd(A)
    Fn = enforce_rank2(Vt[-1].reshape(3, 3))
    # back to pixels: x2n^T Fn x1n = x2^T (T2^T Fn T1) x1
    return canonical_scale(T2.T @ Fn @ T1), s


def _check_weights(weights: object, n: int) -> np.ndarray:
    w = as_vector(weights, "weights", n)
    if np.any(w < 0):
        raise InputError(f"weights: expected non-negative values, got minimum {w.min():g}")
    positive = int(np.count_nonzero(w))
    if positive < 8:
        raise InputError(f"weights: expected at least 8 positive weights, got {positive}")
    return w


def fundamental_8pt(x1: np.ndarray, x2: np.ndarray, normalization: str = "isotropic",
                    weights: np.ndarray | None = None) -> np.ndarray:
    """Fundamental matrix by the normalized 8-point algorithm (least squares for N > 8).

    Solves ``x2_i^T F x1_i = 0`` for all correspondences in the least-squares sense
    (minimizing the algebraic error subject to ``||F|| = 1``) after a normalizing similarity
    (or affinity) of each image, then enforces rank 2 by zeroing the smallest singular value.
    Use it on outlier-free matches; for raw matches use :func:`estimate_fundamental`.

    Parameters
    ----------
    x1, x2 : (N, 2) array_like, N >= 8
        Matching pixel coordinates in image 1 and image 2 ((N, 3) homogeneous is accepted).
    normalization : {"isotropic", "non-isotropic", "none"}
        Coordinate normalization of each image before solving (see
        :func:`selfcal.geometry.normalization_transform`): ``"isotropic"`` (Hartley's default:
        centroid at the origin, mean distance sqrt(2)), ``"non-isotropic"`` (principal axes
        scaled to unit variance), or ``"none"`` (raw pixels: badly conditioned, for
        comparison only).
    weights : (N,) array_like, optional
        Non-negative weights ``w_i``; the solver then minimizes ``sum w_i (x2_i^T F x1_i)^2``
        in normalized coordinates. At least 8 must be positive. The normalization still uses
        every point.

    Returns
    -------
    F : (3, 3) ndarray
        Rank 2, unit Frobenius norm, largest-magnitude entry positive.

    Raises
    ------
    InputError
        Fewer than 8 points, shape mismatch, NaN or inf, unknown normalization, bad weights,
        or all points of one image coincide (collinear for ``"non-isotropic"``), where no
        normalization exists.

    Notes
    -----
    The exact solution is unique only if the design matrix has rank 8. It is rank deficient
    when the scene points and both camera centres lie on a ruled quadric, in particular for
    a planar scene or a pure rotation (Hartley-Zisserman section 11.9); the function then
    returns *a* solution, and :func:`estimate_fundamental` reports the degeneracy.
    Normalization makes the result invariant to similarity transforms of the pixel
    coordinates, and swapping the images yields exactly ``F.T``.

    References
    ----------
    .. [1] R. I. Hartley, "In defense of the eight-point algorithm", IEEE TPAMI 19(6), 1997.
    .. [2] R. Hartley, A. Zisserman, "Multiple View Geometry in Computer Vision", 2nd ed.,
       Cambridge University Press, 2004, Algorithm 11.1.

    Examples
    --------
    >>> import numpy as np
    >>> from selfcal.fundamental import fundamental_8pt
    >>> rng = np.random.default_rng(0)
    >>> X = rng.uniform([-1, -1, 4], [1, 1, 8], (20, 3))          # points in front
    >>> x1 = 500 * X[:, :2] / X[:, 2:] + 320                       # camera at the origin
    >>> X2 = X + [0.5, 0.0, 0.0]                                   # sideways translation
    >>> x2 = 500 * X2[:, :2] / X2[:, 2:] + 320
    >>> F = fundamental_8pt(x1, x2)
    >>> bool(np.abs(np.sum((np.c_[x2, np.ones(20)] @ F) * np.c_[x1, np.ones(20)], 1)).max()
    ...      < 1e-12)
    True
    """
    x1, x2 = as_point_pair(x1, x2, 8)
    choice(normalization, "normalization", NORMALIZATIONS)
    w = None if weights is None else _check_weights(weights, len(x1))
    return solve_8pt(x1, x2, normalization, w)[0]


def _cofactor(M: np.ndarray) -> np.ndarray:
    """Cofactor matrix of a 3x3 matrix (the transposed adjugate), in scalar arithmetic:
    this runs once per RANSAC sample, where numpy's per-call overhead would dominate."""
    a, b, c, d, e, f, g, h, i = M.ravel().tolist()
    return np.array([[e * i - f * h, f * g - d * i, d * h - e * g],
                     [c * h - b * i, a * i - c * g, b * g - a * h],
                     [b * f - c * e, c * d - a * f, a * e - b * d]])


def _polish_root(coeffs: list[float], r: float) -> float:
    """Two Newton steps on the real cubic: roots from eigenvalues lose a few digits."""
    c3, c2, c1, c0 = coeffs
    for _ in range(2):
        p = ((c3 * r + c2) * r + c1) * r + c0
        d = (3.0 * c3 * r + 2.0 * c2) * r + c1
        if d == 0.0:
            break
        step = p / d
        if not np.isfinite(step) or abs(step) > 1e-3 * max(1.0, abs(r)):
            break  # near a double root Newton may run off; keep the eigenvalue
        r -= step
    return r


def seven_point_normalized(x1n: np.ndarray, x2n: np.ndarray) -> list[np.ndarray]:
    """Unvalidated 7-point core on (7, 3) homogeneous (normalized) points.

    The two null vectors ``F1, F2`` of the 7x9 design matrix span the solutions; ``det(l F1 +
    m F2)`` is a homogeneous cubic in ``(l, m)``:
    ``l^3 det F1 + l^2 m tr(adj(F1) F2) + l m^2 tr(adj(F2) F1) + m^3 det F2``. It is solved for
    ``l / m`` or ``m / l``, whichever has the larger leading coefficient, so that no root runs
    off to infinity (the affine form ``a F1 + (1 - a) F2`` cannot reach one member of the
    pencil, ``F1 - F2``). Returns [] when the design matrix has rank < 7 (a degenerate
    sample).
    """
    s, Vt = null_space_svd(epipolar_design_matrix(x1n, x2n))
    if s[6] <= RANK_TOL * s[0]:
        return []
    F1 = Vt[7].reshape(3, 3)
    F2 = Vt[8].reshape(3, 3)
    C1 = _cofactor(F1)
    C2 = _cofactor(F2)
    # det A = A[0] . cofactor(A)[0] (first-row expansion); tr(adj(A) B) = sum(cofactor(A) * B)
    c3 = float(np.sum(F1[0] * C1[0]))
    c2 = float(np.sum(C1 * F2))
    c1 = float(np.sum(C2 * F1))
    c0 = float(np.sum(F2[0] * C2[0]))
    if abs(c3) >= abs(c0):
        coeffs = [c3, c2, c1, c0]  # in t = l / m: F = t F1 + F2

        def combine(t: float) -> np.ndarray:
            return t * F1 + F2
    else:
        coeffs = [c0, c1, c2, c3]  # in t = m / l: F = F1 + t F2

        def combine(t: float) -> np.ndarray:
            return F1 + t * F2
    out = []
    for root in np.roots(coeffs):
        if abs(root.imag) > IMAG_TOL * max(1.0, abs(root.real)):
            continue
        out.append(combine(_polish_root(coeffs, float(root.real))))
    return out


def fundamental_7pt(x1: np.ndarray, x2: np.ndarray) -> list[np.ndarray]:
    """Every fundamental matrix through exactly 7 correspondences (1 or 3 real solutions).

    The minimal solver: seven constraints ``x2_i^T F x1_i = 0`` leave a pencil of matrices,
    and ``det F = 0`` picks the real roots of a cubic. Use it inside a robust estimator or
    when exactly seven matches are known to be correct; with more, use
    :func:`fundamental_8pt`.

    Parameters
    ----------
    x1, x2 : (7, 2) array_like
        Matching pixel coordinates in image 1 and image 2 ((7, 3) homogeneous is accepted).

    Returns
    -------
    list of (3, 3) ndarray
        One candidate per real root of the cubic (1, 2 or 3; a double root may give two
        nearly equal ones), each of rank 2 with unit Frobenius norm and its largest-magnitude
        entry positive. Empty for a degenerate configuration (the design matrix has rank < 7,
        e.g. repeated points, or all points of one image coincide).

    Raises
    ------
    InputError
        Not exactly 7 points, shape mismatch, NaN or inf.

    Notes
    -----
    Solved in isotropically normalized coordinates (Hartley 1997) for conditioning, as the
    homogeneous cubic ``det(l F1 + m F2) = 0`` (equivalent to Hartley-Zisserman's
    ``det(a F1 + (1 - a) F2) = 0``, section 11.1.2, without its root at infinity); roots
    come from the companion matrix (``numpy.roots``) and are polished by Newton steps.
    Degenerate when the 3D points and both centres lie on a ruled quadric (planar scene, pure
    rotation).

    References
    ----------
    .. [1] R. Hartley, A. Zisserman, "Multiple View Geometry in Computer Vision", 2nd ed.,
       2004, section 11.1.2.
    .. [2] R. I. Hartley, "In defense of the eight-point algorithm", IEEE TPAMI 19(6), 1997.

    Examples
    --------
    >>> import numpy as np
    >>> from selfcal.fundamental import fundamental_7pt
    >>> rng = np.random.default_rng(1)
    >>> X = rng.uniform([-1, -1, 4], [1, 1, 8], (7, 3))
    >>> x1 = 500 * X[:, :2] / X[:, 2:] + 320
    >>> X2 = X + [0.5, 0.1, 0.0]
    >>> x2 = 500 * X2[:, :2] / X2[:, 2:] + 320
    >>> len(fundamental_7pt(x1, x2)) in (1, 2, 3)
    True
    """
    x1, x2 = as_point_pair(x1, x2, 7)
    if len(x1) != 7:
        raise InputError(f"x1, x2: expected exactly 7 points, got {len(x1)}")
    try:
        T1 = normalization_transform(x1, "isotropic")
        T2 = normalization_transform(x2, "isotropic")
    except InputError:  # all points of one image coincide: a degenerate configuration
        return []
    Fns = seven_point_normalized(homogeneous(x1) @ T1.T, homogeneous(x2) @ T2.T)
    return [canonical_scale(T2.T @ Fn @ T1) for Fn in Fns]
