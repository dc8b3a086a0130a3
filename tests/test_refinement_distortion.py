"""Radial distortion in the bundle adjustment: models "f+k1" and "f+k1k2" (COLMAP's
SIMPLE_RADIAL and RADIAL, on the normalized radius)."""

from __future__ import annotations

import numpy as np
import pytest

from selfcal import CalibrationOptions, InputError, Status
from selfcal.datasets.io import colmap_camera, write_opencv_camera
from selfcal.refinement import reduce_camera_model, refine_calibration, select_camera_model
from selfcal.refinement._bundle import Problem, intrinsics_model
from selfcal.simulation.motions import look_at
from selfcal.tracks import Tracks


def _distorted_tracks(k1: float, k2: float, noise: float, seed: int, views: int = 10,
                      n: int = 150, f: float = 600.0):
    """Views of one scene with radial distortion on the normalized radius."""
    g = np.random.default_rng(seed)
    K = np.array([[f, 0, 319.5], [0, f, 239.5], [0, 0, 1.0]])
    px = g.uniform([10, 10], [630, 470], size=(n, 2))
    z = g.uniform(4.0, 8.0, size=n)
    X = np.linalg.solve(K, np.column_stack([px, np.ones(n)]).T).T * z[:, None]
    centre = X.mean(axis=0)
    obs, vis, poses = [], [], []
    for v in range(views):
        # views from up to 2.5 units away from the first, looking at the scene's centre
        if v:
            R, t = look_at(g.uniform(-2.5, 2.5, size=3), centre)
        else:
            R, t = np.eye(3), np.zeros(3)
        Y = X @ R.T + t
        nrm = Y[:, :2] / Y[:, 2:]
        r2 = np.sum(nrm**2, axis=1)
        u = nrm * (1 + k1 * r2 + k2 * r2**2)[:, None]
        x = u * f + [319.5, 239.5] + noise * g.normal(size=(n, 2))
        ok = (Y[:, 2] > 0) & np.all((x > 0) & (x < [640, 480]), axis=1)
        obs.append(np.where(ok[:, None], x, 0.0))
        vis.append(ok)
        poses.append((R, t))
    return Tracks.from_views(obs, np.array(vis)), K, poses


def test_the_radial_jacobian_matches_finite_differences():
    tracks, K, poses = _distorted_tracks(-0.2, 0.05, 0.5, 1, views=3, n=20)
    intr = intrinsics_model("f+k1k2", [K] * 3).at(np.array([610.0, -0.15, 0.02]))
    R = np.stack([r for r, _ in poses])
    t = np.stack([v for _, v in poses])
    t = t / np.linalg.norm(t[1])
    g = np.random.default_rng(2)
    X = np.column_stack([g.uniform(-1, 1, (tracks.num_points, 2)),
                         g.uniform(4, 8, tracks.num_points), np.ones(tracks.num_points)])
    p = Problem(tracks.view, tracks.point, tracks.xy, intr, R, t, X, False, 1)
    x = p.x0() + 1e-3 * g.normal(size=p.n_params)
    J = p.jacobian(x).toarray()
    h = 1e-6
    Jn = np.stack([(p.residuals(x + h * e) - p.residuals(x - h * e)) / (2 * h)
                   for e in np.eye(p.n_params)], axis=1)
    assert np.abs(J - Jn).max() < 1e-4 * max(1.0, np.abs(Jn).max())


@pytest.mark.parametrize("k1", [-0.3, -0.1, 0.1])
def test_f_and_k1_from_ten_distorted_views(k1):
    tracks, K, poses = _distorted_tracks(k1, 0.0, 0.5, 7)
    cal = refine_calibration(tracks, {"K": _focal_times(K, 1.05), "poses": poses},
                             model="f+k1")
    assert cal, cal.diagnostics.message
    f = cal.K[0, 0]
    k1_est = cal.diagnostics.scores["parameters"]["k1"]
    assert abs(f / 600.0 - 1) < 0.005, (f, cal.std)
    assert abs(k1_est - k1) < 0.1 * abs(k1)
    assert abs(k1_est - k1) < 4 * cal.std["k1"]


def _focal_times(K: np.ndarray, factor: float) -> np.ndarray:
    """K with its focal length (only: not the principal point) multiplied by ``factor``."""
    out = K.copy()
    out[0, 0] *= factor
    out[1, 1] *= factor
    return out


