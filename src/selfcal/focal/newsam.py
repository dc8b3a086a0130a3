"""Newsam, Huynh, Brooks and Pan (1996): two focal lengths from one F by a 3x3 linear system,
its two degeneracy factors, and the quadratic for a shared focal length.

The kernels work on a *conditioned* F (principal points at the origin, pixels divided by the
conditioning scale, ``||f3|| = 1``; :mod:`selfcal.focal.conditioning`) given as its nine
entries in row-major order, numpy arrays (elementwise over a batch) or Python floats, through
a back end ``xp`` (:mod:`selfcal.focal._backend`). :func:`newsam_focal_squared` and
:func:`newsam_shared_focal_squared` run them on a plain ``(3, 3)`` or ``(N, 3, 3)`` array of
centred F's, without validation or classification; the validated entry points with a status
are :func:`selfcal.focal_lengths_from_fundamental` and
:func:`selfcal.shared_focal_from_fundamental`.

Conventions. The paper writes image points ``q = (x, y, -f)`` (``A = diag(1, 1, -1/f)``) and
``m'^T F m = 0`` with F's right factor ``A^-1`` belonging to the unprimed camera. selfcal's
``x2^T F x1 = 0`` with ``F = K2^-T [t]x R K1^-1`` has the same structure: the right factor
belongs to the camera of ``x1``, so the paper's ``f`` is our ``f1`` and ``f'`` our ``f2``. The
sign of ``-f`` never matters because only ``A A^T = I + (f^-2 - 1) i3 i3^T`` (16) and
``A'^-T A'^-1 = I + (f'^2 - 1) i3 i3^T`` (17) enter, i.e. ``f1^2`` and ``f2^2``.

The linear system (26), in any orthonormal basis ``(e1, e2)`` of ``u3^perp``
(the paper uses ``u1, u2``, in which the left-hand side is diagonal)::

    P F F^T P = w1 a a^T + w2 (b b^T + c^2 P) + w3 P,     a = P f3, b = P i3, c = u3 . i3

with ``P = I - u3 u3^T``, ``w1 = -mu = 1 - f1^-2``, ``w2 = lambda nu``, ``w3 = lambda`` (22).
Its traceless part is two equations in ``w1, w2`` whose determinant is, up to sign,
``(a . b) (u3 . (a x b))``: the factors (28) and (29) of ``det C`` (27). Contracting with
``a a_perp^T + a_perp a^T`` and ``b b_perp^T + b_perp b^T`` (``x_perp = u3 x x``) isolates each
unknown (Cramer's rule, basis-free), and the trace gives ``w3``::

    w1 = -(i3^T S b_perp) / D,      w2 = (f3^T S (u3 x f3)) / D,     D = (a . b)(u3 . (f3 x i3))
    2 w3 = (s1^2 + s2^2) - w1 |a|^2 - w2 (1 + c^2)
    f1^2 = 1 / (1 - w1)   (18, 22),      f2^2 = 1 + w2 / w3   (19, 22)

with ``S = F F^T``. This is exactly the solution of the paper's ``C w = s`` (verified against
the literal SVD construction, :func:`newsam_linear_system`, in the tests) without forming the
basis ``u1, u2``.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from ._backend import Backend
from ._svd import Decomposition, PlanePairs, plane_pairs
from .conditioning import prepare_array
from .thresholds import LINEAR_TOL

__all__ = ["Factors", "SharedRoots", "degeneracy_factors", "factors_of_pairs",
           "newsam_focal_squared", "newsam_linear_system", "newsam_shared_focal_squared",
           "quadratic_pieces", "shared_quadratic", "shared_quadratic_terms", "skew_score",
           "solve_shared_quadratic", "translation_score", "translation_scores",
           "two_focal_closed_form"]

_SQRT2 = float(np.sqrt(2.0))


class Factors(NamedTuple):
    """The factors of ``det C`` (27) and their scores (see :func:`degeneracy_factors`)."""

    D28: Any
    D29: Any
    nf3: Any
    T: Any
    class_i: Any
    class_ii: Any


class SharedRoots(NamedTuple):
    """The roots of (39) and the choice among them (see :func:`solve_shared_quadratic`)."""

    mu: Any
    valid: Any
    residual: Any
    derivative: Any
    linear: Any
    mu_lo: Any
    mu_hi: Any
    a: Any
    b: Any
    c: Any


def degeneracy_factors(xp: Backend, A: tuple, dec: Decomposition) -> Factors:
    """The two factors of ``det C`` (27) and their scale-free scores.

    Returns ``D28 = a . b`` (= F33 of the rank-2 F, eq. 31) and ``D29 = u3 . (f3 x i3)``
    (= +-(29), eq. 33: g orthogonal to i3 iff f3, i3, u3 are coplanar), in the paper's
    conditioning ``||f3|| = 1`` (so ``|D28|, |D29|`` are the paper's factors, and
    ``|det C| = |D28 D29|``), and the symmetric scale-free scores

    * ``class_i = sqrt(2) |F33| / ||F||`` and ``class_ii = sqrt(2) |u3 . (f3 x i3)| / ||F||``
      (F the rank-2 F, ``||F||^2 = s1^2 + s2^2``). When the conditioning scale equals both
      focal lengths, F is an essential matrix with ``||F|| = sqrt(2) |t|`` and
      ``class_i = |det[t/|t|, z1, z2]| = sin(t, z1) sin(t, z2) |sin phi|``,
      ``class_ii = |z1p . z2p| = sin(t, z1) sin(t, z2) |cos phi|``, with ``z1, z2`` the optical
      axes, ``z_kp`` their components perpendicular to the baseline and ``phi`` the angle
      between those: class (i) is ``phi = 0`` (axes and baseline coplanar), class (ii)
      ``phi = 90 deg``, and both vanish when the baseline is along an optical axis.
    """
    _, _, a13, _, _, a23, _, _, a33 = A
    nx, ny, nz = dec.n
    nf3 = nx * a13 + ny * a23 + nz * a33
    return factors_of_pairs(xp, A, dec, nf3, a33 - nf3 * nz, dec.trS - dec.lam3)


def factors_of_pairs(xp: Backend, A: tuple, dec: Decomposition, nf3: Any, D28: Any, T: Any
                     ) -> Factors:
    """:func:`degeneracy_factors` given ``nf3 = u3 . f3``, ``D28`` and ``T = s1^2 + s2^2``,
    which :func:`selfcal.focal._svd.plane_pairs` also computes (``nf3``, ``F33``, ``T``)."""
    _, _, a13, _, _, a23, _, _, _ = A
    nx, ny, _ = dec.n
    D29 = nx * a23 - ny * a13
    inv = xp.div(_SQRT2, xp.sqrt(T))
    return Factors(D28, D29, nf3, T, abs(D28) * inv, abs(D29) * inv)


def translation_scores(xp: Backend, A: tuple, rho: Any = 1.0) -> tuple[Any, Any]:
    """``(skew, block^2)``: :func:`skew_score` and the square of :func:`translation_score` of
    a conditioned F at once (they share the entries of ``B = diag(rho, rho, 1) A diag(rho,
    rho, 1)``, its squares and its norm, which is also the block score's denominator; the
    block score is only compared with thresholds, so its square root is left out)."""
    a11, a12, a13, a21, a22, a23, a31, a32, a33 = A
    r2 = rho * rho
    b11, b12, b21, b22 = r2 * a11, r2 * a12, r2 * a21, r2 * a22
    b13, b23, b31, b32 = rho * a13, rho * a23, rho * a31, rho * a32
    p12, p13, p23 = b12 + b21, b13 + b31, b23 + b32
    d = b11 * b11
    d += b22 * b22  # the diagonal of the block; in place where a temporary is our own
    q33 = a33 * a33
    dq = d + q33
    s12 = p12 * p12
    p13 *= p13
    p13 += p23 * p23
    p13 += s12
    p13 *= 2.0
    p13 += 4.0 * dq  # 4 |diag|^2 + 2 |off-diagonal sums|^2: |B + B^T|^2
    norm = b12 * b12
    norm += b13 * b13
    norm += b21 * b21
    norm += b23 * b23
    norm += b31 * b31
    norm += b32 * b32
    norm += dq  # |B|^2
    inv = xp.div(1.0, norm)
    p13 *= inv
    s12 *= 0.5
    d += s12
    d += q33
    d *= inv
    d *= 2.0
    return 0.5 * xp.sqrt(p13), d


def translation_score(xp: Backend, A: tuple, rho: Any = 1.0) -> Any:
    """Norm of the diagonal and of the symmetric part of the upper-left block of a conditioned
    F, relative to ``||F||``, after rescaling pixels by ``1 / rho`` (``rho`` = the focal
    length in conditioned units, so that no block is scaled away): zero for a pure translation
    (R = I) whatever the focal lengths, as ``K2^-T [t]x K1^-1`` has that pattern at every
    scale; about the rotation angle otherwise (see :func:`translation_scores`)."""
    return xp.sqrt(translation_scores(xp, A, rho)[1])


def skew_score(xp: Backend, A: tuple, rho: Any = 1.0) -> Any:
    """``|B + B^T| / (2 |B|)`` of ``B = diag(rho, rho, 1) A diag(rho, rho, 1)``: one camera's
    conditioned F seen in its own normalized coordinates (``rho`` its focal length in
    conditioned units). One camera that only translates has ``B ~ [t]_x``, skew-symmetric in
    every conditioned frame (a congruence keeps skew-symmetry); a rotation by ``theta``
    adds a symmetric part of first order in ``theta`` for any translation direction (about
    ``theta / 2`` in radians). :func:`translation_score` looks only at the upper-left block
    (so that it also holds for two focal lengths), where forward motion with a pan is
    second order: a 10-degree pan scored 0.015 there and was called a pure translation
    (see :func:`translation_scores`)."""
    return translation_scores(xp, A, rho)[0]


def two_focal_closed_form(xp: Backend, A: tuple, dec: Decomposition, fac: Factors
                          ) -> tuple[Any, Any]:
    """``(f1^2, f2^2)`` in conditioned units: the solution of (26) by Cramer's rule.

    See the module docstring. Non-finite where ``det C = 0`` (``D28 D29 = 0``).
    """
    _, _, a13, _, _, a23, _, _, a33 = A
    nx, ny, nz = dec.n
    S11, S12, S13, S22, S23, S33 = dec.S11, dec.S12, dec.S13, dec.S22, dec.S23, dec.S33
    # i3^T S (u3 x i3) = b^T S b_perp: S u3 = s3^2 u3 and b_perp is orthogonal to u3
    bSb = ny * S13 - nx * S23
    g1 = S11 * a13 + S12 * a23 + S13 * a33
    g2 = S12 * a13 + S22 * a23 + S23 * a33
    g3 = S13 * a13 + S23 * a23 + S33 * a33
    # f3^T S (u3 x f3) = u3 . (f3 x S f3)
    aSa = nx * (a23 * g3 - a33 * g2) + ny * (a33 * g1 - a13 * g3) + nz * (a13 * g2 - a23 * g1)
    D = fac.D28 * fac.D29
    w1 = -xp.div(bSb, D)
    w2 = xp.div(aSa, D)
    a_sq = a13 * a13 + a23 * a23 + a33 * a33 - fac.nf3 * fac.nf3
    w3 = 0.5 * (fac.T - w1 * a_sq - w2 * (1.0 + nz * nz))
    return xp.div(1.0, 1.0 - w1), 1.0 + xp.div(w2, w3)


def newsam_linear_system(F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The paper's ``C`` and ``s`` of (26), literally, from the SVD of conditioned F's.

    Parameters
    ----------
    F : (3, 3) or (N, 3, 3) array
        Conditioned fundamental matrices (principal points at the origin, pixels scaled so the
        focal lengths are of order 1); they are rescaled here to ``||f3|| = 1`` as the paper
        recommends (end of its section 3).

    Returns
    -------
    C : (..., 3, 3) array
    s : (..., 3) array
        ``C w = s`` with ``w = (w1, w2, w3)`` of (22): ``f1^2 = 1 / (1 - w1)`` (18) for the
        camera of ``x1`` and ``f2^2 = 1 + w2 / w3`` (19) for the camera of ``x2``.
    """
    F = np.asarray(F, dtype=np.float64)
    F = F / np.linalg.norm(F[..., :, 2], axis=-1)[..., None, None]
    U, sig, _ = np.linalg.svd(F)
    u1, u2, u3 = U[..., :, 0], U[..., :, 1], U[..., :, 2]
    f3 = F[..., :, 2]
    a1 = np.sum(u1 * f3, axis=-1)
    a2 = np.sum(u2 * f3, axis=-1)
    b1, b2, c = u1[..., 2], u2[..., 2], u3[..., 2]
    one, zero = np.ones_like(a1), np.zeros_like(a1)
    C = np.stack([np.stack([a1 * a1, b1 * b1 + c * c, one], -1),
                  np.stack([a2 * a1, b1 * b2, zero], -1),
                  np.stack([a2 * a2, b2 * b2 + c * c, one], -1)], -2)
    s = np.stack([sig[..., 0] ** 2, zero, sig[..., 1] ** 2], -1)
    return C, s


