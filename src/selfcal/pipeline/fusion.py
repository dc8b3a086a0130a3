"""Robust fusion of per-pair focal estimates with weights from their uncertainty."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError

__all__ = ["FusedEstimate", "fuse_estimates", "weighted_median"]

#: Estimates further than this many combined sigmas from the weighted median are outliers.
OUTLIER_SIGMAS = 3.0
#: Relative floor on each std (a pair can never claim to be better than 0.5 %).
MIN_RELATIVE_STD = 0.005


def weighted_median(values: np.ndarray, weights: np.ndarray) -> float:
    """The weighted median: the smallest value whose cumulative weight reaches half the total.

    With equal weights and an even count it returns the mean of the two middle values.
    """
    v = np.asarray(values, dtype=np.float64).ravel()
    w = np.asarray(weights, dtype=np.float64).ravel()
    if v.size == 0 or v.shape != w.shape:
        raise InputError(f"values, weights: expected equal non-empty shapes, got {v.shape} "
                         f"and {w.shape}")
    if np.any(~np.isfinite(v)) or np.any(~np.isfinite(w)) or np.any(w < 0) or w.sum() <= 0:
        raise InputError("weights: expected finite non-negative weights with a positive sum")
    order = np.argsort(v, kind="stable")
    v, w = v[order], w[order]
    c = np.cumsum(w)
    half = 0.5 * c[-1]
    k = int(np.searchsorted(c, half - 1e-12 * c[-1]))
    if np.isclose(c[k], half, rtol=1e-12, atol=0.0) and k + 1 < len(v):
        return float(0.5 * (v[k] + v[k + 1]))
    return float(v[k])


@dataclass(frozen=True)
class FusedEstimate:
    """Result of :func:`fuse_estimates`.

    ``value`` is the weighted median of the inliers refined by their inverse-variance mean,
    ``std`` the std of that mean inflated by the scatter (Birge ratio, when above 1),
    ``inliers`` a mask over the inputs.
    """

    value: float
    std: float
    inliers: np.ndarray
    chi2_per_dof: float


def fuse_estimates(values: np.ndarray, stds: np.ndarray) -> FusedEstimate:
    """Fuse independent estimates of one quantity, robust to a minority of outliers.

    1. Weighted median with weights ``1 / std^2`` (each std floored at 0.5 % of the value).
    2. Inliers: estimates within :data:`OUTLIER_SIGMAS` of it, with sigma the estimate's
       std combined with the scatter of the estimates (median absolute deviation).
    3. Inverse-variance mean of the inliers; its std is inflated by ``sqrt(chi^2 / dof)``
       when the inliers scatter more than their stds say.

    Parameters
    ----------
    values, stds : (N,) arrays, N >= 1, stds > 0 (infinite stds get zero weight).

    Returns
    -------
    FusedEstimate
    """
    v = np.asarray(values, dtype=np.float64).ravel()
    s = np.asarray(stds, dtype=np.float64).ravel()
    if v.size == 0 or v.shape != s.shape or np.any(~np.isfinite(v)):
        raise InputError("values, stds: expected equal non-empty shapes of finite values")
    if np.any(np.isnan(s)) or np.any(s <= 0):
        raise InputError("stds: expected positive standard deviations")
    s = np.maximum(s, MIN_RELATIVE_STD * np.abs(v))
    w = np.where(np.isfinite(s), 1.0 / s**2, 0.0)
    if w.sum() <= 0:
        w = np.ones_like(v)
    med = weighted_median(v, w)
    mad = 1.4826 * float(np.median(np.abs(v - med))) if v.size >= 3 else 0.0
    sigma = np.sqrt(np.where(np.isfinite(s), s, np.inf) ** 2 + mad**2)
    inl = np.abs(v - med) <= OUTLIER_SIGMAS * sigma
    if not np.any(inl & (w > 0)):
        inl = np.abs(v - med) == np.min(np.abs(v - med))
    wi = np.where(inl, w, 0.0)
    if wi.sum() <= 0:
        wi = inl.astype(np.float64)
    mean = float(np.sum(wi * v) / wi.sum())
    std = float(1.0 / np.sqrt(wi.sum())) if np.all(np.isfinite(s[inl])) else float(
        np.std(v[inl]) or np.inf)
    k = int(inl.sum())
    chi2 = float(np.sum(wi * (v - mean) ** 2) / (k - 1)) if k > 1 else 1.0
    if chi2 > 1.0:
        std *= np.sqrt(chi2)
    return FusedEstimate(value=mean, std=std, inliers=inl, chi2_per_dof=chi2)
