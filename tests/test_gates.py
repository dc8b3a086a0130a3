"""Regression tests of the gates that keep confident wrong answers out: each case once came
back OK with a wrong K / F / H, crashed deep in numpy, or returned NaN silently."""

from __future__ import annotations

import itertools
import warnings

import numpy as np
import pytest

import selfcal
from selfcal import InputError, Status
from selfcal.degeneracy import count_kruppa_constraints
from selfcal.fundamental import (
    estimate_fundamental,
    estimate_homography,
    fundamental_7pt,
    fundamental_8pt,
    homography_dlt,
    sampson_error,
)
from selfcal.geometry import intrinsics, intrinsics_error
from selfcal.rotation.hartley import ROTATION_TOL
from selfcal.simulation import (
    add_noise,
    general_motion,
    ma_protocol,
    motion_sequence,
    orbital_motion,
    parse_motion_code,
    random_rotation,
)

EXACT = 1e-6


@pytest.fixture(autouse=True)
def _no_warnings():
    """No RuntimeWarning (or any other) may reach the caller from a gate."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        yield


# -- item 1: an exact perpendicular F with nearby epipoles is not PARALLEL ----------------

def _perpendicular_1200():
    K = intrinsics(1200.0, (249.5, 249.5))
    scene = motion_sequence(parse_motion_code("XY-YZ-ZX"), 10.0, 1.0, 0, K=K, num_points=20,
                            image_size=(500, 500))
    return K, [scene.fundamental(0, k) for k in range(1, scene.num_views)]


def test_exact_perpendicular_with_close_epipoles_is_perpendicular():
    _, Fs = _perpendicular_1200()
    res = selfcal.classify_motion(Fs[0], image_size=(500, 500))
    # both tests pass: the epipoles are 0.037 apart (< 0.08), the horizon sine is ~1e-16
    assert res.diagnostics.scores["epipole_sine"] < 0.08
    assert res.diagnostics.scores["horizon_sine"] < 1e-12
    assert res.motion == selfcal.MotionClass.PERPENDICULAR
    assert [str(selfcal.classify_motion(F, image_size=(500, 500)).motion) for F in Fs] == [
        "PERPENDICULAR"] * 3


def test_auto_calibration_of_that_sequence_is_exact():
    K, Fs = _perpendicular_1200()
    cal = selfcal.calibrate_kruppa(Fs, image_size=(500, 500))
    assert cal.status == Status.OK  # was OK with fy = 4459
    assert cal.diagnostics["method"] == "linear-perpendicular"
    assert np.allclose(cal.K, K, rtol=EXACT, atol=EXACT * 1200)


def test_exact_parallel_stays_parallel():
    trial = ma_protocol("XX-YY-ZZ", 20.0, rng=0)
    for F in trial.exact_fundamentals():
        assert selfcal.classify_motion(F, image_size=(500, 500)).motion == \
            selfcal.MotionClass.PARALLEL


# -- item 6: orbits and unrelated F are refused --------------------------------------------

@pytest.mark.parametrize("elevation", [0.0, 10.0, 30.0])
@pytest.mark.parametrize("motion", ["auto", "perpendicular"])
def test_exact_orbit_all_pairs_is_degenerate(elevation, motion):
    K = intrinsics(1623.0, (319.5, 239.5))
    scene = orbital_motion(6, 20.0, 0, K=K, elevation_deg=elevation)
    Fs = [scene.fundamental(i, j) for i, j in itertools.combinations(range(6), 2)]
    cal = selfcal.calibrate_kruppa(Fs, motion, image_size=(640, 480))
    assert cal.status == Status.DEGENERATE
    assert cal.diagnostics["axis_spread"] < 1e-10
    assert "orbit" in cal.diagnostics.message


@pytest.mark.parametrize("step", [5.0, 30.0])
def test_noisy_orbit_is_not_ok(step):
    """1 px noise on 1920x1080 orbit views once gave OK with f = 182-325 (truth 1623)."""
    size = (1920, 1080)
    K = intrinsics(1623.0, ((size[0] - 1) / 2, (size[1] - 1) / 2))
    scene = orbital_motion(6, step, 1, K=K, elevation_deg=20.0, image_size=size, radius=5.0)
    g = np.random.default_rng(0)
    obs = [add_noise(scene.project(i), 1.0, g) for i in range(6)]
    Fs = [fundamental_8pt(obs[i], obs[j]) for i, j in itertools.combinations(range(6), 2)]
    for motion in ("auto", "perpendicular"):
        cal = selfcal.calibrate_kruppa(Fs, motion, image_size=size)
        assert cal.status == Status.DEGENERATE
        assert cal.diagnostics["axis_spread"] < selfcal.kruppa.calibrate.COMMON_AXIS_TOL


def _random_rank2(g):
    U, _, Vt = np.linalg.svd(g.normal(size=(3, 3)))
    return U @ np.diag([1.0, g.uniform(0.1, 1.0), 0.0]) @ Vt


def test_unrelated_random_fundamentals_are_never_ok():
    """7 of these 40 triples once came back OK with f of 1-4 px on a 640x480 image."""
    statuses = []
    for seed in range(40):
        g = np.random.default_rng(seed)
        cal = selfcal.calibrate_kruppa([_random_rank2(g) for _ in range(3)],
                                       image_size=(640, 480))
        assert not cal
        statuses.append(cal.status)
    for seed in (3, 8, 13, 22, 23, 28, 38):  # the seven former OKs
        assert statuses[seed] == Status.DEGENERATE
    assert Status.OK not in statuses


def test_implausible_intrinsics_reasons():
    from selfcal.geometry import implausible_intrinsics

    size = (640, 480)
    assert implausible_intrinsics(intrinsics(800.0, (319.5, 239.5)), size) is None
    assert "focal length" in implausible_intrinsics(intrinsics(3.0, (1.0, 1.0)), size)
    assert "aspect" in implausible_intrinsics(intrinsics(800.0, (319.5, 239.5),
                                                         aspect=0.01), size)
    assert "skew" in implausible_intrinsics(intrinsics(800.0, (319.5, 239.5), skew=900.0),
                                            size)
    assert "principal point" in implausible_intrinsics(intrinsics(800.0, (5000.0, 0.0)), size)


# -- item 7: random matches support no model ------------------------------------------------

@pytest.mark.parametrize("method", ["lo-ransac", "magsac"])
@pytest.mark.parametrize("seed", range(4))
def test_random_matches_give_no_fundamental_or_homography(method, seed):
    g = np.random.default_rng(seed)
    x1 = g.uniform([0, 0], [640, 480], (400, 2))
    x2 = g.uniform([0, 0], [640, 480], (400, 2))
    iters = 1000  # the numpy loop runs to the limit on random data; a few suffice here
    r = estimate_fundamental(x1, x2, method=method, rng=seed, max_iterations=iters)
    assert r.status == Status.TOO_FEW_INLIERS and r.F is None
    if r.diagnostics.scores.get("log10_false_alarms") is not None:
        assert r.diagnostics.scores["log10_false_alarms"] > 0
    h = estimate_homography(x1, x2, method=method, rng=seed, max_iterations=iters)
    assert h.status == Status.TOO_FEW_INLIERS and h.H is None


def test_a_real_model_among_many_outliers_is_still_significant():
    scene = general_motion(0, num_points=100)
    g = np.random.default_rng(0)
    x1 = np.r_[add_noise(scene.project(0), 0.5, g), g.uniform([0, 0], [640, 480], (300, 2))]
    x2 = np.r_[add_noise(scene.project(1), 0.5, g), g.uniform([0, 0], [640, 480], (300, 2))]
    r = estimate_fundamental(x1, x2, method="lo-ransac", threshold=1.5, rng=0)
    assert r.status == Status.OK and r.inliers[:100].mean() > 0.5
    assert r.inliers[100:].mean() < 0.05
    assert r.diagnostics.scores["log10_false_alarms"] < -20


def test_false_alarms_formula():
    from selfcal.fundamental._ransac import log10_false_alarms

    # NFA = m (n - s) C(n, k) C(k, s) alpha^(k - s), by hand for n = 10, k = 9, s = 7
    expected = np.log10(3 * 3 * 10 * 36 * 0.01**2)
    assert log10_false_alarms(10, 9, 7, 3, 0.01) == pytest.approx(expected)
    assert log10_false_alarms(10, 7, 7, 3, 0.01) == np.inf


# -- item 8: a translating camera over a plane is not a rotating camera --------------------

def _plane_homographies(seed, K):
    g = np.random.default_rng(seed)
    n, d = np.array([0.0, 0.0, 1.0]), 5.0
    Hs = []
    for _ in range(int(g.integers(2, 5))):
        R = random_rotation(g, np.radians(10.0))
        t = g.normal(size=3) * g.uniform(0.2, 1.0)
        Hs.append(K @ (R + np.outer(t, n) / d) @ np.linalg.inv(K))
    return Hs


def test_translating_camera_over_a_plane_is_refused():
    """Once OK in most of these sets, with K errors above 20 %."""
    K = intrinsics(800.0, (319.5, 239.5))
    ok = 0
    for seed in range(60):
        cal = selfcal.calibrate_rotating(_plane_homographies(seed, K), image_size=(640, 480))
        if cal:
            ok += 1
            continue
        assert cal.status in (Status.DEGENERATE, Status.NOT_POSITIVE_DEFINITE,
                              Status.RANK_DEFICIENT)
        if cal.status == Status.DEGENERATE:
            assert (cal.diagnostics["rotation_deviation"] > ROTATION_TOL
                    or "possible camera" in cal.diagnostics.message)
    assert ok <= 1


def test_noisy_rotation_still_calibrates():
    for seed in range(10):
        trial = ma_protocol("X-Y-Z", 20.0, tr_ratio=0.0, noise=2.0, rng=seed)
        cal = selfcal.calibrate_rotating(trial.homographies(), image_size=(500, 500))
        assert cal.status == Status.OK
        assert cal.diagnostics["rotation_deviation"] < ROTATION_TOL
        assert intrinsics_error(trial.K, cal.K) < 15.0


def test_exact_rotation_has_zero_deviation():
    trial = ma_protocol("X-Y", 20.0, tr_ratio=0.0, rng=0)
    cal = selfcal.calibrate_rotating(trial.exact_homographies(), image_size=(500, 500))
    assert cal and cal.diagnostics["rotation_deviation"] < 1e-12


# -- crashes, silent NaN and misleading refusals ---------------------------------------------

@pytest.fixture(scope="module")
def perp():
    trial = ma_protocol("XY-YZ-ZX", 20.0, rng=0)
    return trial, trial.exact_fundamentals()


@pytest.mark.parametrize("factor", [1e300, 1e-300, 1e150, 1e-150])
def test_any_scale_of_F_gives_the_same_answer(perp, factor):
    trial, Fs = perp
    ref = selfcal.calibrate_kruppa(Fs, image_size=(500, 500))
    cal = selfcal.calibrate_kruppa([F * factor for F in Fs], image_size=(500, 500))
    assert cal.status == ref.status == Status.OK
    assert np.allclose(cal.K, trial.K, atol=1e-6)
    for F in Fs:
        a = selfcal.classify_motion(F, image_size=(500, 500))
        b = selfcal.classify_motion(F * factor, image_size=(500, 500))
        assert a.motion == b.motion
        assert count_kruppa_constraints(F * factor, trial.K).count == \
            count_kruppa_constraints(F, trial.K).count
        r = selfcal.renormalize_fundamental(F, "perpendicular")
        s = selfcal.renormalize_fundamental(F * factor, "perpendicular")
        assert np.all(np.isfinite(s.scales))
        assert np.allclose(np.array(s.scales) / factor, r.scales, rtol=1e-9)
        rows = selfcal.kruppa_equations(F * factor, scale=r.scales[0] * factor)
        assert np.allclose(rows, selfcal.kruppa_equations(F, scale=r.scales[0]), atol=1e-12)
        assert np.all(np.isfinite(sampson_error(F * factor, trial.observations[0],
                                                trial.observations[1])))


def test_huge_image_size_is_a_status_not_a_crash(perp):
    _, Fs = perp
    assert not selfcal.calibrate_kruppa(Fs, image_size=(1e300, 1e300))
    assert isinstance(selfcal.classify_motion(Fs[0], image_size=(1e300, 1e300)).status, Status)


def test_unrepresentable_kruppa_rows_are_input_errors(perp):
    _, Fs = perp
    with pytest.raises(InputError, match="scale"):
        selfcal.kruppa_equations(Fs[0], normalized=False, scale=1e200)
    with pytest.raises(InputError, match="scale"):
        selfcal.kruppa_equations(Fs[0], scale=1e-200)
    rows = selfcal.kruppa_equations(Fs[0] * 1e-12, scale=1e-12)  # "rank 1" once
    assert np.all(np.isfinite(rows))


def test_perpendicular_on_an_orbit_is_a_status(perp):
    scene = orbital_motion(6, 20.0, 0, elevation_deg=10.0)
    Fs = [scene.fundamental(i, j) for i, j in itertools.combinations(range(6), 2)]
    cal = selfcal.calibrate_kruppa(Fs, "perpendicular", image_size=(640, 480))
    assert not cal and cal.status == Status.DEGENERATE


@pytest.mark.parametrize("factor", [1e160, 1e-160, 1e300, 1e-300])
def test_rotating_any_scale_of_H(factor):
    trial = ma_protocol("X-Y", 20.0, tr_ratio=0.0, rng=0)
    Hs = [H * factor for H in trial.exact_homographies()]
    for size in ((500, 500), None):
        cal = selfcal.calibrate_rotating(Hs, image_size=size)
        assert cal.status == Status.OK
        assert np.allclose(cal.K, trial.K, atol=1e-6)


def test_singular_homography_is_input_error():
    with pytest.raises(InputError, match="singular"):
        selfcal.calibrate_rotating([np.eye(3), np.diag([1.0, 1.0, 0.0])])


@pytest.fixture(scope="module")
def matches():
    scene = general_motion(0, num_points=50)
    return scene.project(0), scene.project(1)


def test_huge_coordinates_are_input_errors(matches):
    x1, x2 = matches
    for call in (lambda: fundamental_8pt(x1 * 1e300, x2 * 1e300),
                 lambda: fundamental_7pt(x1[:7] * 1e300, x2[:7] * 1e300),
                 lambda: homography_dlt(x1 * 1e300, x2 * 1e300),
                 lambda: estimate_homography(x1, x2 * 1e300, "dlt"),
                 lambda: sampson_error(np.eye(3), x1 * 1e200, x2 * 1e200)):
        with pytest.raises(InputError, match="coordinates below"):
            call()


@pytest.mark.parametrize("offset", [1e10, 1e12])
def test_far_offset_matches_are_refused_not_wrong(matches, offset):
    x1, x2 = matches
    with pytest.raises(InputError, match="subtract a common offset"):
        estimate_fundamental(x1 + offset, x2 + offset, rng=0)
    with pytest.raises(InputError, match="subtract a common offset"):
        estimate_homography(x1 + offset, x1 * 1.1 + offset, rng=0)


def test_moderate_offset_still_works(matches):
    x1, x2 = matches
    r = estimate_fundamental(x1 + 1e6, x2 + 1e6, method="lo-ransac", rng=0)
    assert r.status == Status.OK and r.num_inliers == len(x1)


def test_tiny_F_sampson_is_finite(matches):
    x1, x2 = matches
    F = fundamental_8pt(x1, x2)
    assert np.allclose(sampson_error(F * 1e-300, x1, x2), sampson_error(F, x1, x2))


@pytest.mark.parametrize("bad", [
    np.zeros((50, 2), dtype=complex), np.zeros((50, 2), dtype=bool),
    np.full((50, 2), None, dtype=object), np.full((50, 2), "1.0")])
def test_non_real_dtypes_are_refused(matches, bad):
    x1, _ = matches
    with pytest.raises(InputError, match="expected numbers"):
        estimate_fundamental(x1, bad)
    with pytest.raises(InputError, match="expected numbers"):
        selfcal.classify_motion(bad[:3, :2].repeat(2, axis=1)[:, :3])


def test_object_arrays_of_numbers_are_numbers(matches):
    # numpy keeps Python integers beyond int64 as objects; such an array of numbers is read
    # as float64, exactly as the same values given as floats
    x1, x2 = matches
    r_obj = estimate_fundamental(x1.astype(object), x2.astype(object), rng=0)
    r_flt = estimate_fundamental(x1, x2, rng=0)
    assert r_obj.status == r_flt.status == Status.OK
    assert np.array_equal(r_obj.F, r_flt.F)
    # numpy's timedelta64 counts as an integer to Python, not to us (NaT became -9.2e18)
    for td in (np.timedelta64(5, "s"), np.timedelta64("NaT")):
        with pytest.raises(InputError, match="expected numbers"):
            estimate_fundamental(x1, np.array([[td, 1]] * len(x1), dtype=object))


def test_complex_F_is_refused(perp):
    _, Fs = perp
    with pytest.raises(InputError, match="complex"):
        selfcal.calibrate_kruppa([F + 0j for F in Fs])
    with pytest.raises(InputError, match="complex"):
        count_kruppa_constraints(Fs[0] + 0j, np.eye(3))
    with pytest.raises(InputError, match="scale"):
        selfcal.kruppa_equations(Fs[0], scale=1 + 0j)


def test_integer_points_and_opencv_layout_are_accepted(matches):
    x1, x2 = matches
    a = estimate_fundamental(np.round(x1).astype(int), np.round(x2).astype(int),
                             method="8pt")
    assert a.status == Status.OK
    b = fundamental_8pt(x1[:, None, :], x2[:, None, :])
    assert np.allclose(b, fundamental_8pt(x1, x2))
