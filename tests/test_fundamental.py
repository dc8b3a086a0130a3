"""Tests of selfcal.fundamental: 8-point, 7-point, error measures, robust estimation of F.

Synthetic data: random 3D points in front of two cameras ``K [R | t]`` with off-centre
principal points; the true F comes from :func:`selfcal.geometry.fundamental_from_pose`.
Every test gets its own Generator seeded from its node id (the ``rng`` fixture of
conftest.py), so tests are independent and reproducible.
"""

from __future__ import annotations

import json
import sys
import types
import warnings

import numpy as np
import pytest

from selfcal import geometry
from selfcal.errors import InputError
from selfcal.fundamental import (
    estimate_fundamental,
    fundamental_7pt,
    fundamental_8pt,
    sampson_error,
    symmetric_epipolar_error,
)
from selfcal.fundamental._ransac import adaptive_iterations, final_refit
from selfcal.results import Status

# --- tolerances, in one place -------------------------------------------------------------
EXACT_TOL = 1e-9  # entries of unit-norm F, noise-free 8-point
SEVEN_POINT_TOL = 1e-8  # entries of unit-norm F, noise-free 7-point
CONSTRAINT_TOL = 1e-10  # |x2^T F x1| / (|x1| |x2|) and |det F| for unit-norm F
INVARIANCE_TOL = 1e-9  # entries of unit-norm F under similarity transforms / view swaps
SAMPSON_EXACT_TOL = 1e-9  # px, Sampson distance on noise-free matches
NOISE_PX = 0.5  # pixel noise of the robust tests (each coordinate, both images)
ROBUST_POINTS = 200
OUTLIER_FRACTION = 0.5
ROBUST_THRESHOLD = 1.5  # px Sampson distance, 3 sigma
OUTLIER_MIN_DISTANCE = 5.0  # px: synthetic outliers are at least this far from the true F
# random matches with this threshold: only the 7 points of a sample (fitted to ~1e-10 px) can be
# inliers; a chance match within 3x (where the local optimization starts) has odds ~1e-4
TINY_THRESHOLD = 1e-6  # px
MIN_RECALL = 0.95
MIN_PRECISION = 0.95
MAX_MEDIAN_SAMPSON = 1.0  # px, true inliers under the estimated F
PLANE_HINT_RATIO = 0.9

METHODS_ROBUST = ["lo-ransac", "magsac"]
NORMALIZATIONS = ["isotropic", "non-isotropic", "none"]

# --- synthetic two-view scene ---------------------------------------------------------------
K1 = geometry.intrinsics(800.0, (352.0, 231.0))
K2 = geometry.intrinsics(910.0, (301.0, 262.0), aspect=1.03, skew=0.5)
R = geometry.rotation_about([0.2, 1.0, 0.1], 0.2)
T = np.array([1.0, 0.2, 0.15])
F_TRUE = geometry.fundamental_from_pose(K1, K2, R, T)


def project(K: np.ndarray, X: np.ndarray) -> np.ndarray:
    x = X @ K.T
    return x[:, :2] / x[:, 2:]


def scene(rng: np.random.Generator, n: int, noise: float = 0.0
          ) -> tuple[np.ndarray, np.ndarray]:
    """``n`` matches of points in front of both cameras, with Gaussian pixel noise."""
    X = np.column_stack([rng.uniform(-2, 2, (n, 2)), rng.uniform(4, 10, n)])
    X2 = X @ R.T + T
    assert np.all(X[:, 2] > 0) and np.all(X2[:, 2] > 0)
    x1 = project(K1, X) + noise * rng.standard_normal((n, 2))
    x2 = project(K2, X2) + noise * rng.standard_normal((n, 2))
    return x1, x2


