"""Input validation shared by every public function: one place that turns bad input into a
clear :class:`~selfcal.errors.InputError` instead of a crash deep inside numpy."""

from __future__ import annotations

import numbers
from collections.abc import Iterable

import numpy as np

from .errors import InputError


def _describe(a: object) -> str:
    if isinstance(a, np.ndarray):
        return f"an array of shape {a.shape} and dtype {a.dtype}"
    return f"{type(a).__name__}"


#: A 3x3 matrix with ``|det F| / ||F||_F^3`` above this is not a fundamental matrix: its
#: third singular value is several % of the first. An 8-point estimate without rank
#: enforcement sits near 1e-4, a unit F with 3 % noise on every entry below 0.04, the
#: identity at 0.19. A gross check only: half of all Gaussian random matrices pass it.
NOT_RANK_TWO = 0.05
#: The one relative singular-value tolerance of selfcal's exact rank tests: a singular value
#: ``s[k] <= RANK_TOL * s[0]`` counts as zero. Exact data gives ~1e-16; 1e-10 leaves six
#: orders of magnitude for accumulated rounding and keeps genuinely small but non-zero
#: values (a rotation of 1e-6 rad) as non-zero. Used for F (rank 1 refused), for the 8-point
#: and DLT systems, and for the stacked calibration systems.
RANK_TOL = 1e-10


def rank_two_violation(F: np.ndarray) -> np.ndarray:
    """``|det F| / ||F||_F^3`` of a matrix or a stack (0 for rank 2; at most 3^-1.5)."""
    top = np.abs(F).max(axis=(-2, -1), keepdims=True)
    F = F / np.where(top > 0, top, 1.0)  # scale-free, so no overflow for huge entries
    n = np.linalg.norm(F, axis=(-2, -1))
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(n > 0, np.abs(np.linalg.det(F)) / n**3, 0.0)


def unit_max(M: np.ndarray) -> np.ndarray:
    """``M / max|M|`` (unchanged when zero): the scale-free copy every "any scale" input is
    reduced to before products that could overflow or underflow."""
    top = float(np.abs(M).max()) if M.size else 0.0
    return M / top if top > 0 else M


def as_fundamental(F: object, name: str = "F", *, allow_zero: bool = False) -> np.ndarray:
    """A finite 3x3 matrix of rank 2 (one policy for every function taking an F).

    Raises InputError for a rank-1 matrix and for a matrix that is clearly of rank 3
    (:data:`NOT_RANK_TWO`); the zero matrix too, unless ``allow_zero`` (the exact "F" of a
    pure rotation, which calibrators report as a degenerate configuration).
    """
    A = as_matrix(F, name)
    top = float(np.abs(A).max())
    if top == 0:
        if allow_zero:
            return A
        raise InputError(f"{name}: expected a fundamental matrix, got the zero matrix "
                         "(a purely rotating camera has no F; use its homographies)")
    s = np.linalg.svd(A / top, compute_uv=False)
    if s[1] <= RANK_TOL * s[0]:
        raise InputError(f"{name}: expected rank 2, got a rank-deficient F (rank 1)")
    v = float(rank_two_violation(A))
    if v > NOT_RANK_TWO:
        raise InputError(f"{name}: expected a rank-2 fundamental matrix, got rank 3 "
                         f"(|det F| / ||F||^3 = {v:.3g} > {NOT_RANK_TWO:g}; s3/s1 = "
                         f"{s[2] / s[0]:.3g})")
    return A


def as_fundamentals(Fs: object, name: str = "Fs", min_count: int = 1) -> np.ndarray:
    """A stack ``(N, 3, 3)`` of fundamental matrices (each checked by :func:`as_fundamental`),
    N >= ``min_count``."""
    arr = as_matrices(Fs, name, min_count=min_count)
    for i, F in enumerate(arr):
        as_fundamental(F, f"{name}[{i}]")
    return arr


def as_intrinsics(K: object, name: str = "K") -> np.ndarray:
    """A finite upper-triangular 3x3 with a positive diagonal, scaled to ``K[2, 2] = 1``."""
    A = as_matrix(K, name)
    if abs(A[2, 2]) < 1e-300:
        raise InputError(f"{name}: expected K[2, 2] != 0")
    A = A / A[2, 2]
    if np.any(np.abs(np.tril(A, -1)) > 1e-9 * np.abs(A).max()):
        raise InputError(f"{name}: expected an upper-triangular intrinsic matrix")
    if A[0, 0] <= 0 or A[1, 1] <= 0:
        raise InputError(f"{name}: expected positive focal lengths, got fx = {A[0, 0]:g}, "
                         f"fy = {A[1, 1]:g}")
    return A


def as_float_array(a: object, name: str) -> np.ndarray:
    """Convert real numbers (floats or integers) to a float64 array, or raise InputError
    naming ``name``: complex values (whose imaginary part would be dropped), booleans,
    strings and other objects are refused."""
    try:
        raw = np.asarray(a)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name}: expected numbers, got {_describe(a)} ({exc})") from None
    if raw.dtype.kind == "O":
        raw = _real_objects(raw, a, name)
    if raw.dtype.kind not in "fiu":
        what = {"c": "complex numbers", "b": "booleans", "U": "strings", "S": "bytes",
                "O": "Python objects (a ragged or mixed sequence?)"}.get(raw.dtype.kind,
                                                                        f"dtype {raw.dtype}")
        raise InputError(f"{name}: expected numbers (real), got {what} ({_describe(a)})")
    with np.errstate(over="ignore"):  # float128 beyond float64 becomes inf: refused later
        return raw.astype(np.float64, copy=False)


