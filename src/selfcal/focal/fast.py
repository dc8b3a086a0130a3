"""The optional compiled path (``pip install selfcal[fast]``, numba): a batch in one loop
over its matrices, each matrix's validation, conditioning, closed form and classification
in registers, several matrices per instruction.

Nothing here is a second implementation: numba compiles the same kernel functions the numpy
and float paths run (:mod:`~selfcal.focal.conditioning`, :mod:`~selfcal.focal._svd`, the
method modules, the cores and outcome decisions of :mod:`~selfcal.focal.classify`) with a
scalar back end, so the results equal the numpy path's to rounding (the tests hold them to
1e-12). The loop runs in blocks of :data:`BLOCK` matrices copied into a local buffer and
solved into another: with no other memory in the loop body the compiler needs no aliasing
checks and vectorizes it (4 matrices per AVX2 instruction: 2-3x faster than one at a time).
The rare possibly degenerate two-focal items are classified in a scalar pass over each
block. Matrices that need power steps or LAPACK (a rank-3 F) are handed back to the numpy
path, as are all calls when numba is not installed, when the batch is below
:data:`MIN_BATCH`, or when the environment variable ``SELFCAL_NUMBA=0`` is set.
"""

from __future__ import annotations

import functools
import math
import os
from typing import Any

import numpy as np

from ..validation import require_finite
from . import _backend, _svd, bougnoux, classify, conditioning, inputs, newsam, sturm
from ._backend import Backend
from .classify import NEWSAM_SCORES, STURM_SCORES, Request, SharedValues, TwoFocalValues

__all__ = ["MIN_BATCH", "available", "enabled", "solve_compiled"]

#: Batches below this run on numpy: the one-time compilation (seconds) would dominate.
MIN_BATCH = 100_000
#: Items per block of the compiled loops: the block buffers (14 input and up to 17 output
#: rows) stay in the L1 cache; not a power of two, so that the rows do not alias in it.
BLOCK = 120

_LOOPS: dict[str, Any] = {}
_TWO = len(TwoFocalValues._fields) - 2  # the core's values (without scale, singular_values)
_SHARED = len(SharedValues._fields) - 2 - len(NEWSAM_SCORES) - len(STURM_SCORES)


@functools.cache
def available() -> bool:
    """Whether numba can be imported (asked once per process)."""
    try:
        import numba  # noqa: F401
    except ImportError:
        return False
    return True


def enabled(n: int) -> bool:
    """Whether a batch of ``n`` runs compiled."""
    return n >= MIN_BATCH and os.environ.get("SELFCAL_NUMBA", "1") != "0" and available()


