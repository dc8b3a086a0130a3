"""Two-view geometry of one pair of matched images, estimated once and carried everywhere.

* :func:`estimate_two_view_geometry` - robust F, robust H, the configuration decision;
* :class:`TwoViewGeometry` - the record later stages read (and :meth:`~TwoViewGeometry.with_pose`
  for the relative pose once K is known);
* :class:`Configuration`, :class:`TwoViewScores`, :class:`TwoViewOptions`;
* :func:`translation_noise_ratio`, :func:`skew_fraction`, :func:`rotation_consistency` - the
  scores behind the decision.
"""

from __future__ import annotations

from .geometry import (
    Configuration,
    TwoViewGeometry,
    TwoViewOptions,
    TwoViewScores,
    decide_configuration,
    estimate_two_view_geometry,
    rotation_consistency,
    skew_fraction,
    translation_noise_ratio,
)

__all__ = [
    "Configuration",
    "TwoViewGeometry",
    "TwoViewOptions",
    "TwoViewScores",
    "decide_configuration",
    "estimate_two_view_geometry",
    "rotation_consistency",
    "skew_fraction",
    "translation_noise_ratio",
]
