"""Focal lengths from one F: exact recovery, conventions, invariants, batch semantics, input
validation (selfcal.focal). Degenerate configurations: test_focal_degeneracy.py; the CLI:
test_focal_cli.py."""

from __future__ import annotations

import numpy as np
import pytest

import selfcal
from selfcal import InputError, Status
from selfcal.focal import (
    fast,
    focal_lengths_bougnoux,
    focal_lengths_newsam,
    newsam_linear_system,
    shared_focal_newsam,
    shared_focal_sturm,
)
from selfcal.geometry import hat, intrinsics
from selfcal.simulation import general_motion

# Tolerances, in one place.
EXACT_REL = 1e-9  # exact recovery from an exact F (the bound)
KNOWN_ANSWER = 1e-12  # the known answer
AGREE_REL = 1e-9  # two exact computations of the same quantity (scalar/batch, svd/closed form)
INVARIANCE_REL = 1e-9  # F -> F^T, scale of F, pixel unit
RANK2_AGREE = 1e-8  # a rank-3 F and its best rank-2 approximation
GEOMETRY_MARGIN = 0.1  # true-geometry distance from the degenerate classes for "generic"
N_CONFIGS = 1500  # >= 1000 random configurations per method

TWO = ("newsam", "bougnoux")
SHARED = ("newsam", "sturm")


def random_rotations(n: int, rng: np.random.Generator) -> np.ndarray:
    """Uniform rotations (unit quaternions), (n, 3, 3)."""
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    a, b, c, d = q.T
    return np.stack([a * a + b * b - c * c - d * d, 2 * (b * c - a * d), 2 * (b * d + a * c),
                     2 * (b * c + a * d), a * a - b * b + c * c - d * d, 2 * (c * d - a * b),
                     2 * (b * d - a * c), 2 * (c * d + a * b), a * a - b * b - c * c + d * d],
                    -1).reshape(n, 3, 3)


def intrinsics_batch(f: np.ndarray, pp: np.ndarray) -> np.ndarray:
    K = np.zeros((len(f), 3, 3))
    K[:, 0, 0] = K[:, 1, 1] = f
    K[:, :2, 2] = pp
    K[:, 2, 2] = 1.0
    return K


def fundamentals(K1: np.ndarray, K2: np.ndarray, R: np.ndarray, t: np.ndarray) -> np.ndarray:
    """``F = K2^-T [t]x R K1^-1`` for ``X2 = R X1 + t``, vectorized."""
    return np.linalg.inv(K2).transpose(0, 2, 1) @ hat(t) @ R @ np.linalg.inv(K1)


def geometry(R: np.ndarray, t: np.ndarray) -> dict[str, np.ndarray]:
    """True-geometry distances from the degenerate classes (in camera 2's frame)."""
    tt = t / np.linalg.norm(t, axis=1, keepdims=True)
    z1 = R[:, :, 2]  # camera 1's optical axis
    z2 = np.broadcast_to([0.0, 0.0, 1.0], z1.shape)
    volume = np.abs(np.einsum("ni,ni->n", np.cross(tt, z1), z2))  # class (i): coplanar
    z1p = z1 - np.sum(tt * z1, 1, keepdims=True) * tt
    z2p = z2 - np.sum(tt * z2, 1, keepdims=True) * tt
    perpendicular = np.abs(np.sum(z1p * z2p, 1))  # class (ii): projections perpendicular
    sin1 = np.linalg.norm(np.cross(tt, z1), axis=1)
    sin2 = np.linalg.norm(np.cross(tt, z2), axis=1)
    return {"volume": volume, "perpendicular": perpendicular, "sin1": sin1, "sin2": sin2}


