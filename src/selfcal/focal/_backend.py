"""Arithmetic back ends: the focal kernels are written once and run either on numpy arrays
(a chunk of a batch, elementwise) or on plain Python floats (a single F, where a numpy call
per operation would cost ~1 us each). Both follow IEEE semantics: division by zero gives
+-inf or NaN and the square root of a negative number NaN, never an exception."""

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


#: Elementwise operations on numpy arrays (call inside ``np.errstate(all="ignore")``).
NUMPY = Backend(div=np.divide, sqrt=np.sqrt, where=np.where, maximum=np.maximum,
                copysign=np.copysign, isfinite=np.isfinite, logical_not=np.logical_not,
                nan=np.nan, array=True)

#: The same operations on Python floats.
SCALAR = Backend(div=_div, sqrt=_sqrt, where=_where, maximum=_maximum,
                 copysign=math.copysign, isfinite=math.isfinite, logical_not=_not,
                 nan=_NAN, array=False)
