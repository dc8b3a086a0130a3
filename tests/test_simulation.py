"""Simulation: each generator really produces the configuration it names."""

from __future__ import annotations

import numpy as np
import pytest

from selfcal import InputError
from selfcal.geometry import axis_angle_from_rotation
from selfcal.simulation import (
    MA_INTRINSICS,
    add_noise,
    add_outliers,
    general_motion,
    ma_protocol,
    motion_sequence,
    orbital_motion,
    parse_motion_code,
    planar_scene,
    pure_rotation,
    pure_translation,
    verging_stereo_head,
)

EXACT = 1e-12


def _axis_dot_translation(scene, i=0, j=1):
    R, t = scene.relative_pose(i, j)
    u, _ = axis_angle_from_rotation(R)
    return float(u @ t / np.linalg.norm(t))


def test_generators_are_deterministic_given_a_seed():
    a, b = general_motion(7), general_motion(7)
    assert np.array_equal(a.points, b.points)
    assert np.array_equal(a.rotations[1], b.rotations[1])
    assert not np.array_equal(general_motion(8).points, a.points)


def test_general_motion_is_visible_and_in_no_special_relation(rng):
    for _ in range(20):
        s = general_motion(rng)
        assert (s.depths(0) > 0).all() and (s.depths(1) > 0).all()
        assert s.in_image(0).all()
        assert s.in_image(1).mean() > 0.5
        assert 0.0 < abs(_axis_dot_translation(s)) < 0.999


def test_ma_protocol_follows_the_paper(rng):
    trial = ma_protocol("XY-YZ-ZX", angle_deg=20, tr_ratio=1.0, noise=0.0, rng=rng)
    s = trial.scene
    assert s.image_size == (500, 500) and s.num_points == 20 and s.num_views == 4
    assert np.array_equal(trial.K, MA_INTRINSICS)
    z = s.depths(0)
    assert (z >= 100).all() and (z <= 400).all()
    assert s.in_image(0).all()
    expected_t = 2 * np.sin(np.radians(10)) * 250.0
    for k, (rot, trans) in enumerate([("X", "Y"), ("Y", "Z"), ("Z", "X")], start=1):
        R, t = s.relative_pose(0, k)
        u, theta = axis_angle_from_rotation(R)
        assert np.isclose(np.degrees(theta), 20.0)
        assert np.allclose(np.abs(u), np.eye(3)["XYZ".index(rot)], atol=EXACT)
        assert np.allclose(t, np.eye(3)["XYZ".index(trans)] * expected_t, atol=EXACT)
        assert abs(u @ t) < EXACT  # perpendicular case
    par = ma_protocol("XX-YY-ZZ", rng=rng).scene
    for k in range(1, 4):
        assert np.isclose(abs(_axis_dot_translation(par, 0, k)), 1.0)
    rot = ma_protocol("X-Y", tr_ratio=0.0, rng=rng).scene
    assert rot.num_views == 3 and all(np.all(t == 0) for t in rot.translations)
    moving = ma_protocol("X-Y", tr_ratio=0.5, rng=rng).scene
    assert np.isclose(np.linalg.norm(moving.translations[1]), 0.5 * expected_t)


def test_ma_protocol_noise_level(rng):
    trial = ma_protocol("XX-YY-ZZ", noise=2.0, rng=rng, num_points=5000)
    resid = np.concatenate([o - trial.scene.project(i) for i, o in enumerate(trial.observations)])
    assert abs(resid.std() - 2.0) < 0.05 and abs(resid.mean()) < 0.05


def test_parse_motion_code():
    assert parse_motion_code("xy-yz-zx") == [("X", "Y"), ("Y", "Z"), ("Z", "X")]
    assert parse_motion_code("X-Y") == [("X", None), ("Y", None)]
    with pytest.raises(InputError, match="motion code"):
        parse_motion_code("XW-Y")


def test_special_motions(rng):
    par = motion_sequence([("Z", "Z")], 20, 1.0, rng)
    assert np.isclose(abs(_axis_dot_translation(par)), 1.0)
    orb = orbital_motion(4, 15, rng)
    for j in range(1, 4):
        assert abs(_axis_dot_translation(orb, 0, j)) < 1e-9
        assert orb.in_image(j).all()
    pr = pure_rotation(("X", "Y"), 20, rng)
    assert all(np.all(t == 0) for t in pr.translations)
    pt = pure_translation("X", rng)
    assert np.array_equal(pt.rotations[1], np.eye(3))


def test_verging_head_has_coplanar_axes_and_baseline(rng):
    s = verging_stereo_head((5.0, 8.0), rng)
    z1 = s.rotations[0].T @ [0, 0, 1]
    z2 = s.rotations[1].T @ [0, 0, 1]
    c1 = -s.rotations[0].T @ s.translations[0]
    c2 = -s.rotations[1].T @ s.translations[1]
    assert abs(np.linalg.det(np.stack([z1, z2, c2 - c1]))) < EXACT
    assert s.in_image(0).all() and s.in_image(1).all()
    tilted = verging_stereo_head((5.0, 8.0), rng, elevation_deg=10)
    z2t = tilted.rotations[1].T @ [0, 0, 1]
    assert abs(np.linalg.det(np.stack([z1, z2t, c2 - c1]))) > 0.05


def test_planar_scene_is_planar(rng):
    s = planar_scene(rng)
    X = s.points - s.points.mean(0)
    assert np.linalg.svd(X, compute_uv=False)[2] < 1e-9 * np.abs(X).max()


def test_noise_and_outliers(rng):
    x = rng.uniform(0, 500, size=(1000, 2))
    assert np.array_equal(add_noise(x, 0.0), x)
    x1, x2, mask = add_outliers(x, x.copy(), 0.3, (640, 480), rng)
    assert mask.sum() == 700 and np.array_equal(x2[mask], x[mask])
    with pytest.raises(InputError, match="sigma"):
        add_noise(x, -1.0)
    with pytest.raises(InputError, match="fraction"):
        add_outliers(x, x, 1.5, (640, 480))