def shared_quadratic(pp: PlanePairs) -> tuple[Any, Any, Any]:
    """Coefficients ``(a, b, c)`` of ``a mu^2 + b mu + c = 0`` (39), ``mu = f^-2 - 1`` (18).

    From the in-plane singular pairs (:func:`selfcal.focal._svd.plane_pairs`):
    ``c = s1^2 - s2^2``, ``b = (u1z^2 + v1z^2) s1^2 - (u2z^2 + v2z^2) s2^2``,
    ``a = (u1z v1z s1 - u2z v2z s2) F33``, with ``s_k v_kz = u_k . f3``.
    """
    a, b, c, _, _ = shared_quadratic_terms(pp)
    return a, b, c


def shared_quadratic_terms(pp: PlanePairs) -> tuple[Any, Any, Any, Any, Any]:
    """:func:`shared_quadratic` and the mu-coefficients of the diagonal of (36) it is the
    difference of, ``p1 = s1^2 u1z^2 + (u1 . f3)^2`` and ``p2`` (for
    :func:`kruppa_residual`)."""
    # in place where a temporary is this function's own (as in plane_pairs)
    a = pp.u1z * pp.a1
    a -= pp.u2z * pp.a2
    a *= pp.F33
    p1 = pp.s1sq * pp.u1z
    p1 *= pp.u1z
    p1 += pp.a1 * pp.a1
    q2 = pp.s2sq * pp.u2z
    q2 *= pp.u2z
    a22 = pp.a2 * pp.a2
    b = p1 - q2
    b -= a22
    q2 += a22  # p2
    return a, b, pp.s1sq - pp.s2sq, p1, q2


