"""Ma, Vidal, Kosecka and Sastry (2001): Figures 1, 3-8 and 10, Table I, eq. (15), and
Theorem 4 (calibration from two rotations by chirality).

Every figure runs the section-4 protocol (:mod:`selfcal.reproduce.protocol`, whose reading of
the paper is that of :mod:`selfcal.simulation.protocols`) through the public solvers only,
in the frame the run asks for (pixels by default, as the paper). The error is
``||A - A_est|| / ||A|| * 100``; a trial whose calibrator returns a falsy result counts as a
failure (reported per x value) and is left out of the mean and median.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .. import (
    calibrate_kruppa,
    calibrate_rotating,
    count_kruppa_constraints,
    kruppa_equations,
    refine_calibration,
    renormalize_fundamental,
)
from ..geometry import (
    hat,
    image_transform,
    intrinsics_error,
    intrinsics_from_diac,
    is_positive_definite,
    rotation_about,
    vee,
)
from ..geometry.conics import sym_from_vec, vec_from_sym
from ..kruppa import calibrate_two_rotations
from ..kruppa.chirality import chirality_counts
from ..results import Calibration
from ..simulation import Scene
from ._runner import ExperimentResult, Options, experiment, summarize, trial_rng
from .protocol import (
    Trial,
    from_solver,
    make_trial,
    preconditions,
    solver_frame,
    to_solver_fundamental,
    to_solver_homography,
    to_solver_points,
)

NOISE_LEVELS = [0.0, 0.5, 1.0, 2.0, 3.0, 4.0, 5.0]
REFINED = "refined (maximum likelihood, beyond the paper)"
#: One calibrator: the trial and the run's options -> (K in pixels or None, the Calibration
#: with its candidates mapped to pixels).
Solver = Callable[[Trial, Options], "np.ndarray | None"]


def _in_pixels(cal: Calibration, S: np.ndarray) -> tuple[np.ndarray | None, list[np.ndarray]]:
    K = from_solver(cal.K, S) if cal else None
    return K, [from_solver(c.K, S) for c in cal.candidates]


#: The reproductions run Hartley's method as published: selfcal's check that every H is a
#: conjugate rotation under the recovered K (``calibrate_rotating(rotation_tol=0.03)``, which
#: refuses a translating camera) is opened wide, else it decides Fig. 4 (every translating
#: trial refused) and, in the pixel frame, half of Fig. 3 at 2 px.
PAPER_ROTATION_TOL = 1.0


def rotating_cal(trial: Trial, opts: Options) -> tuple[np.ndarray | None, list[np.ndarray]]:
    """Hartley's linear method in the run's frame."""
    size = trial.scene.image_size
    S, solver_size = solver_frame(opts.frame, size)
    cal = calibrate_rotating([to_solver_homography(H, S) for H in trial.homographies()],
                             image_size=solver_size, precondition=preconditions(opts.frame),
                             rotation_tol=PAPER_ROTATION_TOL)
    return _in_pixels(cal, S)


def kruppa_cal(motion: str, normalization: str = "isotropic"
               ) -> Callable[[Trial, Options], tuple[np.ndarray | None, list[np.ndarray]]]:
    """The linear Kruppa algorithm of one motion class in the run's frame."""

    def solve(trial: Trial, opts: Options) -> tuple[np.ndarray | None, list[np.ndarray]]:
        size = trial.scene.image_size
        S, solver_size = solver_frame(opts.frame, size)
        Fs = [to_solver_fundamental(F, S) for F in trial.fundamentals(normalization)]
        return _in_pixels(calibrate_kruppa(Fs, motion=motion, image_size=solver_size,
                                           precondition=preconditions(opts.frame)), S)

    return solve


def _K(cal_solver: Callable) -> Solver:
    return lambda trial, opts: cal_solver(trial, opts)[0]


