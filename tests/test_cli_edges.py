"""What a new user hits at the edges of the ``selfcal`` command, through the real entry point
(``python -m selfcal`` in a subprocess): outputs, inputs, interrupts, missing extras."""

from __future__ import annotations

import json
import os
import re
import signal
import stat
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

import selfcal
from selfcal import Status

SRC = str(Path(selfcal.__file__).resolve().parents[1])
TIMEOUT = 300

# Blocks an import as if the package were not installed (sys.modules[name] = None makes
# ``import name`` raise ImportError), then runs ``python -m selfcal``.
BLOCKED_MAIN = textwrap.dedent("""
    import runpy, sys
    for name in sys.argv[1].split(","):
        sys.modules[name] = None
    sys.argv = ["selfcal"] + sys.argv[2:]
    runpy.run_module("selfcal", run_name="__main__")
""")


def env() -> dict[str, str]:
    e = dict(os.environ)
    e["PYTHONPATH"] = SRC + os.pathsep + e.get("PYTHONPATH", "")
    e.setdefault("OMP_NUM_THREADS", "1")
    e.setdefault("OPENBLAS_NUM_THREADS", "1")
    return e


def selfcal_cli(*args: str, cwd: Path | None = None, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "selfcal", *args], capture_output=True,
                          text=True, timeout=TIMEOUT, env=env(), cwd=cwd, **kw)


def blocked_cli(blocked: str, *args: str, cwd: Path | None = None
                ) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", BLOCKED_MAIN, blocked, *args],
                          capture_output=True, text=True, timeout=TIMEOUT, env=env(), cwd=cwd)


def one_error_line(r: subprocess.CompletedProcess) -> str:
    """The stderr of a refused command: exactly one line, no traceback."""
    assert "Traceback" not in r.stderr, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    return lines[0]


@pytest.fixture
def noise_folder(tmp_path: Path, rng: np.random.Generator) -> Path:
    """Two images of noise: nothing matches, calibration fails in well under a second."""
    cv2 = pytest.importorskip("cv2")
    d = tmp_path / "noise"
    d.mkdir()
    for name in ("n10.png", "n2.png"):
        cv2.imwrite(str(d / name), rng.integers(0, 255, (96, 128), dtype=np.uint8))
    return d


def plain_file_mode(folder: Path) -> int:
    probe = folder / "probe"
    probe.write_text("x")
    return stat.S_IMODE(probe.stat().st_mode)


# ---------------------------------------------------------------------------- packaging
def test_python_dash_m_selfcal():
    r = selfcal_cli("--version")
    assert r.returncode == 0 and r.stdout.strip() == f"selfcal {selfcal.__version__}"


@pytest.mark.parametrize("command", ["calibrate", "focal", "kruppa", "rotating", "demo"])
def test_help_has_no_rest_markup(command):
    r = selfcal_cli(command, "--help")
    assert r.returncode == 0
    assert "``" not in r.stdout and not re.search(r":[a-z]+:`", r.stdout), r.stdout


def test_without_opencv_calibrate_is_one_line_exit_2(noise_folder):
    r = blocked_cli("cv2", "calibrate", str(noise_folder))
    assert r.returncode == 2
    line = one_error_line(r)
    assert line.startswith("selfcal calibrate: error:") and 'pip install "selfcal[images]"' \
        in line
    assert r.stdout == ""


def test_plot_without_matplotlib_is_refused_before_any_work(noise_folder, tmp_path):
    r = blocked_cli("matplotlib", "calibrate", str(noise_folder), "--plot",
                    str(tmp_path / "p.png"))
    assert r.returncode == 2
    assert 'pip install "selfcal[plot]"' in one_error_line(r)
    assert r.stdout == ""  # no summary: nothing ran
    assert not (tmp_path / "p.png").exists()


# ------------------------------------------------------------------------------ outputs
@pytest.mark.parametrize("flag", ["--colmap", "--opencv", "--plot", "--json"])
def test_unwritable_output_is_refused_before_any_work(flag, tmp_path, noise_folder):
    r = selfcal_cli("calibrate", str(noise_folder), flag, str(tmp_path / "missing" / "x"))
    assert r.returncode == 2
    line = one_error_line(r)
    assert flag in line and "no such folder" in line
    assert r.stdout == ""
    r = selfcal_cli("calibrate", str(noise_folder), flag, str(tmp_path))  # a folder
    assert r.returncode == 2 and "is a folder" in one_error_line(r)