@pytest.mark.parametrize("solver", ["auto", "sparse"])
def test_noise_free_distortion_is_exact(solver):
    # started at the pinhole (k1 = k2 = 0), the poses and a focal length 5 % off; 206
    # parameters: the default eliminates the points, "sparse" takes exact TRF steps
    tracks, K, poses = _distorted_tracks(-0.2, 0.03, 0.0, 9, views=5, n=60)
    cal = refine_calibration(tracks, {"K": _focal_times(K, 1.05), "poses": poses},
                             model="f+k1k2", solver=solver)
    assert cal.diagnostics.scores["solver"] == ("reduced" if solver == "auto" else "sparse")
    assert cal, cal.diagnostics.message
    par = cal.diagnostics.scores["parameters"]
    assert abs(par["f"] / 600.0 - 1) < 1e-9
    assert abs(par["k1"] + 0.2) < 1e-8 and abs(par["k2"] - 0.03) < 1e-8


def test_auto_keeps_the_pinhole_on_undistorted_views():
    """With k1 = 0 the model selection keeps SIMPLE_PINHOLE in at least 95 % of seeded
    cases (here 20 of 20 may pass, 19 must)."""
    kept = []
    for seed in range(20):
        tracks, K, poses = _distorted_tracks(0.0, 0.0, 0.5, 100 + seed, views=6, n=100)
        pinhole = refine_calibration(tracks, {"K": K, "poses": poses}, model="f")
        assert pinhole, pinhole.diagnostics.message
        name, cal, notes = select_camera_model(tracks, pinhole)
        kept.append(name)
        assert (cal is pinhole) == (name == "SIMPLE_PINHOLE")
    assert kept.count("SIMPLE_PINHOLE") >= 19, kept


def test_auto_keeps_a_strong_k1():
    tracks, K, poses = _distorted_tracks(-0.25, 0.0, 0.5, 3, views=6, n=100)
    pinhole = refine_calibration(tracks, {"K": K, "poses": poses}, model="f")
    name, cal, notes = select_camera_model(tracks, pinhole)
    assert name in ("SIMPLE_RADIAL", "RADIAL"), notes
    assert abs(cal.diagnostics.scores["parameters"]["k1"] + 0.25) < 0.05
    assert abs(cal.K[0, 0] / 600.0 - 1) < 0.01
    forced, _, _ = select_camera_model(tracks, pinhole, "SIMPLE_RADIAL")
    assert forced == "SIMPLE_RADIAL"


@pytest.mark.parametrize("k1, k2, want", [(-0.3, 0.09, "RADIAL"), (-0.25, 0.0, "SIMPLE_RADIAL"),
                                           (0.0, 0.0, "SIMPLE_PINHOLE")])
def test_reduce_drops_the_terms_the_views_do_not_determine(k1: float, k2: float,
                                                           want: str) -> None:
    """From a RADIAL adjustment downwards: k2 = 0 is dropped, k1 = k2 = 0 both, a real k2
    kept; the kept calibration is the adjustment of that model (its terms near the truth,
    f within 1 %), and each step is noted with the criterion's numbers."""
    tracks, K, poses = _distorted_tracks(k1, k2, 0.5, 7, views=6, n=100)
    radial = refine_calibration(tracks, {"K": K, "poses": poses}, model="f+k1k2")
    assert radial, radial.diagnostics.message
    name, cal, notes = reduce_camera_model(tracks, radial, "RADIAL")
    assert name == want, notes
    assert [n["model"] for n in notes] == ["RADIAL", "SIMPLE_RADIAL", "SIMPLE_PINHOLE"][
        :len(notes)]
    assert notes[-1]["kept"] == (want != "SIMPLE_PINHOLE")
    assert all(not n["kept"] for n in notes[:-1])
    for n in notes:
        term = "k2" if n["model"] == "RADIAL" else "k1"
        assert n["kept"] == (abs(n[term]) > 3 * n[f"{term}_std"]
                             and n["chi2_drop"] > n["bic_penalty"])
        # nested least squares on the same inliers (every step here but k1 = -0.25's last):
        # dropping a term cannot lower the residual sum of squares (with the other model's
        # degrees of freedom, the drops were -0.34 and -0.84)
        if not (k1 and n["model"] == "SIMPLE_RADIAL"):
            assert n["chi2_drop"] > -1e-6, n
    assert (cal is radial) == (want == "RADIAL")
    assert len(cal.distortion) == {"RADIAL": 2, "SIMPLE_RADIAL": 1, "SIMPLE_PINHOLE": 0}[want]
    if cal.distortion:
        assert abs(cal.distortion[0] - k1) < 0.05
    if want == "RADIAL":
        assert abs(cal.distortion[1] - k2) < 3 * cal.distortion_std[1]
    assert abs(cal.K[0, 0] / 600.0 - 1) < 0.01
    with pytest.raises(InputError, match="camera_model"):
        reduce_camera_model(tracks, radial, "auto")


