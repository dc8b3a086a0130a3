"""The matrix Kruppa equation as linear rows, and the renormalization of F (Ma et al. 2001).

Conventions: ``x2^T F x1 = 0`` with ``F = K^-T [t]x R K^-1`` for ``X2 = R X1 + t``. Ma et al.
write ``F = A^-T T^ R A^-1 = T'^ A R A^-1`` with ``det A = 1`` and the epipole ``T' = A T``
(``F^T T' = 0``, our ``e2``): the same bilinear form, so only the scale differs. The scale
``lambda`` of F is defined by ``F = lambda e^ A R A^-1`` with ``e = T'/||T'||`` and ``A`` the
SL(3) representative ``K / det(K)^(1/3)``. Because the matrix Kruppa equation
``F w F^T = lambda^2 e^ w e^T`` (eq. 10) is homogeneous in ``w``, it holds for *every* positive
multiple ``w = s K K^T`` with the same ``lambda``: the scale of the DIAC never enters, only the
SL(3) normalization of ``A`` fixes what ``lambda`` means (checked numerically in the tests).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from ..geometry import epipoles, hat, kruppa_rows, vec_from_sym
from ..validation import as_fundamental, choice, unit_max

__all__ = ["Renormalization", "kruppa_equations", "kruppa_parts", "nonzero_eigenvalues",
           "renormalize_fundamental"]

_MOTIONS = ("parallel", "perpendicular")
#: An eigenvalue of ``F^T e^`` below this fraction of ``|F^T e^|`` counts as zero.
ZERO_EIGENVALUE_TOL = 1e-12
#: Unit epipoles with ``|e1 x e2|`` below this coincide: the line through both is undefined.
COINCIDENT_EPIPOLES = 1e-12


def kruppa_parts(F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rows ``P, Q`` of :func:`selfcal.geometry.kruppa_rows` for an (unvalidated) F, at F's
    own left epipole."""
    return kruppa_rows(F, epipoles(F)[1])


def kruppa_equations(F: np.ndarray, *, normalized: bool = True, scale: float | None = None
                     ) -> np.ndarray:
    """Linear rows of the matrix Kruppa equation in the 6 entries of ``omega^-1 = K K^T``.

    Every row ``r`` satisfies ``r @ w6 = 0`` at the true calibration, where
    ``w6 = (w11, w12, w13, w22, w23, w33)`` is the upper triangle of ``w = K K^T`` (any
    positive multiple: the equation is homogeneous in ``w``).

    Parameters
    ----------
    F : (3, 3) array
        Fundamental matrix, ``x2^T F x1 = 0``, in the coordinates ``w`` is wanted in (pixels,
        or preconditioned pixels: see the Notes).
    normalized : bool
        True: the normalized equation (eq. 9) ``F_n w F_n^T = e^ w e^T`` with
        ``F_n = F / scale`` (``scale = 1`` when omitted, i.e. F is taken to be normalized
        already). False: the unnormalized equation (eq. 10) ``F w F^T = scale^2 e^ w e^T``,
        which is linear only for a given ``scale``. The two differ by the factor ``scale^2``.
    scale : float, optional
        The scale ``lambda`` of F (see :func:`renormalize_fundamental`); required when
        ``normalized`` is False.

    Returns
    -------
    (3, 6) array
        Rows from the (1,1), (2,2) and (1,2) entries of the equation restricted to the plane
        orthogonal to the unit left epipole ``e`` (eq. 7 with ``xi_i = F^T u_i``,
        ``eta_i = e^T u_i``); the remaining entries vanish identically since ``e^T F = 0``.

    Raises
    ------
    InputError
        For a non-finite or non-3x3 F, a zero or non-finite ``scale``,
        ``normalized=False`` without ``scale``, or rows that float64 cannot represent
        (``scale`` some 1e150 times larger or smaller than F's entries; F itself may have any
        scale: the rows are computed from ``F / max|F|`` and ``scale / max|F|``).

    Notes
    -----
    In the general case the rows have rank 3 (eq. 9) and Theorem 3: rank 2 when the rotation
    axis is parallel or perpendicular to the translation; rank 0 for a rotation by pi about
    the translation (Comment 2). Pixel coordinates make the 6-vector badly scaled (entries
    from 1 to ~1e6); stack rows from preconditioned ``F' = T^-T F T^-1`` and map back with
    ``K = T^-1 K'`` (as :func:`calibrate_kruppa` does).

    References
    ----------
    Y. Ma, R. Vidal, J. Kosecka, S. Sastry, "Camera self-calibration: renormalization and
    degeneracy resolution for Kruppa's equations", 2001, eqs. (7), (9), (10).

    Examples
    --------
    >>> import numpy as np
    >>> from selfcal.simulation import ma_protocol
    >>> from selfcal import kruppa_equations, renormalize_fundamental
    >>> trial = ma_protocol("XX-YY-ZZ", 20.0, rng=0)
    >>> F = trial.exact_fundamentals()[0]
    >>> lam = renormalize_fundamental(F, "parallel").scales[0]
    >>> w = trial.K @ trial.K.T
    >>> rows = kruppa_equations(F, scale=lam)
    >>> bool(np.abs(rows @ w[np.triu_indices(3)]).max() < 1e-9 * np.abs(rows).max() * w.max())
    True
    """
    F = as_fundamental(F)
    if scale is None:
        if not normalized:
            raise InputError("scale: the unnormalized equation (eq. 10) is linear only for a "
                             "given lambda; pass scale= (see renormalize_fundamental)")
        lam = 1.0
    else:
        if isinstance(scale, (bool, np.bool_, complex, np.complexfloating, str)):
            raise InputError(f"scale: expected a finite non-zero number, got {scale!r}")
        try:
            lam = float(scale)
        except (TypeError, ValueError):
            raise InputError(f"scale: expected a finite non-zero number, got {scale!r}"
                             ) from None
        if not np.isfinite(lam) or lam == 0:
            raise InputError(f"scale: expected a finite non-zero number, got {scale!r}")
    top = float(np.abs(F).max())
    P, Q = kruppa_parts(F / top)  # P scales with |F|^2: use F / top and lambda / top
    with np.errstate(over="ignore", under="ignore", invalid="ignore", divide="ignore"):
        ratio2 = np.float64(lam / top) ** 2
        rows = P / ratio2 - Q if normalized else np.float64(top) ** 2 * (P - ratio2 * Q)
    if not np.all(np.isfinite(rows)):
        raise InputError(f"scale: lambda = {lam:.3g} for an F whose largest entry is "
                         f"{top:.3g}: the rows of eq. {9 if normalized else 10} are not "
                         "representable in float64 (lambda ~ |F| for a fundamental matrix)")
    return rows


