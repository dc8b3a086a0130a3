"""calibrate_kruppa and select_by_chirality: exact recovery on noise-free data for every
motion class, each failure status, Theorem 4 (chirality), invariances, input validation,
and seeded noise tests."""

from __future__ import annotations

import numpy as np
import pytest

import selfcal
from selfcal import InputError, Status
from selfcal.geometry import (
    image_transform,
    intrinsics,
    intrinsics_error,
    is_positive_definite,
    rotation_about,
    sym_from_vec,
    vec_from_sym,
)
from selfcal.simulation import ma_protocol, motion_sequence
from selfcal.simulation.scene import Scene

K_TOL = 1e-8  # relative Frobenius error of K on exact data (the 1e-8)
NOISE_MEAN_ERR_PARALLEL = 2.5  # % at 1 px, 20 trials (benchmark: 1.19 % over 100 trials)
NOISE_MEAN_ERR_PERPENDICULAR = 5.0  # % at 1 px, 30 degrees (benchmark: 2.43 % over 100)
IMAGE = (500, 500)
K_GENERAL = intrinsics(620.0, (290.0, 210.0), aspect=1.08, skew=4.0)


def _err(K_true, K):
    return np.linalg.norm(K - K_true) / np.linalg.norm(K_true)


def _general_Fs(rng, K=K_GENERAL, n=3, angle=25.0):
    motions = [(rng.normal(size=3), rng.normal(size=3)) for _ in range(n)]
    scene = motion_sequence(motions, angle, 1.0, rng, K=K, image_size=(640, 480))
    return [scene.fundamental(0, k) for k in range(1, n + 1)], scene


def _orbit(axes, centre, angle=20.0, K=None, num_points=40, rng=0):
    """Views 1.. rotate about axes through ``centre`` (orbital: rotation axis perpendicular
    to the translation); returns the scene and its pairwise Fs."""
    K = intrinsics(250.0, (250.0, 250.0)) if K is None else K
    poses = [(np.eye(3), np.zeros(3))]
    for a in axes:
        R = rotation_about(a, np.radians(angle))
        poses.append((R, (np.eye(3) - R) @ centre))
    g = np.random.default_rng(rng)
    X = centre + g.uniform(-50, 50, size=(num_points, 3))
    return Scene(points=X, Ks=(K,) * len(poses), rotations=tuple(p[0] for p in poses),
                 translations=tuple(p[1] for p in poses), image_size=IMAGE)


# -- exact recovery -----------------------------------------------------------------------

@pytest.mark.parametrize("motion", ["parallel", "auto"])
def test_parallel_exact(motion):
    trial = ma_protocol("XX-YY-ZZ", 20.0, rng=11)
    cal = selfcal.calibrate_kruppa(trial.exact_fundamentals(), motion, image_size=IMAGE)
    assert cal and cal.status == Status.OK
    assert _err(trial.K, cal.K) < K_TOL
    d = cal.diagnostics
    assert d["method"] == "linear-parallel"
    assert d["motion_classes"] == ["PARALLEL"] * 3
    assert d["constraints_per_F"] == [2, 2, 2] and d["numerical_rank"] == 5
    assert cal.candidates[0].residual < 1e-12 and d.message


@pytest.mark.parametrize("code,angle", [("XY-YZ-ZX", 20.0), ("XY-YZ-ZX", 30.0),
                                        ("XZ-YX-ZY", 20.0)])
def test_perpendicular_exact(code, angle):
    trial = ma_protocol(code, angle, rng=12)
    cal = selfcal.calibrate_kruppa(trial.exact_fundamentals(), "perpendicular",
                                   image_size=IMAGE)
    assert cal and _err(trial.K, cal.K) < K_TOL
    d = cal.diagnostics
    assert d["num_combinations"] == 8  # 2^3 eigenvalue choices (Comment 3)
    assert 1 <= d["num_positive_definite"] <= 8
    assert len(cal.candidates) == d["num_positive_definite"]
    # only the true combination solves the equations exactly (Theorem 1)
    assert cal.candidates[0].residual < 1e-12
    assert all(c.residual > 1e-6 for c in cal.candidates[1:])
    assert d["eigenvalue_choice"] == d["horizon_choice"]


