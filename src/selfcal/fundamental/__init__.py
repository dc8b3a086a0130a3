"""Fundamental matrices and homographies from point correspondences.

Conventions: ``x2^T F x1 = 0`` and ``x2 ~ H x1`` for a pixel ``x1`` in image 1 matching ``x2``
in image 2; points as (N, 2) arrays. Three tiers, as everywhere in selfcal:

* solvers (pure functions on arrays): :func:`fundamental_8pt`, :func:`fundamental_7pt`,
  :func:`homography_dlt`;
* error measures in pixels: :func:`sampson_error`, :func:`symmetric_epipolar_error`,
  :func:`homography_transfer_error`;
* robust entry points returning a result with status and diagnostics:
  :func:`estimate_fundamental`, :func:`estimate_homography`.
"""

from __future__ import annotations

from .errors import sampson_error, symmetric_epipolar_error
from .homography import estimate_homography, homography_dlt, homography_transfer_error
from .linear import fundamental_7pt, fundamental_8pt
from .robust import estimate_fundamental

__all__ = [
    "estimate_fundamental",
    "estimate_homography",
    "fundamental_7pt",
    "fundamental_8pt",
    "homography_dlt",
    "homography_transfer_error",
    "sampson_error",
    "symmetric_epipolar_error",
]
