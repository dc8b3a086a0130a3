"""Ma, Vidal, Kosecka and Sastry (2001), section 4: Figures 3-8 and 10, Table I, eq. (15).

Every figure runs the section-4 protocol of :mod:`selfcal.simulation.protocols` (its docstring
says how the paper's text is read) through the public solvers only. The error is
``||A - A_est|| / ||A|| * 100``; a trial whose calibrator returns a falsy result counts as a
failure (reported per x value) and is left out of the mean and median.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..geometry import intrinsics_error
from ..simulation import MaTrial, ma_protocol
from ._runner import ExperimentResult, experiment, summarize, trial_rng

NOISE_LEVELS = [0.0, 0.5, 1.0, 2.0, 3.0, 4.0, 5.0]
Solver = Callable[[MaTrial], "np.ndarray | None"]


def _rotating(trial: MaTrial) -> np.ndarray | None:
    from .. import calibrate_rotating

    cal = calibrate_rotating(trial.homographies(), image_size=trial.scene.image_size)
    return cal.K if cal else None


def _kruppa(motion: str, normalization: str = "isotropic") -> Solver:
    def solve(trial: MaTrial) -> np.ndarray | None:
        from .. import calibrate_kruppa

        cal = calibrate_kruppa(trial.fundamentals(normalization), motion=motion,
                              image_size=trial.scene.image_size)
        return cal.K if cal else None

    return solve


def _kruppa_oracle(motion: str) -> Solver:
    """The paper's own selection for Figures 7-8: "the best match to the ground truth when
    more than one solution is found". Shown only beside our ground-truth-free choice."""

    def solve(trial: MaTrial) -> np.ndarray | None:
        from .. import calibrate_kruppa

        cal = calibrate_kruppa(trial.fundamentals(), motion=motion,
                              image_size=trial.scene.image_size)
        if not cal.candidates:
            return None
        errs = [intrinsics_error(trial.K, c.K) for c in cal.candidates]
        return cal.candidates[int(np.argmin(errs))].K

    return solve


def _sweep(name: str, title: str, x: list[float], x_label: str,
           make: Callable[[float, np.random.Generator], MaTrial],
           solvers: dict[str, Solver], trials: int, seed: int, claim: str,
           notes: str = "") -> ExperimentResult:
    errors: dict[str, list[list[float | None]]] = {k: [] for k in solvers}
    for xv in x:
        per: dict[str, list[float | None]] = {k: [] for k in solvers}
        for t in range(trials):
            trial = make(xv, trial_rng(seed, t))
            for label, solve in solvers.items():
                K = solve(trial)
                per[label].append(None if K is None else intrinsics_error(trial.K, K))
        for k in solvers:
            errors[k].append(per[k])
    series = [summarize(k, v, trials) for k, v in errors.items()]
    return ExperimentResult(name, title, list(x), x_label, series, claim, notes)


@experiment("ma-fig3", "pure rotation X-Y, 20 deg, noise 0..5 px (Hartley's linear method)")
def fig3(trials: int, seed: int) -> ExperimentResult:
    return _sweep(
        "ma-fig3", "Ma et al. Fig. 3: pure rotation, axes X-Y, 20 deg", NOISE_LEVELS,
        "noise sigma (px)",
        lambda s, g: ma_protocol("X-Y", 20.0, 0.0, s, g), {"rotation (Hartley)": _rotating},
        trials, seed, "rotation: < 6 % at 5 px")


@experiment("ma-fig4", "pure-rotation method against the T/R ratio 0..0.5 at 2 px")
def fig4(trials: int, seed: int) -> ExperimentResult:
    return _sweep(
        "ma-fig4", "Ma et al. Fig. 4: pure-rotation method with translation, X-Y, 2 px",
        [0.0, 0.1, 0.2, 0.3, 0.4, 0.5], "T/R ratio",
        lambda r, g: ma_protocol("X-Y", 20.0, r, 2.0, g), {"rotation (Hartley)": _rotating},
        trials, seed, "not robust to translation (error grows with T/R)",
        "translation directions are random per trial")


