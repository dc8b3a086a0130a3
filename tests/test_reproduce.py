"""Every reproduction runs (with very few trials) and keeps its output format."""

from __future__ import annotations

import json

import numpy as np
import pytest

from selfcal.cli.main import main
from selfcal.focal import DEGENERACY_THRESHOLD
from selfcal.reproduce import EXPERIMENTS, run_experiment

FEW_TRIALS = 2
EXACT_PERCENT = 1e-6  # K error at zero noise, in percent
TABLES = ("ma-table1", "ma-eq15", "newsam-mu-roots")
FIGURES = sorted(n for n in EXPERIMENTS if n not in TABLES)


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
    assert (tmp_path / f"{name}.csv").is_file()
    assert (tmp_path / f"{name}.png").stat().st_size > 1000


@pytest.mark.parametrize("name", ["ma-fig3", "ma-fig5", "ma-fig7", "ma-fig8"])
def test_noise_free_point_is_exact(name):
    res = run_experiment(name, trials=FEW_TRIALS)
    assert res.x[0] == 0.0
    assert res.series[0].failures[0] == 0
    assert res.series[0].mean_error[0] < EXACT_PERCENT


def test_table1_json_format(capsys, tmp_path):
    assert main(["reproduce", "ma-table1", "--trials", "3", "--json", "--out",
                 str(tmp_path)]) == 0
    rows = {r["case"]: r for r in json.loads(capsys.readouterr().out)["rows"]}
    assert set(rows) == {"general", "parallel", "perpendicular"}
    for r in rows.values():
        assert {"unnormalized", "normalized", "paper_unnormalized", "paper_normalized"} <= set(r)
    assert (rows["general"]["unnormalized"], rows["general"]["normalized"]) == (2, 3)
    assert (rows["parallel"]["unnormalized"], rows["parallel"]["normalized"]) == (2, 2)
    # measured, not the paper's 1 (Corollary 1; docs/kruppa.md)
    assert (rows["perpendicular"]["unnormalized"], rows["perpendicular"]["normalized"]) == (2, 2)


def test_eq15_is_dependent_on_kruppa():
    res = run_experiment("ma-eq15", trials=3)
    for r in res.rows:
        assert r["trials_where_rank_grew"] == 0
        assert r["rank_eq15_alone"] == [r["fundamentals"]]  # it does constrain omega


def test_results_are_deterministic():
    a = run_experiment("ma-fig5", trials=FEW_TRIALS, seed=3).as_dict()
    b = run_experiment("ma-fig5", trials=FEW_TRIALS, seed=3).as_dict()
    assert np.array_equal(a["mean_error"], b["mean_error"])


def test_unknown_experiment_is_bad_input(capsys):
    assert main(["reproduce", "ma-fig99", "--trials", "1"]) == 2
    assert "expected one of" in capsys.readouterr().err


def test_mu_roots_claim_holds_and_the_root_is_true():
    (row,) = run_experiment("newsam-mu-roots", trials=500).rows
    assert row["quadratic"] > 0.95 * row["configurations"]
    assert row["mu1_lt_-1_lt_mu2"] == row["quadratic"] == row["admissible_root_is_true"]


def test_coplanar_axes_defeat_two_focals_not_the_shared_quadratic():
    res = run_experiment("newsam-degeneracy", trials=3)
    at0 = res.x.index(0.0)
    shared, two = res.series
    assert two.failures[at0] == 3  # every trial reported degenerate, none with a number
    assert shared.failures[at0] < 3
    assert res.extra["class_i_score_median"][at0] < DEGENERACY_THRESHOLD  # noisy F: not 0
    assert res.extra["class_i_score_median"][0] > DEGENERACY_THRESHOLD
