"""The compiled loops of :mod:`selfcal.focal.fast` (imported only when numba is).

Everything numba compiles is defined at module level, with the scalar back end a module
global, so that numba's on-disk cache (``cache=True``) can keep the machine code between
processes: a function with closure variables gets a new cache key in every process.
numba invalidates a cache entry only when *this* file changes, while the loops inline the
kernels of several other modules; :func:`_check_stamp` therefore keeps a digest of all of
them beside the cache and flushes it when one differs.

Each loop solves blocks of :data:`BLOCK` matrices copied into a local buffer ``ib`` and
solved into another, ``ob``: with no other memory in the loop body the compiler needs no
aliasing checks and vectorizes it (4 matrices per AVX2 instruction). Row 0 of ``ob`` is
the status (0 solved, 1 not finite, 2 clearly rank 3, 3 needs power steps or LAPACK: the
numpy path; 4 two-focal item that may be degenerate, classified in a scalar pass over the
block; 5 solved, but its re-solve at the estimate needs the numpy path), row 1 the code,
then the core's values. With ``auto`` (the default scale), the items whose estimate is far
from the scale are solved again at the estimate in a second, compacted block, as
:func:`selfcal.focal.batching.solve` does on numpy.
"""

from __future__ import annotations

import hashlib
import math
import os
from pathlib import Path
from typing import Any

import numba
import numpy as np
from numba.extending import register_jitable

from . import _backend, _svd, bougnoux, classify, conditioning, inputs, newsam, sturm
from ._backend import Backend
from .classify import NEWSAM_SCORES, OK, STURM_SCORES, SharedValues, TwoFocalValues

__all__ = ["BLOCK", "CACHED", "LOOPS", "ONE", "SHARED_ROWS", "TWO_ROWS"]

#: Items per block: the block buffers (14 input and up to 17 output rows) stay in the L1
#: cache; not a power of two, so that the rows do not alias in it.
BLOCK = 120
#: Float rows the loops return: the core's values between the code and the far flag.
TWO_ROWS = len(TwoFocalValues._fields) - 4  # without code, far, scale, singular_values
SHARED_ROWS = len(SharedValues._fields) - 4 - len(NEWSAM_SCORES) - len(STURM_SCORES)
_TWO = TWO_ROWS + 2  # the core's values with code and far
_SHARED = SHARED_ROWS + 2

for _fn in (conditioning.condition, conditioning.prepare, conditioning.rank_residual,
            conditioning.singular_values,
            _svd.decompose, _svd.residual_squared, _svd.needs_exact_u3, _svd.plane_pairs,
            newsam.degeneracy_factors, newsam.factors_of_pairs, newsam.two_focal_closed_form,
            newsam.translation_score, newsam.translation_scores, newsam.skew_score,
            newsam.shared_quadratic, newsam.quadratic_pieces,
            newsam.shared_quadratic_terms,
            newsam.kruppa_residual, newsam.solve_shared_quadratic,
            bougnoux.bougnoux_closed_form, sturm.sturm_closed_form, classify.rho,
            classify.shared_tail, classify.two_focal_core, classify.shared_newsam_core,
            classify.shared_sturm_core, classify.special_code, classify.two_focal_code,
            classify.shared_code, inputs.clearly_rank3, classify._pure_translation_at_estimate,
            classify.pure_translation):
    register_jitable(inline="always")(_fn)

#: Whether numba can keep the machine code on disk (a writable cache directory beside this
#: file or in the user's cache); without it every process compiles the loops again.
CACHED = True


def _cached(**options: Any) -> Any:
    """``numba.njit(cache=True, **options)``, without the cache where numba finds no
    writable place for it."""
    def decorate(fn: Any) -> Any:
        global CACHED
        try:
            return numba.njit(cache=CACHED, **options)(fn)
        except RuntimeError:  # "no locator available": neither in-tree nor user-wide
            CACHED = False
            return numba.njit(cache=False, **options)(fn)
    return decorate


