"""Degenerate configurations of the focal solvers (Newsam et al. section 4 and 5), the
shared-focal quadratic's roots, and the failure semantics: never a number without a status."""

from __future__ import annotations

import numpy as np
import pytest

import selfcal
from selfcal import Status
from selfcal.focal import bougnoux_focal_squared
from selfcal.fundamental import fundamental_8pt
from selfcal.geometry import hat, intrinsics, rotation_about
from selfcal.simulation import (
    add_noise,
    look_at,
    pure_rotation,
    pure_translation,
    verging_stereo_head,
)
from test_focal import fundamentals, intrinsics_batch, random_rotations, rel

# Tolerances and sizes, in one place.
EXACT_REL = 1e-9
DEGENERATE_SCORE = 1e-9  # a score on an exactly degenerate configuration (rounding)
N_CLAIM = 10_000  # configurations for the mu1 < -1 < mu2 claim
#: Measured frequency of mu1 < -1 < mu2 over N_CLAIM random configurations (docs/focal.md):
#: it held every time. The test fails if a single configuration violates it.
CLAIM_FREQUENCY = 1.0

PP = (320.0, 240.0)
TWO = ("newsam", "bougnoux")
SHARED = ("newsam", "sturm")
K1, K2 = intrinsics(700.0, PP), intrinsics(900.0, PP)


def F_of(R: np.ndarray, t: np.ndarray, Ka: np.ndarray = K1, Kb: np.ndarray = K2) -> np.ndarray:
    return np.linalg.inv(Kb).T @ hat(np.asarray(t, dtype=float)) @ R @ np.linalg.inv(Ka)


def two(F: np.ndarray, method: str = "newsam", **kw: object) -> selfcal.FocalResult:
    return selfcal.focal_lengths_from_fundamental(F, PP, PP, method, **kw)


def assert_failed(r: selfcal.FocalResult, status: Status, configuration: str | None = None,
                  text: str | None = None) -> None:
    assert not r
    assert r.status is status, r.diagnostics.message
    assert r.f1 is None and r.f2 is None
    assert r.diagnostics.message
    if configuration is not None:
        assert r.diagnostics.configuration == configuration, r.diagnostics.message
    if text is not None:
        assert text in r.diagnostics.message


# ---------------------------------------------------------------------------------------------
# the two classes of Proposition 2


@pytest.mark.parametrize("method", TWO)
@pytest.mark.parametrize("vergence", [(5.0, 5.0), (5.0, 12.0), (0.0, 10.0), (-3.0, 8.0)])
def test_class_i_verging_stereo_head(method: str, vergence: tuple[float, float]) -> None:
    """Optical axes coplanar with the baseline (vergence only): F33 = 0 after the shift."""
    F = verging_stereo_head(vergence, 0, K1=K1, K2=K2).fundamental(0, 1)
    r = two(F, method)
    assert_failed(r, Status.DEGENERATE, "coplanar optical axes", "class (i)")
    assert r.diagnostics["class_i"] < DEGENERATE_SCORE
    assert r.diagnostics["factor_28"] < DEGENERATE_SCORE
    assert r.diagnostics["class_ii"] > 0.1  # the other factor is fine


@pytest.mark.parametrize("method", TWO)
def test_class_i_parallel_optical_axes(method: str) -> None:
    F = F_of(rotation_about([0, 0, 1], 0.4), [1.0, 0.3, 0.2])
    assert_failed(two(F, method), Status.DEGENERATE, "coplanar optical axes")


