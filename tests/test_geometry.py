"""Geometric primitives: exact identities on random inputs."""

from __future__ import annotations

import numpy as np
import pytest

from selfcal import InputError
from selfcal.geometry import (
    axis_angle_from_rotation,
    chirality_mask,
    depths,
    diac_from_intrinsics,
    epipoles,
    essential_from_fundamental,
    fundamental_from_essential,
    fundamental_from_pose,
    fundamental_from_projections,
    hat,
    iac_from_intrinsics,
    intrinsics,
    intrinsics_error,
    intrinsics_from_diac,
    intrinsics_from_iac,
    is_positive_definite,
    normalization_transform,
    normalize_sl3,
    poses_from_essential,
    projection_matrix,
    relative_pose_from_essential,
    rotation_about,
    rotation_from_axis_angle,
    triangulate_points,
    vee,
)
from selfcal.simulation import general_motion, random_rotation

EXACT = 1e-12  # identities that involve a handful of flops
TIGHT = 1e-9  # identities through an SVD, a Cholesky or a triangulation


def random_K(rng: np.random.Generator) -> np.ndarray:
    return intrinsics(rng.uniform(300, 3000), rng.uniform(100, 900, size=2),
                      aspect=rng.uniform(0.8, 1.2), skew=rng.uniform(-5, 5))


def test_hat_is_cross_product_and_vee_inverts_it(rng):
    for _ in range(20):
        v, w = rng.normal(size=(2, 3))
        assert np.allclose(hat(v) @ w, np.cross(v, w), atol=EXACT)
        assert np.allclose(vee(hat(v)), v, atol=EXACT)
    batch = rng.normal(size=(5, 3))
    assert hat(batch).shape == (5, 3, 3)
    assert np.allclose(vee(hat(batch)), batch, atol=EXACT)


def test_rodrigues_round_trip(rng):
    for angle in [1e-9, 1e-3, 0.4, 2.0, np.pi - 1e-7, np.pi]:
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        R = rotation_from_axis_angle(axis * angle)
        assert np.allclose(R @ R.T, np.eye(3), atol=EXACT)
        assert np.isclose(np.linalg.det(R), 1.0, atol=EXACT)
        u, theta = axis_angle_from_rotation(R)
        assert np.isclose(theta, angle, atol=TIGHT)
        assert np.allclose(rotation_from_axis_angle(u * theta), R, atol=TIGHT)
    u, theta = axis_angle_from_rotation(np.eye(3))
    assert theta == 0.0 and np.isclose(np.linalg.norm(u), 1.0)


def test_rotation_about_matches_right_hand_rule():
    R = rotation_about([0, 0, 1], np.pi / 2)
    assert np.allclose(R @ [1, 0, 0], [0, 1, 0], atol=EXACT)


def test_intrinsics_builder_and_validation():
    K = intrinsics(800, (320, 240), aspect=1.1, skew=2)
    assert np.allclose(K, [[800, 2, 320], [0, 880, 240], [0, 0, 1]])
    with pytest.raises(InputError, match="f"):
        intrinsics(-1)
    with pytest.raises(InputError, match="principal_point"):
        intrinsics(800, (1, 2, 3))


def test_cholesky_round_trip_K_to_diac_to_K(rng):
    for _ in range(50):
        K = random_K(rng)
        scale = rng.uniform(1e-3, 1e3)
        assert np.allclose(intrinsics_from_diac(scale * diac_from_intrinsics(K)), K,
                           rtol=TIGHT, atol=TIGHT * 1000)
        assert np.allclose(intrinsics_from_iac(scale * iac_from_intrinsics(K)), K,
                           rtol=TIGHT, atol=TIGHT * 1000)
        Kd = intrinsics_from_diac(diac_from_intrinsics(K))
        assert np.all(np.diag(Kd) > 0) and Kd[2, 2] == 1.0
        assert np.allclose(np.tril(Kd, -1), 0.0)


def test_cholesky_of_a_non_positive_definite_diac_fails_clearly():
    S = np.diag([1.0, -1.0, 1.0])
    assert not is_positive_definite(S)
    with pytest.raises(InputError, match="positive definite"):
        intrinsics_from_diac(S)
    with pytest.raises(InputError, match="positive definite"):
        intrinsics_from_diac(-diac_from_intrinsics(np.eye(3)))


def test_sl3_normalization(rng):
    for _ in range(10):
        A = rng.normal(size=(3, 3))
        B = normalize_sl3(A)
        assert np.isclose(np.linalg.det(B), 1.0, atol=TIGHT)
        assert np.allclose(B / B.ravel()[0], A / A.ravel()[0], atol=TIGHT)
    batch = normalize_sl3(rng.normal(size=(4, 3, 3)))
    assert np.allclose(np.linalg.det(batch), 1.0, atol=TIGHT)
    with pytest.raises(InputError, match="non-singular"):
        normalize_sl3(np.zeros((3, 3)))


def test_intrinsics_error_is_the_ma_formula():
    A = np.array([[250.0, 0, 250], [0, 250, 250], [0, 0, 1]])
    B = A.copy()
    B[0, 0] = 260
    assert np.isclose(intrinsics_error(A, B), 10 / np.linalg.norm(A) * 100)
    assert intrinsics_error(A, 2 * A) == 0.0  # both brought to K33 = 1


