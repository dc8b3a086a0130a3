"""Property-based tests (hypothesis) of every public entry point of the two-view and Kruppa
packages: fundamental/, kruppa/, rotation/, degeneracy/, geometry/.

Invariants, for any input the strategies can build (NaN/inf, wrong shapes and dtypes, huge
and tiny magnitudes, rank 1/2/3 F, duplicate/collinear/coplanar points, outliers, exact
minimal counts and one fewer, the papers' degenerate configurations):

* only :class:`selfcal.InputError` escapes;
* no warning reaches the caller (warnings are errors inside every property);
* a truthy result is finite and physically valid (rank-2 F, invertible H, a K that
  :func:`selfcal.geometry.implausible_intrinsics` accepts);
* a provably degenerate input is never OK.

Profiles (registered here): ``selfcal-ci`` runs by default, a few hundred examples per
entry point (1,400 in total, ~30 s); ``selfcal-fuzz`` runs the ``*_fuzz`` twins, which are
skipped unless selected with ``pytest -m fuzz tests/test_properties.py`` (16,100 examples in
total, ~1 minute). Both are derandomized, so a failure reproduces; hypothesis prints the
falsifying example.
"""

from __future__ import annotations

import itertools
import warnings
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import selfcal
from selfcal import InputError, MotionClass, Status
from selfcal.degeneracy import count_kruppa_constraints
from selfcal.fundamental import (
    estimate_fundamental,
    estimate_homography,
    fundamental_7pt,
    fundamental_8pt,
    homography_dlt,
    sampson_error,
)
from selfcal.geometry import (
    axis_angle_from_rotation,
    diac_from_intrinsics,
    epipoles,
    essential_from_fundamental,
    hat,
    iac_from_intrinsics,
    implausible_intrinsics,
    intrinsics_from_diac,
    intrinsics_from_iac,
    normalize_sl3,
    poses_from_essential,
    rotation_from_axis_angle,
    vee,
)
from selfcal.simulation import ma_protocol, orbital_motion

settings.register_profile(
    "selfcal-ci", deadline=None, derandomize=True, print_blob=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much,
                           HealthCheck.data_too_large])
settings.register_profile("selfcal-fuzz", parent=settings.get_profile("selfcal-ci"))
CI = settings.get_profile("selfcal-ci")
FUZZ = settings.get_profile("selfcal-fuzz")
#: Example counts: (default suite, ``-m fuzz``) per property.
COUNTS = {"small": (60, 800), "medium": (100, 1200), "large": (150, 1500)}

IMAGE = (640, 480)
_K = np.array([[800.0, 0.0, 319.5], [0.0, 780.0, 239.5], [0.0, 0.0, 1.0]])


@pytest.fixture
def _fuzz_only(request: pytest.FixtureRequest) -> None:
    if "fuzz" not in (request.config.getoption("markexpr") or ""):
        pytest.skip("fuzz profile: run with pytest -m fuzz")


def _property(count: str) -> Callable[[Callable[[Any], None]], tuple[Any, Any]]:
    """A property ``body(data)`` becomes a CI test and a ``-m fuzz`` twin."""
    ci_n, fuzz_n = COUNTS[count]

    def make(body: Callable[[Any], None]) -> tuple[Any, Any]:
        def run(data: Any) -> None:
            with warnings.catch_warnings():
                warnings.simplefilter("error")
                try:
                    body(data)
                except InputError:
                    pass

        def ci_test(data: Any) -> None:
            run(data)

        def fuzz_test(data: Any) -> None:
            run(data)

        ci = settings(CI, max_examples=ci_n)(given(data=st.data())(ci_test))
        fz = settings(FUZZ, max_examples=fuzz_n)(given(data=st.data())(fuzz_test))
        fz = pytest.mark.usefixtures("_fuzz_only")(pytest.mark.fuzz(fz))
        return ci, fz

    return make


# -- strategies ----------------------------------------------------------------------------

_SCALES = st.sampled_from([1.0, 1e-300, 1e-150, 1e-12, 1e12, 1e150, 1e300, -1.0, 3.7])
_FLOATS = st.floats(allow_nan=True, allow_infinity=True, width=64)
_NICE = st.floats(-1e3, 1e3, allow_nan=False)


