"""The scripts in examples/ work as pasted (run in a subprocess, as a user would)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
#: Scripts that read photos need OpenCV.
NEEDS_IMAGES = {"two_photos.py", "folder_of_photos.py"}


@pytest.mark.parametrize("script", sorted(p.name for p in EXAMPLES.glob("*.py")))
def test_example_runs(script):
    if script in NEEDS_IMAGES:
        pytest.importorskip("cv2")
    out = subprocess.run([sys.executable, str(EXAMPLES / script)], capture_output=True,
                         text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "f = " in out.stdout or "f1 = " in out.stdout


def test_there_are_three_examples():
    assert {p.name for p in EXAMPLES.glob("*.py")} == {
        "one_fundamental_matrix.py", "two_photos.py", "folder_of_photos.py"}
