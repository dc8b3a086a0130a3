"""The focal kernels called directly on plain arrays, the single-F fast path, the chunked
validation of a batch, and the optional compiled path (identical to the numpy path)."""

from __future__ import annotations

import numpy as np
import pytest

import selfcal
from selfcal import InputError
from selfcal.focal import (
    bougnoux_focal_squared,
    fast,
    newsam_focal_squared,
    newsam_shared_focal_squared,
    sturm_shared_focal_squared,
)
from selfcal.simulation import verging_stereo_head
from test_focal import EXACT_REL, fundamentals, intrinsics_batch, random_configurations, rel

UNIT = 1000.0  # centred pixels / UNIT: focal lengths of order 1 for the kernels
IDENTICAL = 1e-12  # compiled path against numpy path


def centred(c: dict[str, np.ndarray], *, shared_focal: bool = False) -> np.ndarray:
    """The configurations' F with the principal points at the origin, pixels / UNIT."""
    origin = np.zeros((len(c["f1"]), 2))
    K1 = intrinsics_batch(c["f1"] / UNIT, origin)
    K2 = intrinsics_batch((c["f1"] if shared_focal else c["f2"]) / UNIT, origin)
    return fundamentals(K1, K2, c["R"], c["t"])


@pytest.mark.parametrize("kernel", [newsam_focal_squared, bougnoux_focal_squared])
def test_two_focal_kernels_on_plain_arrays(kernel, rng: np.random.Generator) -> None:
    c = random_configurations(300, rng)
    F = centred(c)
    f1sq, f2sq = kernel(F)
    assert f1sq.shape == f2sq.shape == (300,)
    assert np.all(rel(np.sqrt(f1sq) * UNIT, c["f1"]) < EXACT_REL)
    assert np.all(rel(np.sqrt(f2sq) * UNIT, c["f2"]) < EXACT_REL)
    one = kernel(F[7])  # a plain (3, 3): Python floats
    assert isinstance(one[0], float)
    assert rel(one[0], f1sq[7]) < EXACT_REL and rel(one[1], f2sq[7]) < EXACT_REL


@pytest.mark.parametrize("kernel", [newsam_shared_focal_squared, sturm_shared_focal_squared])
def test_shared_kernels_on_plain_arrays(kernel, rng: np.random.Generator) -> None:
    c = random_configurations(300, rng, shared_focal=True)
    F = centred(c, shared_focal=True)
    fsq = kernel(F)
    assert fsq.shape == (300,)
    assert np.all(rel(np.sqrt(fsq) * UNIT, c["f1"]) < EXACT_REL)
    assert rel(kernel(F[3]), fsq[3]) < EXACT_REL


def test_kernels_reject_a_wrong_shape() -> None:
    with pytest.raises(ValueError, match="shape"):
        newsam_focal_squared(np.eye(4))


def test_bougnoux_kernel_is_silent_where_the_entry_point_names_the_class() -> None:
    F = verging_stereo_head((5.0, 12.0), 0, focal=700.0).fundamental(0, 1)
    T = np.array([[1.0, 0.0, 320.0], [0.0, 1.0, 240.0], [0.0, 0.0, 1.0]])
    f1sq, _ = bougnoux_focal_squared(T.T @ F @ T)
    assert not rel(np.sqrt(abs(f1sq)), 700.0) < 0.01  # a number, but not the focal length
    r = selfcal.focal_lengths_bougnoux(F, (320, 240), (320, 240))
    assert r.diagnostics.configuration == "coplanar optical axes"


def test_single_fast_path_equals_a_batch_of_one(rng: np.random.Generator) -> None:
    c = random_configurations(20, rng)
    for i in range(20):
        F, p1, p2 = c["F"][i], c["pp1"][i], c["pp2"][i]
        batch = selfcal.focal_lengths_from_fundamental(F[None], p1[None], p2[None])
        for args in ((F, p1, p2), (F.tolist(), tuple(p1), list(p2))):
            one = selfcal.focal_lengths_from_fundamental(*args)
            assert one.status == batch.status[0]
            assert rel(one.f1, batch.f1[0]) < 1e-12 and rel(one.f2, batch.f2[0]) < 1e-12
            for k, v in one.diagnostics.scores.items():
                assert np.isclose(v, np.ravel(batch.diagnostics[k])[0], rtol=1e-12, atol=0), k


@pytest.mark.parametrize("shared", [False, True])
def test_batch_validation_names_the_bad_item(shared: bool, rng: np.random.Generator) -> None:
    c = random_configurations(20_000, rng)  # more than one chunk
    F = c["F"].copy()
    F[15_000] = np.diag([1.0, 2.0, 3.0])  # clearly rank 3, in the second chunk
    call = selfcal.shared_focal_from_fundamental if shared else (
        lambda G, p: selfcal.focal_lengths_from_fundamental(G, p, p))
    with pytest.raises(InputError, match=r"rank 3 at indices \[15000\]"):
        call(F, (640, 480))
    F[15_000] = c["F"][0]
    F[12_345, 1, 2] = np.nan
    with pytest.raises(InputError, match="1 NaN or inf"):
        call(F, (640, 480))