def _compile() -> dict[str, Any]:
    """Register the kernel functions with numba and define the four loops (compiled once, at
    their first call)."""
    if _LOOPS:
        return _LOOPS
    import numba
    from numba.extending import register_jitable

    for fn in (conditioning.condition, conditioning.prepare, conditioning.rank_residual,
               _svd.decompose, _svd.residual_squared, _svd.needs_exact_u3, _svd.plane_pairs,
               newsam.degeneracy_factors, newsam.two_focal_closed_form,
               newsam.translation_score, newsam.skew_score, newsam.shared_quadratic,
               newsam.kruppa_residual,
               newsam.solve_shared_quadratic, bougnoux.bougnoux_closed_form,
               sturm.sturm_closed_form, classify.rho, classify.shared_tail,
               classify.two_focal_core, classify.shared_newsam_core,
               classify.shared_sturm_core, classify.special_code, classify.two_focal_code,
               classify.shared_code, inputs.clearly_rank3):
        register_jitable(inline="always")(fn)
    for fn in (classify._pure_translation_at_estimate, classify.pure_translation):
        register_jitable(fn)  # the rare possibly degenerate items: not inlined

    def div(a: float, b: float) -> float:
        return a / b  # IEEE: +-inf or NaN, as numpy (error_model="numpy")

    def copysign(a: float, b: float) -> float:
        return math.copysign(a, b)

    def isfinite(x: float) -> bool:
        return math.isfinite(x)

    # the float back end's own functions, compiled (its division catches ZeroDivisionError,
    # which numba's IEEE division never raises)
    jit = numba.njit(error_model="numpy", inline="always")
    xp = Backend(div=jit(div), sqrt=jit(_backend._sqrt), where=jit(_backend._where),
                 maximum=jit(_backend._maximum), copysign=jit(copysign),
                 isfinite=jit(isfinite), logical_not=jit(_backend._not), nan=math.nan,
                 array=False)
    two_core = classify.two_focal_core
    newsam_core = classify.shared_newsam_core
    sturm_core = classify.shared_sturm_core

    @numba.njit(error_model="numpy", inline="always")
    def _load(F: Any, p1: Any, p2: Any, s: Any, i0: int, m: int, ib: Any) -> None:
        """Items ``i0 .. i0 + m`` of the inputs into the block buffer, one row of BLOCK per
        quantity (the transpose that lets the loop below run on unit-stride rows)."""
        for j in range(m):
            i = i0 + j
            for k in range(9):
                ib[k * BLOCK + j] = F[i, k]
            ib[9 * BLOCK + j] = p1[i, 0]
            ib[10 * BLOCK + j] = p1[i, 1]
            ib[11 * BLOCK + j] = p2[i, 0]
            ib[12 * BLOCK + j] = p2[i, 1]
            ib[13 * BLOCK + j] = s[i]

    @numba.njit(error_model="numpy", inline="always")
    def _store(ob: Any, rows: int, out: Any, i0: int, m: int) -> None:
        for k in range(rows):
            for j in range(m):
                out[k, i0 + j] = ob[k * BLOCK + j]

    @numba.njit(error_model="numpy", inline="always")
    def _max(a: float, b: float) -> float:
        return a if a >= b else b  # a select (the builtin max() keeps the loop scalar)

    @numba.njit(error_model="numpy", inline="always")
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

    # One loop per method (the method a constant of the compiled code, not a branch in the
    # loop body). Each block of BLOCK items is read into ``ib``, solved into ``ob`` (row 0
    # the status, then the core's values) and copied out: the buffers are the loop's only
    # memory, so the compiler needs no aliasing checks and vectorizes the solve.
    def _two(newsam_method: bool) -> Any:
        @numba.njit(error_model="numpy")
        def loop(F: Any, p1: Any, p2: Any, s: Any, threshold: float, out: Any) -> None:
            ib = np.empty(14 * BLOCK)
            ob = np.empty((_TWO + 1) * BLOCK)
            for i0 in range(0, F.shape[0], BLOCK):
                m = min(BLOCK, F.shape[0] - i0)
                _load(F, p1, p2, s, i0, m, ib)
                for j in range(m):
                    st, c, sj, _ = _conditioned(ib, j)
                    fix, v = two_core(xp, c.A, c.dec, c.flat, sj, newsam_method, threshold)
                    ob[j] = 4.0 if (st == 0.0) & fix else st
                    (ob[BLOCK + j], ob[2 * BLOCK + j], ob[3 * BLOCK + j], ob[4 * BLOCK + j],
                     ob[5 * BLOCK + j], ob[6 * BLOCK + j], ob[7 * BLOCK + j],
                     ob[8 * BLOCK + j], ob[9 * BLOCK + j], ob[10 * BLOCK + j],
                     ob[11 * BLOCK + j], ob[12 * BLOCK + j]) = v
                for j in range(m):  # the possibly degenerate items, as classify._two_focal
                    if ob[j] == 4.0:
                        _, c, _, zero = _conditioned(ib, j)
                        code = classify.two_focal_code(
                            xp, classify.pure_translation(xp, c.A, c.dec), ob[6 * BLOCK + j],
                            ob[7 * BLOCK + j], ob[BLOCK + j], threshold)
                        ob[BLOCK + j] = classify.special_code(xp, zero, c.flat, False, code)
                        ob[j] = 0.0
                _store(ob, _TWO + 1, out, i0, m)
        return loop

    @numba.njit(error_model="numpy")
    def newsam_loop(F: Any, p1: Any, p2: Any, s: Any, threshold: float, out: Any) -> None:
        ib = np.empty(14 * BLOCK)
        ob = np.empty((_SHARED + len(NEWSAM_SCORES) + 1) * BLOCK)
        for i0 in range(0, F.shape[0], BLOCK):
            m = min(BLOCK, F.shape[0] - i0)
            _load(F, p1, p2, s, i0, m, ib)
            for j in range(m):
                st, c, sj, zero = _conditioned(ib, j)
                _, pure, deg, amb, v, e = newsam_core(xp, c.A, c.dec, c.flat, sj, threshold)
                ob[j] = st  # the outcome in the loop, as classify._shared (rank 1: status 3)
                (ob[BLOCK + j], ob[2 * BLOCK + j], ob[3 * BLOCK + j], ob[4 * BLOCK + j],
                 ob[5 * BLOCK + j], ob[6 * BLOCK + j], ob[7 * BLOCK + j], ob[8 * BLOCK + j],
                 ob[9 * BLOCK + j]) = v
                ob[BLOCK + j] = classify.special_code(
                    xp, zero, c.flat, False, classify.shared_code(xp, pure, deg, amb, v[0]))
                (ob[10 * BLOCK + j], ob[11 * BLOCK + j], ob[12 * BLOCK + j],
                 ob[13 * BLOCK + j], ob[14 * BLOCK + j], ob[15 * BLOCK + j],
                 ob[16 * BLOCK + j]) = e
            _store(ob, _SHARED + len(NEWSAM_SCORES) + 1, out, i0, m)

    @numba.njit(error_model="numpy")
    def sturm_loop(F: Any, p1: Any, p2: Any, s: Any, threshold: float, out: Any) -> None:
        ib = np.empty(14 * BLOCK)
        ob = np.empty((_SHARED + len(STURM_SCORES) + 1) * BLOCK)
        for i0 in range(0, F.shape[0], BLOCK):
            m = min(BLOCK, F.shape[0] - i0)
            _load(F, p1, p2, s, i0, m, ib)
            for j in range(m):
                st, c, sj, zero = _conditioned(ib, j)
                _, pure, deg, amb, v, e = sturm_core(xp, c.A, c.dec, c.flat, sj, threshold)
                ob[j] = st  # the outcome in the loop, as classify._shared (rank 1: status 3)
                (ob[BLOCK + j], ob[2 * BLOCK + j], ob[3 * BLOCK + j], ob[4 * BLOCK + j],
                 ob[5 * BLOCK + j], ob[6 * BLOCK + j], ob[7 * BLOCK + j], ob[8 * BLOCK + j],
                 ob[9 * BLOCK + j]) = v
                ob[BLOCK + j] = classify.special_code(
                    xp, zero, c.flat, False, classify.shared_code(xp, pure, deg, amb, v[0]))
                ob[10 * BLOCK + j], ob[11 * BLOCK + j] = e
            _store(ob, _SHARED + len(STURM_SCORES) + 1, out, i0, m)

    _LOOPS.update(two_newsam=_two(True), two_bougnoux=_two(False), newsam=newsam_loop,
                  sturm=sturm_loop)
    return _LOOPS