def _refined(cal_solver: Callable) -> Solver:
    """Beyond the paper: the linear estimate refined by maximum likelihood over the tracks
    across all views (:func:`selfcal.refine_calibration`, model "full")."""

    def solve(trial: Trial, opts: Options) -> np.ndarray | None:
        K0 = cal_solver(trial, opts)[0]
        if K0 is None:
            return None
        cal = refine_calibration(list(trial.observations), K0, model="full")
        return cal.K if cal else None

    return solve


def _oracle(cal_solver: Callable) -> Solver:
    """The paper's own selection for Figures 7-8: "the best match to the ground truth when
    more than one solution is found". Shown only beside our ground-truth-free choice."""

    def solve(trial: Trial, opts: Options) -> np.ndarray | None:
        cands = cal_solver(trial, opts)[1]
        if not cands:
            return None
        return cands[int(np.argmin([intrinsics_error(trial.K, K) for K in cands]))]

    return solve


def _sweep(name: str, title: str, x: list[float], x_label: str,
           make: Callable[[float, np.random.Generator], Trial],
           solvers: dict[str, Solver], trials: int, seed: int, opts: Options, claim: str,
           notes: str = "", refined: Solver | None = None,
           extra: dict | None = None) -> ExperimentResult:
    if refined is not None and opts.refine:
        solvers = {**solvers, REFINED: refined}
    errors: dict[str, list[list[float | None]]] = {k: [] for k in solvers}
    opts.progress.add(len(x) * trials)
    for xv in x:
        per: dict[str, list[float | None]] = {k: [] for k in solvers}
        for t in range(trials):
            trial = make(xv, trial_rng(seed, t))
            for label, solve in solvers.items():
                K = solve(trial, opts)
                per[label].append(None if K is None else intrinsics_error(trial.K, K))
            opts.progress.update()
        for k in solvers:
            errors[k].append(per[k])
    series = [summarize(k, v, trials) for k, v in errors.items()]
    return ExperimentResult(name, title, list(x), x_label, series, claim, notes,
                            extra=extra or {})


def _trial(code: str, opts: Options, **kw) -> Callable:
    return lambda angle, ratio, noise, g: make_trial(code, angle, ratio, noise, g, opts, **kw)


@experiment("ma-fig3", "pure rotation X-Y, 20 deg, noise 0..5 px (Hartley's linear method)")
def fig3(trials: int, seed: int, opts: Options) -> ExperimentResult:
    mk = _trial("X-Y", opts)
    return _sweep(
        "ma-fig3", "Ma et al. Fig. 3: pure rotation, axes X-Y, 20 deg", NOISE_LEVELS,
        "noise sigma (px)", lambda s, g: mk(20.0, 0.0, s, g),
        {"rotation (Hartley)": _K(rotating_cal)}, trials, seed, opts,
        "rotation: < 6 % at 5 px", refined=_refined(rotating_cal))


@experiment("ma-fig4", "pure-rotation method against the T/R ratio 0..0.5 at 2 px")
def fig4(trials: int, seed: int, opts: Options) -> ExperimentResult:
    mk = _trial("X-Y", opts)
    return _sweep(
        "ma-fig4", "Ma et al. Fig. 4: pure-rotation method with translation, X-Y, 2 px",
        [0.0, 0.1, 0.2, 0.3, 0.4, 0.5], "T/R ratio", lambda r, g: mk(20.0, r, 2.0, g),
        {"rotation (Hartley)": _K(rotating_cal)}, trials, seed, opts,
        "not robust to translation (error grows with T/R)",
        "translation directions are random per trial", refined=_refined(rotating_cal))


