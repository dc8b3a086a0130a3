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


# Shared-focal results of rank-2 Gaussian matrices (seed 14), pinned: the generic branches of
# the two methods' root choice occur among them (both roots of (39) admissible: 8, 33;
# neither: 4, 114, 192; complex roots: 128; Sturm's two positive roots: 33, 112; Sturm's
# linear equation: 114, 192). Not here: s1 = s2 (Sturm's choice by the distance to x = 1,
# test_focal_degeneracy's essential matrices) and the linear case of (39) (verging heads).
# Rows: (index, status, f_squared, residual, shared_score, translation, mu for newsam /
# quadratic_score for sturm).
NAN = float("nan")
PINNED_SHARED = {
    "newsam": (
        (0, "OK", 0.20294323302058356, 0.08291562789637008,
         0.5186075461620148, 0.7175883028402936, -0.35942678124766686),
        (4, "IMAGINARY_FOCAL", -2.276285483380526, 0.4179168427156883,
         0.6412607651613748, 0.7235353597195522, -1.0571105869404993),
        (8, "OK", 0.3616905461283255, 0.9482993977100471,
         0.007330031987675113, 0.9001404194012619, 46.07323678237159),
        (33, "OK", 1.2574883907001027, 0.4222851312517412,
         0.544577521526592, 0.7637614741101449, -0.896619323914694),
        (112, "OK", 0.0443488705672057, 0.09408122147995986,
         0.057284863388746034, 0.6027259796538859, 1.9313035109428485),
        (114, "IMAGINARY_FOCAL", -17.51376386909654, 0.7178971659316641,
         0.8919174624578623, 0.7173759661850514, -1.0074227333982382),
        (128, "IMAGINARY_FOCAL", NAN, NAN,
         0.24188611566384408, 0.4758394977744124, NAN),
        (192, "IMAGINARY_FOCAL", -0.025078750227235148, 1.796860331426933,
         0.7027842256751347, 0.5780494545412347, -6.1836713880112715),
    ),
    "sturm": (
        (0, "OK", 0.20294323302058365, 1.3854240413168568,
         0.8095991698999292, 0.7175883028402936, 0.8095991698999292),
        (4, "IMAGINARY_FOCAL", -0.24194156102780134, 1.1722941140169123,
         0.053107262913743056, 0.7235353597195522, -11.228404390756431),
        (8, "OK", 17.025944719845747, 16.892833013841138,
         23.53658991316132, 0.8966914485360911, 23.53658991316132),
        (33, "OK", 0.129999999999998, 2.4644661693650196,
         63.68690759619252, 0.6312769059548943, 63.68690759619252),
        (112, "OK", 0.007626206741386384, 0.4956482763491818,
         0.003360509318112705, 0.5787801548874238, 0.003360509318112705),
        (114, "OK", 0.000109080876310696, 0.012248288655955564,
         0.15856735064313593, 0.7122469989351379, -120.16024483239255),
        (128, "IMAGINARY_FOCAL", -0.08030828111070906, 0.1865252868577258,
         0.06664241209500599, 0.4758394977744124, NAN),
        (192, "OK", 0.004302983585685332, 1.0353224289029126,
         0.09396789009354313, 0.8167341747279515, -37.10222201360516),
    ),
}
#: OK items, the sum of their f and the sum of every finite residual.
PINNED_SUMS = {"newsam": (278, 344.73013184408626, 326.50252701625584),
               "sturm": (278, 438.45080677841855, 3397.6611700953044)}


def _pinned_batch() -> np.ndarray:
    G = np.random.default_rng(14).normal(size=(400, 3, 3))
    U, s, Vt = np.linalg.svd(G)
    s[:, 2] = 0.0
    return U @ (s[:, :, None] * Vt)


@pytest.mark.parametrize("method", ["newsam", "sturm"])
@pytest.mark.parametrize("path", ["numpy", "floats", "compiled"])
def test_shared_results_are_pinned(method: str, path: str,
                                   monkeypatch: pytest.MonkeyPatch) -> None:
    """The shared-focal estimates and scores stay what they were, to rounding, on every
    back end (a faster kernel must not change a result)."""
    if path == "compiled":
        if not fast.available():
            pytest.skip("numba is not installed")
        monkeypatch.setenv("SELFCAL_NUMBA", "1")
        monkeypatch.setattr(fast, "MIN_BATCH", 1)
    else:
        monkeypatch.setenv("SELFCAL_NUMBA", "0")
    G, pp = _pinned_batch(), (0.3, -0.2)
    key = "mu" if method == "newsam" else "quadratic_score"
    batch = selfcal.shared_focal_from_fundamental(G, pp, method)
    for i, status, fsq, residual, score, translation, extra in PINNED_SHARED[method]:
        if path == "floats":
            r = selfcal.shared_focal_from_fundamental(G[i], pp, method)
            got = (r.status.value, r.diagnostics["f_squared"], r.diagnostics.residual)
            d = r.diagnostics
        else:
            d = batch.diagnostics
            got = (batch.status[i].value, d["f_squared"][i], d.residual[i])
            d = {k: d[k][i] for k in ("shared_score", "translation", key)}
        assert got[0] == status, i
        np.testing.assert_allclose(
            [got[1], got[2], d["shared_score"], d["translation"], d[key]],
            [fsq, residual, score, translation, extra], rtol=IDENTICAL, atol=0,
            equal_nan=True, err_msg=str(i))
    if path != "floats":
        n_ok, f_sum, residual_sum = PINNED_SUMS[method]
        assert np.count_nonzero(batch.ok) == n_ok
        np.testing.assert_allclose(
            [np.sum(batch.f[batch.ok]), np.nansum(batch.diagnostics.residual)],
            [f_sum, residual_sum], rtol=IDENTICAL, atol=0)
