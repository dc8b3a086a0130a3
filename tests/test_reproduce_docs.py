"""docs/reproduction.md says what the committed docs/figures/*.json say."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from selfcal.reproduce import EXPERIMENTS
from selfcal.reproduce.report import CLAIMS, render

DOCS = Path(__file__).resolve().parents[1] / "docs"
FIGURES = DOCS / "figures"
PAGE = DOCS / "reproduction.md"
FRAME_DEPENDENT = ("ma-fig3", "ma-fig4", "ma-fig5", "ma-fig6", "ma-fig7", "ma-fig8",
                   "ma-fig10")


def test_every_generated_table_matches_the_committed_json():
    text = PAGE.read_text()
    assert text.count("<!-- BEGIN generated:") >= 15
    assert render(text, FIGURES) == text, (
        "docs/reproduction.md is stale: run python -m selfcal.reproduce.report "
        "docs/reproduction.md docs/figures")


@pytest.mark.parametrize("name", sorted(EXPERIMENTS))
def test_every_experiment_has_committed_json_from_the_documented_loop(name):
    d = json.loads((FIGURES / f"{name}.json").read_text())
    assert d["experiment"] == name
    assert d["frame"] == "pixels" and d["pairing"] == "reference" and d["seed"] == 0
    assert d["intrinsics"] == [250.0, 250.0, 250.0, 250.0]
    if "series" in d:
        assert d["trials"] == EXPERIMENTS[name][2]  # the default count, not a short run
        assert (FIGURES / f"{name}.png").is_file()
    if name in FRAME_DEPENDENT:
        p = json.loads((FIGURES / "preconditioned" / f"{name}.json").read_text())
        assert p["frame"] == "preconditioned" and p["x"] == d["x"]
        assert len(p["seeds"]) == len(d["seeds"]) == 5


def test_claims_quote_existing_points():
    for c in CLAIMS:
        d = json.loads((FIGURES / f"{c.experiment}.json").read_text())
        assert c.x in d["x"] and any(s["label"] == c.label for s in d["series"])


def test_no_stale_hand_written_counts():
    """The counts of the root experiments appear only inside generated tables."""
    text = PAGE.read_text()
    prose = re.sub(r"<!-- BEGIN generated:.*?<!-- END generated:[^>]*-->", "", text, flags=re.S)
    rows = json.loads((FIGURES / "newsam-mu-roots.json").read_text())["rows"][0]
    assert str(rows["quadratic"]) not in prose


def _mean(sub: str, name: str, label: str, x: float) -> float:
    d = json.loads((FIGURES / sub / f"{name}.json").read_text())
    s = next(s for s in d["series"] if s["label"] == label)
    return s["mean_error"][d["x"].index(x)]


def test_kruppa_page_quotes_the_reproduction_numbers():
    """docs/kruppa.md's Figure 7 and Figure 10 numbers are those of docs/figures."""
    text = (DOCS / "kruppa.md").read_text()
    real, mod = "perpendicular, real part of complex eigenvalues", "perpendicular algorithm"
    for sub in ("preconditioned", ""):
        quote = (f"{_mean(sub, 'ma-fig10', real, 0.0):.2f} % against "
                 f"{_mean(sub, 'ma-fig10', mod, 0.0):.2f} %")
        assert quote in text
    d = json.loads((FIGURES / "preconditioned" / "ma-fig7.json").read_text())
    lab = "perpendicular (selected without ground truth)"
    lo, hi = d["mean_interval"][lab][d["x"].index(2.0)]
    assert f"{_mean('preconditioned', 'ma-fig7', lab, 2.0):.2f} %" in text
    assert f"{lo:.2f}-{hi:.2f} %" in text


@pytest.mark.parametrize("name", ["ma-fig5", "ma-fig6"])
def test_consecutive_pairing_json(name):
    d = json.loads((FIGURES / "consecutive" / f"{name}.json").read_text())
    assert d["pairing"] == "consecutive" and d["frame"] == "pixels"
    assert d["trials"] == 100 and len(d["seeds"]) == 5


@pytest.mark.parametrize("sub", ["offcentre", "offcentre/preconditioned"])
@pytest.mark.parametrize("name", ["ma-fig5", "ma-fig7"])
def test_offcentre_camera_json(sub, name):
    d = json.loads((FIGURES / sub / f"{name}.json").read_text())
    assert d["intrinsics"] == [600.0, 600.0, 150.0, 350.0]
    assert d["frame"] == ("preconditioned" if "/" in sub else "pixels")
    assert d["trials"] == 100 and len(d["seeds"]) == 5