@dataclass(frozen=True)
class Renormalization:
    """Candidate scales ``lambda`` of one F (Ma et al. Theorem 2).

    Attributes
    ----------
    motion : {"parallel", "perpendicular"}
        The motion class the scales assume.
    scales : tuple of float
        Candidate ``lambda`` (one for parallel; the two non-zero eigenvalues of
        ``F^T e^`` for perpendicular, larger magnitude first). Only ``lambda^2`` matters.
    imag : tuple of float
        Imaginary parts of the eigenvalues (0 for the parallel case, and for real
        eigenvalues); when non-zero (noise) ``scales`` holds the modulus (signed by the real part).
    epipole : (3,) array
        The unit left epipole ``e`` (``F^T e = 0``) used.
    horizon_residuals : tuple of float
        For each candidate ``mu``: ``|(M - mu I) y| / |M|`` with ``M = F^T e^`` and ``y`` the
        unit line ``e1 x e2`` through both epipoles. In a perpendicular motion the true
        ``lambda``'s eigenvector is that line (the image of the plane orthogonal to the
        rotation axis), so its residual is 0; NaN when the epipoles coincide.
    """

    motion: str
    scales: tuple[float, ...]
    imag: tuple[float, ...]
    epipole: np.ndarray
    horizon_residuals: tuple[float, ...] = field(default=())

    def normalized(self, F: np.ndarray) -> list[np.ndarray]:
        """``F / lambda`` for every candidate."""
        return [np.asarray(F, dtype=np.float64) / s for s in self.scales]


def nonzero_eigenvalues(M: np.ndarray) -> tuple[complex, complex]:
    """The two eigenvalues of a 3x3 ``M`` with a known zero eigenvalue (``M e = 0``).

    From the characteristic polynomial ``mu (mu^2 - tr(M) mu + c2)`` with ``c2`` the sum of
    the principal 2x2 minors; larger magnitude first.
    """
    tr = float(np.trace(M))
    c2 = 0.5 * (tr**2 - float(np.trace(M @ M)))
    disc = tr**2 - 4.0 * c2
    if disc >= 0:
        r = np.sqrt(disc)
        # stable roots: avoid cancellation in tr - r
        q = 0.5 * (tr + np.copysign(r, tr)) if tr != 0 else 0.5 * r
        a = q
        b = c2 / q if q != 0 else -q
        mus = sorted([complex(a), complex(b)], key=lambda z: -abs(z))
        return mus[0], mus[1]
    im = 0.5 * np.sqrt(-disc)
    return complex(0.5 * tr, im), complex(0.5 * tr, -im)


def _scale_of(mu: complex) -> float:
    """A real scale from an eigenvalue: a complex pair (noise, or motion far from the
    perpendicular case) contributes its modulus with the sign of its real part, as the paper
    reads Figure 10 ("numerically their norm is very close to the norm of F^T T'^ F")."""
    return float(np.copysign(abs(mu), mu.real)) if mu.imag else float(mu.real)