def planar_scene(rng: np.random.Generator, n: int, noise: float = 0.0
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Matches of points on the plane ``n . X = 6`` (camera-1 frame)."""
    normal = np.array([0.1, -0.2, 1.0]) / np.linalg.norm([0.1, -0.2, 1.0])
    uv = rng.uniform(-2, 2, (n, 2))
    X = np.column_stack([uv, (6.0 - uv @ normal[:2]) / normal[2]])
    x1 = project(K1, X) + noise * rng.standard_normal((n, 2))
    x2 = project(K2, X @ R.T + T) + noise * rng.standard_normal((n, 2))
    return x1, x2


def with_outliers(rng: np.random.Generator, x1: np.ndarray, x2: np.ndarray, fraction: float
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Replace a ``fraction`` of the x2 by random points far from their epipolar lines.

    Returns the new x2 and the true inlier mask. Outliers are redrawn until their Sampson
    distance to the true F exceeds OUTLIER_MIN_DISTANCE, so the mask is the ground truth.
    """
    n = len(x1)
    x2 = x2.copy()
    outliers = rng.permutation(n)[: int(round(fraction * n))]
    lo, hi = x2.min(axis=0), x2.max(axis=0)
    todo = outliers
    while len(todo):
        x2[todo] = rng.uniform(lo, hi, (len(todo), 2))
        todo = todo[sampson_error(F_TRUE, x1[todo], x2[todo]) < OUTLIER_MIN_DISTANCE]
    mask = np.ones(n, dtype=bool)
    mask[outliers] = False
    return x2, mask


def aligned(F: np.ndarray, reference: np.ndarray = F_TRUE) -> np.ndarray:
    """F scaled to unit norm with the sign that best matches ``reference``."""
    F = F / np.linalg.norm(F)
    return F if np.sum(F * reference) >= 0 else -F


def similarity(scale: float, angle: float, shift: tuple[float, float]) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[scale * c, -scale * s, shift[0]], [scale * s, scale * c, shift[1]],
                     [0.0, 0.0, 1.0]])


def apply(Tr: np.ndarray, x: np.ndarray) -> np.ndarray:
    y = geometry.homogeneous(x) @ Tr.T
    return y[:, :2] / y[:, 2:]


def normalized_residuals(F: np.ndarray, x1: np.ndarray, x2: np.ndarray) -> np.ndarray:
    x1h, x2h = geometry.homogeneous(x1), geometry.homogeneous(x2)
    r = np.einsum("ij,jk,ik->i", x2h, F, x1h)
    return np.abs(r) / (np.linalg.norm(x1h, axis=1) * np.linalg.norm(x2h, axis=1))


# --- 8-point --------------------------------------------------------------------------------
@pytest.mark.parametrize("n", [8, 50])
@pytest.mark.parametrize("normalization", NORMALIZATIONS)
def test_8pt_recovers_true_f_exactly(rng, n, normalization):
    x1, x2 = scene(rng, n)
    F = fundamental_8pt(x1, x2, normalization=normalization)
    np.testing.assert_allclose(aligned(F), F_TRUE, rtol=0, atol=EXACT_TOL)


def test_8pt_output_is_rank2_unit_norm_with_positive_largest_entry(rng):
    x1, x2 = scene(rng, 40, noise=1.0)  # noise: the raw least-squares F has rank 3
    F = fundamental_8pt(x1, x2)
    s = np.linalg.svd(F, compute_uv=False)
    assert s[2] < 1e-14 * s[0]
    assert np.linalg.norm(F) == pytest.approx(1.0, abs=1e-14)
    assert F.flat[np.argmax(np.abs(F))] > 0


def test_8pt_does_not_depend_on_point_order(rng):
    x1, x2 = scene(rng, 30, noise=1.0)
    perm = rng.permutation(30)
    # the same matrix, sign included: the sign convention is data-independent
    np.testing.assert_allclose(fundamental_8pt(x1[perm], x2[perm]), fundamental_8pt(x1, x2),
                               rtol=0, atol=INVARIANCE_TOL)


def test_8pt_accepts_homogeneous_points(rng):
    x1, x2 = scene(rng, 20, noise=1.0)
    w1, w2 = rng.uniform(0.5, 2.0, (2, 20, 1))
    x1h = np.hstack([x1, np.ones((20, 1))]) * w1
    x2h = np.hstack([x2, np.ones((20, 1))]) * w2
    np.testing.assert_allclose(fundamental_8pt(x1h, x2h), fundamental_8pt(x1, x2), atol=1e-12)


