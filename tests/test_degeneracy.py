"""Constraint counting (Ma et al. Table I, Theorem 3, Corollary 1, Comment 2, Figure 1) and
the Lyapunov map (Lemma 2), measured on random motions of each class."""

from __future__ import annotations

import numpy as np
import pytest

import selfcal
from selfcal import InputError
from selfcal.degeneracy import lyapunov_kernel_dimension
from selfcal.geometry import hat, intrinsics, rotation_about
from selfcal.simulation import motion_sequence
from selfcal.simulation.scene import Scene

N_RANDOM = 8  # random motions per class
K_GENERAL = intrinsics(700.0, (300.0, 220.0), aspect=1.05, skew=2.0)

# Table I of the paper, (unnormalized, normalized), as claimed ...
CLAIMED = {"general": (2, 3), "parallel": (2, 2), "perpendicular": (1, 2)}
# ... and as measured: Corollary 1 does not hold (docs/kruppa.md)
MEASURED = {"general": (2, 3), "parallel": (2, 2), "perpendicular": (2, 2)}


def _unit(v):
    return np.asarray(v, float) / np.linalg.norm(v)


def _random_F(rng, kind, angle=None):
    u = _unit(rng.normal(size=3))
    if kind == "parallel":
        t = u * rng.choice([-1.0, 1.0])
    elif kind == "perpendicular":
        t = _unit(np.cross(u, rng.normal(size=3)))
    else:
        while True:
            t = _unit(rng.normal(size=3))
            if 0.2 < abs(u @ t) < 0.9:
                break
    angle = rng.uniform(8.0, 170.0) if angle is None else angle
    scene = motion_sequence([(u, t)], angle, rng.uniform(0.3, 2.0), rng, K=K_GENERAL)
    return scene.fundamental(0, 1)


@pytest.mark.parametrize("kind", ["general", "parallel", "perpendicular"])
def test_table_one_normalized_column(rng, kind):
    for _ in range(N_RANDOM):
        c = selfcal.count_kruppa_constraints(_random_F(rng, kind), K_GENERAL)
        assert c.count == MEASURED[kind][1] == CLAIMED[kind][1]
        assert c.residual < 1e-12 and c.normalized and c.form == "linear"


@pytest.mark.parametrize("kind", ["general", "parallel"])
def test_table_one_unnormalized_general_and_parallel_rows(rng, kind):
    for _ in range(N_RANDOM):
        F = _random_F(rng, kind)
        for form in ("scale", "ratio"):
            c = selfcal.count_kruppa_constraints(F, K_GENERAL, normalized=False, form=form)
            assert c.count == MEASURED[kind][0] == CLAIMED[kind][0]


def test_corollary1_unnormalized_perpendicular_gives_two_not_one(rng):
    """Corollary 1 claims 1; the Jacobian rank is 2 in both eliminations of the scale."""
    for _ in range(N_RANDOM):
        F = _random_F(rng, "perpendicular")
        for form in ("scale", "ratio"):
            c = selfcal.count_kruppa_constraints(F, K_GENERAL, normalized=False, form=form)
            assert c.count == MEASURED["perpendicular"][0] == 2
            assert c.count != CLAIMED["perpendicular"][0]


def test_corollary1_the_dropped_equation(rng):
    """Why: in the basis (u, v) of T^perp (u the axis), the (u, u) entry of
    T^ (R Y R^T - g^2 Y) T^T is (1 - g^2) u^T Y u. Theorem 3 drops it because it vanishes
    at g = 1; with g unknown it pins g^2 = 1 for every Y with u^T Y u != 0 (Lemma 4), so it
    is a constraint, and the two of eq. (13) remain: 2 in all."""
    u = _unit(rng.normal(size=3))
    T = _unit(np.cross(u, rng.normal(size=3)))
    v = np.cross(T, u)
    R = rotation_about(u, 0.7)
    for _ in range(5):
        B = rng.normal(size=(3, 3))
        Y = B @ B.T + np.eye(3)
        g2 = rng.uniform(0.5, 1.5)
        M = R @ Y @ R.T - g2 * Y
        assert np.isclose(u @ M @ u, (1 - g2) * (u @ Y @ u))
        # the same entry of the full matrix equation, seen through T^
        W = hat(T) @ M @ hat(T).T
        assert np.isclose(v @ W @ v, u @ M @ u)  # T^ maps u to v (rotation by 90 degrees)


def test_rotation_by_pi_about_the_translation_imposes_nothing():
    """Comment 2: R = exp(u^ pi), u parallel to T: F ~ e^ and every count is 0."""
    u = _unit([1.0, -2.0, 0.5])
    F = motion_sequence([(u, u)], 180.0, 1.0, 0, K=K_GENERAL).fundamental(0, 1)
    assert np.allclose(F + F.T, 0, atol=1e-12)
    for normalized in (True, False):
        for form in ("scale", "ratio"):
            c = selfcal.count_kruppa_constraints(F, K_GENERAL, normalized=normalized,
                                                 form=form)
            assert c.count == 0