def renormalize_fundamental(F: np.ndarray, motion: str = "parallel") -> Renormalization:
    """Candidate scales ``lambda`` of F for the special motions (Ma et al. Theorem 2).

    Dividing F by the right ``lambda`` turns the nonlinear Kruppa equation (eq. 10) into the
    linear normalized one (eq. 9) when the rotation axis is parallel or perpendicular to
    the translation (Theorem 1: no other positive-definite solution exists there).

    Parameters
    ----------
    F : (3, 3) array
        Fundamental matrix, ``x2^T F x1 = 0``, any scale and sign.
    motion : {"parallel", "perpendicular"}
        ``"parallel"``: ``lambda^2 = ||F^T e^ F||`` (spectral norm; it equals
        ``lambda^2 ||A R^T T||``, which is ``lambda^2`` exactly when ``R^T T = T``).
        ``"perpendicular"``: ``lambda`` is one of the two non-zero eigenvalues of
        ``F^T e^``; which one is not known a priori (Comment 3), both are returned. Under
        noise (or far from the perpendicular case) they may be complex: the modulus,
        signed by the real part, is returned and the imaginary part reported. The modulus
        is what makes the two algorithms agree for phi <= 50 degrees in Figure 10. An
        eigenvalue that is zero (no scale: a degenerate F) is not a candidate, so
        ``scales`` may hold one or none.

    Returns
    -------
    Renormalization
        ``scales`` (the candidates), ``imag``, the epipole used and, for the perpendicular
        case, how well each candidate's eigenvector matches the line through both epipoles.

    Raises
    ------
    InputError
        For a non-finite or non-3x3 F, or an unknown ``motion``.

    Notes
    -----
    ``lambda`` is relative to the SL(3) representative ``A = K / det(K)^(1/3)``:
    ``F = lambda e^ A R A^-1`` (module docstring). It changes with a change of pixel
    coordinates, so compute it in the coordinates the equations are solved in. In the
    perpendicular case the eigenvector of the true ``lambda`` is ``A^-T u`` (``u`` the
    rotation axis), which passes through both epipoles; the other eigenvalue equals
    ``lambda (2 cos(theta) - T^T R^T A^T A T)`` for ``||A T|| = 1`` (``lambda cos(theta)``
    when ``A`` is a rotation), hence the near-equal pair the paper reports.

    References
    ----------
    Ma et al. 2001, Theorem 2 and Comment 3.

    Examples
    --------
    >>> from selfcal.simulation import ma_protocol
    >>> from selfcal import renormalize_fundamental
    >>> F = ma_protocol("XY-YZ-ZX", 30.0, rng=1).exact_fundamentals()[0]
    >>> len(renormalize_fundamental(F, "perpendicular").scales)
    2
    """
    F = as_fundamental(F)
    motion = choice(motion, "motion", _MOTIONS)
    # lambda scales with F: compute it for F / max|F| (no overflow or underflow in the
    # products) and scale back
    top = float(np.abs(F).max())
    F = F / top
    e = epipoles(F)[1]
    E = hat(e)
    if motion == "parallel":
        lam = top * float(np.sqrt(np.linalg.norm(F.T @ E @ F, 2)))
        if lam == 0:  # F^T e^ F = 0: no scale
            return Renormalization("parallel", (), (), e, ())
        return Renormalization("parallel", (lam,), (0.0,), e, ())
    M = F.T @ E
    # a zero eigenvalue is no scale (F / 0): only the non-zero ones are candidates
    mus = tuple(top * m for m in nonzero_eigenvalues(M)
                if abs(m) > ZERO_EIGENVALUE_TOL * np.linalg.norm(M))
    e1 = epipoles(F)[0]
    y = np.cross(e1, e)
    ny = np.linalg.norm(y)
    nM = np.linalg.norm(M)
    if ny < COINCIDENT_EPIPOLES or nM == 0:
        horizon = (float("nan"),) * len(mus)
    else:
        y /= ny
        My = M @ y
        horizon = tuple(float(np.linalg.norm(My - mu.real / top * y) / nM) for mu in mus)
    return Renormalization("perpendicular", tuple(_scale_of(m) for m in mus),
                           tuple(float(m.imag) for m in mus), e, horizon)


def kruppa_residuals(F: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Scale-free residuals of the unnormalized equation (eq. 8/10) for one F and a DIAC.

    ``a / |a| - b / |b|`` with ``a``, ``b`` the (1,1), (2,2), sqrt(2) (1,2) entries of
    ``U^T F w F^T U`` and ``U^T e^ w e^T U``: zero exactly when the two are proportional,
    whatever ``lambda`` (both are positive semi-definite for a PD ``w``, so no sign flip).
    """
    P, Q = kruppa_parts(unit_max(np.asarray(F, dtype=np.float64)))
    v = vec_from_sym(w)
    weight = np.array([1.0, 1.0, np.sqrt(2.0)])
    a = (P @ v) * weight
    b = (Q @ v) * weight
    return a / np.linalg.norm(a) - b / np.linalg.norm(b)