def random_configurations(n: int, rng: np.random.Generator, *, shared_focal: bool = False,
                          margin: float = GEOMETRY_MARGIN) -> dict[str, np.ndarray]:
    """Exact F of random two-view configurations in pixels, away from every degenerate
    class by their true geometry: uniform rotations, Gaussian baselines, focal lengths in
    300..3000 px, principal points off-centre around (640, 480), F at random scales."""
    out: dict[str, list] = {k: [] for k in ("F", "f1", "f2", "pp1", "pp2", "R", "t")}
    have = 0
    while have < n:
        m = 2 * n
        R = random_rotations(m, rng)
        t = rng.normal(size=(m, 3))
        g = geometry(R, t)
        keep = ((g["volume"] > margin) & (g["perpendicular"] > margin)
                & (g["sin1"] > margin) & (g["sin2"] > margin))
        f1 = rng.uniform(300, 3000, m)
        f2 = f1 if shared_focal else rng.uniform(300, 3000, m)
        pp1 = rng.uniform([400, 300], [880, 660], (m, 2))
        pp2 = pp1 if shared_focal else rng.uniform([400, 300], [880, 660], (m, 2))
        F = fundamentals(intrinsics_batch(f1, pp1), intrinsics_batch(f2, pp2), R, t)
        F *= 10.0 ** rng.uniform(-3, 3, (m, 1, 1))
        for k, v in zip(out, (F, f1, f2, pp1, pp2, R, t)):
            out[k].append(v[keep])
        have += int(keep.sum())
    return {k: np.concatenate(v)[:n] for k, v in out.items()}


def rel(a: np.ndarray | float, b: np.ndarray | float) -> np.ndarray:
    return np.abs(np.asarray(a, dtype=float) / np.asarray(b, dtype=float) - 1.0)


# ---------------------------------------------------------------------------------------------
# known answer and conventions


KNOWN_F = np.array([-0.6265377489527094, -0.1392530208531561, -1.0420378420644032,
                    -0.5139391647114737, 0.9541696721680205, -0.1957198670050392,
                    -0.0250214759315877, 0.5815828325966529, 0.3205687368389822]).reshape(3, 3).T


@pytest.mark.parametrize("method", TWO)
def test_known_answer(method: str) -> None:
    r = selfcal.focal_lengths_from_fundamental(KNOWN_F, (0, 0), (0, 0), method)
    assert r and r.status is Status.OK
    assert abs(r.f1 - 1 / 1.351) < KNOWN_ANSWER
    assert abs(r.f2 - 1 / 0.971) < KNOWN_ANSWER
    assert r.f is None and r.method == method


def test_known_answer_literal_svd_path() -> None:
    r = focal_lengths_newsam(KNOWN_F, (0, 0), (0, 0), solver="svd")
    assert abs(r.f1 - 1 / 1.351) < KNOWN_ANSWER and abs(r.f2 - 1 / 0.971) < KNOWN_ANSWER


def test_convention_f1_is_the_camera_of_x1(rng: np.random.Generator) -> None:
    """The paper's right factor (its unprimed f) is our first camera: with
    ``F = K2^-T [t]x R K1^-1`` and ``x2^T F x1 = 0``, f1 belongs to K1."""
    K1, K2 = intrinsics(700.0, (330, 250)), intrinsics(1400.0, (300, 230))
    # camera 2 one unit to the right, turned 20 deg about y and 15 deg about x: the optical
    # axes pass each other well away from the degenerate classes
    from selfcal.geometry import rotation_about

    R = rotation_about([1, 0, 0], np.radians(15)) @ rotation_about([0, 1, 0], np.radians(-20))
    t = -R @ np.array([1.0, 0.2, 0.1])
    X = rng.uniform([-2, -2, 5], [2, 2, 9], (50, 3))
    x1h = X @ K1.T
    x2h = (X @ R.T + t) @ K2.T
    x1, x2 = x1h[:, :2] / x1h[:, 2:], x2h[:, :2] / x2h[:, 2:]
    F = np.linalg.inv(K2).T @ hat(t) @ R @ np.linalg.inv(K1)
    epi = np.sum(np.c_[x2, np.ones(len(x2))] @ F * np.c_[x1, np.ones(len(x1))], axis=1)
    assert np.max(np.abs(epi)) < 1e-9  # the convention of F itself
    for method in TWO:
        r = selfcal.focal_lengths_from_fundamental(F, (330, 250), (300, 230), method)
        assert r, r.diagnostics.message
        assert rel(r.f1, 700.0) < EXACT_REL and rel(r.f2, 1400.0) < EXACT_REL