@experiment("ma-fig5", "parallel XX-YY-ZZ, 20 deg, T/R 1, noise 0..5 px, both F normalizations")
def fig5(trials: int, seed: int, opts: Options) -> ExperimentResult:
    mk = _trial("XX-YY-ZZ", opts)
    return _sweep(
        "ma-fig5", "Ma et al. Fig. 5: rotation parallel to translation, XX-YY-ZZ, 20 deg",
        NOISE_LEVELS, "noise sigma (px)", lambda s, g: mk(20.0, 1.0, s, g),
        {"parallel, non-isotropic F": _K(kruppa_cal("parallel", "non-isotropic")),
         "parallel, isotropic F": _K(kruppa_cal("parallel", "isotropic"))},
        trials, seed, opts, "parallel: 5 % at 2 px; normalization helps a little",
        refined=_refined(kruppa_cal("parallel", "non-isotropic")))


@experiment("ma-fig6", "parallel case against the rotation angle at 2 px")
def fig6(trials: int, seed: int, opts: Options) -> ExperimentResult:
    mk = _trial("XX-YY-ZZ", opts)
    return _sweep(
        "ma-fig6", "Ma et al. Fig. 6: parallel case against the rotation angle, 2 px",
        [5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 40.0], "rotation angle (deg)",
        lambda a, g: mk(a, 1.0, 2.0, g),
        {"parallel": _K(kruppa_cal("parallel", "non-isotropic"))}, trials, seed, opts,
        "a minimum rotation angle is needed",
        refined=_refined(kruppa_cal("parallel", "non-isotropic")))


def _perpendicular(name: str, angle: float, trials: int, seed: int, opts: Options,
                   claim: str) -> ExperimentResult:
    mk = _trial("XY-YZ-ZX", opts)
    cal = kruppa_cal("perpendicular")
    return _sweep(
        name, f"Ma et al. Fig. {name[-1]}: rotation perpendicular to translation, XY-YZ-ZX, "
        f"{angle:g} deg", NOISE_LEVELS, "noise sigma (px)",
        lambda s, g: mk(angle, 1.0, s, g),
        {"perpendicular (selected without ground truth)": _K(cal),
         "perpendicular (oracle: best candidate, as the paper)": _oracle(cal)},
        trials, seed, opts, claim, refined=_refined(cal))


@experiment("ma-fig7", "perpendicular XY-YZ-ZX, 20 deg, noise 0..5 px")
def fig7(trials: int, seed: int, opts: Options) -> ExperimentResult:
    return _perpendicular("ma-fig7", 20.0, trials, seed, opts,
                          "perpendicular: needs < 0.5 px for 5 % at 20 degrees")


@experiment("ma-fig8", "perpendicular XY-YZ-ZX, 30 deg, noise 0..5 px")
def fig8(trials: int, seed: int, opts: Options) -> ExperimentResult:
    return _perpendicular("ma-fig8", 30.0, trials, seed, opts,
                          "at 30 degrees comparable to the parallel case at 20")


def phi_motions(phi_deg: float) -> list[tuple[np.ndarray, np.ndarray]]:
    """Figure 9 as read here: pair k rotates about axis e_k (X, Y, Z) and translates along
    ``cos(phi) e_k + sin(phi) e_{k+1}``, so phi = 0 is XX-YY-ZZ and phi = 90 is XY-YZ-ZX."""
    e = np.eye(3)
    p = np.radians(phi_deg)
    return [(e[k], np.cos(p) * e[k] + np.sin(p) * e[(k + 1) % 3]) for k in range(3)]