# inlined into the loops: nothing of its own to cache
_jit = numba.njit(error_model="numpy", inline="always")


@_jit
def _div(a: float, b: float) -> float:
    return a / b  # IEEE: +-inf or NaN, as numpy (error_model="numpy")


@_jit
def _copysign(a: float, b: float) -> float:
    return math.copysign(a, b)


@_jit
def _isfinite(x: float) -> bool:
    return math.isfinite(x)


# the float back end's own functions, compiled (its division catches ZeroDivisionError,
# which numba's IEEE division never raises)
xp = Backend(div=_div, sqrt=_jit(_backend._sqrt), where=_jit(_backend._where),
             maximum=_jit(_backend._maximum), copysign=_copysign, isfinite=_isfinite,
             logical_not=_jit(_backend._not), find=_jit(_backend._find),
             take=_jit(_backend._take), scatter=_jit(_backend._scatter),
             copy=_jit(_backend._copy), nan=math.nan, array=False)


@_jit
def _load(F: Any, p1: Any, p2: Any, s: Any, i0: int, m: int, ib: Any) -> None:
    """Items ``i0 .. i0 + m`` of the inputs into the block buffer, one row of BLOCK per
    quantity (the transpose that lets the solve run on unit-stride rows). A principal
    point or scale array of one row serves every item."""
    one1 = p1.shape[0] == 1
    one2 = p2.shape[0] == 1
    one_s = s.shape[0] == 1
    # views of the block's items, indexed from 0 (as in _store: ~2 % faster)
    Fb = F[i0:i0 + m]
    q1 = p1 if one1 else p1[i0:i0 + m]
    q2 = p2 if one2 else p2[i0:i0 + m]
    sb = s if one_s else s[i0:i0 + m]
    for j in range(m):
        for k in range(9):
            ib[k * BLOCK + j] = Fb[j, k]
        k1 = 0 if one1 else j
        k2 = 0 if one2 else j
        ib[9 * BLOCK + j] = q1[k1, 0]
        ib[10 * BLOCK + j] = q1[k1, 1]
        ib[11 * BLOCK + j] = q2[k2, 0]
        ib[12 * BLOCK + j] = q2[k2, 1]
        ib[13 * BLOCK + j] = sb[0 if one_s else j]


@_jit
def _max(a: float, b: float) -> float:
    return a if a >= b else b  # a select (the builtin max() keeps the loop scalar)


@_jit
def _conditioned(ib: Any, j: int) -> Any:
    """``(status, conditioned item j, its scale, F = 0)``: status 0, 1 (not finite), 2
    (clearly rank 3) or 3 (u3 needs power steps or LAPACK: the numpy path). Branch-free,
    so that the loop body stays one basic block and vectorizes; an invalid item is
    computed anyway and its values ignored."""
    a11, a12, a13 = ib[j], ib[BLOCK + j], ib[2 * BLOCK + j]
    a21, a22, a23 = ib[3 * BLOCK + j], ib[4 * BLOCK + j], ib[5 * BLOCK + j]
    a31, a32, a33 = ib[6 * BLOCK + j], ib[7 * BLOCK + j], ib[8 * BLOCK + j]
    top = _max(_max(_max(abs(a11), abs(a12)), _max(abs(a13), abs(a21))),
               _max(_max(abs(a22), abs(a23)), _max(_max(abs(a31), abs(a32)), abs(a33))))
    # x - x is 0 for finite x and NaN for NaN and inf, whatever _max does with NaN
    finite = ((a11 - a11) + (a12 - a12) + (a13 - a13) + (a21 - a21) + (a22 - a22)
              + (a23 - a23) + (a31 - a31) + (a32 - a32) + (a33 - a33)) == 0.0
    t = top if top > 0.0 else 1.0
    a = (a11 / t, a12 / t, a13 / t, a21 / t, a22 / t, a23 / t, a31 / t, a32 / t, a33 / t)
    rank3 = inputs.clearly_rank3(a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7], a[8])
    s = ib[13 * BLOCK + j]
    c = conditioning.prepare(xp, a, ib[9 * BLOCK + j], ib[10 * BLOCK + j],
                             ib[11 * BLOCK + j], ib[12 * BLOCK + j], s)
    need = _svd.needs_exact_u3(xp, c.dec, c.flat)
    status = 1.0 if not finite else (2.0 if rank3 else (3.0 if need else 0.0))
    return status, c, s, top == 0.0


