"""Maximum-likelihood refinement: bundle adjustment from correspondences, with covariance.

* :func:`estimate_focal_lengths` - two views from raw, outlier-contaminated matches: robust F,
  closed-form focal lengths (or a stated prior), refinement, inlier re-selection, std.
* :func:`refine_calibration` - two or more views from tracks: intrinsics, poses, points and
  the covariance of the intrinsics (points eliminated by the Schur complement).
* :func:`tracks_from_views` - per-view arrays (+ visibility) to the (M, 4) tracks table.
"""

from .calibration import LOSSES, MODELS, refine_calibration, tracks_from_views
from .focal_lengths import PRIOR_FOCAL_FACTOR, estimate_focal_lengths

__all__ = [
    "LOSSES",
    "MODELS",
    "PRIOR_FOCAL_FACTOR",
    "estimate_focal_lengths",
    "refine_calibration",
    "tracks_from_views",
]
