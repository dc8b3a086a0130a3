"""Two-view geometry (selfcal.twoview): one robust F, one robust H, one configuration, the pose.

Each configuration of :class:`~selfcal.twoview.Configuration` on synthetic ground truth with
its exact value; the pose exact on noise-free data; the options checked; and the count of
robust fits: one F and one H per pair, in the pipeline too.
"""

from __future__ import annotations

import sys

import numpy as np
import pytest

import selfcal
from selfcal.errors import InputError
from selfcal.geometry import intrinsics, rotation_about
from selfcal.results import Status
from selfcal.simulation import (
    add_noise,
    general_motion,
    planar_scene,
    pure_rotation,
    pure_translation,
)
from selfcal.simulation.scene import Scene
from selfcal.twoview import (
    Configuration,
    TwoViewOptions,
    estimate_two_view_geometry,
    rotation_consistency,
    skew_fraction,
)

#: Pixel noise of the noisy configuration tests.
NOISE_PX = 0.5
#: Pose and rotation-focal accuracy on noise-free matches.
EXACT = 1e-8
#: Focal length of the simulated camera.
F_TRUE = 800.0


def _matches(scene, rng, noise=NOISE_PX):
    x1, x2 = scene.project(0), scene.project(1)
    if noise:
        x1, x2 = add_noise(x1, noise, rng), add_noise(x2, noise, rng)
    return x1, x2


def test_general_motion_and_its_exact_pose(rng):
    scene = general_motion(rng, num_points=120)
    x1, x2 = _matches(scene, rng, noise=0.0)
    g = estimate_two_view_geometry(x1, x2, image_size=scene.image_size, rng=rng)
    assert g and g.configuration == Configuration.GENERAL and g.has_parallax
    assert g.status == Status.OK and g.num_inliers == len(x1)
    assert g.R is None  # no pose before K is known
    g = g.with_pose(scene.Ks[0], scene.Ks[1])
    R, t = scene.relative_pose(0, 1)
    np.testing.assert_allclose(g.R, R, atol=EXACT)
    np.testing.assert_allclose(g.t, t / np.linalg.norm(t), atol=EXACT)
    assert g.pose_inliers.all()
    assert g.scores.skew_fraction > 0.05 and g.scores.homography_ratio < 0.8


def test_pure_rotation_gives_the_rotation_and_its_focal(rng):
    scene = pure_rotation(("X", "Y"), 15.0, rng, num_points=150)
    x1, x2 = _matches(scene, rng, noise=0.0)
    pp = tuple(scene.Ks[0][:2, 2])
    g = estimate_two_view_geometry(x1, x2, image_size=scene.image_size, principal_point=pp,
                                   rng=rng)
    assert g.configuration == Configuration.PURE_ROTATION and not g.has_parallax
    assert g.scores.rotation_residual < 1e-6
    assert g.scores.rotation_focal == pytest.approx(F_TRUE, rel=1e-6)
    g = g.with_pose(scene.Ks[0])
    R, _ = scene.relative_pose(0, 1)
    np.testing.assert_allclose(g.R, R, atol=1e-7)
    assert np.all(g.t == 0)
    x1i, _ = g.inlier_matches()
    assert len(x1i) == g.scores.num_homography_inliers


@pytest.mark.parametrize("angle", [5.0, 20.0])
def test_rotation_consistency_recovers_the_focal_of_a_noisy_rotation(angle, rng):
    scene = pure_rotation(("X", "Y"), angle, rng, num_points=150)
    x1, x2 = _matches(scene, rng)
    g = estimate_two_view_geometry(x1, x2, image_size=scene.image_size, rng=rng)
    residual, focal, rot, _ = rotation_consistency(g.H, tuple(scene.Ks[0][:2, 2]),
                                                   scene.image_size)
    assert residual < 0.005
    assert focal == pytest.approx(F_TRUE, rel=0.05)
    assert rot == pytest.approx(angle, abs=0.5)
    assert g.configuration == Configuration.PURE_ROTATION


def test_a_plane_seen_from_two_centres_is_planar(rng):
    scene = planar_scene(rng, num_points=200)
    x1, x2 = _matches(scene, rng)
    g = estimate_two_view_geometry(x1, x2, image_size=scene.image_size, rng=rng)
    assert g.configuration == Configuration.PLANAR
    assert g.scores.rotation_residual > 0.05
    assert g.message.startswith("planar scene")
    assert g.with_pose(scene.Ks[0]).R is None  # no pose from a plane's F


