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