def _real_part_perpendicular(trial: Trial, opts: Options) -> np.ndarray | None:
    """The perpendicular algorithm with the *real part* of a complex eigenvalue pair of
    ``F^T e^`` as the scale (instead of the modulus calibrate_kruppa uses): the comparison
    behind the docs' "real-part penalty". Public pieces only: renormalize_fundamental,
    kruppa_equations; all 2^n real choices, the positive-definite null vector of least
    residual |M w| / |w|."""
    size = trial.scene.image_size
    S, solver_size = solver_frame(opts.frame, size)
    # the solver's coordinates: x_solve = P x_pixels
    P = (image_transform(solver_size) if preconditions(opts.frame) else np.eye(3)) @ S
    Pi = np.linalg.inv(P)
    Fs = [Pi.T @ F @ Pi for F in trial.fundamentals("isotropic")]
    Fs = [F / np.linalg.norm(F) for F in Fs]
    choices: list[list[float]] = []
    for F in Fs:
        r = renormalize_fundamental(F, "perpendicular")
        if r.imag[0] != 0:  # complex pair: its real part, one candidate
            re = np.sign(r.scales[0]) * np.sqrt(max(r.scales[0] ** 2 - r.imag[0] ** 2, 0.0))
            choices.append([float(re)])
        else:
            choices.append(list(r.scales))
    best, best_res = None, np.inf
    for combo in np.array(np.meshgrid(*choices)).reshape(len(Fs), -1).T:
        if np.any(combo == 0):
            continue
        M = np.vstack([kruppa_equations(F, scale=lam) for F, lam in zip(Fs, combo)])
        _, sv, Vt = np.linalg.svd(M)
        w6 = Vt[-1]
        W = np.array([[w6[0], w6[1], w6[2]], [w6[1], w6[3], w6[4]], [w6[2], w6[4], w6[5]]])
        W = -W if np.trace(W) < 0 else W
        if is_positive_definite(W) and sv[-1] < best_res:
            best, best_res = W, sv[-1]
    if best is None:
        return None
    K = np.linalg.solve(P, intrinsics_from_diac(best))
    return K / K[2, 2]


def _complex_fraction(F: list[np.ndarray]) -> float:
    return float(np.mean([renormalize_fundamental(f, "perpendicular").imag[0] != 0 for f in F]))


@experiment("ma-fig10", "both linear algorithms against the axis-translation angle phi")
def fig10(trials: int, seed: int, opts: Options) -> ExperimentResult:
    phis = [0.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 70.0, 80.0, 90.0]
    res = _sweep(
        "ma-fig10", "Ma et al. Fig. 10: error against phi (rotation axis vs translation), 2 px",
        phis, "phi (deg)",
        lambda p, g: make_trial("phi", 20.0, 1.0, 2.0, g, opts, motions=phi_motions(p)),
        {"parallel algorithm": _K(kruppa_cal("parallel")),
         "perpendicular algorithm": _K(kruppa_cal("perpendicular")),
         "perpendicular, real part of complex eigenvalues": _real_part_perpendicular},
        trials, seed, opts,
        "both algorithms close for phi <= 50 degrees, then the perpendicular one degrades; "
        "the eigenvalues of F^T e^ are complex for phi <= 50 and real beyond",
        "pair k: rotation about e_k, translation cos(phi) e_k + sin(phi) e_(k+1)")
    # the eigenvalue transition: fraction of F whose F^T e^ has a complex pair
    exact, noisy = [], []
    for p in phis:
        fe, fn = [], []
        for t in range(trials):
            tr = make_trial("phi", 20.0, 1.0, 2.0, trial_rng(seed, t), opts,
                            motions=phi_motions(p))
            fe.append(_complex_fraction(tr.exact_fundamentals()))
            fn.append(_complex_fraction(tr.fundamentals()))
        exact.append(float(np.mean(fe)))
        noisy.append(float(np.mean(fn)))
    res.extra.update(complex_fraction_exact=exact, complex_fraction_noisy=noisy,
                     real_from_phi_deg=_transition_angles(seed, opts))
    return res


def _transition_angles(seed: int, opts: Options) -> list[float]:
    """Per pair k of Figure 9, the phi (deg, to 0.01) above which the non-zero eigenvalues
    of ``F^T e^`` of the exact F are real (bisection; complex at 0, real at 90)."""

    def is_complex(phi: float, k: int) -> bool:
        tr = make_trial("phi", 20.0, 1.0, 0.0, trial_rng(seed, 0), opts,
                        motions=phi_motions(phi))
        return _complex_fraction([tr.exact_fundamentals()[k]]) == 1.0

    out = []
    for k in range(3):
        lo, hi = 0.0, 90.0
        if not is_complex(lo, k) or is_complex(hi, k):
            out.append(float("nan"))
            continue
        while hi - lo > 0.01:
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if is_complex(mid, k) else (lo, mid)
        out.append(round(hi, 2))
    return out