@pytest.mark.parametrize("method", TWO)
@pytest.mark.parametrize("direction", [(0.3, 1.0, 0.0), (-0.5, 1.0, 0.0), (0.2, -1.0, 0.0)])
def test_class_ii(method: str, direction: tuple[float, float, float]) -> None:
    """Camera 1 looks along z, the baseline is x, camera 2's axis lies in the xy-plane: its
    component perpendicular to the baseline (y) is perpendicular to camera 1's (z), i.e. one
    axis, the baseline and the normal to the baseline and the other axis are coplanar."""
    C2 = np.array([1.0, 0.0, 0.0])
    R, t = look_at(C2, C2 + np.asarray(direction))
    F = F_of(R, t)
    for G in (F, F.T):  # the class is symmetric in the two cameras
        r = two(G, method)
        assert_failed(r, Status.DEGENERATE, "class (ii)", "class (ii)")
        assert r.diagnostics["class_ii"] < DEGENERATE_SCORE
        assert r.diagnostics["factor_29"] < DEGENERATE_SCORE
        assert r.diagnostics["class_i"] > 0.1
    # a shared focal length is still determined there
    for method_shared in SHARED:
        s = selfcal.shared_focal_from_fundamental(F_of(R, t, K1, K1), PP, method_shared)
        assert s and rel(s.f, 700.0) < EXACT_REL


@pytest.mark.parametrize("method", TWO)
def test_baseline_along_an_optical_axis(method: str) -> None:
    R = rotation_about([0.2, 1.0, 0.1], 0.3)
    for t in ([0.0, 0.0, 1.0], R @ [0.0, 0.0, 1.0]):  # along camera 2's, camera 1's axis
        r = two(F_of(R, t), method)
        assert_failed(r, Status.DEGENERATE, "baseline along an optical axis")


@pytest.mark.parametrize("elevation", [0.5, 2.0, 8.0])
def test_scores_are_continuous_and_leave_the_class(elevation: float) -> None:
    """Tilting camera 2 out of the plane of the head leaves class (i): the score grows like
    the sine of the tilt, and the focal lengths are recovered exactly."""
    F = verging_stereo_head((4.0, 9.0), 0, K1=K1, K2=K2,
                            elevation_deg=elevation).fundamental(0, 1)
    r = two(F)
    assert r, r.diagnostics.message
    assert rel(r.f1, 700.0) < EXACT_REL and rel(r.f2, 900.0) < EXACT_REL
    score = r.diagnostics["class_i"]
    assert 0.5 < score / np.sin(np.radians(elevation)) < 5.0


def test_threshold_is_respected() -> None:
    F = verging_stereo_head((4.0, 9.0), 0, K1=K1, K2=K2, elevation_deg=2.0).fundamental(0, 1)
    score = two(F).diagnostics["class_i"]
    assert two(F, threshold=0.5 * score)
    assert_failed(two(F, threshold=2.0 * score), Status.DEGENERATE, "coplanar optical axes")
    assert two(F, threshold=0.0)


# ---------------------------------------------------------------------------------------------
# pure translation and pure rotation: degenerate, never a number


@pytest.mark.parametrize("noise", [0.0, 0.5, 1.0])
def test_pure_translation(noise: float, rng: np.random.Generator) -> None:
    for _ in range(20):
        scene = pure_translation(rng.normal(size=3), rng, focal=rng.uniform(500, 1500))
        if noise == 0:
            F = scene.fundamental(0, 1)
        else:
            F = fundamental_8pt(add_noise(scene.project(0), noise, rng),
                                add_noise(scene.project(1), noise, rng))
        for method in TWO:
            r = two(F, method)
            assert r.status is Status.DEGENERATE and r.f1 is None, r.diagnostics.message
            assert r.diagnostics.configuration in ("pure translation",
                                                   "baseline along an optical axis")
            if noise == 0:
                assert r.diagnostics.configuration == "pure translation"
        for method in SHARED:
            s = selfcal.shared_focal_from_fundamental(F, PP, method)
            assert_failed(s, Status.DEGENERATE, "pure translation")


def test_pure_translation_with_different_focal_lengths() -> None:
    F = F_of(np.eye(3), [0.3, -1.0, 0.4])  # K1 != K2: F is not skew, but has R = I's pattern
    for method in TWO:
        assert_failed(two(F, method), Status.DEGENERATE, "pure translation")


