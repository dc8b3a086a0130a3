"""Stages of the image pipeline: features, EXIF, video sampling, tracks, fusion, the pair tests.

End-to-end calibrations of real images are in ``test_pipeline_real.py``.
"""

from __future__ import annotations

import numpy as np
import pytest

from selfcal import calibrate_images
from selfcal.datasets import example_images
from selfcal.errors import InputError
from selfcal.pipeline import (
    CalibrationOptions,
    PairRejection,
    analyze_pair,
    detect_features,
    fuse_estimates,
    is_video,
    match_features,
    read_exif,
    sample_video_frames,
    select_pairs,
    weighted_median,
)
from selfcal.pipeline.inputs import resolve_inputs
from selfcal.simulation import add_noise, planar_scene, pure_rotation, pure_translation
from selfcal.tracks import Tracks, build_tracks
from selfcal.twoview import Configuration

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
    assert len(select_pairs(20)) == 190  # unordered photos: every pair up to 20 images
    n = 60
    many = select_pairs(n)
    assert len(set(many)) == len(many) and all(0 <= i < j < n for i, j in many)
    assert all((i, i + d) in many for i in range(n - 3) for d in (1, 2, 3))  # the window
    assert {(0, n - 1), (0, n - 2), (1, n - 1)} <= set(many)  # the loop closes
    far = [j - i for i, j in many if 3 < j - i < n - 3]
    assert far and max(far) > n // 2  # long-range partners tie distant parts
    assert len(many) < 12 * n  # linear in the number of views
    video = select_pairs(5, sequential=True)  # a short video: window and loop closure
    assert (0, 1) in video and (0, 4) in video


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
    assert isinstance(tr, Tracks) and tr.view.dtype == np.int64 and tr.point.dtype == np.int64
    assert tr.lengths.tolist()[:2] == [3, 3]  # (0,0,0) and (1,1,1), longest first
    assert tr.num_inconsistent == 1
    first = tr.feature[tr.point == 0]
    assert first.tolist() in ([0, 0, 0], [1, 1, 1])
    obs = (tr.point == 0) & (tr.view == 1)
    np.testing.assert_array_equal(tr.xy[obs][0], pts[1][first[1]])
    assert tr.num_observations == int(tr.lengths.sum())
    ids, a, b = tr.pair(0, 2)
    assert len(a) == len(b) == len(ids) >= 2
    table = tr.as_table()
    back = Tracks.from_table(table)
    np.testing.assert_array_equal(back.xy, tr.xy)
    np.testing.assert_array_equal(back.point, tr.point)


def test_tracks_compact_sparse_ids_and_reject_duplicates():
    table = np.array([[0, 5, 1.0, 2.0], [1, 5, 3.0, 4.0], [0, 99999, 5.0, 6.0],
                      [1, 99999, 7.0, 8.0]])
    tr = Tracks.from_table(table)
    assert tr.num_points == 2 and tr.point_ids.tolist() == [5, 99999]
    sub = tr.select_points(np.array([False, True]))
    assert sub.num_points == 1 and sub.xy.tolist() == [[5.0, 6.0], [7.0, 8.0]]
    with pytest.raises(InputError, match="at most once"):
        Tracks.from_table(np.vstack([table, table[:1]]))
    with pytest.raises(InputError, match="integer"):
        Tracks.from_table(table + [[0.5, 0, 0, 0]])
    # ids are read as floats: beyond 2**53 they are not exact (2**64 became negative)
    big = [[0, 2**64, 1.0, 2.0], [1, 2**64, 3.0, 4.0], [0, 1, 5.0, 6.0], [1, 1, 7.0, 8.0]]
    with pytest.raises(InputError, match=r"point ids below 2\*\*53"):
        Tracks.from_table(big)
    with pytest.raises(InputError, match="visibility"):
        Tracks.from_views([np.zeros((3, 2))] * 2, np.zeros((2, 3), dtype=bool))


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
def test_analyze_pair_reports_pure_translation(rng):
    scene = pure_translation("X", rng, num_points=200)
    x1 = add_noise(scene.project(0), NOISE_PX, rng)
    x2 = add_noise(scene.project(1), NOISE_PX, rng)
    pair = analyze_pair(0, 1, x1, x2, principal_point=(320.0, 240.0),
                        image_size=scene.image_size, rng=rng)
    rep = pair.report
    assert not rep.used and rep.configuration == Configuration.PURE_TRANSLATION
    assert rep.rejection == PairRejection.PURE_TRANSLATION
    assert "pure translation" in rep.rejected
    assert pair.geometry.F is not None and rep.as_dict()["used"] is False