def _garbage() -> st.SearchStrategy:
    """Inputs no function should accept: wrong dtypes, shapes, non-finite values."""
    shapes = st.sampled_from([(), (0,), (3,), (0, 3), (2, 2), (3, 4), (3, 3), (1, 3, 3),
                              (4, 2), (8, 2), (8, 3), (8, 1, 2)])
    return st.one_of(
        hnp.arrays(np.float64, shapes, elements=_FLOATS),
        hnp.arrays(np.complex128, shapes, elements=st.complex_numbers(max_magnitude=1e3)),
        hnp.arrays(np.int64, shapes, elements=st.integers(-1000, 1000)),
        hnp.arrays(np.bool_, shapes),
        st.just(np.array([[1.0, 2.0], [3.0]], dtype=object)),
        st.sampled_from([None, "F", 3, 2.5, [1, 2, 3], [[1, 2], [3, 4]], {"a": 1}]),
    )


def _random_F(rng: np.random.Generator, rank: int) -> np.ndarray:
    U, _, Vt = np.linalg.svd(rng.normal(size=(3, 3)))
    s = np.array([1.0, rng.uniform(0.01, 1.0), rng.uniform(0.01, 1.0)])
    s[rank:] = 0.0
    return U @ np.diag(s) @ Vt


@st.composite
def _fundamental(draw: Any) -> np.ndarray:
    """Real F (of a random camera pair), random rank 1/2/3 matrices, zero, skew, scaled."""
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    kind = draw(st.sampled_from(["camera", "camera", "rank2", "rank1", "rank3", "zero",
                                 "skew", "nearly-rank2", "pixel-random"]))
    if kind == "camera":
        R = rotation_from_axis_angle(rng.normal(size=3) * draw(st.sampled_from([0.0, 0.3, 2])))
        t = rng.normal(size=3)
        F = np.linalg.inv(_K).T @ hat(t) @ R @ np.linalg.inv(_K)
    elif kind == "rank2":
        F = _random_F(rng, 2)
    elif kind == "rank1":
        F = _random_F(rng, 1)
    elif kind == "rank3":
        F = _random_F(rng, 3)
    elif kind == "zero":
        F = np.zeros((3, 3))
    elif kind == "skew":
        F = np.linalg.inv(_K).T @ hat(rng.normal(size=3)) @ np.linalg.inv(_K)
    elif kind == "nearly-rank2":
        F = _random_F(rng, 2) + 1e-9 * rng.normal(size=(3, 3))
    else:
        F = _random_F(rng, 2) * np.array([[1e-6, 1e-6, 1e-3], [1e-6, 1e-6, 1e-3], [1e-3, 1e-3, 1]])
    return F * draw(_SCALES)


def _matrix_input() -> st.SearchStrategy:
    return st.one_of(_fundamental(), _fundamental(), _garbage())


@st.composite
def _points(draw: Any, min_n: int = 0, max_n: int = 60) -> tuple[Any, Any]:
    """Matches: from a scene, random, duplicated, collinear, coplanar, with outliers, at
    huge/tiny scales or offsets, NaN-poisoned, or malformed."""
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    n = draw(st.integers(min_n, max_n))
    kind = draw(st.sampled_from(["scene", "scene", "random", "duplicate", "collinear",
                                 "plane", "outliers", "rotation", "garbage"]))
    if kind == "garbage":
        return draw(_garbage()), draw(_garbage())
    X = rng.uniform([-1, -1, 4], [1, 1, 8], (n, 3))
    if kind == "plane":
        X[:, 2] = 6.0 + 0.3 * X[:, 0]
    if kind == "collinear":
        X = np.outer(rng.uniform(-1, 1, n), [1.0, 0.5, 0.0]) + [0.0, 0.0, 6.0]
    if kind == "duplicate":
        X = np.repeat(X[:1], n, axis=0)
    R = rotation_from_axis_angle(rng.normal(size=3) * 0.1)
    t = np.zeros(3) if kind == "rotation" else rng.normal(size=3) * 0.5
    X2 = X @ R.T + t
    with np.errstate(all="ignore"):
        x1 = X @ _K.T
        x2 = X2 @ _K.T
        x1 = x1[:, :2] / x1[:, 2:]
        x2 = x2[:, :2] / x2[:, 2:]
    if kind == "random":
        x1 = rng.uniform(0, 640, (n, 2))
        x2 = rng.uniform(0, 480, (n, 2))
    if kind == "outliers" and n:
        k = int(rng.integers(0, n + 1))
        x2[:k] = rng.uniform(0, 640, (k, 2))
    x2 = x2 + draw(st.sampled_from([0.0, 0.0, 0.5, 5.0])) * rng.normal(size=x2.shape)
    scale = draw(st.sampled_from([1.0, 1.0, 1e-8, 1e6, 1e90, 1e150, 1e300]))
    offset = draw(st.sampled_from([0.0, 0.0, 1e4, 1e9, 1e12]))
    x1 = x1 * scale + offset
    x2 = x2 * scale + offset
    if draw(st.booleans()) and n:
        bad = draw(st.sampled_from([np.nan, np.inf, -np.inf]))
        x1[int(rng.integers(n))] = bad
    if draw(st.integers(0, 9)) == 0:
        x2 = x2[: max(n - 1, 0)]  # length mismatch
    return x1, x2


