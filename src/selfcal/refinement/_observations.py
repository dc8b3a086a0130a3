"""Observations (tracks across views) and initial values: parsing and validation.

Observations are :class:`selfcal.tracks.Tracks`, or one of two input formats, both without
NaN:

* a *tracks table*: an (M, 4) array of rows ``(view, point, x, y)``, one row per observation
  of point ``point`` (an integer id, 0-based) in view ``view`` at pixel ``(x, y)``;
* *per-view arrays*: a sequence of V arrays of shape (N, 2), the pixel of point ``j`` in view
  ``v`` at row ``j``, with an optional ``visibility`` mask (V, N) of bool telling which
  entries are observed (all of them when omitted; the coordinates of unobserved entries are
  ignored but must still be finite).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ..errors import InputError
from ..geometry.camera import Camera
from ..results import Calibration
from ..tracks import Tracks
from ..validation import MAX_PIXEL, as_float_array, as_matrix, require_finite

#: Largest radial coefficient accepted as a start (on the normalized radius; real lenses,
#: fisheyes aside, stay well below 1).
MAX_RADIAL = 10.0


@dataclass(frozen=True)
class Initial:
    """Initial values: per-view K (list of V), optional poses (V (R, t)), points (N, 3) and
    radial distortion ``(k1, k2)`` on the normalized radius (zeros: none)."""

    Ks: list[np.ndarray]
    poses: list[tuple[np.ndarray, np.ndarray]] | None
    points: np.ndarray | None
    distortion: tuple[float, float] = (0.0, 0.0)


def _check_K(K: Any, name: str) -> np.ndarray:
    K = as_matrix(K, name)
    if abs(K[2, 2]) < 1e-300:
        raise InputError(f"{name}: expected K[2, 2] != 0")
    K = K / K[2, 2]
    if np.abs(K).max() > MAX_PIXEL:
        raise InputError(f"{name}: expected entries below {MAX_PIXEL:g} px, got "
                         f"{np.abs(K).max():.3g}")
    if K[0, 0] <= 0 or K[1, 1] <= 0 or np.any(np.abs(K[[1, 2, 2], [0, 0, 1]]) > 0):
        raise InputError(f"{name}: expected an upper-triangular K with positive focal "
                         f"lengths, got {np.array2string(K, precision=4)}")
    return K


def parse_initial(initial: Any, num_views: int, num_points: int) -> Initial:
    """``initial`` = Calibration, a (3, 3) K, a (V, 3, 3) stack of Ks, or a dict with ``K`` or
    ``Ks`` and optionally ``poses`` ((R, t) per view, ``X_v = R X_0 + t``), ``points``
    ((N, 3) in the frame of those poses) and ``distortion`` (``(k1,)`` or ``(k1, k2)`` on the
    normalized radius, the start of a radial model)."""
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
        unknown = set(initial) - {"K", "Ks", "poses", "points", "distortion"}
        if unknown:
            raise InputError(f"initial: unknown keys {sorted(unknown)}; expected K, Ks, poses, "
                             "points, distortion")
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
        if len(Ks_in) != num_views:
            raise InputError(f"initial Ks: expected {num_views} matrices (one per view), got "
                             f"{len(Ks_in)}")
        Ks = [_check_K(K, f"initial Ks[{i}]") for i, K in enumerate(Ks_in)]
    elif src.get("K") is not None:
        Ks = [_check_K(src["K"], "initial K")] * num_views
    else:
        raise InputError("initial: expected K or Ks")
    if src.get("poses") is not None:
        p = list(src["poses"])
        if len(p) != num_views:
            raise InputError(f"initial poses: expected {num_views} (R, t) pairs, got {len(p)}")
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
        if pts.shape != (num_points, 3):
            raise InputError(f"initial points: expected shape ({num_points}, 3), got {pts.shape}")
        points = pts
    distortion = (0.0, 0.0)
    if src.get("distortion") is not None:
        k = require_finite(as_float_array(src["distortion"], "initial distortion"),
                           "initial distortion").reshape(-1)
        if not 1 <= len(k) <= 2 or np.abs(k).max() > MAX_RADIAL:
            raise InputError("initial distortion: expected (k1,) or (k1, k2) with |k| <= "
                             f"{MAX_RADIAL:g}, got {k.tolist()}")
        distortion = (float(k[0]), float(k[1]) if len(k) > 1 else 0.0)
    return Initial(Ks, poses, points, distortion)


def radial_cameras(Ks: Sequence[np.ndarray], distortion: Sequence[float]) -> list[Camera]:
    """One RADIAL camera per view: its K's mean focal length and principal point, and the
    shared ``distortion`` ``(k1, k2)``."""
    k = (float(distortion[0]), float(distortion[1]))
    return [Camera("RADIAL", 0.5 * (K[0, 0] + K[1, 1]), K[0, 2], K[1, 2], k) for K in Ks]


def undistorted_tracks(tracks: Tracks, cameras: Sequence[Camera], *,
                       drop: bool = False) -> Tracks:
    """The tracks pinholes with the ``cameras``' (one per view) focal lengths and principal
    points would see. An observation beyond the radius its camera's distortion reaches keeps
    its pixels, or is dropped with ``drop``."""
    if all(c.model == "SIMPLE_PINHOLE" or not any(c.params) for c in cameras):
        return tracks
    xy = tracks.xy.copy()
    for v, cam in enumerate(cameras):
        sel = tracks.view == v
        xy[sel] = cam.undistort_pixels(xy[sel], beyond="nan")
    beyond = np.isnan(xy).any(axis=1)
    xy[beyond] = tracks.xy[beyond]
    out = replace(tracks, xy=xy)
    return out.select_observations(~beyond) if drop and beyond.any() else out