def test_two_outputs_naming_one_file_are_refused(tmp_path, noise_folder):
    out = str(tmp_path / "same")
    r = selfcal_cli("calibrate", str(noise_folder), "--colmap", out, "--opencv", out)
    assert r.returncode == 2 and "--opencv" in one_error_line(r)


def test_example_writes_every_output_that_opencv_and_colmap_read(tmp_path):
    cv2 = pytest.importorskip("cv2")
    pytest.importorskip("matplotlib")
    files = {"--json": tmp_path / "r.json", "--colmap": tmp_path / "cameras.txt",
             "--opencv": tmp_path / "camera.yml", "--plot": tmp_path / "pairs.png"}
    r = selfcal_cli("calibrate", *[str(v) for kv in files.items() for v in kv])
    assert r.returncode == 0, r.stderr
    assert r.stderr == ""  # stderr is not a terminal: no progress bar
    result = json.loads(files["--json"].read_text())
    K = np.array(result["K"])
    fs = cv2.FileStorage(str(files["--opencv"]), cv2.FILE_STORAGE_READ)
    np.testing.assert_allclose(fs.getNode("camera_matrix").mat(), K, rtol=1e-12)
    dist = result["distortion"]  # (k1[, k2]) on the normalized radius, OpenCV's k1, k2
    assert result["camera_model"] in ("SIMPLE_PINHOLE", "SIMPLE_RADIAL", "RADIAL")
    assert len(dist) == {"SIMPLE_PINHOLE": 0, "SIMPLE_RADIAL": 1, "RADIAL": 2}[
        result["camera_model"]]
    np.testing.assert_allclose(fs.getNode("distortion_coefficients").mat(),
                               [list(dist) + [0.0] * (5 - len(dist))], rtol=1e-12)
    assert (fs.getNode("image_width").real(), fs.getNode("image_height").real()) == (512, 384)
    fs.release()
    # COLMAP: the centre of the top-left pixel is (0.5, 0.5), selfcal's is (0, 0)
    f, cx, cy = K[0, 0], K[0, 2] + 0.5, K[1, 2] + 0.5
    line = files["--colmap"].read_text().splitlines()[-1].split()
    assert line[:4] == ["1", result["camera_model"], "512", "384"]
    np.testing.assert_allclose([float(v) for v in line[4:]], [f, cx, cy, *dist], atol=1e-6)
    m = re.search(r"--ImageReader\.camera_model " + result["camera_model"] +
                  r" --ImageReader\.camera_params (\S+)$", r.stdout, re.M)
    assert m, r.stdout
    np.testing.assert_allclose([float(v) for v in m.group(1).split(",")], [f, cx, cy, *dist],
                               rtol=1e-5, atol=1e-6)
    assert files["--plot"].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    mode = plain_file_mode(tmp_path)  # written like any file, not with a temp file's 0600
    assert all(stat.S_IMODE(p.stat().st_mode) == mode for p in files.values())
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        [p.name for p in files.values()] + ["probe"])  # no temporary file left


def test_closed_stdout_exits_quietly_and_still_writes_the_files(tmp_path):
    colmap, opencv = tmp_path / "cameras.txt", tmp_path / "camera.yml"
    p = subprocess.Popen([sys.executable, "-m", "selfcal", "calibrate", "--colmap",
                          str(colmap), "--opencv", str(opencv)], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, env=env())
    p.stdout.close()  # the reader is gone before the first line: `| head -0`
    _, err = p.communicate(timeout=TIMEOUT)
    assert p.returncode == 128 + signal.SIGPIPE
    assert err == b""  # neither "Broken pipe" nor a traceback
    assert colmap.read_text().splitlines()[-1].split()[2:4] == ["512", "384"]
    assert "camera_matrix" in opencv.read_text()


def test_varying_focal_colmap_writes_every_camera(tmp_path):
    colmap = tmp_path / "cameras.txt"
    r = selfcal_cli("calibrate", "--varying-focal", "--colmap", str(colmap), "--json",
                    str(tmp_path / "r.json"))
    assert r.returncode == 0, r.stderr
    focals = json.loads((tmp_path / "r.json").read_text())["f_per_image"]
    rows = [ln.split() for ln in colmap.read_text().splitlines() if not ln.startswith("#")]
    assert [row[0] for row in rows] == ["1", "2", "3"]
    np.testing.assert_allclose([float(row[4]) for row in rows], focals, atol=1e-6)
    assert "--ImageReader.camera_params" not in r.stdout  # no single camera to pass


