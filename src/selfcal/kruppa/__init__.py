"""Kruppa's equations: renormalization, linear and nonlinear solvers (Ma et al. 2001).

Public entry points: :func:`kruppa_equations`, :func:`renormalize_fundamental`,
:func:`classify_motion`, :func:`calibrate_kruppa`, :func:`select_by_chirality`.
"""

from .calibrate import calibrate_kruppa
from .chirality import select_by_chirality
from .classify import classify_motion
from .equations import Renormalization, kruppa_equations, renormalize_fundamental
from .two_rotations import calibrate_two_rotations

__all__ = [
    "Renormalization",
    "calibrate_kruppa",
    "calibrate_two_rotations",
    "classify_motion",
    "kruppa_equations",
    "renormalize_fundamental",
    "select_by_chirality",
]
