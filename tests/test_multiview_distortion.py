"""All the views with lens distortion: calibrate_views with a radial camera model, the
profile of f in a radial model, and the radial starts of the bundle adjustment."""

from __future__ import annotations

import numpy as np
import pytest

from selfcal import InputError, Status
from selfcal.geometry.camera import Camera
from selfcal.multiview import MultiViewOptions, calibrate_views
from selfcal.refinement import focal_profile, refine_calibration
from selfcal.simulation import orbital_motion
from selfcal.simulation.scene import Scene
from selfcal.tracks import Tracks

SIZE = (640, 480)
#: A wide-angle lens: at the image corner (normalized radius 0.8 at f = 500) the radial
#: factor is 1 - 0.19 + 0.04, a pixel moved by 60 px.
K1, K2 = -0.3, 0.09


def _distorted_tracks(scene: Scene, camera: Camera, noise: float, seed: int) -> Tracks:
    """Every point in every view where it is in front and inside the image, through the
    distorting ``camera``, with noise."""
    g = np.random.default_rng(seed)
    views, vis = [], []
    for R, t in zip(scene.rotations, scene.translations):
        Xc = scene.points @ R.T + t
        front = Xc[:, 2] > 0
        x = np.zeros((len(Xc), 2))
        x[front] = camera.project(Xc[front])
        inside = front & np.all((x >= 0) & (x <= np.array(SIZE) - 1), axis=1)
        views.append(np.where(inside[:, None], x + noise * g.normal(size=x.shape), 0.0))
        vis.append(inside)
    return Tracks.from_views(views, np.array(vis))


def _orbit(noise: float, seed: int, views: int = 10,
           radial: tuple[float, float] = (K1, K2)) -> tuple[Tracks, Camera]:
    scene = orbital_motion(views, 30.0, rng=seed, num_points=200, focal=500.0,
                           elevation_deg=25.0, radius=6.0)
    K = scene.Ks[0]
    cam = Camera("RADIAL", 500.0, K[0, 2], K[1, 2], radial)
    return _distorted_tracks(scene, cam, noise, seed), cam


def test_a_distorted_orbit_is_calibrated_with_its_radial_terms():
    tracks, cam = _orbit(0.5, 3)
    pp = (cam.cx, cam.cy)
    res = calibrate_views(tracks, SIZE, principal_point=pp,
                          options=MultiViewOptions(camera_model="RADIAL"))
    assert res, res.reason
    assert res.camera_model == "RADIAL" and len(res.distortion) == 2
    assert abs(res.f / 500.0 - 1) < 0.01 and abs(res.f - 500.0) < 3 * res.f_std
    k1, k2 = res.distortion
    assert abs(k1 - K1) < 0.1 * abs(K1) and abs(k1 - K1) < 4 * res.distortion_std[0]
    assert res.profile is not None and res.profile.determined
    assert "RADIAL" in res.reason and "k1" in res.reason
    # the pinhole model cannot explain these views: no answer, or a worse one
    pin = calibrate_views(tracks, SIZE, principal_point=pp,
                          options=MultiViewOptions(profile=False))
    assert not pin or abs(pin.f / 500.0 - 1) > abs(res.f / 500.0 - 1)


@pytest.mark.parametrize("radial, want", [((-0.25, 0.0), "SIMPLE_RADIAL"),
                                          ((0.0, 0.0), "SIMPLE_PINHOLE")])
def test_auto_keeps_the_radial_terms_the_views_determine(radial: tuple[float, float],
                                                         want: str) -> None:
    """camera_model "auto": reconstructed with RADIAL, then k2 dropped where the lens has
    none, and k1 too where it has neither; the result names the model, its terms and the
    selection's notes. (Where k2 is real but these 200 points do not determine it, as on
    the wide-angle orbit above, k2 = -0.17 +- 0.46, it is dropped too: the refinement tests
    cover a determined k2 being kept.)"""
    tracks, cam = _orbit(0.5, 3, radial=radial)
    res = calibrate_views(tracks, SIZE, principal_point=(cam.cx, cam.cy),
                          options=MultiViewOptions(camera_model="auto", profile=False))
    assert res, res.reason
    notes = res.diagnostics.scores["camera_model_selection"]
    assert res.camera_model == want, notes
    assert [n["model"] for n in notes] == ["RADIAL", "SIMPLE_RADIAL"]
    assert not notes[0]["kept"] and notes[1]["kept"] == (want == "SIMPLE_RADIAL")
    assert len(res.distortion) == (1 if want == "SIMPLE_RADIAL" else 0)
    if res.distortion:
        assert abs(res.distortion[0] - radial[0]) < 0.1 * abs(radial[0])
    assert abs(res.f / 500.0 - 1) < 0.01 and want in res.reason


