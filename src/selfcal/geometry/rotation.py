"""Skew-symmetric matrices and rotations (axis-angle, Rodrigues)."""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..validation import as_float_array, as_matrix, as_vector, require_finite, unit_max

#: Largest ``|R R^T - I|`` entry accepted as a rotation (estimated rotations are orthogonal
#: to ~1e-12; a non-rotation has no axis and angle).
ROTATION_MATRIX_TOL = 1e-6

__all__ = [
    "axis_angle_from_rotation",
    "hat",
    "rotation_about",
    "rotation_from_axis_angle",
    "vee",
]


def hat(v: np.ndarray) -> np.ndarray:
    """Skew-symmetric matrix ``[v]_x`` with ``hat(v) @ w == cross(v, w)``.

    Ma et al. write it as a hat over v (their footnote 1). Accepts (3,) or a batch (N, 3).
    """
    v = as_float_array(v, "v")
    if v.ndim not in (1, 2) or v.shape[-1] != 3:
        raise InputError(f"v: expected shape (3,) or (N, 3), got {v.shape}")
    require_finite(v, "v")
    out = np.zeros(v.shape[:-1] + (3, 3))
    out[..., 0, 1] = -v[..., 2]
    out[..., 0, 2] = v[..., 1]
    out[..., 1, 0] = v[..., 2]
    out[..., 1, 2] = -v[..., 0]
    out[..., 2, 0] = -v[..., 1]
    out[..., 2, 1] = v[..., 0]
    return out


def vee(S: np.ndarray) -> np.ndarray:
    """Inverse of :func:`hat`: the vector of the skew-symmetric part of ``S``."""
    S = as_float_array(S, "S")
    if S.ndim not in (2, 3) or S.shape[-2:] != (3, 3):
        raise InputError(f"S: expected shape (3, 3) or (N, 3, 3), got {S.shape}")
    require_finite(S, "S")
    A = 0.5 * S - 0.5 * np.swapaxes(S, -1, -2)  # halves first: no overflow near 1.8e308
    return np.stack([A[..., 2, 1], A[..., 0, 2], A[..., 1, 0]], axis=-1)


def rotation_from_axis_angle(rotvec: np.ndarray) -> np.ndarray:
    """Rotation matrix ``exp(hat(rotvec))`` by Rodrigues' formula (angle = ``|rotvec|`` rad)."""
    w = as_vector(rotvec, "rotvec", 3)
    top = float(np.abs(w).max())
    with np.errstate(over="ignore"):
        theta = top * float(np.linalg.norm(w / top)) if top > 0 else 0.0  # no overflow
    if not np.isfinite(theta):
        raise InputError(f"rotvec: the angle |rotvec| overflows float64 (largest entry "
                         f"{top:.3g})")
    if theta < 1e-8:  # second-order Taylor expansion keeps orthogonality to ~1e-16
        K = hat(w)
        return np.eye(3) + K + 0.5 * K @ K
    U = hat(w / theta)  # unit axis: sin and cos of any finite angle, no overflow
    return np.eye(3) + np.sin(theta) * U + (1 - np.cos(theta)) * U @ U


def rotation_about(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation by ``angle`` radians about the (not necessarily unit) ``axis``."""
    a = as_vector(axis, "axis", 3)
    n = np.linalg.norm(a)
    if n == 0:
        raise InputError("axis: expected a non-zero vector, got (0, 0, 0)")
    return rotation_from_axis_angle(a / n * float(angle))


def axis_angle_from_rotation(R: np.ndarray) -> tuple[np.ndarray, float]:
    """Unit axis ``u`` and angle ``theta`` in [0, pi] with ``R = exp(hat(u) theta)``.

    For the identity the axis is undefined and (0, 0, 1) is returned with angle 0. Near pi the
    axis comes from the symmetric part ``u u^T`` (stable there), elsewhere from
    the skew part.
    """
    R = as_matrix(R, "R")
    with np.errstate(all="ignore"):
        dev = float(np.abs(R @ R.T - np.eye(3)).max())
    if not dev <= ROTATION_MATRIX_TOL or np.linalg.det(R) <= 0:
        raise InputError(f"R: expected a rotation matrix (R R^T = I, det R = 1), got "
                         f"max |R R^T - I| = {dev:.3g}, det R = {np.linalg.det(unit_max(R)):.3g}"
                         " (of R scaled to unit largest entry)")
    cos_t = np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0)
    w = vee(R)
    sin_t = np.linalg.norm(w)
    theta = float(np.arctan2(sin_t, cos_t))  # arccos alone loses half the digits near 0 and pi
    if theta < 1e-12:
        return np.array([0.0, 0.0, 1.0]), 0.0
    if theta < np.pi - 1e-4:
        return w / sin_t, theta
    # symmetric part: cos(t) I + (1 - cos(t)) u u^T, exact for any angle
    B = (0.5 * (R + R.T) - cos_t * np.eye(3)) / (1.0 - cos_t)
    k = int(np.argmax(np.diag(B)))
    u = B[:, k] / np.sqrt(max(B[k, k], 1e-300))
    u /= np.linalg.norm(u)
    if np.dot(u, w) < 0:  # fix the sign from the (small) skew part when it is informative
        u = -u
    return u, theta
