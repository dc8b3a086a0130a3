"""Self-calibration from all the views together, for the sequences where no pair can tell:
rings, turntables, forward motion.

* :func:`calibrate_views` - registration and bundle adjustment per focal hypothesis, and the
  profile likelihood of f that separates a determined f from a critical motion.
* :func:`describe_motion` - which critical motion a sequence of rotations is near.
"""

from .calibrate import MultiViewOptions, ViewsCalibration, calibrate_views, sweep_focal_lengths
from .motion import SequenceMotion, describe_motion

__all__ = [
    "MultiViewOptions",
    "SequenceMotion",
    "ViewsCalibration",
    "calibrate_views",
    "describe_motion",
    "sweep_focal_lengths",
]