def test_8pt_zero_weights_ignore_outliers(rng):
    x1, x2 = scene(rng, 30)
    x2[:10] += rng.uniform(20, 50, (10, 2))
    weights = np.r_[np.zeros(10), rng.uniform(0.5, 2.0, 20)]
    F = fundamental_8pt(x1, x2, weights=weights)
    np.testing.assert_allclose(aligned(F), F_TRUE, rtol=0, atol=EXACT_TOL)
    assert np.abs(aligned(fundamental_8pt(x1, x2)) - F_TRUE).max() > 1e-3  # they mattered


@pytest.mark.parametrize("normalization", ["isotropic", "non-isotropic"])
def test_8pt_similarity_transform_of_pixels(rng, normalization):
    # Hartley 1997: with normalization the 8-point algorithm is invariant to similarities
    # of each image, exactly, noise or not: F' ~ T2^-T F T1^-1.
    x1, x2 = scene(rng, 40, noise=1.0)
    T1 = similarity(0.37, 0.8, (-120.0, 45.0))
    T2 = similarity(2.5, -2.1, (300.0, -10.0))
    F = fundamental_8pt(x1, x2, normalization=normalization)
    F_t = fundamental_8pt(apply(T1, x1), apply(T2, x2), normalization=normalization)
    expected = np.linalg.inv(T2).T @ F @ np.linalg.inv(T1)
    np.testing.assert_allclose(aligned(F_t, expected), aligned(expected, expected), rtol=0,
                               atol=INVARIANCE_TOL)


def test_8pt_similarity_transform_noise_free_without_normalization(rng):
    x1, x2 = scene(rng, 40)
    T1 = similarity(0.5, 0.3, (10.0, 20.0))
    T2 = similarity(1.5, -0.4, (-30.0, 5.0))
    F_t = fundamental_8pt(apply(T1, x1), apply(T2, x2), normalization="none")
    expected = np.linalg.inv(T2).T @ F_TRUE @ np.linalg.inv(T1)
    np.testing.assert_allclose(aligned(F_t, expected), aligned(expected, expected), rtol=0,
                               atol=EXACT_TOL)


@pytest.mark.parametrize("normalization", NORMALIZATIONS)
def test_8pt_swapping_views_gives_transpose(rng, normalization):
    x1, x2 = scene(rng, 25, noise=1.0)
    F = fundamental_8pt(x1, x2, normalization=normalization)
    F_swapped = fundamental_8pt(x2, x1, normalization=normalization)
    np.testing.assert_allclose(aligned(F_swapped, F.T), F.T, rtol=0, atol=INVARIANCE_TOL)


# --- 7-point --------------------------------------------------------------------------------
@pytest.mark.parametrize("trial", range(5))
def test_7pt_true_f_is_a_candidate(rng, trial):
    x1, x2 = scene(rng, 7)
    candidates = fundamental_7pt(x1, x2)
    assert 1 <= len(candidates) <= 3
    errors = [np.abs(aligned(F) - F_TRUE).max() for F in candidates]
    assert min(errors) < SEVEN_POINT_TOL


@pytest.mark.parametrize("trial", range(5))
def test_7pt_every_candidate_satisfies_constraints_and_det0(rng, trial):
    x1, x2 = scene(rng, 7, noise=2.0)  # noise: the other roots are genuinely different
    candidates = fundamental_7pt(x1, x2)
    assert candidates
    for F in candidates:
        assert np.linalg.norm(F) == pytest.approx(1.0, abs=1e-14)
        assert F.flat[np.argmax(np.abs(F))] > 0
        assert normalized_residuals(F, x1, x2).max() < CONSTRAINT_TOL
        assert abs(np.linalg.det(F)) < CONSTRAINT_TOL


def test_7pt_finds_one_or_three_real_solutions(rng):
    # the cubic has one real root for some random configurations and three for others;
    # complex roots must be dropped, not returned by their real parts
    counts = {len(fundamental_7pt(*scene(rng, 7, noise=2.0))) for _ in range(40)}
    assert {1, 3} <= counts <= {1, 2, 3}


