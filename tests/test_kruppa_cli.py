"""``selfcal kruppa`` and ``selfcal rotating``: file formats, JSON output, exit codes."""

from __future__ import annotations

import json

import numpy as np
import pytest

from selfcal.cli.main import main
from selfcal.simulation import ma_protocol

K_TOL = 1e-6  # absolute, pixels (files carry 17 significant digits)


def _write_blocks(path, mats):
    """One matrix per 3 lines of 3 numbers."""
    path.write_text("# three lines per matrix\n" + "\n\n".join(
        "\n".join(" ".join(repr(float(v)) for v in row) for row in M) for M in mats) + "\n")
    return str(path)


def _write_rows(path, mats):
    """One matrix per line of 9 numbers (comma separated)."""
    path.write_text("\n".join(", ".join(repr(float(v)) for v in M.ravel()) for M in mats))
    return str(path)


@pytest.mark.parametrize("writer", [_write_blocks, _write_rows])
def test_kruppa_json(tmp_path, capsys, writer):
    trial = ma_protocol("XX-YY-ZZ", 20.0, rng=3)
    f = writer(tmp_path / "F.txt", trial.exact_fundamentals())
    assert main(["kruppa", "--fundamentals", f, "--image-size", "500,500", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["status"] == "OK"
    assert np.allclose(out["K"], trial.K, atol=K_TOL)
    assert out["diagnostics"]["scores"]["method"] == "linear-parallel"
    assert out["candidates"][0]["residual"] < 1e-10


def test_kruppa_summary_and_matches(tmp_path, capsys):
    trial = ma_protocol("XY-YZ-ZX", 30.0, rng=4)
    f = _write_rows(tmp_path / "F.txt", trial.exact_fundamentals())
    obs = trial.observations
    files = []
    for k in (1, 2, 3):
        p = tmp_path / f"m{k}.txt"
        np.savetxt(p, np.hstack([obs[0], obs[k]]))
        files.append(str(p))
    assert main(["kruppa", "--fundamentals", f, "--motion", "perpendicular",
                 "--matches", *files]) == 0
    out = capsys.readouterr().out
    assert "status: OK" in out and "linear-perpendicular" in out and "K =" in out


def test_kruppa_failure_exit_code(tmp_path, capsys):
    trial = ma_protocol("XX-YY-ZZ", 20.0, rng=5)
    f = _write_rows(tmp_path / "F.txt", trial.exact_fundamentals()[:2])
    assert main(["kruppa", "--fundamentals", f, "--json"]) == 3
    out = json.loads(capsys.readouterr().out)
    assert out["status"] == "RANK_DEFICIENT" and out["K"] is None


def test_kruppa_bad_input_exit_code(tmp_path, capsys):
    bad = tmp_path / "bad.txt"
    bad.write_text("1 2 3 4\n")
    assert main(["kruppa", "--fundamentals", str(bad)]) == 2
    assert "error" in capsys.readouterr().err
    assert main(["kruppa", "--fundamentals", str(tmp_path / "missing.txt")]) == 2
    trial = ma_protocol("XX-YY-ZZ", 20.0, rng=5)
    f = _write_rows(tmp_path / "F.txt", trial.exact_fundamentals())
    m = tmp_path / "m.txt"
    np.savetxt(m, np.hstack([trial.observations[0], trial.observations[1]]))
    assert main(["kruppa", "--fundamentals", f, "--matches", str(m)]) == 2
    with pytest.raises(SystemExit) as exc:
        main(["kruppa", "--fundamentals", f, "--motion", "orbital"])
    assert exc.value.code == 2


def test_rotating_json_and_summary(tmp_path, capsys):
    trial = ma_protocol("X-Y", 20.0, tr_ratio=0.0, rng=6)
    f = _write_blocks(tmp_path / "H.txt", trial.exact_homographies())
    assert main(["rotating", "--homographies", f, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["status"] == "OK" and np.allclose(out["K"], trial.K, atol=K_TOL)
    assert main(["rotating", "--homographies", f, "--image-size", "500,500"]) == 0
    assert "status: OK" in capsys.readouterr().out


def test_rotating_failure_and_bad_input(tmp_path, capsys):
    f = _write_rows(tmp_path / "H.txt", [np.eye(3), np.eye(3)])
    assert main(["rotating", "--homographies", f]) == 3
    assert "DEGENERATE" in capsys.readouterr().out
    one = _write_rows(tmp_path / "H1.txt", [np.eye(3)])
    assert main(["rotating", "--homographies", one]) == 2


def test_help_documents_the_file_formats(capsys):
    for cmd in ("kruppa", "rotating"):
        with pytest.raises(SystemExit):
            main([cmd, "--help"])
        out = capsys.readouterr().out
        assert "9 numbers" in out and "3 lines" in out and "exit codes" in out
