"""Kruppa's equations, renormalization and motion classification (Ma et al. 2001): Lemmas 1
and 3 as property tests, Theorems 1 and 2 numerically, the SL(3) meaning of lambda."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.optimize import minimize

import selfcal
from selfcal import InputError, MotionClass, Status
from selfcal.geometry import epipoles, hat, intrinsics, normalize_sl3, rotation_about
from selfcal.geometry.conics import sym_from_vec, vec_from_sym
from selfcal.simulation import ma_protocol, motion_sequence

EXACT = 1e-9  # relative residual of an exact equation in double precision
LAMBDA_RTOL = 1e-10  # Theorem 2 scale against the SL(3) ground truth
PROPERTY_RTOL = 1e-9  # Lemma 1 / Lemma 3 identities
PD_MARGIN = 1e-7  # Theorem 1: largest min-eigenvalue / trace on a wrong-scale kernel
IMAGE = (500, 500)

K_GENERAL = intrinsics(620.0, (290.0, 210.0), aspect=1.08, skew=4.0)


def _unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


def _motion(rng, kind):
    """(axis, translation direction) of a random motion of the given class."""
    u = _unit(rng.normal(size=3))
    if kind == "parallel":
        return u, u * rng.choice([-1.0, 1.0])
    if kind == "perpendicular":
        return u, _unit(np.cross(u, rng.normal(size=3)))
    t = _unit(rng.normal(size=3))
    assert 0.2 < abs(u @ t) < 0.95  # safely general
    return u, t


def _single_F(rng, kind, K=K_GENERAL, angle=25.0):
    for _ in range(100):
        try:
            u, t = _motion(rng, kind)
            break
        except AssertionError:
            continue
    scene = motion_sequence([(u, t)], angle, 1.0, rng, K=K)
    R, tt = scene.relative_pose(0, 1)
    return scene.fundamental(0, 1), R, tt


def _true_lambda(F, K, R, t):
    """lambda with F = lambda e^ A R A^-1, A = K / det(K)^(1/3), e = A t / |A t|."""
    A = normalize_sl3(K)
    Tp = A @ t
    G = hat(_unit(Tp)) @ A @ R @ np.linalg.inv(A)
    return float(np.sum(F * G) / np.sum(G * G))


def _rel_residual(rows, w, F):
    """|rows @ w6| relative to |e^ w e^T| (the right-hand side of eq. 9)."""
    e = epipoles(F)[1]
    return np.linalg.norm(rows @ vec_from_sym(w)) / np.linalg.norm(hat(e) @ w @ hat(e).T)


# -- Lemma 1 and Lemma 3 -------------------------------------------------------------------

_mat = arrays(np.float64, (3, 3), elements=st.floats(-3, 3, allow_nan=False))
_vec = arrays(np.float64, (3,), elements=st.floats(-3, 3, allow_nan=False))


@settings(max_examples=60, deadline=None)
@given(_mat, _vec)
def test_lemma1_hat_operator(A, u):
    with np.errstate(divide="ignore", invalid="ignore"):  # exactly singular draws
        singular = not abs(np.linalg.det(A)) >= 1e-2
    if singular:
        return
    A = normalize_sl3(A)  # det A = 1
    lhs = A.T @ hat(u) @ A
    rhs = hat(np.linalg.solve(A, u))
    assert np.allclose(lhs, rhs, atol=PROPERTY_RTOL * (1 + np.abs(lhs).max()))


@settings(max_examples=30, deadline=None)
@given(_mat, _vec)
def test_lemma1_needs_det_one(A, u):
    """Without det A = 1 the identity picks up det A: A^T u^ A = det(A) (A^-1 u)^."""
    with np.errstate(divide="ignore", invalid="ignore"):  # exactly singular draws
        d = np.linalg.det(A)
    if not abs(d) >= 1e-2 or np.linalg.norm(u) < 1e-3:
        return
    lhs = A.T @ hat(u) @ A
    assert np.allclose(lhs, d * hat(np.linalg.solve(A, u)),
                       atol=PROPERTY_RTOL * (1 + np.abs(lhs).max()))


@settings(max_examples=40, deadline=None)
@given(_mat, _vec, _vec, arrays(np.float64, (6,), elements=st.floats(-2, 2)),
       st.floats(0.2, 3.0))
def test_lemma3_solutions_correspond(A, rotvec, T, xv, lam):
    """F X F^T - lam^2 T'^ X T'^T = A^-T (E Y E^T - lam^2 T^ Y T^T) A^-1, Y = A^-1 X A^-T, so
    X solves the F equation iff Y solves the E equation."""
    if abs(np.linalg.det(A)) < 1e-2:
        return
    A = normalize_sl3(A)
    R = rotation_about(rotvec, np.linalg.norm(rotvec)) if np.linalg.norm(rotvec) > 1e-6 \
        else np.eye(3)
    E = hat(T) @ R
    Ai = np.linalg.inv(A)
    F = Ai.T @ E @ Ai
    Tp = A @ T
    assert np.allclose(F, hat(Tp) @ A @ R @ Ai, atol=1e-9 * (1 + np.abs(F).max()))  # eq. 5
    X = sym_from_vec(xv)
    Y = Ai @ X @ Ai.T
    lhs = F @ X @ F.T - lam**2 * hat(Tp) @ X @ hat(Tp).T
    rhs = Ai.T @ (E @ Y @ E.T - lam**2 * hat(T) @ Y @ hat(T).T) @ Ai
    assert np.allclose(lhs, rhs, atol=PROPERTY_RTOL * (1 + np.abs(lhs).max()))


# -- the equations and the scale lambda ---------------------------------------------------

@pytest.mark.parametrize("kind", ["parallel", "perpendicular", "general"])
def test_equation_holds_with_true_lambda_for_any_diac_scale(rng, kind):
    F, R, t = _single_F(rng, kind)
    lam = _true_lambda(F, K_GENERAL, R, t)
    w = K_GENERAL @ K_GENERAL.T
    for s in (1.0, 1e-4, 37.0):  # homogeneous in w: the DIAC scale never enters
        assert _rel_residual(selfcal.kruppa_equations(F, scale=lam), s * w, F) < EXACT
        assert _rel_residual(selfcal.kruppa_equations(F, normalized=False, scale=lam),
                             s * w, F) < EXACT * lam**2
    # a wrong lambda breaks it
    assert _rel_residual(selfcal.kruppa_equations(F, scale=1.1 * lam), w, F) > 1e-2


def test_normalized_and_unnormalized_rows_differ_by_lambda_squared(rng):
    F, _, _ = _single_F(rng, "general")
    lam = 0.37
    a = selfcal.kruppa_equations(F, scale=lam)
    b = selfcal.kruppa_equations(F, normalized=False, scale=lam)
    assert np.allclose(b, lam**2 * a)
    assert np.allclose(selfcal.kruppa_equations(F), selfcal.kruppa_equations(F, scale=1.0))


def test_parallel_lambda_is_the_sl3_scale(rng):
    """Theorem 2 (parallel): lambda^2 = ||F^T e^ F|| is the scale of F (F = lambda e^ A R A^-1)."""
    F, R, t = _single_F(rng, "parallel")
    lam = _true_lambda(F, K_GENERAL, R, t)
    r = selfcal.renormalize_fundamental(F, "parallel")
    assert r.motion == "parallel" and r.imag == (0.0,)
    assert abs(r.scales[0] - abs(lam)) < LAMBDA_RTOL * abs(lam)


def test_lambda_equals_norm_of_T_prime_only_with_det_A_one(rng):
    """Theorem 1's lambda = ||T'||, T' = A T, holds for F = A^-T T^ R A^-1 with det A = 1;
    written with K (K33 = 1) instead, F = K^-T t^ R K^-1 has lambda = ||K t|| / det K."""
    _, R, t = _single_F(rng, "parallel")
    A = normalize_sl3(K_GENERAL)
    F_A = np.linalg.inv(A).T @ hat(t) @ R @ np.linalg.inv(A)
    F_K = np.linalg.inv(K_GENERAL).T @ hat(t) @ R @ np.linalg.inv(K_GENERAL)
    lam_A = selfcal.renormalize_fundamental(F_A, "parallel").scales[0]
    lam_K = selfcal.renormalize_fundamental(F_K, "parallel").scales[0]
    assert np.isclose(lam_A, np.linalg.norm(A @ t), rtol=LAMBDA_RTOL)
    assert np.isclose(lam_K, np.linalg.norm(K_GENERAL @ t) / np.linalg.det(K_GENERAL),
                      rtol=LAMBDA_RTOL)
    assert not np.isclose(lam_K, np.linalg.norm(K_GENERAL @ t), rtol=0.1)


def test_perpendicular_lambda_is_one_eigenvalue_and_horizon_finds_it(rng):
    F, R, t = _single_F(rng, "perpendicular")
    lam = _true_lambda(F, K_GENERAL, R, t)
    r = selfcal.renormalize_fundamental(F, "perpendicular")
    assert len(r.scales) == 2 and r.imag == (0.0, 0.0)
    hit = [abs(abs(s) - abs(lam)) < LAMBDA_RTOL * abs(lam) for s in r.scales]
    assert sum(hit) == 1
    # the true eigenvalue's eigenvector is the line through both epipoles
    i = hit.index(True)
    assert r.horizon_residuals[i] < 1e-12
    assert r.horizon_residuals[1 - i] > 1e-3


def test_perpendicular_true_eigenvalue_can_be_the_smaller_one():
    """Comment 3: either eigenvalue can be the right one (here in pixel coordinates)."""
    larger = []
    for code in ("XY-YZ-ZX", "XZ-YX-ZY"):
        trial = ma_protocol(code, 20.0, rng=0)
        for k, F in enumerate(trial.exact_fundamentals()):
            R, t = trial.scene.relative_pose(0, k + 1)
            lam = abs(_true_lambda(F, trial.K, R, t))
            s = selfcal.renormalize_fundamental(F, "perpendicular").scales
            larger.append(abs(abs(s[0]) - lam) < 1e-9 * lam)
    assert any(larger) and not all(larger)


def test_parallel_eigenvalues_are_complex_and_reported():
    F = ma_protocol("XX-YY-ZZ", 20.0, rng=0).exact_fundamentals()[0]
    r = selfcal.renormalize_fundamental(F, "perpendicular")
    assert r.scales[0] == r.scales[1]
    assert r.imag[0] == -r.imag[1] and abs(r.imag[0]) > 0.1 * abs(r.scales[0])


def test_renormalized_F_satisfies_the_normalized_equation():
    trial = ma_protocol("XX-YY-ZZ", 20.0, rng=3)
    w = trial.K @ trial.K.T
    for F in trial.exact_fundamentals():
        r = selfcal.renormalize_fundamental(F, "parallel")
        (Fn,) = r.normalized(F)
        assert _rel_residual(selfcal.kruppa_equations(Fn), w, Fn) < EXACT


def test_scale_and_sign_of_F_only_scale_lambda(rng):
    F, _, _ = _single_F(rng, "perpendicular")
    a = selfcal.renormalize_fundamental(F, "perpendicular").scales
    b = selfcal.renormalize_fundamental(-3.0 * F, "perpendicular").scales
    assert np.allclose(sorted(np.abs(b)), sorted(3.0 * np.abs(np.array(a))))


# -- Theorem 1 ----------------------------------------------------------------------------

def _max_min_eigenvalue(rows, rng, starts=12):
    """max over the symmetric kernel of the rows of lambda_min(X) / trace(X)."""
    _, s, Vt = np.linalg.svd(rows)
    s = np.concatenate([s, np.zeros(6 - len(s))])
    basis = Vt[s < 1e-10 * s[0]]
    mats = [sym_from_vec(b) for b in basis]

    def f(c):
        X = sum(ci * M for ci, M in zip(c, mats))
        tr = np.trace(X)
        if tr <= 1e-12:
            return 1.0 + abs(tr)
        return -np.linalg.eigvalsh(X)[0] / tr

    best = -np.inf
    for _ in range(starts):
        res = minimize(f, rng.normal(size=len(mats)), method="Nelder-Mead",
                       options={"xatol": 1e-12, "fatol": 1e-14, "maxiter": 4000})
        best = max(best, -res.fun)
    return best, len(mats)


@pytest.mark.parametrize("kind", ["parallel", "perpendicular"])
def test_theorem1_only_the_true_scale_has_a_positive_definite_solution(rng, kind):
    """For special motions, F w F^T = gamma^2 e^ w e^T has a PD solution only for
    gamma^2 = lambda^2 = ||T'||^2 (computed in the calibrated frame, Lemma 3)."""
    F, R, t = _single_F(rng, kind)
    E = K_GENERAL.T @ F @ K_GENERAL  # Lemma 3: same solution structure, w = I
    E /= np.linalg.norm(E)
    lam = selfcal.renormalize_fundamental(E, kind).scales
    true = [s for s in lam if _rel_residual(selfcal.kruppa_equations(E, scale=s),
                                            np.eye(3), E) < EXACT]
    assert len(true) == 1
    good, dim = _max_min_eigenvalue(selfcal.kruppa_equations(E, scale=true[0]), rng)
    assert dim == 4 and good > 0.3  # I / 3 is in the kernel: lambda_min / trace = 1/3
    for f in (0.5, 0.8, 0.95, 1.05, 1.25, 2.0):
        bad, dim = _max_min_eigenvalue(selfcal.kruppa_equations(E, scale=f * true[0]), rng)
        assert dim == 3
        assert bad < PD_MARGIN, f"PD solution at gamma = {f} lambda"