def test_perpendicular_exact_with_general_intrinsics(rng):
    motions = []
    for _ in range(3):
        u = rng.normal(size=3)
        motions.append((u, np.cross(u, rng.normal(size=3))))
    scene = motion_sequence(motions, 25.0, 1.0, rng, K=K_GENERAL, image_size=(640, 480))
    Fs = [scene.fundamental(0, k) for k in (1, 2, 3)]
    for selection in ("enumerate", "horizon"):
        cal = selfcal.calibrate_kruppa(Fs, image_size=(640, 480),
                                       eigenvalue_selection=selection)
        assert cal.diagnostics["method"] == "linear-perpendicular"
        assert _err(K_GENERAL, cal.K) < K_TOL


def test_mixed_parallel_and_perpendicular_exact():
    trial = ma_protocol("XX-XY-YZ-ZZ", 20.0, rng=13)
    cal = selfcal.calibrate_kruppa(trial.exact_fundamentals(), image_size=IMAGE)
    assert cal.diagnostics["method"] == "linear-mixed"
    assert cal.diagnostics["motion_classes"] == ["PARALLEL", "PERPENDICULAR",
                                                 "PERPENDICULAR", "PARALLEL"]
    assert cal.diagnostics["num_combinations"] == 4
    assert _err(trial.K, cal.K) < K_TOL


def test_general_motion_nonlinear_from_perturbed_start(rng):
    Fs, _ = _general_Fs(rng)
    K0 = K_GENERAL * np.array([[1.15, 0, 1.08], [0, 0.9, 0.93], [0, 0, 1]])
    cal = selfcal.calibrate_kruppa(Fs, "general", image_size=(640, 480), K0=K0, num_starts=0)
    assert cal and _err(K_GENERAL, cal.K) < K_TOL
    d = cal.diagnostics
    assert d["method"] == "nonlinear" and d["converged"]
    k0 = next(s for s in d["starts"] if s["start"] == "K0")
    assert k0["converged"] and k0["cost"] < 1e-12
    assert d["constraints_per_F"] == [2, 2, 2] and d["numerical_rank"] == 5


def test_auto_chooses_nonlinear_for_general_motion_and_says_why(rng):
    Fs, _ = _general_Fs(rng)
    cal = selfcal.calibrate_kruppa(Fs, image_size=(640, 480))
    assert cal.diagnostics["method"] == "nonlinear"
    assert "general motion" in cal.diagnostics["reason"]
    assert _err(K_GENERAL, cal.K) < K_TOL


def test_more_than_three_matrices(rng):
    trial = ma_protocol("XX-YY-ZZ-XX-YY", 15.0, rng=14)
    cal = selfcal.calibrate_kruppa(trial.exact_fundamentals(), image_size=IMAGE)
    assert _err(trial.K, cal.K) < K_TOL and cal.diagnostics["constraint_count"] == 10


def test_greedy_search_when_too_many_combinations():
    trial = ma_protocol("XY-YZ-ZX-XZ", 25.0, rng=15)
    cal = selfcal.calibrate_kruppa(trial.exact_fundamentals(), "perpendicular",
                                   image_size=IMAGE, max_combinations=4)
    assert "greedy" in cal.diagnostics["combinations_note"]
    assert cal.diagnostics["num_combinations"] < 16
    assert _err(trial.K, cal.K) < K_TOL


# -- invariances --------------------------------------------------------------------------

def test_scale_and_sign_of_each_F_do_not_matter(rng):
    trial = ma_protocol("XY-YZ-ZX", 25.0, rng=16)
    Fs = trial.exact_fundamentals()
    scaled = [F * s for F, s in zip(Fs, (-3.0, 1e-3, 7e4))]
    a = selfcal.calibrate_kruppa(Fs, image_size=IMAGE)
    b = selfcal.calibrate_kruppa(scaled, image_size=IMAGE)
    assert np.allclose(a.K, b.K, rtol=K_TOL, atol=K_TOL * 250)


def test_without_image_size_the_estimated_preconditioner_is_exact_too():
    for code, motion in (("XX-YY-ZZ", "parallel"), ("XY-YZ-ZX", "perpendicular")):
        trial = ma_protocol(code, 20.0, rng=17)
        cal = selfcal.calibrate_kruppa(trial.exact_fundamentals(), motion)
        assert _err(trial.K, cal.K) < K_TOL


def test_swapping_the_images_gives_the_same_K():
    trial = ma_protocol("XX-YY-ZZ", 20.0, rng=18)
    Fs = [F.T for F in trial.exact_fundamentals()]  # x1^T F^T x2 = 0: the inverse motion
    cal = selfcal.calibrate_kruppa(Fs, image_size=IMAGE)
    assert _err(trial.K, cal.K) < K_TOL