def kruppa_residual(xp: Backend, pp: PlanePairs, mu: Any, p1: Any, p2: Any) -> Any:
    """Relative residual of the off-diagonal entries of (36) at ``mu`` (``p1, p2`` from
    :func:`shared_quadratic_terms`).

    With ``X = F W F^T W``, ``W = I + mu i3 i3^T``, (36) says ``u_i^T X u_j = lambda delta_ij``
    for i, j in {1, 2}; (39) is the diagonal difference. The residual is
    ``(|X12| + |X21|) / (|X11| + |X22|)``, zero at a true solution.
    """
    uu = pp.u1z * pp.u2z
    aa = pp.a1 * pp.a2
    g = mu * pp.F33  # in place where a temporary is this function's own
    g1 = g * pp.a1  # mu F33 a1
    g2 = g * pp.a2
    e12 = pp.s1sq * uu
    e12 += aa
    e12 += g1 * pp.u2z
    e12 *= mu
    e21 = pp.s2sq * uu
    e21 += aa
    e21 += g2 * pp.u1z
    e21 *= mu
    g1 *= pp.u1z
    g1 += p1
    g1 *= mu
    g1 += pp.s1sq  # d11 = s1^2 + mu p1 + mu^2 u1z a1 F33
    g2 *= pp.u2z
    g2 += p2
    g2 *= mu
    g2 += pp.s2sq
    e12 = abs(e12)
    e12 += abs(e21)
    g1 = abs(g1)
    g1 += abs(g2)
    return xp.div(e12, g1)


