"""Newsam, Huynh, Brooks and Pan: the unproven root observation of section 5, and the
coplanar-axes degeneracy of section 4 seen by the two-focal system and the shared quadratic."""

from __future__ import annotations

import numpy as np

from ..fundamental import fundamental_8pt
from ..simulation import add_noise, verging_stereo_head
from ._runner import ExperimentResult, Options, Series, experiment, summarize, trial_rng


def _random_fundamentals(n: int, g: np.random.Generator
                         ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``n`` exact pixel F of one camera in uniformly random poses: F, f, principal points."""
    from scipy.spatial.transform import Rotation

    from ..geometry import hat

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
    from .. import Status, shared_focal_from_fundamental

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
    from .. import focal_lengths_from_fundamental, shared_focal_from_fundamental

    elevations = [-8.0, -4.0, -2.0, -1.0, -0.5, 0.0, 0.5, 1.0, 2.0, 4.0, 8.0]
    noise, focal, pp = 0.5, 800.0, (320.0, 240.0)
    two_err, shared_err, class_i, class_ii = [], [], [], []
    for el in elevations:
        e2, es, ci, cii = [], [], [], []
        for t in range(trials):
            g = trial_rng(seed, t)
            scene = verging_stereo_head((4.0, 12.0), g, focal=focal, elevation_deg=el,
                                        n_points=100)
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
        extra={"class_i_score_median": class_i, "class_ii_score_median": class_ii})