def _finite_F(F: np.ndarray) -> None:
    assert F.shape == (3, 3) and np.all(np.isfinite(F))
    s = np.linalg.svd(F, compute_uv=False)
    assert s[0] > 0 and s[2] <= 1e-8 * s[0] and s[1] > 0


def _valid_K(K: np.ndarray, image_size: Any) -> None:
    assert K is not None and np.all(np.isfinite(K))
    assert np.allclose(np.tril(K, -1), 0.0) and K[0, 0] > 0 and K[1, 1] > 0
    assert implausible_intrinsics(K, image_size) is None


# -- two-view estimation --------------------------------------------------------------------

@_property("large")
def _estimate_fundamental(data: Any) -> None:
    x1, x2 = data.draw(_points(0, 40))
    method = data.draw(st.sampled_from(["8pt", "lo-ransac", "magsac"]))
    threshold = data.draw(st.sampled_from([1.0, 1e-9, 50.0, 0.0, -1.0, np.nan]))
    r = estimate_fundamental(x1, x2, method, threshold=threshold, max_iterations=100, rng=0)
    assert isinstance(r.status, Status)
    if r:
        _finite_F(r.F)
        assert r.num_inliers >= 8


test_estimate_fundamental, test_estimate_fundamental_fuzz = _estimate_fundamental


@_property("large")
def _estimate_homography(data: Any) -> None:
    x1, x2 = data.draw(_points(0, 40))
    method = data.draw(st.sampled_from(["dlt", "lo-ransac", "magsac"]))
    r = estimate_homography(x1, x2, method, max_iterations=100, rng=0)
    assert isinstance(r.status, Status)
    if r:
        assert np.all(np.isfinite(r.H)) and abs(np.linalg.det(r.H)) > 0


test_estimate_homography, test_estimate_homography_fuzz = _estimate_homography


@st.composite
def _degenerate_matches(draw: Any) -> tuple[str, np.ndarray, np.ndarray]:
    """Exact matches that determine no F (planar scene, pure rotation, collinear or repeated
    points; Hartley-Zisserman 11.9) and, when collinear or repeated, no H either."""
    kind = draw(st.sampled_from(["plane", "rotation", "collinear", "duplicate"]))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    n = draw(st.integers(8, 40))
    X = rng.uniform([-1, -1, 4], [1, 1, 8], (n, 3))
    if kind == "plane":
        X[:, 2] = 6.0 + draw(st.floats(-2, 2)) * X[:, 0] + draw(st.floats(-2, 2)) * X[:, 1]
    elif kind == "collinear":
        X = np.outer(rng.uniform(-1, 1, n), rng.normal(size=3)) + [0.0, 0.0, 6.0]
    elif kind == "duplicate":
        X = np.repeat(X[:1], n, axis=0)
    R = rotation_from_axis_angle(rng.normal(size=3) * 0.2)
    t = np.zeros(3) if kind == "rotation" else rng.normal(size=3)
    p1 = X @ _K.T
    p2 = (X @ R.T + t) @ _K.T
    scale = draw(st.sampled_from([1.0, 1e-3, 1e3]))
    return kind, scale * p1[:, :2] / p1[:, 2:], scale * p2[:, :2] / p2[:, 2:]


