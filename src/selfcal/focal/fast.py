"""The optional compiled path (``pip install selfcal[fast]``, numba): a batch in one loop
over its matrices, each matrix's validation, conditioning and closed form in registers.

Nothing here is a second implementation: numba compiles the same kernel functions the numpy
and float paths run (:mod:`~selfcal.focal.conditioning`, :mod:`~selfcal.focal._svd`, the
method modules, the cores of :mod:`~selfcal.focal.classify`) with a scalar back end, so the
results equal the numpy path's to rounding (the tests hold them to 1e-12). Matrices that
need more than the common path (a rank-3 F that needs power steps or LAPACK, a possibly
degenerate configuration) are flagged and handed back to the numpy path, as are all calls
when numba is not installed, when the batch is below :data:`MIN_BATCH`, or when the
environment variable ``SELFCAL_NUMBA=0`` is set.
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
    """Register the kernel functions with numba and compile the three loops (once)."""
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
               classify.shared_sturm_core, inputs.clearly_rank3):
        register_jitable(inline="always")(fn)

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
    def _conditioned(F: Any, i: int, p1: Any, p2: Any, s: Any) -> Any:
        """``(status, conditioned F[i])``: status 0, 1 (not finite), 2 (clearly rank 3) or
        3 (u3 needs power steps or LAPACK: the numpy path). Branch-free, so the loop body
        stays one basic block; an invalid item is computed anyway and its values ignored."""
        a11, a12, a13 = F[i, 0], F[i, 1], F[i, 2]
        a21, a22, a23 = F[i, 3], F[i, 4], F[i, 5]
        a31, a32, a33 = F[i, 6], F[i, 7], F[i, 8]
        top = max(max(max(abs(a11), abs(a12)), max(abs(a13), abs(a21))),
                  max(max(abs(a22), abs(a23)), max(max(abs(a31), abs(a32)), abs(a33))))
        # x - x is 0 for finite x and NaN for NaN and inf, whatever max() does with NaN
        finite = ((a11 - a11) + (a12 - a12) + (a13 - a13) + (a21 - a21) + (a22 - a22)
                  + (a23 - a23) + (a31 - a31) + (a32 - a32) + (a33 - a33)) == 0.0
        t = top if top > 0.0 else 1.0
        a = (a11 / t, a12 / t, a13 / t, a21 / t, a22 / t, a23 / t, a31 / t, a32 / t, a33 / t)
        rank3 = inputs.clearly_rank3(a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7], a[8])
        c = conditioning.prepare(xp, a, p1[i, 0], p1[i, 1], p2[i, 0], p2[i, 1], s[i])
        need = _svd.needs_exact_u3(xp, c.dec, c.flat)
        return 1 if not finite else (2 if rank3 else (3 if need else 0)), c

    @numba.njit(error_model="numpy")
    def two_loop(F: Any, p1: Any, p2: Any, s: Any, newsam_method: bool, threshold: float,
                 out: Any, status: Any) -> None:
        for i in range(F.shape[0]):
            st, c = _conditioned(F, i, p1, p2, s)
            fix, v = two_core(xp, c.A, c.dec, c.flat, s[i], newsam_method, threshold)
            status[i] = 3 if (st == 0 and fix) else st
            (out[0, i], out[1, i], out[2, i], out[3, i], out[4, i], out[5, i], out[6, i],
             out[7, i], out[8, i], out[9, i], out[10, i], out[11, i]) = v

    @numba.njit(error_model="numpy")
    def newsam_loop(F: Any, p1: Any, p2: Any, s: Any, threshold: float, out: Any,
                    status: Any) -> None:
        for i in range(F.shape[0]):
            st, c = _conditioned(F, i, p1, p2, s)
            fix, _, _, _, v, e = newsam_core(xp, c.A, c.dec, c.flat, s[i], threshold)
            status[i] = 3 if (st == 0 and fix) else st
            (out[0, i], out[1, i], out[2, i], out[3, i], out[4, i], out[5, i], out[6, i],
             out[7, i], out[8, i]) = v
            (out[9, i], out[10, i], out[11, i], out[12, i], out[13, i], out[14, i],
             out[15, i]) = e

    @numba.njit(error_model="numpy")
    def sturm_loop(F: Any, p1: Any, p2: Any, s: Any, threshold: float, out: Any,
                   status: Any) -> None:
        for i in range(F.shape[0]):
            st, c = _conditioned(F, i, p1, p2, s)
            fix, _, _, _, v, e = sturm_core(xp, c.A, c.dec, c.flat, s[i], threshold)
            status[i] = 3 if (st == 0 and fix) else st
            (out[0, i], out[1, i], out[2, i], out[3, i], out[4, i], out[5, i], out[6, i],
             out[7, i], out[8, i]) = v
            out[9, i], out[10, i] = e

    _LOOPS.update(two=two_loop, newsam=newsam_loop, sturm=sturm_loop)
    return _LOOPS


def solve_compiled(F: np.ndarray, p1: np.ndarray, p2: np.ndarray, s: Any, request: Request
                   ) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """The fields of the kernel record for the batch ``F`` (unvalidated entries: they are
    checked here) and the indices left to the numpy path.

    Raises InputError as :func:`selfcal.focal.inputs.check_chunk`."""
    loops = _compile()
    n = F.shape[0]
    rows = F.reshape(n, 9)  # a view for a contiguous stack
    P1 = np.broadcast_to(p1, (n, 2))
    P2 = np.broadcast_to(p2, (n, 2))
    S = np.broadcast_to(np.asarray(s, dtype=np.float64), (n,))
    status = np.empty(n, dtype=np.int8)
    t = request.threshold
    if request.shared_focal:
        extra = NEWSAM_SCORES if request.method == "newsam" else STURM_SCORES
        names = SharedValues._fields[:_SHARED] + extra
        out = np.empty((len(names), n))
        loop = loops[request.method]
        loop(rows, P1, P2, S, t, out, status)
    else:
        names = TwoFocalValues._fields[:_TWO]
        out = np.empty((len(names), n))
        loops["two"](rows, P1, P2, S, request.method == "newsam", t, out, status)
    if np.any(status == 1):
        require_finite(F, "F")
    if np.any(status == 2):
        inputs.raise_rank3(F)
    fields = {}
    for k, name in enumerate(names):
        if name == "code":
            with np.errstate(invalid="ignore"):  # items left to numpy hold garbage here
                fields[name] = out[k].astype(np.int8)
        elif name in ("far", "linear"):
            fields[name] = out[k] != 0.0
        else:
            fields[name] = out[k]
    return fields, np.flatnonzero(status)