def test_pure_translation_is_skew_symmetric(rng):
    for direction in ("X", "Z", (1.0, 0.5, 0.2)):
        scene = pure_translation(direction, rng)
        assert skew_fraction(scene.fundamental(0, 1), scene.image_size) < 1e-9
    assert skew_fraction(general_motion(rng).fundamental(0, 1), (640, 480)) > 0.05
    scene = pure_translation("X", rng, num_points=200)
    x1, x2 = _matches(scene, rng)
    g = estimate_two_view_geometry(x1, x2, image_size=scene.image_size, rng=rng)
    assert g.configuration == Configuration.PURE_TRANSLATION
    assert g.scores.translation_noise_ratio < TwoViewOptions().translation_noise_ratio


def _forward(rng, pan_deg, num_points=100):
    """Forward motion (the baseline along the optical axis) with a pan about the y axis."""
    K = intrinsics(F_TRUE, (320.0, 240.0))
    X = np.column_stack([rng.uniform(-4, 4, num_points), rng.uniform(-3, 3, num_points),
                         rng.uniform(8, 20, num_points)])
    R = rotation_about([0.0, 1.0, 0.0], np.radians(pan_deg))
    return Scene(X, (K, K), (np.eye(3), R), (np.zeros(3), np.array([0.0, 0.0, -1.0])),
                 (640, 480))


@pytest.mark.parametrize("pan", [1.0, 5.0, 10.0])
def test_forward_motion_with_a_pan_is_general_not_pure_translation(pan, rng):
    """Regression: F of forward motion with a 5-degree pan is nearly skew-symmetric
    (|F + F^T| / 2|F| = 0.1 here, 0.0027 in another normalization), and a threshold on that
    called it a pure translation although eq. (39) gives f exactly. The test is now
    statistical: the translation model must explain the matches as well as F."""
    scene = _forward(rng, pan)
    x1, x2 = _matches(scene, rng, noise=1.0)
    g = estimate_two_view_geometry(x1, x2, image_size=scene.image_size, rng=rng)
    assert g.configuration == Configuration.GENERAL, g.message
    assert g.scores.translation_noise_ratio > TwoViewOptions().translation_noise_ratio
    exact = estimate_two_view_geometry(*_matches(scene, rng, noise=0.0),
                                       image_size=scene.image_size, rng=rng)
    assert exact.configuration == Configuration.GENERAL


def test_forward_motion_without_rotation_is_pure_translation(rng):
    scene = _forward(rng, 0.0)
    for noise in (0.0, 1.0):
        x1, x2 = _matches(scene, rng, noise=noise)
        g = estimate_two_view_geometry(x1, x2, image_size=scene.image_size, rng=rng)
        assert g.configuration == Configuration.PURE_TRANSLATION, g.message


def test_a_rotation_about_the_optical_axis_does_not_determine_f(rng):
    """Regression: a photo and the same photo rotated about the image centre gave 'pure
    rotation: f = 310.7 +- 31.1' (truth ~554). Every f makes such an H a rotation."""
    scene = pure_rotation(("Z",), 10.0, rng, num_points=150)
    x1, x2 = _matches(scene, rng, noise=0.0)
    pp = tuple(scene.Ks[0][:2, 2])
    g = estimate_two_view_geometry(x1, x2, image_size=scene.image_size, principal_point=pp,
                                   rng=rng)
    assert g.configuration == Configuration.PURE_ROTATION
    assert not g.scores.rotation_determines_focal
    assert "does not determine f" in g.message
    tilted = pure_rotation(("X", "Y"), 10.0, rng, num_points=150)
    g = estimate_two_view_geometry(*_matches(tilted, rng, noise=0.0),
                                   image_size=tilted.image_size,
                                   principal_point=tuple(tilted.Ks[0][:2, 2]), rng=rng)
    assert g.scores.rotation_determines_focal


def test_a_tiny_rotation_is_too_little_motion(rng):
    scene = pure_rotation(("Y",), 0.4, rng, num_points=150)
    x1, x2 = _matches(scene, rng, noise=0.0)
    g = estimate_two_view_geometry(x1, x2, image_size=scene.image_size, rng=rng)
    assert g.configuration == Configuration.TOO_LITTLE_MOTION
    assert g.scores.rotation_angle_deg == pytest.approx(0.4, abs=1e-3)


