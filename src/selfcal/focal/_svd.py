"""The singular value decomposition of a conditioned 3x3 F in closed form, elementwise.

Every focal method needs the same few pieces of ``F = U diag(s1, s2, s3) V^T`` (Newsam et al.
eq. 10): the left null vector ``u3`` (the epipole of image 2), ``s1^2 + s2^2``, and for the
shared-focal methods the in-plane singular pairs ``(u1, u2, s1, s2)``. LAPACK computes them
at ~1 M matrices/s; here they come from cofactors and one 2x2 eigenproblem at several times
that, to the same accuracy:

* ``u3``: the adjugate ``adj(S) = cof(F) cof(F)^T = s1^2 s2^2 u3 u3^T + s1^2 s3^2 u2 u2^T +
  s2^2 s3^2 u1 u1^T`` of ``S = F F^T`` has columns all parallel to ``u3`` when F has rank 2;
  the one with the largest diagonal entry (``|u3_k| >= 1/sqrt(3)``) is used. For a rank-3 F
  (a noisy estimate that was not projected to rank 2) its error is ~ ``(s3/s2)^2``: below
  :data:`FAST_RANK2` (error <= 1e-12) nothing more is done; up to :data:`POWER_LIMIT` two
  power steps ``x <- adj(S) x`` (ratio ``(s3/s2)^2`` each) make it exact; beyond, LAPACK's SVD is
  used for those matrices. ``u3`` is then *the* smallest left singular vector, so everything
  below depends on F only through its best rank-2 approximation (rank 2 is enforced
  implicitly, as in the paper, where (26) uses only ``s1, s2, u1, u2, u3``). Rounding limits
  its accuracy to ~ ``eps (s1/s2)^2``; the conditioning keeps ``s1/s2`` moderate.
* the in-plane pairs: in an orthonormal basis ``(e1, e2)`` of ``u3^perp`` the 2x2 matrix
  ``M = [e_i^T F F^T e_j]`` has eigenvalues ``s1^2, s2^2``; its eigenvector angle gives
  ``u1, u2`` by a rotation, and ``v_k = F^T u_k / s_k``.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from ..validation import RANK_TOL
from ._backend import Backend

__all__ = ["FAST_RANK2", "POWER_LIMIT", "Decomposition", "PlanePairs",
           "decompose", "exact_u3", "needs_exact_u3", "plane_pairs", "power_refine",
           "residual_squared", "select", "svd_refine"]

#: Below this estimate of s3/s2 the adj(S) column is taken as u3 (error <= (s3/s2)^2 =
#: 1e-12, far below the noise that made F rank 3; an exact F has s3/s2 ~ 1e-16).
FAST_RANK2 = 1e-6
#: Up to this estimate of s3/s2 two power steps make u3 exact (error ~ (s3/s2)^6);
#: beyond, LAPACK's SVD is used for those matrices.
POWER_LIMIT = 1e-3
# F has rank < 2 when s2/s1 (LAPACK, conditioned coordinates) is below RANK_TOL, the one
# rank tolerance of selfcal (selfcal.validation.RANK_TOL): validated F never get there.


class Decomposition(NamedTuple):
    """``S = F F^T`` (upper triangle), ``adj(S)`` and ``u3`` of a conditioned F (see
    :func:`decompose`); arrays over a chunk or floats."""

    S11: Any
    S12: Any
    S13: Any
    S22: Any
    S23: Any
    S33: Any
    adj: tuple
    n: tuple
    trS: Any
    c2: Any
    r2: Any
    suspect: Any
    rank1: Any
    lam3: Any


class PlanePairs(NamedTuple):
    """The in-plane singular pairs of a conditioned F (see :func:`plane_pairs`)."""

    s1sq: Any
    s2sq: Any
    T: Any
    u1z: Any
    u2z: Any
    a1: Any
    a2: Any
    F33: Any
    nf3: Any


def decompose(xp: Backend, A: tuple) -> Decomposition:
    """``S = F F^T``, its adjugate and the candidate ``u3`` of a conditioned F (9 entries,
    row-major, arrays or floats).

    Returns a record with ``S11 .. S33`` (upper triangle), ``adj`` (the six entries
    ``A11, A22, A33, A12, A13, A23`` of ``adj(S)``), ``n`` (unit candidate u3, 3-tuple),
    ``trS = ||F||^2``, ``c2 = tr adj(S) = s1^2 s2^2 + (s1^2 + s2^2) s3^2``,
    ``lam3 = |F^T n|^2`` (``s3^2`` once n is exact), ``r2 = lam3 trS / c2`` (about
    ``(s3/s2)^2 (1 + s2^2/s1^2)``), ``suspect`` (s2/s1 below ~1e-6: LAPACK decides) and
    ``rank1`` (set by the LAPACK fallback when s2/s1 is below :data:`RANK_TOL`).
    """
    a11, a12, a13, a21, a22, a23, a31, a32, a33 = A
    S11 = a11 * a11
    S11 += a12 * a12
    S11 += a13 * a13
    S22 = a21 * a21
    S22 += a22 * a22
    S22 += a23 * a23
    S33 = a31 * a31
    S33 += a32 * a32
    S33 += a33 * a33
    S12 = a11 * a21
    S12 += a12 * a22
    S12 += a13 * a23
    S13 = a11 * a31
    S13 += a12 * a32
    S13 += a13 * a33
    S23 = a21 * a31
    S23 += a22 * a32
    S23 += a23 * a33
    A11 = S22 * S33
    A11 -= S23 * S23
    A22 = S11 * S33
    A22 -= S13 * S13
    A33 = S11 * S22
    A33 -= S12 * S12
    A12 = S13 * S23
    A12 -= S12 * S33
    A13 = S12 * S23
    A13 -= S13 * S22
    A23 = S12 * S13
    A23 -= S11 * S23
    w = xp.where
    m = A22 > A11
    x = w(m, A12, A11)
    y = w(m, A22, A12)
    z = w(m, A23, A13)
    big = xp.maximum(A11, A22)
    m = A33 > big
    x = w(m, A13, x)
    y = w(m, A23, y)
    z = w(m, A33, z)
    big = xp.maximum(big, A33)
    q = x * x
    q += y * y
    q += z * z
    q = xp.div(1.0, xp.sqrt(q))
    x *= q
    y *= q
    z *= q
    trS = S11 + S22
    trS += S33
    c2 = A11 + A22
    c2 += A33
    lam3 = residual_squared(A, (x, y, z))
    r2 = xp.div(lam3 * trS, c2)
    # s2/s1 below ~1e-6: adj(S), which squares the condition, no longer resolves u3 (nor the
    # rank): those matrices go to LAPACK, which decides rank 1 (RANK_TOL)
    suspect = big <= 1e-12 * (trS * trS)
    return Decomposition(S11, S12, S13, S22, S23, S33, (A11, A22, A33, A12, A13, A23),
                         (x, y, z), trS, c2, r2, suspect, False, lam3)


def residual_squared(A: tuple, n: tuple) -> Any:
    """``|F^T n|^2``: ``s3^2`` for the exact u3, with a rounding floor ~ ``(eps s1)^2``."""
    a11, a12, a13, a21, a22, a23, a31, a32, a33 = A
    nx, ny, nz = n
    w1 = a11 * nx  # in place where a temporary is this function's own
    w1 += a21 * ny
    w1 += a31 * nz
    w2 = a12 * nx
    w2 += a22 * ny
    w2 += a32 * nz
    w3 = a13 * nx
    w3 += a23 * ny
    w3 += a33 * nz
    w1 *= w1
    w1 += w2 * w2
    w1 += w3 * w3
    return w1


def power_refine(xp: Backend, adj: tuple, n: tuple, steps: int = 2) -> tuple:
    """``steps`` power iterations ``x <- adj(S) x`` from the candidate u3 ``n``."""
    A11, A22, A33, A12, A13, A23 = adj
    x, y, z = n
    for _ in range(steps):
        x, y, z = (A11 * x + A12 * y + A13 * z, A12 * x + A22 * y + A23 * z,
                   A13 * x + A23 * y + A33 * z)
        inv = xp.div(1.0, xp.sqrt(x * x + y * y + z * z))
        x, y, z = x * inv, y * inv, z * inv
    return x, y, z


def svd_refine(F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """u3 ((n, 3)) and the singular values ((n, 3)) of an (n, 3, 3) stack by LAPACK (the
    fallback for rank-3 and ill-conditioned matrices)."""
    U, s, _ = np.linalg.svd(F)
    return U[..., :, 2], s


def needs_exact_u3(xp: Backend, dec: Decomposition, skip: Any) -> Any:
    """Where the adj(S) column is not yet the exact u3 (see :func:`exact_u3`)."""
    return ((dec.r2 > FAST_RANK2 ** 2) | dec.suspect) & xp.logical_not(skip)


def exact_u3(xp: Backend, A: tuple, dec: Decomposition, skip: Any) -> Decomposition:
    """``dec`` with the exact u3 where the adj(S) column is not (rank-3 F: power steps or
    LAPACK; ill-conditioned F: LAPACK, which also decides rank 1), and lam3, rank1 updated.
    Items where ``skip`` is set (``||f3|| = 0``) are left as they are."""
    need = needs_exact_u3(xp, dec, skip)
    if not xp.array:
        if not need:
            return dec
        rank1 = False
        if dec.r2 <= POWER_LIMIT ** 2 and not dec.suspect:
            n = power_refine(xp, dec.adj, dec.n)
        else:
            u, sv = svd_refine(np.array(A, dtype=np.float64).reshape(3, 3))
            n = tuple(float(c) for c in u)
            rank1 = bool(sv[1] <= RANK_TOL * sv[0])
        return dec._replace(n=n, lam3=residual_squared(A, n), rank1=rank1)
    idx = np.flatnonzero(need)
    if idx.size == 0:
        return dec
    n = [np.array(c, dtype=np.float64, copy=True) for c in dec.n]
    lam3 = np.array(dec.lam3, dtype=np.float64, copy=True)
    rank1 = np.zeros(len(lam3), dtype=bool)
    power = (dec.r2[idx] <= POWER_LIMIT ** 2) & ~dec.suspect[idx]
    for sel, use_power in ((idx[power], True), (idx[~power], False)):
        if sel.size == 0:
            continue
        if use_power:
            u = power_refine(xp, tuple(c[sel] for c in dec.adj), tuple(c[sel] for c in dec.n))
        else:
            uu, sv = svd_refine(np.stack([a[sel] for a in A], axis=-1).reshape(-1, 3, 3))
            u = tuple(uu.T)
            rank1[sel] = sv[:, 1] <= RANK_TOL * sv[:, 0]
        for k in range(3):
            n[k][sel] = u[k]
        lam3[sel] = residual_squared(tuple(a[sel] for a in A), u)
    return dec._replace(n=tuple(n), lam3=lam3, rank1=rank1)


def select(dec: Decomposition, idx: np.ndarray) -> Decomposition:
    """The items ``idx`` of a chunk's decomposition."""
    def take(v: Any) -> Any:
        if isinstance(v, tuple):
            return tuple(take(c) for c in v)
        return v[idx] if isinstance(v, np.ndarray) and v.ndim else v
    return Decomposition(*(take(v) for v in dec))