def test_failed_calibration_removes_the_old_camera_files(tmp_path, noise_folder):
    colmap, opencv = tmp_path / "cameras.txt", tmp_path / "camera.yml"
    colmap.write_text("1 SIMPLE_PINHOLE 128 96 100 64 48\n")
    opencv.write_text("%YAML:1.0\n")
    r = selfcal_cli("calibrate", str(noise_folder), "--colmap", str(colmap), "--opencv",
                    str(opencv))
    assert r.returncode == 3
    assert not colmap.exists() and not opencv.exists()
    assert f"--colmap: calibration failed, removed the old {str(colmap)!r}" in r.stderr
    assert "--opencv: calibration failed, removed the old" in r.stderr
    r = selfcal_cli("calibrate", str(noise_folder), "--colmap", str(colmap))
    assert r.returncode == 3 and "not written" in r.stderr and not colmap.exists()


def test_ctrl_c_exits_130_with_one_line(noise_folder):
    code = textwrap.dedent("""
        import os, runpy, signal, sys, time
        import selfcal.pipeline

        def interrupted(*args, **kwargs):  # the user presses Ctrl-C mid-calibration
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(60)

        selfcal.pipeline.calibrate_images = interrupted
        sys.argv = ["selfcal"] + sys.argv[1:]
        runpy.run_module("selfcal", run_name="__main__")
    """)
    r = subprocess.run([sys.executable, "-c", code, "calibrate", str(noise_folder)],
                       capture_output=True, text=True, timeout=TIMEOUT, env=env())
    assert r.returncode == 130
    assert one_error_line(r) == "selfcal calibrate: interrupted"


def test_progress_bar_only_on_a_terminal(noise_folder):
    pytest.importorskip("tqdm")
    import fcntl
    import pty
    import struct
    import termios

    def stderr_on_a_tty(*args: str) -> str:
        master, slave = pty.openpty()
        # a terminal of 24 x 100 characters (a new pty has 0 columns: tqdm draws nothing)
        fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))
        try:
            subprocess.run([sys.executable, "-m", "selfcal", "calibrate", str(noise_folder),
                            *args], stdout=subprocess.DEVNULL, stderr=slave, env=env(),
                           timeout=TIMEOUT)
            os.close(slave)
            out = b""
            while True:
                try:
                    chunk = os.read(master, 65536)
                except OSError:  # EIO: the other side is closed
                    break
                if not chunk:
                    break
                out += chunk
        finally:
            os.close(master)
        return out.decode(errors="replace")

    assert "features" in stderr_on_a_tty()
    assert "features" not in stderr_on_a_tty("--quiet")
    assert "features" not in stderr_on_a_tty("--json", "-")
    r = selfcal_cli("calibrate", str(noise_folder))  # a pipe, not a terminal
    assert "features" not in r.stderr


# ------------------------------------------------------------------------------- inputs
def test_a_folder_is_its_images_in_natural_order(noise_folder):
    r = selfcal_cli("calibrate", str(noise_folder), "--json", "-")
    assert r.returncode == 3  # noise: nothing matches, but both images were read
    out = json.loads(r.stdout)
    assert [Path(p).name for p in out["images"]] == ["n2.png", "n10.png"]


def test_a_folder_and_one_of_its_images(noise_folder):
    # the same file twice is taken once
    r = selfcal_cli("calibrate", str(noise_folder), str(noise_folder / "n2.png"), "--json",
                    "-")
    assert r.returncode == 3 and len(json.loads(r.stdout)["images"]) == 2
    # a name relative to the folder, not to the working directory: say what was meant
    r = selfcal_cli("calibrate", noise_folder.name, "n2.png", cwd=noise_folder.parent)
    assert r.returncode == 2
    line = one_error_line(r)
    assert "no such file or folder 'n2.png'" in line
    assert f"did you mean {str(Path(noise_folder.name) / 'n2.png')!r}" in line


def test_an_empty_folder_is_bad_input(tmp_path):
    (tmp_path / "empty").mkdir()
    r = selfcal_cli("calibrate", str(tmp_path / "empty"))
    assert r.returncode == 2 and "no image files" in one_error_line(r)


def test_prior_focal_exif_without_exif_warns(noise_folder):
    r = selfcal_cli("calibrate", str(noise_folder), "--prior-focal", "exif")
    assert r.returncode == 3
    assert ("selfcal calibrate: warning: --prior-focal exif: no EXIF focal length was found"
            in r.stderr)