def test_too_few_matches_is_falsy_with_a_status(rng):
    x = rng.uniform(0, 500, (10, 2))
    g = estimate_two_view_geometry(x, x + 1, image_size=(500, 500), rng=rng)
    assert not g and g.status == Status.TOO_FEW_INLIERS
    assert g.configuration == Configuration.TOO_FEW_MATCHES and g.F is None and g.H is None
    assert "too few matches" in g.message


def test_options_are_checked_and_change_the_decision(rng):
    for bad in (dict(threshold=0), dict(threshold=np.nan), dict(min_matches=7),
                dict(min_inliers=10.5), dict(homography_ratio=1.5), dict(homography_ratio=0),
                dict(translation_noise_ratio=-1), dict(rotation_tolerance=np.inf)):
        with pytest.raises(InputError, match="TwoViewOptions"):
            TwoViewOptions(**bad)
    scene = pure_translation("X", rng, num_points=200)
    x1, x2 = _matches(scene, rng)
    with pytest.raises(InputError, match="options"):
        estimate_two_view_geometry(x1, x2, image_size=scene.image_size, options={"a": 1})
    # a noise ratio below 1 lets the skew-symmetric F through as general
    g = estimate_two_view_geometry(x1, x2, image_size=scene.image_size, rng=1,
                                   options=TwoViewOptions(translation_noise_ratio=0.5))
    assert g.configuration == Configuration.GENERAL


def test_bad_input_raises(rng):
    x = rng.uniform(0, 500, (50, 2))
    with pytest.raises(InputError):
        estimate_two_view_geometry(x, x[:-1], image_size=(500, 500))
    with pytest.raises(InputError, match="image_size"):
        estimate_two_view_geometry(x, x, image_size=(500, -1))
    with pytest.raises(InputError, match="principal_point"):
        estimate_two_view_geometry(x, x, image_size=(500, 500), principal_point=(np.nan, 1))
    bad = x.copy()
    bad[3, 0] = np.nan
    with pytest.raises(InputError):
        estimate_two_view_geometry(bad, x, image_size=(500, 500))


def test_public_names():
    assert selfcal.estimate_two_view_geometry is estimate_two_view_geometry
    assert selfcal.Configuration is Configuration
    assert str(Configuration.PLANAR) == "PLANAR"


# -------------------------------------------------------------------- robust fits counted
def _count_calls(monkeypatch) -> dict[str, int]:
    """Wrap estimate_fundamental and estimate_homography wherever selfcal holds them."""
    from selfcal.fundamental import homography, robust

    counts = {"F": 0, "H": 0}
    originals = {"F": robust.estimate_fundamental, "H": homography.estimate_homography}

    def wrap(key):
        def counted(*args, **kwargs):
            counts[key] += 1
            return originals[key](*args, **kwargs)
        return counted

    wrapped = {k: wrap(k) for k in originals}
    for name, module in list(sys.modules.items()):
        if not name.startswith("selfcal") or module is None:
            continue
        for attr, value in list(vars(module).items()):
            for k, f in originals.items():
                if value is f:
                    monkeypatch.setattr(module, attr, wrapped[k])
    return counts


def test_one_robust_f_and_one_robust_h_per_pair(monkeypatch, rng):
    counts = _count_calls(monkeypatch)
    scene = general_motion(rng, num_points=100)
    x1, x2 = _matches(scene, rng)
    estimate_two_view_geometry(x1, x2, image_size=scene.image_size, rng=rng)
    assert counts == {"F": 1, "H": 1}


def test_the_pipeline_fits_each_pair_once(monkeypatch):
    pytest.importorskip("cv2")
    counts = _count_calls(monkeypatch)
    r = selfcal.calibrate_images()  # the bundled example: 3 photos, 3 pairs
    assert r
    num_pairs = len(r.pairs)
    assert num_pairs == 3
    assert counts == {"F": num_pairs, "H": num_pairs}


def test_the_pipeline_rejects_by_value_not_by_message(rng):
    """Each configuration without parallax maps to its rejection (no message parsing)."""
    from selfcal.pipeline import PairRejection, analyze_pair

    scene = planar_scene(rng, num_points=200)
    x1, x2 = _matches(scene, rng)
    pair = analyze_pair(0, 1, x1, x2, image_size=scene.image_size, rng=rng)
    assert pair.report.rejection == PairRejection.PLANAR_SCENE
    assert pair.geometry.configuration == Configuration.PLANAR



def test_no_match_at_all_is_too_few_matches():
    g = estimate_two_view_geometry(np.zeros((0, 2)), np.zeros((0, 2)), image_size=(64, 48))
    assert not g and g.configuration == Configuration.TOO_FEW_MATCHES
