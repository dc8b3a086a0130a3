"""selfcal undistort: a bright dot drawn where the lens puts it comes back to where a pinhole
would see it."""

from __future__ import annotations

import json

import numpy as np
import pytest

from selfcal.cli.main import main
from selfcal.geometry import Camera


def _dot_image(xy: np.ndarray, size=(640, 480)) -> np.ndarray:
    w, h = size
    gx, gy = np.meshgrid(np.arange(w), np.arange(h))
    return (255 * np.exp(-((gx - xy[0]) ** 2 + (gy - xy[1]) ** 2) / (2 * 2.0**2))).astype(
        np.uint8)


@pytest.mark.parametrize("model, params", [("RADIAL", [-0.25, 0.05]),
                                           ("SIMPLE_RADIAL", [0.1]), ("DIVISION", [-0.2])])
def test_a_distorted_dot_returns_to_its_pinhole_position(tmp_path, model, params):
    cv2 = pytest.importorskip("cv2")
    cam = Camera(model, 500.0, 319.5, 239.5, tuple(params))
    X = np.array([[0.45, 0.3, 1.0]])
    ideal = X[0, :2] * 500.0 + [319.5, 239.5]
    seen = cam.project(X)[0]
    cv2.imwrite(str(tmp_path / "dot.png"), _dot_image(seen))
    cal = {"status": "OK", "K": cam.K.tolist(), "camera_model": model, "distortion": params}
    (tmp_path / "cal.json").write_text(json.dumps(cal))
    rc = main(["undistort", str(tmp_path / "dot.png"), "--calibration",
               str(tmp_path / "cal.json"), "--out", str(tmp_path / "out")])
    assert rc == 0
    img = cv2.imread(str(tmp_path / "out" / "dot.png"), cv2.IMREAD_GRAYSCALE).astype(float)
    ys, xs = np.nonzero(img > 0.5 * img.max())
    wts = img[ys, xs]
    centre = np.array([np.sum(xs * wts), np.sum(ys * wts)]) / wts.sum()
    assert np.linalg.norm(seen - ideal) > 5  # the lens moved it
    assert np.linalg.norm(centre - ideal) < 0.5


def test_a_calibration_without_k_is_an_input_error(tmp_path):
    (tmp_path / "cal.json").write_text(json.dumps({"status": "DEGENERATE", "K": None}))
    (tmp_path / "a.png").write_bytes(b"")
    rc = main(["undistort", str(tmp_path / "a.png"), "--calibration",
               str(tmp_path / "cal.json"), "--out", str(tmp_path / "o")])
    assert rc == 2
