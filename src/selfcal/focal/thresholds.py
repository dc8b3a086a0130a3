"""The documented thresholds of the focal methods, in one place (each chosen from
``benchmarks/focal_two_view.py``; see docs/focal.md)."""

from __future__ import annotations

__all__ = ["DEGENERACY_THRESHOLD", "LINEAR_TOL", "RESCALE_FACTOR", "SHARED_THRESHOLD",
           "SKEW_GUARD", "SKEW_THRESHOLD", "TRANSLATION_BLOCK_THRESHOLD",
           "TRANSLATION_THRESHOLD", "VANISH_TOL", "ZERO_ROOT_TOL"]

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
#: score (:func:`selfcal.focal.newsam.translation_score`, two focal lengths) is below this: a
#: rotation below ~1 deg with a lateral translation. The methods report it DEGENERATE; with
#: noise their equations do not vanish there, but they determine nothing.
TRANSLATION_THRESHOLD = 0.02

#: One camera's F is that of a pure translation when its skew score
#: (:func:`selfcal.focal.newsam.skew_score`, about half the rotation angle in radians for
#: any translation, forward motion included) is below this: a rotation below ~1.1 deg.
#: Measured at 1 px (8-point F, 100 points, 60 scenes): every pure translation scores below
#: it; forward motion with a 5-degree pan scores 0.04 and is solved (exactly without noise).
SKEW_THRESHOLD = 0.01
#: ... or when its upper-left-block translation score is below this (exactly 0 for R = I
#: whatever the two focal lengths; forward motion with a pan of theta scores about
#: theta^2 / 4 there: 0.0019 at 5 deg): a pure translation seen by two different cameras is
#: still named one by the shared methods.
TRANSLATION_BLOCK_THRESHOLD = 1e-3
#: ... or when the upper-left-block score is below TRANSLATION_THRESHOLD and the skew score
#: below this (a rotation below ~3.4 deg): the block test, evaluated at a (clamped) estimate,
#: also refuses the noise-dominated estimates near the shared-focal degeneracy (symmetric
#: vergence), where the estimate is far from the truth and the rotation's signature scaled
#: away; the guard keeps it from refusing forward motion with a real pan (skew 0.04 at 5 deg).
SKEW_GUARD = 0.03

#: (39) is solved as the linear equation when ``|a| <= LINEAR_TOL (|b| + |c|)``.
LINEAR_TOL = 1e-10

#: With the default scale, items whose estimate is more than this factor away from it are
#: solved again at the estimate (principal points near the pixel origin, say).
RESCALE_FACTOR = 8.0

#: Sturm's linear equations L1, L2 vanish identically (every x satisfies them: residual 0,
#: the quadratic gives f) where the norm of their coefficients is at most this times
#: ``sqrt(s1^2 + s2^2)``, the size of each coefficient's terms: rounding, not a constraint.
#: An exactly vanishing verging head leaves 1e-17 to 1e-19 once F is scaled by 3 or by
#: 1 + 2^-52, and a residual of rounding over rounding (11 for 3 F) where it gave 0 for F.
VANISH_TOL = 1e-12

#: Sturm's quadratic: where the linear equations vanish (:data:`VANISH_TOL`) and its constant
#: term is below this times ``s1^2 + s2^2`` (verging heads, where the quadratic has the root
#: x = f^2 = 0), a positive root below this times the other root is the rounding image of x = 0, not
#: a focal length, and is not taken as a second solution. Twelve exact heads, each scaled by
#: nine factors from 1e-3 to 123, had it chosen (score 1e-39, DEGENERATE) in 2 of 108 cases.
ZERO_ROOT_TOL = 1e-12
