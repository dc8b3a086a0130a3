"""Which camera model the views determine: :func:`select_camera_model`."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import InputError
from ..results import Calibration
from ..tracks import Tracks
from ..validation import choice
from .calibration import refine_calibration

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
    """
    order = list(CAMERA_MODELS)
    wanted = choice(camera_model, "camera_model", ("auto", *order))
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


def _term_kept(with_term: Calibration, without: Calibration, term: str
               ) -> tuple[bool, dict[str, Any]]:
    """Whether the data determine the radial ``term`` of ``with_term``, against the same
    views adjusted without it: the term is :data:`RADIAL_SIGNIFICANCE` standard deviations
    from 0 and the residual sum of squares drops by more than the Bayesian information
    criterion's penalty for one parameter (``ln m`` times the noise variance, ``m``
    residuals)."""
    sc, cur = with_term.diagnostics.scores, without.diagnostics.scores
    value, std = float(sc["parameters"][term]), float(sc["std"][term])
    m = 2 * int(sc["num_inliers"])
    rss_new = float(sc["sigma"]) ** 2 * int(sc["dof"])
    # the other's residuals over the same number of observations
    rss_old = float(cur["sigma"]) ** 2 * int(sc["dof"])
    drop = (rss_old - rss_new) / max(float(sc["sigma"]) ** 2, 1e-300)
    penalty = float(np.log(max(m, 2)))
    keep = abs(value) > RADIAL_SIGNIFICANCE * std and drop > penalty
    return keep, {term: value, f"{term}_std": std, "chi2_drop": drop, "bic_penalty": penalty,
                  "f": float(with_term.K[0, 0])}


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

    Returns ``(name, calibration, notes)``: ``calibration`` itself when every term is kept.
    """
    order = list(CAMERA_MODELS)
    name = choice(camera_model, "camera_model", order)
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