def solve_compiled(F: np.ndarray, p1: np.ndarray, p2: np.ndarray, s: Any, request: Request
                   ) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """The fields of the kernel record for the batch ``F`` (unvalidated entries: they are
    checked here) and the indices left to the numpy path.

    Raises InputError as :func:`selfcal.focal.inputs.unit_chunk` and
    :func:`selfcal.focal.inputs.raise_rank3`."""
    loops = _compile()
    n = F.shape[0]
    rows = F.reshape(n, 9)  # a view for a contiguous stack
    P1 = np.broadcast_to(p1, (n, 2))
    P2 = np.broadcast_to(p2, (n, 2))
    # one array type for a scalar and a per-item scale (the far re-solve's): each type of
    # argument is another compilation of several seconds
    S = np.empty(n)
    S[:] = s
    if request.shared_focal:
        extra = NEWSAM_SCORES if request.method == "newsam" else STURM_SCORES
        names = SharedValues._fields[:_SHARED] + extra
        loop = loops[request.method]
    else:
        names = TwoFocalValues._fields[:_TWO]
        loop = loops["two_" + request.method]
    out = np.empty((len(names) + 1, n))
    loop(rows, P1, P2, S, request.threshold, out)
    status = out[0]
    if status.max() > 0.0:
        if np.any(status == 1.0):
            require_finite(F, "F")
        if np.any(status == 2.0):
            inputs.raise_rank3(F)
    fields = {}
    for name, x in zip(names, out[1:]):
        if name == "code":
            with np.errstate(invalid="ignore"):  # items left to numpy hold garbage here
                fields[name] = x.astype(np.int8)
        elif name in ("far", "linear"):
            fields[name] = x != 0.0
        else:
            fields[name] = x
    return fields, np.flatnonzero(status)