def quadratic_pieces(xp: Backend, a: Any, b: Any, c: Any, linear_tol: float
                     ) -> tuple[Any, Any, Any]:
    """``(linear, disc, q)`` of ``a x^2 + b x + c = 0``: ``linear`` where the x^2 coefficient
    vanishes relative to the others (``|a| <= linear_tol (|b| + |c|)``), the discriminant
    ``b^2 - 4ac`` and the cancellation-free ``q = -(b + sign(b) sqrt(max(disc, 0))) / 2``,
    whose roots are ``q / a`` and ``c / q`` (for (39) and Sturm's quadratic)."""
    lin = abs(b)  # in place where a temporary is this function's own
    lin += abs(c)
    lin *= linear_tol
    lin = abs(a) <= lin
    disc = b * b
    disc -= 4.0 * a * c
    q = xp.copysign(xp.sqrt(xp.maximum(disc, 0.0)), b)
    q += b
    q *= -0.5
    return lin, disc, q


def solve_shared_quadratic(xp: Backend, pp: PlanePairs, linear_tol: float = LINEAR_TOL
                           ) -> SharedRoots:
    """Roots of (39) and the documented choice among them.

    * The mu^2 coefficient carries ``F33`` (factor 28): when ``|a| <= linear_tol (|b| + |c|)``
      (class-(i) heads, where F33 = 0) the linear equation ``b mu + c = 0`` is solved instead.
    * Otherwise both roots, by the cancellation-free formula ``q = -(b + sign(b) sqrt(b^2 -
      4ac)) / 2``, ``mu = q / a, c / q`` (the second tends to the linear root as a -> 0).
    * A root is admissible when it is real, finite and ``mu > -1`` (``f^2 = 1 / (1 + mu) > 0``).
      The paper observes ``mu1 < -1 < mu2``, i.e. exactly one admissible root. If both are
      admissible, the one with the smaller off-diagonal residual of (36) is taken
      (:func:`kruppa_residual`); if none is, the real root with the smaller residual is
      reported (raw ``f^2 <= 0``).

    Returns ``mu`` (chosen), ``valid`` (admissible), ``mu_lo <= mu_hi`` (all real roots,
    NaN where absent), ``residual``, ``derivative = |p'(mu)|`` (``|b|`` when linear),
    ``linear`` and the coefficients.
    """
    a, b, c, p1, p2 = shared_quadratic_terms(pp)
    nan = xp.nan
    find, t, put = xp.find, xp.take, xp.scatter
    lin, disc, q = quadratic_pieces(xp, a, b, c, linear_tol)
    r_a = xp.div(q, a)
    # the rare cases item by item: q = 0, complex roots (NaN), the linear equation
    idx = find(q == 0.0)
    mu_b = put(xp.div(c, q), idx, t(r_a, idx))
    idx = find(xp.logical_not(disc >= 0.0))
    mu_a = put(r_a, idx, nan)
    mu_b = put(mu_b, idx, nan)
    il = find(lin)
    mu_a = put(mu_a, il, -xp.div(t(c, il), t(b, il)))
    mu_b = put(mu_b, il, nan)
    fin_a = xp.isfinite(mu_a)
    fin_b = xp.isfinite(mu_b)
    ok_a = fin_a & (mu_a > -1.0)
    ok_b = fin_b & (mu_b > -1.0)
    # admissible first: the admissible root where there is one (mu1 < -1 < mu2 in the
    # paper), its residual only; where both or neither are (rare), the smaller residual,
    # and a NaN root never wins
    mu = xp.where(ok_b, mu_b, mu_a)
    residual = kruppa_residual(xp, pp, mu, p1, p2)
    idx = find(ok_a == ok_b)
    m1, r1, okb = t(mu, idx), t(residual, idx), t(ok_b, idx)
    m2 = xp.where(okb, t(mu_a, idx), t(mu_b, idx))  # the other root
    r2 = kruppa_residual(xp, PlanePairs(t(pp.s1sq, idx), t(pp.s2sq, idx), t(pp.T, idx),
                                        t(pp.u1z, idx), t(pp.u2z, idx), t(pp.a1, idx),
                                        t(pp.a2, idx), t(pp.F33, idx), t(pp.nf3, idx)),
                        m2, t(p1, idx), t(p2, idx))
    # both admissible: m1 is mu_b, which wins on a smaller residual; neither: m2 is mu_b
    other = xp.where(okb, xp.logical_not(r1 < r2),
                     t(fin_b, idx) & ((r2 < r1) | xp.logical_not(t(fin_a, idx))))
    mu = put(mu, idx, xp.where(other, m2, m1))
    residual = put(residual, idx, xp.where(other, r2, r1))
    lo_b = mu_b < mu_a
    return SharedRoots(
        mu=mu, valid=ok_a | ok_b, residual=residual,
        derivative=abs(put(2.0 * a * mu + b, il, t(b, il))), linear=lin,
        mu_lo=xp.where(lo_b, mu_b, mu_a), mu_hi=xp.where(lo_b, mu_a, mu_b), a=a, b=b, c=c)


