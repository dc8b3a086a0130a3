"""Synthetic scenes, motions, noise and the papers' experiment protocols (all seeded)."""

from .motions import (
    AXES,
    general_motion,
    look_at,
    motion_sequence,
    orbital_motion,
    planar_scene,
    points_in_view,
    pure_rotation,
    pure_translation,
    random_rotation,
    verging_stereo_head,
)
from .protocols import MA_INTRINSICS, MaTrial, ma_protocol, parse_motion_code
from .scene import Scene, add_noise, add_outliers

__all__ = [
    "AXES",
    "MA_INTRINSICS",
    "MaTrial",
    "Scene",
    "add_noise",
    "add_outliers",
    "general_motion",
    "look_at",
    "ma_protocol",
    "motion_sequence",
    "orbital_motion",
    "parse_motion_code",
    "planar_scene",
    "points_in_view",
    "pure_rotation",
    "pure_translation",
    "random_rotation",
    "verging_stereo_head",
]