@pytest.mark.parametrize("seed", [1, 2])
def test_a_narrow_view_leaves_k2_undetermined_and_auto_does_without_it(seed: int) -> None:
    """f = 4000 px on 640x480 (the corners at r = 0.1), no distortion: the views cannot
    bound k2. Before, the RADIAL adjustment came back OK with k2 = 29 +- 44 (seed 1), or
    wandered to k2 = -49 (seed 2) and raised an InputError when restarted from it. Forced
    RADIAL is now DEGENERATE, naming k2; "auto" reconstructs without k2 and answers."""
    scene = orbital_motion(10, 30.0, rng=seed, num_points=200, focal=4000.0,
                           elevation_deg=25.0, radius=6.0)
    K = scene.Ks[0]
    cam = Camera("RADIAL", 4000.0, K[0, 2], K[1, 2], (0.0, 0.0))
    tracks = _distorted_tracks(scene, cam, 0.5, seed)
    kw = dict(principal_point=(cam.cx, cam.cy), focal_hypotheses=[4000.0])
    forced = calibrate_views(tracks, SIZE, **kw,
                             options=MultiViewOptions(camera_model="RADIAL", profile=False))
    assert forced.status == Status.DEGENERATE
    assert "k2 of the RADIAL camera model undetermined" in forced.reason
    auto = calibrate_views(tracks, SIZE, **kw,
                           options=MultiViewOptions(camera_model="auto", profile=False))
    assert auto, auto.reason
    assert auto.camera_model in ("SIMPLE_RADIAL", "SIMPLE_PINHOLE")
    assert abs(auto.f - 4000.0) < 3 * auto.f_std
    if seed == 1:  # all ten views registered
        assert abs(auto.f / 4000.0 - 1) < 0.01
    first = auto.diagnostics.scores["camera_model_selection"][0]
    assert first["model"] == "RADIAL" and not first["kept"] and not first["reconstructed"]
    assert first["why"].startswith("no reconstruction determines k2: ")
    # the hypotheses of every model reconstructed with (then reduced to auto.camera_model)
    tried = {h["camera_model"] for h in auto.hypotheses}
    assert "RADIAL" in tried and len(tried) >= 2


def test_a_noise_free_distorted_orbit_is_exact():
    tracks, cam = _orbit(0.0, 5, views=8)
    res = calibrate_views(tracks, SIZE, principal_point=(cam.cx, cam.cy),
                          options=MultiViewOptions(camera_model="RADIAL", profile=False))
    assert res, res.reason
    assert abs(res.f / 500.0 - 1) < 1e-9
    assert abs(res.distortion[0] - K1) < 1e-8 and abs(res.distortion[1] - K2) < 1e-8


def test_an_assumed_principal_point_widens_the_std():
    tracks, cam = _orbit(0.5, 3)
    opts = MultiViewOptions(camera_model="RADIAL", profile=False)
    known = calibrate_views(tracks, SIZE, principal_point=(cam.cx, cam.cy), options=opts)
    assumed = calibrate_views(tracks, SIZE, principal_point=(cam.cx, cam.cy),
                              principal_point_std=10.0, options=opts)
    assert known and assumed
    sens = assumed.diagnostics.scores["principal_point_sensitivity"]
    assert sens > 0 and np.isfinite(sens)
    assert assumed.f_std == pytest.approx(np.hypot(known.f_std, sens), rel=1e-6)


