"""Stages of the image pipeline: features, EXIF, video sampling, tracks, fusion, the pair tests.

End-to-end calibrations of real images are in ``test_pipeline_real.py``.
"""

from __future__ import annotations

import numpy as np
import pytest

from selfcal.datasets import example_images
from selfcal.errors import InputError
from selfcal.pipeline import (
    build_tracks,
    detect_features,
    fuse_estimates,
    homography_check,
    is_video,
    match_features,
    read_exif,
    rotation_consistency,
    sample_video_frames,
    select_pairs,
    skew_fraction,
    weighted_median,
)
from selfcal.pipeline.inputs import resolve_inputs
from selfcal.simulation import add_noise, planar_scene, pure_rotation, pure_translation

cv2 = pytest.importorskip("cv2")

#: Putative matches of each pair of the bundled example (512x384) are at least this many ...
MIN_EXAMPLE_MATCHES = 300
#: ... and at least this fraction satisfy the ground-truth epipolar geometry within 1.5 px.
MIN_EXAMPLE_CORRECT = 0.85
#: Pixel noise of the synthetic homography tests.
NOISE_PX = 0.5


def _textured(rng: np.random.Generator, shape: tuple[int, int]) -> np.ndarray:
    img = (rng.random(shape) * 255).astype(np.uint8)
    return cv2.GaussianBlur(img, (0, 0), 2.0)


# ------------------------------------------------------------------------------- features
def test_features_on_the_bundled_example_match_the_true_geometry(shared_data):
    from selfcal.datasets import load_merton
    from selfcal.geometry import fundamental_from_projections

    m = load_merton(shared_data)
    S = np.diag([0.5, 0.5, 1.0])
    S[:2, 2] = -0.25  # x' = 0.5 (x + 0.5) - 0.5
    P = [S @ p for p in m.P]
    feats = [detect_features(p) for p in example_images()]
    for i, j in ((0, 1), (0, 2), (1, 2)):
        mt = match_features(feats[i], feats[j])
        assert len(mt) >= MIN_EXAMPLE_MATCHES
        F = fundamental_from_projections(P[i], P[j])
        h1 = np.column_stack([mt.x1, np.ones(len(mt))])
        h2 = np.column_stack([mt.x2, np.ones(len(mt))])
        l2, l1 = h1 @ F.T, h2 @ F
        d = np.abs(np.einsum("ij,ij->i", h2, l2)) / np.sqrt(
            l2[:, 0] ** 2 + l2[:, 1] ** 2 + l1[:, 0] ** 2 + l1[:, 1] ** 2)
        assert np.mean(d < 1.5) >= MIN_EXAMPLE_CORRECT


def test_matching_the_bundled_example_finds_enough_matches():
    feats = [detect_features(p) for p in example_images()]
    assert all(len(f) > 1000 for f in feats)
    mt = match_features(feats[0], feats[1])
    assert len(mt) >= MIN_EXAMPLE_MATCHES
    assert np.all(mt.scores < 0.8)
    # mutual check: no feature used twice
    assert len(np.unique(mt.index1)) == len(mt) == len(np.unique(mt.index2))


def test_downscaled_detection_maps_back_to_full_resolution(rng):
    img = _textured(rng, (600, 800))
    shift = np.float32([[1, 0, 7.0], [0, 1, -4.0]])
    img2 = cv2.warpAffine(img, shift, (800, 600), borderMode=cv2.BORDER_REFLECT)
    f1 = detect_features(img, max_side=400)
    f2 = detect_features(img2, max_side=400)
    assert f1.scale == pytest.approx(0.5) and f1.image_size == (800, 600)
    mt = match_features(f1, f2)
    d = mt.x2 - mt.x1
    inside = (mt.x1[:, 0] > 20) & (mt.x1[:, 0] < 760) & (mt.x1[:, 1] > 20) & (mt.x1[:, 1] < 570)
    np.testing.assert_allclose(np.median(d[inside], axis=0), [7.0, -4.0], atol=0.3)


def test_root_sift_descriptors_are_unit_norm(rng):
    f = detect_features(_textured(rng, (240, 320)))
    np.testing.assert_allclose(np.linalg.norm(f.descriptors, axis=1), 1.0, atol=1e-4)
    plain = detect_features(_textured(rng, (240, 320)), root_sift=False)
    with pytest.raises(InputError, match="same kind"):
        match_features(f, plain)


