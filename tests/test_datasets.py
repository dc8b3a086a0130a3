"""Loaders of the real data sets, the bundled example and correspondence/calibration I/O."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from selfcal.datasets import (
    decompose_projection,
    example_ground_truth,
    example_images,
    load_chessboard,
    load_intrinsics,
    load_matches,
    load_merton,
    load_motorcycle,
    load_sceaux,
    load_temple_ring,
    load_uzh_pair,
    save_matches,
    scale_intrinsics,
    shared_data_dir,
    write_colmap_cameras,
)
from selfcal.datasets.loaders import ENV_VAR
from selfcal.errors import InputError
from selfcal.geometry import rotation_about, rotation_from_axis_angle

#: Sampson distance (px) below which the ground-truth matches of Merton fit the VGG cameras.
MERTON_SAMPSON_PX = 1.0
#: Reprojection (px) of the board corners through the UZH chessboard's K, pose and distortion
#: versus OpenCV's detected corners (SOURCE.txt: 0.18 px median for frame 1).
CHESSBOARD_REPROJECTION_PX = 1.0


def _sampson(F: np.ndarray, x1: np.ndarray, x2: np.ndarray) -> np.ndarray:
    h1 = np.column_stack([x1, np.ones(len(x1))])
    h2 = np.column_stack([x2, np.ones(len(x2))])
    l2 = h1 @ F.T
    l1 = h2 @ F
    num = np.einsum("ij,ij->i", h2, l2)
    return np.abs(num) / np.sqrt(l2[:, 0] ** 2 + l2[:, 1] ** 2 + l1[:, 0] ** 2 + l1[:, 1] ** 2)


# ------------------------------------------------------------------------------------ I/O
def test_decompose_projection_recovers_k_r_t(rng):
    K = np.array([[900.0, 2.0, 310.0], [0.0, 880.0, 250.0], [0.0, 0.0, 1.0]])
    R = rotation_about(rng.normal(size=3), 0.7)
    t = rng.normal(size=3)
    P = -3.7 * K @ np.column_stack([R, t])  # any scale and sign
    K2, R2, t2 = decompose_projection(P)
    np.testing.assert_allclose(K2, K, atol=1e-9)
    np.testing.assert_allclose(R2, R, atol=1e-12)
    np.testing.assert_allclose(t2, t, atol=1e-12)
    assert np.linalg.det(R2) == pytest.approx(1.0)


def test_decompose_projection_rejects_bad_input():
    with pytest.raises(InputError):
        decompose_projection(np.zeros((3, 4)))
    with pytest.raises(InputError):
        decompose_projection(np.eye(3))


def test_matches_round_trip(tmp_path, rng):
    x1 = rng.uniform(0, 640, (25, 2))
    x2 = rng.uniform(0, 640, (25, 2))
    path = save_matches(tmp_path / "m.txt", x1, x2)
    a, b = load_matches(path)
    np.testing.assert_allclose(a, x1, atol=1e-6)
    np.testing.assert_allclose(b, x2, atol=1e-6)


def test_load_matches_errors(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        load_matches(tmp_path / "missing.txt")
    bad = tmp_path / "bad.txt"
    bad.write_text("1 2 3\n4 5 6\n")
    with pytest.raises(InputError, match="4 numbers"):
        load_matches(bad)
    bad.write_text("1 2 x 4\n")
    with pytest.raises(InputError, match="numbers"):
        load_matches(bad)


def test_load_intrinsics_scales_k33(tmp_path):
    p = tmp_path / "K.txt"
    p.write_text("1000 0 320\n0 1000 240\n0 0 2\n")
    np.testing.assert_allclose(load_intrinsics(p)[2], [0, 0, 1])
    assert load_intrinsics(p)[0, 0] == 500


def test_write_colmap_cameras(tmp_path):
    K = np.array([[500.0, 0.0, 320.0], [0.0, 500.0, 240.0], [0.0, 0.0, 1.0]])
    text = write_colmap_cameras(tmp_path / "cameras.txt", K, (640, 480)).read_text()
    line = [ln for ln in text.splitlines() if not ln.startswith("#")][0].split()
    assert line[:4] == ["1", "SIMPLE_PINHOLE", "640", "480"]
    assert [float(v) for v in line[4:]] == [500.0, 320.0, 240.0]
    K[1, 1] = 510.0
    text = write_colmap_cameras(tmp_path / "c2.txt", K, (640, 480)).read_text()
    line = [ln for ln in text.splitlines() if not ln.startswith("#")][0].split()
    assert line[1] == "PINHOLE" and float(line[5]) == 510.0
    K[0, 1] = 3.0
    with pytest.raises(InputError, match="skew"):
        write_colmap_cameras(tmp_path / "c3.txt", K, (640, 480))


def test_scale_intrinsics_maps_pixel_centres():
    K = np.array([[1000.0, 0.0, 511.5], [0.0, 1000.0, 383.5], [0.0, 0.0, 1.0]])
    S = scale_intrinsics(K, 0.5)
    # the centre of a 1024x768 image is the centre of the 512x384 image
    assert S[0, 2] == pytest.approx(255.5) and S[1, 2] == pytest.approx(191.5)
    assert S[0, 0] == pytest.approx(500.0)


# ------------------------------------------------------------------------ bundled example
def test_bundled_example_is_shipped():
    paths = example_images()
    assert len(paths) == 3
    assert all(p.is_file() and p.stat().st_size < 150_000 for p in paths)
    gt = example_ground_truth()
    assert gt.K.shape == (3, 3, 3)
    assert gt.image_size == (512, 384)
    lo, hi = gt.focal_range
    assert 540 < lo <= gt.focal <= hi < 570  # the manifest's 1093-1132 px at half size
    assert "Visual Geometry Group" in gt.source
    data = json.loads((paths[0].parent / "ground_truth.json").read_text())
    assert data["scale"] == 0.5


def test_bundled_example_matches_the_shared_data(shared_data):
    m = load_merton(shared_data)
    np.testing.assert_allclose(example_ground_truth().K, scale_intrinsics(m.K, 0.5), atol=1e-3)


# ------------------------------------------------------------------------ shared data dir
def test_shared_data_dir_from_environment(tmp_path, monkeypatch):
    monkeypatch.setenv(ENV_VAR, str(tmp_path))
    assert shared_data_dir() == tmp_path
    monkeypatch.setenv(ENV_VAR, str(tmp_path / "nowhere"))
    assert shared_data_dir() is None
    with pytest.raises(InputError, match="not found"):
        load_merton()


def test_loaders_raise_input_error_on_missing_files(tmp_path):
    for loader in (load_merton, load_uzh_pair, load_temple_ring, load_motorcycle,
                   load_chessboard, load_sceaux):
        with pytest.raises(InputError):
            loader(tmp_path)
    (tmp_path / "oxford-merton-college-1").mkdir()
    with pytest.raises(InputError, match="no such file"):
        load_merton(tmp_path)


# ---------------------------------------------------------------------------- real loaders
def test_merton_intrinsics_within_manifest_ranges(shared_data):
    m = load_merton(shared_data)
    assert m.num_views == 3 and m.image_size == (1024, 768)
    fx, fy = m.K[:, 0, 0], m.K[:, 1, 1]
    cx, cy = m.K[:, 0, 2], m.K[:, 1, 2]
    assert np.all((fx > 1090) & (fx < 1135)) and np.all((fy > 1090) & (fy < 1115))
    assert np.all((cx > 430) & (cx < 450)) and np.all((cy > 350) & (cy < 366))
    np.testing.assert_allclose(m.K[:, 2], [[0, 0, 1]] * 3, atol=1e-12)
    assert np.all(np.abs(m.K[:, 0, 1]) < 1e-6 * fx)
    for R in m.R:
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-9)
    # the cameras reproduce the P matrices
    for P, K, R, t in zip(m.P, m.K, m.R, m.t):
        P2 = K @ np.column_stack([R, t])
        np.testing.assert_allclose(P2 / np.linalg.norm(P2), np.sign(np.linalg.det(P[:, :3]))
                                   * P / np.linalg.norm(P), atol=1e-9)


def test_merton_tracks_fit_the_cameras(shared_data):
    from selfcal.geometry import fundamental_from_projections

    m = load_merton(shared_data)
    assert m.tracks.shape == (717, 3) and m.points3d.shape == (717, 3)
    x, vis = m.track_points()
    assert x.shape == (717, 3, 2) and vis.sum() == (m.tracks >= 0).sum()
    for i, j in ((0, 1), (0, 2), (1, 2)):
        x1, x2 = m.matches(i, j)
        assert len(x1) > 100
        F = fundamental_from_projections(m.P[i], m.P[j])
        assert np.median(_sampson(F, x1, x2)) < MERTON_SAMPSON_PX
    # 3D points reproject onto the corners (manifest: median 0.12 px)
    X = np.column_stack([m.points3d, np.ones(len(m.points3d))])
    proj = X @ m.P[0].T
    proj = proj[:, :2] / proj[:, 2:]
    seen = vis[:, 0]
    assert np.median(np.linalg.norm(proj[seen] - x[seen, 0], axis=1)) < 0.5


def test_uzh_pair(shared_data):
    u = load_uzh_pair(shared_data)
    assert u.x1.shape == (84, 2) and u.x2.shape == (84, 2)
    assert u.image_size == (1536, 1024)
    assert u.K[0, 0] == pytest.approx(1379.74)
    assert np.all(u.x1 >= 0) and np.all(u.x1[:, 0] < 1536)


def test_temple_ring(shared_data):
    t = load_temple_ring(shared_data)
    assert len(t.images) == 16 and t.image_size == (640, 480)
    np.testing.assert_allclose(t.K[:, 0, 0], 1520.4)
    for R in t.R:
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-6)
    # the camera centres lie on one ring: coplanar
    C = t.centres
    s = np.linalg.svd(C - C.mean(axis=0), compute_uv=False)
    assert s[2] < 1e-2 * s[0]


def test_motorcycle_correspondences_are_rectified(shared_data):
    mc = load_motorcycle(shared_data)
    assert mc.image_size == (741, 500) and mc.disparity.shape == (500, 741)
    xl, xr = mc.correspondences(step=20)
    assert len(xl) > 500
    np.testing.assert_array_equal(xl[:, 1], xr[:, 1])  # same rows: R = I, sideways baseline
    assert np.all(xl[:, 0] - xr[:, 0] > 0)
    assert mc.K_right[0, 2] - mc.K_left[0, 2] == pytest.approx(31.086)
    few = mc.correspondences(step=10, max_points=50, rng=0)[0]
    assert len(few) == 50


def test_motorcycle_disparity_is_left_referenced(shared_data):
    """The manifest's convention x_right = x_left - d matches the images better than the
    opposite sign."""
    import cv2

    mc = load_motorcycle(shared_data)
    L = cv2.imread(str(mc.images[0]), cv2.IMREAD_GRAYSCALE).astype(float)
    R = cv2.imread(str(mc.images[1]), cv2.IMREAD_GRAYSCALE).astype(float)
    xl, xr = mc.correspondences(step=7)
    rows = xl[:, 1].astype(int)
    good = np.abs(L[rows, xl[:, 0].astype(int)] - R[rows, np.round(xr[:, 0]).astype(int)])
    flipped = np.round(xl[:, 0] + (xl[:, 0] - xr[:, 0])).astype(int)
    ok = flipped < L.shape[1]
    bad = np.abs(R[rows[ok], xl[ok, 0].astype(int)] - L[rows[ok], flipped[ok]])
    assert good.mean() < 0.75 * bad.mean()


def test_chessboard_poses_reproject_onto_detected_corners(shared_data):
    import cv2

    c = load_chessboard(shared_data)
    assert len(c.images) == 50 and c.rvecs.shape == (736, 3)
    assert c.image_size == (752, 480)
    img = cv2.imread(str(c.images[0]), cv2.IMREAD_GRAYSCALE)
    found, corners = cv2.findChessboardCorners(img, c.board_size)
    assert found
    corners = cv2.cornerSubPix(img, corners, (5, 5), (-1, -1),
                               (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 30, 0.01))
    proj = c.project(int(c.frames[0]))
    det = corners.reshape(-1, 2)
    # the detector may order the corners from either end
    d = min(np.median(np.linalg.norm(proj - det, axis=1)),
            np.median(np.linalg.norm(proj - det[::-1], axis=1)))
    assert d < CHESSBOARD_REPROJECTION_PX


def test_sceaux(shared_data):
    s = load_sceaux(shared_data)
    assert len(s.images) == 11 and s.image_size == (2832, 2128)
    assert s.focal == pytest.approx(2905.88)


# ------------------------------------------------------------- one table parser, writers
def test_parse_table_names_the_bad_line():
    from selfcal.datasets.io import parse_table

    np.testing.assert_array_equal(parse_table("# c\n1, 2 3  # x\n\n4 5 6\n"),
                                  [[1, 2, 3], [4, 5, 6]])
    for text, line, words in [("1 2 3\n4 5\n", 2, "expected 3 numbers like the lines"),
                              ("1 2 3\n\n4 x 6\n", 3, "expected numbers, got 'x'"),
                              ("1 2 3\n4 nan 6\n", 2, "expected finite numbers, got 'nan'"),
                              ("1 2 -inf\n", 1, "'-inf'")]:
        with pytest.raises(InputError, match=f"line {line}.*{re.escape(words)}"):
            parse_table(text, "t", "f.txt")
    with pytest.raises(InputError, match="line 1 of 'f.txt': expected 4 numbers, got 3"):
        parse_table("1 2 3\n", "t", "f.txt", columns=4)
    with pytest.raises(InputError, match="no numbers"):
        parse_table("# only a comment\n")


def test_load_matches_refuses_nan_and_inf_text(tmp_path):
    p = tmp_path / "m.txt"
    for bad in ("nan", "inf", "NaN", "-Infinity"):
        p.write_text(f"1 2 3 4\n5 6 {bad} 8\n")
        with pytest.raises(InputError, match="line 2.*finite"):
            load_matches(p)


def test_load_matches_refuses_a_binary_file(tmp_path):
    p = tmp_path / "m.txt"
    p.write_bytes(b"\xff\xfe\x00\x81 binary")
    with pytest.raises(InputError, match="not a text file"):
        load_matches(p)


def test_load_matrices_layouts(tmp_path):
    from selfcal.datasets import load_matrices

    F = np.arange(18.0).reshape(2, 3, 3)
    p = tmp_path / "F.txt"
    p.write_text("\n".join(" ".join(map(str, m.ravel())) for m in F))
    np.testing.assert_array_equal(load_matrices(p), F)
    p.write_text("\n".join(" ".join(map(str, row)) for row in F.reshape(6, 3)))
    np.testing.assert_array_equal(load_matrices(p), F)
    p.write_text("1 2 3\n4 5 6\n")
    with pytest.raises(InputError, match="2 lines of 3"):
        load_matrices(p)
    p.write_text("1 2 3 4\n")
    with pytest.raises(InputError, match="line 1.*expected 3 or 9 numbers"):
        load_matrices(p)


def test_save_matches_takes_opencv_layout(tmp_path, rng):
    x1 = rng.uniform(0, 640, (12, 1, 2))  # what cv2.goodFeaturesToTrack & co. return
    x2 = rng.uniform(0, 640, (12, 1, 2))
    a, b = load_matches(save_matches(tmp_path / "m.txt", x1, x2))
    np.testing.assert_allclose(a, x1[:, 0], atol=1e-6)
    np.testing.assert_allclose(b, x2[:, 0], atol=1e-6)


@pytest.mark.parametrize("K, words", [
    ([[500.0, 0, 320], [0, 500, 240], [0, 0, 0]], "K\\[2, 2\\] != 0"),
    ([[np.inf, 0, 320], [0, 500, 240], [0, 0, 1]], "finite"),
    ([[np.nan, 0, 320], [0, 500, 240], [0, 0, 1]], "finite"),
    ([[-500.0, 0, 320], [0, 500, 240], [0, 0, 1]], "positive focal"),
    ([[500.0, 0, 320], [0, 0, 240], [0, 0, 1]], "positive focal"),
    ([[500.0, 0, 320], [3, 500, 240], [0, 0, 1]], "upper-triangular"),
])
def test_camera_writers_refuse_an_invalid_k(tmp_path, K, words):
    from selfcal.datasets import write_opencv_camera

    for write in (write_colmap_cameras, write_opencv_camera):
        out = tmp_path / "camera"
        with pytest.raises(InputError, match=words):
            write(out, np.array(K), (640, 480))
        assert list(tmp_path.iterdir()) == []  # nothing written, no temporary file left


def test_camera_writers_refuse_a_bad_image_size(tmp_path):
    K = np.array([[500.0, 0, 320], [0, 500, 240], [0, 0, 1]])
    for size in [(0, 480), (640.5, 480), (np.nan, 480), (640,)]:
        with pytest.raises(InputError, match="image_size"):
            write_colmap_cameras(tmp_path / "c.txt", K, size)


def test_write_colmap_cameras_one_per_k_and_colmap_pixel_centres(tmp_path):
    from selfcal.datasets import colmap_camera_arguments

    Ks = np.array([[[f, 0, 320], [0, f, 240], [0, 0, 1]] for f in (500.0, 520.0)])
    text = write_colmap_cameras(tmp_path / "c.txt", Ks, (640, 480), camera_id=7,
                                pixel_centers=True).read_text()
    rows = [ln.split() for ln in text.splitlines() if not ln.startswith("#")]
    assert "# Number of cameras: 2" in text
    assert [r[:4] for r in rows] == [["7", "SIMPLE_PINHOLE", "640", "480"],
                                     ["8", "SIMPLE_PINHOLE", "640", "480"]]
    assert [float(v) for v in rows[1][4:]] == [520.0, 320.5, 240.5]
    assert colmap_camera_arguments(Ks[0]) == ("--ImageReader.camera_model SIMPLE_PINHOLE "
                                              "--ImageReader.camera_params 500,320.5,240.5")
    Ks[0, 1, 1] = 510.0
    assert colmap_camera_arguments(Ks[0], pixel_centers=False) == (
        "--ImageReader.camera_model PINHOLE --ImageReader.camera_params 500,510,320,240")


def test_write_opencv_camera_reads_back(tmp_path):
    cv2 = pytest.importorskip("cv2")
    from selfcal.datasets import write_opencv_camera

    K = np.array([[565.123456789, 0, 255.5], [0, 565.123456789, 191.5], [0, 0, 1]])
    Ks = [K, K * [[1.1], [1.1], [1]]]
    path = write_opencv_camera(tmp_path / "camera.yml", 2 * K, (512, 384), per_image=Ks)
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    try:
        np.testing.assert_array_equal(fs.getNode("camera_matrix").mat(), K)  # K22 = 1
        np.testing.assert_array_equal(fs.getNode("distortion_coefficients").mat(),
                                      np.zeros((1, 5)))
        assert fs.getNode("image_width").real() == 512
        assert fs.getNode("image_height").real() == 384
        np.testing.assert_allclose(fs.getNode("camera_matrices").mat(), np.vstack(Ks))
    finally:
        fs.release()


def test_atomic_output_keeps_the_old_file_when_writing_fails(tmp_path):
    from selfcal.datasets import atomic_output, write_text_atomic

    target = write_text_atomic(tmp_path / "out.txt", "old\n")
    with pytest.raises(RuntimeError), atomic_output(target) as tmp:
        tmp.write_text("half of the new")
        raise RuntimeError("interrupted")
    assert target.read_text() == "old\n"
    assert [p.name for p in tmp_path.iterdir()] == ["out.txt"]
    target.chmod(0o640)
    write_text_atomic(target, "new\n")  # the replaced file keeps its permissions
    assert target.read_text() == "new\n" and (target.stat().st_mode & 0o777) == 0o640


def test_check_output_path(tmp_path):
    from selfcal.datasets import check_output_path

    assert check_output_path(tmp_path / "x.txt", "--out") == tmp_path / "x.txt"
    with pytest.raises(InputError, match="--out: no such folder"):
        check_output_path(tmp_path / "missing" / "x.txt", "--out")
    with pytest.raises(InputError, match="--out: .* is a folder"):
        check_output_path(tmp_path, "--out")


# ------------------------------------------------------------ malformed data-set files
@pytest.fixture
def merton_copy(shared_data, tmp_path):
    """A writable copy of the Merton folder (images linked, text files copied)."""
    import shutil

    src = shared_data / "oxford-merton-college-1"
    dst = tmp_path / "oxford-merton-college-1"
    shutil.copytree(src, dst, symlinks=True, ignore=shutil.ignore_patterns("images"))
    (dst / "images").symlink_to(src / "images")
    return dst


@pytest.mark.parametrize("index, words", [("-5", "out of range"), ("99999", "out of range"),
                                          ("x", "corner index or '\\*'"),
                                          ("1.5", "corner index")])
def test_merton_rejects_bad_track_indices(merton_copy, index, words):
    tracks = merton_copy / "2D" / "nview-corners"
    lines = tracks.read_text().splitlines()
    lines[4] = f"{index} * 0"
    tracks.write_text("\n".join(lines) + "\n")
    with pytest.raises(InputError, match=f"line 5 .*{words}"):
        load_merton(merton_copy.parent)


@pytest.mark.parametrize("name, content", [
    ("2D/nview-corners", b"\xff\xfe\x00binary"),
    ("2D/001.corners", b"1 2\n3\n"),
    ("2D/002.P", b"1 2 3 4\n5 6 7 8\n"),
    ("3D/p3d", b"1 2 3\n"),
])
def test_merton_malformed_files_are_input_errors(merton_copy, name, content):
    (merton_copy / name).write_bytes(content)
    with pytest.raises(InputError):
        load_merton(merton_copy.parent)


@pytest.mark.parametrize("content", [b"", b"PK\x03\x04 truncated", b"not an npz at all"])
def test_motorcycle_malformed_disparity_is_an_input_error(shared_data, tmp_path, content):
    src = shared_data / "skimage-middlebury2014-motorcycle"
    dst = tmp_path / src.name
    dst.mkdir()
    for p in src.iterdir():
        (dst / p.name).symlink_to(p)
    (dst / "motorcycle_disp.npz").unlink()
    (dst / "motorcycle_disp.npz").write_bytes(content)
    with pytest.raises(InputError, match="motorcycle disparity"):
        load_motorcycle(tmp_path)
    np.savez(dst / "other.npz", other=np.zeros(3))  # an npz without arr_0: KeyError inside
    (dst / "motorcycle_disp.npz").unlink()
    (dst / "other.npz").rename(dst / "motorcycle_disp.npz")
    with pytest.raises(InputError, match="motorcycle disparity"):
        load_motorcycle(tmp_path)


def test_temple_malformed_parameters_are_input_errors(shared_data, tmp_path):
    src = shared_data / "middlebury-templeSparseRing"
    dst = tmp_path / src.name
    dst.mkdir()
    for p in src.iterdir():
        (dst / p.name).symlink_to(p)
    par = dst / "templeSR_par.txt"
    text = (src / "templeSR_par.txt").read_text().splitlines()
    for bad in ["", "x\n", "\n".join(text[:3]), "\n".join([text[0], text[1] + " 7"] + text[2:]),
                "\n".join([text[0], text[1].replace(text[1].split()[3], "nan")] + text[2:])]:
        par.unlink()
        par.write_text(bad)
        with pytest.raises(InputError, match="temple parameters"):
            load_temple_ring(tmp_path)
    par.unlink()
    par.write_bytes(b"\xff\xfe\x00")
    with pytest.raises(InputError, match="not a text file"):
        load_temple_ring(tmp_path)


def test_decompose_projection_at_any_scale_and_singular_cameras():
    """Regression: LinAlgError / an overflow RuntimeWarning at scales 1e300, 1e-300."""
    import warnings

    K = np.array([[800.0, 0.0, 320.0], [0.0, 780.0, 240.0], [0.0, 0.0, 1.0]])
    R = rotation_from_axis_angle([0.1, -0.2, 0.3])
    P = K @ np.column_stack([R, [1.0, 2.0, 3.0]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for s in (1e300, 1e-300, -2.0):
            K2, R2, t2 = decompose_projection(P * s)
            np.testing.assert_allclose(K2, K, rtol=1e-9, atol=1e-9)
            np.testing.assert_allclose(R2, R, atol=1e-12)
            np.testing.assert_allclose(t2, [1.0, 2.0, 3.0], rtol=1e-9)
    for bad in (np.zeros((3, 4)), np.array([[1.0, 0, 0, 0], [0, 1, 0, 0], [0, 0, 0, 1]])):
        with pytest.raises(InputError, match="finite camera"):
            decompose_projection(bad)
