"""The ``selfcal`` command: version, help, subcommand registry, the demo."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

import selfcal
from selfcal.cli.main import build_parser, main


def test_version(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert selfcal.__version__ in capsys.readouterr().out


def test_help_lists_subcommands_and_exit_codes(capsys):
    with pytest.raises(SystemExit):
        main(["--help"])
    out = capsys.readouterr().out
    assert "demo" in out and "exit codes" in out


def test_no_subcommand_prints_help(capsys):
    assert main([]) == 0
    assert "usage" in capsys.readouterr().out


def test_every_registered_subcommand_has_help():
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    assert "demo" in sub.choices
    for name, p in sub.choices.items():
        assert p.format_help(), name


def test_demo_finds_the_inliers(capsys):
    assert main(["demo", "--json", "--seed", "1"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["status"] == "OK"
    assert out["inlier_recall"] > 0.95 and out["inlier_precision"] > 0.95
    assert out["median_sampson_px_true_inliers"] < 1.5


def test_demo_summary_is_readable(capsys):
    assert main(["demo"]) == 0
    out = capsys.readouterr().out
    assert "fundamental matrix: OK" in out


def test_console_entry_point_runs_as_module():
    r = subprocess.run([sys.executable, "-m", "selfcal.cli", "--version"], capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 0 and "selfcal" in r.stdout


def test_unwritable_output_is_bad_input_not_a_traceback(tmp_path, capsys):
    blocker = tmp_path / "a-file"
    blocker.write_text("x")
    code = main(["reproduce", "ma-table1", "--trials", "1", "--out", str(blocker / "sub")])
    assert code == 2
    assert "error" in capsys.readouterr().err


def test_negative_seed_is_bad_input(capsys):
    assert main(["demo", "--seed", "-1"]) == 2
    assert "non-negative" in capsys.readouterr().err
