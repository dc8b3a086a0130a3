"""The driver: one F (:func:`solve_one`: on Python floats, compiled where
:func:`selfcal.focal.fast.single_enabled` says so), a
batch ``(N, 3, 3)`` elementwise in chunks of :data:`CHUNK` matrices (numpy, no Python
loop over N; compiled from 10^5 matrices when numba is installed), each chunk validated as
it is read (:func:`~selfcal.focal.inputs.unit_chunk`,
:func:`~selfcal.focal.inputs.clearly_rank3`); with the default scale, one more
pass at the estimate where it is far from the scale."""

from __future__ import annotations

from typing import Any

import numpy as np

from . import fast
from ._backend import NUMPY, SCALAR
from .classify import OK, PENDING, Request, SharedValues, TwoFocalValues, evaluate
from .conditioning import prepare
from .inputs import (
    FocalInputs,
    clearly_rank3,
    raise_rank3,
    single_entries,
    unit_chunk,
)

__all__ = ["CHUNK", "solve", "solve_floats", "solve_one"]

#: Matrices per elementwise pass: a chunk runs ~500 numpy operations, whose fixed cost per
#: call 16384 amortizes better than 8192 (5-8 % faster, shared methods, 10^5 and 10^6 F;
#: 32768 is slower again: the working set leaves the L2 cache).
CHUNK = 16384

Values = TwoFocalValues | SharedValues


def _estimate_scale(v: Values, idx: Any = None) -> Any:
    """The estimated focal length (geometric mean of the two), the scale to re-solve at;
    of the items ``idx`` of a batch (only the estimate is gathered, not the whole record)."""
    if isinstance(v, SharedValues):
        return v.f if idx is None else v.f[idx]
    if idx is None:
        return (v.f1 * v.f2) ** 0.5
    return np.sqrt(v.f1[idx] * v.f2[idx])


def solve_one(F: np.ndarray, p1: tuple[float, float], p2: tuple[float, float], s: float,
              auto_scale: bool, request: Request) -> Values:
    """The record of one F (a float64 (3, 3) array, entries not yet checked) with validated
    principal points and scale: compiled where :func:`selfcal.focal.fast.single_enabled`
    and the kernel decides, else on Python floats."""
    if fast.single_enabled(request):  # the kernel checks the entries
        v = fast.solve_single(F, p1, p2, s, auto_scale, request)
        if v is not None:
            return v
    # invalid entries (InputError), or the kernel left it (power steps or LAPACK)
    return solve_floats(single_entries(F), p1, p2, s, auto_scale, request)


def solve_floats(F9: list[float], p1: tuple[float, float], p2: tuple[float, float], s: float,
                 auto_scale: bool, request: Request) -> Values:
    """The record of one F from its checked, unit-scaled entries, on Python floats; with
    the default scale (``auto_scale``) solved again at the estimate where it is far."""
    p1x, p1y = p1
    p2x, p2y = p2
    v = evaluate(SCALAR, prepare(SCALAR, F9, p1x, p1y, p2x, p2y, s), F9, s, request)
    if auto_scale and v.code == OK and v.far:
        s = _estimate_scale(v)
        again = evaluate(SCALAR, prepare(SCALAR, F9, p1x, p1y, p2x, p2y, s), F9, s, request)
        if again.code == OK:
            v = again
    return v


def _columns(p: np.ndarray) -> list[Any]:
    if p.ndim == 1:
        return [float(p[0]), float(p[1])]
    return [np.ascontiguousarray(p[:, 0]), np.ascontiguousarray(p[:, 1])]


def _dtype(name: str, x: Any) -> Any:
    if name == "code":
        return np.int8
    return bool if np.asarray(x).dtype == bool else np.float64


def _solve_chunks(F: np.ndarray, p1: np.ndarray, p2: np.ndarray, s: Any, request: Request,
                  compiled: bool, auto_scale: bool = False) -> tuple[Values, Any]:
    """The kernel record of a batch: compiled when ``compiled``, the items it leaves (and
    everything otherwise) on numpy; and the items whose re-solve at the estimate is still
    to be done (``auto_scale``: all of them on numpy; the compiled loop does its own)."""
    if not compiled:
        return _solve_numpy(F, p1, p2, s, request), None
    fields, rest, again = fast.solve_compiled(F, p1, p2, s, request, auto_scale)
    if rest.size:
        sv = fields["scale"]
        v = _solve_numpy(F[rest], p1 if p1.ndim == 1 else p1[rest],
                         p2 if p2.ndim == 1 else p2[rest], s if np.ndim(s) == 0 else sv[rest],
                         request)
        for k, a in fields.items():
            a[rest] = getattr(v, k)
        again = np.union1d(again, rest)
    kind = SharedValues if request.shared_focal else TwoFocalValues
    return kind(**fields), again


