"""Validation of the focal entry points' inputs: one F on plain Python floats (no numpy
machinery on a batch of one), a batch by chunks inside the driver (finiteness, the
unit scaling share the chunk the kernels read anyway, and the rank-3 check uses the
cofactors the decomposition computes, so the stack is neither copied nor read again)."""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from ..errors import InputError
from ..validation import (
    MAX_PIXEL,
    NOT_RANK_TWO,
    as_float_array,
    rank_two_violation,
    real_float,
    require_finite,
)

__all__ = ["FocalInputs", "as_F", "clearly_rank3", "raise_rank3",
           "single_entries", "single_points", "threshold_value", "unit_chunk",
           "validate_inputs"]

_RANK3_LIMIT2 = NOT_RANK_TWO ** 2
_FLOAT64 = np.dtype(np.float64)


class FocalInputs(NamedTuple):
    """Validated inputs of one call.

    ``F`` the float64 array as given (``(3, 3)`` or ``(N, 3, 3)``; a batch is validated and
    unit-scaled chunk by chunk in :mod:`selfcal.focal.batching`); ``F9`` for a single F its
    nine entries divided by the largest magnitude (checked finite and not clearly rank 3;
    None for a batch);
    ``p1``, ``p2`` the principal points (``(x, y)`` floats for a single F, else arrays of
    shape (2,) or (N, 2)); ``scale`` in pixels; ``auto_scale`` when it was the default.
    """

    F: np.ndarray
    F9: list[float] | None
    p1: Any
    p2: Any
    scale: Any
    auto_scale: bool

    @property
    def batch(self) -> bool:
        """A stack (N, 3, 3), not one F."""
        return self.F.ndim == 3


def _rank3_error(where: str = "") -> InputError:
    return InputError(f"F: expected a rank-2 fundamental matrix, got rank 3{where} "
                      f"(|det F| / ||F||^3 > {NOT_RANK_TWO:g})")


def unit_chunk(F9: np.ndarray, F: np.ndarray, out: np.ndarray) -> None:
    """Check a chunk ``F9`` (9, m) of the stack ``F`` (any strides: a transposed view) finite
    and divide each matrix by its largest magnitude, into ``out`` (9, m) (the kernels square
    entries; F is defined up to scale, so 1e-200 F and 1e160 F must not under- or overflow).
    Raises InputError naming the bad entries. ``out`` is the caller's buffer, reused chunk after
    chunk: a fresh (9, m) array per chunk costs more than the arithmetic (page faults)."""
    np.copyto(out, F9)  # the one strided read (it costs more than the arithmetic)
    top = np.maximum(out.max(axis=0), -out.min(axis=0))  # NaN propagates, inf reaches it
    if not np.isfinite(top).all():
        require_finite(F, "F")
    np.divide(out, np.where(top > 0.0, top, 1.0), out=out)


def clearly_rank3(a11: Any, a12: Any, a13: Any, a21: Any, a22: Any, a23: Any, a31: Any,
                  a32: Any, a33: Any) -> Any:
    """``|det F| / ||F||_F^3 > NOT_RANK_TWO`` from a cofactor determinant (floats or
    arrays; F unit-scaled so that nothing overflows)."""
    det = (a11 * (a22 * a33 - a23 * a32) + a12 * (a23 * a31 - a21 * a33)
           + a13 * (a21 * a32 - a22 * a31))
    n2 = (a11 * a11 + a12 * a12 + a13 * a13 + a21 * a21 + a22 * a22 + a23 * a23
          + a31 * a31 + a32 * a32 + a33 * a33)
    return det * det > _RANK3_LIMIT2 * (n2 * n2 * n2)


def raise_rank3(F: np.ndarray, found: np.ndarray | None = None) -> None:
    """Raise the InputError naming the items of the stack ``F`` that are clearly rank 3
    (``found``: those a kernel found, where LAPACK's determinant, on the boundary, finds
    none)."""
    bad = np.flatnonzero(rank_two_violation(F) > NOT_RANK_TWO)
    if not bad.size and found is not None:
        bad = np.asarray(found)
    raise _rank3_error(f" at indices {bad[:10].tolist()}")


def _single_F(F: np.ndarray) -> list[float]:
    F9 = F.ravel().tolist()
    if not all(map(math.isfinite, F9)):
        require_finite(F, "F")
    top = max(map(abs, F9))
    if top > 0.0:
        F9 = [x / top for x in F9]
    if clearly_rank3(*F9):
        raise _rank3_error()
    return F9


def _point(p: object, name: str, n: int | None) -> np.ndarray:
    a = require_finite(as_float_array(p, name), name)
    want = "(2,)" if n is None else f"(2,) or ({n}, 2)"
    if not (a.shape == (2,) or (a.ndim == 2 and a.shape[1] == 2 and n is not None
                                and a.shape[0] == n)):
        raise InputError(f"{name}: expected a principal point of shape {want}, got shape "
                         f"{a.shape}")
    # pixels: beyond a sensor's size the conditioning's squares would overflow (3e154 px
    # was reported as a rank-1 F)
    top = float(np.abs(a).max())
    if top > MAX_PIXEL:
        raise InputError(f"{name}: expected pixel coordinates within +-{MAX_PIXEL:g}, got "
                         f"{top:.3g}")
    return a


#: The number types of a principal point that skip the array check (not bool).
_PLAIN = frozenset((float, int, np.float64))