def test_pure_rotation(rng: np.random.Generator) -> None:
    """No translation: F = K2^-T [0]x R K1^-1 = 0 determines nothing."""
    scene = pure_rotation(("X",), 20.0, rng)
    R, t = scene.relative_pose(0, 1)
    F = F_of(R, t)
    assert np.all(F == 0)
    for method in TWO:
        assert_failed(two(F, method), Status.DEGENERATE, "pure rotation", "pure rotation")
    for method in SHARED:
        s = selfcal.shared_focal_from_fundamental(F, PP, method)
        assert_failed(s, Status.DEGENERATE, "pure rotation")
    batch = selfcal.focal_lengths_from_fundamental(np.stack([F, F_of(R, [1.0, 0.2, 0.1])]),
                                                   PP, PP)
    assert batch.status[0] is Status.DEGENERATE and batch.status[1] is Status.OK


# ---------------------------------------------------------------------------------------------
# imaginary focal lengths


def test_imaginary_focal_reports_the_raw_square(rng: np.random.Generator) -> None:
    """Random rank-2 matrices are not all fundamental matrices of real cameras: where the
    literal solve of (26) gives f^2 <= 0, the status is IMAGINARY_FOCAL with that f^2."""
    U = np.linalg.qr(rng.normal(size=(400, 3, 3)))[0]
    V = np.linalg.qr(rng.normal(size=(400, 3, 3)))[0]
    sig = np.stack([np.ones(400), rng.uniform(0.2, 1.0, 400), np.zeros(400)], -1)
    F = (U * sig[:, None, :]) @ V.transpose(0, 2, 1)
    r = selfcal.focal_lengths_from_fundamental(F, (0, 0), (0, 0), scale=1.0)
    C, s = selfcal.focal.newsam_linear_system(F)
    w = np.linalg.solve(C, s[..., None])[..., 0]
    f1sq, f2sq = 1 / (1 - w[:, 0]), 1 + w[:, 1] / w[:, 2]
    generic = (r.diagnostics["class_i"] > 0.05) & (r.diagnostics["class_ii"] > 0.05)
    imag = generic & ((f1sq <= 0) | (f2sq <= 0))
    assert imag.sum() > 20 and (generic & ~imag).sum() > 20
    assert np.all(r.status[imag] == Status.IMAGINARY_FOCAL)
    assert np.all(r.status[generic & ~imag] == Status.OK)
    assert np.allclose(r.diagnostics["f1_squared"][generic], f1sq[generic], rtol=1e-8)
    assert np.allclose(r.diagnostics["f2_squared"][generic], f2sq[generic], rtol=1e-8)
    assert np.all(np.isnan(r.f1[imag]))
    one = selfcal.focal_lengths_from_fundamental(F[np.flatnonzero(imag)[0]], (0, 0), (0, 0),
                                                 scale=1.0)
    assert one.status is Status.IMAGINARY_FOCAL and "f1^2 =" in one.diagnostics.message


def test_shared_imaginary_when_the_focal_lengths_differ() -> None:
    """A strongly unequal pair has no shared focal length with f^2 > 0 on a class (i) head."""
    Ka, Kb = intrinsics(400.0, PP), intrinsics(1600.0, PP)
    F = verging_stereo_head((5.0, 12.0), 0, K1=Ka, K2=Kb).fundamental(0, 1)
    r = selfcal.shared_focal_from_fundamental(F, PP)
    assert not r and r.status in (Status.IMAGINARY_FOCAL, Status.DEGENERATE)
    assert r.f is None


# ---------------------------------------------------------------------------------------------
# the shared focal length (section 5)