def test_analyze_pair_refuses_a_plane(rng):
    scene = planar_scene(rng, num_points=200)
    x1 = add_noise(scene.project(0), NOISE_PX, rng)
    x2 = add_noise(scene.project(1), NOISE_PX, rng)
    rep = analyze_pair(0, 1, x1, x2, principal_point=(320.0, 240.0),
                       image_size=scene.image_size, rng=rng).report
    assert not rep.used and rep.configuration == Configuration.PLANAR
    assert rep.rejected.startswith("planar scene")


def test_analyze_pair_sends_a_rotation_to_the_rotation_method(rng):
    scene = pure_rotation(("Y",), 15.0, rng, num_points=200)
    x1 = add_noise(scene.project(0), NOISE_PX, rng)
    x2 = add_noise(scene.project(1), NOISE_PX, rng)
    pair = analyze_pair(0, 1, x1, x2, principal_point=(320.0, 240.0),
                        image_size=scene.image_size, rng=rng)
    rep = pair.report
    assert rep.used and rep.configuration == Configuration.PURE_ROTATION
    assert rep.f == pytest.approx(800.0, rel=0.05)
    assert rep.scores["rotation_focal"] == rep.f
    assert pair.geometry.H is not None


def test_analyze_pair_with_too_few_matches(rng):
    x = rng.uniform(0, 500, (10, 2))
    rep = analyze_pair(0, 1, x, x + 1, principal_point=(250.0, 250.0),
                       image_size=(500, 500), rng=rng).report
    assert not rep.used and rep.rejection == PairRejection.TOO_FEW_MATCHES
    assert "too few matches" in rep.rejected


def test_a_few_lucky_pairs_are_not_evidence():
    """Regression: on a 47-view orbit 1-3 of 135 pairs passed the per-pair gates by chance
    and gave f = -54 % at 4.6 reported sigmas; with 10 or more pairs with parallax at least
    10 % of them must inform K."""
    from selfcal.pipeline.calibrate import _enough_evidence

    opts = CalibrationOptions()
    assert not _enough_evidence(3, 135, opts)
    assert not _enough_evidence(1, 12, opts)
    assert _enough_evidence(14, 135, opts)
    assert _enough_evidence(1, 3, opts)  # few pairs: every one counts
    with pytest.raises(InputError, match="min_informative_fraction"):
        CalibrationOptions(min_informative_fraction=0)


def test_three_views_do_not_estimate_the_principal_point():
    """Regression: --principal-point auto on Merton I (three views) put the principal point
    42 of its sigmas from the truth; three views leave none out to check it against."""
    r = calibrate_images(options=CalibrationOptions(principal_point="auto"), progress=False)
    assert r and not r.principal_point_estimated
    assert r.principal_point == (255.5, 191.5)
    assert "leave none out" in r.diagnostics.scores["principal_point_estimation"]


def test_a_truncated_jpeg_is_one_clear_error(tmp_path, rng, capfd):
    """Regression: libjpeg's 'Premature end of JPEG file' reached stderr and the partial
    image was calibrated; FFmpeg's 'moov atom not found' likewise."""
    from selfcal.pipeline import load_image

    good = tmp_path / "good.jpg"
    cv2.imwrite(str(good), _textured(rng, (120, 160)))
    data = good.read_bytes()
    bad = tmp_path / "bad.jpg"
    bad.write_bytes(data[: len(data) // 2])
    with pytest.raises(InputError, match="damaged"):
        load_image(bad)
    video = tmp_path / "bad.mp4"
    video.write_bytes(b"\0" * 1000)
    with pytest.raises(InputError, match="could not open"):
        sample_video_frames(video)
    assert "Premature" not in capfd.readouterr().err