@_property("medium")
def _degenerate_two_view(data: Any) -> None:
    kind, x1, x2 = data.draw(_degenerate_matches())
    method = data.draw(st.sampled_from(["lo-ransac", "magsac", "8pt"]))
    r = estimate_fundamental(x1, x2, method, max_iterations=50, rng=0)
    assert not r, f"{kind}: {r.diagnostics.message}"
    if kind in ("collinear", "duplicate"):
        h = estimate_homography(x1, x2, {"8pt": "dlt"}.get(method, method), max_iterations=50,
                                rng=0)
        assert not h, f"{kind}: {h.diagnostics.message}"


test_degenerate_two_view, test_degenerate_two_view_fuzz = _degenerate_two_view


@_property("medium")
def _linear_solvers(data: Any) -> None:
    x1, x2 = data.draw(_points(0, 12))
    which = data.draw(st.sampled_from(["8pt", "7pt", "dlt"]))
    if which == "8pt":
        _finite_F(fundamental_8pt(x1, x2))
    elif which == "7pt":
        for F in fundamental_7pt(x1, x2):
            assert np.all(np.isfinite(F))
    else:
        assert np.all(np.isfinite(homography_dlt(x1, x2)))


test_linear_solvers, test_linear_solvers_fuzz = _linear_solvers


@_property("medium")
def _sampson(data: Any) -> None:
    F = data.draw(_matrix_input())
    x1, x2 = data.draw(_points(0, 10))
    d = sampson_error(F, x1, x2)
    assert d.ndim == 1 and not np.any(np.isnan(d)) and np.all(d >= 0)


test_sampson_error, test_sampson_error_fuzz = _sampson


# -- Kruppa ---------------------------------------------------------------------------------

@_property("medium")
def _kruppa_equations(data: Any) -> None:
    F = data.draw(_matrix_input())
    normalized = data.draw(st.booleans())
    scale = data.draw(st.one_of(st.none(), _SCALES, _FLOATS, st.just(1 + 1j)))
    rows = selfcal.kruppa_equations(F, normalized=normalized, scale=scale)
    assert rows.shape == (3, 6) and np.all(np.isfinite(rows))


test_kruppa_equations, test_kruppa_equations_fuzz = _kruppa_equations


@_property("medium")
def _renormalize(data: Any) -> None:
    F = data.draw(_matrix_input())
    motion = data.draw(st.sampled_from(["parallel", "perpendicular", "general"]))
    r = selfcal.renormalize_fundamental(F, motion)
    assert r.scales and np.all(np.isfinite(r.scales)) and all(s != 0 for s in r.scales)
    assert np.all(np.isfinite(r.imag))


test_renormalize_fundamental, test_renormalize_fundamental_fuzz = _renormalize


_SIZES = st.sampled_from([None, IMAGE, (500, 500), (1e300, 1e300), (1e-300, 1.0), (0, 10),
                          (np.nan, 5), (640,), "640x480"])


@_property("medium")
def _classify(data: Any) -> None:
    F = data.draw(_matrix_input())
    tol = data.draw(st.one_of(st.just(0.08), _FLOATS, st.just(True)))
    r = selfcal.classify_motion(F, image_size=data.draw(_SIZES), parallel_tol=tol)
    assert isinstance(r.motion, MotionClass) and isinstance(r.status, Status)
    assert bool(r) == (r.motion != MotionClass.PURE_ROTATION_OR_DEGENERATE)


test_classify_motion, test_classify_motion_fuzz = _classify


