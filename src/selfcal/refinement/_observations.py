"""Observations (tracks across views) and initial values: parsing and validation.

Two input formats for the observations, both without NaN:

* a *tracks table*: an (M, 4) array of rows ``(view, point, x, y)``, one row per observation
  of point ``point`` (an integer id, 0-based) in view ``view`` at pixel ``(x, y)``;
* *per-view arrays*: a sequence of V arrays of shape (N, 2), the pixel of point ``j`` in view
  ``v`` at row ``j``, with an optional ``visibility`` mask (V, N) of bool telling which
  entries are observed (all of them when omitted; the coordinates of unobserved entries are
  ignored but must still be finite).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import InputError
from ..results import Calibration
from ..validation import as_float_array, as_matrix, require_finite


@dataclass(frozen=True)
class Tracks:
    """Validated observations: ``view``, ``point`` (M,) ints, ``xy`` (M, 2) pixels."""

    view: np.ndarray
    point: np.ndarray
    xy: np.ndarray
    n_views: int
    n_points: int
    order: np.ndarray  # (M,) row of the input of each observation here

    def pair(self, a: int, b: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Point ids seen in both views and their pixels ``(ids, x_a, x_b)``."""
        ia = np.full(self.n_points, -1)
        ib = np.full(self.n_points, -1)
        ma = self.view == a
        mb = self.view == b
        ia[self.point[ma]] = np.nonzero(ma)[0]
        ib[self.point[mb]] = np.nonzero(mb)[0]
        ids = np.nonzero((ia >= 0) & (ib >= 0))[0]
        return ids, self.xy[ia[ids]], self.xy[ib[ids]]

    def counts(self) -> np.ndarray:
        return np.bincount(self.point, minlength=self.n_points)


def _integer_column(col: np.ndarray, name: str) -> np.ndarray:
    if not np.all(col == np.round(col)) or np.any(col < 0):
        raise InputError(f"observations: expected non-negative integer {name} ids in the "
                         f"{name} column, got values such as {col[col != np.round(col)][:3]}")
    return col.astype(np.int64)


def parse_observations(observations: Any, visibility: Any = None) -> Tracks:
    """Validate either format (module docstring) and return :class:`Tracks`."""
    if isinstance(observations, np.ndarray) and observations.ndim == 2 and (
            observations.shape[1] == 4) and visibility is None:
        table = require_finite(as_float_array(observations, "observations"), "observations")
        if len(table) == 0:
            raise InputError("observations: expected at least one row, got an empty table")
        view = _integer_column(table[:, 0], "view")
        point = _integer_column(table[:, 1], "point")
        xy = table[:, 2:4].copy()
    elif isinstance(observations, (Sequence, np.ndarray)) and not isinstance(
            observations, (str, bytes)):
        arrays = [as_float_array(a, f"observations[{i}]") for i, a in enumerate(observations)]
        if len(arrays) < 2:
            raise InputError(
                f"observations: expected an (M, 4) tracks table or at least two (N, 2) "
                f"per-view arrays, got {len(arrays)} array(s)")
        n = arrays[0].shape[0] if arrays[0].ndim == 2 else -1
        for i, a in enumerate(arrays):
            if a.ndim != 2 or a.shape[1] != 2 or a.shape[0] != n:
                raise InputError(
                    f"observations[{i}]: expected an array of shape ({n}, 2) like view 0, "
                    f"got shape {a.shape}")
            require_finite(a, f"observations[{i}]")
        V = len(arrays)
        if visibility is None:
            vis = np.ones((V, n), dtype=bool)
        else:
            vis = np.asarray(visibility)
            if vis.shape != (V, n) or vis.dtype != bool:
                raise InputError(f"visibility: expected a ({V}, {n}) bool array, got "
                                 f"shape {vis.shape} and dtype {vis.dtype}")
        view, point = np.nonzero(vis)
        xy = np.stack(arrays)[view, point]
    else:
        raise InputError("observations: expected an (M, 4) array of (view, point, x, y) rows "
                         f"or a sequence of (N, 2) arrays, got {type(observations).__name__}")
    V = int(view.max()) + 1
    N = int(point.max()) + 1
    key = view * N + point
    if len(np.unique(key)) != len(key):
        raise InputError("observations: expected each (view, point) pair at most once, got "
                         "duplicates")
    seen = np.bincount(view, minlength=V)
    if V < 2 or np.any(seen == 0):
        raise InputError(f"observations: expected observations in at least two views numbered "
                         f"0..V-1 without gaps, got views {np.unique(view).tolist()[:10]}")
    order = np.lexsort((view, point))
    return Tracks(view[order], point[order], xy[order], V, N, order)


