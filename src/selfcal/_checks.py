"""Input validation shared by every public function: one place that turns bad input into a
clear :class:`~selfcal.errors.InputError` instead of a crash deep inside numpy."""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from .errors import InputError


def _describe(a: object) -> str:
    if isinstance(a, np.ndarray):
        return f"an array of shape {a.shape} and dtype {a.dtype}"
    return f"{type(a).__name__}"


def as_float_array(a: object, name: str) -> np.ndarray:
    """Convert to a float64 array or raise InputError naming ``name``."""
    try:
        arr = np.asarray(a, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name}: expected numbers, got {_describe(a)} ({exc})") from None
    return arr


def require_finite(arr: np.ndarray, name: str) -> np.ndarray:
    # min and max propagate NaN and reach inf: no boolean temporary on the common path
    if arr.size and np.isfinite(arr.min()) and np.isfinite(arr.max()):
        return arr
    if not np.all(np.isfinite(arr)):
        bad = int(np.count_nonzero(~np.isfinite(arr)))
        raise InputError(f"{name}: expected finite values, got {bad} NaN or inf entries")
    return arr


def as_matrix(a: object, name: str, shape: tuple[int, int] = (3, 3), *, batch: bool = False
              ) -> np.ndarray:
    """A finite ``shape`` matrix, or with ``batch=True`` also a stack ``(N, *shape)``."""
    arr = as_float_array(a, name)
    ok = arr.shape == shape or (batch and arr.ndim == 3 and arr.shape[1:] == shape)
    if not ok:
        want = f"{shape}" + (f" or (N, {shape[0]}, {shape[1]})" if batch else "")
        raise InputError(f"{name}: expected an array of shape {want}, got shape {arr.shape}")
    if batch and arr.ndim == 3 and arr.shape[0] == 0:
        raise InputError(f"{name}: expected at least one matrix, got an empty batch")
    return require_finite(arr, name)


def as_matrices(a: object, name: str, min_count: int = 1) -> np.ndarray:
    """A stack ``(N, 3, 3)`` of finite matrices from a sequence or array, N >= min_count."""
    if isinstance(a, Iterable) and not isinstance(a, np.ndarray):
        a = list(a)
    arr = as_float_array(a, name)
    if arr.ndim == 2 and arr.shape == (3, 3):
        arr = arr[None]
    if arr.ndim != 3 or arr.shape[1:] != (3, 3):
        raise InputError(f"{name}: expected a sequence of (3, 3) matrices, got shape {arr.shape}")
    if arr.shape[0] < min_count:
        raise InputError(f"{name}: expected at least {min_count} matrices, got {arr.shape[0]}")
    return require_finite(arr, name)


def as_points(a: object, name: str, min_count: int = 1, dim: int = 2) -> np.ndarray:
    """Finite points as an ``(N, dim)`` array; ``(N, dim+1)`` homogeneous input is dehomogenized."""
    arr = as_float_array(a, name)
    if arr.ndim == 2 and arr.shape[1] == dim + 1 and arr.shape[0] != dim:
        require_finite(arr, name)
        w = arr[:, dim:]
        if np.any(np.abs(w) < 1e-300):
            raise InputError(f"{name}: homogeneous points with zero last coordinate")
        arr = arr[:, :dim] / w
    if arr.ndim != 2 or arr.shape[1] != dim:
        raise InputError(f"{name}: expected an array of shape (N, {dim}), got shape {arr.shape}")
    if arr.shape[0] < min_count:
        raise InputError(f"{name}: expected at least {min_count} points, got {arr.shape[0]}")
    return require_finite(arr, name)


def as_point_pair(x1: object, x2: object, min_count: int, dim: int = 2
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Two matching point arrays of the same length."""
    a = as_points(x1, "x1", min_count, dim)
    b = as_points(x2, "x2", min_count, dim)
    if a.shape[0] != b.shape[0]:
        raise InputError(
            f"x1 and x2: expected the same number of points, got {a.shape[0]} and {b.shape[0]}")
    return a, b


def as_vector(a: object, name: str, size: int) -> np.ndarray:
    arr = as_float_array(a, name).reshape(-1) if np.ndim(a) <= 1 else as_float_array(a, name)
    if arr.shape != (size,):
        raise InputError(f"{name}: expected {size} numbers, got shape {np.shape(a)}")
    return require_finite(arr, name)


def as_positive(value: object, name: str) -> float:
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise InputError(f"{name}: expected a positive number, got {value!r}") from None
    if not np.isfinite(v) or v <= 0:
        raise InputError(f"{name}: expected a positive finite number, got {value!r}")
    return v


def as_probability(value: object, name: str) -> float:
    """A float strictly between 0 and 1, else InputError.
    """
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise InputError(f"{name}: expected a number in (0, 1), got {value!r}") from None
    if not (0.0 < v < 1.0):
        raise InputError(f"{name}: expected a number strictly between 0 and 1, got {value!r}")
    return v


def as_count(value: object, name: str) -> int:
    """A positive integer (Python or numpy int, not bool), else InputError.
    """
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise InputError(f"{name}: expected a positive integer, got {value!r}")
    if value < 1:
        raise InputError(f"{name}: expected a positive integer, got {value!r}")
    return int(value)


def choice(value: str, name: str, options: Iterable[str]) -> str:
    opts = tuple(options)
    if value not in opts:
        raise InputError(f"{name}: expected one of {', '.join(map(repr, opts))}, got {value!r}")
    return value


def as_rng(rng: np.random.Generator | int | None) -> np.random.Generator:
    """The one way to turn the ``rng`` argument into a Generator (never a global seed)."""
    if isinstance(rng, np.random.Generator):
        return rng
    if rng is None or isinstance(rng, (int, np.integer)):
        return np.random.default_rng(rng)
    raise InputError(f"rng: expected a numpy Generator, an int seed or None, got {rng!r}")