def test_7pt_degenerate_configurations_give_no_candidate(rng):
    x1, x2 = scene(rng, 7)
    x1[1], x2[1] = x1[0], x2[0]  # a repeated match: rank 6 design matrix
    assert fundamental_7pt(x1, x2) == []
    same = np.tile([[100.0, 200.0]], (7, 1))  # all points of image 1 coincide
    assert fundamental_7pt(same, x2) == []
    assert fundamental_7pt(*planar_scene(rng, 7)) == []  # planar scene: rank <= 6


# --- error measures -------------------------------------------------------------------------
X_TRANSLATION_F = geometry.hat([1.0, 0.0, 0.0])  # K = I, t along x: horizontal epipolar lines


def test_sampson_error_is_zero_on_exact_matches(rng):
    x1, x2 = scene(rng, 100)
    assert sampson_error(F_TRUE, x1, x2).max() < SAMPSON_EXACT_TOL
    assert symmetric_epipolar_error(F_TRUE, x1, x2).max() < SAMPSON_EXACT_TOL


def test_sampson_error_pure_x_translation(rng):
    x1 = rng.uniform(-500, 500, (20, 2))
    x2 = x1 + np.column_stack([rng.uniform(-100, 100, 20), rng.uniform(-5, 5, 20)])
    dy = np.abs(x2[:, 1] - x1[:, 1])
    np.testing.assert_allclose(sampson_error(X_TRANSLATION_F, x1, x2), dy / np.sqrt(2),
                               rtol=1e-12)
    # each point is |dy| from the other's (horizontal) epipolar line
    np.testing.assert_allclose(symmetric_epipolar_error(X_TRANSLATION_F, x1, x2),
                               np.sqrt(2) * dy, rtol=1e-12)


def test_error_measures_are_scale_invariant_and_ordered(rng):
    x1, x2 = scene(rng, 50, noise=3.0)
    d = sampson_error(F_TRUE, x1, x2)
    np.testing.assert_allclose(sampson_error(-7.5 * F_TRUE, x1, x2), d, rtol=1e-12,
                               atol=SAMPSON_EXACT_TOL)
    sym = symmetric_epipolar_error(F_TRUE, x1, x2)
    np.testing.assert_allclose(symmetric_epipolar_error(1e-3 * F_TRUE, x1, x2), sym,
                               rtol=1e-12, atol=SAMPSON_EXACT_TOL)
    # sym / sampson = sqrt((a^2 + b^2)(1/a^2 + 1/b^2)) >= 2 for line normals a, b
    assert np.all(sym >= 2 * d * (1 - 1e-12))
    assert np.all(d > 0)


def test_error_measures_never_nan_where_lines_are_undefined():
    F = geometry.hat([0.0, 0.0, 1.0])  # forward motion, K = I: epipoles at the origin
    x1 = np.array([[0.0, 0.0], [0.0, 0.0], [3.0, 4.0]])
    x2 = np.array([[0.0, 0.0], [5.0, 1.0], [6.0, 8.0]])
    F_inf = np.zeros((3, 3))
    F_inf[2, 2] = 1.0  # every epipolar line is the line at infinity, x2^T F x1 = 1
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        d = sampson_error(F, x1, x2)
        sym = symmetric_epipolar_error(F, x1, x2)
        d_inf = sampson_error(F_inf, x1, x2)
        sym_inf = symmetric_epipolar_error(F_inf, x1, x2)
    # x1 at the epipole satisfies the constraint with any x2: 0/0 counts as distance 0
    np.testing.assert_array_equal(d[:2], 0.0)
    np.testing.assert_array_equal(sym[:2], 0.0)
    assert d[2] == pytest.approx(0.0, abs=1e-12)  # collinear with the epipole: on the line
    # the constraint fails but no line exists to measure a distance to: inf, not NaN
    np.testing.assert_array_equal(d_inf, np.inf)
    np.testing.assert_array_equal(sym_inf, np.inf)


# --- robust estimation ----------------------------------------------------------------------
def _method_or_skip(method: str) -> None:
    if method == "magsac":
        pytest.importorskip("cv2")


