"""Shared fixtures: an rng seeded from the test's name, and the path of ../shared/data."""

from __future__ import annotations

import zlib
from pathlib import Path

import numpy as np
import pytest

from selfcal.focal import fast

REPO = Path(__file__).resolve().parents[1]
SHARED_DATA = REPO.parent / "shared" / "data"


@pytest.fixture
def rng(request: pytest.FixtureRequest) -> np.random.Generator:
    """A Generator seeded from the test's node id: deterministic, different per test."""
    return np.random.default_rng(zlib.crc32(request.node.nodeid.encode()))


@pytest.fixture
def shared_data() -> Path:
    """``../shared/data`` beside the repository; tests using it skip where it is absent."""
    if not SHARED_DATA.is_dir():
        pytest.skip("../shared/data is not present")
    return SHARED_DATA


@pytest.fixture(autouse=True)
def _one_F_keeps_its_path(monkeypatch: pytest.MonkeyPatch) -> None:
    """By default one F per call switches to the compiled kernel at the
    ``fast.SWITCH_CALLS``-th call of a process (numba installed): the suite makes more than
    that, and no test's result may depend on the tests that ran before it. The tests of the
    switch set it themselves; ``SELFCAL_NUMBA=1`` still asks for the kernel."""
    monkeypatch.setattr(fast, "SWITCH_CALLS", 2**62)
