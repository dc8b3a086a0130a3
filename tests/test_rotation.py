"""calibrate_rotating (Hartley's linear algorithm): exact full K with the principal point off
the origin, where OpenCV's calibrateRotatingCamera is wrong; degeneracies; noise."""

from __future__ import annotations

import numpy as np
import pytest

import selfcal
from selfcal import InputError, Status
from selfcal.geometry import intrinsics, intrinsics_error, rotation_about
from selfcal.rotation import rotating_camera_equations
from selfcal.simulation import ma_protocol, pure_rotation

K_TOL = 1e-8  # relative Frobenius error of K on exact homographies
OPENCV_MIN_ERROR = 0.01  # OpenCV's relative focal error off-centre is ~5-15 %
NOISE_MEAN_ERR = 7.0  # % at 2 px (the benchmark target), 20 trials
IMAGE = (500, 500)


def _err(K_true, K):
    return np.linalg.norm(K - K_true) / np.linalg.norm(K_true)


def test_ma_protocol_pure_rotation_exact():
    """X-Y rotations of 20 degrees, K of eq. 18: principal point (250, 250), not 0."""
    trial = ma_protocol("X-Y", 20.0, tr_ratio=0.0, rng=1)
    for size in (IMAGE, None):
        cal = selfcal.calibrate_rotating(trial.exact_homographies(), image_size=size)
        assert cal and cal.status == Status.OK
        assert _err(trial.K, cal.K) < K_TOL
    d = cal.diagnostics
    assert d["constraints_per_H"] == [4, 4] and d["numerical_rank"] == 5
    assert np.allclose(d["rotation_angles_deg"], [20.0, 20.0])


def test_full_K_with_skew_aspect_and_offset_principal_point(rng):
    K = intrinsics(830.0, (410.0, 190.0), aspect=0.93, skew=6.5)
    axes = [rng.normal(size=3) for _ in range(3)]
    scene = pure_rotation(axes, 12.0, rng, K=K)
    Hs = [scene.homography(0, k) for k in (1, 2, 3)]
    cal = selfcal.calibrate_rotating(Hs, image_size=(800, 600))
    assert _err(K, cal.K) < K_TOL
    # any pairs, any scale and sign
    Hs2 = [-2.5 * scene.homography(1, 2), 1e-3 * scene.homography(3, 0)]
    assert _err(K, selfcal.calibrate_rotating(Hs2).K) < K_TOL


def test_opencv_is_wrong_off_centre_and_we_are_exact():
    """cv2.detail.calibrateRotatingCamera assumes the principal point at the origin."""
    cv2 = pytest.importorskip("cv2")
    K = intrinsics(800.0, (320.0, 240.0))
    scene = pure_rotation(("X", "Y", "Z"), 20.0, 0, K=K)
    Hs = [scene.homography(0, k) for k in (1, 2, 3)]
    ok, K_cv = cv2.detail.calibrateRotatingCamera([h.astype(np.float64) for h in Hs])
    assert ok
    K_cv = K_cv / K_cv[2, 2]
    focal_err = abs(0.5 * (K_cv[0, 0] + K_cv[1, 1]) - 800.0) / 800.0
    assert focal_err > OPENCV_MIN_ERROR or _err(K, K_cv) > OPENCV_MIN_ERROR
    ours = selfcal.calibrate_rotating(Hs, image_size=(640, 480))
    assert _err(K, ours.K) < K_TOL
    # with the principal point at the origin OpenCV is right: the difference is the offset
    K0 = intrinsics(800.0, (0.0, 0.0))
    scene0 = pure_rotation(("X", "Y", "Z"), 20.0, 0, K=K0)
    ok, K_cv0 = cv2.detail.calibrateRotatingCamera(
        [scene0.homography(0, k).astype(np.float64) for k in (1, 2, 3)])
    assert _err(K0, K_cv0 / K_cv0[2, 2]) < 1e-6


def test_lemma2_rows_rank():
    """The rows of H w H^T = w have rank 4 for a generic rotation, 2 for pi, 0 for I."""
    K = intrinsics(500.0, (300.0, 200.0))
    Ki = np.linalg.inv(K)
    for angle, rank in ((0.4, 4), (np.pi, 2), (0.0, 0)):
        H = K @ rotation_about([1.0, 2.0, 0.5], angle) @ Ki
        s = np.linalg.svd(rotating_camera_equations(H), compute_uv=False)
        assert int(np.sum(s > 1e-9 * max(1.0, s[0]))) == rank
        w = K @ K.T
        assert np.abs(rotating_camera_equations(H) @ w[np.triu_indices(3)]).max() < 1e-8 * (
            np.abs(w).max())


def test_same_axis_is_rank_deficient():
    scene = pure_rotation(("X", "X"), 15.0, 0, K=intrinsics(700.0, (320.0, 240.0)))
    Hs = [scene.homography(0, 1), scene.homography(0, 2)]
    cal = selfcal.calibrate_rotating(Hs)
    assert cal.status == Status.RANK_DEFICIENT and cal.K is None and not cal
    assert "rank 4 < 5" in cal.diagnostics.message


def test_identity_homographies_are_degenerate():
    cal = selfcal.calibrate_rotating([np.eye(3), 3.0 * np.eye(3)])
    assert cal.status == Status.DEGENERATE and "identity" in cal.diagnostics.message


def test_rotation_by_pi_counts_two():
    K = intrinsics(700.0, (320.0, 240.0))
    Ki = np.linalg.inv(K)
    Hs = [K @ rotation_about([0, 1, 0], np.pi) @ Ki, K @ rotation_about([1, 0, 0], np.pi) @ Ki]
    cal = selfcal.calibrate_rotating(Hs, image_size=(640, 480))
    assert cal.diagnostics["constraints_per_H"] == [2, 2]
    assert cal.status == Status.RANK_DEFICIENT


def test_not_positive_definite():
    """Homographies that are not conjugate rotations (random, seed pinned): no valid DIAC."""
    g = np.random.default_rng(5)
    Hs = [np.eye(3) + 0.4 * g.normal(size=(3, 3)) for _ in range(3)]
    cal = selfcal.calibrate_rotating(Hs)
    assert cal.status == Status.NOT_POSITIVE_DEFINITE and cal.K is None
    assert "positive definite" in cal.diagnostics.message


def test_input_errors():
    H = np.eye(3)
    with pytest.raises(InputError, match="at least 2"):
        selfcal.calibrate_rotating([H])
    with pytest.raises(InputError):
        selfcal.calibrate_rotating([np.zeros((3, 4))] * 2)
    with pytest.raises(InputError, match="NaN"):
        selfcal.calibrate_rotating([H, np.full((3, 3), np.nan)])
    with pytest.raises(InputError, match="singular"):
        selfcal.calibrate_rotating([H, np.zeros((3, 3))])
    with pytest.raises(InputError, match="image_size"):
        selfcal.calibrate_rotating([H, H], image_size=(-1, 5))


@pytest.mark.slow
def test_noise_within_target():
    g = np.random.default_rng(19970101)
    errs = []
    for _ in range(20):
        trial = ma_protocol("X-Y", 20.0, tr_ratio=0.0, noise=2.0, rng=g)
        cal = selfcal.calibrate_rotating(trial.homographies(), image_size=IMAGE)
        errs.append(intrinsics_error(trial.K, cal.K) if cal else np.inf)
    assert np.mean(errs) < NOISE_MEAN_ERR