@pytest.mark.parametrize("method", METHODS_ROBUST)
def test_robust_finds_true_inliers_with_half_outliers(rng, method):
    _method_or_skip(method)
    x1, x2 = scene(rng, ROBUST_POINTS, noise=NOISE_PX)
    x2, truth = with_outliers(rng, x1, x2, OUTLIER_FRACTION)
    result = estimate_fundamental(x1, x2, method=method, threshold=ROBUST_THRESHOLD, rng=rng)
    assert result and result.status == Status.OK
    found = result.inliers
    recall = np.count_nonzero(found & truth) / np.count_nonzero(truth)
    precision = np.count_nonzero(found & truth) / np.count_nonzero(found)
    assert recall >= MIN_RECALL, result.diagnostics.message
    assert precision >= MIN_PRECISION, result.diagnostics.message
    assert np.median(sampson_error(result.F, x1[truth], x2[truth])) < MAX_MEDIAN_SAMPSON
    # F is our 8-point fit on the reported inliers, and the mask is our Sampson test
    np.testing.assert_allclose(aligned(result.F, fundamental_8pt(x1[found], x2[found])),
                               fundamental_8pt(x1[found], x2[found]), atol=1e-6)
    np.testing.assert_array_equal(found, sampson_error(result.F, x1, x2) < ROBUST_THRESHOLD)
    scores = result.diagnostics.scores
    assert scores["method"] == method
    assert scores["num_inliers"] == result.num_inliers
    assert scores["inlier_ratio"] == pytest.approx(result.num_inliers / ROBUST_POINTS)
    assert 0 < scores["rms_sampson_error"] < ROBUST_THRESHOLD
    assert result.diagnostics.residual == scores["rms_sampson_error"]
    assert scores["homography_inlier_ratio"] < PLANE_HINT_RATIO
    assert result.diagnostics.configuration is None
    assert result.diagnostics.singular_values.shape == (9,)
    assert "inliers" in result.diagnostics.message
    json.dumps(result.as_dict())  # diagnostics are JSON-ready


def test_lo_ransac_counts_iterations_adaptively(rng):
    x1, x2 = scene(rng, ROBUST_POINTS, noise=NOISE_PX)
    x2, _ = with_outliers(rng, x1, x2, OUTLIER_FRACTION)
    result = estimate_fundamental(x1, x2, method="lo-ransac", threshold=ROBUST_THRESHOLD,
                                  rng=rng)
    expected = adaptive_iterations(result.num_inliers, ROBUST_POINTS, 7, 0.999, 10000)
    # stops near the count implied by the final inlier ratio, far below max_iterations
    assert 0.5 * expected <= result.num_iterations <= 2 * expected
    assert result.diagnostics.scores["iterations"] == result.num_iterations
    assert result.diagnostics.scores["local_optimizations"] >= 1


def test_lo_ransac_is_reproducible_from_the_seed(rng):
    x1, x2 = scene(rng, 60, noise=NOISE_PX)
    x2, _ = with_outliers(rng, x1, x2, 0.3)
    a = estimate_fundamental(x1, x2, method="lo-ransac", rng=123)
    b = estimate_fundamental(x1, x2, method="lo-ransac", rng=np.random.default_rng(123))
    np.testing.assert_array_equal(a.F, b.F)
    np.testing.assert_array_equal(a.inliers, b.inliers)
    assert a.num_iterations == b.num_iterations


def test_lo_ransac_respects_max_iterations(rng):
    x1, x2 = scene(rng, 100, noise=NOISE_PX)
    x2, _ = with_outliers(rng, x1, x2, 0.8)
    result = estimate_fundamental(x1, x2, method="lo-ransac", max_iterations=7, rng=rng)
    assert result.num_iterations == 7


@pytest.mark.parametrize("method", METHODS_ROBUST)
def test_too_few_inliers_is_a_falsy_result(rng, method):
    _method_or_skip(method)
    x1 = rng.uniform(0, 640, (30, 2))
    x2 = rng.uniform(0, 480, (30, 2))  # no epipolar geometry: only a sample fits exactly
    result = estimate_fundamental(x1, x2, method=method, threshold=TINY_THRESHOLD,
                                  max_iterations=200, rng=rng)
    assert not result
    assert result.status == Status.TOO_FEW_INLIERS
    assert result.F is None
    assert result.num_inliers < 8
    assert "inliers" in result.diagnostics.message or "OpenCV" in result.diagnostics.message
    assert result.diagnostics.scores["method"] == method
    json.dumps(result.as_dict())


