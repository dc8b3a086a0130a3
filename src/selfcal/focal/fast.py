"""The optional compiled path (``pip install selfcal[fast]``, numba): a batch in one loop
over its matrices, each matrix's validation, conditioning, closed form, classification and
re-solve at its estimate in registers, several matrices per instruction; one F through the
same loop.

Nothing here is a second implementation: numba compiles the same kernel functions the numpy
and float paths run (:mod:`~selfcal.focal.conditioning`, :mod:`~selfcal.focal._svd`, the
method modules, the cores and outcome decisions of :mod:`~selfcal.focal.classify`) with a
scalar back end, so the results equal the numpy path's to rounding (the tests hold them to
1e-12). The loops (:mod:`~selfcal.focal._loops`) run in blocks of matrices copied into a
local buffer and solved into another, and write the result's arrays directly (the code as
int8, the flags as bool, the scale used). numba keeps their machine code in its on-disk
cache, so the compilation (about a minute per method) is paid once per machine and kernel
version, not per process. Matrices that need power steps or LAPACK (a rank-3 F) are handed
back to the numpy or float path, as are all calls when numba is not installed, batches below
:data:`MIN_BATCH`, and everything when the environment variable ``SELFCAL_NUMBA=0`` is set.
One F per call runs compiled from the first call with ``SELFCAL_NUMBA=1``, and by
default from the :data:`SWITCH_CALLS`-th one-F call of its method in the process (where
numba can cache; calls made under ``SELFCAL_NUMBA=0`` or ``1`` are not counted): see
:func:`single_enabled`. The compiled kernel's results equal the float path's to 1e-12, not
to the last bit, so the same F can differ in its last digits before and after the switch.
"""

from __future__ import annotations

import functools
import os
from typing import Any

import numpy as np

from ..validation import require_finite
from . import inputs
from .classify import NEWSAM_SCORES, OK, STURM_SCORES, Request, SharedValues, TwoFocalValues

__all__ = ["MIN_BATCH", "SWITCH_CALLS", "available", "enabled", "single_available",
           "single_enabled", "solve_compiled", "solve_single"]

#: Batches below this run on numpy: the one-time compilation (seconds) would dominate.
MIN_BATCH = 100_000
#: By default one F per call runs the compiled kernel of its method from this call of the
#: process on: by then the float path has taken about what the switch costs once (numba's
#: import and the kernel's load from its cache, ~0.3 s), so a process pays at most about
#: twice the better of the two choices, and one that solves a few F (the CLI) never imports
#: numba. After the switch one F takes ~13 us instead of 30-55 us.
SWITCH_CALLS = 10_000
_TWO = len(TwoFocalValues._fields) - 4  # the float values (no code, far, scale, sv)
_SHARED = len(SharedValues._fields) - 4 - len(NEWSAM_SCORES) - len(STURM_SCORES)


@functools.cache
def available() -> bool:
    """Whether numba can be imported (asked once per process)."""
    try:
        import numba  # noqa: F401
    except ImportError:
        return False
    return True


# os.environ.get of a missing variable raises and catches a KeyError (1 us, a tenth of one
# F's call); the bytes mapping behind os.environ answers in 50 ns and follows its updates
_ENV = getattr(os.environ, "_data", None)
if _ENV is not None:
    _KEY: Any = os.environ.encodekey("SELFCAL_NUMBA")  # type: ignore[attr-defined]
    _OFF: Any = os.environ.encodevalue("0")  # type: ignore[attr-defined]
    _ON: Any = os.environ.encodevalue("1")  # type: ignore[attr-defined]
else:  # another platform's os.environ: its own get
    _KEY, _OFF, _ON = "SELFCAL_NUMBA", "0", "1"


def _setting() -> Any:
    """``SELFCAL_NUMBA`` as the environment holds it (``_ON``, ``_OFF``, other or None), read
    at every call."""
    return _ENV.get(_KEY) if _ENV is not None else os.environ.get(_KEY)


def enabled(n: int) -> bool:
    """Whether a batch of ``n`` runs compiled."""
    return n >= MIN_BATCH and _setting() != _OFF and available()


def single_available() -> bool:
    """Whether one F per call can run compiled: numba is installed and can keep the loops in
    its on-disk cache (else each process would compile them for seconds before its first
    F)."""
    return available() and _module().CACHED


_KEYS = {(False, "newsam"): "two_newsam", (False, "bougnoux"): "two_bougnoux",
         (True, "newsam"): "newsam", (True, "sturm"): "sturm"}
_CALLS = dict.fromkeys(_KEYS.values(), 0)  # one-F calls of each method in this process


def single_enabled(request: Request) -> bool:
    """Whether this one-F call of ``request`` runs compiled (each call counts): with
    ``SELFCAL_NUMBA=1`` always, with ``SELFCAL_NUMBA=0`` never, by default from the
    :data:`SWITCH_CALLS`-th call of its method in this process on; in every case only where
    :func:`single_available`. The first switch on a machine compiles the method's kernel
    (10-14 s, once per machine and kernel version, then kept in numba's cache)."""
    value = _setting()
    if value == _ON:
        return single_available()
    if value == _OFF:
        return False
    key = _KEYS[request.shared_focal, request.method]
    n = _CALLS[key] = _CALLS[key] + 1
    return n >= SWITCH_CALLS and single_available()