def test_a_bad_matches_line_is_named(tmp_path):
    m = tmp_path / "m.txt"
    m.write_text("# x1 y1 x2 y2\n1 2 3 4\n5 6 7\n")
    r = selfcal_cli("focal", "--matches", str(m))
    assert r.returncode == 2
    line = one_error_line(r)
    assert "--matches: line 3" in line and "expected 4 numbers, got 3" in line
    m.write_text("1 2 3 4\nnan 6 7 8\n")
    r = selfcal_cli("focal", "--matches", str(m))
    assert r.returncode == 2 and "line 2" in one_error_line(r) and "'nan'" in r.stderr


@pytest.mark.parametrize("argv", [
    ["focal", "--fundamental", "F.txt", "--principal-point1=--"],
    ["focal", "--fundamental", "F.txt", "--principal-point1", "nan,1"],
    ["demo", "--points", "-3"],
    ["demo", "--outliers", "1.5"],
    ["demo", "--noise", "-1"],
])
def test_former_tracebacks_are_exit_2_lines(argv, tmp_path):
    (tmp_path / "F.txt").write_text("0 0 0\n0 0 -1\n0 1 0\n")
    r = selfcal_cli(*argv, cwd=tmp_path)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert r.stderr.strip().splitlines()[-1].startswith(f"selfcal {argv[0]}: error:")


def test_demo_ends_with_the_focal_length():
    r = selfcal_cli("demo", "--seed", "3")
    assert r.returncode == 0, r.stderr
    m = re.fullmatch(r"focal length: (\S+) \+- (\S+) px", r.stdout.strip().splitlines()[-1])
    assert m, r.stdout
    f, s = float(m.group(1)), float(m.group(2))
    assert 0 < s < 0.1 * f and abs(f - 1000.0) < 4 * s  # the truth is 1000 px


# ------------------------------------------------- the library pieces behind the command
def test_natural_order_of_a_folder(tmp_path):
    from selfcal.pipeline.inputs import folder_images, natural_key

    for name in ("img10.JPG", "img2.jpg", "img1.png", ".hidden.jpg", "notes.txt", "IMG3.tif"):
        (tmp_path / name).write_bytes(b"")
    (tmp_path / "sub.jpg").mkdir()
    assert [p.name for p in folder_images(tmp_path)] == ["img1.png", "img2.jpg", "IMG3.tif",
                                                         "img10.JPG"]
    assert sorted(["a10b2", "a9b10", "a10b10"], key=natural_key) == ["a9b10", "a10b2",
                                                                     "a10b10"]


def test_image_calibration_exports(tmp_path):
    from selfcal.pipeline import ImageCalibration

    K = np.array([[565.0, 0.0, 255.5], [0.0, 565.0, 191.5], [0.0, 0.0, 1.0]])
    ok = ImageCalibration(Status.OK, K, 565.0, 10.0, (255.5, 191.5), "ok",
                          image_size=(512, 384))
    assert ok.colmap_arguments() == ("--ImageReader.camera_model SIMPLE_PINHOLE "
                                     "--ImageReader.camera_params 565,256,192")
    row = ok.write_colmap(tmp_path / "c.txt").read_text().splitlines()[-1]
    assert row == "1 SIMPLE_PINHOLE 512 384 565.000000 256.000000 192.000000"
    Ks = (K, K * [[1.1], [1.1], [1.0]])
    zoom = ImageCalibration(Status.OK, K, 565.0, 10.0, (255.5, 191.5), "ok",
                            image_size=(512, 384), Ks=Ks)
    assert zoom.colmap_arguments() is None  # one camera per image: no single camera
    rows = zoom.write_colmap(tmp_path / "z.txt").read_text().splitlines()[-2:]
    assert [r.split()[:5] for r in rows] == [["1", "SIMPLE_PINHOLE", "512", "384", "565.000000"],
                                            ["2", "SIMPLE_PINHOLE", "512", "384", "621.500000"]]
    failed = ImageCalibration(Status.DEGENERATE, None, None, None, (255.5, 191.5), "no",
                              image_size=(512, 384))
    assert failed.colmap_arguments() is None
    for write in (failed.write_colmap, failed.write_opencv):
        with pytest.raises(selfcal.InputError, match="calibration failed"):
            write(tmp_path / "f.txt")
    assert not (tmp_path / "f.txt").exists()


def test_help_text_without_rest_markup():
    from selfcal.cli._common import plain_text

    assert plain_text("see :func:`~selfcal.pipeline.calibrate_images`, :mod:`selfcal.focal`, "
                      ":func:`the solver <selfcal.focal.newsam>` and ``x1 y1``") == (
        "see calibrate_images, selfcal.focal, the solver and x1 y1")