def test_single_F_validation() -> None:
    for call in (lambda G: selfcal.focal_lengths_from_fundamental(G, (0, 0), (0, 0)),
                 lambda G: selfcal.shared_focal_from_fundamental(G, (0, 0))):
        with pytest.raises(InputError, match="rank 3"):
            call(np.diag([1.0, 2.0, 3.0]))
        with pytest.raises(InputError, match="finite"):
            call([[1.0, 0.0, 0.0], [0.0, np.inf, 0.0], [0.0, 0.0, 0.0]])
        with pytest.raises(InputError, match="principal"):
            selfcal.focal_lengths_from_fundamental(np.diag([1.0, 2.0, 0.0]), (0, 0, 1), (0, 0))


def test_batch_rescales_huge_and_tiny_matrices_without_overflow(rng: np.random.Generator
                                                               ) -> None:
    c = random_configurations(50, rng)
    F = c["F"] / np.abs(c["F"]).max(axis=(1, 2), keepdims=True)
    ref = selfcal.focal_lengths_from_fundamental(F, c["pp1"], c["pp2"])
    for k in (1e-200, 1e160):
        r = selfcal.focal_lengths_from_fundamental(F * k, c["pp1"], c["pp2"])
        assert np.array_equal(r.status, ref.status)
        assert np.all(rel(r.f1, ref.f1) < 1e-12)


def _mixed_batch(rng: np.random.Generator, shared: bool) -> dict[str, np.ndarray]:
    """Generic configurations with degenerate ones and noisy rank-3 F's mixed in, so that
    the compiled path hands items back to the numpy path."""
    c = random_configurations(3000, rng, shared_focal=shared, margin=0.0)
    F = c["F"].copy()
    top = np.abs(F[:200]).max(axis=(1, 2), keepdims=True)
    F[:200] += top * 10.0 ** rng.uniform(-9, -4, (200, 1, 1)) * rng.normal(size=(200, 3, 3))
    F[200:210] = 0.0  # pure rotation
    head = verging_stereo_head((5.0, 12.0), 0, focal=900.0).fundamental(0, 1)
    F[210:220] = head  # class (i)
    c["pp1"][210:220] = c["pp2"][210:220] = (320.0, 240.0)
    c["F"] = F
    return c


@pytest.mark.skipif(not fast.available(), reason="numba is not installed")
@pytest.mark.parametrize("shared, method", [(False, "newsam"), (False, "bougnoux"),
                                            (True, "newsam"), (True, "sturm")])
def test_compiled_path_equals_numpy_path(shared: bool, method: str,
                                         rng: np.random.Generator,
                                         monkeypatch: pytest.MonkeyPatch) -> None:
    c = _mixed_batch(rng, shared)

    def run() -> selfcal.FocalResult:
        if shared:
            return selfcal.shared_focal_from_fundamental(c["F"], c["pp1"], method,
                                                         principal_point2=c["pp2"])
        return selfcal.focal_lengths_from_fundamental(c["F"], c["pp1"], c["pp2"], method)

    monkeypatch.setenv("SELFCAL_NUMBA", "0")
    ref = run()
    monkeypatch.setenv("SELFCAL_NUMBA", "1")
    monkeypatch.setattr(fast, "MIN_BATCH", 1)
    assert fast.enabled(len(c["F"]))
    got = run()
    assert np.array_equal(got.status, ref.status)
    assert np.array_equal(got.diagnostics.configuration, ref.diagnostics.configuration)
    assert 0 < np.count_nonzero(ref.ok) < len(c["F"])
    for name in ("f", "f1", "f2"):
        a, b = getattr(got, name), getattr(ref, name)
        if a is not None:
            assert np.array_equal(np.isnan(a), np.isnan(b))
            assert np.all(rel(a[~np.isnan(a)], b[~np.isnan(b)]) <= IDENTICAL)
    for k, v in ref.diagnostics.scores.items():
        np.testing.assert_allclose(got.diagnostics[k], v, rtol=IDENTICAL, atol=0,
                                   equal_nan=True, err_msg=k)
    np.testing.assert_allclose(got.diagnostics.residual, ref.diagnostics.residual,
                               rtol=IDENTICAL, atol=0, equal_nan=True)


@pytest.mark.skipif(not fast.available(), reason="numba is not installed")
def test_compiled_path_validates(rng: np.random.Generator,
                                 monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(fast, "MIN_BATCH", 1)
    c = random_configurations(10, rng)
    F = c["F"].copy()
    F[4] = np.diag([1.0, 2.0, 3.0])
    with pytest.raises(InputError, match=r"indices \[4\]"):
        selfcal.focal_lengths_from_fundamental(F, c["pp1"], c["pp2"])
    F[4] = c["F"][4]
    for row, col, bad in ((0, 0, np.inf), (0, 0, np.nan), (1, 2, np.nan), (2, 2, -np.inf)):
        G = F.copy()
        G[4, row, col] = bad
        with pytest.raises(InputError, match="finite"):
            selfcal.focal_lengths_from_fundamental(G, c["pp1"], c["pp2"])
