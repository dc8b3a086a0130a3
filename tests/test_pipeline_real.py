"""End-to-end: ``selfcal.calibrate_images`` and ``selfcal calibrate`` on real and rendered
images. The bundled example never skips; the sets of ``../shared/data`` skip where absent."""

from __future__ import annotations

import json

import numpy as np
import pytest

import selfcal
from selfcal.cli.main import main
from selfcal.datasets import (
    example_ground_truth,
    load_chessboard,
    load_motorcycle,
    load_temple_ring,
    load_uzh_pair,
)
from selfcal.geometry import rotation_about
from selfcal.results import Status

cv2 = pytest.importorskip("cv2")

#: The bundled example and the UZH pair must be within this relative focal error.
FOCAL_TOLERANCE = 0.03
#: A reported estimate must lie within this many of its standard deviations of the truth.
STD_COVERAGE = 3.0
#: Focal length of the rendered rotating camera, px, and the tolerance on it.
RENDER_FOCAL = 400.0
RENDER_TOLERANCE = 0.02
MAX_RELATIVE_STD = 0.25  # the pipeline drops pairs above this (pipeline.pairs)


@pytest.fixture(scope="module")
def example_result():
    return selfcal.calibrate_images(progress=False)


def _assert_refused_or_covered(result, f_true: float) -> None:
    if result:
        assert result.f_std is not None and result.f_std > 0
        assert abs(result.f - f_true) <= STD_COVERAGE * result.f_std, result.summary()
        # a huge std would cover anything: an estimate must also be informative
        assert result.f_std <= MAX_RELATIVE_STD * result.f, result.summary()
    else:
        assert result.reason and result.K is None and result.f is None
        assert result.status in (Status.DEGENERATE, Status.PLANAR_SCENE, Status.TOO_FEW_INLIERS)


# ------------------------------------------------------------------------ bundled example
def test_bundled_example_within_3_percent_of_ground_truth(example_result):
    r = example_result
    gt = example_ground_truth()
    assert r, r.reason
    assert abs(r.f - gt.focal) / gt.focal < FOCAL_TOLERANCE, r.summary(gt.K.mean(axis=0))
    assert r.K.shape == (3, 3) and r.K[2, 2] == 1.0 and r.K[0, 0] == r.K[1, 1] == r.f
    assert r.principal_point == (255.5, 191.5) and not r.principal_point_estimated
    assert "principal point assumed at the image centre" in r.reason
    assert len(r.pairs) == 3 and all(p.used and p.configuration == "GENERAL" for p in r.pairs)
    hfov, vfov, _ = r.field_of_view_deg
    assert hfov == pytest.approx(np.degrees(2 * np.arctan(256 / r.f)))
    assert r.image_size == (512, 384) and len(r.images) == 3


def test_result_as_json(example_result):
    d = example_result.as_dict()
    json.dumps(d, allow_nan=False)
    for key in (("status", "K", "f", "f_std", "principal_point", "reason", "pairs")):
        assert key in d
    assert d["status"] == "OK" and len(d["K"]) == 3
    pair = d["pairs"][0]
    for key in ("i", "j", "num_matches", "num_inliers", "fundamental_status",
                "homography_ratio", "configuration", "method", "f", "rejected", "rejection",
                "used", "scores"):
        assert key in pair
    assert "calibrate_images" in dir(selfcal) and selfcal.calibrate_images is not None


def test_summary_names_the_error_against_ground_truth(example_result):
    text = example_result.summary(example_ground_truth().K.mean(axis=0))
    assert "K =" in text and "ground truth" in text and "field of view" in text


def test_cli_calibrate_on_the_bundled_example(tmp_path, capsys):
    out = tmp_path / "k.json"
    colmap = tmp_path / "cameras.txt"
    plot = tmp_path / "plot.png"
    rc = main(["calibrate", "--json", str(out), "--colmap", str(colmap), "--plot", str(plot)])
    printed = capsys.readouterr().out
    assert rc == 0
    assert "K =" in printed and "ground truth" in printed
    data = json.loads(out.read_text())
    assert data["status"] == "OK"
    err = data["ground_truth"]["focal_relative_error"]
    assert abs(err) < FOCAL_TOLERANCE
    line = [ln for ln in colmap.read_text().splitlines() if not ln.startswith("#")][0].split()
    assert line[1] == data["camera_model"] and line[2:4] == ["512", "384"]
    assert [float(v) for v in line[7:]] == pytest.approx(data["distortion"], abs=1e-6)
    assert float(line[4]) == pytest.approx(data["f"], rel=1e-6)
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_cli_json_to_stdout_is_pure_json(capsys):
    rc = main(["calibrate", "--json", "-"])
    assert rc == 0
    data = json.loads(capsys.readouterr().out)
    assert data["status"] == "OK" and data["K"] is not None


