"""Maximum-likelihood refinement: bundle adjustment from correspondences, with covariance.

* :func:`estimate_focal_lengths` - two views from raw, outlier-contaminated matches: robust F,
  closed-form focal lengths (or a stated prior), refinement, inlier re-selection, std.
* :func:`refine_calibration` - two or more views from tracks: intrinsics, poses, points and
  the covariance of the intrinsics (points eliminated by the Schur complement).
* :func:`register_views` - incremental registration of many views at one assumed K.
* :func:`select_camera_model` - the radial distortion terms the views determine;
  :func:`reduce_camera_model` the same from a radial adjustment downwards.
* :func:`undistorted_tracks` - the tracks pinholes would see through given cameras.
* :func:`focal_profile` - the profile likelihood of f around a bundle adjustment's optimum.
* :func:`tracks_from_views` - per-view arrays (+ visibility) to the (M, 4) tracks table.
"""

from ._observations import undistorted_tracks
from .calibration import LOSSES, MODELS, refine_calibration, tracks_from_views
from .focal_lengths import PRIOR_FOCAL_FACTOR, estimate_focal_lengths
from .incremental import Registration, adjust_poses_and_points, register_views
from .model_selection import CAMERA_MODELS, reduce_camera_model, select_camera_model
from .profile import FocalProfile, focal_profile

__all__ = [
    "CAMERA_MODELS",
    "LOSSES",
    "MODELS",
    "PRIOR_FOCAL_FACTOR",
    "FocalProfile",
    "Registration",
    "adjust_poses_and_points",
    "estimate_focal_lengths",
    "focal_profile",
    "register_views",
    "reduce_camera_model",
    "select_camera_model",
    "refine_calibration",
    "tracks_from_views",
    "undistorted_tracks",
]
