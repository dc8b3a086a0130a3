"""Geometric primitives: no estimation here. Conventions in :mod:`selfcal.geometry.epipolar`."""

from .epipolar import (
    cheirality_mask,
    depths,
    epipoles,
    essential_from_fundamental,
    fundamental_from_essential,
    fundamental_from_pose,
    fundamental_from_projections,
    poses_from_essential,
    projection_matrix,
    relative_pose_from_essential,
    triangulate_points,
)
from .intrinsics import (
    diac_from_intrinsics,
    iac_from_intrinsics,
    intrinsics,
    intrinsics_error,
    intrinsics_from_diac,
    intrinsics_from_iac,
    is_positive_definite,
    normalize_intrinsics,
    normalize_sl3,
)
from .normalization import homogeneous, normalization_transform
from .rotation import axis_angle_from_rotation, hat, rotation_about, rotation_from_axis_angle, vee

__all__ = [
    "axis_angle_from_rotation",
    "cheirality_mask",
    "depths",
    "diac_from_intrinsics",
    "epipoles",
    "essential_from_fundamental",
    "fundamental_from_essential",
    "fundamental_from_pose",
    "fundamental_from_projections",
    "hat",
    "homogeneous",
    "iac_from_intrinsics",
    "intrinsics",
    "intrinsics_error",
    "intrinsics_from_diac",
    "intrinsics_from_iac",
    "is_positive_definite",
    "normalization_transform",
    "normalize_intrinsics",
    "normalize_sl3",
    "poses_from_essential",
    "projection_matrix",
    "relative_pose_from_essential",
    "rotation_about",
    "rotation_from_axis_angle",
    "triangulate_points",
    "vee",
]
