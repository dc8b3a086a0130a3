"""Tests of the homography part of selfcal.fundamental: DLT, transfer error, robust H.

Synthetic data: a planar scene seen by two cameras ``K [R | t]`` (``H = K2 (R + t n^T / d)
K1^-1``) and a purely rotating camera (``H = K2 R K1^-1``), off-centre principal points.
Every test gets its own Generator seeded from its node id (``rng`` in conftest.py).
"""

from __future__ import annotations

import json
import sys
import warnings

import numpy as np
import pytest

from selfcal import geometry
from selfcal.errors import InputError
from selfcal.fundamental import estimate_homography, homography_dlt, homography_transfer_error
from selfcal.fundamental.homography import transfer_errors
from selfcal.results import Status

# --- tolerances, in one place -------------------------------------------------------------
EXACT_TOL = 1e-9  # relative, entries of H (H[2, 2] = 1) from noise-free data
# raw-pixel DLT: the design matrix has entries ~1e5 next to 1, so ~7 digits are lost
# (Hartley 1997's very argument for normalizing)
UNNORMALIZED_TOL = 1e-6
INVARIANCE_TOL = 1e-9  # relative, H under similarity transforms of the pixels
TRANSFER_EXACT_TOL = 1e-8  # px, transfer error of noise-free matches
NOISE_PX = 0.5
ROBUST_POINTS = 200
OUTLIER_FRACTION = 0.5
ROBUST_THRESHOLD = 3.0  # px symmetric transfer error (RMS of an inlier ~ 2.8 sigma = 1.4 px)
OUTLIER_MIN_DISTANCE = 15.0  # px: synthetic outliers are at least this far from the true H
# random matches with this threshold: only the 4 points of a sample (fitted to ~1e-10 px) can be
# inliers; a chance match within 3x (where the local optimization starts) has odds ~1e-4
TINY_THRESHOLD = 1e-6  # px
MIN_RECALL = 0.95
MIN_PRECISION = 0.95
MAX_MEDIAN_TRANSFER = 2.0  # px (4 sigma), true inliers under the estimated H
# ... and at most this multiple of the same median under the true H (the median itself is
# mostly noise: ~1.0-1.4 px even for the true H at 0.5 px noise)
MAX_TRANSFER_RATIO_TO_TRUTH = 1.25
METHODS_ROBUST = ["lo-ransac", "magsac"]
NORMALIZATIONS = ["isotropic", "non-isotropic", "none"]

# --- synthetic scenes -----------------------------------------------------------------------
K1 = geometry.intrinsics(800.0, (352.0, 231.0))
K2 = geometry.intrinsics(910.0, (301.0, 262.0), aspect=1.03)
R = geometry.rotation_about([0.2, 1.0, 0.1], 0.2)
T = np.array([1.0, 0.2, 0.15])
NORMAL = np.array([0.1, -0.2, 1.0]) / np.linalg.norm([0.1, -0.2, 1.0])
DISTANCE = 6.0  # plane NORMAL . X = DISTANCE in the frame of camera 1


def _unit33(H: np.ndarray) -> np.ndarray:
    return H / H[2, 2]


H_PLANE = _unit33(K2 @ (R + np.outer(T, NORMAL) / DISTANCE) @ np.linalg.inv(K1))
H_ROTATION = _unit33(K2 @ R @ np.linalg.inv(K1))


def project(K: np.ndarray, X: np.ndarray) -> np.ndarray:
    x = X @ K.T
    return x[:, :2] / x[:, 2:]


def plane_scene(rng: np.random.Generator, n: int, noise: float = 0.0
                ) -> tuple[np.ndarray, np.ndarray]:
    uv = rng.uniform(-2, 2, (n, 2))
    X = np.column_stack([uv, (DISTANCE - uv @ NORMAL[:2]) / NORMAL[2]])
    X2 = X @ R.T + T
    assert np.all(X[:, 2] > 0) and np.all(X2[:, 2] > 0)
    return (project(K1, X) + noise * rng.standard_normal((n, 2)),
            project(K2, X2) + noise * rng.standard_normal((n, 2)))