@pytest.mark.parametrize("vergence", [(5.0, 12.0), (0.0, 10.0), (5.0, 6.5), (-4.0, 9.0)])
@pytest.mark.parametrize("focal", [450.0, 800.0, 2000.0])
def test_shared_focal_on_a_verging_head(vergence: tuple[float, float], focal: float) -> None:
    """Where the two-focal system is singular (class (i)), (39) becomes linear (F33 = 0) and
    still gives f exactly."""
    F = verging_stereo_head(vergence, 0, focal=focal).fundamental(0, 1)
    assert two(F).diagnostics.configuration == "coplanar optical axes"
    r = selfcal.shared_focal_from_fundamental(F, PP)
    assert r, r.diagnostics.message
    assert rel(r.f, focal) < EXACT_REL and r.f1 == r.f2 == r.f
    assert r.diagnostics["linear"]
    s = selfcal.shared_focal_from_fundamental(F, PP, "sturm")
    assert s and rel(s.f, focal) < EXACT_REL


@pytest.mark.parametrize("vergence", [(5.0, 12.0), (0.0, 10.0), (5.0, 6.5), (-4.0, 9.0)])
@pytest.mark.parametrize("focal", [450.0, 800.0, 2000.0])
def test_sturm_on_a_verging_head_at_four_scales_of_F(vergence: tuple[float, float],
                                                   focal: float) -> None:
    """Sturm's quadratic has the root f^2 = 0 on these heads (its constant term vanishes);
    in rounding it became a tiny positive second root, which was chosen (score 1e-39,
    DEGENERATE) for some scales of the same F: (5, 12) deg at 123 F, (5, 6.5) deg at 0.7 F."""
    F = verging_stereo_head(vergence, 0, focal=focal).fundamental(0, 1)
    for k in (0.7, 3.0, 1.0 + 2.0 ** -52, 123.0):
        s = selfcal.shared_focal_from_fundamental(k * F, PP, "sturm")
        assert s, s.diagnostics.message
        assert rel(s.f, focal) < EXACT_REL


def test_sturm_keeps_a_tiny_root_where_the_linear_equations_do_not_vanish() -> None:
    """Regression (review): the rounding guard for the root f^2 = 0 applied wherever one root
    was 1e-12 of the other, and on this near pure translation (0.057 deg, f1 = 100 px,
    f2 = 71.7 px) dropped the tiny root, kept the far one and ended OK with f = 0.026 px;
    it applies only where the linear equations vanish, and this stays DEGENERATE."""
    F = np.array([[8.454512897349908e-08, -1.6199579780985678e-05, 0.02128738889748725],
                  [1.6122934131734654e-05, -5.8398426742929363e-08, -0.03477779429593903],
                  [-0.01640629057213534, 0.026426857011597076, 0.4428493400178865]])
    for G in (F, F[None]):
        s = selfcal.shared_focal_from_fundamental(G, PP, "sturm")
        assert np.all(np.asarray(s.status) == Status.DEGENERATE)


@pytest.mark.parametrize("method", SHARED)
def test_shared_focal_symmetric_head_is_degenerate(method: str) -> None:
    """Axes meeting at a point equidistant from the two centres (symmetric vergence), and
    parallel axes: the shared-focal equations vanish (Sturm 2001)."""
    for F in (verging_stereo_head((7.0, 7.0), 0, focal=800.0).fundamental(0, 1),
              F_of(rotation_about([0, 0, 1], 0.4), [1.0, 0.3, 0.2], K1, K1)):
        r = selfcal.shared_focal_from_fundamental(F, PP, method)
        assert_failed(r, Status.DEGENERATE, "shared focal not determined")
        assert r.diagnostics["shared_score"] < 1e-9


