"""F with Fitzgibbon's one-parameter division model: exact on noise-free data, robust to
outliers, zero on a pinhole."""

from __future__ import annotations

import numpy as np
import pytest

from selfcal import InputError, Status
from selfcal.fundamental import sampson_error
from selfcal.fundamental.division import (
    distorted_sampson,
    division_fundamental_9pt,
    estimate_fundamental_division,
    undistort_division,
)
from selfcal.geometry import rotation_about
from selfcal.refinement import estimate_focal_lengths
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


def test_the_error_is_measured_in_the_distorted_images():
    """At lambda = 0 it is the Sampson distance; with a strong distortion and 0.5 px of noise
    on the distorted pixels its RMS is the noise (one constraint: d^2 ~ sigma^2 chi^2_1), where
    the Sampson distance of the undistorted points would shrink with the compression."""
    lam = -0.3
    d1, d2, F, x1, x2 = _pair(lam, 5, n=600)
    T = np.array([[1 / S, 0, -C[0] / S], [0, 1 / S, -C[1] / S], [0, 0, 1.0]])
    Fq = np.linalg.inv(T).T @ F @ np.linalg.inv(T)  # F of the scaled undistorted points
    g = np.random.default_rng(0)
    q1 = (x1 + g.normal(size=x1.shape) - C) / S
    q2 = (x2 + g.normal(size=x2.shape) - C) / S
    assert np.allclose(distorted_sampson(Fq, 0.0, q1, q2),
                       sampson_error(Fq, q1, q2), rtol=1e-9, atol=0)
    sigma = 0.5
    n1 = (d1 + sigma * g.normal(size=d1.shape) - C) / S
    n2 = (d2 + sigma * g.normal(size=d2.shape) - C) / S
    rms = S * np.sqrt(np.mean(distorted_sampson(Fq, lam, n1, n2) ** 2))
    assert 0.9 * sigma < rms < 1.1 * sigma
    # noise-free: zero
    assert np.abs(distorted_sampson(Fq, lam, (d1 - C) / S, (d2 - C) / S)).max() < 1e-9


@pytest.mark.parametrize("seed, determined", [(11, True), (12, False)])
def test_a_near_planar_pair_gives_a_plausible_lambda_or_says_it_is_undetermined(seed,
                                                                              determined):
    """A nearly planar scene seen with a small baseline: F and lambda trade off. Measured in
    the undistorted images, a runaway lambda (pulling every point to the centre) fitted
    best (lambda = 2980 for seed 11); now lambda is bounded, and one that runs to the bound
    is reported as not determined."""
    g = np.random.default_rng(seed)
    K = np.array([[400.0, 0, C[0]], [0, 400.0, C[1]], [0, 0, 1]])
    X = np.column_stack([g.uniform(-1, 1, 200), g.uniform(-0.7, 0.7, 200),
                         3.0 + 0.02 * g.normal(size=200)])
    R = rotation_about([0.2, 1.0, 0.1], np.radians(4.0))
    t = np.array([0.05, 0.0, 0.01])
    p1 = (X @ K.T)[:, :2] / X[:, 2:]
    Y = X @ R.T + t
    p2 = (Y @ K.T)[:, :2] / Y[:, 2:]
    x1 = _distort(p1, -0.2) + 0.3 * g.normal(size=p1.shape)
    x2 = _distort(p2, -0.2) + 0.3 * g.normal(size=p2.shape)
    r = estimate_fundamental_division(x1, x2, SIZE, rng=0)
    if determined:
        assert r, r.diagnostics.message
        assert abs(r.distortion + 0.2) < 0.1
    else:
        assert not r and r.status == Status.DEGENERATE
        assert "not determined" in r.diagnostics.message


# ------------------------------------------------ two views, raw matches, with distortion
def _radial_pair(seed: int, noise: float, k1: float = -0.2, n: int = 300):
    """Matches of a general-motion pair through a SIMPLE_RADIAL lens (normalized radius)."""
    from selfcal.geometry.camera import Camera

    scene = general_motion(seed, num_points=n)
    K = scene.Ks[0]
    cam = Camera("SIMPLE_RADIAL", K[0, 0], K[0, 2], K[1, 2], (k1,))
    g = np.random.default_rng(seed)
    xs = [cam.project(scene.points @ scene.rotations[v].T + scene.translations[v])
          + noise * g.normal(size=(n, 2)) for v in (0, 1)]
    return xs[0], xs[1], K, scene.image_size


def test_two_distorted_views_noise_free_are_exact():
    x1, x2, K, size = _radial_pair(0, 0.0)
    r = estimate_focal_lengths(x1, x2, K[:2, 2], image_size=size, rng=0,
                               distortion="division")
    assert r, r.diagnostics.message
    d = r.diagnostics.scores["distortion"]
    assert abs(r.f / K[0, 0] - 1) < 1e-9 and abs(d["k1"] + 0.2) < 1e-9
    assert "k1" in r.diagnostics.message and r.method == "bundle adjustment (SIMPLE_RADIAL)"


@pytest.mark.parametrize("seed", range(4))
def test_two_distorted_views_give_f_within_3_sigmas(seed):
    """k1 = -0.2 at 0.5 px: with the division-model F and k1 adjusted with f, within 1.5 %
    and 3 sigmas (the std carries the correlation of f with k1)."""
    x1, x2, K, size = _radial_pair(seed, 0.5)
    f = K[0, 0]
    r = estimate_focal_lengths(x1, x2, image_size=size, rng=0, distortion="division")
    assert r, r.diagnostics.message
    assert abs(r.f / f - 1) < 0.015 and abs(r.f - f) < 3 * r.f_std
    k1 = r.diagnostics.scores["distortion"]["k1"]
    assert abs(k1 + 0.2) < 0.02


def test_the_pinhole_model_is_confidently_wrong_on_those_views():
    """Why the division model is needed there: the pinhole's f is more than 3 of its own
    sigmas off on at least one of the four seeds (on 1: +11 % at 5.6 sigmas)."""
    z = []
    for seed in range(4):
        x1, x2, K, size = _radial_pair(seed, 0.5)
        pinhole = estimate_focal_lengths(x1, x2, image_size=size, rng=0)
        if pinhole:
            z.append(abs(pinhole.f - K[0, 0]) / pinhole.f_std)
    assert max(z) > 3


def test_division_needs_one_camera():
    x1, x2, K, size = _radial_pair(0, 0.5, n=40)
    with pytest.raises(InputError, match="shared_focal"):
        estimate_focal_lengths(x1, x2, image_size=size, shared_focal=False,
                               distortion="division")
    with pytest.raises(InputError, match="image_size"):
        estimate_focal_lengths(x1, x2, K[:2, 2], distortion="division")
    with pytest.raises(InputError, match="principal point"):
        estimate_focal_lengths(x1, x2, (320, 240), (300, 240), image_size=size,
                               distortion="division")
    with pytest.raises(InputError, match="distortion"):
        estimate_focal_lengths(x1, x2, image_size=size, distortion="fisheye")