def test_theorem1_fails_for_general_motion(rng):
    """The uniqueness of the scale is special: for a general motion a wrong gamma still
    leaves positive-definite solutions of the single-F equation."""
    F, _, _ = _single_F(rng, "general")
    E = K_GENERAL.T @ F @ K_GENERAL
    E /= np.linalg.norm(E)
    s = selfcal.renormalize_fundamental(E, "parallel").scales[0]  # some gamma
    found = [(_max_min_eigenvalue(selfcal.kruppa_equations(E, scale=f * s), rng)[0])
             for f in (0.9, 1.1)]
    assert max(found) > 1e-3


# -- classification -----------------------------------------------------------------------

@pytest.mark.parametrize("code,expected", [
    ("XX-YY-ZZ", MotionClass.PARALLEL), ("XY-YZ-ZX", MotionClass.PERPENDICULAR),
    ("XZ-YX-ZY", MotionClass.PERPENDICULAR)])
def test_classify_exact_special_motions(code, expected):
    for F in ma_protocol(code, 20.0, rng=5).exact_fundamentals():
        res = selfcal.classify_motion(F, image_size=IMAGE)
        assert res.motion == expected and res.status == Status.OK and res
        key = "epipole_sine" if expected == MotionClass.PARALLEL else "horizon_sine"
        assert res.diagnostics[key] < 1e-10
        assert res.diagnostics.message