# The rare items' scalar work, compiled once for all loops rather than inlined into each.
@_cached(error_model="numpy")
def _degenerate_code(ib: Any, j: int, class_i: float, class_ii: float, code: float,
                     threshold: float) -> float:
    """The outcome of a two-focal item ``j`` of ``ib`` that may be degenerate, as
    :func:`selfcal.focal.classify._two_focal` decides it."""
    _, c, _, zero = _conditioned(ib, j)
    deg = classify.two_focal_code(xp, classify.pure_translation(xp, c.A, c.dec), class_i,
                                  class_ii, code, threshold)
    return classify.special_code(xp, zero, c.flat, False, deg)


@_cached(error_model="numpy")
def _singular_values(ib: Any, j: int) -> tuple[float, float, float]:
    """The singular values of the conditioned item ``j`` of ``ib`` (for one F)."""
    _, c, _, _ = _conditioned(ib, j)
    d = c.dec
    return conditioning.singular_values(xp, d, d.trS - d.lam3)


@_jit
def _two_block(ib: Any, ob: Any, m: int, newsam_method: bool, threshold: float) -> None:
    """Solve and classify the ``m`` items of ``ib`` into ``ob`` (two focal lengths)."""
    for j in range(m):
        st, c, sj, _ = _conditioned(ib, j)
        fix, v = classify.two_focal_core(xp, c.A, c.dec, c.flat, sj, newsam_method,
                                         threshold)
        ob[j] = 4.0 if (st == 0.0) & fix else st
        (ob[BLOCK + j], ob[2 * BLOCK + j], ob[3 * BLOCK + j], ob[4 * BLOCK + j],
         ob[5 * BLOCK + j], ob[6 * BLOCK + j], ob[7 * BLOCK + j], ob[8 * BLOCK + j],
         ob[9 * BLOCK + j], ob[10 * BLOCK + j], ob[11 * BLOCK + j], ob[12 * BLOCK + j]) = v
    for j in range(m):  # the possibly degenerate items, as classify._two_focal
        if ob[j] == 4.0:
            ob[BLOCK + j] = _degenerate_code(ib, j, ob[6 * BLOCK + j], ob[7 * BLOCK + j],
                                             ob[BLOCK + j], threshold)
            ob[j] = 0.0


@_jit
def _newsam_block(ib: Any, ob: Any, m: int, threshold: float) -> None:
    """Solve and classify the ``m`` items of ``ib`` into ``ob`` (shared focal, (39))."""
    for j in range(m):
        st, c, sj, zero = _conditioned(ib, j)
        _, pure, deg, amb, v, e = classify.shared_newsam_core(xp, c.A, c.dec, c.flat, sj,
                                                              threshold)
        ob[j] = st  # the outcome in the loop, as classify._shared (rank 1: status 3)
        (ob[BLOCK + j], ob[2 * BLOCK + j], ob[3 * BLOCK + j], ob[4 * BLOCK + j],
         ob[5 * BLOCK + j], ob[6 * BLOCK + j], ob[7 * BLOCK + j], ob[8 * BLOCK + j],
         ob[9 * BLOCK + j]) = v
        ob[BLOCK + j] = classify.special_code(
            xp, zero, c.flat, False, classify.shared_code(xp, pure, deg, amb, v[0]))
        (ob[10 * BLOCK + j], ob[11 * BLOCK + j], ob[12 * BLOCK + j], ob[13 * BLOCK + j],
         ob[14 * BLOCK + j], ob[15 * BLOCK + j], ob[16 * BLOCK + j]) = e