@st.composite
def _fundamental_sets(draw: Any) -> tuple[list[Any], bool]:
    """Sets of F: the Ma protocol (exact or noisy), orbits (critical), too few, skew (pure
    translation), random, mixed with garbage; and whether the set is provably degenerate."""
    kind = draw(st.sampled_from(["ma", "ma-noisy", "orbit", "two", "translation", "random",
                                 "mixed"]))
    seed = draw(st.integers(0, 2**16))
    rng = np.random.default_rng(seed)
    scale = draw(_SCALES)
    if kind in ("ma", "ma-noisy"):
        code = draw(st.sampled_from(["XX-YY-ZZ", "XY-YZ-ZX", "XY-YZ-ZX-XZ", "XZ-YX-ZY"]))
        trial = ma_protocol(code, draw(st.sampled_from([10.0, 20.0, 45.0])),
                            noise=1.0 if kind == "ma-noisy" else 0.0, rng=seed)
        Fs = trial.fundamentals() if kind == "ma-noisy" else trial.exact_fundamentals()
        return [F * scale for F in Fs], False
    if kind == "orbit":
        scene = orbital_motion(int(rng.integers(3, 6)), 20.0, seed, num_points=20)
        pairs = itertools.combinations(range(scene.num_views), 2)
        return [scene.fundamental(i, j) * scale for i, j in pairs], True
    if kind == "two":
        return [F * scale for F in ma_protocol("XY-YZ", 20.0, rng=seed).exact_fundamentals()
                ], True
    if kind == "translation":
        n = int(rng.integers(2, 5))
        return [np.linalg.inv(_K).T @ hat(rng.normal(size=3)) @ np.linalg.inv(_K) * scale
                for _ in range(n)], True
    if kind == "random":
        return [_random_F(rng, 2) * scale for _ in range(int(rng.integers(0, 5)))], False
    return [draw(_matrix_input()) for _ in range(draw(st.integers(0, 4)))], False


@_property("medium")
def _calibrate_kruppa(data: Any) -> None:
    Fs, degenerate = data.draw(_fundamental_sets())
    motion = data.draw(st.sampled_from(["auto", "auto", "parallel", "perpendicular",
                                        "general"]))
    size = data.draw(st.sampled_from([IMAGE, (500, 500), None]))
    cal = selfcal.calibrate_kruppa(Fs, motion, image_size=size, num_starts=1, max_nfev=200)
    assert isinstance(cal.status, Status)
    if degenerate:
        assert not cal, f"{cal.status}: {cal.diagnostics.message}"
    if cal:
        _valid_K(cal.K, size)


test_calibrate_kruppa, test_calibrate_kruppa_fuzz = _calibrate_kruppa


@_property("small")
def _select_by_chirality(data: Any) -> None:
    trial = ma_protocol("XY-YZ-ZX", 30.0, rng=data.draw(st.integers(0, 1000)))
    obs, Fs = trial.observations, trial.exact_fundamentals()
    x1 = [obs[0]] * 3
    x2 = [obs[k] for k in (1, 2, 3)]
    cands = data.draw(st.lists(st.one_of(
        st.just(trial.K), st.just(trial.K * [[1.3], [1.3], [1]]), _garbage()), max_size=3))
    fund = data.draw(st.one_of(st.just(Fs), st.none(), _garbage()))
    if data.draw(st.booleans()):
        x1, x2 = data.draw(_points(0, 20))
    res = selfcal.select_by_chirality(cands, x1, x2, fund,
                                      min_fraction=data.draw(st.one_of(
                                          st.sampled_from([1.0, 0.5, 0.0, 1j, "1"]), _FLOATS)))
    if res:
        assert np.all(np.isfinite(res.K))


test_select_by_chirality, test_select_by_chirality_fuzz = _select_by_chirality


@_property("medium")
def _count_constraints(data: Any) -> None:
    F = data.draw(st.one_of(_matrix_input(), st.builds(
        lambda Fs: np.array(Fs), st.lists(_fundamental(), min_size=1, max_size=3))))
    K = data.draw(st.one_of(st.just(_K), st.just(None), _garbage()))
    diac = None if K is not None else data.draw(st.one_of(st.just(_K @ _K.T), _garbage()))
    c = count_kruppa_constraints(F, K, diac=diac, normalized=data.draw(st.booleans()),
                                 form=data.draw(st.sampled_from(["scale", "ratio", "x"])))
    assert 0 <= c.count <= 6 * c.num_fundamentals and np.all(np.isfinite(c.singular_values))


test_count_kruppa_constraints, test_count_kruppa_constraints_fuzz = _count_constraints


# -- rotating camera ------------------------------------------------------------------------