def test_noise_free_undistorted_views_keep_the_pinhole():
    """The criterion is judged at the noise floor of determinacy (0.1 px): on the
    covariance's own sigma (4e-14 px) these noise-free views kept k1 = -1e-15 +- 3e-16."""
    tracks, K, poses = _distorted_tracks(0.0, 0.0, 0.0, 20, views=6, n=100)
    radial = refine_calibration(tracks, {"K": K, "poses": poses}, model="f+k1k2")
    pinhole = refine_calibration(tracks, {"K": K, "poses": poses}, model="f")
    assert radial and pinhole
    name, cal, notes = reduce_camera_model(tracks, radial, "RADIAL")
    assert name == "SIMPLE_PINHOLE", notes
    assert abs(cal.K[0, 0] / 600.0 - 1) < 1e-9
    name, _, notes = select_camera_model(tracks, pinhole)
    assert name == "SIMPLE_PINHOLE", notes


def test_a_radial_term_the_views_do_not_bound_is_not_determined():
    """A narrow field of view (f = 3000 px on 640x480, the corners at r = 0.13): the RADIAL
    fit gave k2 = -11 +- 13 with status OK (its std was compared with f in pixels), and a
    restart from it was an InputError (|k| <= 10). Now it is DEGENERATE and names k2; the
    model without k2 is determined."""
    tracks, K, poses = _distorted_tracks(0.0, 0.0, 0.5, 2, views=6, n=100, f=3000.0)
    cal = refine_calibration(tracks, {"K": K, "poses": poses}, model="f+k1k2")
    assert cal.status == Status.DEGENERATE
    assert cal.diagnostics.scores["undetermined"] == "k2"
    assert "k2 is not determined" in cal.diagnostics.message
    simple = refine_calibration(tracks, {"K": K, "poses": poses}, model="f+k1")
    assert simple, simple.diagnostics.message
    assert simple.diagnostics.scores["undetermined"] is None
    assert abs(simple.K[0, 0] / 3000.0 - 1) < 3 * simple.std["f"] / 3000.0


def test_the_selections_refuse_a_calibration_of_another_model():
    tracks, K, poses = _distorted_tracks(-0.25, 0.0, 0.5, 3, views=6, n=100)
    pinhole = refine_calibration(tracks, {"K": K, "poses": poses}, model="f")
    simple = refine_calibration(tracks, {"K": K, "poses": poses}, model="f+k1")
    stopped = refine_calibration(tracks, {"K": K, "poses": poses}, model="f+k1k2",
                                 max_iterations=1)
    assert pinhole and simple and not stopped
    with pytest.raises(InputError, match="expected a determined RADIAL adjustment"):
        reduce_camera_model(tracks, pinhole, "RADIAL")
    with pytest.raises(InputError, match="its model is 'f\\+k1'"):
        reduce_camera_model(tracks, simple, "RADIAL")
    with pytest.raises(InputError, match="NOT_CONVERGED"):
        reduce_camera_model(tracks, stopped, "RADIAL")
    with pytest.raises(InputError, match="pinhole: expected a determined SIMPLE_PINHOLE"):
        select_camera_model(tracks, simple)


def test_an_unknown_camera_model_is_an_input_error():
    with pytest.raises(InputError, match="camera_model"):
        CalibrationOptions(camera_model="FISHEYE")


def test_colmap_and_opencv_write_the_radial_model(tmp_path):
    K = np.array([[600.0, 0, 319.5], [0, 600.0, 239.5], [0, 0, 1]])
    assert colmap_camera(K, distortion=(-0.1,)) == ("SIMPLE_RADIAL", [600.0, 319.5, 239.5, -0.1])
    name, params = colmap_camera(K, distortion=(-0.1, 0.02), pixel_centers=True)
    assert name == "RADIAL" and params == [600.0, 320.0, 240.0, -0.1, 0.02]
    with pytest.raises(InputError, match="distortion"):
        colmap_camera(K, distortion=(0.1, 0.2, 0.3))
    cv2 = pytest.importorskip("cv2")
    path = write_opencv_camera(tmp_path / "c.yml", K, (640, 480), distortion=(-0.1, 0.02))
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    np.testing.assert_allclose(fs.getNode("distortion_coefficients").mat(),
                               [[-0.1, 0.02, 0, 0, 0]])
    fs.release()
