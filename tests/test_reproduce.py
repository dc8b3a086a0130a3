"""Every reproduction runs (with very few trials) and keeps its output format; the frames,
cameras and pairings are what they say."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from selfcal import calibrate_kruppa
from selfcal.cli.main import main
from selfcal.errors import InputError
from selfcal.focal import DEGENERACY_THRESHOLD
from selfcal.geometry import axis_angle_from_rotation, image_transform, intrinsics_error
from selfcal.reproduce import (
    EXPERIMENTS,
    ExperimentResult,
    Options,
    Progress,
    Series,
    run_experiment,
    trial_rng,
    write_plot,
)
from selfcal.reproduce.ma import kruppa_cal
from selfcal.reproduce.protocol import make_trial, solver_frame
from selfcal.simulation import MA_INTRINSICS, ma_protocol

FEW_TRIALS = 2
EXACT_PERCENT = 1e-6  # K error at zero noise, in percent
TABLES = ("ma-table1", "ma-eq15", "ma-fig1", "newsam-mu-roots", "newsam-mu-roots-noisy")
FIGURES = sorted(n for n in EXPERIMENTS if n not in TABLES)
OFF_CENTRE = "300,290,280,230"
SRC = str(Path(__file__).resolve().parents[1] / "src")


def test_list_names_every_experiment(capsys):
    assert main(["reproduce", "--list"]) == 0
    out = capsys.readouterr().out
    for name in EXPERIMENTS:
        assert name in out


@pytest.mark.parametrize("name", FIGURES)
def test_figure_experiment_json_and_files(name, tmp_path, capsys):
    assert main(["reproduce", name, "--trials", str(FEW_TRIALS), "--json",
                 "--out", str(tmp_path)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["experiment"] == name
    assert len(out["x"]) == len(out["mean_error"]) == len(out["median_error"]) > 2
    assert isinstance(out["x_label"], str) and out["x_label"]
    assert out["frame"] == "pixels" and out["pairing"] == "reference"
    assert (tmp_path / f"{name}.csv").is_file()
    assert (tmp_path / f"{name}.png").stat().st_size > 1000


@pytest.mark.parametrize("name", TABLES)
def test_table_experiment_runs(name, capsys):
    assert main(["reproduce", name, "--trials", str(FEW_TRIALS), "--json", "-"]) == 0
    rows = json.loads(capsys.readouterr().out)["rows"]
    assert rows and all(isinstance(r, dict) for r in rows)


@pytest.mark.parametrize("frame", ["pixels", "preconditioned"])
@pytest.mark.parametrize("name", ["ma-fig3", "ma-fig5", "ma-fig7", "ma-fig8"])
def test_noise_free_point_is_exact_in_both_frames(name, frame):
    res = run_experiment(name, trials=FEW_TRIALS, frame=frame, refine=False)
    assert res.x[0] == 0.0
    assert res.series[0].failures[0] == 0
    assert res.series[0].mean_error[0] < EXACT_PERCENT


@pytest.mark.parametrize("pairing", ["reference", "consecutive"])
def test_noise_free_is_exact_for_any_camera_and_pairing(pairing):
    res = run_experiment("ma-fig5", trials=FEW_TRIALS, intrinsics=OFF_CENTRE,
                         pairing=pairing, refine=False)
    assert res.extra["intrinsics"] == [300.0, 290.0, 280.0, 230.0]
    assert res.series[0].failures[0] == 0
    assert res.series[0].mean_error[0] < EXACT_PERCENT


def test_reference_trials_are_ma_protocol_trials():
    opts = Options()
    for code, ratio in (("XX-YY-ZZ", 1.0), ("X-Y", 0.3)):
        a = make_trial(code, 20.0, ratio, 1.0, trial_rng(4, 1), opts)
        b = ma_protocol(code, 20.0, ratio, 1.0, trial_rng(4, 1))
        assert a.pairs == tuple(b.pairs)
        for x, y in zip(a.observations, b.observations):
            np.testing.assert_array_equal(x, y)


def test_consecutive_pairs_carry_the_coded_motion():
    t = make_trial("XY-YZ-ZX", 20.0, 1.0, 0.0, trial_rng(0, 0), Options(pairing="consecutive"))
    assert t.pairs == ((0, 1), (1, 2), (2, 3))
    e = np.eye(3)
    for k, (i, j) in enumerate(t.pairs):
        R, tr = t.scene.relative_pose(i, j)
        axis, angle = axis_angle_from_rotation(R)
        assert abs(np.degrees(angle) - 20.0) < 1e-9
        assert abs(abs(axis @ e[k]) - 1.0) < 1e-12  # rotation about X, Y, Z in turn
        assert abs(abs(tr @ e[(k + 1) % 3]) - np.linalg.norm(tr)) < 1e-9  # along Y, Z, X


def test_pixel_frame_solves_the_pixel_system():
    """Preconditioned = the calibrator's own call; pixels = the same call solved in pixels
    (precondition=False; the two differ under noise)."""
    trial = make_trial("XX-YY-ZZ", 20.0, 1.0, 2.0, trial_rng(0, 3), Options())
    size = trial.scene.image_size
    direct = calibrate_kruppa(trial.fundamentals(), motion="parallel", image_size=size)
    pre = kruppa_cal("parallel")(trial, Options(frame="preconditioned"))[0]
    pix = kruppa_cal("parallel")(trial, Options(frame="pixels"))[0]
    np.testing.assert_allclose(pre, direct.K, rtol=1e-12)
    assert intrinsics_error(pre, pix) > 1e-3
    plain = calibrate_kruppa(trial.fundamentals(), motion="parallel", image_size=size,
                             precondition=False)
    np.testing.assert_allclose(pix, plain.K, rtol=1e-12)
    S, solver_size = solver_frame("pixels", size)
    assert solver_size == size and np.array_equal(S, np.eye(3))


def test_preconditioning_maps_the_papers_camera_to_almost_the_identity():
    K = image_transform((500, 500)) @ MA_INTRINSICS
    K /= K[2, 2]
    np.testing.assert_allclose(np.diag(K), 1.0, atol=1e-15)  # f = 250 px -> 1
    np.testing.assert_allclose(K[:2, 2], 0.002, atol=1e-15)  # (250, 250) vs centre 249.5


def test_seed_spread_brackets_each_seed():
    res = run_experiment("ma-fig3", trials=FEW_TRIALS, seeds=3, refine=False)
    lab = res.series[0].label
    assert res.extra["seeds"] == [0, 1, 2]
    for i, m in enumerate(res.series[0].mean_error[1:], start=1):
        lo, hi = res.extra["mean_interval"][lab][i]
        assert lo <= m <= hi
        assert lo < hi  # different seeds, different scenes


def test_table1_json_format(capsys):
    assert main(["reproduce", "ma-table1", "--trials", "3", "--json"]) == 0
    rows = {r["case"]: r for r in json.loads(capsys.readouterr().out)["rows"]}
    assert set(rows) == {"general", "parallel", "perpendicular"}
    for r in rows.values():
        assert {"unnormalized", "normalized", "paper_unnormalized", "paper_normalized"} <= set(r)
    assert (rows["general"]["unnormalized"], rows["general"]["normalized"]) == (2, 3)
    assert (rows["parallel"]["unnormalized"], rows["parallel"]["normalized"]) == (2, 2)
    # measured, not the paper's 1 (Corollary 1; docs/kruppa.md)
    assert (rows["perpendicular"]["unnormalized"], rows["perpendicular"]["normalized"]) == (2, 2)


def test_fig1_orbits_give_four_constraints_however_many_pairs():
    rows = {r["fundamentals"]: r for r in run_experiment("ma-fig1", trials=3).rows}
    for r in rows.values():
        assert r["stacked_normalized"] == r["stacked_unnormalized"] == [4]  # not >= 5
        assert r["calibrate_kruppa_perpendicular"] == ["RANK_DEFICIENT"]
    assert rows["3 F (all pairs)"]["per_F_normalized"] == [(2, 2, 2)] or \
        rows["3 F (all pairs)"]["per_F_normalized"] == [[2, 2, 2]]


def test_eq15_is_dependent_on_kruppa():
    res = run_experiment("ma-eq15", trials=3)
    for r in res.rows:
        assert r["trials_where_rank_grew"] == 0
        assert r["rank_eq15_alone"] == [r["fundamentals"]]  # it does constrain omega


def test_fig10_eigenvalues_turn_real_near_50_degrees():
    res = run_experiment("ma-fig10", trials=FEW_TRIALS, refine=False)
    exact = dict(zip(res.x, res.extra["complex_fraction_exact"]))
    assert all(exact[p] == 1.0 for p in (0.0, 10.0, 20.0, 30.0, 40.0))  # every F complex
    assert exact[90.0] == 0.0
    first, second, third = res.extra["real_from_phi_deg"]
    assert 45.0 < first < 55.0 < second < third < 90.0  # pair 1: the paper's "50 degrees"


def test_results_are_deterministic():
    a = run_experiment("ma-fig5", trials=FEW_TRIALS, seed=3, refine=False).as_dict()
    b = run_experiment("ma-fig5", trials=FEW_TRIALS, seed=3, refine=False).as_dict()
    assert np.array_equal(a["mean_error"], b["mean_error"])


def test_unknown_experiment_is_bad_input(capsys):
    assert main(["reproduce", "ma-fig99", "--trials", "1"]) == 2
    assert "expected one of" in capsys.readouterr().err


@pytest.mark.parametrize("bad", ["250,250,250", "a,b,c,d", "-1,250,250,250", "nan,1,1,1"])
def test_bad_intrinsics_are_bad_input(bad, capsys):
    assert main(["reproduce", "ma-fig3", "--trials", "1", f"--intrinsics={bad}"]) == 2
    assert "intrinsics" in capsys.readouterr().err


def test_bad_options_raise():
    with pytest.raises(InputError, match="frame"):
        run_experiment("ma-fig3", 1, frame="calibrated")
    with pytest.raises(InputError, match="pairing"):
        run_experiment("ma-fig3", 1, pairing="random")
    with pytest.raises(InputError, match="seeds"):
        run_experiment("ma-fig3", 1, seeds=0)


def _cli(args: list[str], cwd: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=SRC, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    return subprocess.run([sys.executable, "-m", "selfcal.cli.main", "reproduce", *args],
                          cwd=cwd, env=env, capture_output=True, text=True, timeout=300)


def test_cli_writes_nothing_without_out_and_is_silent_without_a_terminal(tmp_path):
    r = _cli(["ma-fig3", "--trials", "1", "--no-refine"], tmp_path)
    assert r.returncode == 0, r.stderr
    assert "Fig. 3" in r.stdout and r.stderr == ""
    assert list(tmp_path.iterdir()) == []  # no reproduce-out/ in the current directory
    r = _cli(["ma-fig3", "--trials", "1", "--no-refine", "--json", "-"], tmp_path)
    assert json.loads(r.stdout)["experiment"] == "ma-fig3" and r.stderr == ""


def test_json_before_the_experiment_name_still_means_stdout(capsys):
    assert main(["reproduce", "--json", "ma-table1", "--trials", "1"]) == 0
    assert json.loads(capsys.readouterr().out)["experiment"] == "ma-table1"


def test_cli_json_to_a_file_and_out_folder(tmp_path):
    r = _cli(["ma-fig3", "--trials", "1", "--no-refine", "--json", "r.json", "--out", "figs"],
             tmp_path)
    assert r.returncode == 0, r.stderr
    assert json.loads((tmp_path / "r.json").read_text())["experiment"] == "ma-fig3"
    assert (tmp_path / "figs" / "ma-fig3.csv").is_file()


def test_progress_counts_every_trial(capsys):
    p = Progress(True, "test")
    p.add(3)
    p.add(2)
    for _ in range(5):
        p.update()
    assert p._bar.n == p._bar.total == 5
    p.close()
    assert "test" in capsys.readouterr().err
    quiet = Progress(False)
    quiet.add(3)
    quiet.update()
    quiet.close()
    assert capsys.readouterr().err == ""


def test_plot_marks_points_where_every_trial_failed(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    res = ExperimentResult("t", "t", [0.0, 1.0, 2.0], "x",
                           [Series("a", [1.0, float("nan"), 2.0], [1.0, float("nan"), 2.0],
                                   [0, 5, 1], 5)])
    texts = []
    orig = plt.Axes.annotate

    def spy(self, text, *a, **k):
        texts.append(text)
        return orig(self, text, *a, **k)

    plt.Axes.annotate = spy
    try:
        assert write_plot(res, tmp_path / "t.png")
    finally:
        plt.Axes.annotate = orig
    assert texts == ["all 5 failed", "1 failed"]


def test_focal_experiments_label_the_focal_error():
    for name in ("newsam-degeneracy", "newsam-class-ii", "newsam-lstsq"):
        assert "focal" in run_experiment(name, trials=1).y_label


def test_mu_roots_claim_holds_and_the_root_is_true():
    (row,) = run_experiment("newsam-mu-roots", trials=500).rows
    assert row["quadratic"] > 0.95 * row["configurations"]
    assert row["mu1_lt_-1_lt_mu2"] == row["quadratic"] == row["admissible_root_is_true"]


def test_noisy_mu_roots_counts_add_up():
    (row,) = run_experiment("newsam-mu-roots-noisy", trials=60).rows
    assert row["mu1_lt_-1_lt_mu2"] + row["fails"] == row["quadratic"] <= row["configurations"]
    assert row["fails"] == row["fails_complex"] + row["fails_real"]


def test_coplanar_axes_defeat_two_focals_not_the_shared_quadratic():
    res = run_experiment("newsam-degeneracy", trials=3)
    at0 = res.x.index(0.0)
    shared, two = res.series
    assert two.failures[at0] == 3  # every trial reported degenerate, none with a number
    assert shared.failures[at0] < 3
    assert res.extra["class_i_score_median"][at0] < DEGENERACY_THRESHOLD  # noisy F: not 0
    assert res.extra["class_i_score_median"][0] > DEGENERACY_THRESHOLD


def test_class_ii_defeats_two_focals_not_the_shared_quadratic():
    res = run_experiment("newsam-class-ii", trials=3)
    at0 = res.x.index(0.0)
    shared, two = res.series
    assert two.failures[at0] == 3
    assert shared.failures[at0] == 0
    assert res.extra["class_ii_score_median"][at0] < DEGENERACY_THRESHOLD
    assert res.extra["class_ii_score_median"][0] > DEGENERACY_THRESHOLD
    assert res.extra["class_i_score_median"][at0] > DEGENERACY_THRESHOLD