@_jit
def _sturm_block(ib: Any, ob: Any, m: int, threshold: float) -> None:
    """Solve and classify the ``m`` items of ``ib`` into ``ob`` (shared focal, Sturm)."""
    for j in range(m):
        st, c, sj, zero = _conditioned(ib, j)
        _, pure, deg, amb, v, e = classify.shared_sturm_core(xp, c.A, c.dec, c.flat, sj,
                                                             threshold)
        ob[j] = st
        (ob[BLOCK + j], ob[2 * BLOCK + j], ob[3 * BLOCK + j], ob[4 * BLOCK + j],
         ob[5 * BLOCK + j], ob[6 * BLOCK + j], ob[7 * BLOCK + j], ob[8 * BLOCK + j],
         ob[9 * BLOCK + j]) = v
        ob[BLOCK + j] = classify.special_code(
            xp, zero, c.flat, False, classify.shared_code(xp, pure, deg, amb, v[0]))
        ob[10 * BLOCK + j], ob[11 * BLOCK + j] = e


@_jit
def _gather_far(ib: Any, ob: Any, far_row: int, i0: int, m: int, two: bool, ib2: Any,
                gidx: Any, k: int) -> int:
    """Append the solved items of the block whose estimate is far from the scale to the
    pending buffer ``ib2`` (their global indices to ``gidx``) with the estimate as their
    scale (the geometric mean of the two focal lengths, or the shared one); returns the
    new number of pending items (at most BLOCK: the caller flushes when it is full)."""
    for j in range(m):
        if ob[j] == 0.0 and ob[BLOCK + j] == OK and ob[far_row * BLOCK + j] != 0.0:
            for q in range(13):
                ib2[q * BLOCK + k] = ib[q * BLOCK + j]
            ib2[13 * BLOCK + k] = (math.sqrt(ob[2 * BLOCK + j] * ob[3 * BLOCK + j]) if two
                                   else ob[2 * BLOCK + j])
            gidx[k] = i0 + j
            k += 1
            if k == BLOCK:
                return k
    return k


@_jit
def _scatter_far(ib2: Any, ob2: Any, far_row: int, gidx: Any, k: int, S: Any, out: Any,
                 code: Any, far: Any, flag: Any, sv: Any) -> None:
    """The re-solved pending items into the outputs where they are OK (code 100 where the
    re-solve needs the numpy path; the first solution stays)."""
    for r in range(k):
        i = gidx[r]
        if ob2[r] != 0.0:  # power steps or LAPACK at the new scale
            code[i] = np.int8(100)
        elif ob2[BLOCK + r] == OK:
            for q in range(out.shape[0]):
                src = q + 2 if q + 2 < far_row else q + 3
                out[q, i] = ob2[src * BLOCK + r]
            far[i] = ob2[far_row * BLOCK + r] != 0.0
            S[i] = ib2[13 * BLOCK + r]
            if flag.shape[0]:
                flag[i] = ob2[(far_row + 7) * BLOCK + r] != 0.0
            if sv.shape[1]:
                sv[0, i], sv[1, i], sv[2, i] = _singular_values(ib2, r)


@_jit
def _store(ib: Any, ob: Any, far_row: int, i0: int, m: int, S: Any, out: Any, code: Any,
           far: Any, flag: Any, sv: Any) -> None:
    """The block's results into the output arrays: ``S`` the scale used, ``code`` the
    outcome (-1 - status for the items left to numpy), ``out`` the float rows, ``far``, the
    bool score ``flag`` ((39) solved as linear, when it is not empty), and with a non-empty
    ``sv`` the singular values of the conditioned F."""
    # through views of the block's items, indexed from 0: 4-5 % of a compiled shared-focal
    # solve faster than indexing the whole arrays at i0 + j
    c, f, sc = code[i0:i0 + m], far[i0:i0 + m], S[i0:i0 + m]
    for j in range(m):
        st = ob[j]
        c[j] = np.int8(ob[BLOCK + j]) if st == 0.0 else np.int8(-1.0 - st)
        f[j] = ob[far_row * BLOCK + j] != 0.0
        sc[j] = ib[13 * BLOCK + j]
    for q in range(out.shape[0]):
        src = q + 2 if q + 2 < far_row else q + 3  # skip the code and the far flag
        row = out[q, i0:i0 + m]
        col = ob[src * BLOCK:src * BLOCK + m]
        for j in range(m):
            row[j] = col[j]
    if flag.shape[0]:
        g = flag[i0:i0 + m]
        for j in range(m):
            g[j] = ob[(far_row + 7) * BLOCK + j] != 0.0
    if sv.shape[1]:
        for j in range(m):
            if ob[j] == 0.0:
                sv[0, i0 + j], sv[1, i0 + j], sv[2, i0 + j] = _singular_values(ib, j)


