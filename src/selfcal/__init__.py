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
]
