"""Sturm's shared focal length (2001; Sturm, Cheng, Chen and Poo 2005), the reference method.

Derived here from Hartley's SVD form of the Kruppa equations. With
``F = U diag(s1, s2, 0) V^T`` (x2^T F x1 = 0) and the dual image of the absolute conic
``w* = diag(f^2, f^2, 1)`` of both cameras (principal points at the origin)::

    u2^T w* u2 / (s1^2 v1^T w* v1) = -u1^T w* u2 / (s1 s2 v1^T w* v2)
                                   =  u1^T w* u1 / (s2^2 v2^T w* v2).

With ``x = f^2``, ``u^T w* u = x (1 - u_z^2) + u_z^2`` for a unit u, and
``u1^T w* u2 = (1 - x) u1z u2z``. Cross-multiplying the first two ratios, and the last two,
gives ``(1 - x)`` times an equation *linear* in x; the factor ``x = 1`` is spurious (it makes
the middle ratio 0/0) and is divided out::

    L1:  x [s2 v1z v2z (1 - u2z^2) + s1 u1z u2z (1 - v1z^2)] + u2z v1z (s1 u1z v1z + s2 u2z v2z) = 0
    L2:  x [s2 u1z u2z (1 - v2z^2) + s1 v1z v2z (1 - u1z^2)] + u1z v2z (s1 u1z v1z + s2 u2z v2z) = 0

solved together in least squares. The first and last ratios give a quadratic
``s1^2 (u1^T w* u1)(v1^T w* v1) = s2^2 (u2^T w* u2)(v2^T w* v2)`` in x that has no spurious
root.

Which equation is used (Sturm, Cheng, Chen and Poo discuss all three; this is the reference's
documented choice): the quadratic, which on exact data from 2 x 10^4 random configurations had
exactly one positive root every time; if it has two, the one that better satisfies L1, L2
(or, where F is nearly essential at the conditioning scale, the one nearer x = 1).
The linear solution is used when the quadratic gives no usable root. The linear equations
vanish on Newsam's class (i) (coplanar optical axes, e.g. a verging stereo head), where one of
``u1, u2`` and one of ``v1, v2`` is orthogonal to ``i3``; dividing out ``(1 - x)`` also makes
them meaningless when the focal length equals the conditioning scale (x = 1: F is then an
essential matrix and its singular basis is arbitrary), which the quadratic does not mind.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from ._backend import Backend
from ._svd import PlanePairs, plane_pairs
from .conditioning import prepare_array
from .newsam import quadratic_pieces
from .thresholds import LINEAR_TOL, SHARED_THRESHOLD, VANISH_TOL, ZERO_ROOT_TOL

__all__ = ["SturmSolution", "sturm_closed_form", "sturm_shared_focal_squared"]


class SturmSolution(NamedTuple):
    """Sturm's estimate and its scores (see :func:`sturm_closed_form`)."""

    fsq: Any
    quadratic_score: Any
    linear_score: Any
    score: Any
    residual: Any
    valid: Any
    ambiguous: Any
    degenerate: Any