def test_epipoles_and_fundamental_from_pose(rng):
    for _ in range(20):
        K1, K2 = random_K(rng), random_K(rng)
        R, t = random_rotation(rng, 0.5), rng.normal(size=3)
        F = fundamental_from_pose(K1, K2, R, t)
        e1, e2 = epipoles(F)
        assert np.allclose(F @ e1, 0, atol=TIGHT) and np.allclose(F.T @ e2, 0, atol=TIGHT)
        # e1 is camera 2's centre -R^T t seen by camera 1; e2 is camera 1's centre seen by 2
        c21 = K1 @ (-R.T @ t)
        assert np.allclose(np.cross(e1, c21 / np.linalg.norm(c21)), 0, atol=TIGHT)
        c12 = K2 @ t
        assert np.allclose(np.cross(e2, c12 / np.linalg.norm(c12)), 0, atol=TIGHT)
        assert np.isclose(np.linalg.norm(F), 1.0)


def test_F_E_round_trip_and_projections(rng):
    for _ in range(20):
        K1, K2 = random_K(rng), random_K(rng)
        R, t = random_rotation(rng, 0.5), rng.normal(size=3)
        F = fundamental_from_pose(K1, K2, R, t)
        E = essential_from_fundamental(F, K1, K2)
        s = np.linalg.svd(E, compute_uv=False)
        assert np.isclose(s[0], s[1], rtol=TIGHT) and s[2] < TIGHT * s[0]
        assert np.allclose(fundamental_from_essential(E, K1, K2), F, atol=TIGHT)
        Fp = fundamental_from_projections(projection_matrix(K1), projection_matrix(K2, R, t))
        assert np.allclose(Fp * np.sign(Fp.ravel() @ F.ravel()), F, atol=TIGHT)


def test_satisfies_epipolar_constraint_on_projected_points(rng):
    scene = general_motion(rng)
    x1, x2 = scene.project(0), scene.project(1)
    F = scene.fundamental(0, 1)
    h1 = np.column_stack([x1, np.ones(len(x1))])
    h2 = np.column_stack([x2, np.ones(len(x2))])
    assert np.abs(np.einsum("ni,ij,nj->n", h2, F, h1)).max() < TIGHT


def test_essential_decomposition_picks_the_true_pose(rng):
    for _ in range(20):
        scene = general_motion(rng)
        K1, K2 = scene.Ks
        R, t = scene.relative_pose(0, 1)
        E = essential_from_fundamental(scene.fundamental(0, 1), K1, K2)
        candidates = poses_from_essential(E)
        assert len(candidates) == 4
        Rs, ts, mask = relative_pose_from_essential(E, scene.project(0), scene.project(1),
                                                    K1, K2)
        assert mask.all()
        assert np.allclose(Rs, R, atol=TIGHT)
        assert np.allclose(ts, t / np.linalg.norm(t), atol=TIGHT)


def test_triangulation_is_exact_and_chirality_is_right(rng):
    scene = general_motion(rng)
    P1, P2 = scene.camera(0), scene.camera(1)
    X = triangulate_points(P1, P2, scene.project(0), scene.project(1))
    assert np.allclose(X, scene.points, rtol=TIGHT, atol=TIGHT)
    assert chirality_mask(P1, P2, X).all()
    assert np.allclose(depths(P1, X), scene.depths(0), rtol=TIGHT)
    # a scaled, negated camera matrix still measures the same depth
    assert np.allclose(depths(-3.0 * P2, X), depths(P2, X), rtol=TIGHT)
    behind = X.copy()
    behind[:, 2] *= -1
    assert not chirality_mask(P1, P2, behind).any()


def test_normalization_transforms(rng):
    x = rng.uniform(0, 1000, size=(50, 2)) * [1.0, 0.2] + [100, 400]
    h = np.column_stack([x, np.ones(50)])
    T = normalization_transform(x, "isotropic")
    y = (h @ T.T)[:, :2]
    assert np.allclose(y.mean(0), 0, atol=EXACT * 1e3)
    assert np.isclose(np.linalg.norm(y, axis=1).mean(), np.sqrt(2))
    T = normalization_transform(x, "non-isotropic")
    y = (h @ T.T)[:, :2]
    assert np.allclose(np.cov(y.T, bias=True), np.eye(2), atol=TIGHT)
    assert np.array_equal(normalization_transform(x, "none"), np.eye(3))
    with pytest.raises(InputError, match="normalization"):
        normalization_transform(x, "whitening")
    with pytest.raises(InputError, match="coincide"):
        normalization_transform(np.ones((5, 2)), "isotropic")
    with pytest.raises(InputError, match="collinear"):
        normalization_transform(np.column_stack([np.arange(5.0), np.arange(5.0)]),
                                "non-isotropic")


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: epipoles(np.eye(4)), r"F: expected an array of shape \(3, 3\)"),
        (lambda: epipoles(np.full((3, 3), np.nan)), "finite"),
        (lambda: triangulate_points(np.eye(3), np.eye(3, 4), [[0, 0]], [[0, 0]]), "P1"),
        (lambda: triangulate_points(np.eye(3, 4), np.eye(3, 4), [[0, 0]], [[0, 0], [1, 1]]),
         "same number"),
        (lambda: fundamental_from_pose(np.eye(3), np.eye(3), np.eye(3), np.zeros(3)),
         "non-zero translation"),
        (lambda: rotation_about([0, 0, 0], 1.0), "non-zero"),
        (lambda: hat([1, 2]), "shape"),
    ],
)
def test_bad_input_raises_input_error(call, match):
    with pytest.raises(InputError, match=match):
        call()
