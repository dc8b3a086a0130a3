"""The fast paths of the focal entry points give the results of the plain ones: one F per
call (Python floats) equals the same F inside a batch (numpy chunks, whose possibly
degenerate items are classified together at the end, or the compiled blocks, which
classify in the loop), on generic, degenerate and badly scaled F, to 1e-12."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import selfcal
from selfcal.focal import DEGENERACY_THRESHOLD, SHARED_THRESHOLD, batching, fast
from selfcal.focal.classify import Request
from selfcal.focal.inputs import validate_inputs
from selfcal.geometry import hat, intrinsics
from selfcal.simulation import verging_stereo_head
from test_focal import random_configurations, rel

IDENTICAL = 1e-12
METHODS = [(False, "newsam"), (False, "bougnoux"), (True, "newsam"), (True, "sturm")]


def _hard_batch(rng: np.random.Generator, shared: bool, n: int = 397) -> dict[str, np.ndarray]:
    """Generic configurations (n not a multiple of the compiled block) with every kind of
    item the kernels treat apart: F = 0, class (i) heads, pure translations, noisy rank-3 F
    (power steps, LAPACK), principal points at the pixel origin (the far re-solve), and
    F at scales 1e-150 and 1e150."""
    c = random_configurations(n, rng, shared_focal=shared, margin=0.0)
    F = c["F"].copy()
    top = np.abs(F[:40]).max(axis=(1, 2), keepdims=True)
    F[:40] += top * 10.0 ** rng.uniform(-9, -4, (40, 1, 1)) * rng.normal(size=(40, 3, 3))
    F[40:50] = 0.0
    head = verging_stereo_head((5.0, 12.0), 0, focal=900.0).fundamental(0, 1)
    F[50:60] = head
    c["pp1"][50:60] = c["pp2"][50:60] = (320.0, 240.0)
    K = intrinsics(800.0, (320.0, 240.0))
    Ki = np.linalg.inv(K)
    for i in range(60, 70):  # R = I
        F[i] = Ki.T @ hat(rng.normal(size=3)) @ Ki
    c["pp1"][60:70] = c["pp2"][60:70] = (320.0, 240.0)
    c["pp1"][70:80] = c["pp2"][70:80] = rng.uniform(-2.0, 2.0, (10, 2))  # far from the scale
    F[80:90] *= 1e-150
    F[90:100] *= 1e150
    if shared:
        c["pp2"] = c["pp1"]
    c["F"] = F
    return c


def _call(shared: bool, method: str, F: np.ndarray, p1: np.ndarray, p2: np.ndarray
          ) -> selfcal.FocalResult:
    if shared:
        return selfcal.shared_focal_from_fundamental(F, p1, method, principal_point2=p2)
    return selfcal.focal_lengths_from_fundamental(F, p1, p2, method)


def _assert_item_equals(one: selfcal.FocalResult, batch: selfcal.FocalResult, i: int) -> None:
    assert one.status == batch.status[i], i
    assert one.diagnostics.configuration == batch.diagnostics.configuration[i], i
    for name in ("f", "f1", "f2"):
        a, b = getattr(one, name), getattr(batch, name)
        if b is None:
            assert a is None
        elif a is None:
            assert np.isnan(b[i]), (i, name)
        else:
            assert rel(a, b[i]) <= IDENTICAL, (i, name)
    for k, v in one.diagnostics.scores.items():
        w = np.ravel(batch.diagnostics[k])
        np.testing.assert_allclose(v, w[i] if w.size > 1 else w[0], rtol=IDENTICAL, atol=0,
                                   equal_nan=True, err_msg=f"{k} of item {i}")
    np.testing.assert_allclose(one.diagnostics.residual, batch.diagnostics.residual[i],
                               rtol=IDENTICAL, atol=0, equal_nan=True)


@pytest.mark.parametrize("shared, method", METHODS)
def test_one_F_per_call_equals_the_numpy_batch(shared: bool, method: str,
                                               rng: np.random.Generator,
                                               monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("SELFCAL_NUMBA", "0")
    monkeypatch.setattr(batching, "CHUNK", 64)  # degenerate items in many chunks
    c = _hard_batch(rng, shared)
    batch = _call(shared, method, c["F"], c["pp1"], c["pp2"])
    statuses = set(map(str, batch.status))
    assert "OK" in statuses and "DEGENERATE" in statuses
    assert "pure translation" in set(batch.diagnostics.configuration)
    for i in range(len(c["F"])):
        one = _call(shared, method, c["F"][i], tuple(c["pp1"][i]), tuple(c["pp2"][i]))
        _assert_item_equals(one, batch, i)


@pytest.mark.skipif(not fast.available(), reason="numba is not installed")
@pytest.mark.parametrize("shared, method", METHODS)
@pytest.mark.parametrize("n", [1, 119, 121, 397])
def test_compiled_blocks_equal_the_numpy_batch(shared: bool, method: str, n: int,
                                               rng: np.random.Generator,
                                               monkeypatch: pytest.MonkeyPatch) -> None:
    """Batches shorter than, just around and across several compiled blocks."""
    c = _hard_batch(rng, shared)
    order = rng.permutation(len(c["F"]))[:n]  # the special items anywhere in the blocks
    F, p1, p2 = c["F"][order], c["pp1"][order], c["pp2"][order]
    monkeypatch.setenv("SELFCAL_NUMBA", "0")
    ref = _call(shared, method, F, p1, p2)
    monkeypatch.setenv("SELFCAL_NUMBA", "1")
    monkeypatch.setattr(fast, "MIN_BATCH", 1)
    got = _call(shared, method, F, p1, p2)
    assert np.array_equal(got.status, ref.status)
    assert np.array_equal(got.diagnostics.configuration, ref.diagnostics.configuration)
    assert np.array_equal(got.diagnostics.message, ref.diagnostics.message)
    for name in ("f", "f1", "f2"):
        a, b = getattr(got, name), getattr(ref, name)
        if a is not None:
            assert np.array_equal(np.isnan(a), np.isnan(b))
            assert np.all(rel(a[~np.isnan(a)], b[~np.isnan(b)]) <= IDENTICAL)
    for k, v in ref.diagnostics.scores.items():
        np.testing.assert_allclose(got.diagnostics[k], v, rtol=IDENTICAL, atol=0,
                                   equal_nan=True, err_msg=k)


def test_batch_validation_reads_every_chunk(rng: np.random.Generator,
                                            monkeypatch: pytest.MonkeyPatch) -> None:
    """The reused chunk buffer: a bad item in the last, shorter chunk is still found."""
    monkeypatch.setenv("SELFCAL_NUMBA", "0")
    monkeypatch.setattr(batching, "CHUNK", 64)
    c = random_configurations(200, rng)
    F = c["F"].copy()
    F[199, 2, 2] = np.nan
    with pytest.raises(selfcal.InputError, match="1 NaN or inf"):
        selfcal.focal_lengths_from_fundamental(F, c["pp1"], c["pp2"])
    F[199] = np.diag([1.0, 2.0, 3.0])
    with pytest.raises(selfcal.InputError, match=r"rank 3 at indices \[199\]"):
        selfcal.focal_lengths_from_fundamental(F, c["pp1"], c["pp2"])


def _single(shared: bool, method: str, F: np.ndarray, p1: tuple, p2: tuple, **kw: object
            ) -> selfcal.FocalResult:
    if shared:
        return selfcal.shared_focal_from_fundamental(F, p1, method, principal_point2=p2, **kw)
    return selfcal.focal_lengths_from_fundamental(F, p1, p2, method, **kw)


@pytest.mark.skipif(not fast.single_available(), reason="numba is not installed or cannot cache")
@pytest.mark.parametrize("shared, method", METHODS)
def test_one_F_compiled_equals_one_F_in_python(shared: bool, method: str,
                                               rng: np.random.Generator,
                                               monkeypatch: pytest.MonkeyPatch) -> None:
    """One F through the compiled loop (numba installed) gives the float path's result:
    status, configuration, message, estimates, every score, residual and singular values,
    on the hard items (far re-solves, degenerate, rank-3 F left to the float path), with
    the default and with an explicit scale."""
    c = _hard_batch(rng, shared, n=160)
    for i in range(len(c["F"])):
        args = (shared, method, c["F"][i], tuple(c["pp1"][i]), tuple(c["pp2"][i]))
        for kw in ({}, {"scale": 500.0}):
            monkeypatch.setenv("SELFCAL_NUMBA", "0")
            ref = _single(*args, **kw)
            monkeypatch.setenv("SELFCAL_NUMBA", "1")
            got = _single(*args, **kw)
            assert got.status == ref.status, i
            assert got.diagnostics.configuration == ref.diagnostics.configuration, i
            assert got.diagnostics.message == ref.diagnostics.message, i
            assert got.method == ref.method and got.F is ref.F
            for name in ("f", "f1", "f2"):
                a, b = getattr(got, name), getattr(ref, name)
                assert (a is None) == (b is None), (i, name)
                if a is not None:
                    assert rel(a, b) <= IDENTICAL, (i, name)
            assert got.diagnostics.scores.keys() == ref.diagnostics.scores.keys()
            for k, v in ref.diagnostics.scores.items():
                np.testing.assert_allclose(got.diagnostics[k], v, rtol=IDENTICAL, atol=0,
                                           equal_nan=True, err_msg=f"{k} of item {i}")
            for k in ("residual", "singular_values"):
                np.testing.assert_allclose(getattr(got.diagnostics, k),
                                           getattr(ref.diagnostics, k), rtol=IDENTICAL,
                                           atol=0, equal_nan=True, err_msg=f"{k} of {i}")


@pytest.mark.parametrize("numba_on", ["0", "1"])
def test_one_F_validation_on_both_paths(numba_on: str, rng: np.random.Generator,
                                        monkeypatch: pytest.MonkeyPatch) -> None:
    """The compiled kernel checks a single F's entries: the same InputError as the float
    path for NaN, inf and rank 3, the same DEGENERATE status for F = 0."""
    monkeypatch.setenv("SELFCAL_NUMBA", numba_on)
    F = random_configurations(1, rng)["F"][0]
    pp = (320.0, 240.0)
    for bad in (np.nan, np.inf):
        G = F.copy()
        G[1, 2] = bad
        for shared in (False, True):
            with pytest.raises(selfcal.InputError, match="NaN or inf"):
                _single(shared, "newsam", G, pp, pp)
    for shared in (False, True):
        with pytest.raises(selfcal.InputError, match="rank 3"):
            _single(shared, "newsam", np.diag([1.0, 2.0, 3.0]), pp, pp)
        with pytest.raises(selfcal.InputError, match="rank 1"):
            _single(shared, "newsam", np.outer([1.0, 2.0, 3.0], [3.0, 1.0, 2.0]), pp, pp)
        r = _single(shared, "newsam", np.zeros((3, 3)), pp, pp)
        assert r.status == selfcal.Status.DEGENERATE
        assert r.diagnostics.configuration == "pure rotation"


def test_one_F_result_is_the_dataclass(rng: np.random.Generator) -> None:
    """The single result (built without the dataclass __init__) is the frozen, slotted
    dataclass: every field set, equal to the one its __init__ builds, still frozen, and it
    pickles. Each method's scores are the names the assembly documents."""
    import dataclasses
    import pickle

    from selfcal.focal import assembly

    F = random_configurations(1, rng)["F"][0]
    for r, keys in ((selfcal.focal_lengths_from_fundamental(F, (320, 240), (320, 240)),
                     assembly._SCORES_TWO),
                    (selfcal.shared_focal_from_fundamental(F, (320, 240), "sturm"),
                     assembly._SCORES_STURM),
                    (selfcal.shared_focal_from_fundamental(F, (320, 240), "newsam"),
                     assembly._SCORES_NEWSAM)):
        assert not hasattr(r, "__dict__") and not hasattr(r.diagnostics, "__dict__")
        names = [f.name for f in dataclasses.fields(r)]
        again = dataclasses.replace(r, diagnostics=dataclasses.replace(r.diagnostics))
        for name in names:
            if name not in ("diagnostics", "F"):
                assert getattr(again, name) == getattr(r, name), name
        assert again.F is r.F
        assert again.diagnostics.scores == r.diagnostics.scores
        assert again.diagnostics.message == r.diagnostics.message
        assert list(r.diagnostics.scores) == [*keys, "threshold"]
        back = pickle.loads(pickle.dumps(r))
        assert back.f1 == r.f1 and back.status == r.status and np.array_equal(back.F, r.F)
        assert back.diagnostics.scores == r.diagnostics.scores
        with pytest.raises(dataclasses.FrozenInstanceError):
            r.f1 = 1.0  # type: ignore[misc]
        with pytest.raises(dataclasses.FrozenInstanceError):
            r.diagnostics.message = ""  # type: ignore[misc]
    batch = selfcal.shared_focal_from_fundamental(np.stack([F, F]), (320, 240), "newsam")
    assert list(batch.diagnostics.scores) == [*assembly._SCORES_NEWSAM, "threshold"]