def rotation_scene(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    X = np.column_stack([rng.uniform(-2, 2, (n, 2)), rng.uniform(3, 30, n)])
    return project(K1, X), project(K2, X @ R.T)  # no translation: depth does not matter


def with_outliers(rng: np.random.Generator, x1: np.ndarray, x2: np.ndarray, fraction: float
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Replace a ``fraction`` of the x2 by random points far from ``H_PLANE x1``."""
    n = len(x1)
    x2 = x2.copy()
    outliers = rng.permutation(n)[: int(round(fraction * n))]
    lo, hi = x2.min(axis=0), x2.max(axis=0)
    todo = outliers
    while len(todo):
        x2[todo] = rng.uniform(lo, hi, (len(todo), 2))
        todo = todo[homography_transfer_error(H_PLANE, x1[todo], x2[todo])
                    < OUTLIER_MIN_DISTANCE]
    mask = np.ones(n, dtype=bool)
    mask[outliers] = False
    return x2, mask


def similarity(scale: float, angle: float, shift: tuple[float, float]) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[scale * c, -scale * s, shift[0]], [scale * s, scale * c, shift[1]],
                     [0.0, 0.0, 1.0]])


def apply(H: np.ndarray, x: np.ndarray) -> np.ndarray:
    y = geometry.homogeneous(x) @ H.T
    return y[:, :2] / y[:, 2:]


def assert_same_h(H: np.ndarray, expected: np.ndarray, tol: float) -> None:
    """Equal up to scale, relative to the size of ``expected``."""
    a = H / np.linalg.norm(H)
    b = expected / np.linalg.norm(expected)
    b = b if np.sum(a * b) >= 0 else -b
    np.testing.assert_allclose(a, b, rtol=0, atol=tol)


# --- DLT ------------------------------------------------------------------------------------
@pytest.mark.parametrize("n", [4, 50])
@pytest.mark.parametrize("normalization", NORMALIZATIONS)
def test_dlt_exact_on_planar_scene(rng, n, normalization):
    x1, x2 = plane_scene(rng, n)
    H = homography_dlt(x1, x2, normalization=normalization)
    assert H[2, 2] == 1.0
    assert_same_h(H, H_PLANE, UNNORMALIZED_TOL if normalization == "none" else EXACT_TOL)


@pytest.mark.parametrize("n", [4, 30])
def test_dlt_exact_on_pure_rotation(rng, n):
    x1, x2 = rotation_scene(rng, n)
    assert_same_h(homography_dlt(x1, x2), H_ROTATION, EXACT_TOL)


def test_dlt_similarity_transform_of_pixels(rng):
    x1, x2 = plane_scene(rng, 40, noise=1.0)
    T1 = similarity(0.37, 0.8, (-120.0, 45.0))
    T2 = similarity(2.5, -2.1, (300.0, -10.0))
    H = homography_dlt(x1, x2)
    H_t = homography_dlt(apply(T1, x1), apply(T2, x2))
    # isotropic normalization makes the DLT exactly similarity-invariant (Hartley 1997)
    assert_same_h(H_t, T2 @ H @ np.linalg.inv(T1), INVARIANCE_TOL)


def test_dlt_swapping_views_gives_inverse(rng):
    x1, x2 = plane_scene(rng, 20)
    assert_same_h(homography_dlt(x2, x1), np.linalg.inv(H_PLANE), EXACT_TOL)


def test_dlt_unit_norm_when_h33_vanishes(rng):
    H_true = np.array([[1.0, 0.2, 0.0], [-0.1, 1.0, 3.0], [1e-3, 2e-4, 0.0]])
    x1 = rng.uniform(100, 600, (10, 2))  # H33 = 0: the origin of image 1 goes to infinity
    H = homography_dlt(x1, apply(H_true, x1))
    assert np.linalg.norm(H) == pytest.approx(1.0, abs=1e-14)
    assert abs(H[2, 2]) < 1e-9
    assert H.flat[np.argmax(np.abs(H))] > 0
    assert_same_h(H, H_true, EXACT_TOL)


# --- transfer error -------------------------------------------------------------------------
def test_transfer_error_zero_on_exact_matches(rng):
    x1, x2 = plane_scene(rng, 100)
    assert homography_transfer_error(H_PLANE, x1, x2).max() < TRANSFER_EXACT_TOL


def test_transfer_error_known_values(rng):
    H = np.array([[2.0, 0.0, 10.0], [0.0, 2.0, -4.0], [0.0, 0.0, 1.0]])  # scale 2, shift
    x1 = rng.uniform(-100, 100, (15, 2))
    delta = rng.uniform(-3, 3, (15, 2))
    x2 = apply(H, x1) + delta
    # forward: |delta|; backward: |delta| / 2 (H^-1 scales by 1/2)
    expected = np.linalg.norm(delta, axis=1) * np.sqrt(1 + 0.25)
    np.testing.assert_allclose(homography_transfer_error(H, x1, x2), expected, rtol=1e-12)
    np.testing.assert_allclose(homography_transfer_error(-3 * H, x1, x2), expected, rtol=1e-12)


def test_transfer_error_inf_for_points_mapped_to_infinity():
    H = np.array([[1.0, 0, 0], [0, 1, 0], [1.0, 0, 1]])  # x = -1 goes to infinity
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        e = homography_transfer_error(H, [[-1.0, 5.0], [1.0, 1.0]], [[3.0, 3.0], [0.5, 0.5]])
    assert e[0] == np.inf
    assert e[1] == pytest.approx(0.0, abs=1e-12)


def test_internal_transfer_error_of_a_singular_hypothesis_is_inf(rng):
    # inside RANSAC a singular hypothesis must lose, never crash or produce NaN
    x1, x2 = plane_scene(rng, 10)
    np.testing.assert_array_equal(transfer_errors(np.ones((3, 3)), x1, x2), np.inf)


# --- robust estimation ----------------------------------------------------------------------
def _method_or_skip(method: str) -> None:
    if method == "magsac":
        pytest.importorskip("cv2")


@pytest.mark.parametrize("method", METHODS_ROBUST)
def test_robust_homography_with_half_outliers(rng, method):
    _method_or_skip(method)
    x1, x2 = plane_scene(rng, ROBUST_POINTS, noise=NOISE_PX)
    x2, truth = with_outliers(rng, x1, x2, OUTLIER_FRACTION)
    result = estimate_homography(x1, x2, method=method, threshold=ROBUST_THRESHOLD, rng=rng)
    assert result and result.status == Status.OK
    found = result.inliers
    recall = np.count_nonzero(found & truth) / np.count_nonzero(truth)
    precision = np.count_nonzero(found & truth) / np.count_nonzero(found)
    assert recall >= MIN_RECALL, result.diagnostics.message
    assert precision >= MIN_PRECISION, result.diagnostics.message
    assert result.H[2, 2] == 1.0
    median = np.median(homography_transfer_error(result.H, x1[truth], x2[truth]))
    median_truth = np.median(homography_transfer_error(H_PLANE, x1[truth], x2[truth]))
    assert median < MAX_MEDIAN_TRANSFER
    assert median < MAX_TRANSFER_RATIO_TO_TRUTH * median_truth
    np.testing.assert_array_equal(
        found, homography_transfer_error(result.H, x1, x2) < ROBUST_THRESHOLD)
    scores = result.diagnostics.scores
    assert scores["method"] == method
    assert scores["num_inliers"] == result.num_inliers
    assert 0 < scores["rms_transfer_error"] < ROBUST_THRESHOLD
    if method == "lo-ransac":
        assert result.num_iterations >= 1 and scores["iterations"] == result.num_iterations
    json.dumps(result.as_dict())


def test_robust_homography_pure_rotation(rng):
    x1, x2 = rotation_scene(rng, 80)
    x2[:20] += rng.uniform(30, 80, (20, 2))
    result = estimate_homography(x1, x2, method="lo-ransac", rng=rng)
    assert result
    assert not result.inliers[:20].any() and result.inliers[20:].all()
    assert_same_h(result.H, H_ROTATION, 1e-8)


@pytest.mark.parametrize("method", METHODS_ROBUST)
def test_too_few_inliers_is_a_falsy_result(rng, method):
    _method_or_skip(method)
    x1 = rng.uniform(0, 640, (30, 2))
    x2 = rng.uniform(0, 480, (30, 2))
    result = estimate_homography(x1, x2, method=method, threshold=TINY_THRESHOLD,
                                 max_iterations=200, rng=rng)
    assert not result
    assert result.status == Status.TOO_FEW_INLIERS
    assert result.H is None
    assert result.num_inliers < 5
    assert result.diagnostics.message
    json.dumps(result.as_dict())


def test_method_dlt_is_a_plain_fit_on_all_points(rng):
    x1, x2 = plane_scene(rng, 30, noise=NOISE_PX)
    result = estimate_homography(x1, x2, method="dlt")
    assert result and result.inliers.all() and result.num_iterations == 0
    np.testing.assert_allclose(result.H, homography_dlt(x1, x2), rtol=0, atol=1e-12)


@pytest.mark.parametrize("method", ["lo-ransac", "dlt"])
def test_collinear_points_are_degenerate(rng, method):
    s = rng.uniform(-1, 1, 30)
    x1 = np.column_stack([100 + 200 * s, 50 + 80 * s])  # one line in each image
    x2 = apply(H_PLANE, x1)
    result = estimate_homography(x1, x2, method=method, rng=rng)
    assert not result
    assert result.status == Status.DEGENERATE
    assert result.H is None and result.diagnostics.message


def test_without_opencv_auto_falls_back(rng, monkeypatch):
    monkeypatch.setitem(sys.modules, "cv2", None)
    x1, x2 = plane_scene(rng, 30, noise=NOISE_PX)
    assert estimate_homography(x1, x2, rng=rng).diagnostics.scores["method"] == "lo-ransac"
    with pytest.raises(ImportError, match="OpenCV"):
        estimate_homography(x1, x2, method="magsac")


# --- input validation -----------------------------------------------------------------------
GOOD = np.random.default_rng(0).uniform(0, 500, (10, 2))
GOOD2 = np.random.default_rng(1).uniform(0, 500, (10, 2))
WITH_NAN = GOOD.copy()
WITH_NAN[2, 0] = np.inf


@pytest.mark.parametrize(("call", "match"), [
    (lambda: homography_dlt(GOOD[:3], GOOD2[:3]), r"x1: expected at least 4 points, got 3"),
    (lambda: homography_dlt(GOOD, GOOD2[:6]), r"same number of points, got 10 and 6"),
    (lambda: homography_dlt(np.zeros((10, 5)), GOOD2), r"x1: .*\(N, 2\), got shape \(10, 5\)"),
    (lambda: homography_dlt(GOOD, WITH_NAN), r"x2: expected finite values, got 1 NaN or inf"),
    (lambda: homography_dlt(GOOD, GOOD2, normalization="affine"),
     r"normalization: expected one of .*got 'affine'"),
    (lambda: homography_dlt(GOOD, np.tile([[3.0, 4.0]], (10, 1))), r"x2: all points coincide"),
    (lambda: homography_transfer_error(np.ones((3, 3)), GOOD, GOOD2),
     r"H: expected an invertible homography"),
    (lambda: homography_transfer_error(np.eye(2), GOOD, GOOD2),
     r"H: expected an array of shape \(3, 3\), got shape \(2, 2\)"),
    (lambda: homography_transfer_error(np.eye(3), GOOD, GOOD2[:2]), r"same number of points"),
    (lambda: estimate_homography(GOOD[:3], GOOD2[:3]), r"x1: expected at least 4 points"),
    (lambda: estimate_homography(WITH_NAN, GOOD2), r"x1: expected finite"),
    (lambda: estimate_homography(GOOD, GOOD2, method="ransac"),
     r"method: expected one of 'auto', 'magsac', 'lo-ransac', 'dlt', got 'ransac'"),
    (lambda: estimate_homography(GOOD, GOOD2, threshold=-2), r"threshold: .*got -2"),
    (lambda: estimate_homography(GOOD, GOOD2, threshold=None), r"threshold: .*got None"),
    (lambda: estimate_homography(GOOD, GOOD2, confidence=1.5), r"confidence: .*got 1.5"),
    (lambda: estimate_homography(GOOD, GOOD2, max_iterations=-5), r"max_iterations: .*-5"),
    (lambda: estimate_homography(GOOD, GOOD2, rng=1.5), r"rng: .*got 1.5"),
])
def test_input_errors(call, match):
    with pytest.raises(InputError, match=match):
        call()


@pytest.mark.parametrize("method", ["dlt", "lo-ransac", "magsac"])
def test_a_tiny_cluster_far_from_the_origin_never_gives_a_singular_ok(method):
    # a cluster of 28 points 500 px wide at 1e9 px: the fit in pixels is singular to double
    # precision; the result must say so rather than return a rank-deficient H
    g = np.random.default_rng(4)
    x1 = 1e9 + g.uniform(0, 500, size=(28, 2))
    x2 = 1e9 + g.uniform(0, 600, size=(28, 2))
    r = estimate_homography(x1, x2, method, max_iterations=100, rng=0)
    if r:
        assert np.all(np.isfinite(r.H)) and np.linalg.cond(r.H / np.abs(r.H).max()) < 1e14
        assert np.isfinite(r.diagnostics.scores["rms_transfer_error"])
    else:
        assert r.diagnostics.message
