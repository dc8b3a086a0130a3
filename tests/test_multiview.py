"""Multi-view self-calibration (:func:`selfcal.multiview.calibrate_views`) on seeded synthetic
sequences: an orbit that no pair can calibrate alone, and the critical motions."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from selfcal import InputError, Status
from selfcal.geometry import rotation_about
from selfcal.multiview import (
    MultiViewOptions,
    SequenceMotion,
    calibrate_views,
    describe_motion,
    sweep_focal_lengths,
)
from selfcal.refinement import focal_profile, refine_calibration, register_views
from selfcal.simulation import orbital_motion
from selfcal.simulation.scene import Scene
from selfcal.tracks import Tracks

SIZE = (640, 480)


def _tracks(scene: Scene, noise: float, seed: int) -> Tracks:
    """Every point in every view where it is in front and inside the image, with noise."""
    g = np.random.default_rng(seed)
    views, vis = [], []
    for i in range(scene.num_views):
        Xc = scene.points @ scene.rotations[i].T + scene.translations[i]
        K = scene.Ks[i]
        with np.errstate(divide="ignore", invalid="ignore"):
            x = (Xc @ K.T)[:, :2] / Xc[:, 2:]
        inside = (Xc[:, 2] > 0) & np.all((x >= 0) & (x <= np.array(SIZE) - 1), axis=1)
        x = np.where(inside[:, None], x + noise * g.normal(size=x.shape), 0.0)
        views.append(x)
        vis.append(inside)
    return Tracks.from_views(views, np.array(vis))


def _scene(rotations, centres, rng, n=150, f=800.0) -> Scene:
    g = np.random.default_rng(rng)
    K = np.array([[f, 0, 319.5], [0, f, 239.5], [0, 0, 1.0]])
    # points in front of view 0, 4 to 8 units away
    px = g.uniform([20, 20], [620, 460], size=(n, 2))
    z = g.uniform(4.0, 8.0, size=n)
    X = np.linalg.solve(K, np.column_stack([px, np.ones(n)]).T).T * z[:, None]
    Rs = tuple(np.asarray(R) for R in rotations)
    ts = tuple(-R @ np.asarray(c) for R, c in zip(Rs, centres))
    return Scene(points=X, Ks=(K,) * len(Rs), rotations=Rs, translations=ts, image_size=SIZE)


def test_an_orbit_that_no_pair_calibrates_gives_f_within_one_percent():
    scene = orbital_motion(12, 30.0, rng=3, num_points=200, focal=800.0, elevation_deg=25.0)
    res = calibrate_views(_tracks(scene, 1.0, 3), SIZE, principal_point=tuple(scene.Ks[0][:2, 2]))
    assert res, res.reason
    assert abs(res.f / 800.0 - 1) < 0.01
    assert abs(res.f - 800.0) < 3 * res.f_std
    assert len(res.registered) == 12 and not res.unregistered
    assert res.profile is not None and res.profile.determined
    assert res.profile.interval[0] < res.f < res.profile.interval[1]


def test_noise_free_orbit_is_exact():
    scene = orbital_motion(8, 30.0, rng=5, num_points=120, focal=700.0, elevation_deg=30.0)
    res = calibrate_views(_tracks(scene, 0.0, 5), SIZE,
                          principal_point=tuple(scene.Ks[0][:2, 2]),
                          options=MultiViewOptions(profile=False))
    assert res, res.reason
    assert abs(res.f / 700.0 - 1) < 1e-9


def test_a_pure_translation_sequence_is_refused_as_critical():
    centres = [np.array([0.3 * k, 0.1 * k * (-1) ** k, 0.2 * k]) for k in range(5)]
    scene = _scene([np.eye(3)] * 5, centres, 11)
    res = calibrate_views(_tracks(scene, 0.5, 11), SIZE)
    assert not res and res.status == Status.DEGENERATE
    assert res.motion == SequenceMotion.PURE_TRANSLATION
    assert "pure translation" in res.reason and res.K is None


def test_a_rotation_about_the_optical_axis_is_refused_as_critical():
    Rs = [rotation_about([0.0, 0.0, 1.0], np.radians(12.0 * k)) for k in range(5)]
    centres = [np.array([0.4 * k, -0.2 * k, 0.1 * k * (-1) ** k]) for k in range(5)]
    res = calibrate_views(_tracks(_scene(Rs, centres, 12), 0.5, 12), SIZE)
    assert not res and res.status == Status.DEGENERATE
    assert res.motion == SequenceMotion.OPTICAL_AXIS_ROTATION
    assert "optical axis" in res.reason


@pytest.mark.parametrize("seed", [21, 22])
def test_forward_motion_with_a_few_degrees_is_answered_within_3_sigmas_or_refused(seed):
    g = np.random.default_rng(seed)
    total = g.uniform(2.0, 5.0)
    axis = g.normal(size=3)
    Rs = [rotation_about(axis / np.linalg.norm(axis), np.radians(total * k / 5))
          for k in range(6)]
    centres = [np.array([0.0, 0.0, 0.5 * k]) for k in range(6)]
    scene = _scene(Rs, centres, seed, n=200)
    scene = Scene(points=scene.points + [0, 0, 3.0], Ks=scene.Ks, rotations=scene.rotations,
                  translations=scene.translations, image_size=SIZE)
    res = calibrate_views(_tracks(scene, 1.0, seed), SIZE)
    if res:
        assert abs(res.f - 800.0) < 3 * res.f_std
    else:
        assert res.status == Status.DEGENERATE and res.K is None


def test_describe_motion_names_the_critical_classes():
    I3 = np.eye(3)
    assert describe_motion(np.stack([I3, I3, I3])) == SequenceMotion.PURE_TRANSLATION
    z = np.stack([rotation_about([0, 0, 1.0], np.radians(a)) for a in (0, 10, 25)])
    assert describe_motion(z) == SequenceMotion.OPTICAL_AXIS_ROTATION
    y = np.stack([rotation_about([0, 1.0, 0], np.radians(a)) for a in (0, 10, 25)])
    assert describe_motion(y) == SequenceMotion.PARALLEL_AXES
    mixed = np.stack([I3, rotation_about([0, 1.0, 0], 0.3), rotation_about([1.0, 0, 0], 0.3)])
    assert describe_motion(mixed) == SequenceMotion.GENERAL


def test_sweep_covers_20_to_120_degrees():
    fs = sweep_focal_lengths((640, 480), (20.0, 120.0))
    assert fs[0] == pytest.approx(320 / np.tan(np.radians(10)))
    assert fs[1] == pytest.approx(320 / np.tan(np.radians(60)))


@pytest.mark.parametrize("kwargs, match", [
    ({"image_size": (0, 480)}, "image_size"),
    ({"image_size": (640, 480), "options": "fast"}, "options"),
    ({"image_size": (640, 480), "focal_hypotheses": [-5.0]}, "focal_hypotheses"),
])
def test_bad_input_is_an_input_error(kwargs, match):
    scene = orbital_motion(4, 20.0, rng=1, num_points=30)
    with pytest.raises(InputError, match=match):
        calibrate_views(_tracks(scene, 0.0, 1), **kwargs)


def test_bad_options_are_input_errors():
    with pytest.raises(InputError, match="sweep_fov_deg"):
        MultiViewOptions(sweep_fov_deg=(0.0,))
    with pytest.raises(InputError, match="rounds"):
        MultiViewOptions(rounds=0)
    # these crashed (TypeError, ValueError, OverflowError)
    for bad, match in ((60.0, r"a flat sequence of numbers, got shape \(\)"),
                       ((60, "x"), "got strings"), ((10**400,), "float64's range"),
                       ([[30, 60]], r"a flat sequence of numbers, got shape \(1, 2\)")):
        with pytest.raises(InputError, match=f"sweep_fov_deg: .*{match}"):
            MultiViewOptions(sweep_fov_deg=bad)
    with pytest.raises(InputError, match="sweep_distortion: expected a flat sequence"):
        MultiViewOptions(sweep_distortion=0.1)
    with pytest.raises(InputError, match="max_relative_std: .*float64's range"):
        MultiViewOptions(max_relative_std=10**400)
    # a generator is read once and kept as the tuple checked (dataclasses.replace reads it
    # again)
    opts = MultiViewOptions(sweep_fov_deg=(v for v in (30, 60)))
    assert dataclasses.replace(opts).sweep_fov_deg == opts.sweep_fov_deg == (30.0, 60.0)


@pytest.mark.slow
def test_the_reported_std_covers_the_error_over_200_seeded_orbits():
    """z = (f - f_true) / f_std over 200 seeded 6-view orbits (f 500-1200 px, elevation
    15-40 degrees, 15-35 degrees apart, 60 points, 1 px noise): its std is within 0.8-1.25
    and every sequence is answered."""
    zs = []
    for seed in range(200):
        g = np.random.default_rng(1000 + seed)
        f = g.uniform(500, 1200)
        elevation, step = g.uniform(15, 40), g.uniform(15, 35)
        scene = orbital_motion(6, step, rng=seed, num_points=60, focal=f,
                               elevation_deg=elevation)
        res = calibrate_views(_tracks(scene, 1.0, seed), SIZE,
                              principal_point=tuple(scene.Ks[0][:2, 2]))
        assert res, (seed, res.reason)
        zs.append((res.f - f) / res.f_std)
    assert 0.8 <= float(np.std(zs)) <= 1.25
    assert abs(float(np.mean(zs))) < 0.25


def test_register_views_recovers_every_pose_of_an_exact_orbit():
    scene = orbital_motion(8, 30.0, rng=7, num_points=120, focal=700.0, elevation_deg=30.0)
    K = scene.Ks[0]
    reg = register_views(_tracks(scene, 0.0, 7), K)
    assert reg.registered.all() and not reg.unregistered
    a = reg.order[0]
    for v in range(scene.num_views):
        # rotations relative to the seed view are gauge-free
        R_true = scene.rotations[v] @ scene.rotations[a].T
        R_est = reg.R[v] @ reg.R[a].T
        assert np.abs(R_est - R_true).max() < 1e-6


def test_focal_profile_has_one_valley_at_the_optimum_of_an_orbit():
    scene = orbital_motion(10, 30.0, rng=8, num_points=150, focal=800.0, elevation_deg=25.0)
    tracks = _tracks(scene, 1.0, 8)
    K0 = scene.Ks[0].copy()
    K0[:2, :2] *= 1.05  # the focal length 5 % off, the principal point right
    cal = refine_calibration(tracks, {"K": K0,
                                      "poses": list(zip(scene.rotations, scene.translations))},
                             model="f")
    assert cal, cal.diagnostics.message
    prof = focal_profile(tracks, cal)
    assert prof.determined and not prof.flat and not prof.second_minimum
    assert abs(prof.f_best - cal.K[0, 0]) < 0.5 * prof.f_std
    # the profile's curvature and the covariance agree to first order
    assert 0.67 < prof.f_std / cal.std["f"] < 1.5
    assert prof.interval[0] < cal.K[0, 0] < prof.interval[1]
    with pytest.raises(InputError, match="calibration"):
        focal_profile(tracks, refine_calibration(tracks, scene.Ks[0], model="f+pp"))
    with pytest.raises(InputError, match="observations"):
        focal_profile(tracks.select_observations(np.arange(len(tracks.view)) > 0), cal)