def test_claim_mu1_below_minus_one_below_mu2(rng: np.random.Generator) -> None:
    """The paper observes mu1 < -1 < mu2 for the roots of (39) but has no proof; over N_CLAIM
    random configurations (uniform rotations, Gaussian baselines, f in 300..3000 px, random
    principal points, no filtering) it held in every one with a non-vanishing mu^2
    coefficient."""
    n = N_CLAIM
    R = random_rotations(n, rng)
    t = rng.normal(size=(n, 3))
    f = rng.uniform(300, 3000, n)
    pp = rng.uniform([200, 150], [1000, 800], (n, 2))
    K = intrinsics_batch(f, pp)
    F = fundamentals(K, K, R, t)
    r = selfcal.shared_focal_from_fundamental(F, pp)
    d = r.diagnostics
    quadratic = ~d["linear"] & (r.status != Status.DEGENERATE)
    assert quadratic.sum() > 0.95 * n
    holds = (d["mu_lo"] < -1.0) & (d["mu_hi"] > -1.0)
    assert holds[quadratic].mean() == CLAIM_FREQUENCY
    # so exactly one root is admissible, and it is the true one
    mu_true = (d["scale"] / f) ** 2 - 1.0
    assert np.max(np.abs(d["mu"][quadratic] - mu_true[quadratic])
                  / (1 + np.abs(mu_true[quadratic]))) < 1e-8


# ---------------------------------------------------------------------------------------------
# failure semantics


def test_never_a_number_without_a_status(rng: np.random.Generator) -> None:
    """A batch of everything: a number exactly where the status is OK, and a message
    naming the reason everywhere else."""
    F = [verging_stereo_head((5.0, 9.0), 0, K1=K1, K2=K2).fundamental(0, 1),
         F_of(np.eye(3), [1.0, 0.0, 0.2]), np.zeros((3, 3)),
         F_of(rotation_about([0.2, 1.0, 0.1], 0.3), [0.0, 0.0, 1.0])]
    U = np.linalg.qr(rng.normal(size=(200, 3, 3)))[0]
    V = np.linalg.qr(rng.normal(size=(200, 3, 3)))[0]
    sig = np.stack([np.ones(200), rng.uniform(0.05, 1.0, 200), np.zeros(200)], -1)
    F = np.concatenate([np.stack(F), (U * sig[:, None, :]) @ V.transpose(0, 2, 1)])
    for method in TWO:
        r = selfcal.focal_lengths_from_fundamental(F, PP, PP, method)
        finite = np.isfinite(r.f1) & np.isfinite(r.f2) & (r.f1 > 0) & (r.f2 > 0)
        assert np.array_equal(finite, r.ok)
        assert np.all(r.status[:4] == Status.DEGENERATE)
        for msg, st in zip(r.diagnostics.message, r.status):
            assert (msg == "ok") == (st is Status.OK) and len(msg) > 1
    for method in SHARED:
        s = selfcal.shared_focal_from_fundamental(F, PP, method)
        finite = np.isfinite(s.f) & (s.f > 0)
        assert np.array_equal(finite, s.ok)
        assert np.all(s.status[1:3] == Status.DEGENERATE)


def test_bougnoux_formula_fails_silently_where_we_report_the_class() -> None:
    """The plain formula gives 0 or NaN on class (i); the same formula here says why."""
    F = verging_stereo_head((5.0, 12.0), 0, K1=K1, K2=K2).fundamental(0, 1)
    T = np.array([[1.0, 0.0, PP[0]], [0.0, 1.0, PP[1]], [0.0, 0.0, 1.0]])
    D = np.diag([400.0, 400.0, 1.0])
    f1sq, f2sq = bougnoux_focal_squared(D @ T.T @ F @ T @ D)  # centred, pixels / 400
    # 0 / 0 in rounding: zero, negative, NaN or a number unrelated to the truth
    raw = [400.0 * np.sqrt(v) if v > 0 else np.nan for v in (f1sq, f2sq)]
    assert not (rel(raw[0], 700.0) < 0.01 and rel(raw[1], 900.0) < 0.01)
    assert_failed(two(F, "bougnoux"), Status.DEGENERATE, "coplanar optical axes")


