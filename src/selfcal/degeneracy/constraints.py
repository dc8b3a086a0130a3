"""How many independent constraints Kruppa's equations impose: numerical ranks at the true
calibration (Ma et al. Table I, Lemma 2, Corollary 1)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..geometry import (
    congruence_rows,
    epipoles,
    intrinsics_from_diac,
    is_positive_definite,
    kruppa_rows,
    vec_from_sym,
)
from ..validation import (
    as_float_array,
    as_fundamental,
    as_intrinsics,
    as_matrix,
    as_positive,
    choice,
    unit_max,
)

__all__ = ["ConstraintCount", "count_kruppa_constraints", "lyapunov_kernel_dimension"]

#: Default relative singular-value tolerance: a singular value counts when it exceeds
#: ``COUNT_TOL * reference``, the reference being the larger of the largest singular value
#: and the spectral norm of the ``e^ w e^T`` part of the Jacobian (about 1 in the calibrated
#: frame). Exact data gives ~1e-16 for the structural zeros while the genuine singular
#: values shrink like ~0.3 theta for a rotation by theta radians (measured), so rotations
#: down to ~1e-7 rad are counted correctly; noisy F need a tolerance near their noise level.
COUNT_TOL = 1e-8

_WEIGHT = np.array([1.0, 1.0, np.sqrt(2.0)])


@dataclass(frozen=True)
class ConstraintCount:
    """Number of independent constraints on ``omega^-1`` and the spectrum behind it.

    Attributes
    ----------
    count : int
        Numerical rank of the Jacobian (minus one per F for the ``"scale"`` form of the
        unnormalized equations).
    singular_values : ndarray
        Singular values of that Jacobian, largest first.
    tolerance : float
        Relative tolerance used.
    normalized : bool
        Normalized (eq. 9) or unnormalized (eq. 8/10) equations.
    form : str
        ``"linear"`` (normalized), ``"scale"`` or ``"ratio"`` (unnormalized).
    num_fundamentals : int
    residual : float
        Largest relative residual of the normalized equation at the given calibration
        (~1e-15 when the calibration really is the solution; otherwise the count is not a
        count "at the solution").
    """

    count: int
    singular_values: np.ndarray
    tolerance: float
    normalized: bool
    form: str
    num_fundamentals: int
    residual: float

    def __int__(self) -> int:
        return self.count

    def __index__(self) -> int:
        return self.count


def _calibrated(F: np.ndarray, K: np.ndarray) -> np.ndarray:
    E = K.T @ unit_max(F) @ K  # any scale of F: no overflow or underflow
    E = unit_max(E)
    return E / np.linalg.norm(E)


def count_kruppa_constraints(F: np.ndarray, K: np.ndarray | None = None, *,
                             diac: np.ndarray | None = None, normalized: bool = True,
                             form: str = "scale", tol: float = COUNT_TOL) -> ConstraintCount:
    """Count the independent constraints that Kruppa's equations of one F (or a stack of
    Fs) impose on ``omega^-1 = K K^T``, at the true calibration.

    The count is the numerical rank of the Jacobian of the equations with respect to the
    6 entries of ``omega^-1`` (5 degrees of freedom after the scale), evaluated at the
    solution, with the relative singular-value tolerance ``tol``.

    Parameters
    ----------
    F : (3, 3) or (N, 3, 3) array
        Fundamental matrices, ``x2^T F x1 = 0``, pixels; a stack is counted jointly.
    K : (3, 3) array, optional
        The true intrinsics (or give ``diac``).
    diac : (3, 3) array, optional
        The true ``omega^-1`` up to scale, positive definite.
    normalized : bool
        True: the normalized equation (eq. 9) with F divided by its true scale
        ``lambda`` (linear in ``omega^-1``, its Jacobian is :func:`kruppa_equations`). False:
        the unnormalized equation (eq. 8/10), ``lambda`` unknown.
    form : {"scale", "ratio"}
        How the unknown scale is eliminated (unnormalized only). ``"scale"``: the rank of
        the Jacobian of ``F w F^T - gamma^2 e^ w e^T`` in ``(w, gamma^2)`` minus one per F
        (the number of constraints on ``w`` is the codimension of the projection of the
        solution set, ``rank - 1``, because the ``gamma`` column is never zero). ``"ratio"``:
        the rank of the Jacobian in ``w`` of the scale-free residuals
        ``a/|a| - b/|b|`` (eq. 8 as a cross-ratio). Both agree.
    tol : float
        Relative singular-value tolerance (``COUNT_TOL`` by default).

    Returns
    -------
    ConstraintCount
        ``count`` plus the singular values, tolerance and the residual at the calibration.

    Raises
    ------
    InputError
        For bad shapes or values, neither or both of ``K`` and ``diac``, a non-PD ``diac``,
        or an unknown ``form``.

    Notes
    -----
    The computation runs in the calibrated frame ``E = K^T F K``, ``w = I`` (Lemma 3: the
    solutions correspond one-to-one, and the Jacobians are related by invertible
    congruences, so the rank is unchanged and the conditioning is that of the motion).

    Measured (tests/test_degeneracy.py) against the paper's Table I, as
    (unnormalized, normalized): general (2, 3), parallel (2, 2), perpendicular (2, 2). The
    paper's Corollary 1 claims 1 for the unnormalized perpendicular case; its proof drops
    the (u, u) entry ``(1 - gamma^2) u^T Y u = 0`` of the equation, which is identically
    zero only once ``gamma = 1`` is imposed. See docs/kruppa.md.

    References
    ----------
    Ma et al. 2001, Table I, Theorem 3, Corollary 1, Lemma 3.

    Examples
    --------
    >>> from selfcal.simulation import ma_protocol
    >>> from selfcal import count_kruppa_constraints
    >>> trial = ma_protocol("XX-YY-ZZ", 20.0, rng=0)
    >>> F = trial.exact_fundamentals()[0]
    >>> count_kruppa_constraints(F, trial.K).count
    2
    """
    arr = as_float_array(F, "F")
    if arr.ndim not in (2, 3) or arr.size == 0:
        raise InputError(f"F: expected a (3, 3) or (N, 3, 3) array, got shape {arr.shape}")
    Fs = [as_fundamental(arr, "F")] if arr.ndim == 2 else [
        as_fundamental(f, f"F[{i}]") for i, f in enumerate(arr)]
    if (K is None) == (diac is None):
        raise InputError("K, diac: expected exactly one of the true K or omega^-1")
    if diac is not None:
        d = as_matrix(diac, "diac")
        if not is_positive_definite(d):
            raise InputError("diac: expected a positive definite omega^-1")
        K = intrinsics_from_diac(d)
    K = as_intrinsics(K, "K")
    tol = as_positive(tol, "tol")
    form = choice(form, "form", ("scale", "ratio"))
    v = vec_from_sym(np.eye(3))
    blocks, gammas, ratio_rows, refs, ratio_refs, residual = [], [], [], [], [], 0.0
    for Fi in Fs:
        E = _calibrated(Fi, K)
        P, Q = kruppa_rows(E, epipoles(E)[1])
        a, b = P @ v, Q @ v
        lam2 = float(a @ b / (b @ b))
        N = P / lam2 - Q
        residual = max(residual, float(np.linalg.norm(N @ v) / np.linalg.norm(b)))
        blocks.append(N)
        gammas.append(-b)
        aw, bw = a * _WEIGHT, b * _WEIGHT
        na, nb = np.linalg.norm(aw), np.linalg.norm(bw)
        ah, bh = aw / na, bw / nb
        qpart = (np.eye(3) - np.outer(bh, bh)) @ (_WEIGHT[:, None] * Q) / nb
        ratio_rows.append((np.eye(3) - np.outer(ah, ah)) @ (_WEIGHT[:, None] * P) / na - qpart)
        refs.append(Q)
        ratio_refs.append(qpart)
    n = len(Fs)
    # The tolerance is relative to the size of the e^ w e^T part of the same Jacobian (not
    # to its largest singular value, which is itself ~1e-16 when F imposes nothing).
    if normalized:
        J, minus, used = np.vstack(blocks), 0, "linear"
        ref = np.linalg.norm(np.vstack(refs), 2)
    elif form == "scale":
        J = np.zeros((3 * n, 6 + n))
        for i, (N, g) in enumerate(zip(blocks, gammas)):
            J[3 * i:3 * i + 3, :6] = N
            J[3 * i:3 * i + 3, 6 + i] = g
        minus, used = n, "scale"
        ref = np.linalg.norm(np.vstack(refs), 2)
    else:
        J, minus, used = np.vstack(ratio_rows), 0, "ratio"
        ref = np.linalg.norm(np.vstack(ratio_refs), 2)
    s = np.linalg.svd(J, compute_uv=False)
    ref = max(float(ref), float(s[0]) if s.size else 0.0)
    rank = int(np.sum(s > tol * ref)) if ref > 0 else 0
    return ConstraintCount(count=rank - minus, singular_values=s, tolerance=tol,
                           normalized=bool(normalized), form=used, num_fundamentals=n,
                           residual=residual)


def lyapunov_kernel_dimension(R: np.ndarray, A: np.ndarray | None = None, *,
                              tol: float = COUNT_TOL) -> int:
    """Dimension of the symmetric real kernel of ``X -> X - C^T X C``, ``C = A^-T R^T A^T``.

    Ma et al. Lemma 2: 2 for a rotation ``R = exp(u^ theta)`` with ``theta`` not a multiple
    of pi, 4 for ``theta = pi`` (odd multiples), 6 for the identity. The kernel holds the
    symmetric matrices preserved by the rotation group element, e.g. ``omega^-1 = A A^T``.

    Parameters
    ----------
    R : (3, 3) rotation matrix.
    A : (3, 3) calibration matrix, identity by default (any non-singular matrix; the
        dimension does not depend on it).
    tol : relative singular-value tolerance.

    Examples
    --------
    >>> import numpy as np
    >>> from selfcal.geometry import rotation_about
    >>> from selfcal.degeneracy import lyapunov_kernel_dimension
    >>> lyapunov_kernel_dimension(rotation_about([1, 2, 3], 0.5))
    2
    """
    R = as_matrix(R, "R")
    A = np.eye(3) if A is None else as_matrix(A, "A")
    tol = as_positive(tol, "tol")
    C = np.linalg.solve(A.T, R.T @ A.T)
    L = np.eye(6) - congruence_rows(C.T)
    s = np.linalg.svd(L, compute_uv=False)
    scale = max(1.0, float(np.linalg.norm(congruence_rows(C.T), 2)))
    return 6 - int(np.sum(s > tol * scale))