def _point_floats(p: object, name: str) -> tuple[float, float]:
    """A principal point of a single F as two floats (plain Python on the common inputs)."""
    if type(p) in (tuple, list) and len(p) == 2:  # type: ignore[arg-type]
        x, y = p  # type: ignore[misc]
        # plain numbers only (float() would also take "320" and True, which the array check
        # refuses, as a batch does); other number types take the array check
        if (type(x) in _PLAIN and type(y) in _PLAIN and abs(x) <= MAX_PIXEL
                and abs(y) <= MAX_PIXEL):
            x, y = float(x), float(y)
            if math.isfinite(x) and math.isfinite(y):
                return x, y
    a = _point(p, name, None)
    return float(a[0]), float(a[1])


def _half_diagonal(x1: float, y1: float, x2: float, y2: float) -> float:
    """The default scale of one pair of principal points, with the arithmetic of a batch's
    (sqrt of squares, so that one F and the same F in a batch get the same scale to the
    last bit; hypot only where the squares overflow)."""
    d = 0.5 * (math.sqrt(x1 * x1 + y1 * y1) + math.sqrt(x2 * x2 + y2 * y2))
    return d if d < math.inf else 0.5 * (math.hypot(x1, y1) + math.hypot(x2, y2))


def _scale_batch(scale: object, p1: np.ndarray, p2: np.ndarray, n: int) -> Any:
    if scale is None:
        # half the image diagonal when the principal points are at the image centres
        if p1.ndim == 1 and p2.ndim == 1:
            d = _half_diagonal(float(p1[0]), float(p1[1]), float(p2[0]), float(p2[1]))
            return d if d > 0 else 1.0
        # sqrt of squares: pixel values cannot overflow, and np.hypot is 3x slower here
        d = 0.5 * (np.sqrt(p1[..., 0] ** 2 + p1[..., 1] ** 2)
                   + np.sqrt(p2[..., 0] ** 2 + p2[..., 1] ** 2))
        return np.where(d > 0, d, 1.0)
    return _explicit_scale(scale, n)


def _explicit_scale(scale: object, n: int | None) -> Any:
    # the common case in plain Python; anything else (NaN, inf, a huge integer, an array)
    # takes the array checks
    if n is None and type(scale) in (int, float) and 0 < scale < 2.0 ** 53:  # type: ignore[operator]
        return float(scale)  # type: ignore[arg-type]
    a = require_finite(as_float_array(scale, "scale"), "scale")
    if not (a.shape == () or (n is not None and a.shape == (n,))):
        want = "a number" if n is None else f"a number or an array of shape ({n},)"
        raise InputError(f"scale: expected {want}, got shape {a.shape}")
    if np.any(a <= 0):
        raise InputError("scale: expected positive values (pixels), got a value <= 0")
    return float(a) if a.shape == () else a


def single_entries(F: np.ndarray) -> list[float]:
    """The nine entries of one F divided by the largest magnitude, checked finite and not
    clearly rank 3 (InputError otherwise)."""
    return _single_F(F)


def single_points(principal_point1: object, principal_point2: object, scale: object,
                  names: tuple[str, str]) -> tuple[tuple[float, float], tuple[float, float],
                                                    float, bool]:
    """The principal points of one F as floats, its scale (default: half the sum of their
    distances from the origin, 1 if that is 0) and whether it is the default."""
    p1 = _point_floats(principal_point1, names[0])
    p2 = _point_floats(principal_point2, names[1])
    if scale is None:
        d = _half_diagonal(p1[0], p1[1], p2[0], p2[1])
        return p1, p2, d if d > 0 else 1.0, True
    return p1, p2, _explicit_scale(scale, None), False


def as_F(F: object) -> np.ndarray:
    """F as a float64 array (no copy when it is one already; as_float_array costs ~1 us)."""
    if type(F) is np.ndarray and F.dtype is _FLOAT64:
        return F
    return as_float_array(F, "F")


def validate_inputs(F: object, principal_point1: object, principal_point2: object,
                    scale: object, names: tuple[str, str] = ("principal_point1",
                                                             "principal_point2")
                    ) -> FocalInputs:
    """Check F's shape, the principal points and the scale, and a single F's entries (a
    batch's are checked by chunk, :func:`unit_chunk`)."""
    Fa = as_F(F)
    if Fa.shape == (3, 3):
        p1, p2, s, auto = single_points(principal_point1, principal_point2, scale, names)
        return FocalInputs(Fa, _single_F(Fa), p1, p2, s, auto)
    if Fa.ndim != 3 or Fa.shape[1:] != (3, 3):
        raise InputError(f"F: expected an array of shape (3, 3) or (N, 3, 3), got shape "
                         f"{Fa.shape}")
    if Fa.shape[0] == 0:
        raise InputError("F: expected at least one matrix, got an empty batch")
    n = Fa.shape[0]
    a1 = _point(principal_point1, names[0], n)
    a2 = _point(principal_point2, names[1], n)
    return FocalInputs(Fa, None, a1, a2, _scale_batch(scale, a1, a2, n), scale is None)


def threshold_value(value: object, default: float) -> float:
    """A degeneracy threshold: a finite number >= 0, or ``default`` for None."""
    if value is None:
        return default
    t = real_float(value, "threshold", "a number >= 0")
    if not math.isfinite(t) or t < 0:
        raise InputError(f"threshold: expected a finite number >= 0, got {value!r}")
    return t
