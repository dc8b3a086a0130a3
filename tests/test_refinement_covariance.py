"""Is the reported uncertainty honest? Calibration of the refinement's covariance.

Over seeded trials the normalized errors ``z = (f_est - f_true) / f_std`` must have a standard
deviation near 1. The issue's criterion (500 trials, std(z) in 0.8..1.25) is measured by
``benchmarks/refinement.py``; here fewer trials keep the suite fast, so the acceptance band is
widened by the sampling spread of a standard deviation: for n trials of N(0, s^2) the sample
std is ``s sqrt(chi2_{n-1} / (n - 1))``, so the band is ``[0.8 q_lo, 1.25 q_hi]`` with
``q`` the 0.05 % and 99.95 % points of ``sqrt(chi2_{n-1} / (n - 1))`` (a 99.9 % interval). A
covariance off by a factor 1.6 or more in std still fails.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import chi2

from selfcal.geometry import intrinsics
from selfcal.refinement import estimate_focal_lengths, refine_calibration
from selfcal.simulation import add_outliers, general_motion, ma_protocol

#: The issue's band for the std of the normalized errors.
Z_STD_BAND = (0.8, 1.25)
#: Two-sided probability of the sampling interval that widens the band.
SAMPLING_PROBABILITY = 0.999
TWO_VIEW_TRIALS = 400
MA_TRIALS = 100
PIPELINE_TRIALS = 80
F_TRUE = 800.0
PP = (320.0, 240.0)


def band(n: int) -> tuple[float, float]:
    a = (1.0 - SAMPLING_PROBABILITY) / 2.0
    lo = np.sqrt(chi2.ppf(a, n - 1) / (n - 1))
    hi = np.sqrt(chi2.ppf(1.0 - a, n - 1) / (n - 1))
    return Z_STD_BAND[0] * lo, Z_STD_BAND[1] * hi


def wide_scene(seed: int, num_points: int):
    return general_motion(seed, num_points=num_points, depth_range=(2.0, 6.0),
                          baseline=(2.0, 3.0), jitter_deg=25.0)


def test_band_is_what_the_docstring_says():
    lo, hi = band(TWO_VIEW_TRIALS)
    assert 0.70 < lo < 0.72 and 1.39 < hi < 1.41


@pytest.mark.slow
def test_two_view_focal_std_is_calibrated(rng):
    seeds = rng.integers(0, 2**31, size=TWO_VIEW_TRIALS)
    z = []
    for s in seeds:
        scene = wide_scene(int(s), 100)
        obs = scene.observations(1.0, int(s) + 1)
        cal = refine_calibration(obs, intrinsics(1.03 * F_TRUE, PP), model="f")
        assert cal, cal.diagnostics.message
        z.append((cal.K[0, 0] - F_TRUE) / cal.std["f"])
    lo, hi = band(len(z))
    assert lo <= np.std(z) <= hi, (np.std(z), lo, hi)
    assert abs(np.mean(z)) < 4.0 / np.sqrt(len(z))  # no bias beyond sampling at 4 sigma


@pytest.mark.slow
def test_multiview_intrinsics_std_is_calibrated(rng):
    """Ma et al.'s protocol, 4 views of 20 points, full intrinsics (sparse solver)."""
    seeds = rng.integers(0, 2**31, size=MA_TRIALS)
    z = []
    for s in seeds:
        trial = ma_protocol("XY-YZ-ZX", angle_deg=30.0, noise=1.0, rng=int(s))
        cal = refine_calibration(trial.observations, intrinsics(260.0, (245.0, 255.0)),
                                 model="full")
        assert cal, cal.diagnostics.message
        p = cal.diagnostics.scores["parameters"]
        z.append([(p[n] - 250.0) / cal.std[n] for n in ("fx", "fy", "cx", "cy")])
    z = np.array(z)
    lo, hi = band(len(z))
    for k, name in enumerate(("fx", "fy", "cx", "cy")):
        assert lo <= np.std(z[:, k]) <= hi, (name, np.std(z[:, k]), lo, hi)


@pytest.mark.slow
def test_pipeline_std_is_calibrated_with_outliers(rng):
    """Robust F, closed form, refinement and inlier re-selection, 20 % outliers."""
    seeds = rng.integers(0, 2**31, size=PIPELINE_TRIALS)
    z = []
    for s in seeds:
        scene = wide_scene(int(s), 200)
        x1, x2 = scene.observations(1.0, int(s) + 1)
        x1, x2, _ = add_outliers(x1, x2, 0.2, scene.image_size, int(s) + 2)
        res = estimate_focal_lengths(x1, x2, image_size=scene.image_size, rng=int(s))
        assert res, res.diagnostics.message
        z.append((res.f - F_TRUE) / res.f_std)
    lo, hi = band(len(z))
    assert lo <= np.std(z) <= hi, (np.std(z), lo, hi)
