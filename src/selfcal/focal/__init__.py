"""Focal lengths from one fundamental matrix.

Entry points (validated, conditioned, with status and diagnostics):

* :func:`focal_lengths_from_fundamental` (two focal lengths; ``method="newsam"`` or
  ``"bougnoux"``), also as :func:`focal_lengths_newsam` and :func:`focal_lengths_bougnoux`;
* :func:`shared_focal_from_fundamental` (one focal length; ``method="newsam"`` or
  ``"sturm"``), also as :func:`shared_focal_newsam` and :func:`shared_focal_sturm`.

Layers, one module each, lowest first: :mod:`~selfcal.focal.thresholds` and
:mod:`~selfcal.focal.outcomes` (documented thresholds, outcome codes);
:mod:`~selfcal.focal.conditioning` (conditioning and the closed-form SVD pieces); the kernels,
one module per method, pure functions that also run on a plain ``(3, 3)`` or ``(N, 3, 3)``
array (:mod:`~selfcal.focal.newsam`: Newsam, Huynh, Brooks and Pan 1996, the linear system,
its degeneracy factors, the shared-focal quadratic; :mod:`~selfcal.focal.bougnoux`;
:mod:`~selfcal.focal.sturm`); :mod:`~selfcal.focal.classify` (method and degenerate
configurations); :mod:`~selfcal.focal.inputs` (validation); :mod:`~selfcal.focal.batching`
(one F, a batch in chunks); :mod:`~selfcal.focal.assembly` (the result);
:mod:`~selfcal.focal.api` (the entry points).
"""

from __future__ import annotations

from .api import (
    focal_lengths_bougnoux,
    focal_lengths_from_fundamental,
    focal_lengths_newsam,
    shared_focal_from_fundamental,
    shared_focal_newsam,
    shared_focal_sturm,
)
from .bougnoux import bougnoux_focal_squared
from .classify import SHARED_METHODS, TWO_FOCAL_METHODS
from .newsam import newsam_focal_squared, newsam_linear_system, newsam_shared_focal_squared
from .sturm import sturm_shared_focal_squared
from .thresholds import DEGENERACY_THRESHOLD, LINEAR_TOL, SHARED_THRESHOLD, TRANSLATION_THRESHOLD

__all__ = [
    "DEGENERACY_THRESHOLD",
    "LINEAR_TOL",
    "SHARED_METHODS",
    "SHARED_THRESHOLD",
    "TRANSLATION_THRESHOLD",
    "TWO_FOCAL_METHODS",
    "bougnoux_focal_squared",
    "focal_lengths_bougnoux",
    "focal_lengths_from_fundamental",
    "focal_lengths_newsam",
    "newsam_focal_squared",
    "newsam_linear_system",
    "newsam_shared_focal_squared",
    "shared_focal_from_fundamental",
    "shared_focal_newsam",
    "shared_focal_sturm",
    "sturm_shared_focal_squared",
]