def test_small_angles_are_counted_down_to_the_documented_limit(rng):
    for angle in (1.0, 0.01):  # degrees; singular values shrink like ~0.3 theta
        c = selfcal.count_kruppa_constraints(_random_F(rng, "general", angle), K_GENERAL)
        assert c.count == 3


def test_diac_instead_of_K_and_scale_free(rng):
    F = _random_F(rng, "parallel")
    a = selfcal.count_kruppa_constraints(F, K_GENERAL)
    b = selfcal.count_kruppa_constraints(-40 * F, diac=3.0 * K_GENERAL @ K_GENERAL.T)
    assert a.count == b.count == 2
    assert np.allclose(a.singular_values, b.singular_values)
    assert int(a) == 2


def test_count_at_a_wrong_K_reports_a_residual(rng):
    F = _random_F(rng, "general")
    c = selfcal.count_kruppa_constraints(F, K_GENERAL * [[1.2], [1.0], [1.0]])
    assert c.residual > 1e-4


def _orbit_Fs(centre, axes=((1, 0, 0), (0, 1, 0)), angle=20.0):
    K = intrinsics(250.0, (250.0, 250.0))
    poses = [(np.eye(3), np.zeros(3))]
    for a in axes:
        R = rotation_about(a, np.radians(angle))
        poses.append((R, (np.eye(3) - R) @ centre))
    scene = Scene(points=centre + np.zeros((1, 3)), Ks=(K,) * 3,
                  rotations=tuple(p[0] for p in poses),
                  translations=tuple(p[1] for p in poses))
    return [scene.fundamental(0, 1), scene.fundamental(0, 2), scene.fundamental(1, 2)], K


@pytest.mark.parametrize("centre", [(0.0, 0.0, 250.0), (30.0, -20.0, 250.0)])
def test_figure1_orbits_about_one_centre(centre):
    """Two orbital motions: at most 2 + 2 = 4 < 5 (Figure 1). Adding the third pairwise F
    does not reach 5: w + a (K c)(K c)^T solves every F of an orbit about c, so the
    stacked rank stays 4, for normalized and unnormalized equations alike."""
    Fs, K = _orbit_Fs(np.array(centre))
    two = selfcal.count_kruppa_constraints(np.array(Fs[:2]), K)
    three = selfcal.count_kruppa_constraints(np.array(Fs), K)
    three_u = selfcal.count_kruppa_constraints(np.array(Fs), K, normalized=False)
    assert two.count <= 4 and three.count == 4 and three_u.count == 4
    assert [selfcal.count_kruppa_constraints(F, K).count for F in Fs] == [2, 2, 2]


def test_three_general_motions_determine_omega(rng):
    Fs = np.array([_random_F(rng, "general") for _ in range(3)])
    assert selfcal.count_kruppa_constraints(Fs, K_GENERAL).count == 5
    assert selfcal.count_kruppa_constraints(Fs, K_GENERAL, normalized=False).count == 5


@pytest.mark.parametrize("A", [None, K_GENERAL])
def test_lemma2_lyapunov_kernel(rng, A):
    for _ in range(5):
        u = rng.normal(size=3)
        assert lyapunov_kernel_dimension(rotation_about(u, rng.uniform(0.05, 3.0)), A) == 2
        assert lyapunov_kernel_dimension(rotation_about(u, np.pi), A) == 4
        assert lyapunov_kernel_dimension(rotation_about(u, 3 * np.pi), A) == 4
        assert lyapunov_kernel_dimension(rotation_about(u, 2 * np.pi), A) == 6
    assert lyapunov_kernel_dimension(np.eye(3), A) == 6


def test_lemma2_kernel_holds_the_diac(rng):
    """omega^-1 = A A^T lies in the kernel of X -> X - C^T X C, C = A^-T R^T A^T."""
    R = rotation_about(rng.normal(size=3), 0.8)
    A = K_GENERAL
    C = np.linalg.solve(A.T, R.T @ A.T)
    X = A @ A.T
    assert np.allclose(X - C.T @ X @ C, 0, atol=1e-9 * np.abs(X).max())


def test_input_errors():
    F = np.array([[0.0, 0, 0], [0, 0, -1], [0, 1, 0]])  # a valid rank-2 F
    with pytest.raises(InputError, match="rank 3"):
        selfcal.count_kruppa_constraints(np.eye(3), np.eye(3))
    with pytest.raises(InputError, match="positive focal"):
        selfcal.count_kruppa_constraints(F, np.diag([-250.0, 250.0, 1.0]))
    with pytest.raises(InputError, match="exactly one"):
        selfcal.count_kruppa_constraints(F)
    with pytest.raises(InputError, match="exactly one"):
        selfcal.count_kruppa_constraints(F, np.eye(3), diac=np.eye(3))
    with pytest.raises(InputError, match="positive definite"):
        selfcal.count_kruppa_constraints(F, diac=-np.eye(3))
    with pytest.raises(InputError, match="form"):
        selfcal.count_kruppa_constraints(F, np.eye(3), normalized=False, form="minors")
    with pytest.raises(InputError):
        selfcal.count_kruppa_constraints(np.zeros((2, 2)), np.eye(3))
    with pytest.raises(InputError):
        lyapunov_kernel_dimension(np.zeros((3, 4)))
