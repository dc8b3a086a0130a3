"""Result types: one convention everywhere.

Every estimator and calibrator returns a frozen dataclass that is truthy exactly when its
``status`` is :attr:`Status.OK`. On failure the estimate fields hold ``None`` (or NaN inside a
batch, only where ``ok[i]`` is False) and ``diagnostics.message`` says which configuration or
condition caused it. ``if not result:`` is the one check a caller needs.

Caller mistakes are not results: they raise :class:`selfcal.errors.InputError`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import MISSING, dataclass, field, fields
from enum import Enum
from typing import Any

import numpy as np

__all__ = [
    "BatchFloat",
    "BatchStatus",
    "BatchText",
    "Calibration",
    "Candidate",
    "Diagnostics",
    "FocalResult",
    "FundamentalResult",
    "HomographyResult",
    "MotionClass",
    "MotionResult",
    "Status",
]


class Status(str, Enum):
    """Outcome of an estimation. A ``str`` enum, so ``status == "OK"`` works too."""

    OK = "OK"
    #: The configuration cannot determine the quantity (message names the configuration).
    DEGENERATE = "DEGENERATE"
    #: The closed form gave f^2 <= 0: noise or a wrong model (raw f^2 in the diagnostics).
    IMAGINARY_FOCAL = "IMAGINARY_FOCAL"
    #: Robust estimation found too few inliers to trust the model.
    TOO_FEW_INLIERS = "TOO_FEW_INLIERS"
    #: An iterative method stopped without meeting its convergence criterion.
    NOT_CONVERGED = "NOT_CONVERGED"
    #: The recovered (dual) image of the absolute conic is not positive definite.
    NOT_POSITIVE_DEFINITE = "NOT_POSITIVE_DEFINITE"
    #: The stacked constraints do not determine every unknown (count in the diagnostics).
    RANK_DEFICIENT = "RANK_DEFICIENT"
    #: A planar scene: a homography explains the matches, F-based calibration is impossible.
    PLANAR_SCENE = "PLANAR_SCENE"
    #: No translation: F is undefined, use the rotation method.
    PURE_ROTATION = "PURE_ROTATION"

    def __str__(self) -> str:  # print as "OK", not "Status.OK"
        return self.value


#: A number, or inside a batch result an (N,) array of numbers (NaN where ``ok[i]`` is False).
BatchFloat = float | np.ndarray
#: One status, or inside a batch result an (N,) object array of :class:`Status`.
BatchStatus = Status | np.ndarray
#: One sentence, or inside a batch result an (N,) object array of them.
BatchText = str | np.ndarray


class MotionClass(str, Enum):
    """Relation between rotation axis and translation seen in one F (Ma et al. Theorem 2)."""

    PARALLEL = "PARALLEL"
    PERPENDICULAR = "PERPENDICULAR"
    GENERAL = "GENERAL"
    PURE_ROTATION_OR_DEGENERATE = "PURE_ROTATION_OR_DEGENERATE"

    def __str__(self) -> str:
        return self.value


def to_jsonable(value: Any) -> Any:
    """Convert numpy values, enums and nested containers to plain JSON types."""
    if isinstance(value, Enum):
        return value.value
    if isinstance(value, np.ndarray):
        if value.dtype == object:
            return [to_jsonable(v) for v in value.tolist()]
        return to_jsonable(value.tolist())
    if isinstance(value, (np.floating, float)):
        v = float(value)
        return v if np.isfinite(v) else None
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (np.bool_,)):
        return bool(value)
    if isinstance(value, Mapping):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v) for v in value]
    if hasattr(value, "__dataclass_fields__"):
        return {f.name: to_jsonable(getattr(value, f.name)) for f in fields(value)}
    return value


class _Referable:
    """Base of the slotted results: a weak reference slot, which a slotted class has only
    when it asks for one (and ``dataclass(weakref_slot=True)`` needs Python 3.11)."""

    __slots__ = ("__weakref__",)


def _setstate(obj: Any, state: Any) -> None:
    """Unpickle a slotted frozen dataclass: from its fields' values in order (what the
    dataclass pickles), or from the instance dict of a pickle written before the class was
    slotted (a field it lacks takes its default)."""
    own = fields(obj)
    if isinstance(state, dict):
        values = []
        for f in own:
            if f.name in state:
                values.append(state[f.name])
            elif f.default is not MISSING:
                values.append(f.default)
            elif f.default_factory is not MISSING:
                values.append(f.default_factory())
            else:
                raise TypeError(f"{type(obj).__name__}: the pickle has no {f.name!r}")
        state = values
    if not isinstance(state, (list, tuple)) or len(state) != len(own):
        raise TypeError(f"{type(obj).__name__}: cannot unpickle the state {type(state)}")
    for f, value in zip(own, state):
        object.__setattr__(obj, f.name, value)


# slotted, as FocalResult: one F per call builds one of each, and a dict-less object is
# cheaper to build and for the garbage collector to track (the caller may keep millions)
@dataclass(frozen=True, slots=True)
class Diagnostics(_Referable):
    """Why a result is what it is; present on success and on failure.

    Attributes
    ----------
    message : str
        A human-readable sentence: what was done, or which configuration made it fail.
        Inside a batch result, an object array of one message per item.
    configuration : str or None
        The named configuration when one was detected (e.g. ``"coplanar optical axes"``).
    singular_values : ndarray or None
        Singular values of the system that was solved, smallest last.
    condition_number : float or None
        Condition number of that system.
    residual : float or None
        Residual of the solution in the units the method documents.
    scores : Mapping[str, Any]
        Method-specific named quantities (degeneracy scores, raw f^2, counts, ...), each
        documented by the function that returns it.
    """

    message: BatchText = ""
    configuration: BatchText | None = None
    singular_values: np.ndarray | None = None
    condition_number: BatchFloat | None = None
    residual: BatchFloat | None = None
    scores: Mapping[str, Any] = field(default_factory=dict)

    def __getitem__(self, key: str) -> Any:
        return self.scores[key]

    def as_dict(self) -> dict[str, Any]:
        return to_jsonable(self)


class ResultBase(_Referable):
    """Mixin: truthy iff every status is OK."""

    __slots__ = ()  # lets a slotted result (FocalResult) go without an instance dict

    status: BatchStatus

    @property
    def ok(self) -> bool | np.ndarray:
        """Whether the status is OK (an (N,) bool array inside a batch result)."""
        s = self.status
        if isinstance(s, np.ndarray):
            return s == Status.OK
        return s == Status.OK

    def __bool__(self) -> bool:
        return bool(np.all(self.ok))

    def as_dict(self) -> dict[str, Any]:
        """A JSON-ready dict of every field (NaN and inf become ``None``)."""
        return {f.name: to_jsonable(getattr(self, f.name)) for f in fields(self)}  # type: ignore[arg-type]


@dataclass(frozen=True)
class FundamentalResult(ResultBase):
    """A fundamental matrix with ``x2^T F x1 = 0`` (pixels), scaled to unit Frobenius norm.

    ``inliers`` is a boolean mask over the input correspondences; ``num_iterations`` counts
    robust-estimation hypotheses (0 for a direct fit).
    """

    F: np.ndarray | None
    status: Status
    inliers: np.ndarray | None = None
    num_iterations: int = 0
    diagnostics: Diagnostics = field(default_factory=Diagnostics)

    @property
    def num_inliers(self) -> int:
        return 0 if self.inliers is None else int(np.count_nonzero(self.inliers))


@dataclass(frozen=True)
class HomographyResult(ResultBase):
    """A homography with ``x2 ~ H x1`` (pixels), scaled so that ``H[2, 2] = 1`` when possible."""

    H: np.ndarray | None
    status: Status
    inliers: np.ndarray | None = None
    num_iterations: int = 0
    diagnostics: Diagnostics = field(default_factory=Diagnostics)

    @property
    def num_inliers(self) -> int:
        return 0 if self.inliers is None else int(np.count_nonzero(self.inliers))


@dataclass(frozen=True, slots=True)
class FocalResult(ResultBase):
    """Focal lengths in pixels of the camera of ``x1`` (``f1``) and of ``x2`` (``f2``).

    For a shared-focal estimate ``f == f1 == f2``; for a two-focal estimate ``f`` is None.
    A batch result holds arrays of shape (N,) in ``f1``, ``f2``, ``f`` (NaN only where
    ``ok[i]`` is False) and ``status`` (an object array of :class:`Status`); it is truthy iff
    every item is OK. The ``*_std`` fields are one-sigma uncertainties when the estimator
    computes them (maximum-likelihood refinement), else None.
    """

    f1: BatchFloat | None
    f2: BatchFloat | None
    status: BatchStatus
    diagnostics: Diagnostics = field(default_factory=Diagnostics)
    f: BatchFloat | None = None
    f1_std: BatchFloat | None = None
    f2_std: BatchFloat | None = None
    f_std: BatchFloat | None = None
    inliers: np.ndarray | None = None
    F: np.ndarray | None = None
    method: str = ""

    @property
    def is_batch(self) -> bool:
        return isinstance(self.status, np.ndarray)


# after the decorator: dataclass(frozen=True, slots=True) replaces a __setstate__ of the class
# body with its own on Python 3.10 and early 3.11
FocalResult.__setstate__ = _setstate  # type: ignore[method-assign]
Diagnostics.__setstate__ = _setstate  # type: ignore[method-assign]


@dataclass(frozen=True)
class Candidate:
    """One candidate calibration with the residual of the equations it came from."""

    K: np.ndarray
    residual: float
    info: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Calibration(ResultBase):
    """Intrinsics ``K`` (3x3, upper triangular, positive diagonal, ``K[2, 2] = 1``).

    ``candidates`` lists every candidate K the method produced, best first. The refinement
    fields (``covariance`` of the intrinsic parameters named in ``parameter_names``, per-view
    ``poses`` as ``(R, t)`` with ``X_i = R X_0 + t``, 3D ``points``, ``rms_error`` in pixels)
    are filled by maximum-likelihood refinement and None otherwise.
    """

    K: np.ndarray | None
    status: Status
    diagnostics: Diagnostics = field(default_factory=Diagnostics)
    candidates: tuple[Candidate, ...] = ()
    method: str = ""
    covariance: np.ndarray | None = None
    parameter_names: tuple[str, ...] = ()
    poses: tuple[tuple[np.ndarray, np.ndarray], ...] | None = None
    points: np.ndarray | None = None
    rms_error: float | None = None
    Ks: tuple[np.ndarray, ...] | None = None

    @property
    def std(self) -> dict[str, float] | None:
        """One-sigma uncertainty of each refined intrinsic parameter, by name."""
        if self.covariance is None:
            return None
        return dict(zip(self.parameter_names, np.sqrt(np.diag(self.covariance)).tolist()))

    @property
    def distortion(self) -> tuple[float, ...]:
        """The radial terms ``(k1,)`` or ``(k1, k2)`` (normalized radius) of a radial model's
        refinement; empty for the others."""
        par = self.diagnostics.scores.get("parameters") or {}
        return tuple(float(par[k]) for k in ("k1", "k2") if k in par)

    @property
    def distortion_std(self) -> tuple[float, ...]:
        """The standard deviations of :attr:`distortion` (NaN where not available)."""
        sd = self.std or {}
        return tuple(float(sd.get(k, np.nan)) for k in ("k1", "k2")[:len(self.distortion)])


@dataclass(frozen=True)
class MotionResult(ResultBase):
    """Motion class of one F from F alone (Ma et al. Theorem 2) with the scores used."""

    motion: MotionClass
    status: Status
    diagnostics: Diagnostics = field(default_factory=Diagnostics)