def test_result_builder_equals_the_constructor() -> None:
    """The assembly's builders set every field in the dataclass's order, as its
    constructor does, and refuse a class whose __post_init__ they would skip."""
    import dataclasses

    from selfcal.focal import assembly
    from selfcal.results import Diagnostics, FocalResult

    values = tuple(range(len(dataclasses.fields(FocalResult))))
    built = assembly._focal(*values)
    ref = FocalResult(*values)
    assert [getattr(built, f.name) for f in dataclasses.fields(FocalResult)] == list(values)
    assert built == ref
    d = tuple(f"v{k}" for k in range(len(dataclasses.fields(Diagnostics))))
    assert assembly._diagnostics(*d) == Diagnostics(*d)
    with pytest.raises(TypeError):
        assembly._focal(*values[:-1])  # a field left out
    with pytest.raises(dataclasses.FrozenInstanceError):
        built.f1 = 1.0  # type: ignore[misc]
    assert type(built) is FocalResult and not hasattr(built, "__dict__")

    @dataclasses.dataclass(frozen=True, slots=True)
    class Checked:
        x: float

        def __post_init__(self) -> None:
            pass

    with pytest.raises(TypeError, match="__post_init__"):
        assembly._builder(Checked)

    @dataclasses.dataclass(frozen=True)
    class Unslotted:
        x: float

    with pytest.raises(TypeError, match="slotted"):
        assembly._builder(Unslotted)


