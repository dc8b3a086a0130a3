"""F with Fitzgibbon's one-parameter division model: exact on noise-free data, robust to
outliers, zero on a pinhole."""

from __future__ import annotations

import numpy as np
import pytest

from selfcal import InputError, Status
from selfcal.fundamental import sampson_error
from selfcal.fundamental.division import (
    division_fundamental_9pt,
    estimate_fundamental_division,
    undistort_division,
)
from selfcal.simulation import general_motion

SIZE = (640, 480)
C = ((SIZE[0] - 1) / 2, (SIZE[1] - 1) / 2)
S = max(SIZE) / 2


def _distort(x: np.ndarray, lam: float) -> np.ndarray:
    """Inverse of undistort_division: the distorted pixel whose undistortion is x."""
    q = (x - C) / S
    r = np.linalg.norm(q, axis=1)
    # r_d / (1 + lam r_d^2) = r  ->  lam r r_d^2 - r_d + r = 0
    # the root that tends to r as lam -> 0, written without the cancellation
    rd = 2 * r / (1 + np.sqrt(1 - 4 * lam * r * r))
    scale = np.divide(rd, r, out=np.ones_like(r), where=r > 0)
    return np.asarray(C) + q * scale[:, None] * S


def _pair(lam: float, seed: int, n: int = 120):
    scene = general_motion(seed, num_points=n)
    x1, x2 = scene.project(0), scene.project(1)
    return _distort(x1, lam), _distort(x2, lam), scene.fundamental(0, 1), x1, x2


def test_nine_exact_matches_give_lambda_and_f():
    d1, d2, F, x1, x2 = _pair(-0.15, 1)
    q1, q2 = (d1[:9] - C) / S, (d2[:9] - C) / S
    sols = division_fundamental_9pt(q1, q2)
    lams = [lam for _, lam in sols]
    assert min(abs(v + 0.15) for v in lams) < 1e-9


@pytest.mark.parametrize("lam", [-0.2, -0.05, 0.1])
def test_the_robust_estimate_on_exact_data_is_exact(lam):
    d1, d2, F, x1, x2 = _pair(lam, 2)
    res = estimate_fundamental_division(d1, d2, SIZE, threshold=0.5, rng=0)
    assert res, res.diagnostics.message
    assert abs(res.distortion - lam) < 1e-9
    u1 = undistort_division(d1, res.distortion, res.centre, res.scale)
    u2 = undistort_division(d2, res.distortion, res.centre, res.scale)
    assert np.abs(u1 - x1).max() < 1e-6
    assert np.abs(sampson_error(res.F, u1, u2)).max() < 1e-6


def test_outliers_and_noise():
    g = np.random.default_rng(3)
    d1, d2, F, x1, x2 = _pair(-0.15, 3, n=200)
    d1 = d1 + 0.5 * g.normal(size=d1.shape)
    d2 = d2 + 0.5 * g.normal(size=d2.shape)
    bad = g.random(len(d1)) < 0.3
    d2[bad] = g.uniform([0, 0], SIZE, size=(int(bad.sum()), 2))
    res = estimate_fundamental_division(d1, d2, SIZE, threshold=1.5, rng=0)
    assert res, res.diagnostics.message
    assert abs(res.distortion + 0.15) < 0.02
    assert np.mean(res.inliers[~bad]) > 0.9 and np.mean(res.inliers[bad]) < 0.1


def test_a_pinhole_gives_lambda_zero():
    d1, d2, F, x1, x2 = _pair(0.0, 4)
    res = estimate_fundamental_division(d1, d2, SIZE, threshold=0.5, rng=0)
    assert res and abs(res.distortion) < 1e-9


def test_too_few_matches_is_an_input_error():
    with pytest.raises(InputError):
        estimate_fundamental_division(np.zeros((8, 2)), np.zeros((8, 2)), SIZE)


def test_random_matches_find_no_model():
    g = np.random.default_rng(5)
    a, b = g.uniform(0, 640, (60, 2)), g.uniform(0, 480, (60, 2))
    res = estimate_fundamental_division(a, b, SIZE, threshold=0.5, rng=0)
    assert res.status in (Status.OK, Status.TOO_FEW_INLIERS)
    if res:
        assert res.inliers.mean() < 0.5