def test_closed_form_equals_the_papers_linear_system(rng: np.random.Generator) -> None:
    """The basis-free solution is the solution of the paper's C w = s (26), eq. 18, 19, 22."""
    c = random_configurations(300, rng)
    r = focal_lengths_newsam(c["F"], c["pp1"], c["pp2"])
    s = r.diagnostics.scores["scale"]
    # condition by hand: shift, scale, then the paper's C and s
    T1 = np.tile(np.eye(3), (len(s), 1, 1))
    T1[:, :2, 2] = c["pp1"]
    T2 = np.tile(np.eye(3), (len(s), 1, 1))
    T2[:, :2, 2] = c["pp2"]
    D = np.zeros((len(s), 3, 3))
    D[:, 0, 0] = D[:, 1, 1] = s
    D[:, 2, 2] = 1.0
    Fs = D @ T2.transpose(0, 2, 1) @ c["F"] @ T1 @ D
    C, rhs = newsam_linear_system(Fs)
    w = np.linalg.solve(C, rhs[..., None])[..., 0]
    f1 = s * np.sqrt(1.0 / (1.0 - w[:, 0]))  # (18), (22): mu = -w1
    f2 = s * np.sqrt(1.0 + w[:, 1] / w[:, 2])  # (19), (22): nu = w2 / w3
    assert np.max(rel(r.f1, f1)) < AGREE_REL and np.max(rel(r.f2, f2)) < AGREE_REL
    assert np.max(rel(r.f1, c["f1"])) < EXACT_REL
    # |det C| = factor (28) x factor (29) in the paper's conditioning ||f3|| = 1
    assert np.allclose(np.abs(np.linalg.det(C)), r.diagnostics.scores["det_C"], rtol=1e-8)


# ---------------------------------------------------------------------------------------------
# exact recovery over random configurations


@pytest.mark.parametrize("method", TWO)
def test_exact_recovery_two_focal(method: str, rng: np.random.Generator) -> None:
    c = random_configurations(N_CONFIGS, rng)
    r = selfcal.focal_lengths_from_fundamental(c["F"], c["pp1"], c["pp2"], method)
    assert r.is_batch and r.ok.shape == (N_CONFIGS,)
    assert bool(r), np.unique(r.diagnostics.message[~r.ok]).tolist()
    assert np.max(rel(r.f1, c["f1"])) < EXACT_REL
    assert np.max(rel(r.f2, c["f2"])) < EXACT_REL


def test_exact_recovery_literal_svd_path(rng: np.random.Generator) -> None:
    c = random_configurations(N_CONFIGS, rng)
    r = focal_lengths_newsam(c["F"], c["pp1"], c["pp2"], solver="svd")
    assert bool(r)
    assert np.max(rel(r.f1, c["f1"])) < EXACT_REL and np.max(rel(r.f2, c["f2"])) < EXACT_REL


@pytest.mark.parametrize("method", SHARED)
def test_exact_recovery_shared_focal(method: str, rng: np.random.Generator) -> None:
    c = random_configurations(N_CONFIGS, rng, shared_focal=True)
    r = selfcal.shared_focal_from_fundamental(c["F"], c["pp1"], method)
    assert bool(r), np.unique(r.diagnostics.message[~r.ok]).tolist()
    assert np.max(rel(r.f, c["f1"])) < EXACT_REL
    assert np.array_equal(r.f1, r.f) and np.array_equal(r.f2, r.f)


def test_shared_focal_with_two_principal_points(rng: np.random.Generator) -> None:
    c = random_configurations(200, rng)
    K1 = intrinsics_batch(c["f1"], c["pp1"])
    K2 = intrinsics_batch(c["f1"], c["pp2"])  # one focal, two principal points
    F = fundamentals(K1, K2, c["R"], c["t"])
    for method in SHARED:
        r = selfcal.shared_focal_from_fundamental(F, c["pp1"], method, principal_point2=c["pp2"])
        assert bool(r) and np.max(rel(r.f, c["f1"])) < EXACT_REL


@pytest.mark.parametrize("method", TWO)
def test_single_calls_match_the_batch(method: str, rng: np.random.Generator) -> None:
    c = random_configurations(100, rng)
    batch = selfcal.focal_lengths_from_fundamental(c["F"], c["pp1"], c["pp2"], method)
    for i in range(100):
        one = selfcal.focal_lengths_from_fundamental(c["F"][i], c["pp1"][i], c["pp2"][i], method)
        assert one.status == batch.status[i]
        assert rel(one.f1, batch.f1[i]) < AGREE_REL and rel(one.f2, batch.f2[i]) < AGREE_REL
        for key in ("class_i", "class_ii", "f1_squared"):
            assert rel(one.diagnostics[key], batch.diagnostics[key][i]) < AGREE_REL