def _compare_batches(got: selfcal.FocalResult, ref: selfcal.FocalResult) -> None:
    assert np.array_equal(got.status, ref.status)
    assert np.array_equal(got.diagnostics.configuration, ref.diagnostics.configuration)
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
@pytest.mark.parametrize("shared, method", METHODS)
def test_compiled_far_resolve_left_to_numpy(shared: bool, method: str,
                                            monkeypatch: pytest.MonkeyPatch) -> None:
    """Noisy rank-3 F with principal points near the pixel origin: some are solved in the
    loop but their re-solve at the estimate needs power steps or LAPACK (left to numpy),
    others go to numpy whole; the batch equals the numpy path's."""
    rng = np.random.default_rng(5)
    c = _hard_batch(rng, shared, n=2000)
    F = c["F"]
    top = np.abs(F[100:400]).max(axis=(1, 2), keepdims=True)
    F[100:400] += top * 10.0 ** rng.uniform(-10, -7, (300, 1, 1)) * rng.normal(size=(300, 3, 3))
    c["pp1"][100:400] = rng.uniform(-2.0, 2.0, (300, 2))
    c["pp2"][100:400] = c["pp1"][100:400] if shared else rng.uniform(-2.0, 2.0, (300, 2))
    request = Request(shared, method, SHARED_THRESHOLD if shared else DEGENERACY_THRESHOLD)
    inputs = validate_inputs(F, c["pp1"], c["pp2"], None)
    _, rest, again = fast.solve_compiled(F, inputs.p1, inputs.p2, inputs.scale, request, True)
    assert rest.size and again.size  # both hand-overs happen
    monkeypatch.setenv("SELFCAL_NUMBA", "0")
    ref = _call(shared, method, F, c["pp1"], c["pp2"])
    monkeypatch.setenv("SELFCAL_NUMBA", "1")
    monkeypatch.setattr(fast, "MIN_BATCH", 1)
    _compare_batches(_call(shared, method, F, c["pp1"], c["pp2"]), ref)


