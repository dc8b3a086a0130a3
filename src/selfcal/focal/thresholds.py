"""The documented thresholds of the focal methods, in one place (each chosen from
``benchmarks/focal_two_view.py``; see docs/focal.md)."""

from __future__ import annotations

__all__ = ["DEGENERACY_THRESHOLD", "LINEAR_TOL", "RESCALE_FACTOR", "SHARED_THRESHOLD",
           "TRANSLATION_THRESHOLD"]

#: Two focal lengths: DEGENERATE when the class-(i) or class-(ii) score is below this.
#: Chosen from ``benchmarks/focal_two_view.py``'s degeneracy sweep: below it, at 1 px noise,
#: the median focal error exceeds 100 % and most estimates are imaginary, i.e. the estimate
#: carries no information; above it the focal lengths of an exact F are recovered exactly
#: and the error at 1 px falls roughly as 1.4 % / score (docs/focal.md).
DEGENERACY_THRESHOLD = 0.005

#: Shared focal length: DEGENERATE when the equation (39) (nearly) vanishes: ``|p'(mu)|``
#: at the chosen root over ``s1^2 + s2^2`` (for complex roots, the largest coefficient) is
#: below this. A noise-free verging head with 0.5 deg of asymmetry scores ~1e-3 and is solved
#: exactly; at 1 px noise scores below ~0.015 are noise-dominated (benchmark), so read
#: ``shared_score`` before trusting an estimate near it.
SHARED_THRESHOLD = 1e-3

#: F has the pattern of a pure translation ``K2^-T [t]x K1^-1`` (R = I) when its translation
#: score (:func:`selfcal.focal.newsam.translation_score`) is below this: a rotation below
#: ~1 deg. The shared-focal methods report it DEGENERATE; with noise their equations do not
#: vanish there, but they determine nothing.
TRANSLATION_THRESHOLD = 0.02

#: (39) is solved as the linear equation when ``|a| <= LINEAR_TOL (|b| + |c|)``.
LINEAR_TOL = 1e-10

#: With the default scale, items whose estimate is more than this factor away from it are
#: solved again at the estimate (principal points near the pixel origin, say).
RESCALE_FACTOR = 8.0