# -- failures as statuses -----------------------------------------------------------------

def test_two_orbital_motions_are_rank_deficient_with_the_count():
    """Figure 1: two orbital motions give at most 2 + 2 = 4 < 5 constraints."""
    scene = _orbit([[1, 0, 0], [0, 1, 0]], np.array([0.0, 0.0, 250.0]))
    Fs = [scene.fundamental(0, 1), scene.fundamental(0, 2)]
    for motion in ("auto", "perpendicular", "general"):
        cal = selfcal.calibrate_kruppa(Fs, motion, image_size=IMAGE)
        assert cal.status == Status.RANK_DEFICIENT and not cal and cal.K is None
        assert cal.diagnostics["constraint_count"] == 4
        assert "4" in cal.diagnostics.message and "< 5" in cal.diagnostics.message


def test_all_pairs_of_an_orbit_about_one_centre_stay_rank_deficient():
    """Figure 1 claims 2 + 2 + 2 >= 5 renormalized constraints from the three views; every
    F of an orbit about a common centre c also admits w + a (K c)(K c)^T, so the stacked
    system has rank 4 (measured; see docs/kruppa.md)."""
    scene = _orbit([[1, 0, 0], [0, 1, 0]], np.array([0.0, 0.0, 250.0]))
    Fs = [scene.fundamental(0, 1), scene.fundamental(0, 2), scene.fundamental(1, 2)]
    cal = selfcal.calibrate_kruppa(Fs, image_size=IMAGE)
    assert cal.diagnostics["motion_classes"] == ["PERPENDICULAR"] * 3
    assert cal.status == Status.RANK_DEFICIENT
    assert cal.diagnostics["numerical_rank"] == 4
    # the one-parameter family that solves every normalized equation
    K = scene.Ks[0]
    p = K @ np.array([0.0, 0.0, 1.0])
    T = image_transform(IMAGE)
    for a in (0.3, 2.0):
        w = T @ (K @ K.T + a * np.outer(p, p)) @ T.T
        for F in Fs:
            Fp = np.linalg.inv(T).T @ F @ np.linalg.inv(T)
            scales = selfcal.renormalize_fundamental(Fp, "perpendicular").scales
            res = min(np.linalg.norm(selfcal.kruppa_equations(Fp, scale=s) @ vec_from_sym(w))
                      for s in scales)
            assert res < 1e-12 * np.linalg.norm(w)


def test_nonlinear_reports_rank_deficiency_of_the_critical_orbit():
    scene = _orbit([[1, 0, 0], [0, 1, 0]], np.array([0.0, 0.0, 250.0]))
    Fs = [scene.fundamental(0, 1), scene.fundamental(0, 2), scene.fundamental(1, 2)]
    cal = selfcal.calibrate_kruppa(Fs, "general", image_size=IMAGE)
    assert cal.status == Status.RANK_DEFICIENT and cal.diagnostics["numerical_rank"] == 4


def test_degenerate_Fs_are_excluded_and_reported():
    trial = ma_protocol("XX-YY-ZZ", 20.0, rng=19)
    skew = np.array([[0.0, -1.0, 0.3], [1.0, 0.0, -2.0], [-0.3, 2.0, 0.0]])
    Fs = trial.exact_fundamentals() + [skew]
    cal = selfcal.calibrate_kruppa(Fs, image_size=IMAGE)
    assert cal and cal.diagnostics["excluded"] == [3]
    assert cal.diagnostics["motion_classes"][3] == "PURE_ROTATION_OR_DEGENERATE"
    assert "excluded" in cal.diagnostics["reason"]
    assert _err(trial.K, cal.K) < K_TOL


def test_all_degenerate_is_DEGENERATE():
    skew = np.array([[0.0, -1.0, 0.3], [1.0, 0.0, -2.0], [-0.3, 2.0, 0.0]])
    cal = selfcal.calibrate_kruppa([skew, 2 * skew.T, skew + 1e-14], image_size=IMAGE)
    assert cal.status == Status.DEGENERATE and cal.K is None
    assert "calibrate_rotating" in cal.diagnostics.message


