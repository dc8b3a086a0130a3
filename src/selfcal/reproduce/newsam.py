"""Newsam, Huynh, Brooks and Pan: the unproven root observation of section 5, and the
coplanar-axes degeneracy of section 4 seen by the two-focal system and the shared quadratic."""

from __future__ import annotations

import numpy as np

from .. import (
    Status,
    focal_lengths_bougnoux,
    focal_lengths_from_fundamental,
    shared_focal_from_fundamental,
)
from ..fundamental import fundamental_8pt
from ..geometry import hat, normalization_transform
from ..simulation import Scene, add_noise, general_motion, look_at, verging_stereo_head
from ._runner import ExperimentResult, Options, Series, experiment, summarize, trial_rng


def _random_fundamentals(n: int, g: np.random.Generator
                         ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``n`` exact pixel F of one camera in uniformly random poses: F, f, principal points."""
    from scipy.spatial.transform import Rotation


    R = Rotation.random(n, random_state=g).as_matrix()
    t = g.normal(size=(n, 3))
    f = g.uniform(300.0, 3000.0, n)
    pp = g.uniform([200.0, 150.0], [1000.0, 800.0], (n, 2))
    K = np.zeros((n, 3, 3))
    K[:, 0, 0] = K[:, 1, 1] = f
    K[:, :2, 2] = pp
    K[:, 2, 2] = 1.0
    Ki = np.linalg.inv(K)
    F = np.swapaxes(Ki, 1, 2) @ hat(t) @ R @ Ki
    return F / np.linalg.norm(F, axis=(1, 2), keepdims=True), f, pp


@experiment("newsam-mu-roots", "how often the roots of eq. (39) satisfy mu1 < -1 < mu2", 10000)
def mu_roots(trials: int, seed: int, opts: Options) -> ExperimentResult:

    g = np.random.default_rng(np.random.SeedSequence([seed, 39]))
    F, f, pp = _random_fundamentals(trials, g)
    r = shared_focal_from_fundamental(F, pp)
    d = r.diagnostics
    quadratic = ~np.asarray(d["linear"], bool) & (r.status != Status.DEGENERATE)
    lo, hi = np.asarray(d["mu_lo"]), np.asarray(d["mu_hi"])
    holds = quadratic & (lo < -1.0) & (hi > -1.0)
    mu_true = (np.asarray(d["scale"]) / f) ** 2 - 1.0
    true_root = quadratic & (np.abs(np.asarray(d["mu"]) - mu_true) < 1e-8 * (1 + np.abs(mu_true)))
    rows = [{"configurations": int(trials), "quadratic": int(quadratic.sum()),
             "mu1_lt_-1_lt_mu2": int(holds.sum()),
             "frequency": float(holds.sum() / max(quadratic.sum(), 1)),
             "admissible_root_is_true": int(true_root.sum())}]
    return ExperimentResult(
        "newsam-mu-roots", "Newsam et al. section 5: roots of the shared-focal quadratic",
        [], "", [], "observed mu1 < -1 < mu2 always (no proof)",
        "uniformly random rotations, Gaussian baselines, f in 300..3000 px, random principal "
        "points, exact F; 'quadratic' counts configurations whose mu^2 coefficient does not "
        "vanish and which are not degenerate", rows=rows)


@experiment("newsam-degeneracy",
            "a stereo head tilted through the coplanar-axes configuration (class i)", 100)
def degeneracy(trials: int, seed: int, opts: Options) -> ExperimentResult:

    elevations = [-8.0, -4.0, -2.0, -1.0, -0.5, 0.0, 0.5, 1.0, 2.0, 4.0, 8.0]
    noise, focal, pp = 0.5, 800.0, (320.0, 240.0)
    two_err, shared_err, class_i, class_ii = [], [], [], []
    for el in elevations:
        e2, es, ci, cii = [], [], [], []
        for t in range(trials):
            g = trial_rng(seed, t)
            scene = verging_stereo_head((4.0, 12.0), g, focal=focal, elevation_deg=el,
                                        num_points=100)
            x1 = add_noise(scene.project(0), noise, g)
            x2 = add_noise(scene.project(1), noise, g)
            F = fundamental_8pt(x1, x2)
            r2 = focal_lengths_from_fundamental(F, pp, pp)
            rs = shared_focal_from_fundamental(F, pp)
            e2.append(50.0 * (abs(r2.f1 - focal) + abs(r2.f2 - focal)) / focal if r2 else None)
            es.append(100.0 * abs(rs.f - focal) / focal if rs else None)
            ci.append(r2.diagnostics["class_i"])
            cii.append(r2.diagnostics["class_ii"])
        two_err.append(e2)
        shared_err.append(es)
        class_i.append(float(np.median(ci)))
        class_ii.append(float(np.median(cii)))
    series: list[Series] = [summarize("shared focal, eq. (39)", shared_err, trials),
                            summarize("two focal lengths, eq. (26)", two_err, trials)]
    return ExperimentResult(
        "newsam-degeneracy", "Newsam et al.: through the coplanar-axes configuration, 0.5 px",
        elevations, "elevation of camera 2's axis out of the baseline plane (deg)", series,
        "class (i) (coplanar axes) is degenerate for two focal lengths; the shared-focal "
        "quadratic still works there",
        "verging head with vergences 4 and 12 deg, f = 800 px, 100 points, 8-point F; a "
        "failed trial is a falsy result (DEGENERATE or IMAGINARY_FOCAL, with its reason)",
        extra={"class_i_score_median": class_i, "class_ii_score_median": class_ii},
        y_label="error of the focal length(s), %")


def simple_intrinsics(f: float, pp: tuple[float, float]) -> np.ndarray:
    """K of a camera with focal length ``f`` px, square pixels, zero skew, principal ``pp``."""
    return np.array([[f, 0.0, pp[0]], [0.0, f, pp[1]], [0.0, 0.0, 1.0]])


@experiment("newsam-mu-roots-noisy",
            "mu1 < -1 < mu2 of eq. (39) on noisy 8-point F (1 px): counted failures", 3000)
def mu_roots_noisy(trials: int, seed: int, opts: Options) -> ExperimentResult:
    """The section-5 observation on F estimated from noisy matches: how often the roots are
    complex, or real without straddling -1 (then no admissible focal length exists)."""

    size, noise = (640, 480), 1.0
    Fs, pps = [], []
    opts.progress.add(trials)
    for t in range(trials):
        g = np.random.default_rng(np.random.SeedSequence([seed, 39, t]))
        f = float(g.uniform(300.0, 3000.0))
        pp = (float(g.uniform(220.0, 420.0)), float(g.uniform(140.0, 340.0)))
        scene = general_motion(g, num_points=50, K1=simple_intrinsics(f, pp), image_size=size)
        x1 = add_noise(scene.project(0), noise, g)
        x2 = add_noise(scene.project(1), noise, g)
        Fs.append(fundamental_8pt(x1, x2))
        pps.append(pp)
        opts.progress.update()
    r = shared_focal_from_fundamental(np.array(Fs), np.array(pps))
    d = r.diagnostics
    quadratic = ~np.asarray(d["linear"], bool) & np.isfinite(np.asarray(d["quad_a"], float))
    lo, hi = np.asarray(d["mu_lo"], float), np.asarray(d["mu_hi"], float)
    complex_ = quadratic & ~(np.isfinite(lo) & np.isfinite(hi))
    holds = quadratic & (lo < -1.0) & (hi > -1.0)
    real_not = quadratic & ~complex_ & ~holds
    rows = [{"configurations": int(trials), "quadratic": int(quadratic.sum()),
             "mu1_lt_-1_lt_mu2": int(holds.sum()), "fails": int((quadratic & ~holds).sum()),
             "fails_complex": int(complex_.sum()), "fails_real": int(real_not.sum()),
             "noise_px": noise}]
    return ExperimentResult(
        "newsam-mu-roots-noisy",
        "Newsam et al. section 5 on noisy F: roots of the shared-focal quadratic", [], "", [],
        "observed mu1 < -1 < mu2 always (exact F, no proof)",
        "general two-view motions (selfcal.simulation.general_motion), f uniform in "
        "300..3000 px, random principal points, 50 points, 1 px noise, rank-2 8-point F; "
        "'fails' = quadratic configurations where the claim does not hold (complex roots, "
        "or real roots on one side of -1)", rows=rows)


@experiment("newsam-class-ii",
            "a two-camera rig rotated through the class (ii) configuration", 100)
def class_ii(trials: int, seed: int, opts: Options) -> ExperimentResult:
    """Class (ii) of Proposition 2: one optical axis, the baseline and the normal to the
    baseline and the other optical axis coplanar, i.e. the projections of the optical axes
    on the plane orthogonal to the baseline are perpendicular (``class_ii`` score 0).

    Camera 1 at the origin looks at (0.5, 0, 0.5); camera 2 at (1, 0, 0) looks at
    (0.5, 0.5 cos d, 0.5 sin d): d = 0 is class (ii) (axes (0.5, 0, 0.5) and (-0.5, 0.5, 0),
    whose components orthogonal to the baseline X are Z and Y). Both cameras see a ball of
    points around (0.5, 0.25, 0.25).
    """

    angles = [-8.0, -4.0, -2.0, -1.0, -0.5, 0.0, 0.5, 1.0, 2.0, 4.0, 8.0]
    noise, focal, pp, size = 0.5, 300.0, (320.0, 240.0), (640, 480)
    K = simple_intrinsics(focal, pp)
    two_err, shared_err, ci, cii = [], [], [], []
    opts.progress.add(len(angles) * trials)
    for d in angles:
        e2, es, a, b = [], [], [], []
        for t in range(trials):
            g = trial_rng(seed, t)
            X = np.array([0.5, 0.25, 0.25]) + g.uniform(-1.0, 1.0, size=(100, 3)) * 0.12
            r = np.radians(d)
            poses = [look_at(np.zeros(3), np.array([0.5, 0.0, 0.5])),
                     look_at(np.array([1.0, 0.0, 0.0]),
                             np.array([0.5, 0.5 * np.cos(r), 0.5 * np.sin(r)]))]
            scene = Scene(points=X, Ks=(K, K), rotations=tuple(p[0] for p in poses),
                          translations=tuple(p[1] for p in poses), image_size=size,
                          name="class ii")
            F = fundamental_8pt(add_noise(scene.project(0), noise, g),
                                add_noise(scene.project(1), noise, g))
            r2 = focal_lengths_from_fundamental(F, pp, pp)
            rs = shared_focal_from_fundamental(F, pp)
            e2.append(50.0 * (abs(r2.f1 - focal) + abs(r2.f2 - focal)) / focal if r2 else None)
            es.append(100.0 * abs(rs.f - focal) / focal if rs else None)
            a.append(r2.diagnostics["class_i"])
            b.append(r2.diagnostics["class_ii"])
            opts.progress.update()
        two_err.append(e2)
        shared_err.append(es)
        ci.append(float(np.median(a)))
        cii.append(float(np.median(b)))
    series = [summarize("shared focal, eq. (39)", shared_err, trials),
              summarize("two focal lengths, eq. (26)", two_err, trials)]
    return ExperimentResult(
        "newsam-class-ii", "Newsam et al.: through the class (ii) configuration, 0.5 px",
        angles, "rotation of camera 2's target about the baseline (deg)", series,
        "class (ii) is degenerate for two focal lengths",
        "f = 300 px, 640x480, 100 points in a ball seen by both, 8-point F; failed = falsy "
        "result (DEGENERATE or IMAGINARY_FOCAL, with its reason)",
        extra={"class_i_score_median": ci, "class_ii_score_median": cii},
        y_label="error of the focal length(s), %")


def linear_8pt_unprojected(x1: np.ndarray, x2: np.ndarray) -> np.ndarray:
    """The normalized linear 8-point F *without* the rank-2 projection (so that the
    least-squares forms of eq. (23) differ from the 3-equation solve of (26))."""
    T1, T2 = normalization_transform(x1), normalization_transform(x2)
    a = np.column_stack([x1, np.ones(len(x1))]) @ T1.T
    b = np.column_stack([x2, np.ones(len(x2))]) @ T2.T
    M = np.einsum("ni,nj->nij", b, a).reshape(len(a), 9)
    F = np.linalg.svd(M)[2][-1].reshape(3, 3)
    F = T2.T @ F @ T1
    return F / np.linalg.norm(F)


def _vec6(S: np.ndarray) -> np.ndarray:
    """Upper triangle of a symmetric matrix, off-diagonals times sqrt(2) (Frobenius norm)."""
    r2 = np.sqrt(2.0)
    return np.array([S[0, 0], S[1, 1], S[2, 2], r2 * S[0, 1], r2 * S[0, 2], r2 * S[1, 2]])


def newsam_system(F: np.ndarray, pp1: tuple[float, float], pp2: tuple[float, float],
                  scale: float) -> tuple[np.ndarray, np.ndarray]:
    """Eq. (23)-(24): ``F F^T = G1 w1 + G2 w2 + G3 w3`` as 6 linear equations ``C w = g``.

    F in pixels (``x2^T F x1 = 0``) is moved to principal points at 0 and units of
    ``scale`` pixels, and scaled to ``||f3|| = 1`` (the paper's conditioning); ``u3`` is the
    left singular vector of the smallest singular value (``F^T u3 = 0`` when F is rank 2).
    Newsam's right factor ``A`` is our camera 1: ``f1 = scale / sqrt(1 - w1)``,
    ``f2 = scale sqrt(1 + w2 / w3)`` (eqs. 18, 19, 22).
    """
    def T(pp: tuple[float, float]) -> np.ndarray:
        return np.array([[scale, 0.0, pp[0]], [0.0, scale, pp[1]], [0.0, 0.0, 1.0]])

    Fn = T(pp2).T @ F @ T(pp1)
    f3 = Fn[:, 2]
    Fn = Fn / np.linalg.norm(f3)
    f3 = Fn[:, 2]
    u3 = np.linalg.svd(Fn)[0][:, 2]
    i3 = np.array([0.0, 0.0, 1.0])
    c = u3 @ i3
    I3 = np.eye(3)
    G1 = np.outer(f3, f3)
    G2 = c**2 * I3 - c * (np.outer(u3, i3) + np.outer(i3, u3)) + np.outer(i3, i3)
    G3 = I3 - np.outer(u3, u3)
    C = np.column_stack([_vec6(G1), _vec6(G2), _vec6(G3)])
    return C, _vec6(Fn @ Fn.T)


def focal_from_omega(w: np.ndarray, scale: float) -> tuple[float, float] | None:
    """``(f1, f2)`` from ``(w1, w2, w3)``, or None when either would be imaginary."""
    a, b = 1.0 - w[0], 1.0 + w[1] / w[2] if w[2] != 0 else -1.0
    if not (np.isfinite(a) and np.isfinite(b)) or a <= 0 or b <= 0:
        return None
    return scale / np.sqrt(a), scale * np.sqrt(b)


def focal_least_squares(F: np.ndarray, pp1, pp2, scale: float, total: bool = False
                        ) -> tuple[float, float] | None:
    """Eq. (23) solved in the least-squares (``total=False``) or total-least-squares sense
    (smallest right singular vector of ``[C | g]``, as the paper suggests after eq. 26)."""
    C, g = newsam_system(F, pp1, pp2, scale)
    if total:
        v = np.linalg.svd(np.column_stack([C, g]))[2][-1]
        if v[3] == 0:
            return None
        w = -v[:3] / v[3]
    else:
        w = np.linalg.lstsq(C, g, rcond=None)[0]
    return focal_from_omega(w, scale)


@experiment("newsam-lstsq",
            "eq. (26) on rank-2 F against least squares / TLS of eq. (23) on full-rank F", 100)
def lstsq(trials: int, seed: int, opts: Options) -> ExperimentResult:

    noise_levels = [0.0, 0.5, 1.0, 2.0, 3.0]
    f1, f2, pp1, pp2, size = 800.0, 1100.0, (330.0, 235.0), (310.0, 250.0), (640, 480)
    scale = float(max(size))
    labels = ["eq. (26), rank-2 8-point F (selfcal)", "least squares, eq. (23), full-rank F",
              "total least squares, eq. (23), full-rank F", "Bougnoux, rank-2 F (selfcal)"]
    errs: dict[str, list[list[float | None]]] = {k: [] for k in labels}
    opts.progress.add(len(noise_levels) * trials)

    def err(est: tuple[float, float] | None) -> float | None:
        return None if est is None else 50.0 * (abs(est[0] - f1) / f1 + abs(est[1] - f2) / f2)

    for s in noise_levels:
        per: dict[str, list[float | None]] = {k: [] for k in labels}
        for t in range(trials):
            g = trial_rng(seed, t)
            scene = general_motion(g, num_points=50, K1=simple_intrinsics(f1, pp1),
                                   K2=simple_intrinsics(f2, pp2), image_size=size)
            x1 = add_noise(scene.project(0), s, g)
            x2 = add_noise(scene.project(1), s, g)
            Ffull = linear_8pt_unprojected(x1, x2)
            F2 = fundamental_8pt(x1, x2)
            r = focal_lengths_from_fundamental(F2, pp1, pp2)
            b = focal_lengths_bougnoux(F2, pp1, pp2)
            per[labels[0]].append(err((r.f1, r.f2) if r else None))
            per[labels[1]].append(err(focal_least_squares(Ffull, pp1, pp2, scale)))
            per[labels[2]].append(err(focal_least_squares(Ffull, pp1, pp2, scale, True)))
            per[labels[3]].append(err((b.f1, b.f2) if b else None))
            opts.progress.update()
        for k in labels:
            errs[k].append(per[k])
    return ExperimentResult(
        "newsam-lstsq", "Newsam et al.: linear system (26) against its least-squares forms",
        noise_levels, "noise sigma (px)", [summarize(k, v, trials) for k, v in errs.items()],
        "(26) could be solved in a total least squares sense (section 4)",
        "general motion (selfcal.simulation.general_motion), f1 = 800, f2 = 1100 px, "
        "50 points; eq. (23) in units of 640 px, F scaled to ||f3|| = 1. On a rank-2 F the "
        "3 extra equations of (23) vanish identically (u3^T F = 0), so least squares and TLS "
        "equal (26) exactly; they differ only on F that are not rank 2. Hartley's SVD method "
        "and Pan et al.'s cubics are cited in one sentence each, which is not enough to "
        "implement them; Bougnoux's closed form stands in as the closed-form peer",
        y_label="mean error of the focal lengths f1 and f2, %")