def lines_points(n: int, g: np.random.Generator, scene: Scene) -> np.ndarray:
    """Figure 2's rig: about ``n`` points (``n // 3 + 1`` per line) on three random lines
    through the cloud, spread log-uniformly out to 1e5 focal units on both sides, all in
    front of every camera (drawn until enough are)."""
    per = n // 3 + 1
    pts = []
    for _ in range(3):
        p0 = np.array([0.0, 0.0, 250.0]) + g.normal(size=3) * 50.0
        d = g.normal(size=3)
        d[2] = abs(d[2]) + 0.5
        d /= np.linalg.norm(d)
        kept = np.empty((0, 3))
        while len(kept) < per:
            s = np.exp(g.uniform(0.0, np.log(1e5), 4 * per)) * g.choice([-1.0, 1.0], 4 * per)
            X = p0 + s[:, None] * d
            front = np.all([(X @ R.T + t)[:, 2] > 1.0
                            for R, t in zip(scene.rotations, scene.translations)], axis=0)
            kept = np.vstack([kept, X[front]])
        pts.append(kept[:per])
    return np.vstack(pts)


THM4_POINTS = [12, 30, 90]


@experiment("ma-thm4", "Theorem 4 / Fig. 2: K from two rotations by chirality", 20)
def thm4(trials: int, seed: int, opts: Options) -> ExperimentResult:
    """Two special motions give 4 < 5 Kruppa constraints (calibrate_kruppa:
    RANK_DEFICIENT); :func:`selfcal.kruppa.calibrate_two_rotations` takes the fifth from
    chirality. Noise-free, as the theorem; the x axis is the number of points."""
    cases = {"parallel XX-YY, point cloud of section 4": ("XX-YY", False),
             "parallel XX-YY, three lines (Fig. 2)": ("XX-YY", True),
             "perpendicular XY-YZ, three lines (Fig. 2)": ("XY-YZ", True)}
    errs = {k: [] for k in cases}
    spread = {k: [] for k in cases}
    inside = {k: [] for k in cases}
    kruppa_status: set[str] = set()
    opts.progress.add(len(THM4_POINTS) * trials * len(cases))
    for n in THM4_POINTS:
        e = {k: [] for k in cases}
        sp = {k: [] for k in cases}
        ins = {k: [] for k in cases}
        for t in range(trials):
            for label, (code, lines) in cases.items():
                g = trial_rng(seed, t)
                tr = make_trial(code, 20.0, 1.0, 0.0, g, opts, num_points=n)
                scene = tr.scene
                if lines:
                    scene = Scene(points=lines_points(n, g, scene), Ks=scene.Ks,
                                  rotations=scene.rotations, translations=scene.translations,
                                  image_size=scene.image_size, name="three lines")
                obs = [scene.project(i) for i in range(scene.num_views)]
                pairs = [(obs[i], obs[j]) for i, j in tr.pairs]
                Fs = [scene.fundamental(i, j) for i, j in tr.pairs]
                S, solver_size = solver_frame(opts.frame, scene.image_size)
                cal = calibrate_two_rotations(
                    [to_solver_fundamental(F, S) for F in Fs],
                    [to_solver_points(a, S) for a, _ in pairs],
                    [to_solver_points(b, S) for _, b in pairs], code_motion(code),
                    image_size=solver_size, precondition=preconditions(opts.frame),
                    num_samples=180)
                kruppa_status.add(str(calibrate_kruppa(Fs, image_size=scene.image_size).status))
                if cal:
                    e[label].append(intrinsics_error(scene.Ks[0], from_solver(cal.K, S)))
                    sc = cal.diagnostics.scores
                    sp[label].append(sc["interval_spread_percent"])
                    truth = sum(b for _, b in chirality_counts(scene.Ks[0], Fs, pairs))
                    ins[label].append(truth == sc["min_behind"])
                else:
                    e[label].append(None)
                opts.progress.update()
        for k in cases:
            errs[k].append(e[k])
            spread[k].append(float(np.median(sp[k])) if sp[k] else float("nan"))
            inside[k].append(float(np.mean(ins[k])) if ins[k] else float("nan"))
    return ExperimentResult(
        "ma-thm4", "Ma et al. Theorem 4 / Fig. 2: calibration from two rotations by chirality",
        [float(n) for n in THM4_POINTS], "points", [summarize(k, v, trials)
                                                     for k, v in errs.items()],
        "K is uniquely determined by two independent rotations if enough points are "
        "available (Theorem 4, Figure 2)",
        "noise-free, 20 deg, T/R 1; the estimate is the middle of the interval of the "
        "one-parameter Kruppa family that chirality keeps; calibrate_kruppa on the same two "
        "F: " + ", ".join(sorted(kruppa_status)),
        extra={"interval_spread_percent_median": spread, "truth_inside_interval": inside,
               "calibrate_kruppa_status": sorted(kruppa_status)})