_TWO_OB = (_TWO + 1) * BLOCK
_NEWSAM_OB = (_SHARED + len(NEWSAM_SCORES) + 1) * BLOCK
_STURM_OB = (_SHARED + len(STURM_SCORES) + 1) * BLOCK


# One loop per method (the method a constant of the compiled code, not a branch in the
# loop body). Arguments: the (n, 9) entries, the principal points ((n, 2) or (1, 2) for
# all), the scale ((n,) or (1,)), the threshold, ``auto`` (re-solve far items), then the
# outputs (see _store: S the scale of the solution kept; ``flag`` only for (39)).
# The far items are re-solved in blocks of their own (``ib2``), full ones but the last.
@_cached(error_model="numpy")
def two_newsam(F: Any, p1: Any, p2: Any, s: Any, threshold: float, auto: bool, S: Any,
               out: Any, code: Any, far: Any, flag: Any, sv: Any) -> None:
    ib, ob, ib2, ob2 = np.empty(14 * BLOCK), np.empty(_TWO_OB), np.empty(14 * BLOCK), \
        np.empty(_TWO_OB)
    gidx = np.empty(BLOCK, dtype=np.int64)
    k = 0
    for i0 in range(0, F.shape[0], BLOCK):
        m = min(BLOCK, F.shape[0] - i0)
        _load(F, p1, p2, s, i0, m, ib)
        _two_block(ib, ob, m, True, threshold)
        _store(ib, ob, _TWO, i0, m, S, out, code, far, flag, sv)
        j0 = 0
        while auto and j0 < m:  # a full pending block may leave items of this one
            k = _gather_far(ib[j0:], ob[j0:], _TWO, i0 + j0, m - j0, True, ib2, gidx, k)
            if k < BLOCK:
                break
            j0 = gidx[k - 1] - i0 + 1
            _two_block(ib2, ob2, k, True, threshold)
            _scatter_far(ib2, ob2, _TWO, gidx, k, S, out, code, far, flag, sv)
            k = 0
    if k:
        _two_block(ib2, ob2, k, True, threshold)
        _scatter_far(ib2, ob2, _TWO, gidx, k, S, out, code, far, flag, sv)


@_cached(error_model="numpy")
def two_bougnoux(F: Any, p1: Any, p2: Any, s: Any, threshold: float, auto: bool, S: Any,
                 out: Any, code: Any, far: Any, flag: Any, sv: Any) -> None:
    ib, ob, ib2, ob2 = np.empty(14 * BLOCK), np.empty(_TWO_OB), np.empty(14 * BLOCK), \
        np.empty(_TWO_OB)
    gidx = np.empty(BLOCK, dtype=np.int64)
    k = 0
    for i0 in range(0, F.shape[0], BLOCK):
        m = min(BLOCK, F.shape[0] - i0)
        _load(F, p1, p2, s, i0, m, ib)
        _two_block(ib, ob, m, False, threshold)
        _store(ib, ob, _TWO, i0, m, S, out, code, far, flag, sv)
        j0 = 0
        while auto and j0 < m:  # a full pending block may leave items of this one
            k = _gather_far(ib[j0:], ob[j0:], _TWO, i0 + j0, m - j0, True, ib2, gidx, k)
            if k < BLOCK:
                break
            j0 = gidx[k - 1] - i0 + 1
            _two_block(ib2, ob2, k, False, threshold)
            _scatter_far(ib2, ob2, _TWO, gidx, k, S, out, code, far, flag, sv)
            k = 0
    if k:
        _two_block(ib2, ob2, k, False, threshold)
        _scatter_far(ib2, ob2, _TWO, gidx, k, S, out, code, far, flag, sv)