def test_the_literal_solver_keeps_the_closed_forms_imaginary_verdict():
    """Regression: solver="svd" answered f ~ 5e10 px where the closed form says
    IMAGINARY_FOCAL (rounding near w = 1, f -> infinity, flips the sign of f^2)."""
    F = np.array([[0.0, 0.0, -2.0], [0.0, 0.0, 1.0], [2.0, 0.0, -2024.0]])
    pp = (1712.66, 1059.29)
    closed = selfcal.focal_lengths_newsam(F, pp, pp)
    literal = selfcal.focal_lengths_newsam(F, pp, pp, solver="svd")
    assert closed.status == Status.IMAGINARY_FOCAL
    assert literal.status == Status.IMAGINARY_FOCAL and literal.f1 is None


def test_forward_motion_with_a_pan_is_not_a_pure_translation():
    """Regression: the baseline along the optical axis with a 5-degree pan scored 0.0027
    on the upper-left-block translation score and was refused as a pure translation,
    though eq. (39) gives f exactly there; the one-camera skew score is first order in the
    rotation for any translation."""
    from selfcal.geometry import fundamental_from_pose, intrinsics, rotation_about

    K = intrinsics(800.0, (320.0, 240.0))
    for pan in (5.0, 10.0):
        F = fundamental_from_pose(K, K, rotation_about([0.0, 1.0, 0.0], np.radians(pan)),
                                  np.array([0.0, 0.0, -1.0]))
        r = selfcal.shared_focal_from_fundamental(F, (320.0, 240.0))
        assert r and abs(r.f - 800.0) < 1e-6
    F = fundamental_from_pose(K, K, np.eye(3), np.array([0.0, 0.0, -1.0]))
    r = selfcal.shared_focal_from_fundamental(F, (320.0, 240.0))
    assert r.status == Status.DEGENERATE and r.diagnostics.configuration == "pure translation"


@pytest.mark.parametrize("method", SHARED)
def test_an_essential_matrix_at_its_own_scale_gives_f_exactly(method: str,
                                                              rng: np.random.Generator) -> None:
    """``K^-T [t]x R K^-1`` conditioned at ``scale = f``: an essential matrix, s1 = s2, so
    every basis of the plane is a singular basis and x = 1 (f = scale) solves the equations;
    Sturm's two positive roots are chosen by their distance to 1 there. A quarter turn about
    the optical axis with t along it makes s1 = s2 exactly (the plane pairs' flat case)."""
    quarter = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    motions = [(quarter, np.array([0.0, 0.0, 1.0]))]
    # about one in twenty gives Sturm's quadratic two positive roots
    motions += [(R, rng.normal(size=3)) for R in random_rotations(150, rng)]
    solved = 0
    for k, (R, t) in enumerate(motions):
        f = (500.0, 750.0, 1024.0)[k % 3]
        Ki = np.diag([1.0 / f, 1.0 / f, 1.0])
        E = Ki.T @ hat(t) @ R @ Ki
        r = selfcal.shared_focal_from_fundamental(E, (0.0, 0.0), method, scale=f)
        if k == 0:  # t along the axis of R: no parallax on the axis, degenerate for f
            assert r.status == Status.DEGENERATE
            continue
        if r.status == Status.DEGENERATE:  # a random motion near a degenerate class
            continue
        assert r, r.diagnostics.message
        assert rel(r.f, f) < EXACT_REL, (k, r.f, f)
        solved += 1
    assert solved >= 0.9 * (len(motions) - 1)


def test_the_linear_case_of_39_scores_its_own_derivative() -> None:
    """On a verging head (F33 = 0) (39) is solved as linear, ``b mu + c = 0``: its score is
    ``|b|`` over ``s1^2 + s2^2``, the derivative of that equation, not of the quadratic."""
    for vergence in ((5.0, 12.0), (-4.0, 9.0)):
        F = verging_stereo_head(vergence, 0, focal=800.0).fundamental(0, 1)
        r = selfcal.shared_focal_from_fundamental(F, PP)
        assert r and r.diagnostics["linear"]
        sc = r.diagnostics.scores
        assert rel(sc["shared_score"], abs(sc["quad_b"])) < 1e-12