def test_cli_bad_input_exits_2(tmp_path, capsys):
    from selfcal.datasets import example_images

    assert main(["calibrate", str(example_images()[0])]) == 2
    assert "at least two" in capsys.readouterr().err
    junk = tmp_path / "junk.jpg"
    junk.write_bytes(b"nope")
    assert main(["calibrate", str(example_images()[0]), str(junk)]) == 2
    assert main(["calibrate", str(tmp_path / "a.jpg"), str(tmp_path / "b.jpg")]) == 2


def test_python_api_bad_input():
    from selfcal.datasets import example_images

    with pytest.raises(selfcal.InputError):
        selfcal.calibrate_images([example_images()[0]])
    with pytest.raises(selfcal.InputError, match="principal_point"):
        selfcal.CalibrationOptions(principal_point="left")
    with pytest.raises(selfcal.InputError, match="prior_focal"):
        selfcal.CalibrationOptions(prior_focal=-3)


def test_exif_prior_absent_is_said_and_not_used():
    r = selfcal.calibrate_images(
        options=selfcal.CalibrationOptions(prior_focal="exif", refine=False), progress=False)
    assert r and r.prior_focal is None
    assert any("no EXIF" in n for n in r.diagnostics.scores["notes"])


# ------------------------------------------------------------------------- rendered views
def _texture(rng: np.random.Generator, shape: tuple[int, int]) -> np.ndarray:
    img = np.zeros(shape)
    for s in (1, 3, 8, 20):
        n = rng.random((shape[0] // s + 1, shape[1] // s + 1))
        img += cv2.resize(n, (shape[1], shape[0]), interpolation=cv2.INTER_CUBIC) * s**0.5
    img = (img - img.min()) / (img.max() - img.min()) * 255
    return img.astype(np.uint8)


def _render(rng, homographies, size=(480, 360)):
    """Views of a textured plane: each homography maps view pixels to texture pixels."""
    big = _texture(rng, (1000, 1300))
    return [cv2.warpPerspective(big, H, size, flags=cv2.WARP_INVERSE_MAP | cv2.INTER_LINEAR)
            for H in homographies]


def _rotating_views(rng, angles):
    w, h = 480, 360
    K = np.array([[RENDER_FOCAL, 0, (w - 1) / 2], [0, RENDER_FOCAL, (h - 1) / 2], [0, 0, 1]])
    Kt = np.array([[RENDER_FOCAL, 0, 650], [0, RENDER_FOCAL, 500], [0, 0, 1.0]])
    Hs = [Kt @ rotation_about(np.array(axis, float), np.radians(a)).T @ np.linalg.inv(K)
          for axis, a in angles]
    return _render(rng, Hs)


def test_a_rotating_camera_goes_to_the_rotation_method(rng):
    views = _rotating_views(rng, [((0, 1, 0), 0.0), ((0, 1, 0), 7.0), ((1, 0.3, 0), 6.0)])
    r = selfcal.calibrate_images(views, progress=False)
    assert r, r.reason
    assert all(p.configuration == "PURE_ROTATION" for p in r.pairs)
    assert r.reason.startswith("pure rotation")
    assert r.f == pytest.approx(RENDER_FOCAL, rel=RENDER_TOLERANCE)


def test_a_video_of_a_rotating_camera(tmp_path, rng):
    angles = [((0, 1, 0), a) for a in np.linspace(0.0, 9.0, 10)] + [
        ((1, 0, 0), a) for a in np.linspace(1.0, 8.0, 8)]
    frames = _rotating_views(rng, angles)
    path = tmp_path / "pan.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 10, (480, 360))
    for f in frames:
        writer.write(cv2.cvtColor(f, cv2.COLOR_GRAY2BGR))
    writer.release()
    r = selfcal.calibrate_images(path, selfcal.CalibrationOptions(max_frames=4), progress=False)
    assert r, r.reason
    assert 2 <= len(r.images) <= 4 and all("#frame" in name for name in r.images)
    assert r.f == pytest.approx(RENDER_FOCAL, rel=RENDER_TOLERANCE)


def test_a_planar_scene_is_refused(tmp_path, rng, capsys):
    w, h = 480, 360
    K = np.array([[RENDER_FOCAL, 0, (w - 1) / 2], [0, RENDER_FOCAL, (h - 1) / 2], [0, 0, 1]])
    Kt = np.array([[RENDER_FOCAL, 0, 650], [0, RENDER_FOCAL, 500], [0, 0, 1.0]])
    n, d = np.array([0.0, 0.0, 1.0]), 3.0
    Hs = []
    for t, axis, a in (((0, 0, 0), (0, 1, 0), 0.0), ((0.5, 0, 0.1), (0, 1, 0), 6.0),
                       ((0, 0.4, -0.2), (1, 0, 0), 5.0)):
        R = rotation_about(np.array(axis, float), np.radians(a))
        Hp = K @ (R + np.outer(t, n) / d) @ np.linalg.inv(K)  # view 0 -> view k
        Hs.append(Kt @ np.linalg.inv(K) @ np.linalg.inv(Hp))
    views = _render(rng, Hs)
    r = selfcal.calibrate_images(views, progress=False)
    assert not r and r.status == Status.PLANAR_SCENE
    assert r.reason.startswith("planar scene")
    paths = []
    for k, v in enumerate(views):
        paths.append(str(tmp_path / f"plane{k}.png"))
        cv2.imwrite(paths[-1], v)
    assert main(["calibrate", *paths]) == 3
    assert "planar scene" in capsys.readouterr().err


# ---------------------------------------------------------------------------- shared data
def test_motorcycle_exits_3_with_a_reason(shared_data, tmp_path, capsys):
    mc = load_motorcycle(shared_data)
    out = tmp_path / "moto.json"
    rc = main(["calibrate", *map(str, mc.images), "--json", str(out)])
    assert rc == 3
    err = capsys.readouterr().err
    assert "pure translation" in err
    data = json.loads(out.read_text())
    assert data["status"] == "DEGENERATE" and data["K"] is None
    assert data["pairs"][0]["configuration"] == "PURE_TRANSLATION"


def test_chessboard_frames_are_calibrated_with_their_lens_distortion(shared_data):
    """Issue 13's target on every 5th frame: f within 5 % and 3 reported sigmas, k1 of the
    right sign and within 30 % of the dataset's. No pinhole explains these frames (k1 r^2 =
    -0.27 at the corners; the pairs' focal lengths spread over 93-2799 px), so all the views
    are reconstructed together with a radial camera."""
    c = load_chessboard(shared_data)
    r = selfcal.calibrate_images(c.images[::5], progress=False)
    assert r, r.reason
    assert abs(r.f / c.focal - 1) < 0.05 and abs(r.f - c.focal) <= STD_COVERAGE * r.f_std
    assert r.camera_model in ("SIMPLE_RADIAL", "RADIAL")
    k1_true = c.normalized_distortion[0]
    assert r.distortion[0] < 0 and abs(r.distortion[0] / k1_true - 1) < 0.3, r.distortion
    assert "multi-view" in r.method and r.camera_model in r.method


def test_temple_sparse_ring_refuses_or_covers_its_error(shared_data):
    t = load_temple_ring(shared_data)
    r = selfcal.calibrate_images(t.images, progress=False)
    _assert_refused_or_covered(r, t.focal)


def test_the_temple_ring_is_calibrated_from_all_its_views(shared_data):
    """No pair of the 16-view ring informs K; the views together do (issue 11's target:
    within 2 % and 3 reported sigmas), and the first 8 within 4 %."""
    t = load_temple_ring(shared_data)
    r = selfcal.calibrate_images(t.images, progress=False)
    assert r, r.reason
    assert not any(p.used for p in r.pairs)
    assert "multi-view" in r.method and r.focal_profile
    assert abs(r.f / t.focal - 1) < 0.02 and abs(r.f - t.focal) < 3 * r.f_std, r.reason
    r8 = selfcal.calibrate_images(t.images[:8], progress=False)
    assert r8, r8.reason
    assert abs(r8.f / t.focal - 1) < 0.04, r8.reason
    # the true principal point given: still no wrong confident answer
    pp = (float(t.K[0, 0, 2]), float(t.K[0, 1, 2]))
    rp = selfcal.calibrate_images(t.images, selfcal.CalibrationOptions(principal_point=pp),
                                  progress=False)
    _assert_refused_or_covered(rp, t.focal)


def test_uzh_pair_within_3_percent_of_its_k(shared_data):
    u = load_uzh_pair(shared_data)
    pp = (u.K[0, 2], u.K[1, 2])
    r = selfcal.calibrate_images(u.images, selfcal.CalibrationOptions(principal_point=pp),
                                 progress=False)
    assert r, r.reason
    assert abs(r.f - u.focal) / u.focal < FOCAL_TOLERANCE, r.summary(u.K)
    # with the principal point assumed at the centre the pair is nearly degenerate: the
    # estimate moves, and its std says so
    rc = selfcal.calibrate_images(u.images, progress=False)
    _assert_refused_or_covered(rc, u.focal)


def test_uzh_matches_agree_with_the_curated_ones(shared_data):
    """The pipeline's F-inliers satisfy the epipolar geometry of the 84 curated matches."""
    from selfcal.fundamental import fundamental_8pt, sampson_error
    from selfcal.pipeline import analyze_pair, detect_features, match_features

    u = load_uzh_pair(shared_data)
    F = fundamental_8pt(u.x1, u.x2)
    F = getattr(F, "F", F)
    feats = [detect_features(p) for p in u.images]
    m = match_features(*feats)
    pair = analyze_pair(0, 1, m.x1, m.x2, principal_point=(u.K[0, 2], u.K[1, 2]),
                        image_size=u.image_size, rng=np.random.default_rng(0))
    assert pair.report.num_inliers > 500
    x1i, x2i = pair.geometry.inlier_matches()
    d = sampson_error(F, x1i, x2i)
    assert np.median(d) < 1.0
    # the curated matches alone: their estimate covers the truth
    rep84 = analyze_pair(0, 1, u.x1, u.x2, principal_point=(u.K[0, 2], u.K[1, 2]),
                         image_size=u.image_size, rng=np.random.default_rng(0)).report
    assert rep84.used and rep84.f_std is not None
    assert abs(rep84.f - u.focal) <= STD_COVERAGE * rep84.f_std


@pytest.mark.parametrize("bad", [
    [np.zeros((64, 64, 2), np.uint8)] * 2,  # two channels
    [np.zeros((64, 64, 5), np.uint8)] * 2,  # five channels
    [np.full((64, 64), np.nan)] * 2,
    [np.zeros((64, 64), complex)] * 2,
    [None, None],
    [np.zeros(10)] * 2,
])
def test_bad_images_are_input_errors_not_crashes(bad):
    """Regression: cv2.error on (H, W, 1|2|5) arrays, TypeError on None, a RuntimeWarning on
    an all-NaN image and a ComplexWarning on complex pixels."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(selfcal.InputError, match="image"):
            selfcal.calibrate_images(bad, progress=False)


def test_a_one_channel_array_is_an_image():
    rng = np.random.default_rng(0)
    r = selfcal.calibrate_images([rng.integers(0, 255, (64, 64, 1), dtype=np.uint8)] * 2,
                                 progress=False)
    assert not r and r.status == selfcal.Status.TOO_FEW_INLIERS


def test_an_absurd_prior_is_an_input_error():
    """Regression: prior_focal=1e300 leaked an overflow RuntimeWarning from the fusion."""
    with pytest.raises(selfcal.InputError, match="prior_focal"):
        selfcal.calibrate_images(options=selfcal.CalibrationOptions(prior_focal=1e300),
                                 progress=False)


def test_a_photo_rotated_about_its_centre_is_refused():
    """Regression: a photo and the same photo rotated 10 degrees about the image centre gave
    'pure rotation: f = 310.7 +- 31.1' (truth ~554): such a rotation holds for every f."""
    import cv2

    from selfcal.datasets import example_images

    img = cv2.imread(str(example_images()[0]), cv2.IMREAD_GRAYSCALE)
    h, w = img.shape
    rot = cv2.warpAffine(img, cv2.getRotationMatrix2D(((w - 1) / 2, (h - 1) / 2), 10.0, 1.0),
                         (w, h))
    r = selfcal.calibrate_images([img, rot], progress=False)
    assert not r and r.status == selfcal.Status.DEGENERATE
    assert "every focal length" in r.reason