def test_method_8pt_is_a_plain_fit_on_all_points(rng):
    x1, x2 = scene(rng, 30, noise=NOISE_PX)
    result = estimate_fundamental(x1, x2, method="8pt", normalization="non-isotropic",
                                  rng=rng)
    assert result
    assert result.inliers.all() and result.num_iterations == 0
    np.testing.assert_allclose(result.F, fundamental_8pt(x1, x2, "non-isotropic"), atol=1e-12)
    assert result.diagnostics.scores["method"] == "8pt"


def test_auto_uses_magsac_when_opencv_is_installed(rng):
    pytest.importorskip("cv2")
    x1, x2 = scene(rng, 50, noise=NOISE_PX)
    result = estimate_fundamental(x1, x2, rng=rng)
    assert result and result.diagnostics.scores["method"] == "magsac"


def test_without_opencv_auto_falls_back_and_magsac_explains(rng, monkeypatch):
    monkeypatch.setitem(sys.modules, "cv2", None)  # makes `import cv2` raise ImportError
    x1, x2 = scene(rng, 50, noise=NOISE_PX)
    result = estimate_fundamental(x1, x2, rng=rng)
    assert result and result.diagnostics.scores["method"] == "lo-ransac"
    with pytest.raises(ImportError, match="OpenCV"):
        estimate_fundamental(x1, x2, method="magsac")


def fake_opencv(find_fundamental):
    """A stand-in for the cv2 module with just what estimate_fundamental uses."""
    error = type("error", (Exception,), {})

    def find_homography(p1, p2, method, threshold, maxIters, confidence):  # noqa: N803
        return None, None  # "no homography": the plane hint is then None

    return types.SimpleNamespace(USAC_MAGSAC=38, error=error,
                                 findFundamentalMat=find_fundamental,
                                 findHomography=find_homography)


def test_magsac_inliers_are_recomputed_with_our_sampson_error(rng, monkeypatch):
    x1, x2 = scene(rng, ROBUST_POINTS, noise=NOISE_PX)
    x2, truth = with_outliers(rng, x1, x2, OUTLIER_FRACTION)
    polluted = truth.copy()
    polluted[np.flatnonzero(~truth)[:4]] = True  # OpenCV's mask with 4 outliers in it
    dropped = np.flatnonzero(truth)[:5]
    polluted[dropped] = False  # ... and 5 inliers missing
    calls = []

    def find(p1, p2, method, threshold, confidence, max_iterations):
        calls.append((method, threshold, confidence, max_iterations))
        return 3.0 * F_TRUE, polluted.astype(np.uint8)[:, None]

    monkeypatch.setitem(sys.modules, "cv2", fake_opencv(find))
    result = estimate_fundamental(x1, x2, method="auto", threshold=ROBUST_THRESHOLD,
                                  confidence=0.99, max_iterations=321)
    assert calls == [(38, ROBUST_THRESHOLD, 0.99, 321)]
    assert result and result.diagnostics.scores["method"] == "magsac"
    np.testing.assert_array_equal(result.inliers,
                                  sampson_error(result.F, x1, x2) < ROBUST_THRESHOLD)
    assert not np.any(result.inliers & ~truth)  # the 4 outliers are gone
    assert np.count_nonzero(result.inliers[dropped]) >= 4  # the dropped inliers are back


@pytest.mark.parametrize("failure", ["none", "raises"])
def test_opencv_failures_are_falsy_results(rng, monkeypatch, failure):
    x1, x2 = scene(rng, 30, noise=NOISE_PX)
    stub = None

    def find(*args):
        if failure == "raises":
            raise stub.error("(-2) not enough points")
        return None, None

    stub = fake_opencv(find)
    monkeypatch.setitem(sys.modules, "cv2", stub)
    result = estimate_fundamental(x1, x2, method="magsac")
    assert not result and result.status == Status.TOO_FEW_INLIERS and result.F is None
    assert "OpenCV" in result.diagnostics.message