def code_motion(code: str) -> str:
    return "parallel" if code.split("-")[0][0] == code.split("-")[0][-1] else "perpendicular"


def orbit_scene(g: np.random.Generator, K: np.ndarray) -> Scene:
    """Figure 1: two consecutive orbital motions with independent rotations about the
    centre ``c = (0, 0, 250)`` of a globe, the optical axis always through ``c``.

    View k is view 0 rotated about ``c``: centre ``c + Q_k (C_0 - c)``, orientation
    ``Q_k^T``, with ``Q_1`` and ``Q_2 = Q' Q_1`` about independent random axes through ``c``
    by 10-30 degrees each. Every relative motion is then a rotation about ``c``.
    """
    c = np.array([0.0, 0.0, 250.0])
    X = c + g.normal(size=(50, 3)) * 40.0
    Qs = [np.eye(3)]
    for _ in range(2):
        axis = g.normal(size=3)
        Qs.append(rotation_about(axis / np.linalg.norm(axis),
                                 np.radians(g.uniform(10.0, 30.0))) @ Qs[-1])
    Rs = [Q.T for Q in Qs]
    ts = [-R @ (c + Q @ (-c)) for R, Q in zip(Rs, Qs)]
    return Scene(points=X, Ks=(K, K, K), rotations=tuple(Rs), translations=tuple(ts),
                 image_size=(500, 500), name="two orbital motions")