@_cached(error_model="numpy")
def shared_newsam(F: Any, p1: Any, p2: Any, s: Any, threshold: float, auto: bool, S: Any,
                  out: Any, code: Any, far: Any, flag: Any, sv: Any) -> None:
    ib, ob, ib2, ob2 = np.empty(14 * BLOCK), np.empty(_NEWSAM_OB), np.empty(14 * BLOCK), \
        np.empty(_NEWSAM_OB)
    gidx = np.empty(BLOCK, dtype=np.int64)
    k = 0
    for i0 in range(0, F.shape[0], BLOCK):
        m = min(BLOCK, F.shape[0] - i0)
        _load(F, p1, p2, s, i0, m, ib)
        _newsam_block(ib, ob, m, threshold)
        _store(ib, ob, _SHARED, i0, m, S, out, code, far, flag, sv)
        j0 = 0
        while auto and j0 < m:  # a full pending block may leave items of this one
            k = _gather_far(ib[j0:], ob[j0:], _SHARED, i0 + j0, m - j0, False, ib2, gidx, k)
            if k < BLOCK:
                break
            j0 = gidx[k - 1] - i0 + 1
            _newsam_block(ib2, ob2, k, threshold)
            _scatter_far(ib2, ob2, _SHARED, gidx, k, S, out, code, far, flag, sv)
            k = 0
    if k:
        _newsam_block(ib2, ob2, k, threshold)
        _scatter_far(ib2, ob2, _SHARED, gidx, k, S, out, code, far, flag, sv)


@_cached(error_model="numpy")
def shared_sturm(F: Any, p1: Any, p2: Any, s: Any, threshold: float, auto: bool, S: Any,
                 out: Any, code: Any, far: Any, flag: Any, sv: Any) -> None:
    ib, ob, ib2, ob2 = np.empty(14 * BLOCK), np.empty(_STURM_OB), np.empty(14 * BLOCK), \
        np.empty(_STURM_OB)
    gidx = np.empty(BLOCK, dtype=np.int64)
    k = 0
    for i0 in range(0, F.shape[0], BLOCK):
        m = min(BLOCK, F.shape[0] - i0)
        _load(F, p1, p2, s, i0, m, ib)
        _sturm_block(ib, ob, m, threshold)
        _store(ib, ob, _SHARED, i0, m, S, out, code, far, flag, sv)
        j0 = 0
        while auto and j0 < m:  # a full pending block may leave items of this one
            k = _gather_far(ib[j0:], ob[j0:], _SHARED, i0 + j0, m - j0, False, ib2, gidx, k)
            if k < BLOCK:
                break
            j0 = gidx[k - 1] - i0 + 1
            _sturm_block(ib2, ob2, k, threshold)
            _scatter_far(ib2, ob2, _SHARED, gidx, k, S, out, code, far, flag, sv)
            k = 0
    if k:
        _sturm_block(ib2, ob2, k, threshold)
        _scatter_far(ib2, ob2, _SHARED, gidx, k, S, out, code, far, flag, sv)


@_jit
def _single_out(ib: Any, ob: Any, a: int, rows: int) -> Any:
    """What a one-F kernel returns, one array (a single object to hand back to Python):
    the scale of column ``a`` of the block, then that column of ``ob`` (``rows`` values:
    status as in the loops, 100 where the re-solve needs the numpy path; code; the
    core's values; far; the method's scores), then the singular values (0 unless solved)."""
    out = np.empty(rows + 4)
    out[0] = ib[13 * BLOCK + a]
    for r in range(rows):
        out[1 + r] = ob[r * BLOCK + a]
    sv = _singular_values(ib, a) if ob[a] == 0.0 else (0.0, 0.0, 0.0)
    out[rows + 1], out[rows + 2], out[rows + 3] = sv
    return out


