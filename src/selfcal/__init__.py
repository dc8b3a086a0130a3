"""selfcal: camera self-calibration from images of an unknown scene."""

from __future__ import annotations

from .errors import InputError, SelfCalError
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

__version__ = "0.1.0"

# Solvers load on first use (as scikit-image does), so ``import selfcal`` stays light and
# the optional OpenCV is imported only by the functions that use it.
_LAZY = {
    "ImageCalibration": "pipeline",
    "calibrate_images": "pipeline",
    "calibrate_kruppa": "kruppa",
    "calibrate_rotating": "rotation",
    "classify_motion": "kruppa",
    "count_kruppa_constraints": "degeneracy",
    "estimate_focal_lengths": "refinement",
    "estimate_fundamental": "fundamental",
    "estimate_homography": "fundamental",
    "focal_lengths_bougnoux": "focal",
    "focal_lengths_from_fundamental": "focal",
    "focal_lengths_newsam": "focal",
    "fundamental_7pt": "fundamental",
    "fundamental_8pt": "fundamental",
    "homography_dlt": "fundamental",
    "kruppa_equations": "kruppa",
    "refine_calibration": "refinement",
    "renormalize_fundamental": "kruppa",
    "sampson_error": "fundamental",
    "select_by_chirality": "kruppa",
    "shared_focal_from_fundamental": "focal",
    "shared_focal_newsam": "focal",
    "shared_focal_sturm": "focal",
}


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        value = getattr(importlib.import_module(f"{__name__}.{_LAZY[name]}"), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))

__all__ = [
    "Calibration",
    "Candidate",
    "Diagnostics",
    "FocalResult",
    "FundamentalResult",
    "HomographyResult",
    "InputError",
    "MotionClass",
    "MotionResult",
    "SelfCalError",
    "Status",
    "__version__",
    *sorted(_LAZY),
]
