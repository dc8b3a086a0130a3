"""Which camera model the views determine: :func:`select_camera_model`."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import InputError
from ..results import Calibration
from ..tracks import Tracks
from ..validation import choice
from .calibration import DETERMINACY_NOISE_FLOOR, refine_calibration

__all__ = ["CAMERA_MODELS", "RADIAL_SIGNIFICANCE", "reduce_camera_model",
           "select_camera_model"]

#: The camera models (COLMAP's names) and the bundle-adjustment model of each, in the order
#: ``"auto"`` tries them.
CAMERA_MODELS = {"SIMPLE_PINHOLE": "f", "SIMPLE_RADIAL": "f+k1", "RADIAL": "f+k1k2"}
#: ``"auto"`` keeps a distortion term only if it is this many standard deviations from 0 ...
RADIAL_SIGNIFICANCE = 3.0


def select_camera_model(tracks: Tracks, pinhole: Calibration, camera_model: str = "auto", *,
                        max_iterations: int = 100
                        ) -> tuple[str, Calibration, list[dict[str, Any]]]:
    """The camera model the views determine, from a pinhole bundle adjustment.

    ``camera_model`` names one of :data:`CAMERA_MODELS` (the bundle adjustment of that
    model, started from the pinhole's poses), or is ``"auto"``: radial terms are added one
    at a time (k1, then k2) while the new term is :data:`RADIAL_SIGNIFICANCE` standard
    deviations from 0 and the residual sum of squares drops by more than the Bayesian
    information criterion's penalty for one parameter (``ln m`` times the noise variance,
    ``m`` residuals).

    Returns ``(name, calibration, notes)``: the pinhole itself when nothing is kept.

    Raises InputError when ``pinhole`` is not a determined SIMPLE_PINHOLE adjustment.
    """
    order = list(CAMERA_MODELS)
    wanted = choice(camera_model, "camera_model", ("auto", *order))
    _check_model(pinhole, order[0], "pinhole")
    targets = order[1:] if wanted == "auto" else [wanted]
    current, name = pinhole, "SIMPLE_PINHOLE"
    notes: list[dict[str, Any]] = []
    for target in targets:
        try:
            cal = refine_calibration(tracks, {"K": current.K, "poses": current.poses},
                                     model=CAMERA_MODELS[target],
                                     max_iterations=max_iterations)
        except InputError as exc:
            notes.append({"model": target, "kept": False, "why": str(exc)})
            break
        if not cal:
            notes.append({"model": target, "kept": False, "why": cal.diagnostics.message})
            break
        term = "k1" if target == "SIMPLE_RADIAL" else "k2"
        keep, note = _term_kept(cal, current, term)
        keep = keep or wanted != "auto"
        notes.append({"model": target, **note, "kept": bool(keep)})
        if not keep:
            break
        current, name = cal, target
    return name, current, notes


def _check_model(cal: Calibration, name: str, what: str) -> None:
    """InputError unless ``cal`` is a determined adjustment of the camera model ``name``."""
    model = cal.diagnostics.scores.get("model") if cal else None
    if model != CAMERA_MODELS[name]:
        why = (f"its model is {model!r}" if cal else
               f"it is {cal.status}: {cal.diagnostics.message}")
        raise InputError(f"{what}: expected a determined {name} adjustment "
                         f"(model {CAMERA_MODELS[name]!r}), but {why}")


def _term_kept(with_term: Calibration, without: Calibration, term: str
               ) -> tuple[bool, dict[str, Any]]:
    """Whether the data determine the radial ``term`` of ``with_term``, against the same
    views adjusted without it: the term is :data:`RADIAL_SIGNIFICANCE` standard deviations
    from 0 and the residual sum of squares drops by more than the Bayesian information
    criterion's penalty for one parameter (``ln m`` times the noise variance, ``m``
    residuals). Both are judged at a noise of at least
    :data:`~selfcal.refinement.calibration.DETERMINACY_NOISE_FLOOR` px, as determinacy is:
    on noise-free views the covariance's own sigma is rounding, and a term of 1e-15 would
    be "significant"."""
    sc, cur = with_term.diagnostics.scores, without.diagnostics.scores
    value, std = float(sc["parameters"][term]), float(sc["std"][term])
    m = 2 * int(sc["num_inliers"])
    sigma = float(sc["sigma"])
    floor = max(sigma, DETERMINACY_NOISE_FLOOR)
    dof = int(sc["dof"])
    rss_new = sigma ** 2 * dof
    # the other's noise variance over the same observations, where it has one more degree of
    # freedom (one parameter fewer)
    rss_old = float(cur["sigma"]) ** 2 * (dof + 1)
    drop = (rss_old - rss_new) / floor ** 2
    penalty = float(np.log(max(m, 2)))
    std_floor = std * floor / sigma if sigma > 0 else np.inf
    keep = abs(value) > RADIAL_SIGNIFICANCE * std_floor and drop > penalty
    return keep, {term: value, f"{term}_std": std, "chi2_drop": drop, "bic_penalty": penalty,
                  "noise_floor_px": DETERMINACY_NOISE_FLOOR, "f": float(with_term.K[0, 0])}


def reduce_camera_model(tracks: Tracks, calibration: Calibration, camera_model: str, *,
                        motion: str = "auto", max_iterations: int = 100
                        ) -> tuple[str, Calibration, list[dict[str, Any]]]:
    """The camera model the views determine, from a radial bundle adjustment downwards.

    The last radial term of ``camera_model`` (k2, then k1) is dropped while the data do not
    determine it, by the criterion of :func:`select_camera_model` against the adjustment
    without it (started from ``calibration``'s K, poses and remaining terms; ``motion`` as
    in :func:`~selfcal.refinement.refine_calibration`): for a
    reconstruction that only a radial model registers, where the pinhole start of
    :func:`select_camera_model` would not be a reconstruction at all.

    A term stays when the adjustment without it fails (its note says why), whatever its
    significance: there is no reduced calibration to return.

    Returns ``(name, calibration, notes)``: ``calibration`` itself when every term is kept.

    Raises InputError when ``calibration`` is not a determined adjustment of
    ``camera_model``.
    """
    order = list(CAMERA_MODELS)
    name = choice(camera_model, "camera_model", order)
    _check_model(calibration, name, "calibration")
    current = calibration
    notes: list[dict[str, Any]] = []
    while name != order[0]:
        lower = order[order.index(name) - 1]
        term = "k2" if name == "RADIAL" else "k1"
        init: dict[str, Any] = {"K": current.K, "poses": current.poses}
        if lower == "SIMPLE_RADIAL":
            init["distortion"] = (current.distortion[0], 0.0)
        try:
            reduced = refine_calibration(tracks, init, model=CAMERA_MODELS[lower],
                                         motion=motion, max_iterations=max_iterations)
        except InputError as exc:
            notes.append({"model": name, "kept": True, "why": f"without {term}: {exc}"})
            break
        if not reduced:
            notes.append({"model": name, "kept": True,
                          "why": f"without {term}: {reduced.diagnostics.message}"})
            break
        keep, note = _term_kept(current, reduced, term)
        notes.append({"model": name, **note, "kept": bool(keep)})
        if keep:
            break
        current, name = reduced, lower
    return name, current, notes