def test_too_few_after_excluding_degenerate_is_DEGENERATE():
    trial = ma_protocol("XX-YY-ZZ", 20.0, rng=20)
    skew = np.array([[0.0, -1.0, 0.3], [1.0, 0.0, -2.0], [-0.3, 2.0, 0.0]])
    for motion in ("auto", "general"):
        # 2 + 2 < 5 once the skew F is excluded; it is the degenerate F that is missing
        cal = selfcal.calibrate_kruppa(trial.exact_fundamentals()[:2] + [skew], motion,
                                       image_size=IMAGE)
        assert cal.status == Status.DEGENERATE and cal.K is None
        assert "excluded" in cal.diagnostics.message
    # two good F and nothing excluded: rank deficient, not degenerate
    cal = selfcal.calibrate_kruppa(trial.exact_fundamentals()[:2], image_size=IMAGE)
    assert cal.status == Status.RANK_DEFICIENT


def test_not_positive_definite():
    """Perpendicular renormalization of general motions (seed pinned: one of the few of
    seeds 0..59 for which no combination of the scales is positive definite)."""
    g = np.random.default_rng(18)
    motions = [(g.normal(size=3), g.normal(size=3)) for _ in range(3)]
    scene = motion_sequence(motions, 25.0, 1.0, g, K=K_GENERAL)
    Fs = [scene.fundamental(0, k) for k in (1, 2, 3)]
    cal = selfcal.calibrate_kruppa(Fs, "perpendicular", image_size=(640, 480))
    assert cal.status == Status.NOT_POSITIVE_DEFINITE and cal.K is None
    assert cal.diagnostics["num_positive_definite"] == 0 and cal.candidates == ()
    assert "positive definite" in cal.diagnostics.message


def test_not_converged(rng):
    Fs, _ = _general_Fs(rng)
    cal = selfcal.calibrate_kruppa(Fs, "general", image_size=(640, 480), max_nfev=1)
    assert cal.status == Status.NOT_CONVERGED and cal.K is None
    assert not cal.diagnostics["converged"]
    assert all(not s["converged"] for s in cal.diagnostics["starts"])


# -- chirality (Theorem 4, Comment 4) -----------------------------------------------------

def test_theorem4_wrong_kruppa_solutions_put_points_behind():
    """Two parallel motions leave a one-parameter family of exact Kruppa solutions; far
    members push a plane through the point cloud (points behind), near ones do not."""
    trial = ma_protocol("XX-YY-ZZ", 20.0, rng=0, num_points=200)
    Fs = trial.exact_fundamentals()[:2]
    obs = trial.observations
    T = image_transform(IMAGE)
    Ti = np.linalg.inv(T)
    rows = []
    for F in Fs:
        Fp = Ti.T @ F @ Ti
        rows.append(selfcal.kruppa_equations(
            Fp, scale=selfcal.renormalize_fundamental(Fp).scales[0]))
    _, s, Vt = np.linalg.svd(np.vstack(rows))
    assert s[-1] < 1e-12 * s[0] and s[-2] < 1e-12 * s[0] and s[-3] > 1e-3 * s[0]
    w0 = vec_from_sym(T @ trial.K @ trial.K.T @ T.T)
    w0 /= np.linalg.norm(w0)
    other = Vt[-1] - (Vt[-1] @ w0) * w0
    other /= np.linalg.norm(other)
    cands = []
    for t in (0.0, -0.5, 0.5, 0.05):
        w = sym_from_vec(w0 + t * other)
        assert is_positive_definite(w)
        Kc = np.linalg.solve(T, selfcal.geometry.intrinsics_from_diac(w))
        cands.append(Kc / Kc[2, 2])
    res = selfcal.select_by_chirality(cands, [obs[0], obs[0]], [obs[1], obs[2]], Fs)
    assert res and _err(trial.K, res.K) < K_TOL
    behind = res.diagnostics["num_behind"]
    assert behind[0] == 0 and behind[1] > 10 and behind[2] > 10
    assert behind[3] == 0  # Comment 4: its plane N misses the points: not rejected
    assert res.diagnostics["passes"] == [True, False, False, True]


def test_select_by_chirality_none_pass_is_a_status():
    trial = ma_protocol("XX-YY-ZZ", 20.0, rng=0, num_points=200)
    obs, F = trial.observations, trial.exact_fundamentals()[1]
    bad = trial.K * np.array([[1.0], [0.2], [1.0]])
    res = selfcal.select_by_chirality([bad], obs[0], obs[2], F)
    if res.candidates[0].info["num_behind"] == 0:
        pytest.fail("expected the distorted K to put points behind")
    assert res.status == Status.DEGENERATE and res.K is None and not res