def test_classify_general_motion(rng):
    for _ in range(5):
        F, _, _ = _single_F(rng, "general")
        res = selfcal.classify_motion(F)
        assert res.motion == MotionClass.GENERAL
        assert res.diagnostics["epipole_sine"] > 0.05


def test_classify_scale_and_sign_invariant(rng):
    F, _, _ = _single_F(rng, "perpendicular")
    a = selfcal.classify_motion(F, image_size=IMAGE)
    b = selfcal.classify_motion(-250.0 * F, image_size=IMAGE)
    assert a.motion == b.motion == MotionClass.PERPENDICULAR
    assert np.isclose(a.diagnostics["horizon_sine"], b.diagnostics["horizon_sine"],
                      atol=1e-12)


def test_classify_pure_translation_is_degenerate():
    scene = motion_sequence([("X", "Y")], 0.0, 1.0, 0, K=K_GENERAL)  # R = I
    scene = type(scene)(points=scene.points, Ks=scene.Ks, rotations=scene.rotations,
                        translations=(np.zeros(3), np.array([0.0, 40.0, 0.0])),
                        image_size=scene.image_size)
    res = selfcal.classify_motion(scene.fundamental(0, 1))
    assert res.motion == MotionClass.PURE_ROTATION_OR_DEGENERATE
    assert res.status == Status.DEGENERATE and not res
    assert "skew" in res.diagnostics.message