@pytest.mark.parametrize("method", SHARED)
def test_single_shared_calls_match_the_batch(method: str, rng: np.random.Generator) -> None:
    c = random_configurations(100, rng, shared_focal=True)
    batch = selfcal.shared_focal_from_fundamental(c["F"], c["pp1"], method)
    for i in range(100):
        one = selfcal.shared_focal_from_fundamental(c["F"][i], c["pp1"][i], method)
        assert one.status == batch.status[i] and rel(one.f, batch.f[i]) < AGREE_REL
        assert one.f1 == one.f2 == one.f


# ---------------------------------------------------------------------------------------------
# invariants


@pytest.mark.parametrize("method", TWO)
def test_transpose_swaps_the_cameras(method: str, rng: np.random.Generator) -> None:
    c = random_configurations(500, rng)
    r = selfcal.focal_lengths_from_fundamental(c["F"], c["pp1"], c["pp2"], method)
    rt = selfcal.focal_lengths_from_fundamental(c["F"].transpose(0, 2, 1), c["pp2"], c["pp1"],
                                                method)
    assert bool(r) and bool(rt)
    assert np.max(rel(rt.f1, r.f2)) < INVARIANCE_REL and np.max(rel(rt.f2, r.f1)) < INVARIANCE_REL
    # the class-(i) score is symmetric (|F33| and ||F|| do not change)
    assert np.allclose(rt.diagnostics["class_i"], r.diagnostics["class_i"], rtol=1e-9)


@pytest.mark.parametrize("shared", [False, True])
def test_invariance_to_the_scale_and_sign_of_F(shared: bool, rng: np.random.Generator) -> None:
    c = random_configurations(300, rng, shared_focal=shared)
    k = 10.0 ** rng.uniform(-8, 8, (300, 1, 1)) * rng.choice([-1, 1], (300, 1, 1))
    for method in SHARED if shared else TWO:
        if shared:
            a = selfcal.shared_focal_from_fundamental(c["F"], c["pp1"], method)
            b = selfcal.shared_focal_from_fundamental(c["F"] * k, c["pp1"], method)
        else:
            a = selfcal.focal_lengths_from_fundamental(c["F"], c["pp1"], c["pp2"], method)
            b = selfcal.focal_lengths_from_fundamental(c["F"] * k, c["pp1"], c["pp2"], method)
        assert np.array_equal(a.status, b.status)
        assert np.max(rel(a.f1, b.f1)) < INVARIANCE_REL and np.max(rel(a.f2, b.f2)) < (
            INVARIANCE_REL)
        for key in ("class_i", "class_ii"):
            assert np.allclose(a.diagnostics[key], b.diagnostics[key], rtol=1e-9)


@pytest.mark.parametrize("unit", [1e-3, 0.5, 4.0])
def test_invariance_to_the_pixel_unit(unit: float, rng: np.random.Generator) -> None:
    """Pixels ``x' = unit x``: ``F' = D^-1 F D^-1`` (D = diag(unit, unit, 1)), f' = unit f;
    with the default conditioning scale even the scores are unchanged."""
    c = random_configurations(300, rng)
    Di = np.diag([1 / unit, 1 / unit, 1.0])
    F2 = Di @ c["F"] @ Di
    for method in TWO:
        a = selfcal.focal_lengths_from_fundamental(c["F"], c["pp1"], c["pp2"], method)
        b = selfcal.focal_lengths_from_fundamental(F2, unit * c["pp1"], unit * c["pp2"], method)
        assert np.array_equal(a.status, b.status)
        assert np.max(rel(b.f1, unit * a.f1)) < INVARIANCE_REL
        assert np.max(rel(b.f2, unit * a.f2)) < INVARIANCE_REL
        assert np.allclose(a.diagnostics["class_i"], b.diagnostics["class_i"], rtol=1e-9)
    s = selfcal.shared_focal_from_fundamental(F2, unit * c["pp1"], principal_point2=unit * c["pp2"])
    s0 = selfcal.shared_focal_from_fundamental(c["F"], c["pp1"], principal_point2=c["pp2"])
    ok = s.ok & s0.ok
    assert np.array_equal(s.status, s0.status)
    assert np.max(rel(s.f[ok], unit * s0.f[ok])) < INVARIANCE_REL