def test_features_of_a_blank_image_are_empty():
    f = detect_features(np.zeros((100, 100), np.uint8))
    assert len(f) == 0
    assert len(match_features(f, f)) == 0


def test_unreadable_images_raise_input_error(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        detect_features(tmp_path / "missing.jpg")
    junk = tmp_path / "junk.jpg"
    junk.write_bytes(b"not an image")
    with pytest.raises(InputError, match="could not read"):
        detect_features(junk)


def test_resolve_inputs_validation(tmp_path, rng):
    with pytest.raises(InputError, match="at least two"):
        resolve_inputs([example_images()[0]])
    with pytest.raises(InputError, match="at least two"):
        resolve_inputs(str(example_images()[0]))
    small = tmp_path / "small.png"
    cv2.imwrite(str(small), _textured(rng, (100, 120)))
    with pytest.raises(InputError, match="sizes"):
        resolve_inputs([example_images()[0], small])
    views, note = resolve_inputs(None)
    assert len(views) == 3 and "Merton" in note


def test_select_pairs():
    assert select_pairs(3) == [(0, 1), (0, 2), (1, 2)]
    assert len(select_pairs(10)) == 45
    many = select_pairs(20)
    assert all(0 < j - i <= 3 for i, j in many)
    assert len(select_pairs(5, sequential=True)) == 4 + 3 + 2


# ------------------------------------------------------------------------------------ EXIF
def test_exif_focal_from_35mm_equivalent(tmp_path):
    from PIL import Image

    ex = Image.Exif()
    ex[0x010F] = "ACME"
    ex[0x0110] = "Model 1"
    sub = ex.get_ifd(0x8769)
    sub[0x920A] = 4.0  # FocalLength, mm
    sub[0xA405] = 28  # FocalLengthIn35mmFilm
    path = tmp_path / "exif.jpg"
    Image.new("RGB", (400, 300), (100, 100, 100)).save(path, exif=ex)
    info = read_exif(path)
    assert info and info.make == "ACME" and info.model == "Model 1"
    assert info.focal_mm == pytest.approx(4.0) and info.focal_35mm == 28
    # 28 mm on the 43.27 mm full-frame diagonal, image diagonal 500 px
    assert info.focal_px == pytest.approx(28 * 500 / np.hypot(36, 24))
    assert info.source == "35 mm equivalent"
    assert info.sensor_width_mm == pytest.approx(np.hypot(36, 24) * 4 / 28 * 400 / 500)


def test_exif_focal_from_focal_plane_resolution(tmp_path):
    from PIL import Image

    ex = Image.Exif()
    sub = ex.get_ifd(0x8769)
    sub[0x920A] = 5.0
    sub[0xA20E] = 200.0  # pixels per unit at the EXIF width
    sub[0xA210] = 4  # unit: mm
    sub[0xA002] = 800  # EXIF width: the stored image was halved
    path = tmp_path / "plane.jpg"
    Image.new("RGB", (400, 300)).save(path, exif=ex)
    info = read_exif(path)
    assert info.source == "focal plane resolution"
    assert info.sensor_width_mm == pytest.approx(4.0)
    assert info.focal_px == pytest.approx(5.0 * 200.0 * 0.5)


def test_exif_absent_gives_none(tmp_path):
    info = read_exif(example_images()[0])
    assert not info and info.focal_px is None and "no focal" in info.source
    from PIL import Image

    ex = Image.Exif()
    ex.get_ifd(0x8769)[0x920A] = 6.0
    path = tmp_path / "mm_only.jpg"
    Image.new("RGB", (64, 48)).save(path, exif=ex)
    info = read_exif(path)
    assert info.focal_mm == 6.0 and info.focal_px is None and "cannot be converted" in info.source
    with pytest.raises(InputError):
        read_exif(tmp_path / "missing.jpg")


def test_exif_of_sceaux(shared_data):
    info = read_exif(next((shared_data / "openmvg-sceaux-castle" / "images").glob("*.JPG")))
    assert info.model and "Z612" in info.model
    assert info.focal_mm == pytest.approx(5.85) and info.focal_35mm == 35
    # nominal K.txt says 2905.88 px; the 35 mm equivalent gives a value within 3 %
    assert info.focal_px == pytest.approx(2905.88, rel=0.03)


# ----------------------------------------------------------------------------------- video
def _write_video(path, rng, moves):
    big = cv2.cvtColor(_textured(rng, (400, 900)), cv2.COLOR_GRAY2BGR)
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 10, (320, 240))
    assert writer.isOpened()
    x = 0
    for dx in moves:
        x += dx
        writer.write(np.ascontiguousarray(big[80:320, x:x + 320]))
    writer.release()


