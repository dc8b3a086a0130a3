"""``selfcal focal``: files in, status/estimates/diagnostics out, exit codes per DESIGN.md."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from selfcal.cli.main import main
from selfcal.geometry import intrinsics
from selfcal.simulation import add_noise, add_outliers, general_motion, verging_stereo_head

# Tolerances in one place.
EXACT_REL = 1e-6  # the matrix goes through a text file (repr floats: exact to ~1e-16)
NOISY_REL = 0.10  # robust F from 0.3 px noise and 20 % outliers
PP = (319.5, 239.5)  # the centre of a 640x480 image, selfcal.geometry.image_center


def write_matrix(path: Path, F: np.ndarray) -> str:
    path.write_text("\n".join(" ".join(repr(float(v)) for v in row) for row in
                              np.atleast_3d(F).reshape(-1, 3)) + "\n")
    return str(path)


def good_scene(rng: np.random.Generator):
    K1, K2 = intrinsics(700.0, PP), intrinsics(950.0, PP)
    while True:  # a configuration comfortably away from class (i)
        scene = general_motion(rng, K1=K1, K2=K2, jitter_deg=25.0, num_points=200)
        from selfcal.focal import focal_lengths_from_fundamental

        r = focal_lengths_from_fundamental(scene.fundamental(0, 1), PP, PP)
        if r and r.diagnostics["class_i"] > 0.1:
            return scene


def run_json(capsys, argv: list[str]) -> tuple[int, dict]:
    code = main(argv + ["--json"])
    return code, json.loads(capsys.readouterr().out)


def test_fundamental_two_focal_json(tmp_path, capsys, rng):
    scene = good_scene(rng)
    path = write_matrix(tmp_path / "F.txt", scene.fundamental(0, 1))
    code, out = run_json(capsys, ["focal", "--fundamental", path,
                                  "--principal-point1", "319.5,239.5",
                                  "--principal-point2", "319.5,239.5"])
    assert code == 0 and out["status"] == "OK"
    assert abs(out["f1"] / 700.0 - 1) < EXACT_REL and abs(out["f2"] / 950.0 - 1) < EXACT_REL
    assert out["method"] == "newsam"
    assert "class_i" in out["diagnostics"]["scores"]
    assert out["principal_points"]["source"] == "given"


def test_fundamental_human_summary(tmp_path, capsys, rng):
    path = write_matrix(tmp_path / "F.txt", good_scene(rng).fundamental(0, 1))
    assert main(["focal", "--fundamental", path, "--image-size", "640,480",
                 "--method", "bougnoux"]) == 0
    out = capsys.readouterr().out
    assert "status: OK" in out and "f1 = 700" in out and "camera of x1" in out


    # the simulated head has its principal point at (w/2, h/2) = (320, 240)
def test_shared_on_a_verging_head(tmp_path, capsys):
    F = verging_stereo_head((5.0, 12.0), 0, focal=800.0).fundamental(0, 1)
    path = write_matrix(tmp_path / "F.txt", F)
    code, out = run_json(capsys, ["focal", "--fundamental", path, "--principal-point1", "320,240"])
    assert code == 3 and out["status"] == "DEGENERATE"  # two focal lengths: class (i)
    assert out["diagnostics"]["configuration"] == "coplanar optical axes"
    assert out["f1"] is None
    for method in ("newsam", "sturm"):
        code, out = run_json(capsys, ["focal", "--fundamental", path,
                                      "--principal-point1", "320,240",
                                      "--shared-focal", "--method", method])
        assert code == 0 and abs(out["f"] / 800.0 - 1) < EXACT_REL
        assert out["f1"] == out["f2"] == out["f"]


def test_several_matrices_give_a_batch(tmp_path, capsys, rng):
    F = np.stack([good_scene(rng).fundamental(0, 1), np.zeros((3, 3))])
    path = write_matrix(tmp_path / "F.txt", F)
    code, out = run_json(capsys, ["focal", "--fundamental", path,
                                  "--principal-point1", "319.5,239.5"])
    assert code == 3  # one of them failed
    assert out["status"] == ["OK", "DEGENERATE"]
    assert out["f1"][1] is None and abs(out["f1"][0] / 700.0 - 1) < EXACT_REL
    assert main(["focal", "--fundamental", path, "--principal-point1", "319.5,239.5"]) == 3
    assert "[1] DEGENERATE" in capsys.readouterr().out


def test_matches_are_estimated_robustly(tmp_path, capsys, rng):
    scene = good_scene(rng)
    x1 = add_noise(scene.project(0), 0.3, rng)
    x2 = add_noise(scene.project(1), 0.3, rng)
    x1, x2, _ = add_outliers(x1, x2, 0.2, scene.image_size, rng)
    path = tmp_path / "m.txt"
    np.savetxt(path, np.c_[x1, x2])
    code, out = run_json(capsys, ["focal", "--matches", str(path),
                                  "--principal-point1", "319.5,239.5",
                                  "--estimator", "lo-ransac", "--seed", "3"])
    assert out["fundamental"]["status"] == "OK"
    assert out["fundamental"]["num_inliers"] >= 140
    assert code == 0 and out["status"] == "OK"
    assert abs(out["f1"] / 700.0 - 1) < NOISY_REL and abs(out["f2"] / 950.0 - 1) < NOISY_REL


def test_matches_without_principal_points_use_a_documented_guess(tmp_path, capsys, rng):
    scene = good_scene(rng)
    path = tmp_path / "m.txt"
    np.savetxt(path, np.c_[scene.project(0), scene.project(1)])
    code, out = run_json(capsys, ["focal", "--matches", str(path), "--estimator", "8pt",
                                  "--shared-focal"])
    assert "bounding-box" in out["principal_points"]["source"]
    assert out["status"] in ("OK", "IMAGINARY_FOCAL", "DEGENERATE") and code in (0, 3)


def test_pure_rotation_matches_are_reported_degenerate(tmp_path, capsys, rng):
    from selfcal.simulation import pure_rotation

    scene = pure_rotation(("Y",), 15.0, rng, num_points=100)
    path = tmp_path / "m.txt"
    np.savetxt(path, np.c_[add_noise(scene.project(0), 0.5, rng),
                           add_noise(scene.project(1), 0.5, rng)])
    code, out = run_json(capsys, ["focal", "--matches", str(path),
                                  "--principal-point1", "319.5,239.5",
                                  "--estimator", "lo-ransac"])
    assert code == 3 and out["status"] != "OK"
    assert out["f1"] is None and out["f2"] is None
    assert out["diagnostics"]["message"]


@pytest.mark.parametrize("argv", [
    ["focal"],  # neither --fundamental nor --matches
    ["focal", "--fundamental", "missing.txt", "--principal-point1", "0,0"],
    ["focal", "--fundamental", "F.txt"],  # no principal point
    ["focal", "--fundamental", "F.txt", "--principal-point1", "1;2"],
    ["focal", "--fundamental", "F.txt", "--principal-point1", "0,0", "--method", "sturm"],
    ["focal", "--fundamental", "F.txt", "--principal-point1", "0,0", "--shared-focal",
     "--method", "bougnoux"],
    ["focal", "--fundamental", "bad.txt", "--principal-point1", "0,0"],
])
def test_bad_input_exits_2(argv, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    write_matrix(tmp_path / "F.txt", np.eye(3)[[1, 0, 2]] * [1, -1, 0])
    (tmp_path / "bad.txt").write_text("1 2 3 4\n")
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse errors
        code = exc.code
    assert code == 2


def test_shared_focal_with_two_principal_points(tmp_path, capsys, rng):
    pp1, pp2 = (300.0, 250.0), (340.0, 230.0)
    K1, K2 = intrinsics(800.0, pp1), intrinsics(800.0, pp2)
    scene = general_motion(rng, K1=K1, K2=K2, jitter_deg=25.0, num_points=50)
    path = write_matrix(tmp_path / "F.txt", scene.fundamental(0, 1))
    code, out = run_json(capsys, ["focal", "--fundamental", path, "--shared-focal",
                                  "--principal-point1", "300,250",
                                  "--principal-point2", "340,230"])
    assert code == 0 and abs(out["f"] / 800.0 - 1) < EXACT_REL
    assert out["principal_points"] == {"principal_point1": [300.0, 250.0],
                                       "principal_point2": [340.0, 230.0], "source": "given"}
