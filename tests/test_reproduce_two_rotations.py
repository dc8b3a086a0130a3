"""Theorem 4 / Figure 2: calibration from two rotations by chirality, and the least-squares
forms of Newsam et al.'s linear system."""

from __future__ import annotations

import numpy as np
import pytest

from selfcal import InputError, Status, calibrate_kruppa, focal_lengths_from_fundamental
from selfcal.fundamental import fundamental_8pt
from selfcal.geometry import intrinsics_error
from selfcal.kruppa import calibrate_two_rotations
from selfcal.kruppa.chirality import chirality_counts
from selfcal.reproduce import Options
from selfcal.reproduce.ma import lines_points
from selfcal.reproduce.newsam import focal_least_squares, linear_8pt_unprojected, simple_intrinsics
from selfcal.reproduce.protocol import make_trial
from selfcal.simulation import Scene, add_noise, general_motion, ma_protocol

SIZE = (500, 500)
#: K error (%) of the middle of the chirality interval on Figure 2's rig, 90 line points.
LINES_TOL_PERCENT = 0.1
EXACT_FOCAL = 1e-9  # relative


def _rig(code: str, n: int, rng: np.random.Generator) -> tuple[Scene, list, list]:
    t = make_trial(code, 20.0, 1.0, 0.0, rng, Options(), num_points=3)
    s = t.scene
    scene = Scene(points=lines_points(n, rng, s), Ks=s.Ks, rotations=s.rotations,
                  translations=s.translations, image_size=SIZE)
    obs = [scene.project(i) for i in range(3)]
    return scene, [scene.fundamental(0, 1), scene.fundamental(0, 2)], [
        (obs[0], obs[1]), (obs[0], obs[2])]


def _run(Fs, pairs, motion="auto", **kw):
    return calibrate_two_rotations(Fs, [a for a, _ in pairs], [b for _, b in pairs], motion,
                                   image_size=SIZE, **kw)


@pytest.mark.parametrize("code", ["XX-YY", "XY-YZ"])
def test_kruppa_alone_is_rank_deficient_and_chirality_keeps_the_truth(code, rng):
    scene, Fs, pairs = _rig(code, 60, rng)
    assert calibrate_kruppa(Fs, image_size=SIZE).status == Status.RANK_DEFICIENT
    cal = _run(Fs, pairs, num_samples=180)
    assert cal.status == Status.OK, cal.diagnostics.message
    behind = sum(b for _, b in chirality_counts(scene.Ks[0], Fs, pairs))
    assert behind == cal.diagnostics.scores["min_behind"]  # the truth is never rejected
    assert len(cal.candidates) == 3
    assert cal.diagnostics.scores["num_feasible"] < cal.diagnostics.scores[
        "num_positive_definite"]


def test_figure2_rig_pins_the_calibration_down(rng):
    scene, Fs, pairs = _rig("XX-YY", 90, rng)
    cal = _run(Fs, pairs, "parallel", num_samples=180)
    assert cal
    assert intrinsics_error(scene.Ks[0], cal.K) < LINES_TOL_PERCENT
    assert cal.diagnostics.scores["interval_spread_percent"] < LINES_TOL_PERCENT * 10


def test_more_line_points_narrow_the_interval():
    """On average over three rigs: one rig's interval at 9 points can be narrow by luck
    (seed 5 gives 0.35 % at 9 points, 0.38 % at 90), so the claim is about the mean."""
    spreads = []
    for n in (9, 200):
        one = []
        for seed in (5, 6, 7):
            _, Fs, pairs = _rig("XX-YY", n, np.random.default_rng(seed))
            one.append(_run(Fs, pairs, "parallel", num_samples=180).diagnostics.scores[
                "interval_spread_percent"])
        spreads.append(np.mean(one))
    assert spreads[1] < spreads[0]


def test_parallel_rotation_axes_are_rank_deficient():
    t = ma_protocol("XX-XX", 20.0, 1.0, 0.0, 0, motions=[("X", "X"), ("X", "X")])
    obs = t.observations
    cal = _run(t.exact_fundamentals(), [(obs[0], obs[1]), (obs[0], obs[2])], "parallel")
    assert cal.status == Status.RANK_DEFICIENT
    assert "not independent" in cal.diagnostics.message


def test_general_motion_is_reported_not_guessed():
    # axes at 45 degrees to the translations: neither parallel nor perpendicular
    t = ma_protocol("phi", 20.0, 1.0, 0.0, 0, motions=[((1, 0, 0), (1, 1, 0)),
                                                       ((0, 1, 0), (0, 1, 1))])
    obs = t.observations
    cal = _run(t.exact_fundamentals(), [(obs[0], obs[1]), (obs[0], obs[2])])
    assert cal.status == Status.DEGENERATE and "GENERAL" in cal.diagnostics.message


def test_bad_input_raises():
    t = ma_protocol("XX-YY", 20.0, 1.0, 0.0, 0)
    Fs, obs = t.exact_fundamentals(), t.observations
    with pytest.raises(InputError, match="exactly two"):
        calibrate_two_rotations(Fs + Fs[:1], [obs[0]] * 3, [obs[1]] * 3)
    with pytest.raises(InputError, match="x1, x2"):
        calibrate_two_rotations(Fs, obs[0], obs[1])
    with pytest.raises(InputError, match="motion"):
        calibrate_two_rotations(Fs, [obs[0]] * 2, [obs[1], obs[2]], "general")
    with pytest.raises(InputError, match="num_samples"):
        calibrate_two_rotations(Fs, [obs[0]] * 2, [obs[1], obs[2]], num_samples=4)


def _two_focal_scene(noise: float, rng: np.random.Generator):
    f1, f2, pp1, pp2 = 800.0, 1100.0, (330.0, 235.0), (310.0, 250.0)
    s = general_motion(rng, num_points=50, K1=simple_intrinsics(f1, pp1),
                       K2=simple_intrinsics(f2, pp2))
    return (f1, f2, pp1, pp2, add_noise(s.project(0), noise, rng),
            add_noise(s.project(1), noise, rng))


@pytest.mark.parametrize("total", [False, True])
def test_least_squares_forms_are_exact_on_noise_free_data(total, rng):
    f1, f2, pp1, pp2, x1, x2 = _two_focal_scene(0.0, rng)
    est = focal_least_squares(linear_8pt_unprojected(x1, x2), pp1, pp2, 640.0, total)
    np.testing.assert_allclose(est, (f1, f2), rtol=EXACT_FOCAL)


def test_least_squares_equals_eq26_on_rank_two_f(rng):
    """On a rank-2 F the extra equations of (23) vanish: LS, TLS and (26) coincide."""
    _, _, pp1, pp2, x1, x2 = _two_focal_scene(1.0, rng)
    F = fundamental_8pt(x1, x2)
    r = focal_lengths_from_fundamental(F, pp1, pp2)
    for total in (False, True):
        np.testing.assert_allclose(focal_least_squares(F, pp1, pp2, 640.0, total),
                                   (r.f1, r.f2), rtol=1e-7)
