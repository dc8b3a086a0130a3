"""Naming the motion of a reconstructed sequence: the critical motions of self-calibration
with a constant focal length (Sturm 1997; Kahl, Triggs, Astrom 2000) that users meet."""

from __future__ import annotations

from enum import Enum

import numpy as np
from scipy.spatial.transform import Rotation

__all__ = ["SequenceMotion", "describe_motion"]

#: Rotations below this angle (degrees) count as none.
MIN_ROTATION_DEG = 2.0
#: Rotation axes within this angle (degrees) of each other count as parallel ...
PARALLEL_AXES_DEG = 10.0
#: ... and within this angle of the optical axis as about the optical axis.
OPTICAL_AXIS_DEG = 10.0


class SequenceMotion(str, Enum):
    """The motion of a sequence of views, as it matters for self-calibration."""

    PURE_TRANSLATION = "pure translation"
    OPTICAL_AXIS_ROTATION = "rotation about the optical axis"
    PARALLEL_AXES = "rotations about parallel axes (an orbit, a turntable, a pan)"
    GENERAL = "general motion"

    def __str__(self) -> str:
        return self.value


def describe_motion(R: np.ndarray) -> SequenceMotion:
    """The motion class of views with rotations ``R`` (V, 3, 3), ``X_v = R_v X_0 + t_v``.

    No rotation above :data:`MIN_ROTATION_DEG` between any two views: a pure translation
    (critical for every intrinsic). All relative rotations about parallel axes: about the
    optical axis (critical for f), or otherwise parallel axes (an orbit or a turntable:
    critical for f when the optical axes are coplanar, e.g. a camera at the height of the
    object it circles). Otherwise general.
    """
    R = np.asarray(R, dtype=np.float64)
    rel = Rotation.from_matrix(np.einsum("vij,kj->vik", R, R[0]))  # R_v R_0^T
    rv = rel.as_rotvec()
    ang = np.degrees(np.linalg.norm(rv, axis=1))
    # every pair of views, not only those with view 0
    pair_angles = [np.degrees(np.linalg.norm((Rotation.from_matrix(R[a] @ R[b].T)).as_rotvec()))
                   for a in range(len(R)) for b in range(a + 1, len(R))]
    if not pair_angles or max(pair_angles) < MIN_ROTATION_DEG:
        return SequenceMotion.PURE_TRANSLATION
    big = ang >= MIN_ROTATION_DEG
    if not big.any():
        return SequenceMotion.GENERAL
    # R_v R_0^T acts on view 0's camera coordinates: its axes are in that frame, where the
    # optical axis is z
    axes = rv[big] / np.linalg.norm(rv[big], axis=1, keepdims=True)
    ref = axes[int(np.argmax(ang[big]))]
    cosines = np.abs(axes @ ref)
    if np.degrees(np.arccos(np.clip(cosines.min(), -1.0, 1.0))) > PARALLEL_AXES_DEG:
        return SequenceMotion.GENERAL
    if np.degrees(np.arccos(min(1.0, abs(float(ref[2]))))) <= OPTICAL_AXIS_DEG:
        return SequenceMotion.OPTICAL_AXIS_ROTATION
    return SequenceMotion.PARALLEL_AXES