def sturm_closed_form(xp: Backend, pp: PlanePairs, threshold: float = SHARED_THRESHOLD,
                      linear_tol: float = LINEAR_TOL) -> SturmSolution:
    """``f^2`` (conditioned units) from the in-plane singular pairs of a conditioned F.

    Returns a record: ``fsq``; ``quadratic_score = x |Q'(x)| / ||F||^2`` at the chosen root
    of the quadratic Q (its relative sensitivity: ``delta x / x ~ delta Q / (x Q'(x))``);
    ``linear_score = sqrt(A1^2 + A2^2) / ||F||`` (size of the x-coefficients of L1, L2);
    ``score`` (that of the equation used); ``residual`` (of L1, L2 at the estimate, relative to
    the size of their coefficients); ``valid`` (an estimate with f^2 > 0 from an equation whose
    score is at least ``threshold``), ``ambiguous`` (two positive roots that L1, L2 cannot
    separate), ``degenerate`` (neither equation determines x).
    """
    s1 = xp.sqrt(pp.s1sq)
    s2 = xp.sqrt(pp.s2sq)
    u1z, u2z = pp.u1z, pp.u2z
    v1z = xp.div(pp.a1, s1)
    v2z = xp.div(pp.a2, s2)
    # the squares and products once; in place where a temporary is this function's own
    uu1, uu2, vv1, vv2 = u1z * u1z, u2z * u2z, v1z * v1z, v2z * v2z
    uu, vv = u1z * u2z, v1z * v2z
    p1, q1 = 1.0 - uu1, 1.0 - vv1
    p2, q2 = 1.0 - uu2, 1.0 - vv2
    common = s1 * u1z * v1z
    common += s2 * u2z * v2z
    A1 = s2 * vv * p2
    A1 += s1 * uu * q1
    B1 = u2z * v1z * common
    A2 = s2 * uu * q2
    A2 += s1 * vv * p1
    B2 = u1z * v2z * common
    norm2 = A1 * A1
    norm2 += A2 * A2
    lin_score = xp.sqrt(xp.div(norm2, pp.T))
    coef = B1 * B1
    coef += B2 * B2
    coef += norm2
    # L1, L2 vanish identically (some verging heads, solved by the quadratic) where their
    # coefficients are rounding: each is a sum of terms of size up to sqrt(s1^2 + s2^2)
    # (NaN, a flat F: residual 0 as well)
    vanish = xp.logical_not(coef > VANISH_TOL * VANISH_TOL * pp.T)
    coef = xp.sqrt(coef)

    def lin_res(x: Any, A1: Any, B1: Any, A2: Any, B2: Any, coef: Any) -> Any:
        r1 = A1 * x
        r1 += B1
        r2 = A2 * x
        r2 += B2
        r1 = abs(r1)
        r1 += abs(r2)
        return xp.div(r1, coef)

    # quadratic: s1^2 (x p1 + u1z^2)(x q1 + v1z^2) = s2^2 (x p2 + u2z^2)(x q2 + v2z^2)
    c2 = pp.s1sq * p1 * q1
    c2 -= pp.s2sq * p2 * q2
    p1 *= vv1
    p1 += q1 * uu1
    p2 *= vv2
    p2 += q2 * uu2
    c1 = pp.s1sq * p1
    c1 -= pp.s2sq * p2
    uu1 *= vv1
    uu2 *= vv2
    c0 = pp.s1sq * uu1
    c0 -= pp.s2sq * uu2
    lin, disc, q = quadratic_pieces(xp, c2, c1, c0, linear_tol)
    real = disc >= 0.0
    find, t, put = xp.find, xp.take, xp.scatter
    # complex roots (NaN) and the linear equation, item by item (rare)
    inr = find(xp.logical_not(real))
    il = find(lin)
    xa = put(put(xp.div(q, c2), inr, xp.nan), il, -xp.div(t(c0, il), t(c1, il)))
    xb = put(put(xp.div(c0, q), inr, xp.nan), il, xp.nan)
    # where the linear equations vanish and c0 is rounding (its terms are of size up to
    # s1^2 + s2^2), the quadratic has the root x = 0 (verging heads): a root at rounding
    # level beside the other is its image, not a focal length, and is not counted as
    # positive (elsewhere, e.g. near a pure translation, a tiny root is the method's answer
    # and its score says DEGENERATE)
    zero = vanish & (abs(c0) <= ZERO_ROOT_TOL * pp.T)
    fin_a, fin_b = xp.isfinite(xa), xp.isfinite(xb)
    pos_a = fin_a & (xa > 0.0) & xp.logical_not(zero & fin_b & (xa <= ZERO_ROOT_TOL * xb))
    pos_b = fin_b & (xb > 0.0) & xp.logical_not(zero & fin_a & (xb <= ZERO_ROOT_TOL * xa))
    two = pos_a & pos_b
    # two positive roots (rare; computed for those only): the one that better satisfies L1,
    # L2; but where s1 ~ s2 (F nearly essential at this scale, so x = 1 nearly solves Q and
    # the singular basis that L1, L2 depend on is arbitrary) the one nearer x = 1
    idx = find(two)
    ta, tb = t(xa, idx), t(xb, idx)
    essential = (t(pp.s1sq, idx) - t(pp.s2sq, idx)) <= 1e-6 * t(pp.T, idx)
    tA1, tB1, tA2, tB2, tc = t(A1, idx), t(B1, idx), t(A2, idx), t(B2, idx), t(coef, idx)
    prefer_b = xp.where(essential, abs(tb - 1.0) < abs(ta - 1.0),
                        lin_res(tb, tA1, tB1, tA2, tB2, tc) < lin_res(ta, tA1, tB1, tA2, tB2, tc))
    x_q = put(xp.where(pos_b, xb, xa), idx, xp.where(prefer_b, tb, ta))
    q_score = xp.div(x_q * abs(put(2.0 * c2 * x_q + c1, il, t(c1, il))), pp.T)
    q_ok = (pos_a | pos_b) & (q_score >= threshold)
    ambiguous = q_ok & two & xp.logical_not(lin_score >= threshold)
    use_q = q_ok & xp.logical_not(ambiguous)
    # the linear solution where the quadratic gives none (rare), for those items only
    idx = find(xp.logical_not(use_q))
    x_lin = -xp.div(t(A1, idx) * t(B1, idx) + t(A2, idx) * t(B2, idx), t(norm2, idx))
    ls, qs = t(lin_score, idx), t(q_score, idx)
    lin_ok = (ls >= threshold) & (x_lin > 0.0) & xp.isfinite(x_lin)
    fsq = put(x_q, idx, x_lin)
    valid = put(use_q, idx, lin_ok)
    score = put(xp.copy(q_score), idx, xp.where(
        lin_ok, ls, xp.maximum(xp.where(xp.isfinite(qs), qs, 0.0), ls)))
    degenerate = put(xp.logical_not(valid), idx, xp.logical_not(lin_ok | t(ambiguous, idx))
                     & xp.logical_not((qs >= threshold) | (ls >= threshold)))
    # where the linear equations vanish identically every x satisfies them: residual 0, not
    # 0 / 0 or rounding over rounding (which depended on the scale of F: 11 for 3 F)
    residual = xp.where(vanish, 0.0, lin_res(fsq, A1, B1, A2, B2, coef))
    return SturmSolution(fsq=fsq, quadratic_score=q_score, linear_score=lin_score,
                         score=score, residual=residual, valid=valid, ambiguous=ambiguous,
                         degenerate=degenerate)


def sturm_shared_focal_squared(F: np.ndarray, threshold: float = SHARED_THRESHOLD) -> Any:
    """Sturm's ``f^2`` for a plain ``(3, 3)`` or ``(N, 3, 3)`` array of F's in centred
    coordinates (principal points at the origin, any pixel unit ``u``; not validated).

    Returns ``f^2`` in ``u^2`` (float or (N,) array) from the equation
    :func:`sturm_closed_form` chooses at ``threshold``; no classification:
    :func:`selfcal.shared_focal_from_fundamental` with ``method="sturm"`` gives a status.
    """
    xp, c = prepare_array(F)
    with np.errstate(all="ignore"):
        return sturm_closed_form(xp, plane_pairs(xp, c.A, c.dec), threshold).fsq
