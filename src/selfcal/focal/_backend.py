"""Arithmetic back ends: the focal kernels are written once and run either on numpy arrays
(a chunk of a batch, elementwise) or on plain Python floats (a single F, where a numpy call
per operation would cost ~1 us each). Both follow IEEE semantics: division by zero gives
+-inf or NaN and the square root of a negative number NaN, never an exception.

``find``, ``take`` and ``scatter`` let a kernel compute a quantity only for the items of a
rare mask: on arrays the items are gathered, computed and written back (in place: scatter
into the kernel's own fresh arrays, or a ``copy``); on floats the quantity is computed and
selected as :func:`where` would (no branch)."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np

__all__ = ["NUMPY", "SCALAR", "Backend"]

_NAN = float("nan")
_INF = float("inf")


class Backend(NamedTuple):
    """The elementwise operations a kernel uses, and whether they act on arrays."""

    div: Callable[[Any, Any], Any]
    sqrt: Callable[[Any], Any]
    where: Callable[[Any, Any, Any], Any]
    maximum: Callable[[Any, Any], Any]
    copysign: Callable[[Any, Any], Any]
    isfinite: Callable[[Any], Any]
    logical_not: Callable[[Any], Any]
    find: Callable[[Any], Any]
    take: Callable[[Any, Any], Any]
    scatter: Callable[[Any, Any, Any], Any]
    copy: Callable[[Any], Any]
    nan: float
    array: bool


def _div(a: float, b: float) -> float:
    try:
        return a / b
    except ZeroDivisionError:
        if a != a or a == 0.0:
            return _NAN
        return math.copysign(_INF, a) * math.copysign(1.0, b)


def _sqrt(x: float) -> float:
    return math.sqrt(x) if x >= 0.0 else (x if x != x else _NAN)


def _where(mask: Any, a: Any, b: Any) -> Any:
    return a if mask else b


def _maximum(a: float, b: float) -> float:
    if a != a:  # NaN propagates, as in numpy.maximum
        return a
    if b != b:
        return b
    return a if a >= b else b


def _not(m: Any) -> bool:
    return not m


def _find(mask: Any) -> Any:
    return mask  # one item: its own mask is its "index"


def _take(x: Any, idx: Any) -> Any:
    return x


def _scatter(base: Any, idx: Any, values: Any) -> Any:
    return values if idx else base


def _copy(x: Any) -> Any:
    return x


def _find_array(mask: np.ndarray) -> np.ndarray:
    return mask.nonzero()[0]  # flatnonzero without its ravel (a chunk's masks are 1-d)


def _take_array(x: Any, idx: np.ndarray) -> Any:
    """The items ``idx`` of a chunk quantity (a number is the same for every item)."""
    return x[idx] if isinstance(x, np.ndarray) and x.ndim else x


def _scatter_array(base: np.ndarray, idx: np.ndarray, values: Any) -> np.ndarray:
    """``base`` with ``values`` at ``idx``, in place: ``base`` must be the caller's own
    fresh array."""
    if idx.size:
        base[idx] = values
    return base


#: Elementwise operations on numpy arrays (call inside ``np.errstate(all="ignore")``).
NUMPY = Backend(div=np.divide, sqrt=np.sqrt, where=np.where, maximum=np.maximum,
                copysign=np.copysign, isfinite=np.isfinite, logical_not=np.logical_not,
                find=_find_array, take=_take_array, scatter=_scatter_array, copy=np.copy,
                nan=np.nan, array=True)

#: The same operations on Python floats.
SCALAR = Backend(div=_div, sqrt=_sqrt, where=_where, maximum=_maximum,
                 copysign=math.copysign, isfinite=math.isfinite, logical_not=_not,
                 find=_find, take=_take, scatter=_scatter, copy=_copy, nan=_NAN,
                 array=False)
