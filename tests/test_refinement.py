"""Tests of selfcal.refinement: bundle adjustment, covariance, focal lengths from matches."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize._numdiff import approx_derivative

import selfcal
from selfcal import Calibration, InputError, Status
from selfcal.geometry import (
    axis_angle_from_rotation,
    image_center,
    intrinsics,
    intrinsics_error,
    rotation_from_axis_angle,
)
from selfcal.refinement import estimate_focal_lengths, refine_calibration, tracks_from_views
from selfcal.refinement._bundle import Problem, intrinsics_model
from selfcal.refinement._init import triangulate_tracks
from selfcal.refinement._two_view import TwoViewProblem
from selfcal.simulation import (
    Scene,
    add_outliers,
    general_motion,
    ma_protocol,
    orbital_motion,
    planar_scene,
    pure_rotation,
    pure_translation,
    verging_stereo_head,
)
from selfcal.tracks import as_tracks

# ---- tolerances, in one place ------------------------------------------------------------
#: Noise-free data: relative error of refined intrinsics.
EXACT_REL = 1e-7
#: Noise-free data: reprojection RMS (px) at the solution.
EXACT_RMS = 1e-6
#: Analytic vs central finite-difference Jacobian, relative to its largest entry.
JACOBIAN_REL = 1e-6
#: The points-eliminated and the sparse solvers: relative agreement of f and of its std.
SOLVERS_F_REL = 1e-4
SOLVERS_STD_REL = 1e-2
#: With 30 % outliers: fraction of true inliers kept, and of outliers accepted (an outlier
#: that happens to lie on its epipolar line is indistinguishable from an inlier).
MIN_INLIER_RECALL = 0.97
MAX_OUTLIER_ACCEPTANCE = 0.05
#: A noisy estimate must be within this many of its own standard deviations of the truth.
MAX_SIGMAS = 4.0
#: Std growth from the farthest to the nearest configuration of a degeneracy sweep.
MIN_STD_GROWTH = 10.0

F_TRUE = 800.0
PP = (320.0, 240.0)


def wide_scene(rng, num_points=100, **kw):
    """General two-view motion well away from the shared-focal degeneracy."""
    return general_motion(rng, num_points=num_points, depth_range=(2.0, 6.0), baseline=(2.0, 3.0),
                          jitter_deg=25.0, **kw)


def scene_poses(scene):
    return list(zip(scene.rotations, scene.translations))


def rotation_angle(R):
    return axis_angle_from_rotation(R)[1]


# ---- noise-free recovery ------------------------------------------------------------------
@pytest.mark.parametrize("solver", ["reduced", "sparse"])
def test_exact_two_view_shared_focal(rng, solver):
    scene = wide_scene(rng)
    obs = scene.observations(0.0)
    cal = refine_calibration(obs, intrinsics(1.1 * F_TRUE, PP), model="f", solver=solver)
    assert cal, cal.diagnostics.message
    assert cal.K[0, 0] == pytest.approx(F_TRUE, rel=EXACT_REL)
    assert cal.rms_error < EXACT_RMS
    R_true, t_true = scene.relative_pose(0, 1)
    R, t = cal.poses[1]
    assert rotation_angle(R @ R_true.T) < 1e-7
    assert np.linalg.norm(t) == pytest.approx(1.0)
    assert np.allclose(t, t_true / np.linalg.norm(t_true), atol=1e-7)
    # points up to the scale of the gauge
    s = np.linalg.norm(t_true)
    assert np.allclose(cal.points * s, scene.points, rtol=1e-6, atol=1e-6)
    assert cal.parameter_names == ("f",)
    assert cal.diagnostics.scores["solver"] == solver


def test_exact_two_view_two_focal_lengths(rng):
    K1, K2 = intrinsics(F_TRUE, PP), intrinsics(1.3 * F_TRUE, (300.0, 250.0))
    scene = wide_scene(rng, K1=K1, K2=K2)
    obs = scene.observations(0.0)
    init = {"Ks": [intrinsics(0.9 * F_TRUE, PP), intrinsics(1.2 * F_TRUE, (300.0, 250.0))]}
    cal = refine_calibration(obs, init, model="f1f2")
    assert cal, cal.diagnostics.message
    assert cal.parameter_names == ("f1", "f2")
    assert cal.Ks[0][0, 0] == pytest.approx(F_TRUE, rel=EXACT_REL)
    assert cal.Ks[1][0, 0] == pytest.approx(1.3 * F_TRUE, rel=EXACT_REL)
    assert np.allclose(cal.Ks[1][:2, 2], (300.0, 250.0))  # principal points held


@pytest.mark.parametrize("solver", ["auto", "sparse"])
@pytest.mark.parametrize("model", ["f+pp", "full"])
def test_exact_multiview_intrinsics(rng, model, solver):
    trial = ma_protocol("XY-YZ-ZX", angle_deg=30.0, noise=0.0, rng=rng)
    K0 = intrinsics(270.0, (240.0, 262.0), aspect=0.95 if model == "full" else 1.0)
    cal = refine_calibration(trial.observations, K0, model=model, solver=solver)
    assert cal, cal.diagnostics.message
    assert np.allclose(cal.K, trial.K, rtol=EXACT_REL, atol=EXACT_REL * 250)
    assert cal.rms_error < EXACT_RMS
    assert cal.diagnostics.scores["motion"] == "general"
    # the default eliminates the points at every size (faster from 44 parameters up)
    assert cal.diagnostics.scores["solver"] == ("reduced" if solver == "auto" else "sparse")
    for v in range(1, trial.scene.num_views):
        R_true, _ = trial.scene.relative_pose(0, v)
        assert rotation_angle(cal.poses[v][0] @ R_true.T) < 1e-7


def test_exact_pure_rotation(rng):
    trial = ma_protocol("X-Y", angle_deg=20.0, tr_ratio=0.0, noise=0.0, rng=rng)
    cal = refine_calibration(trial.observations, intrinsics(230.0, (260.0, 240.0)),
                             model="full")
    assert cal, cal.diagnostics.message
    scores = cal.diagnostics.scores
    assert scores["motion"] == "rotation" and scores["points_are_directions"]
    assert np.allclose(cal.K, trial.K, rtol=EXACT_REL, atol=EXACT_REL * 250)
    assert np.allclose(np.linalg.norm(cal.points, axis=1), 1.0)
    rays = trial.scene.points / np.linalg.norm(trial.scene.points, axis=1, keepdims=True)
    assert np.allclose(cal.points, rays, atol=1e-7)
    for _, t in cal.poses:
        assert np.all(t == 0)


#: the default principal point of estimate_focal_lengths for a 640x480 image (not PP, so
#: that a wrong default, (w/2, h/2), would fail the exact tests)
CENTRE = image_center((640, 480))


def test_exact_estimate_focal_lengths(rng):
    scene = wide_scene(rng, num_points=60, K1=intrinsics(F_TRUE, CENTRE))
    x1, x2 = scene.observations(0.0)
    res = estimate_focal_lengths(x1, x2, image_size=scene.image_size, rng=rng)
    assert res, res.diagnostics.message
    assert res.f == pytest.approx(F_TRUE, rel=EXACT_REL)
    assert res.f1 == res.f2 == res.f
    assert res.f_std < 1e-6 * F_TRUE
    assert res.inliers.all()
    assert res.diagnostics.scores["initialization"] == "closed-form newsam"
    F_true = scene.fundamental(0, 1)
    assert min(np.abs(res.F - F_true).max(), np.abs(res.F + F_true).max()) < 1e-8


def test_exact_two_focal_estimate(rng):
    K2 = intrinsics(1.25 * F_TRUE, CENTRE)
    scene = wide_scene(rng, num_points=60, K1=intrinsics(F_TRUE, CENTRE), K2=K2)
    x1, x2 = scene.observations(0.0)
    res = estimate_focal_lengths(x1, x2, shared_focal=False, image_size=scene.image_size, rng=rng)
    assert res, res.diagnostics.message
    assert res.f is None
    assert res.f1 == pytest.approx(F_TRUE, rel=EXACT_REL)
    assert res.f2 == pytest.approx(1.25 * F_TRUE, rel=EXACT_REL)
    assert res.f1_std is not None and res.f2_std is not None


# ---- the two solvers and the Jacobians ----------------------------------------------------
def test_reduced_and_sparse_solvers_agree(rng):
    scene = wide_scene(rng, num_points=80)
    obs = scene.observations(1.0, rng)
    kw = {"model": "f", "loss": "linear"}
    a = refine_calibration(obs, intrinsics(1.05 * F_TRUE, PP), solver="reduced", **kw)
    b = refine_calibration(obs, intrinsics(1.05 * F_TRUE, PP), solver="sparse", **kw)
    assert a and b
    assert a.K[0, 0] == pytest.approx(b.K[0, 0], rel=SOLVERS_F_REL)
    assert a.std["f"] == pytest.approx(b.std["f"], rel=SOLVERS_STD_REL)
    assert a.rms_error == pytest.approx(b.rms_error, rel=1e-5)
    assert a.diagnostics.scores["dof"] == b.diagnostics.scores["dof"]


def test_multiview_reduced_and_sparse_solvers_agree(rng):
    """Variable projection (points re-estimated per camera update) = the full problem."""
    trial = ma_protocol("XY-YZ-ZX", 30.0, noise=1.0, rng=rng, num_points=30)
    K0 = intrinsics(260.0, (245.0, 255.0))
    a = refine_calibration(trial.observations, K0, model="full", solver="sparse")
    b = refine_calibration(trial.observations, K0, model="full", solver="reduced")
    assert a and b
    assert b.diagnostics.scores["solver"] == "reduced"
    assert np.allclose(a.K, b.K, rtol=SOLVERS_F_REL)
    for name in a.parameter_names:
        assert a.std[name] == pytest.approx(b.std[name], rel=SOLVERS_STD_REL)
    assert a.rms_error == pytest.approx(b.rms_error, rel=1e-6)


def test_large_problems_use_the_reduced_solver(rng):
    scene = orbital_motion(5, 20.0, rng, num_points=120, elevation_deg=10.0)
    obs = scene.observations(0.0)
    # orbital motion rotates about one axis: the principal point is not determined, f is
    cal = refine_calibration(obs, intrinsics(840.0, PP), model="f")
    assert cal, cal.diagnostics.message
    assert cal.diagnostics.scores["solver"] == "reduced"
    assert cal.K[0, 0] == pytest.approx(F_TRUE, rel=EXACT_REL)


def _problem(scene, obs, model, rotation_only=False):
    V, N = scene.num_views, scene.num_points
    view = np.repeat(np.arange(V), N)
    point = np.tile(np.arange(N), V)
    R = np.stack(scene.rotations)
    t = np.stack(scene.translations)
    X = scene.points if rotation_only else np.column_stack([scene.points, np.ones(N)])
    intr = intrinsics_model(model, list(scene.Ks))
    return Problem(view, point, np.concatenate(obs), intr, R, t, X, rotation_only, 1)


@pytest.mark.parametrize("model", ["f", "f1f2", "f+pp", "full"])
@pytest.mark.parametrize("rotation_only", [False, True])
def test_sparse_jacobian_matches_finite_differences(rng, model, rotation_only):
    if rotation_only:
        scene = pure_rotation(("X", "Y"), 20.0, rng, num_points=20)
    else:
        scene = orbital_motion(3, 20.0, rng, num_points=20, elevation_deg=10.0)
    p = _problem(scene, scene.observations(1.0, rng), model, rotation_only)
    x = p.x0() + 1e-3 * rng.normal(size=p.n_params)
    J = p.jacobian(x).toarray()
    Jn = approx_derivative(p.residuals, x, method="3-point")
    assert np.abs(J - Jn).max() <= JACOBIAN_REL * np.abs(J).max()
    # the declared sparsity pattern covers every non-zero entry
    pattern = p.sparsity().toarray() > 0
    assert not np.any((np.abs(Jn) > 1e-9 * np.abs(Jn).max()) & ~pattern)


@pytest.mark.parametrize("model", ["f", "f1f2", "f+pp", "full"])
def test_two_view_jacobian_matches_finite_differences(rng, model):
    scene = wide_scene(rng, num_points=40)
    x1, x2 = scene.observations(1.0, rng)
    R, t = scene.relative_pose(0, 1)
    p = TwoViewProblem(x1, x2, intrinsics_model(model, list(scene.Ks)), R, t)
    c = p.x0() + 1e-3 * rng.normal(size=p.n_params)
    J = p.jacobian(c)
    Jn = approx_derivative(p.residuals, c, method="3-point")
    assert np.abs(J - Jn).max() <= JACOBIAN_REL * np.abs(J).max()


def test_triangulation_of_tracks_is_exact(rng):
    trial = ma_protocol("XX-YY-ZZ", 20.0, noise=0.0, rng=rng)
    sc = trial.scene
    tracks = as_tracks(list(trial.observations))
    X, ok = triangulate_tracks(tracks, list(sc.Ks), np.stack(sc.rotations),
                               np.stack(sc.translations), np.ones(sc.num_views, bool))
    assert ok.all()
    assert np.allclose(X[:, :3] / X[:, 3:], sc.points, rtol=1e-8)


# ---- observation formats ------------------------------------------------------------------
def test_tracks_table_and_visibility_give_the_same_result(rng):
    trial = ma_protocol("XY-YZ-ZX", 30.0, noise=1.0, rng=rng, num_points=30)
    views = list(trial.observations)
    V, N = len(views), len(views[0])
    vis = rng.uniform(size=(V, N)) > 0.2
    vis[:2] = True  # keep every point seen at least twice
    table = tracks_from_views(views, vis)
    shuffled = table[rng.permutation(len(table))]
    K0 = intrinsics(260.0, (250.0, 250.0))
    a = refine_calibration(views, K0, model="full", visibility=vis)
    b = refine_calibration(shuffled, K0, model="full")
    assert a and b
    assert np.allclose(a.K, b.K, rtol=1e-9)
    assert a.diagnostics.scores["num_inliers"] == b.diagnostics.scores["num_inliers"]
    assert len(b.diagnostics.scores["inliers"]) == len(shuffled)


def test_given_poses_in_another_gauge(rng):
    """Poses in any world frame and scale are moved to the gauge of view 0."""
    trial = ma_protocol("XX-YY-ZZ", 20.0, noise=0.0, rng=rng)
    sc = trial.scene
    Rw = rotation_from_axis_angle([0.3, -0.2, 0.5])
    tw = np.array([1.0, 2.0, 3.0])
    s = 7.0  # world points Y = Rw X / s + tw: the same images with the poses below
    poses = [(R @ Rw.T, t / s - R @ Rw.T @ tw) for R, t in zip(sc.rotations, sc.translations)]
    points = sc.points / s @ Rw.T + tw
    cal = refine_calibration(trial.observations, {"K": intrinsics(265.0, (250.0, 250.0)),
                                                  "poses": poses, "points": points}, model="f")
    assert cal, cal.diagnostics.message
    assert np.allclose(cal.poses[0][0], np.eye(3)) and np.allclose(cal.poses[0][1], 0)
    assert cal.diagnostics.scores["initialization"] == "given poses and points"
    assert cal.K[0, 0] == pytest.approx(250.0, rel=EXACT_REL)
    v = cal.diagnostics.scores["scale_view"]
    s_true = np.linalg.norm(sc.translations[v])
    for (R, t), R_true, t_true in zip(cal.poses, sc.rotations, sc.translations):
        assert np.allclose(R, R_true, atol=1e-8)
        assert np.allclose(t * s_true, t_true, atol=1e-6 * s_true)


def test_refine_from_a_calibration(rng):
    trial = ma_protocol("XY-YZ-ZX", 30.0, noise=0.5, rng=rng)
    first = refine_calibration(trial.observations, intrinsics(240.0, (250.0, 250.0)),
                               model="full")
    assert isinstance(first, Calibration) and first
    again = refine_calibration(trial.observations, first, model="full")
    assert again
    assert np.allclose(again.K, first.K, rtol=1e-6)
    assert again.diagnostics.scores["initialization"] == "given poses and points"


# ---- outliers -----------------------------------------------------------------------------
def test_estimate_focal_lengths_with_30_percent_outliers(rng):
    scene = wide_scene(rng, num_points=200)
    x1, x2 = scene.observations(1.0, rng)
    x1, x2, truth = add_outliers(x1, x2, 0.3, scene.image_size, rng)
    res = estimate_focal_lengths(x1, x2, image_size=scene.image_size, rng=rng)
    assert res, res.diagnostics.message
    recall = np.mean(res.inliers[truth])
    accepted = np.mean(res.inliers[~truth])
    assert recall >= MIN_INLIER_RECALL
    assert accepted <= MAX_OUTLIER_ACCEPTANCE
    assert abs(res.f - F_TRUE) <= MAX_SIGMAS * res.f_std
    assert res.diagnostics.scores["num_inliers"] == int(res.inliers.sum())
    # the refinement re-selected: more inliers than the robust F's threshold kept
    assert res.diagnostics.scores["num_inliers"] >= res.diagnostics.scores["fundamental"][
        "num_inliers"]


def test_refine_calibration_rejects_bad_observations(rng):
    trial = ma_protocol("XY-YZ-ZX", 30.0, noise=1.0, rng=rng, num_points=40)
    table = tracks_from_views(list(trial.observations))
    bad = rng.choice(len(table), size=len(table) // 10, replace=False)
    table[bad, 2:] += rng.choice([-1.0, 1.0], size=(len(bad), 2)) * rng.uniform(
        20.0, 60.0, size=(len(bad), 2))
    cal = refine_calibration(table, intrinsics(260.0, (250.0, 250.0)), model="full")
    assert cal, cal.diagnostics.message
    inl = cal.diagnostics.scores["inliers"]
    assert not inl[bad].any()
    good = np.setdiff1d(np.arange(len(table)), bad)
    assert inl[good].mean() >= MIN_INLIER_RECALL
    assert intrinsics_error(trial.K, cal.K) < 3.0


# ---- initialization and degeneracy statuses -----------------------------------------------
def test_prior_initialization_when_the_closed_form_fails(rng, monkeypatch):
    """The closed form failing on good data: the prior starts the refinement, which then
    determines f, and the result says how it was initialized."""
    import selfcal.refinement.focal_lengths as fl
    from selfcal.results import Diagnostics, FocalResult

    def failing(*args, **kwargs):
        return FocalResult(None, None, Status.IMAGINARY_FOCAL,
                           Diagnostics(message="f^2 < 0 (test)"))

    monkeypatch.setattr(fl, "_closed_form", failing)
    scene = wide_scene(rng, num_points=150)
    x1, x2 = scene.observations(0.5, rng)
    res = estimate_focal_lengths(x1, x2, image_size=scene.image_size, rng=rng)
    assert res, res.diagnostics.message
    scores = res.diagnostics.scores
    assert scores["initialization"] == "prior 1.2*max(w,h)"
    assert scores["prior_f"] == (1.2 * 640, 1.2 * 640)
    assert "prior" in res.diagnostics.message
    assert abs(res.f - F_TRUE) <= MAX_SIGMAS * res.f_std
    # without image_size there is no prior: DEGENERATE with the reason
    res = estimate_focal_lengths(x1, x2, principal_point1=PP, rng=rng)
    assert res.status == Status.DEGENERATE and not res
    assert res.f is None and res.f_std is None
    assert "no prior" in res.diagnostics.message
    # and refine=False cannot turn the prior into an answer
    res = estimate_focal_lengths(x1, x2, image_size=scene.image_size, refine=False, rng=rng)
    assert res.status == Status.DEGENERATE
    assert "only the prior remains" in res.diagnostics.message


def test_pure_translation_is_degenerate(rng):
    scene = pure_translation("X", rng, num_points=100)
    x1, x2 = scene.observations(0.5, rng)
    res = estimate_focal_lengths(x1, x2, image_size=scene.image_size, rng=rng)
    assert res.status == Status.DEGENERATE, res.diagnostics.message
    assert res.f is None
    cal = refine_calibration([x1, x2], {"K": intrinsics(850.0, PP),
                                        "poses": scene_poses(scene)})
    assert cal.status == Status.DEGENERATE
    assert cal.K is None
    assert cal.diagnostics.scores["relative_std"]["f"] > 0.25


def test_refine_false_returns_the_closed_form(rng):
    scene = wide_scene(rng, num_points=100)
    x1, x2 = scene.observations(0.5, rng)
    res = estimate_focal_lengths(x1, x2, image_size=scene.image_size, refine=False, rng=rng)
    assert res and res.f_std is None
    closed = res.diagnostics.scores["closed_form"]["f"]
    assert closed is not None and res.f == pytest.approx(closed)
    assert res.f == pytest.approx(F_TRUE, rel=0.05)  # 0.5 px: close, and not refined


def _std_sweep(make_scene, model, init):
    stds = []
    for value in make_scene.values:
        scene = make_scene(value)
        obs = scene.observations(0.5, 1)  # the same noise realization for every value
        cal = refine_calibration(obs, {**init, "poses": scene_poses(scene)}, model=model,
                                 max_relative_std=1e9)
        stds.append(cal.diagnostics.scores["std"][cal.parameter_names[0]])
    return np.array(stds)


def test_std_grows_towards_coplanar_optical_axes():
    def make(el):
        return verging_stereo_head((5.0, 12.0), 0, K1=intrinsics(F_TRUE, PP),
                                   K2=intrinsics(900.0, PP), elevation_deg=el, num_points=100)

    make.values = [10.0, 3.0, 1.0, 0.3]
    stds = _std_sweep(make, "f1f2", {"Ks": [intrinsics(820.0, PP), intrinsics(880.0, PP)]})
    assert np.all(np.diff(stds) > 0), stds
    assert stds[-1] > MIN_STD_GROWTH * stds[0]


def test_std_grows_towards_symmetric_vergence_for_a_shared_focal():
    def make(el):
        return verging_stereo_head((8.0, 8.0), 0, K1=intrinsics(F_TRUE, PP),
                                   elevation_deg=el, num_points=100)

    make.values = [10.0, 3.0, 1.0, 0.3]
    stds = _std_sweep(make, "f", {"K": intrinsics(820.0, PP)})
    assert np.all(np.diff(stds) > 0), stds
    assert stds[-1] > MIN_STD_GROWTH * stds[0]


def test_std_grows_as_the_rotation_vanishes():
    base = wide_scene(0)
    u, theta = axis_angle_from_rotation(base.rotations[1])
    C2 = -base.rotations[1].T @ base.translations[1]

    def make(k):
        R = rotation_from_axis_angle(u * theta * k)
        return Scene(base.points, base.Ks, (np.eye(3), R), (np.zeros(3), -R @ C2),
                     base.image_size)

    make.values = [1.0, 0.3, 0.1, 0.03]
    stds = _std_sweep(make, "f", {"K": intrinsics(820.0, PP)})
    assert np.all(np.diff(stds) > 0), stds
    assert stds[-1] > MIN_STD_GROWTH * stds[0]


def test_planar_scene_is_not_taken_for_a_rotation(rng):
    """A plane seen from two centres is homography-like, but the rotation-only model does
    not fit it; one homography does not determine f, so two views of it are PLANAR_SCENE
    (this seed was DEGENERATE after a general fit, others came back OK)."""
    scene = planar_scene(rng, num_points=100)
    cal = refine_calibration(scene.observations(0.5, rng), intrinsics(850.0, PP))
    scores = cal.diagnostics.scores
    assert scores["pair_motion"][0]["homography_like"]
    assert "does not fit" in scores["motion_selection"]
    assert cal.status == Status.PLANAR_SCENE


def test_two_views_do_not_determine_the_principal_point(rng):
    scene = wide_scene(rng)
    cal = refine_calibration(scene.observations(0.5, rng), intrinsics(820.0, PP),
                             model="f+pp")
    assert cal.status == Status.DEGENERATE
    assert "determine" in cal.diagnostics.message
    assert cal.diagnostics.scores["relative_std"]["cx"] > 0.25


# ---- input validation ---------------------------------------------------------------------
@pytest.fixture
def views(rng):
    return list(wide_scene(rng, num_points=20).observations(0.5, rng))


@pytest.mark.parametrize("kwargs", [
    {"model": "fx"}, {"loss": "l2"}, {"motion": "planar"}, {"solver": "dense"},
    {"loss_scale": 0.0}, {"inlier_threshold": -1.0}, {"max_relative_std": 0},
    {"max_iterations": 0}, {"max_iterations": 2.5},
])
def test_refine_calibration_bad_options(views, kwargs):
    with pytest.raises(InputError):
        refine_calibration(views, intrinsics(F_TRUE, PP), **kwargs)


def test_refine_calibration_bad_observations(views):
    K = intrinsics(F_TRUE, PP)
    nan = [v.copy() for v in views]
    nan[1][3, 0] = np.nan
    table = tracks_from_views(views)
    with pytest.raises(InputError, match="finite"):
        refine_calibration(nan, K)
    with pytest.raises(InputError, match="shape"):
        refine_calibration([views[0], views[1][:-1]], K)
    with pytest.raises(InputError):
        refine_calibration([views[0]], K)
    with pytest.raises(InputError, match="duplicates"):
        refine_calibration(np.vstack([table, table[:1]]), K)
    frac = table.copy()
    frac[0, 1] = 0.5
    with pytest.raises(InputError, match="integer"):
        refine_calibration(frac, K)
    with pytest.raises(InputError, match="visibility"):
        refine_calibration(views, K, visibility=np.ones((3, 20), bool))
    with pytest.raises(InputError, match="at least 6 points"):
        refine_calibration([v[:5] for v in views], K)
    with pytest.raises(InputError):
        refine_calibration("tracks.txt", K)


def test_refine_calibration_bad_initial(views):
    with pytest.raises(InputError):
        refine_calibration(views, np.eye(4))
    with pytest.raises(InputError, match="positive focal"):
        refine_calibration(views, intrinsics(F_TRUE, PP) * [[-1], [1], [1]])
    with pytest.raises(InputError, match="2 matrices"):
        refine_calibration(views, {"Ks": [intrinsics(F_TRUE, PP)] * 3})
    with pytest.raises(InputError, match="unknown keys"):
        refine_calibration(views, {"K": intrinsics(F_TRUE, PP), "dist": 0})
    with pytest.raises(InputError, match="rotation"):
        poses = [(np.eye(3), np.zeros(3)), (2 * np.eye(3), np.ones(3))]
        refine_calibration(views, {"K": intrinsics(F_TRUE, PP), "poses": poses})
    with pytest.raises(InputError, match="without poses"):
        refine_calibration(views, {"K": intrinsics(F_TRUE, PP), "points": np.ones((20, 3))})
    with pytest.raises(InputError, match="Calibration"):
        refine_calibration(views, Calibration(K=None, status=Status.DEGENERATE))


def test_estimate_focal_lengths_bad_input(views):
    x1, x2 = views
    with pytest.raises(InputError, match="image_size"):
        estimate_focal_lengths(x1, x2)
    with pytest.raises(InputError):
        estimate_focal_lengths(x1[:7], x2[:7], image_size=(640, 480))
    with pytest.raises(InputError):
        estimate_focal_lengths(x1, x2[:-1], image_size=(640, 480))
    with pytest.raises(InputError):
        estimate_focal_lengths(x1, x2, principal_point1=(1.0, 2.0, 3.0))
    with pytest.raises(InputError):
        estimate_focal_lengths(x1, x2, image_size=(640, -480))
    with pytest.raises(InputError):
        estimate_focal_lengths(x1, x2, image_size=(640, 480), closed_form="bougnoux")
    with pytest.raises(InputError):
        estimate_focal_lengths(x1, x2, image_size=(640, 480), shared_focal=False,
                               closed_form="sturm")
    with pytest.raises(InputError):
        estimate_focal_lengths(x1, x2, image_size=(640, 480), rng="seed")
    bad = x1.copy()
    bad[0, 0] = np.inf
    with pytest.raises(InputError):
        estimate_focal_lengths(bad, x2, image_size=(640, 480))


def test_public_names_resolve():
    assert selfcal.estimate_focal_lengths is estimate_focal_lengths
    assert selfcal.refine_calibration is refine_calibration


def test_a_diverging_start_is_a_status_not_a_crash():
    """Regression: a poor linear start (fx = 42 or 65 against 250) made the Schur complement
    overflow and numpy's eigh raise; now it is a falsy result with a reason. Where the
    divergence ends depends on rounding (the shared 8-point and geometry primitives moved
    it, and so do BLAS threads): the singular normal equations (DEGENERATE, "diverged"), a
    covariance that no longer pins an intrinsic (DEGENERATE, "cy is not determined by the
    data", with a multi-threaded BLAS) or a focal length through
    zero (NOT_CONVERGED, "non-positive"); either way a status, never a crash or an OK."""
    from selfcal.reproduce._runner import trial_rng

    for noise, k in ((4.0, 2), (8.0, 29)):
        trial = ma_protocol("XY-YZ-ZX", 20.0, 1.0, noise, trial_rng(0, k))
        start = selfcal.calibrate_kruppa(trial.fundamentals(), motion="perpendicular",
                                         image_size=(500, 500))
        # calibrate_kruppa refuses these K as no possible camera; the candidate is the bad
        # start this test is about
        assert start.status == Status.DEGENERATE
        K0 = start.candidates[0].K
        assert K0[0, 0] < 100
        cal = selfcal.refine_calibration(list(trial.observations), K0, model="full")
        if noise == 8.0:
            assert not cal and cal.status in (Status.DEGENERATE, Status.NOT_CONVERGED)
            assert any(w in cal.diagnostics.message
                       for w in ("diverged", "non-positive", "is not determined by the data"))
        elif cal:  # the 4 px start now converges: then to the truth
            assert abs(cal.K[0, 0] / trial.K[0, 0] - 1) < 0.05


# ------------------------------------------------- confident wrong answers (regressions)
def test_two_views_of_a_plane_are_refused(rng):
    """Regression: estimate_focal_lengths on a two-view planar scene at 0.5 px answered
    f = 335 +- 18 (truth 800), and refine_calibration answered OK."""
    from selfcal.simulation import planar_scene

    scene = planar_scene(rng, num_points=200)
    x1, x2 = scene.observations(0.5, rng)
    res = estimate_focal_lengths(x1, x2, image_size=scene.image_size, rng=rng)
    assert not res and res.status == Status.PLANAR_SCENE
    cal = refine_calibration([x1, x2], intrinsics(700.0, PP))
    assert not cal and cal.status == Status.PLANAR_SCENE


def test_identical_views_do_not_determine_f(rng):
    """Regression: identical views came back OK with f = the initial value +- 3e-6."""
    x = general_motion(rng, num_points=100).project(0)
    cal = refine_calibration([x, x.copy()], intrinsics(700.0, PP))
    assert not cal and cal.status == Status.DEGENERATE


def test_two_focal_lengths_of_an_exact_verging_head_are_not_determined():
    """Regression: on exact verging-head matches (class (i): coplanar optical axes) the
    two-focal closed form says DEGENERATE, and the refinement from the prior answered
    f1 = 1513.7 +- 3e-9 (truth 2142.6): noise-free data made the covariance vanish."""
    from selfcal.simulation import verging_stereo_head

    scene = verging_stereo_head((5.0, 12.0), 0, focal=2142.6, num_points=100)
    res = estimate_focal_lengths(scene.project(0), scene.project(1),
                                 image_size=scene.image_size, shared_focal=False, rng=0)
    assert not res and res.status == Status.DEGENERATE
    assert "not determined" in res.diagnostics.message
