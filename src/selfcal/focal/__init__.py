"""Focal lengths from one fundamental matrix.

Entry points (validated, conditioned, with status and diagnostics):

* :func:`focal_lengths_from_fundamental` (two focal lengths; ``method="newsam"`` or
  ``"bougnoux"``), also as :func:`focal_lengths_newsam` and :func:`focal_lengths_bougnoux`;
* :func:`shared_focal_from_fundamental` (one focal length; ``method="newsam"`` or
  ``"sturm"``), also as :func:`shared_focal_newsam` and :func:`shared_focal_sturm`.

One module per method: :mod:`~selfcal.focal.newsam` (Newsam, Huynh, Brooks and Pan 1996: the
linear system, its degeneracy factors, the shared-focal quadratic),
:mod:`~selfcal.focal.bougnoux`, :mod:`~selfcal.focal.sturm`; :mod:`~selfcal.focal.api` holds
the shared validation, conditioning, batching and classification.
"""

from __future__ import annotations

from .api import (
    DEGENERACY_THRESHOLD,
    LINEAR_TOL,
    SHARED_METHODS,
    SHARED_THRESHOLD,
    TRANSLATION_THRESHOLD,
    TWO_FOCAL_METHODS,
    focal_lengths_bougnoux,
    focal_lengths_from_fundamental,
    focal_lengths_newsam,
    shared_focal_from_fundamental,
    shared_focal_newsam,
    shared_focal_sturm,
)
from .newsam import newsam_linear_system

__all__ = [
    "DEGENERACY_THRESHOLD",
    "LINEAR_TOL",
    "SHARED_METHODS",
    "SHARED_THRESHOLD",
    "TRANSLATION_THRESHOLD",
    "TWO_FOCAL_METHODS",
    "focal_lengths_bougnoux",
    "focal_lengths_from_fundamental",
    "focal_lengths_newsam",
    "newsam_linear_system",
    "shared_focal_from_fundamental",
    "shared_focal_newsam",
    "shared_focal_sturm",
]