def plane_pairs(xp: Backend, A: tuple, dec: Decomposition) -> PlanePairs:
    """The in-plane singular pairs of a conditioned F: ``s1^2 >= s2^2`` (``T`` their sum),
    ``u1z, u2z`` (``u_k . i3``), ``a1, a2`` (``u_k . f3 = s_k v_k . i3``), the rank-2 ``F33``
    and ``nf3 = u3 . f3``.

    ``u1, u2`` are the eigenvectors of ``M`` (module docstring) in the basis
    ``e1 = u3 x i3 / |u3 x i3|``, ``e2 = u3 x e1`` of ``u3^perp`` (``e1 = (1, 0, 0)`` when u3 is
    along i3). When ``s1 = s2`` every basis is a singular basis and ``(e1, e2)`` is returned.
    """
    _, _, a13, _, _, a23, _, _, a33 = A
    nx, ny, nz = dec.n
    find, put = xp.find, xp.scatter
    # in place where a temporary is this function's own (a fresh array per operation costs
    # as much as the arithmetic on a chunk)
    ww = nx * nx
    ww += ny * ny
    along = find(ww < 1e-30)  # rare: set item by item
    inv = xp.div(1.0, xp.sqrt(put(ww, along, 1.0)))
    e1x = put(ny * inv, along, 1.0)
    inv *= nx
    e1y = put(-inv, along, 0.0)
    # e2 = n x e1 (e1z = 0)
    e2x = -nz * e1y
    e2y = nz * e1x
    e2z = nx * e1y
    e2z -= ny * e1x
    T = dec.trS - dec.lam3
    Se1x = dec.S11 * e1x
    Se1x += dec.S12 * e1y
    Se1y = dec.S12 * e1x
    Se1y += dec.S22 * e1y
    Se1z = dec.S13 * e1x
    Se1z += dec.S23 * e1y
    M11 = Se1x * e1x
    M11 += Se1y * e1y
    Se1x *= e2x
    Se1y *= e2y
    Se1z *= e2z
    Se1x += Se1y
    Se1x += Se1z  # M12
    d = 2.0 * M11
    d -= T  # M11 - M22
    zi = 2.0 * Se1x
    c = d * d
    c += zi * zi
    c = xp.sqrt(c)  # s1^2 - s2^2
    flat = find(c <= 0.0)  # rare
    cinv = put(xp.div(1.0, c), flat, 1.0)
    zr = put(d * cinv, flat, 1.0)
    zi = put(zi * cinv, flat, 0.0)
    # (cos t, sin t) with (cos 2t, sin 2t) = (zr, zi), t in (-pi/2, pi/2]; each half-angle
    # formula is used where it is well conditioned (|zr| near 1 loses the other one): cos t
    # where zr >= 0, |sin t| elsewhere, both sqrt((1 + |zr|) / 2) (one square root)
    pos = zr >= 0.0
    h = abs(zr)
    h += 1.0
    h *= 0.5
    h = xp.sqrt(h)
    sn = xp.copysign(h, zi)
    other = xp.div(zi, 2.0 * xp.where(pos, h, sn))  # sin 2t / (2 cos t) or / (2 sin t)
    ct = xp.where(pos, h, other)
    st = xp.where(pos, other, sn)
    # components in (e1, e2): i3 -> (0, e2z); f3 -> (e1 . f3, e2 . f3)
    a1 = e1x * a13
    a1 += e1y * a23
    a2 = e2x * a13
    a2 += e2y * a23
    a2 += e2z * a33
    nf3 = nx * a13
    nf3 += ny * a23
    nf3 += nz * a33
    r1 = ct * a1
    r1 += st * a2
    a2 *= ct
    a2 -= st * a1
    F33 = nf3 * nz
    F33 = a33 - F33
    s1sq = T + c
    s1sq *= 0.5
    c -= T
    c *= -0.5  # (T - c) / 2
    st *= e2z
    ct *= e2z
    return PlanePairs(s1sq=s1sq, s2sq=c, T=T, u1z=st, u2z=ct, a1=r1, a2=a2, F33=F33,
                      nf3=nf3)