@pytest.mark.skipif(not fast.single_available(), reason="numba is not installed or cannot cache")
def test_cache_flushed_when_a_kernel_source_changes(tmp_path: object,
                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    """numba watches only the file that defines a loop; the digest of every kernel module
    beside the cache flushes it when one of them differs from the one it was built from."""
    from selfcal.focal import _loops

    flushed = []
    dispatchers = (*_loops.LOOPS.values(), *_loops.ONE.values(), _loops._degenerate_code,
                   _loops._singular_values)
    for d in dispatchers:  # every one: a real flush would delete the machine's cache
        monkeypatch.setattr(d._cache, "flush", lambda d=d: flushed.append(d))
    stamps = {Path(d._cache.cache_path) / "selfcal_focal_loops.digest"
              for d in _loops.LOOPS.values()}
    digests = {p: p.read_text() for p in stamps}
    _loops._check_stamp()
    assert flushed == []  # up to date: nothing flushed
    try:
        for p in stamps:
            p.write_text("another version of the kernels")
        _loops._check_stamp()
        assert sorted(map(id, flushed)) == sorted(map(id, dispatchers))
        assert all(p.read_text() == digests[p] for p in stamps)
    finally:
        for p, text in digests.items():
            p.write_text(text)


def test_one_F_switches_to_the_compiled_kernel_after_its_calls(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """By default one F stays on Python floats until the SWITCH_CALLS-th call of its method
    in the process, then runs compiled where numba can cache (each method counted alone);
    SELFCAL_NUMBA=0 keeps it on floats and does not count, SELFCAL_NUMBA=1 asks for the
    kernel from the first call."""
    two, shared = Request(False, "newsam", 0.005), Request(True, "sturm", 1e-3)
    monkeypatch.setattr(fast, "SWITCH_CALLS", 3)
    monkeypatch.setattr(fast, "_CALLS", dict.fromkeys(fast._CALLS, 0))
    monkeypatch.delenv("SELFCAL_NUMBA", raising=False)
    assert [fast.single_enabled(two) for _ in range(2)] == [False, False]
    assert not fast.single_enabled(shared)  # its own count
    monkeypatch.setenv("SELFCAL_NUMBA", "0")
    assert [fast.single_enabled(two) for _ in range(3)] == [False] * 3
    monkeypatch.delenv("SELFCAL_NUMBA")
    assert fast.single_enabled(two) == fast.single_available()  # its third call
    assert fast.single_enabled(two) == fast.single_available()
    assert not fast.single_enabled(shared)
    monkeypatch.setenv("SELFCAL_NUMBA", "1")
    assert fast.single_enabled(Request(True, "newsam", 1e-3)) == fast.single_available()


@pytest.mark.skipif(not fast.single_available(), reason="numba is not installed or cannot cache")
@pytest.mark.parametrize("shared, method", METHODS)
def test_the_default_switch_runs_the_kernel_for_the_same_results(
        shared: bool, method: str, rng: np.random.Generator,
        monkeypatch: pytest.MonkeyPatch) -> None:
    """After the switch (default settings) one F goes through the compiled kernel, and its
    results are the float path's to 1e-12."""
    c = _hard_batch(rng, shared, n=160)
    items = [(c["F"][i], tuple(c["pp1"][i]), tuple(c["pp2"][i])) for i in range(0, 160, 4)]
    monkeypatch.setenv("SELFCAL_NUMBA", "0")
    ref = [_single(shared, method, *item) for item in items]
    monkeypatch.delenv("SELFCAL_NUMBA")
    monkeypatch.setattr(fast, "SWITCH_CALLS", 11)
    monkeypatch.setattr(fast, "_CALLS", dict.fromkeys(fast._CALLS, 0))
    kernel_calls = []
    solve_single = fast.solve_single

    def spy(*args: object) -> object:
        kernel_calls.append(1)
        return solve_single(*args)

    monkeypatch.setattr(fast, "solve_single", spy)
    for i, item in enumerate(items):  # every kind of item of _hard_batch
        got = _single(shared, method, *item)
        assert len(kernel_calls) == max(0, i - 9), i
        assert got.status == ref[i].status, i
        assert got.diagnostics.message == ref[i].diagnostics.message, i
        for name in ("f1", "f2"):
            a, b = getattr(got, name), getattr(ref[i], name)
            assert (a is None) == (b is None), (i, name)
            if a is not None:
                assert rel(a, b) <= IDENTICAL, (i, name)


@pytest.mark.skipif(not fast.single_available(), reason="numba is not installed or cannot cache")
def test_the_compiled_paths_take_any_layout_without_compiling_again(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """A read-only, strided or Fortran-ordered input is copied into the one array type the
    loops are compiled for: numba would otherwise compile them again for it (a minute per
    method on the first such call), for the same results."""
    from selfcal.focal import _loops

    monkeypatch.setenv("SELFCAL_NUMBA", "1")
    monkeypatch.setattr(fast, "MIN_BATCH", 1)
    c = random_configurations(60, np.random.default_rng(11), shared_focal=True)
    F, pp = c["F"], c["pp1"]
    plain = selfcal.shared_focal_from_fundamental(F[::2].copy(), pp[::2].copy())
    one = selfcal.shared_focal_from_fundamental(F[0].copy(), tuple(pp[0]))
    loop, kernel = _loops.LOOPS["newsam"], _loops.ONE["newsam"]
    n_loop, n_kernel = len(loop.signatures), len(kernel.signatures)
    frozen, frozen_pp = F.copy(), pp.copy()
    frozen.flags.writeable = frozen_pp.flags.writeable = False
    for G, q in ((F[::2], pp[::2]), (frozen[::2], frozen_pp[::2]),
                 (np.asfortranarray(F[::2]), np.asfortranarray(pp[::2]))):
        r = selfcal.shared_focal_from_fundamental(G, q)
        np.testing.assert_array_equal(r.f, plain.f)
    for G in (frozen[0], np.asfortranarray(F[0]), np.repeat(F[0], 2, axis=1)[:, ::2]):
        assert selfcal.shared_focal_from_fundamental(G, tuple(pp[0])).f == one.f
    assert (len(loop.signatures), len(kernel.signatures)) == (n_loop, n_kernel)