@experiment("ma-fig1", "Fig. 1: two orbital motions, constraints from 2 and 3 pairwise F", 20)
def fig1(trials: int, seed: int, opts: Options) -> ExperimentResult:
    sets = {"2 F (views 0-1, 1-2)": [(0, 1), (1, 2)],
            "3 F (all pairs)": [(0, 1), (1, 2), (0, 2)]}
    rows = []
    opts.progress.add(trials)
    acc: dict[str, dict[str, set]] = {k: {"per_F_unnormalized": set(),
                                          "per_F_normalized": set(), "unnormalized": set(),
                                          "normalized": set(), "status": set()}
                                      for k in sets}
    for t in range(trials):
        scene = orbit_scene(trial_rng(seed, t), opts.K)
        for name, pairs in sets.items():
            Fs = np.array([scene.fundamental(i, j) for i, j in pairs])
            a = acc[name]
            a["per_F_unnormalized"].add(tuple(
                count_kruppa_constraints(F, scene.Ks[0], normalized=False).count for F in Fs))
            a["per_F_normalized"].add(tuple(
                count_kruppa_constraints(F, scene.Ks[0], normalized=True).count for F in Fs))
            a["unnormalized"].add(count_kruppa_constraints(Fs, scene.Ks[0],
                                                           normalized=False).count)
            a["normalized"].add(count_kruppa_constraints(Fs, scene.Ks[0],
                                                         normalized=True).count)
            a["status"].add(str(calibrate_kruppa(list(Fs), motion="perpendicular",
                                                 image_size=scene.image_size).status))
        opts.progress.update()
    for name, a in acc.items():
        rows.append({"fundamentals": name,
                     "per_F_unnormalized": sorted(a["per_F_unnormalized"]),
                     "per_F_normalized": sorted(a["per_F_normalized"]),
                     "stacked_unnormalized": sorted(a["unnormalized"]),
                     "stacked_normalized": sorted(a["normalized"]),
                     "calibrate_kruppa_perpendicular": sorted(a["status"]),
                     "trials": trials})
    return ExperimentResult(
        "ma-fig1", "Ma et al. Fig. 1: two consecutive orbital motions", [], "", [],
        "unnormalized 1 + 1 + 2 = 4 constraints from the three pairwise F; renormalized "
        "2 + 2 + 2 >= 5",
        "exact F, globe of 50 points about c = (0, 0, 250), rotations of 10-30 deg about "
        "independent random axes through c; counts are Jacobian ranks at the truth "
        "(selfcal.count_kruppa_constraints), stacked = all F jointly. Every motion of an "
        "orbit fixes c, so w = K K^T + a (K c)(K c)^T solves all its Kruppa equations "
        "(docs/kruppa.md): 4 is the most any number of pairwise F of one orbit can give",
        rows=rows)