def test_video_sampling_skips_near_duplicates(tmp_path, rng):
    path = tmp_path / "clip.avi"
    # 10 moving frames (4 px each), 10 still frames, 10 moving frames (8 px each)
    moves = [0] + [4] * 9 + [0] * 10 + [8] * 10
    _write_video(path, rng, moves)
    assert is_video(path)
    v = sample_video_frames(path, max_frames=20, progress=False)
    assert v.num_read == 30
    assert v.indices[0] == 0
    # no key frame inside the still stretch except where the motion resumes
    assert not np.any((v.indices > 10) & (v.indices < 20))
    # every key frame moved at least the threshold (4 % of the 400 px diagonal) from the last
    assert np.all(v.flows[1:] >= 0.04 * 400 - 1)
    assert v.frames[0].shape == (240, 320, 3)
    short = sample_video_frames(path, max_frames=3, progress=False)
    assert len(short) == 3 and short.indices[0] == 0 and short.indices[-1] >= 20


def test_video_errors(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        sample_video_frames(tmp_path / "none.mp4")
    bad = tmp_path / "bad.mp4"
    bad.write_bytes(b"\x00" * 100)
    with pytest.raises(InputError):
        sample_video_frames(bad)
    with pytest.raises(InputError, match="max_frames"):
        sample_video_frames(bad, max_frames=1)


def test_a_static_video_is_refused(tmp_path, rng):
    path = tmp_path / "still.avi"
    _write_video(path, rng, [0] * 8)
    with pytest.raises(InputError, match="must move"):
        resolve_inputs(path)


# ---------------------------------------------------------------------------------- tracks
def test_build_tracks_links_and_drops_inconsistent_chains():
    pts = [np.arange(10.0).reshape(5, 2) + 100 * v for v in range(3)]
    pairs = [
        (0, 1, np.array([0, 1, 2]), np.array([0, 1, 2])),
        (1, 2, np.array([0, 1, 3]), np.array([0, 1, 2])),
        (0, 2, np.array([0, 3]), np.array([0, 4])),
        # feature 4 of view 0 links to features 3 and 4 of view 1: inconsistent
        (0, 1, np.array([4, 4]), np.array([3, 4])),
    ]
    tr = build_tracks(pts, pairs)
    lengths = sorted(tr.lengths.tolist(), reverse=True)
    assert lengths[:2] == [3, 3]  # (0,0,0) and (1,1,1)
    assert tr.num_inconsistent == 1
    first = tr.features[0]
    assert first.tolist() in ([0, 0, 0], [1, 1, 1])
    np.testing.assert_array_equal(tr.points[0, 1], pts[1][first[1]])
    v, p, xy = tr.observations()
    assert len(v) == tr.visible.sum()
    a, b = tr.pair(0, 2)
    assert len(a) == len(b) >= 2


def test_build_tracks_rejects_bad_pairs():
    with pytest.raises(InputError):
        build_tracks([np.zeros((2, 2))] * 2, [(0, 0, np.array([0]), np.array([1]))])


# ---------------------------------------------------------------------------------- fusion
def test_weighted_median():
    assert weighted_median([1, 2, 3], [1, 1, 1]) == 2
    assert weighted_median([1, 2, 3, 4], [1, 1, 1, 1]) == 2.5
    assert weighted_median([1, 2, 10], [1, 1, 5]) == 10
    with pytest.raises(InputError):
        weighted_median([], [])


def test_fusion_rejects_an_outlier_and_weights_by_uncertainty():
    fused = fuse_estimates(np.array([1000.0, 1010.0, 995.0, 1500.0]),
                           np.array([10.0, 10.0, 20.0, 10.0]))
    assert fused.inliers.tolist() == [True, True, True, False]
    assert 995 < fused.value < 1010
    assert fused.std < 10
    one = fuse_estimates(np.array([800.0]), np.array([40.0]))
    assert one.value == 800 and one.std == 40


def test_fusion_inflates_the_std_when_estimates_disagree():
    fused = fuse_estimates(np.array([1000.0, 1060.0, 1030.0]), np.array([5.0, 5.0, 5.0]))
    assert fused.chi2_per_dof > 1
    assert fused.std > 5 / np.sqrt(3)


# ------------------------------------------------------------------------- pair-stage tests
@pytest.mark.parametrize("angle", [5.0, 20.0])
def test_rotation_consistency_recovers_the_focal_of_a_rotation(angle, rng):
    from selfcal.fundamental import estimate_homography

    scene = pure_rotation(("X", "Y"), angle, rng, n_points=150)
    x = scene.observations(NOISE_PX, rng)
    H = estimate_homography(x[0], x[1], rng=rng).H
    rc = rotation_consistency(H, (320.0, 240.0), scene.image_size)
    assert rc["rotation_residual"] < 0.005
    assert rc["rotation_focal"] == pytest.approx(800.0, rel=0.05)
    assert rc["rotation_angle_deg"] == pytest.approx(angle, abs=0.5)
    verdict, _ = homography_check(H, 1.0, (320.0, 240.0), scene.image_size)
    assert verdict == "rotation"


def test_a_plane_seen_from_two_centres_is_planar(rng):
    from selfcal.fundamental import estimate_homography

    scene = planar_scene(rng, n_points=150)
    x = scene.observations(NOISE_PX, rng)
    H = estimate_homography(x[0], x[1], rng=rng).H
    verdict, rc = homography_check(H, 0.99, (320.0, 240.0), scene.image_size)
    assert verdict == "planar" and rc["rotation_residual"] > 0.05
    assert homography_check(H, 0.5, (320.0, 240.0), scene.image_size)[0] == "general"


def test_skew_fraction_detects_pure_translation(rng):
    for direction in ("X", "Z", (1.0, 0.5, 0.2)):
        scene = pure_translation(direction, rng)
        F = scene.fundamental(0, 1)
        assert skew_fraction(F, scene.image_size) < 1e-9
    from selfcal.simulation import general_motion

    g = general_motion(rng)
    assert skew_fraction(g.fundamental(0, 1), g.image_size) > 0.05


def test_analyze_pair_reports_pure_translation(rng):
    from selfcal.pipeline import analyze_pair

    scene = pure_translation("X", rng, n_points=200)
    x1 = add_noise(scene.project(0), NOISE_PX, rng)
    x2 = add_noise(scene.project(1), NOISE_PX, rng)
    rep, work = analyze_pair(0, 1, x1, x2, principal_point=(320.0, 240.0),
                             image_size=scene.image_size, rng=rng)
    assert not rep.used and rep.verdict == "translation"
    assert "pure translation" in rep.rejected
    assert work.F is not None and rep.as_dict()["used"] is False


def test_analyze_pair_refuses_a_plane(rng):
    from selfcal.pipeline import analyze_pair

    scene = planar_scene(rng, n_points=200)
    x1 = add_noise(scene.project(0), NOISE_PX, rng)
    x2 = add_noise(scene.project(1), NOISE_PX, rng)
    rep, _ = analyze_pair(0, 1, x1, x2, principal_point=(320.0, 240.0),
                          image_size=scene.image_size, rng=rng)
    assert not rep.used and rep.verdict == "planar"
    assert rep.rejected.startswith("planar scene")


def test_analyze_pair_sends_a_rotation_to_the_rotation_method(rng):
    from selfcal.pipeline import analyze_pair

    scene = pure_rotation(("Y",), 15.0, rng, n_points=200)
    x1 = add_noise(scene.project(0), NOISE_PX, rng)
    x2 = add_noise(scene.project(1), NOISE_PX, rng)
    rep, work = analyze_pair(0, 1, x1, x2, principal_point=(320.0, 240.0),
                             image_size=scene.image_size, rng=rng)
    assert rep.used and rep.verdict == "rotation"
    assert rep.scores["rotation_focal"] == pytest.approx(800.0, rel=0.05)
    assert work.H is not None


def test_analyze_pair_with_too_few_matches(rng):
    from selfcal.pipeline import analyze_pair

    x = rng.uniform(0, 500, (10, 2))
    rep, _ = analyze_pair(0, 1, x, x + 1, principal_point=(250.0, 250.0),
                          image_size=(500, 500), rng=rng)
    assert not rep.used and "too few matches" in rep.rejected