@experiment("ma-fig5", "parallel XX-YY-ZZ, 20 deg, T/R 1, noise 0..5 px, both F normalizations")
def fig5(trials: int, seed: int) -> ExperimentResult:
    return _sweep(
        "ma-fig5", "Ma et al. Fig. 5: rotation parallel to translation, XX-YY-ZZ, 20 deg",
        NOISE_LEVELS, "noise sigma (px)", lambda s, g: ma_protocol("XX-YY-ZZ", 20.0, 1.0, s, g),
        {"parallel, non-isotropic F": _kruppa("parallel", "non-isotropic"),
         "parallel, isotropic F": _kruppa("parallel", "isotropic")},
        trials, seed, "parallel: 5 % at 2 px; normalization helps a little")


@experiment("ma-fig6", "parallel case against the rotation angle at 2 px")
def fig6(trials: int, seed: int) -> ExperimentResult:
    return _sweep(
        "ma-fig6", "Ma et al. Fig. 6: parallel case against the rotation angle, 2 px",
        [5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 40.0], "rotation angle (deg)",
        lambda a, g: ma_protocol("XX-YY-ZZ", a, 1.0, 2.0, g),
        {"parallel": _kruppa("parallel", "non-isotropic")}, trials, seed,
        "a minimum rotation angle is needed")


def _perpendicular(name: str, angle: float, trials: int, seed: int, claim: str
                   ) -> ExperimentResult:
    return _sweep(
        name, f"Ma et al. Fig. {name[-1]}: rotation perpendicular to translation, XY-YZ-ZX, "
        f"{angle:g} deg", NOISE_LEVELS, "noise sigma (px)",
        lambda s, g: ma_protocol("XY-YZ-ZX", angle, 1.0, s, g),
        {"perpendicular (selected without ground truth)": _kruppa("perpendicular"),
         "perpendicular (oracle: best candidate, as the paper)": _kruppa_oracle(
             "perpendicular")}, trials, seed, claim)


@experiment("ma-fig7", "perpendicular XY-YZ-ZX, 20 deg, noise 0..5 px")
def fig7(trials: int, seed: int) -> ExperimentResult:
    return _perpendicular("ma-fig7", 20.0, trials, seed,
                          "perpendicular: needs < 0.5 px for 5 % at 20 degrees")


@experiment("ma-fig8", "perpendicular XY-YZ-ZX, 30 deg, noise 0..5 px")
def fig8(trials: int, seed: int) -> ExperimentResult:
    return _perpendicular("ma-fig8", 30.0, trials, seed,
                          "at 30 degrees comparable to the parallel case at 20")


def phi_motions(phi_deg: float) -> list[tuple[np.ndarray, np.ndarray]]:
    """Figure 9 as read here: pair k rotates about axis e_k (X, Y, Z) and translates along
    ``cos(phi) e_k + sin(phi) e_{k+1}``, so phi = 0 is XX-YY-ZZ and phi = 90 is XY-YZ-ZX."""
    e = np.eye(3)
    p = np.radians(phi_deg)
    return [(e[k], np.cos(p) * e[k] + np.sin(p) * e[(k + 1) % 3]) for k in range(3)]


@experiment("ma-fig10", "both linear algorithms against the axis-translation angle phi")
def fig10(trials: int, seed: int) -> ExperimentResult:
    return _sweep(
        "ma-fig10", "Ma et al. Fig. 10: error against phi (rotation axis vs translation), 2 px",
        [0.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 70.0, 80.0, 90.0], "phi (deg)",
        lambda p, g: ma_protocol("phi", 20.0, 1.0, 2.0, g, motions=phi_motions(p)),
        {"parallel algorithm": _kruppa("parallel"),
         "perpendicular algorithm": _kruppa("perpendicular")}, trials, seed,
        "both algorithms close for phi <= 50 degrees, then the perpendicular one degrades",
        "pair k: rotation about e_k, translation cos(phi) e_k + sin(phi) e_(k+1)")