@dataclass(frozen=True)
class Initial:
    """Initial values: per-view K (list of V), optional poses (V (R, t)) and points (N, 3)."""

    Ks: list[np.ndarray]
    poses: list[tuple[np.ndarray, np.ndarray]] | None
    points: np.ndarray | None


def _check_K(K: Any, name: str) -> np.ndarray:
    K = as_matrix(K, name)
    if abs(K[2, 2]) < 1e-300:
        raise InputError(f"{name}: expected K[2, 2] != 0")
    K = K / K[2, 2]
    if K[0, 0] <= 0 or K[1, 1] <= 0 or np.any(np.abs(K[[1, 2, 2], [0, 0, 1]]) > 0):
        raise InputError(f"{name}: expected an upper-triangular K with positive focal "
                         f"lengths, got {np.array2string(K, precision=4)}")
    return K


def parse_initial(initial: Any, n_views: int, n_points: int) -> Initial:
    """``initial`` = Calibration, a (3, 3) K, a (V, 3, 3) stack of Ks, or a dict with ``K`` or
    ``Ks`` and optionally ``poses`` ((R, t) per view, ``X_v = R X_0 + t``) and ``points``
    ((N, 3) in the frame of those poses)."""
    poses = points = None
    if isinstance(initial, Calibration):
        if initial.K is None and not initial.Ks:
            raise InputError("initial: expected a Calibration with K, got one without "
                             f"(status {initial.status})")
        pts = initial.points
        if pts is not None and (initial.diagnostics.scores.get("points_are_directions")
                                or not np.all(np.isfinite(pts))):
            pts = None  # directions, or unestimated points: triangulate afresh
        src: Mapping[str, Any] = {"K": initial.K, "Ks": initial.Ks, "poses": initial.poses,
                                  "points": pts}
    elif isinstance(initial, Mapping):
        unknown = set(initial) - {"K", "Ks", "poses", "points"}
        if unknown:
            raise InputError(f"initial: unknown keys {sorted(unknown)}; expected K, Ks, poses, "
                             "points")
        src = initial
    else:
        arr = as_float_array(initial, "initial")
        if arr.shape == (3, 3):
            src = {"K": arr}
        elif arr.ndim == 3 and arr.shape[1:] == (3, 3):
            src = {"Ks": arr}
        else:
            raise InputError("initial: expected a Calibration, a (3, 3) K, a (V, 3, 3) stack "
                             f"or a dict with K/Ks, poses, points; got shape {arr.shape}")
    if src.get("Ks") is not None:
        Ks_in = list(src["Ks"])
        if len(Ks_in) != n_views:
            raise InputError(f"initial Ks: expected {n_views} matrices (one per view), got "
                             f"{len(Ks_in)}")
        Ks = [_check_K(K, f"initial Ks[{i}]") for i, K in enumerate(Ks_in)]
    elif src.get("K") is not None:
        Ks = [_check_K(src["K"], "initial K")] * n_views
    else:
        raise InputError("initial: expected K or Ks")
    if src.get("poses") is not None:
        p = list(src["poses"])
        if len(p) != n_views:
            raise InputError(f"initial poses: expected {n_views} (R, t) pairs, got {len(p)}")
        poses = []
        for i, pose in enumerate(p):
            try:
                R, t = pose
            except (TypeError, ValueError):
                raise InputError(f"initial poses[{i}]: expected an (R, t) pair") from None
            R = as_matrix(R, f"initial poses[{i}] R")
            t = as_float_array(t, f"initial poses[{i}] t").reshape(-1)
            if t.shape != (3,):
                raise InputError(f"initial poses[{i}] t: expected 3 numbers, got {t.shape}")
            require_finite(t, f"initial poses[{i}] t")
            if np.abs(R.T @ R - np.eye(3)).max() > 1e-6 or np.linalg.det(R) < 0:
                raise InputError(f"initial poses[{i}] R: expected a rotation matrix")
            poses.append((R, t))
    if src.get("points") is not None:
        if poses is None:
            raise InputError("initial points: given without poses; pass poses too, or neither")
        pts = require_finite(as_float_array(src["points"], "initial points"), "initial points")
        if pts.shape != (n_points, 3):
            raise InputError(f"initial points: expected shape ({n_points}, 3), got {pts.shape}")
        points = pts
    return Initial(Ks, poses, points)
