"""Camera models with distortion (selfcal.geometry.Camera): round trips to 1e-9 px, the
Jacobians against finite differences, the conversions."""

from __future__ import annotations

import numpy as np
import pytest

from selfcal import InputError
from selfcal.geometry import CAMERA_MODELS, Camera

CAMERAS = [Camera("SIMPLE_PINHOLE", 600.0, 320.0, 240.0),
           Camera("SIMPLE_RADIAL", 600.0, 320.0, 240.0, (-0.25,)),
           Camera("SIMPLE_RADIAL", 600.0, 320.0, 240.0, (0.1,)),
           Camera("RADIAL", 600.0, 320.0, 240.0, (-0.3, 0.08)),
           Camera("DIVISION", 600.0, 320.0, 240.0, (-0.2,)),
           Camera("DIVISION", 600.0, 320.0, 240.0, (0.15,))]


def _points(seed: int, n: int = 200) -> np.ndarray:
    g = np.random.default_rng(seed)
    return np.column_stack([g.uniform(-0.55, 0.55, n), g.uniform(-0.4, 0.4, n),
                            np.ones(n)]) * g.uniform(2, 9, n)[:, None]


@pytest.mark.parametrize("cam", CAMERAS, ids=lambda c: f"{c.model}{c.params}")
def test_project_then_undistort_round_trips_to_1e9_px(cam):
    X = _points(1)
    xy = cam.project(X)
    pin = cam.undistort_pixels(xy)
    ideal = X[:, :2] / X[:, 2:] * cam.f + [cam.cx, cam.cy]
    assert np.abs(pin - ideal).max() < 1e-9
    n = X[:, :2] / X[:, 2:]
    assert np.abs(cam.distort(cam.undistort(cam.distort(n))) - cam.distort(n)).max() < 1e-12


@pytest.mark.parametrize("cam", CAMERAS[1:], ids=lambda c: f"{c.model}{c.params}")
def test_distortion_jacobians_match_finite_differences(cam):
    n = _points(2, 30)[:, :2] / _points(2, 30)[:, 2:]
    dudn, dudp = cam.distort_jacobian(n)
    h = 1e-7
    for k in range(2):
        e = np.zeros(2)
        e[k] = h
        num = (cam.distort(n + e) - cam.distort(n - e)) / (2 * h)
        assert np.abs(dudn[:, :, k] - num).max() < 1e-6
    for k in range(len(cam.params)):
        p = np.array(cam.params)
        hi = Camera(cam.model, cam.f, cam.cx, cam.cy, tuple(p + np.eye(len(p))[k] * h))
        lo = Camera(cam.model, cam.f, cam.cx, cam.cy, tuple(p - np.eye(len(p))[k] * h))
        num = (hi.distort(n) - lo.distort(n)) / (2 * h)
        assert np.abs(dudp[:, :, k] - num).max() < 1e-6


def test_the_polynomial_models_are_opencvs_convention():
    cv2 = pytest.importorskip("cv2")
    cam = Camera("RADIAL", 600.0, 320.0, 240.0, (-0.3, 0.08))
    X = _points(3)
    ours = cam.project(X)
    theirs, _ = cv2.projectPoints(X, np.zeros(3), np.zeros(3), cam.K,
                                  cam.opencv_coefficients())
    assert np.abs(ours - theirs.reshape(-1, 2)).max() < 1e-9


def test_the_division_model_converts_to_opencv_within_a_fraction_of_a_pixel():
    cam = Camera("DIVISION", 600.0, 320.0, 240.0, (-0.2,))
    X = _points(4)
    corner = np.hypot(320, 240) / 600  # the image's corner, normalized
    k = cam.opencv_coefficients(max_radius=corner)
    approx = Camera("RADIAL", 600.0, 320.0, 240.0, tuple(k[:2]))
    n = X[:, :2] / X[:, 2:]
    r2 = np.sum(n * n, axis=1)
    u = n * (1 + k[0] * r2 + k[1] * r2**2 + k[4] * r2**3)[:, None]
    assert np.abs(u * 600 + [320, 240] - cam.project(X)).max() < 0.05
    assert approx.model == "RADIAL"


def test_bad_cameras_are_input_errors():
    assert set(CAMERA_MODELS) == {"SIMPLE_PINHOLE", "SIMPLE_RADIAL", "RADIAL", "DIVISION"}
    with pytest.raises(InputError, match="model"):
        Camera("FISHEYE", 600.0, 0.0, 0.0)
    with pytest.raises(InputError, match="params"):
        Camera("RADIAL", 600.0, 0.0, 0.0, (0.1,))
    with pytest.raises(InputError, match="f > 0"):
        Camera("SIMPLE_PINHOLE", -1.0, 0.0, 0.0)
    with pytest.raises(InputError, match="beyond"):  # k1 = -0.5 peaks at |u| = 0.54
        Camera("SIMPLE_RADIAL", 600.0, 0.0, 0.0, (-0.5,)).undistort(np.array([[0.6, 0.0]]))
    with pytest.raises(InputError, match="Z > 0"):
        Camera("SIMPLE_PINHOLE", 600.0, 0.0, 0.0).project(np.array([[0.0, 0.0, -1.0]]))