def _random_motion(kind: str, g: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A rotation axis and a translation direction of the given class (unit vectors)."""
    u = g.normal(size=3)
    u /= np.linalg.norm(u)
    if kind == "parallel":
        return u, u
    t = g.normal(size=3)
    if kind == "perpendicular":
        t -= (t @ u) * u
    return u, t / np.linalg.norm(t)


#: Table I of the paper as (unnormalized, normalized) maximum counts.
PAPER_TABLE1 = {"general": (2, 3), "parallel": (2, 2), "perpendicular": (1, 2)}


@experiment("ma-table1", "constraints per F by motion class, measured beside Table I", 20)
def table1(trials: int, seed: int, opts: Options) -> ExperimentResult:
    rows = []
    for case, (paper_u, paper_n) in PAPER_TABLE1.items():
        counts_u, counts_n = [], []
        for t in range(trials):
            g = trial_rng(seed, t)
            trial = make_trial(case, float(g.uniform(10, 60)), 1.0, 0.0, g, opts,
                               motions=[_random_motion(case, g)])
            F = trial.exact_fundamentals()[0]
            counts_u.append(count_kruppa_constraints(F, trial.K, normalized=False).count)
            counts_n.append(count_kruppa_constraints(F, trial.K, normalized=True).count)
        rows.append({"case": case, "unnormalized": int(max(counts_u)),
                     "normalized": int(max(counts_n)), "paper_unnormalized": paper_u,
                     "paper_normalized": paper_n,
                     "all_trials_equal": bool(len(set(counts_u)) == 1 and
                                              len(set(counts_n)) == 1)})
    return ExperimentResult(
        "ma-table1", "Ma et al. Table I: independent constraints on omega^-1 from one F",
        [], "", [], "general (2, 3), parallel (2, 2), perpendicular (1, 2)",
        "numerical rank of the Jacobian at the true calibration, random motions of each "
        "class, rotation 10-60 deg; the perpendicular unnormalized count is 2, not 1: "
        "Corollary 1's proof drops the (u, u) entry (1 - gamma^2) u^T Y u, which vanishes "
        "only once gamma = 1 is imposed (docs/kruppa.md)", rows=rows)


def _numeric_jacobian(fun: Callable[[np.ndarray], np.ndarray], x: np.ndarray,
                      h: float = 1e-6) -> np.ndarray:
    cols = []
    for i in range(len(x)):
        d = np.zeros_like(x)
        d[i] = h
        cols.append((fun(x + d) - fun(x - d)) / (2 * h))
    return np.column_stack(cols)


def _eq15_ranks(Fs: list[np.ndarray], K: np.ndarray, tol: float = 1e-6
                ) -> tuple[int, int, int]:
    """Ranks of the Jacobians, in the 6 entries of omega^-1 at the truth, of the scale-free
    Kruppa equations (8) alone, stacked with the extra equation (14)/(15), and of (15)
    alone (non-zero: the extra equation does constrain omega, just nothing new)."""
    Es = [K.T @ F @ K for F in Fs]  # calibrated frame: the solution is omega^-1 = I (Lemma 3)

    def kruppa(v: np.ndarray) -> np.ndarray:
        W, out = sym_from_vec(v), []
        for E in Es:
            e = np.linalg.svd(E)[0][:, -1]
            a = (E @ W @ E.T).ravel()
            b = (hat(e) @ W @ hat(e).T).ravel()
            out.append(a / np.linalg.norm(a) - b / np.linalg.norm(b))
        return np.concatenate(out)

    def extra(v: np.ndarray) -> np.ndarray:
        W, out = sym_from_vec(v), []
        Wi = np.linalg.inv(W)
        for E in Es:
            e = np.linalg.svd(E)[0][:, -1]
            a = (E @ W @ E.T).ravel()
            b = (hat(e) @ W @ hat(e).T).ravel()
            lam2 = a @ b / (b @ b)  # the Kruppa ratio of eq. (8)
            alpha = vee(E.T @ hat(e) @ E)  # F^T T'^ F = lambda^2 (A R^T T)^, eq. (14)
            out.append((lam2**2 * (e @ Wi @ e) - alpha @ Wi @ alpha) / (alpha @ Wi @ alpha))
        return np.array(out)

    v0 = vec_from_sym(np.eye(3))
    Jk = _numeric_jacobian(kruppa, v0)
    Je = _numeric_jacobian(extra, v0)

    def rank(J: np.ndarray) -> int:
        s = np.linalg.svd(J, compute_uv=False)
        return int(np.sum(s > tol * s[0]))

    return rank(Jk), rank(np.vstack([Jk, Je])), rank(Je)


@experiment("ma-eq15", "the extra equation (14)/(15) is dependent on Kruppa's equations", 20)
def eq15(trials: int, seed: int, opts: Options) -> ExperimentResult:
    rows = []
    for case in ("general", "parallel", "perpendicular"):
        for n in (1, 2):
            grew = 0
            ranks = set()
            alone = set()
            for t in range(trials):
                g = trial_rng(seed, t)
                trial = make_trial(case, float(g.uniform(10, 60)), 1.0, 0.0, g, opts,
                                   motions=[_random_motion(case, g) for _ in range(n)])
                rk, rb, re_ = _eq15_ranks(trial.exact_fundamentals(), trial.K)
                ranks.add((rk, rb))
                alone.add(re_)
                grew += rb > rk
            rows.append({"case": case, "fundamentals": n,
                         "rank_kruppa": sorted({r[0] for r in ranks}),
                         "rank_with_eq15": sorted({r[1] for r in ranks}),
                         "rank_eq15_alone": sorted(alone),
                         "trials_where_rank_grew": grew, "trials": trials})
    return ExperimentResult(
        "ma-eq15", "Ma et al. section 3.3: is eq. (15) independent of Kruppa's equations?",
        [], "", [], "dependent: the stacked rank does not grow",
        "Jacobian ranks (central differences, relative tolerance 1e-6) in the 6 entries of "
        "omega^-1 at the truth, in the calibrated frame", rows=rows)