def test_explicit_scale_does_not_change_the_estimate(rng: np.random.Generator) -> None:
    c = random_configurations(200, rng)
    base = selfcal.focal_lengths_from_fundamental(c["F"], c["pp1"], c["pp2"])
    for scale in (300.0, 3000.0, np.sqrt(c["f1"] * c["f2"])):
        r = selfcal.focal_lengths_from_fundamental(c["F"], c["pp1"], c["pp2"], scale=scale)
        ok = r.ok & base.ok
        assert ok.mean() > 0.9
        assert np.max(rel(r.f1[ok], base.f1[ok])) < AGREE_REL
    assert np.allclose(r.diagnostics["scale"], np.sqrt(c["f1"] * c["f2"]))


def test_scores_are_the_geometry_at_the_focal_length(rng: np.random.Generator) -> None:
    """With the conditioning scale at the (shared) focal length F is essential and the scores
    are the documented geometric quantities."""
    c = random_configurations(300, rng, shared_focal=True, margin=0.0)
    r = selfcal.focal_lengths_from_fundamental(c["F"], c["pp1"], c["pp1"], scale=c["f1"])
    g = geometry(c["R"], c["t"])
    assert np.allclose(r.diagnostics["class_i"], g["volume"], atol=1e-9)
    assert np.allclose(r.diagnostics["class_ii"], g["perpendicular"], atol=1e-9)


# ---------------------------------------------------------------------------------------------
# rank-3 input: rank 2 is enforced implicitly


@pytest.mark.parametrize("noise", [1e-7, 1e-4, 3e-2])
def test_rank3_F_uses_its_best_rank2_approximation(noise: float, rng: np.random.Generator
                                                   ) -> None:
    """A noisy F of rank 3 gives the same focal lengths as its SVD rank-2 projection, through
    every u3 path (cofactor column, power steps, LAPACK fallback)."""
    c = random_configurations(200, rng)
    # conditioned coordinates (principal points at 0, pixels / sqrt(f1 f2)), where the solver
    # works and where "best rank-2 approximation" is meant
    s = np.sqrt(c["f1"] * c["f2"])
    K1 = intrinsics_batch(c["f1"] / s, np.zeros((200, 2)))
    K2 = intrinsics_batch(c["f2"] / s, np.zeros((200, 2)))
    Fc = fundamentals(K1, K2, c["R"], c["t"])
    Fc /= np.linalg.norm(Fc, axis=(1, 2), keepdims=True)
    Fn = Fc + noise * rng.normal(size=Fc.shape)
    U, sv, Vt = np.linalg.svd(Fn)
    sv[:, 2] = 0.0
    F2 = (U * sv[:, None, :]) @ Vt
    zero = np.zeros(2)
    for method in TWO:
        a = selfcal.focal_lengths_from_fundamental(Fn, zero, zero, method, scale=1.0)
        b = selfcal.focal_lengths_from_fundamental(F2, zero, zero, method, scale=1.0)
        both = a.ok & b.ok
        assert both.mean() > 0.8
        if method == "newsam":  # Bougnoux's formula uses F itself, not its projection
            assert np.max(rel(a.f1[both], b.f1[both])) < RANK2_AGREE
            assert np.max(rel(a.f2[both], b.f2[both])) < RANK2_AGREE
        assert np.median(a.diagnostics.residual) > 0.1 * noise
        assert np.all(b.diagnostics.residual < 1e-12)
    K = intrinsics_batch(c["f1"] / s, np.zeros((200, 2)))  # one focal length
    Fc = fundamentals(K, K, c["R"], c["t"])
    Fn = Fc / np.linalg.norm(Fc, axis=(1, 2), keepdims=True) + noise * rng.normal(size=Fc.shape)
    U, sv, Vt = np.linalg.svd(Fn)
    sv[:, 2] = 0.0
    F2 = (U * sv[:, None, :]) @ Vt
    a = selfcal.shared_focal_from_fundamental(Fn, zero, scale=1.0)
    b = selfcal.shared_focal_from_fundamental(F2, zero, scale=1.0)
    both = a.ok & b.ok
    assert both.mean() > 0.8
    assert np.max(rel(a.f[both], b.f[both])) < RANK2_AGREE