@_cached(error_model="numpy")
def one_two_newsam(F: Any, p1x: float, p1y: float, p2x: float, p2y: float, s: float,
                   threshold: float, auto: bool) -> Any:
    """One F (a (3, 3) array) through the loop's block code: see :func:`_single_out`."""
    ib = np.empty(14 * BLOCK)
    ob = np.empty(_TWO_OB)
    for k in range(9):
        ib[k * BLOCK] = F[k // 3, k % 3]
    ib[9 * BLOCK], ib[10 * BLOCK], ib[11 * BLOCK], ib[12 * BLOCK] = p1x, p1y, p2x, p2y
    ib[13 * BLOCK] = s
    a = 0
    for attempt in range(2):  # the first solve, then the one at the estimate (column 1)
        _two_block(ib[attempt:], ob[attempt:], 1, True, threshold)
        if attempt == 1:
            if ob[1] != 0.0:
                out = _single_out(ib, ob, 0, ob.size // BLOCK)
                out[1] = 100.0
                return out
            if ob[BLOCK + 1] == OK:
                a = 1
            break
        if not (auto and ob[0] == 0.0 and ob[BLOCK] == OK and ob[_TWO * BLOCK] != 0.0):
            break
        for q in range(13):
            ib[q * BLOCK + 1] = ib[q * BLOCK]
        # re-solve at the estimate: the geometric mean of the two focal lengths
        ib[13 * BLOCK + 1] = math.sqrt(ob[2 * BLOCK] * ob[3 * BLOCK])
    return _single_out(ib, ob, a, ob.size // BLOCK)


@_cached(error_model="numpy")
def one_two_bougnoux(F: Any, p1x: float, p1y: float, p2x: float, p2y: float, s: float,
                     threshold: float, auto: bool) -> Any:
    """One F (a (3, 3) array) through the loop's block code: see :func:`_single_out`."""
    ib = np.empty(14 * BLOCK)
    ob = np.empty(_TWO_OB)
    for k in range(9):
        ib[k * BLOCK] = F[k // 3, k % 3]
    ib[9 * BLOCK], ib[10 * BLOCK], ib[11 * BLOCK], ib[12 * BLOCK] = p1x, p1y, p2x, p2y
    ib[13 * BLOCK] = s
    a = 0
    for attempt in range(2):  # the first solve, then the one at the estimate (column 1)
        _two_block(ib[attempt:], ob[attempt:], 1, False, threshold)
        if attempt == 1:
            if ob[1] != 0.0:
                out = _single_out(ib, ob, 0, ob.size // BLOCK)
                out[1] = 100.0
                return out
            if ob[BLOCK + 1] == OK:
                a = 1
            break
        if not (auto and ob[0] == 0.0 and ob[BLOCK] == OK and ob[_TWO * BLOCK] != 0.0):
            break
        for q in range(13):
            ib[q * BLOCK + 1] = ib[q * BLOCK]
        # re-solve at the estimate: the geometric mean of the two focal lengths
        ib[13 * BLOCK + 1] = math.sqrt(ob[2 * BLOCK] * ob[3 * BLOCK])
    return _single_out(ib, ob, a, ob.size // BLOCK)


@_cached(error_model="numpy")
def one_shared_newsam(F: Any, p1x: float, p1y: float, p2x: float, p2y: float, s: float,
                      threshold: float, auto: bool) -> Any:
    """One F (a (3, 3) array) through the loop's block code: see :func:`_single_out`."""
    ib = np.empty(14 * BLOCK)
    ob = np.empty(_NEWSAM_OB)
    for k in range(9):
        ib[k * BLOCK] = F[k // 3, k % 3]
    ib[9 * BLOCK], ib[10 * BLOCK], ib[11 * BLOCK], ib[12 * BLOCK] = p1x, p1y, p2x, p2y
    ib[13 * BLOCK] = s
    a = 0
    for attempt in range(2):  # the first solve, then the one at the estimate (column 1)
        _newsam_block(ib[attempt:], ob[attempt:], 1, threshold)
        if attempt == 1:
            if ob[1] != 0.0:
                out = _single_out(ib, ob, 0, ob.size // BLOCK)
                out[1] = 100.0
                return out
            if ob[BLOCK + 1] == OK:
                a = 1
            break
        if not (auto and ob[0] == 0.0 and ob[BLOCK] == OK and ob[_SHARED * BLOCK] != 0.0):
            break
        for q in range(13):
            ib[q * BLOCK + 1] = ib[q * BLOCK]
        ib[13 * BLOCK + 1] = ob[2 * BLOCK]  # re-solve at the estimate
    return _single_out(ib, ob, a, ob.size // BLOCK)


@_cached(error_model="numpy")
def one_shared_sturm(F: Any, p1x: float, p1y: float, p2x: float, p2y: float, s: float,
                     threshold: float, auto: bool) -> Any:
    """One F (a (3, 3) array) through the loop's block code: see :func:`_single_out`."""
    ib = np.empty(14 * BLOCK)
    ob = np.empty(_STURM_OB)
    for k in range(9):
        ib[k * BLOCK] = F[k // 3, k % 3]
    ib[9 * BLOCK], ib[10 * BLOCK], ib[11 * BLOCK], ib[12 * BLOCK] = p1x, p1y, p2x, p2y
    ib[13 * BLOCK] = s
    a = 0
    for attempt in range(2):  # the first solve, then the one at the estimate (column 1)
        _sturm_block(ib[attempt:], ob[attempt:], 1, threshold)
        if attempt == 1:
            if ob[1] != 0.0:
                out = _single_out(ib, ob, 0, ob.size // BLOCK)
                out[1] = 100.0
                return out
            if ob[BLOCK + 1] == OK:
                a = 1
            break
        if not (auto and ob[0] == 0.0 and ob[BLOCK] == OK and ob[_SHARED * BLOCK] != 0.0):
            break
        for q in range(13):
            ib[q * BLOCK + 1] = ib[q * BLOCK]
        ib[13 * BLOCK + 1] = ob[2 * BLOCK]  # re-solve at the estimate
    return _single_out(ib, ob, a, ob.size // BLOCK)


LOOPS = {"two_newsam": two_newsam, "two_bougnoux": two_bougnoux, "newsam": shared_newsam,
         "sturm": shared_sturm}
ONE = {"two_newsam": one_two_newsam, "two_bougnoux": one_two_bougnoux,
       "newsam": one_shared_newsam, "sturm": one_shared_sturm}

#: The modules whose code the loops inline (numba's cache only watches this file).
_SOURCES = (_backend, _svd, bougnoux, classify, conditioning, inputs, newsam, sturm)


def _check_stamp() -> None:
    """Flush the on-disk cache of the loops when a kernel module changed since it was
    written (a digest of their sources kept beside it). Best effort: a cache that cannot
    be read or written only costs a compilation."""
    h = hashlib.sha256(numba.__version__.encode())
    for mod in _SOURCES:
        h.update(Path(mod.__file__).read_bytes())  # type: ignore[arg-type]
    h.update(Path(__file__).read_bytes())
    digest = h.hexdigest()
    dispatchers = (*LOOPS.values(), *ONE.values(), _degenerate_code, _singular_values)
    if not CACHED:
        return
    try:
        paths = {d._cache.cache_path for d in dispatchers}  # noqa: SLF001
    except AttributeError:  # another numba: no cache to check
        return
    for path in paths:
        stamp = Path(path) / "selfcal_focal_loops.digest"
        try:
            if stamp.is_file() and stamp.read_text() == digest:
                continue
            for d in dispatchers:
                if d._cache.cache_path == path:  # noqa: SLF001
                    d._cache.flush()  # noqa: SLF001
            os.makedirs(path, exist_ok=True)
            stamp.write_text(digest)
        except OSError:
            continue


_check_stamp()