def test_final_refit_iterates_until_the_inliers_are_stable():
    # toy model: the mean of 1D values; the starting mask holds 5 outliers at 1.5
    values = np.r_[np.linspace(-0.05, 0.05, 20), np.full(5, 1.5)]
    fit = final_refit(np.ones(25, dtype=bool), residuals=lambda m: np.abs(values - m),
                      refit=lambda mask: float(values[mask].mean()), threshold=1.0,
                      min_refit=2)
    assert fit is not None
    model, r = fit
    assert model == pytest.approx(0.0, abs=1e-12)  # first refit is 0.3; refined to 0
    np.testing.assert_array_equal(r < 1.0, np.arange(25) < 20)
    assert final_refit(np.arange(25) < 1, residuals=np.abs, refit=lambda m: 0.0,
                       threshold=1.0, min_refit=2) is None


@pytest.mark.parametrize("method", ["lo-ransac", "magsac", "8pt"])
def test_exactly_planar_scene_is_degenerate(rng, method):
    _method_or_skip(method)
    x1, x2 = planar_scene(rng, 60)
    result = estimate_fundamental(x1, x2, method=method, rng=rng)
    assert not result
    assert result.status == Status.DEGENERATE
    assert result.F is None
    assert result.diagnostics.message


@pytest.mark.parametrize("method", METHODS_ROBUST)
def test_noisy_planar_scene_is_flagged(rng, method):
    _method_or_skip(method)
    x1, x2 = planar_scene(rng, 100, noise=NOISE_PX)
    result = estimate_fundamental(x1, x2, method=method, threshold=ROBUST_THRESHOLD, rng=rng)
    assert result.diagnostics.configuration == "dominant plane or pure rotation"
    assert result.diagnostics.scores["homography_inlier_ratio"] >= PLANE_HINT_RATIO
    assert "homography" in result.diagnostics.message


def test_coincident_points_are_degenerate_not_a_crash(rng):
    x1 = np.tile([[10.0, 20.0]], (20, 1))
    x2 = rng.uniform(0, 500, (20, 2))
    result = estimate_fundamental(x1, x2, method="lo-ransac", rng=rng)
    assert result.status == Status.DEGENERATE and not result
    assert "coincide" in result.diagnostics.message


def test_adaptive_iterations():
    assert adaptive_iterations(100, 200, 7, 0.999, 10000) == 881  # log(1e-3)/log(1-2^-7)
    assert adaptive_iterations(0, 200, 7, 0.999, 10000) == 10000
    assert adaptive_iterations(200, 200, 7, 0.999, 10000) == 1
    assert adaptive_iterations(10, 200, 7, 0.999, 500) == 500
    counts = [adaptive_iterations(k, 100, 7, 0.99, 10**9) for k in range(20, 101, 10)]
    assert counts == sorted(counts, reverse=True)


# --- input validation -----------------------------------------------------------------------
GOOD = np.random.default_rng(0).uniform(0, 500, (12, 2))
GOOD2 = np.random.default_rng(1).uniform(0, 500, (12, 2))
WITH_NAN = GOOD.copy()
WITH_NAN[3, 1] = np.nan