def test_classify_rotation_by_pi_about_the_translation_is_degenerate():
    """Comment 2: R = exp(u^ pi) with u parallel to T gives F ~ e^, no constraint."""
    u = _unit([1.0, 2.0, 3.0])
    F = motion_sequence([(u, u)], 180.0, 1.0, 0, K=K_GENERAL).fundamental(0, 1)
    res = selfcal.classify_motion(F)
    assert res.motion == MotionClass.PURE_ROTATION_OR_DEGENERATE
    assert np.abs(selfcal.kruppa_equations(F, scale=selfcal.renormalize_fundamental(
        F).scales[0])).max() < 1e-12


@pytest.mark.parametrize(("F", "match"), [
    (np.outer([1.0, 2.0, 3.0], [0.5, -1.0, 2.0]), "rank 1"),
    (np.eye(3), "rank 3"),
    (np.zeros((3, 3)), "zero matrix"),
])
def test_a_matrix_that_is_not_an_F_is_bad_input(F, match):
    """One policy for every function that takes an F (selfcal.validation.as_fundamental)."""
    for call in (selfcal.classify_motion, selfcal.kruppa_equations,
                 selfcal.renormalize_fundamental):
        with pytest.raises(InputError, match=match):
            call(F)
    with pytest.raises(InputError, match=match):
        selfcal.calibrate_kruppa([F, F, F])


# -- input validation ---------------------------------------------------------------------

@pytest.mark.parametrize("bad", [np.zeros((3, 4)), np.full((3, 3), np.nan), np.zeros((3, 3)),
                                 "F"])
def test_bad_F_raises(bad):
    with pytest.raises(InputError):
        selfcal.kruppa_equations(bad)
    with pytest.raises(InputError):
        selfcal.renormalize_fundamental(bad)
    with pytest.raises(InputError):
        selfcal.classify_motion(bad)


def test_bad_options_raise():
    F = ma_protocol("XX-YY-ZZ", 20.0, rng=0).exact_fundamentals()[0]
    with pytest.raises(InputError, match="scale"):
        selfcal.kruppa_equations(F, normalized=False)
    with pytest.raises(InputError, match="scale"):
        selfcal.kruppa_equations(F, scale=0.0)
    with pytest.raises(InputError, match="motion"):
        selfcal.renormalize_fundamental(F, "orbital")
    with pytest.raises(InputError, match="parallel_tol"):
        selfcal.classify_motion(F, parallel_tol=-1)
    with pytest.raises(InputError, match="image_size"):
        selfcal.classify_motion(F, image_size=(0, 10))