def test_the_profile_of_f_in_a_radial_model_re_minimises_the_radial_terms():
    tracks, cam = _orbit(0.5, 8)
    res = calibrate_views(tracks, SIZE, principal_point=(cam.cx, cam.cy),
                          options=MultiViewOptions(camera_model="SIMPLE_RADIAL", profile=False))
    assert res, res.reason
    sub = tracks.select_views(np.isin(np.arange(tracks.num_views), res.registered))
    sub = sub.compact_views()[0]
    cal = refine_calibration(sub, {"K": res.K, "poses": list(res.poses),
                                   "distortion": res.distortion}, model="f+k1")
    assert cal, cal.diagnostics.message
    prof = focal_profile(sub, cal)
    assert prof.determined
    # with k1 free at each f the curvature matches the covariance, which has k1 and f
    # correlated; holding k1 would give a much narrower valley
    assert 0.67 < prof.f_std / cal.std["f"] < 1.5
    assert abs(prof.f_best - cal.K[0, 0]) < 0.5 * prof.f_std


def test_a_radial_start_is_used_and_checked():
    tracks, cam = _orbit(0.0, 5, views=6)
    scene_K = cam.K
    # the poses are chained from the tracks undistorted by the start, and the adjustment
    # starts there: at the true intrinsics the start already reprojects exactly
    cal = refine_calibration(tracks, {"K": scene_K, "distortion": (K1, K2)}, model="f+k1k2")
    assert cal, cal.diagnostics.message
    assert cal.diagnostics.scores["initial_rms_error"] < 1e-9
    assert abs(cal.K[0, 0] / 500.0 - 1) < 1e-9
    pinhole_start = refine_calibration(tracks, {"K": scene_K}, model="f+k1k2")
    assert pinhole_start.diagnostics.scores["initial_rms_error"] > 0.1
    with pytest.raises(InputError, match="distortion"):
        refine_calibration(tracks, {"K": scene_K, "distortion": (K1,)}, model="f")
    with pytest.raises(InputError, match="k2"):
        refine_calibration(tracks, {"K": scene_K, "distortion": (K1, K2)}, model="f+k1")
    with pytest.raises(InputError, match="distortion"):
        refine_calibration(tracks, {"K": scene_K, "distortion": (np.nan,)}, model="f+k1")
    with pytest.raises(InputError, match="distortion"):
        refine_calibration(tracks, {"K": scene_K, "distortion": (1, 2, 3)}, model="f+k1k2")


def test_radial_options_are_checked():
    with pytest.raises(InputError, match="camera_model"):
        MultiViewOptions(camera_model="FISHEYE")
    with pytest.raises(InputError, match="sweep_distortion"):
        MultiViewOptions(sweep_distortion=(0.0, -1.5))
    with pytest.raises(InputError, match="sweep_distortion"):
        MultiViewOptions(sweep_distortion=())
    with pytest.raises(InputError, match="sweep_fov_deg"):  # it crashed in calibrate_views
        MultiViewOptions(sweep_fov_deg=())
    tracks, cam = _orbit(0.5, 3, views=4)
    with pytest.raises(InputError, match="principal_point_std"):
        calibrate_views(tracks, SIZE, principal_point_std=-1.0)


def test_undistortion_beyond_the_reachable_radius_is_nan_on_request():
    barrel = Camera("SIMPLE_RADIAL", 100.0, 0.0, 0.0, (-0.5,))
    # u = r (1 - 0.5 r^2) peaks at r^2 = 2/3, |u| = 0.544
    u = np.array([[0.3, 0.0], [0.6, 0.0], [0.0, 0.2]])
    with pytest.raises(InputError, match="beyond"):
        barrel.undistort(u)
    n = barrel.undistort(u, beyond="nan")
    assert np.isnan(n[1]).all() and np.isfinite(n[[0, 2]]).all()
    assert np.allclose(barrel.distort(n[[0, 2]]), u[[0, 2]], atol=1e-12)
    division = Camera("DIVISION", 100.0, 0.0, 0.0, (-1.0,))
    n = division.undistort(np.array([[0.5, 0.0], [1.5, 0.0]]), beyond="nan")
    assert np.isfinite(n[0]).all() and np.isnan(n[1]).all()
    with pytest.raises(InputError, match="beyond"):
        division.undistort(np.array([[1.5, 0.0]]))
    with pytest.raises(InputError, match="beyond"):
        barrel.undistort(u, beyond="clip")