def newsam_focal_squared(F: np.ndarray) -> tuple[Any, Any]:
    """``(f1^2, f2^2)`` of (26) for a plain ``(3, 3)`` or ``(N, 3, 3)`` array.

    Parameters
    ----------
    F : (3, 3) or (N, 3, 3) ndarray
        Fundamental matrices in centred coordinates (principal points at the origin), in any
        pixel unit ``u`` (best: one of the order of the focal lengths). Not validated.

    Returns
    -------
    f1_squared, f2_squared : float or (N,) ndarray
        In ``u^2``; NaN, inf or negative where (26) has no admissible solution (det C = 0 on
        the degenerate classes, noise). No classification: use
        :func:`selfcal.focal_lengths_from_fundamental` for a status.
    """
    xp, c = prepare_array(F)
    with np.errstate(all="ignore"):
        return two_focal_closed_form(xp, c.A, c.dec, degeneracy_factors(xp, c.A, c.dec))


def newsam_shared_focal_squared(F: np.ndarray) -> Any:
    """``f^2 = 1 / (1 + mu)`` at the chosen root of (39) for a plain ``(3, 3)`` or
    ``(N, 3, 3)`` array of centred F's (as :func:`newsam_focal_squared`; not validated, no
    classification: use :func:`selfcal.shared_focal_from_fundamental` for a status)."""
    xp, c = prepare_array(F)
    with np.errstate(all="ignore"):
        roots = solve_shared_quadratic(xp, plane_pairs(xp, c.A, c.dec))
        return xp.div(1.0, 1.0 + roots.mu)