def _real_objects(raw: np.ndarray, a: object, name: str) -> np.ndarray:
    """An object array whose items are all real numbers (Python integers beyond int64, which
    numpy keeps as objects, or Fractions) as float64; any other object array unchanged."""
    items = raw.ravel()
    if not items.size or not all(isinstance(x, numbers.Real)
                                 and not isinstance(x, (bool, np.timedelta64))
                                 for x in items):
        return raw
    try:
        with np.errstate(over="ignore"):  # a long double beyond float64: inf, refused later
            return raw.astype(np.float64)
    except OverflowError:
        raise InputError(f"{name}: expected numbers within float64's range (|x| < 1.8e308), "
                         f"got an integer too large ({_describe(a)})") from None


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


#: Largest accepted magnitude of a point coordinate (pixels): products of two coordinates and
#: a unit-scale matrix (epipolar residuals, squared distances) must stay finite in float64.
MAX_COORDINATE = 1e100
#: Largest accepted pixel coordinate or intrinsic entry where pixels meet a camera model
#: (tracks, initial K of the bundle adjustment): no sensor is a billion pixels wide, and the
#: reprojection of rays needs products of four normalized coordinates to stay finite.
MAX_PIXEL = 1e9


def as_points(a: object, name: str, min_count: int = 1, dim: int = 2) -> np.ndarray:
    """Finite points as an ``(N, dim)`` array; ``(N, dim+1)`` homogeneous input is dehomogenized
    and OpenCV's ``(N, 1, dim)`` layout is accepted."""
    arr = as_float_array(a, name)
    if arr.ndim == 3 and arr.shape[1] == 1 and arr.shape[2] in (dim, dim + 1):
        arr = arr[:, 0, :]
    if arr.ndim == 2 and arr.shape[1] == dim + 1 and arr.shape[0] != dim:
        require_finite(arr, name)
        w = arr[:, dim:]
        if np.any(np.abs(w) < 1e-300):
            raise InputError(f"{name}: homogeneous points with zero last coordinate")
        with np.errstate(over="ignore"):
            arr = arr[:, :dim] / w
        if not np.all(np.isfinite(arr)):
            raise InputError(f"{name}: homogeneous points too close to infinity for float64")
    if arr.ndim != 2 or arr.shape[1] != dim:
        raise InputError(f"{name}: expected an array of shape (N, {dim}), got shape {arr.shape}")
    if arr.shape[0] < min_count:
        raise InputError(f"{name}: expected at least {min_count} points, got {arr.shape[0]}")
    require_finite(arr, name)
    if arr.size and np.abs(arr).max() > MAX_COORDINATE:
        raise InputError(f"{name}: expected coordinates below {MAX_COORDINATE:g} in magnitude, "
                         f"got {np.abs(arr).max():.3g} (their products overflow float64)")
    return arr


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
    arr = as_float_array(a, name)
    if arr.ndim <= 1:
        arr = arr.reshape(-1)
    if arr.shape != (size,):
        raise InputError(f"{name}: expected {size} numbers, got shape {np.shape(a)}")
    return require_finite(arr, name)


def _real_scalar(value: object) -> bool:
    """A real number (not a bool, string, complex or array)."""
    return (isinstance(value, (int, float, np.integer, np.floating))
            and not isinstance(value, (bool, np.bool_)))


def real_float(value: object, name: str, want: str) -> float:
    """A real number (Python or numpy; not a bool, string, complex or array) as a float,
    else InputError ``"{name}: expected {want}"``; also for a Python integer beyond
    float64's range, which ``float()`` cannot convert."""
    if not _real_scalar(value):  # float() would take "1" and True
        raise InputError(f"{name}: expected {want}, got {value!r:.40}")
    try:
        return float(value)  # type: ignore[arg-type]
    except OverflowError:
        raise InputError(f"{name}: expected {want}, got an integer beyond float64's "
                         "range") from None


def as_positive(value: object, name: str) -> float:
    v = real_float(value, name, "a positive number")
    if not np.isfinite(v) or v <= 0:
        raise InputError(f"{name}: expected a positive finite number, got {value!r}")
    return v


def as_probability(value: object, name: str, *, closed: bool = False) -> float:
    """A float strictly between 0 and 1 (in [0, 1] with ``closed``), else InputError."""
    v = real_float(value, name, "a number in (0, 1)")
    if closed and not (0.0 <= v <= 1.0):
        raise InputError(f"{name}: expected a number between 0 and 1, got {value!r}")
    if not closed and not (0.0 < v < 1.0):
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
    if rng is None:
        return np.random.default_rng()
    if isinstance(rng, (int, np.integer)) and not isinstance(rng, (bool, np.bool_)):
        if rng < 0:
            raise InputError(f"rng: expected a non-negative seed, got {rng}")
        return np.random.default_rng(int(rng))
    raise InputError(f"rng: expected a numpy Generator, an int seed or None, got {rng!r}")


def as_flag(value: object, name: str) -> bool:
    """A boolean option: True or False (numpy bools too), never a truthy number or string."""
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    raise InputError(f"{name}: expected True or False, got {value!r}")