def _outputs(v: Values, n: int) -> dict[str, np.ndarray]:
    """Arrays of ``n`` for the fields of the chunk record ``v``, the scale included: the
    float ones rows of one block, as the compiled loops write them. Separate arrays of 10^6 each
    start and end off the kernel's 2 MB page boundaries, and their 4 kB pages faulted in
    cost ~20 ns per F (measured: 9300 faults per call of 10^6 against ~300)."""
    kinds = {k: _dtype(k, x) for k, x in v._asdict().items() if x is not None}
    floats = [k for k, d in kinds.items() if d is np.float64]
    block = np.empty((len(floats), n))
    out = dict(zip(floats, block))
    out.update((k, np.empty(n, dtype=d)) for k, d in kinds.items() if d is not np.float64)
    return out


def _solve_numpy(F: np.ndarray, p1: np.ndarray, p2: np.ndarray, s: Any, request: Request,
                 defer: bool = True) -> Values:
    """The kernel record of a batch on numpy, chunk by chunk; the possibly degenerate items
    of every chunk are classified together at the end (``defer``)."""
    n = F.shape[0]
    Fv = F.reshape(n, 9)
    cols = _columns(p1) + _columns(p2)
    sv = float(s) if np.ndim(s) == 0 else np.ascontiguousarray(s, dtype=np.float64)
    out: dict[str, np.ndarray] = {}
    buf = np.empty((9, min(n, CHUNK)))
    with np.errstate(all="ignore"):
        for start in range(0, n, CHUNK):
            sl = slice(start, min(start + CHUNK, n))
            F9 = buf[:, :sl.stop - start]  # this chunk's unit-scaled rows (the transpose)
            unit_chunk(Fv[sl].T, F, F9)
            args = [c if isinstance(c, float) else c[sl] for c in cols]
            s_sl = sv if isinstance(sv, float) else sv[sl]
            # the check of the other paths, on the unit-scaled entries: the conditioned
            # frame's determinant loses up to all its digits where F's entries are not
            # balanced for pixels (|pp| far from the scale), both ways
            bad = np.flatnonzero(clearly_rank3(*F9))
            if bad.size:
                raise_rank3(F, start + bad)
            c = prepare(NUMPY, F9, *args, s_sl)
            v = evaluate(NUMPY, c, F9, s_sl, request, defer=defer)
            if not out:
                out = _outputs(v, n)
            for k, a in out.items():
                a[sl] = getattr(v, k)
    pending = np.flatnonzero(out["code"] == PENDING) if defer else ()
    if len(pending):
        again = _solve_numpy(F[pending], p1 if p1.ndim == 1 else p1[pending],
                             p2 if p2.ndim == 1 else p2[pending],
                             sv if isinstance(sv, float) else sv[pending], request, False)
        for k, a in out.items():
            a[pending] = getattr(again, k)
    return type(v)(**out)


def solve(inputs: FocalInputs, request: Request) -> Values:
    """Estimates, scores and outcome codes for validated ``inputs`` (floats for one F, arrays
    of shape (N,) for a batch)."""
    if not inputs.batch:
        assert inputs.F9 is not None  # validate_inputs checked the entries
        return solve_floats(inputs.F9, inputs.p1, inputs.p2, inputs.scale, inputs.auto_scale,
                            request)
    F, p1, p2 = inputs.F, inputs.p1, inputs.p2
    compiled = fast.enabled(F.shape[0])  # the re-solve below too, whatever its size
    v, pending = _solve_chunks(F, p1, p2, inputs.scale, request, compiled, inputs.auto_scale)
    if inputs.auto_scale:
        if pending is None:
            far = np.flatnonzero(v.far & (v.code == OK))
        else:  # the compiled loop re-solved all but these
            far = pending[v.far[pending] & (v.code[pending] == OK)]
        if far.size:
            again, _ = _solve_chunks(F[far], p1 if p1.ndim == 1 else p1[far],
                                     p2 if p2.ndim == 1 else p2[far], _estimate_scale(v, far),
                                     request, compiled)
            good = again.code == OK
            every = bool(good.all())  # the usual case: no second gather per field
            keep = far if every else far[good]
            for k, x in v._asdict().items():
                if isinstance(x, np.ndarray):
                    y = getattr(again, k)
                    x[keep] = y if every else y[good]
    return v