# ---------------------------------------------------------------------------------------------
# results


def test_batch_result_semantics(rng: np.random.Generator) -> None:
    c = random_configurations(20, rng)
    F = c["F"].copy()
    F[3] = 0.0  # pure rotation: DEGENERATE
    F[7] = np.diag([1.0, 1.0, 0.0]) @ hat([0.0, 0.0, 1.0])  # R = I, t = z: not determined
    r = selfcal.focal_lengths_from_fundamental(F, c["pp1"], c["pp2"])
    assert not r and r.ok.dtype == bool and r.ok.shape == (20,)
    assert r.status.shape == (20,) and r.status[3] == Status.DEGENERATE
    assert np.all(np.isnan(r.f1[~r.ok])) and np.all(np.isfinite(r.f1[r.ok]))
    assert r.ok.sum() == 18
    d = r.diagnostics
    assert d.message.shape == (20,) and d.configuration[3] == "pure rotation"
    assert d.singular_values is None and d.residual.shape == (20,)
    for key in ("class_i", "class_ii", "factor_28", "factor_29", "det_C", "f1_squared"):
        assert d[key].shape == (20,)
    js = r.as_dict()
    assert js["status"][3] == "DEGENERATE" and js["f1"][3] is None


def test_single_result_semantics() -> None:
    r = selfcal.focal_lengths_from_fundamental(KNOWN_F, (0, 0), (0, 0))
    assert isinstance(r.f1, float) and r.status == "OK" and not r.is_batch
    assert r.diagnostics.singular_values.shape == (3,)
    assert "f1 =" in r.diagnostics.message
    bad = selfcal.focal_lengths_from_fundamental(np.zeros((3, 3)), (0, 0), (0, 0))
    assert not bad and bad.f1 is None and bad.f2 is None


def test_lower_level_names() -> None:
    assert focal_lengths_bougnoux(KNOWN_F, (0, 0), (0, 0)).method == "bougnoux"
    F = general_motion(0).fundamental(0, 1)
    assert rel(shared_focal_newsam(F, (320, 240)).f, 800.0) < EXACT_REL
    assert rel(shared_focal_sturm(F, (320, 240)).f, 800.0) < EXACT_REL
    assert selfcal.focal_lengths_from_fundamental is selfcal.focal.focal_lengths_from_fundamental


# ---------------------------------------------------------------------------------------------
# input validation


@pytest.mark.parametrize("F, match", [
    (np.ones((3, 4)), "shape"),
    (np.ones((2, 3, 2)), "shape"),
    (np.full((3, 3), np.nan), "finite"),
    (np.eye(3)[None][:0], "empty"),
    ("F", "numbers"),
    (np.outer([1.0, 2.0, 3.0], [0.5, -1.0, 2.0]), "rank"),
])
def test_bad_F_raises(F: object, match: str) -> None:
    for call in (lambda: selfcal.focal_lengths_from_fundamental(F, (0, 0), (0, 0)),
                 lambda: selfcal.shared_focal_from_fundamental(F, (0, 0))):
        with pytest.raises(InputError, match=match):
            call()


def test_bad_arguments_raise() -> None:
    F = KNOWN_F
    cases = [
        lambda: selfcal.focal_lengths_from_fundamental(F, (0, 0, 0), (0, 0)),
        lambda: selfcal.focal_lengths_from_fundamental(F, (0, 0), [np.inf, 0]),
        lambda: selfcal.focal_lengths_from_fundamental(F, (0, 0), (0, 0), method="x"),
        lambda: selfcal.focal_lengths_from_fundamental(F, (0, 0), (0, 0), scale=-1.0),
        lambda: selfcal.focal_lengths_from_fundamental(F, (0, 0), (0, 0), scale=[1.0, 2.0]),
        lambda: selfcal.focal_lengths_from_fundamental(F, (0, 0), (0, 0), threshold=-1),
        lambda: selfcal.focal_lengths_from_fundamental(np.stack([F, F]), np.zeros((3, 2)),
                                                       (0, 0)),
        lambda: selfcal.shared_focal_from_fundamental(F, (0, 0), method="bougnoux"),
        lambda: focal_lengths_newsam(F, (0, 0), (0, 0), solver="qr"),
    ]
    for call in cases:
        with pytest.raises(InputError):
            call()