def test_calibrate_with_matches_ranks_by_chirality():
    trial = ma_protocol("XY-YZ-ZX", 30.0, rng=21)
    obs = trial.observations
    matches = [(obs[0], obs[k]) for k in (1, 2, 3)]
    cal = selfcal.calibrate_kruppa(trial.exact_fundamentals(), image_size=IMAGE,
                                   matches=matches)
    assert _err(trial.K, cal.K) < K_TOL
    best = cal.candidates[0]
    assert best.info["num_behind"] == 0 and best.info["passes"]
    assert "chirality" in cal.diagnostics.scores


def test_select_by_chirality_estimates_F_when_not_given():
    trial = ma_protocol("XY-YZ-ZX", 30.0, rng=22)
    obs = trial.observations
    res = selfcal.select_by_chirality([trial.K], obs[0], obs[1])
    assert res and res.candidates[0].info["num_behind"] == 0


# -- input validation ---------------------------------------------------------------------

def test_input_errors():
    Fs = ma_protocol("XX-YY-ZZ", 20.0, rng=0).exact_fundamentals()
    with pytest.raises(InputError, match="at least 2"):
        selfcal.calibrate_kruppa(Fs[:1])
    with pytest.raises(InputError):
        selfcal.calibrate_kruppa([np.zeros((3, 4))] * 3)
    with pytest.raises(InputError, match="NaN"):
        selfcal.calibrate_kruppa(Fs[:2] + [np.full((3, 3), np.nan)])
    with pytest.raises(InputError, match="zero"):
        selfcal.calibrate_kruppa(Fs[:2] + [np.zeros((3, 3))])
    with pytest.raises(InputError, match="motion"):
        selfcal.calibrate_kruppa(Fs, "orbital")
    with pytest.raises(InputError, match="eigenvalue_selection"):
        selfcal.calibrate_kruppa(Fs, eigenvalue_selection="largest")
    with pytest.raises(InputError, match="matches"):
        selfcal.calibrate_kruppa(Fs, matches=[(np.zeros((9, 2)), np.zeros((9, 2)))])
    with pytest.raises(InputError, match="image_size"):
        selfcal.calibrate_kruppa(Fs, image_size=(500,))
    with pytest.raises(InputError):
        selfcal.calibrate_kruppa(Fs, rng="seed")


def test_select_by_chirality_input_errors():
    trial = ma_protocol("XX-YY-ZZ", 20.0, rng=0)
    obs, Fs = trial.observations, trial.exact_fundamentals()
    with pytest.raises(InputError, match="candidates"):
        selfcal.select_by_chirality([], obs[0], obs[1], Fs[0])
    with pytest.raises(InputError, match="one F per image pair"):
        selfcal.select_by_chirality([trial.K], obs[0], obs[1], Fs[:2])
    with pytest.raises(InputError, match="min_fraction"):
        selfcal.select_by_chirality([trial.K], obs[0], obs[1], Fs[0], min_fraction=0)
    with pytest.raises(InputError):
        selfcal.select_by_chirality([trial.K], obs[0][:5], obs[1][:5], Fs[0])


# -- noise (seeded) -----------------------------------------------------------------------

@pytest.mark.slow
def test_parallel_noise_within_target():
    g = np.random.default_rng(20010411)
    errs = []
    for _ in range(20):
        trial = ma_protocol("XX-YY-ZZ", 20.0, noise=1.0, rng=g)
        cal = selfcal.calibrate_kruppa(trial.fundamentals(), "parallel", image_size=IMAGE)
        errs.append(intrinsics_error(trial.K, cal.K) if cal else np.inf)
    assert np.mean(errs) < NOISE_MEAN_ERR_PARALLEL


@pytest.mark.slow
def test_perpendicular_noise_within_target():
    g = np.random.default_rng(20010412)
    errs = []
    for _ in range(20):
        trial = ma_protocol("XY-YZ-ZX", 30.0, noise=1.0, rng=g)
        cal = selfcal.calibrate_kruppa(trial.fundamentals(), "perpendicular",
                                       image_size=IMAGE)
        errs.append(intrinsics_error(trial.K, cal.K) if cal else np.inf)
    assert np.mean(errs) < NOISE_MEAN_ERR_PERPENDICULAR