@functools.cache
def _module() -> Any:
    from . import _loops

    return _loops


def _names(request: Request) -> tuple[tuple[str, ...], str]:
    if request.shared_focal:
        extra = NEWSAM_SCORES if request.method == "newsam" else STURM_SCORES
        return SharedValues._fields[1:1 + _SHARED] + extra[:6], request.method
    return TwoFocalValues._fields[1:1 + _TWO], "two_" + request.method


def solve_compiled(F: np.ndarray, p1: np.ndarray, p2: np.ndarray, s: Any, request: Request,
                   auto_scale: bool) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray]:
    """The fields of the kernel record for the batch ``F`` (unvalidated entries: they are
    checked here), the indices left to the numpy path and those solved here whose re-solve
    at the estimate (``auto_scale``: far from the scale) is left to it.

    Raises InputError as :func:`selfcal.focal.inputs.unit_chunk` and
    :func:`selfcal.focal.inputs.raise_rank3`."""
    n = F.shape[0]
    names, key = _names(request)
    loop = _module().LOOPS[key]
    # one array type for every call (each type of argument is another compilation): a
    # principal point of shape (2,) or a scalar scale is one row for all items; S receives
    # the scale of each solution kept, the result's scale. The outputs are rows of two
    # blocks (float, byte): separate arrays of 10^6 fault in their 4 kB pages off the
    # kernel's 2 MB boundaries (~8 ns per F)
    block = np.empty((len(names) + 1, n))
    out, S = block[:-1], block[-1]
    flags = np.empty((3 if request.shared_focal and request.method == "newsam" else 2, n),
                     dtype=np.uint8)
    code, far = flags[0].view(np.int8), flags[1].view(bool)
    flag = flags[2].view(bool) if len(flags) == 3 else _NO_FLAG
    loop(_plain(F.reshape(n, 9)), _rows(p1), _rows(p2), _scale_row(s), request.threshold,
         auto_scale, S, out, code, far, flag, _NO_SV)
    low = code.min()
    if low < 0:
        if np.any(code == -2):
            require_finite(F, "F")
        if np.any(code == -3):
            inputs.raise_rank3(F, np.flatnonzero(code == -3))
    fields = dict(zip(names, out))
    fields["code"] = code
    fields["far"] = far
    fields["scale"] = S
    if flag.size:
        fields["linear"] = flag
    again = np.flatnonzero(code == 100)
    if again.size:
        code[again] = OK
    return fields, np.flatnonzero(code < 0) if low < 0 else _NONE, again


_NO_FLAG = np.empty(0, dtype=bool)  # (39)'s "linear" flag, for the other methods
_NONE = np.empty(0, dtype=np.intp)  # no item left to the numpy path (never written)


def _plain(a: np.ndarray) -> np.ndarray:
    """``a`` as the one array type the loops are compiled for: C-contiguous and writeable
    (numba compiles again, for a minute, for a strided, Fortran-ordered or read-only array,
    e.g. ``F[::2]``, ``F.T`` or a memory map; a copy costs microseconds)."""
    if a.flags.c_contiguous and a.flags.writeable:
        return a
    return np.array(a, order="C")


def _rows(p: np.ndarray) -> np.ndarray:
    """A principal point argument of the loops: (n, 2) or (1, 2), C-contiguous."""
    return _plain(p.reshape(1, 2) if p.ndim == 1 else p)


def _scale_row(s: Any) -> np.ndarray:
    """The scale argument of the loops: (n,) or, for one scale, (1,), float64 C-contiguous."""
    return _plain(np.asarray(s, dtype=np.float64).reshape(-1))


_NO_SV = np.empty((3, 0))


def solve_single(F: np.ndarray, p1: tuple[float, float], p2: tuple[float, float], s: float,
                 auto_scale: bool, request: Request) -> TwoFocalValues | SharedValues | None:
    """One F through the compiled block code of its method (the batch loop's, for one
    item): its kernel record, or None where the Python path must decide (an invalid F,
    which it rejects with its message, or one that needs power steps or LAPACK)."""
    kernel = _module().ONE[_KEYS[request.shared_focal, request.method]]
    out = kernel(_plain(F), p1[0], p1[1], p2[0], p2[1], s, request.threshold, auto_scale)
    v = out.tolist()  # scale, status, code, the float values, far, the method's scores, sv
    if v[1] != 0.0:
        return None
    # the record's fields from the list: a list built once and one tuple (a namedtuple's
    # own __new__, with its 14 to 20 arguments, costs twice as much here)
    n = _SHARED if request.shared_focal else _TWO
    rec = v[2:4 + n]  # code, the float values, far
    rec[0] = int(rec[0])
    rec[-1] = rec[-1] != 0.0
    rec += (v[0], out[-3:])  # the scale, the singular values
    if not request.shared_focal:
        return TwoFocalValues._make(rec)
    extra = v[4 + n:-3]  # the method's scores
    if request.method == "newsam":
        extra[-1] = extra[-1] != 0.0  # "linear"
        rec += extra
        rec += (None, None)
    else:
        rec += _NO_NEWSAM_SCORES
        rec += extra
    return SharedValues._make(rec)


_NO_NEWSAM_SCORES = (None,) * len(NEWSAM_SCORES)