def test_a_rank_two_F_far_from_the_scale_is_not_called_rank_three(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """A rank-2 F (s3/s1 ~ 1e-17) whose estimate, 0.15 px, is re-solved far below |pp|: the
    numpy batch's conditioned determinant called it rank 3 ("at indices []") where one F
    per call, on the entries' own determinant, solves it. The batch decides by that same
    determinant now."""
    monkeypatch.setenv("SELFCAL_NUMBA", "0")
    F = np.array([[0.07212475887145241, -0.0020319088327110098, -0.05169085641231763],
                  [-0.15152044266102113, -0.011250854228305877, -0.1014333331966299],
                  [-0.05448627286924673, -0.0752437763733208, -1.0]])
    pp1, pp2 = (736.8575586051621, 364.6270076929817), (687.608464364411, 325.7243479590211)
    one = selfcal.shared_focal_from_fundamental(F, pp1, principal_point2=pp2)
    batch = selfcal.shared_focal_from_fundamental(np.stack([F] * 3), pp1, principal_point2=pp2)
    assert one and batch, batch.diagnostics.message
    np.testing.assert_allclose(batch.f, one.f, rtol=1e-12)
    # a rank-3 F in the same batch is still named
    G = np.stack([F, np.diag([1.0, 2.0, 3.0]), F])
    with pytest.raises(InputError, match=r"rank 3 at indices \[1\]"):
        selfcal.shared_focal_from_fundamental(G, pp1, principal_point2=pp2)


@pytest.mark.parametrize("numba", ["0", "1"])
def test_a_rank_three_F_unbalanced_for_pixels_is_refused_on_every_path(
        monkeypatch: pytest.MonkeyPatch, numba: str) -> None:
    """A clearly rank-3 F (|det F| / ||F||^3 = 0.075) whose entries are all of one size: in the
    frame conditioned for pixels at |pp| = 5000 it is rank 2 to 1e-8, and the numpy batch,
    deciding there, returned IMAGINARY_FOCAL where one F raises. Every path raises now."""
    if numba == "1":
        if not fast.available():
            pytest.skip("numba is not installed")
        monkeypatch.setattr(fast, "MIN_BATCH", 1)
    monkeypatch.setenv("SELFCAL_NUMBA", numba)
    G = np.array([[-1.1257071150716462, 0.1799796326252272, 0.547786473636951],
                  [-2.585255246928849, -0.36550605758260646, -0.12481421650383938],
                  [-0.34522803859657514, 1.4862370475991464, -0.3619908418937466]])
    pp = (4000.0, 3000.0)
    with pytest.raises(InputError, match="rank 3"):
        selfcal.shared_focal_from_fundamental(G, pp)
    for solve in (lambda A: selfcal.shared_focal_from_fundamental(A, pp),
                  lambda A: selfcal.focal_lengths_from_fundamental(A, pp, pp)):
        with pytest.raises(InputError, match=r"rank 3 at indices \[1\]"):
            solve(np.stack([KNOWN_F, G, KNOWN_F]))


@pytest.mark.parametrize("scale", [1e-4, 1e-9])
def test_a_scale_far_from_the_focal_lengths_is_blamed_not_F(scale: float) -> None:
    """A rank-2 pixel F (f = 800 px) at a given scale of 1e-4 px is numerically rank 1 in the
    conditioned frame; that was reported as a rank-1 F. A genuine rank-1 F still is."""
    F = _pixel_F(800.0, (320.0, 240.0))
    assert selfcal.shared_focal_from_fundamental(F, (320.0, 240.0)).f == pytest.approx(800.0)
    with pytest.raises(InputError, match=r"scale: F is rank 2, but numerically rank 1"):
        selfcal.shared_focal_from_fundamental(F, (320.0, 240.0), scale=scale)
    with pytest.raises(InputError, match=r"scale: .* at indices \[1\]"):
        selfcal.focal_lengths_from_fundamental(np.stack([F, F]), (320.0, 240.0),
                                               (320.0, 240.0), scale=np.array([800.0, scale]))
    with pytest.raises(InputError, match=r"F: expected rank 2, .*rank 1\) at indices \[1\]"):
        selfcal.shared_focal_from_fundamental(
            np.stack([F, np.outer([1.0, 2.0, 3.0], [1.0, 0.0, 1.0])]), (320.0, 240.0))


def _pixel_F(f: float, pp: tuple[float, float]) -> np.ndarray:
    R = np.array([[0.9553, -0.0150, 0.2953], [0.0443, 0.9943, -0.0927], [-0.2923, 0.1058,
                                                                          0.9506]])
    U, _, Vt = np.linalg.svd(R)
    Ki = np.linalg.inv(intrinsics(f, pp))
    return Ki.T @ hat([1.0, 0.2, 0.1]) @ (U @ Vt) @ Ki


def test_rank_deficient_batch_names_the_items() -> None:
    F = np.stack([KNOWN_F, np.outer([1.0, 2.0, 3.0], [1.0, 0.0, 1.0]), KNOWN_F])
    with pytest.raises(InputError, match=r"indices \[1\]"):
        selfcal.focal_lengths_from_fundamental(F, (0, 0), (0, 0))


def test_sturm_on_a_head_whose_linear_equations_vanish_has_a_finite_residual() -> None:
    """A verging head whose linear equations vanish identically (all their coefficients 0):
    the quadratic gives f, and the residual of the linear equations is 0 (every x satisfies
    them), not 0 / 0 = NaN beside an OK status. At other scales of F too: 3 F, (1 + 2^-52) F and
    1e-3 F leave coefficients of 1e-17 to 1e-19 (rounding), and their ratio gave a residual
    of 1.1 to 11."""
    F = np.array([[0.0, -6.3866349046372555e-06, 0.0015327923771129414],
                  [-5.167482728168753e-06, 0.0, 0.02539013612612067],
                  [0.0012401958547605006, -0.021225759837910106, -0.9994503091705356]])
    newsam = selfcal.shared_focal_from_fundamental(F, (320.0, 240.0), "newsam")
    for k in (1.0, 3.0, 1.0 + 2.0 ** -52, 1e-3):
        one = selfcal.shared_focal_from_fundamental(k * F, (320.0, 240.0), "sturm")
        batch = selfcal.shared_focal_from_fundamental(k * F[None], (320.0, 240.0), "sturm")
        assert one and batch
        assert one.diagnostics.residual == 0.0 and batch.diagnostics.residual[0] == 0.0
        assert one.diagnostics["linear_score"] < 1e-15
        assert abs(one.f / newsam.f - 1) < 1e-9


@pytest.mark.parametrize("pp, match", [(("320", "240"), "strings"), ((True, False), "booleans"),
                                       ((3e154, 1.0), "within"),
                                       ((10**400, 1), "float64's range"),
                                       ((2**70, 1), "within"), ((2**70, "1"), "objects")])
def test_one_F_and_a_batch_refuse_the_same_principal_points(pp: tuple, match: str) -> None:
    """One F's plain-Python path took strings and booleans (float() does) where a batch
    refuses them; a principal point beyond 1e9 px overflowed the conditioning (3e154 px was
    reported as a rank-1 F). Python integers beyond int64 (numpy keeps them as objects) are
    numbers: 2**70 px is refused for its size, 10**400 as beyond float64, not as "Python
    objects"."""
    for G in (KNOWN_F, KNOWN_F[None]):
        with pytest.raises(InputError, match=match):
            selfcal.shared_focal_from_fundamental(G, pp)
        with pytest.raises(InputError, match=match):
            selfcal.focal_lengths_from_fundamental(G, (0.0, 0.0), pp)


@pytest.mark.parametrize("kwargs, match", [
    ({"scale": 10**400}, "float64's range"), ({"threshold": 10**400}, "float64's range"),
    ({"threshold": "0.001"}, "threshold: expected a number"),
    ({"threshold": True}, "threshold: expected a number")])
def test_one_F_and_a_batch_refuse_the_same_scale_and_threshold(kwargs: dict, match: str
                                                               ) -> None:
    """A Python integer beyond float64 as the scale or the threshold raised OverflowError on
    one F (float() of it); a string or a boolean threshold was taken (float() takes them)."""
    for G in (KNOWN_F, KNOWN_F[None]):
        with pytest.raises(InputError, match=match):
            selfcal.shared_focal_from_fundamental(G, (0.0, 0.0), **kwargs)
        with pytest.raises(InputError, match=match):
            selfcal.focal_lengths_from_fundamental(G, (0.0, 0.0), (0.0, 0.0), **kwargs)