@pytest.mark.parametrize(("call", "match"), [
    (lambda: fundamental_8pt(GOOD[:7], GOOD2[:7]), r"x1: expected at least 8 points, got 7"),
    (lambda: fundamental_8pt(GOOD, GOOD2[:10]), r"same number of points, got 12 and 10"),
    (lambda: fundamental_8pt(np.zeros((12, 4)), GOOD2), r"x1: .*shape \(N, 2\), got .*\(12, 4\)"),
    (lambda: fundamental_8pt(GOOD[:, 0], GOOD2), r"x1: .*shape \(N, 2\), got shape \(12,\)"),
    (lambda: fundamental_8pt(GOOD, WITH_NAN), r"x2: expected finite values, got 1 NaN"),
    (lambda: fundamental_8pt(GOOD, "abc"), r"x2: expected numbers"),
    (lambda: fundamental_8pt(GOOD, GOOD2, normalization="hartley"),
     r"normalization: expected one of .*got 'hartley'"),
    (lambda: fundamental_8pt(GOOD, GOOD2, weights=np.ones(11)),
     r"weights: expected 12 numbers, got shape \(11,\)"),
    (lambda: fundamental_8pt(GOOD, GOOD2, weights=-np.ones(12)), r"weights: .*non-negative"),
    (lambda: fundamental_8pt(GOOD, GOOD2, weights=np.r_[np.ones(7), np.zeros(5)]),
     r"weights: expected at least 8 positive weights, got 7"),
    (lambda: fundamental_8pt(np.tile([[1.0, 2.0]], (12, 1)), GOOD2), r"x1: all points coincide"),
    (lambda: fundamental_7pt(GOOD[:8], GOOD2[:8]), r"expected exactly 7 points, got 8"),
    (lambda: fundamental_7pt(GOOD[:6], GOOD2[:6]), r"x1: expected at least 7 points, got 6"),
    (lambda: fundamental_7pt(WITH_NAN[:7], GOOD2[:7]), r"x1: expected finite values"),
    (lambda: sampson_error(np.eye(3)[:, :2], GOOD, GOOD2),
     r"F: expected an array of shape \(3, 3\), got shape \(3, 2\)"),
    (lambda: sampson_error(np.full((3, 3), np.nan), GOOD, GOOD2), r"F: expected finite"),
    (lambda: sampson_error(np.eye(3), GOOD, GOOD2[:5]), r"same number of points"),
    (lambda: sampson_error(np.eye(3), np.zeros((0, 2)), np.zeros((0, 2))),
     r"x1: expected at least 1 points, got 0"),
    (lambda: symmetric_epipolar_error(np.eye(4), GOOD, GOOD2), r"F: expected .*\(3, 3\)"),
    (lambda: symmetric_epipolar_error(np.eye(3), GOOD, WITH_NAN), r"x2: expected finite"),
    (lambda: estimate_fundamental(GOOD[:7], GOOD2[:7]), r"x1: expected at least 8 points"),
    (lambda: estimate_fundamental(GOOD, GOOD2[:9]), r"same number of points, got 12 and 9"),
    (lambda: estimate_fundamental(WITH_NAN, GOOD2), r"x1: expected finite values"),
    (lambda: estimate_fundamental(GOOD, GOOD2, method="ransac"),
     r"method: expected one of 'auto', 'magsac', 'lo-ransac', '8pt', got 'ransac'"),
    (lambda: estimate_fundamental(GOOD, GOOD2, threshold=0), r"threshold: .*positive.*got 0"),
    (lambda: estimate_fundamental(GOOD, GOOD2, threshold=-1.0), r"threshold: .*got -1.0"),
    (lambda: estimate_fundamental(GOOD, GOOD2, threshold=float("nan")), r"threshold: "),
    (lambda: estimate_fundamental(GOOD, GOOD2, threshold="big"), r"threshold: .*got 'big'"),
    (lambda: estimate_fundamental(GOOD, GOOD2, confidence=1.0),
     r"confidence: expected a number strictly between 0 and 1, got 1.0"),
    (lambda: estimate_fundamental(GOOD, GOOD2, confidence=0), r"confidence: .*got 0"),
    (lambda: estimate_fundamental(GOOD, GOOD2, confidence="high"), r"confidence: .*'high'"),
    (lambda: estimate_fundamental(GOOD, GOOD2, max_iterations=0),
     r"max_iterations: expected a positive integer, got 0"),
    (lambda: estimate_fundamental(GOOD, GOOD2, max_iterations=2.5), r"max_iterations: .*2.5"),
    (lambda: estimate_fundamental(GOOD, GOOD2, max_iterations=True), r"max_iterations: .*True"),
    (lambda: estimate_fundamental(GOOD, GOOD2, rng="seed"), r"rng: expected a numpy Generator"),
    (lambda: estimate_fundamental(GOOD, GOOD2, normalization="isotropc"),
     r"normalization: expected one of"),
])
def test_input_errors(call, match):
    with pytest.raises(InputError, match=match):
        call()