@st.composite
def _homography_sets(draw: Any) -> tuple[list[Any], bool]:
    kind = draw(st.sampled_from(["rotation", "rotation-noisy", "one-axis", "identity",
                                 "translating", "garbage"]))
    seed = draw(st.integers(0, 2**16))
    rng = np.random.default_rng(seed)
    scale = draw(_SCALES)
    Ki = np.linalg.inv(_K)
    if kind in ("rotation", "rotation-noisy"):
        trial = ma_protocol("X-Y-Z", 20.0, tr_ratio=0.0, noise=1.0 if "noisy" in kind else 0.0,
                            rng=seed)
        Hs = trial.homographies() if "noisy" in kind else trial.exact_homographies()
        return [H * scale for H in Hs], False
    if kind == "one-axis":  # a single rotation axis: rank deficient (Hartley 1997)
        u = rng.normal(size=3)
        return [_K @ rotation_from_axis_angle(u / np.linalg.norm(u) * a) @ Ki * scale
                for a in rng.uniform(0.1, 1.0, int(rng.integers(2, 4)))], True
    if kind == "identity":
        return [np.eye(3) * scale] * int(rng.integers(2, 4)), True
    if kind == "translating":
        n = np.array([0.0, 0.0, 1.0])
        return [_K @ (rotation_from_axis_angle(rng.normal(size=3) * 0.1)
                      + np.outer(rng.normal(size=3), n) / 5.0) @ Ki * scale
                for _ in range(int(rng.integers(2, 4)))], False
    return [draw(st.one_of(_garbage(), _fundamental())) for _ in range(draw(st.integers(0, 3)))
            ], False


@_property("medium")
def _calibrate_rotating(data: Any) -> None:
    Hs, degenerate = data.draw(_homography_sets())
    size = data.draw(st.sampled_from([IMAGE, None, (1e300, 1e300)]))
    cal = selfcal.calibrate_rotating(Hs, image_size=size)
    assert isinstance(cal.status, Status)
    if degenerate:
        assert not cal, f"{cal.status}: {cal.diagnostics.message}"
    if cal:
        _valid_K(cal.K, size)


test_calibrate_rotating, test_calibrate_rotating_fuzz = _calibrate_rotating


# -- geometry conversions -------------------------------------------------------------------

@_property("large")
def _geometry(data: Any) -> None:
    which = data.draw(st.sampled_from(["diac", "iac", "sl3", "axis", "rodrigues", "hat",
                                       "epipoles", "essential", "poses"]))
    M = data.draw(st.one_of(_matrix_input(), st.just(_K), st.just(_K @ _K.T)))
    if which == "diac":
        K = intrinsics_from_diac(M)
        assert np.all(np.isfinite(K)) and K[0, 0] > 0
        assert np.all(np.isfinite(diac_from_intrinsics(K)))
    elif which == "iac":
        K = intrinsics_from_iac(M)
        assert np.all(np.isfinite(K))
        assert np.all(np.isfinite(iac_from_intrinsics(K)))
    elif which == "sl3":
        assert np.all(np.isfinite(normalize_sl3(M)))
    elif which == "axis":
        u, theta = axis_angle_from_rotation(M)
        assert np.all(np.isfinite(u)) and np.isfinite(theta)
    elif which == "rodrigues":
        v = data.draw(st.one_of(hnp.arrays(np.float64, 3, elements=_FLOATS), _garbage()))
        R = rotation_from_axis_angle(v)
        assert np.allclose(R @ R.T, np.eye(3), atol=1e-9)
    elif which == "hat":
        v = data.draw(st.one_of(hnp.arrays(np.float64, 3, elements=_NICE), _garbage()))
        assert np.allclose(vee(hat(v)), v)
    elif which == "epipoles":
        e1, e2 = epipoles(M)
        assert np.all(np.isfinite(e1)) and np.all(np.isfinite(e2))
    elif which == "essential":
        assert np.all(np.isfinite(essential_from_fundamental(M, _K, _K)))
    else:
        for R, t in poses_from_essential(M):
            assert np.all(np.isfinite(R)) and np.all(np.isfinite(t))


test_geometry_conversions, test_geometry_conversions_fuzz = _geometry
