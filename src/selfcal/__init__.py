"""selfcal: camera self-calibration from images of an unknown scene."""

from __future__ import annotations

from .degeneracy import count_kruppa_constraints
from .errors import InputError, SelfCalError
from .focal import (
    focal_lengths_bougnoux,
    focal_lengths_from_fundamental,
    focal_lengths_newsam,
    shared_focal_from_fundamental,
    shared_focal_newsam,
    shared_focal_sturm,
)
from .fundamental import (
    estimate_fundamental,
    estimate_homography,
    fundamental_7pt,
    fundamental_8pt,
    homography_dlt,
    sampson_error,
)
from .kruppa import (
    calibrate_kruppa,
    classify_motion,
    kruppa_equations,
    renormalize_fundamental,
    select_by_chirality,
)
from .multiview import MultiViewOptions, ViewsCalibration, calibrate_views
from .pipeline import CalibrationOptions, ImageCalibration, calibrate_images
from .refinement import estimate_focal_lengths, refine_calibration
from .results import (
    Calibration,
    Candidate,
    Diagnostics,
    FocalResult,
    FundamentalResult,
    HomographyResult,
    MotionClass,
    MotionResult,
    Status,
)
from .rotation import calibrate_rotating
from .tracks import Tracks, build_tracks
from .twoview import (
    Configuration,
    TwoViewGeometry,
    TwoViewOptions,
    TwoViewScores,
    estimate_two_view_geometry,
)

__version__ = "0.1.0"

__all__ = [
    "MultiViewOptions",
    "ViewsCalibration",
    "Calibration",
    "CalibrationOptions",
    "Candidate",
    "Configuration",
    "Diagnostics",
    "FocalResult",
    "FundamentalResult",
    "HomographyResult",
    "ImageCalibration",
    "InputError",
    "MotionClass",
    "MotionResult",
    "SelfCalError",
    "Status",
    "Tracks",
    "TwoViewGeometry",
    "TwoViewOptions",
    "TwoViewScores",
    "__version__",
    "build_tracks",
    "calibrate_images",
    "calibrate_views",
    "calibrate_kruppa",
    "calibrate_rotating",
    "classify_motion",
    "count_kruppa_constraints",
    "estimate_focal_lengths",
    "estimate_fundamental",
    "estimate_homography",
    "estimate_two_view_geometry",
    "focal_lengths_bougnoux",
    "focal_lengths_from_fundamental",
    "focal_lengths_newsam",
    "fundamental_7pt",
    "fundamental_8pt",
    "homography_dlt",
    "kruppa_equations",
    "refine_calibration",
    "renormalize_fundamental",
    "sampson_error",
    "select_by_chirality",
    "shared_focal_from_fundamental",
    "shared_focal_newsam",
    "shared_focal_sturm",
]
