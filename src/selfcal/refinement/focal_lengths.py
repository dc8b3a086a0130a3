"""Two-view focal lengths from raw matches: :func:`estimate_focal_lengths`."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..errors import InputError
from ..focal import focal_lengths_from_fundamental, shared_focal_from_fundamental
from ..fundamental import estimate_fundamental, estimate_homography
from ..fundamental.division import estimate_fundamental_division, undistort_division
from ..geometry import fundamental_from_pose
from ..geometry.intrinsics import PRIOR_FOCAL_FACTOR, image_center, intrinsics
from ..results import Diagnostics, FocalResult, FundamentalResult, Status
from ..tracks import Tracks
from ..twoview import Configuration, TwoViewOptions, TwoViewScores, decide_configuration
from ..validation import (
    as_flag,
    as_fundamental,
    as_point_pair,
    as_positive,
    as_rng,
    as_vector,
    choice,
)
from ._bundle import intrinsics_model
from ._engine import Outcome, refine_two_view
from ._init import pose_from_essential, rays
from .calibration import (
    MAX_ITERATIONS,
    MAX_RELATIVE_STD,
    assess,
    check_options,
    refine_calibration,
)

__all__ = ["PRIOR_FOCAL_FACTOR", "estimate_focal_lengths"]

# The prior focal length (geometry.PRIOR_FOCAL_FACTOR) is used only when the closed form is
# degenerate, and the result says so.
#: Closed forms by model: shared focal length, or one per camera.
CLOSED_FORMS_SHARED = ("newsam", "sturm")
CLOSED_FORMS_TWO = ("newsam", "bougnoux")


def _image_sizes(image_size: Any) -> tuple[tuple[float, float], tuple[float, float]] | None:
    if image_size is None:
        return None
    arr = np.asarray(image_size, dtype=object)
    try:
        if arr.shape == (2,):
            w, h = (as_positive(v, "image_size") for v in image_size)
            return (w, h), (w, h)
        if arr.shape == (2, 2):
            (w1, h1), (w2, h2) = ((as_positive(a, "image_size"), as_positive(b, "image_size"))
                                  for a, b in image_size)
            return (w1, h1), (w2, h2)
    except TypeError:
        pass
    raise InputError("image_size: expected (width, height) or ((w1, h1), (w2, h2)) in pixels, "
                     f"got {image_size!r}")


#: The status of a two-view configuration without parallax.
_CONFIGURATION_STATUS = {
    Configuration.PLANAR: Status.PLANAR_SCENE,
    Configuration.PURE_ROTATION: Status.PURE_ROTATION,
    Configuration.PURE_TRANSLATION: Status.DEGENERATE,
    Configuration.TOO_LITTLE_MOTION: Status.DEGENERATE,
    Configuration.TOO_FEW_MATCHES: Status.TOO_FEW_INLIERS,
    Configuration.DEGENERATE: Status.DEGENERATE,
}


def _configuration(x1: np.ndarray, x2: np.ndarray, fres: FundamentalResult, pp: np.ndarray,
                   sizes: Any, threshold: float, rng: np.random.Generator
                   ) -> tuple[Configuration, TwoViewScores, str]:
    """The pair's configuration (:func:`selfcal.twoview.decide_configuration`) from the
    robust F and one robust homography; without ``image_size`` the scores are scaled by the
    matches' bounding box."""
    if sizes is None:
        pts = np.vstack([x1, x2])
        span = np.maximum(pts.max(axis=0) - pts.min(axis=0), 1.0)
        size = (float(span[0]), float(span[1]))
    else:
        size = sizes[0]
    opts = TwoViewOptions(threshold=threshold, min_inliers=8)
    hfit = estimate_homography(x1, x2, threshold=opts.homography_threshold_factor * threshold,
                               rng=rng)
    return decide_configuration(x1, x2, fres, hfit, (float(pp[0]), float(pp[1])), size, opts)


def _given_fundamental(fundamental: Any, n: int) -> FundamentalResult:
    """The caller's ``(F, inliers)`` as the result of a robust fit."""
    try:
        F, inliers = fundamental
    except (TypeError, ValueError):
        raise InputError("fundamental: expected an (F, inliers) pair") from None
    F = as_fundamental(F, "fundamental F")
    mask = np.asarray(inliers)
    if mask.dtype != bool or mask.shape != (n,):
        raise InputError(f"fundamental inliers: expected a ({n},) bool mask over the matches, "
                         f"got shape {mask.shape} and dtype {mask.dtype}")
    if mask.sum() < 8:
        return FundamentalResult(F=None, status=Status.TOO_FEW_INLIERS, inliers=mask,
                                 diagnostics=Diagnostics(message=f"{int(mask.sum())} inliers "
                                                         "given, at least 8 needed"))
    return FundamentalResult(F=F / np.linalg.norm(F), status=Status.OK, inliers=mask,
                             diagnostics=Diagnostics(message="given",
                                                     scores={"method": "given"}))


def _closed_form(F: np.ndarray, pp1: np.ndarray, pp2: np.ndarray, shared: bool,
                 method: str) -> FocalResult:
    if shared:
        return shared_focal_from_fundamental(F, pp1, method=method, principal_point2=pp2)
    return focal_lengths_from_fundamental(F, pp1, pp2, method=method)


def _focal_values(res: FocalResult, shared: bool) -> tuple[float, float] | None:
    """``(f1, f2)`` of a truthy closed-form result, else None."""
    if not res:
        return None
    if shared:
        f = res.f if res.f is not None else res.f1
        return (float(f), float(f)) if f is not None and f > 0 else None
    if res.f1 is None or res.f2 is None or res.f1 <= 0 or res.f2 <= 0:
        return None
    return float(res.f1), float(res.f2)


def _result(status: Status, message: str, scores: dict[str, Any], *, shared: bool,
            f: tuple[float, float] | None = None, std: tuple[float, float] | None = None,
            inliers: np.ndarray | None = None, F: np.ndarray | None = None,
            method: str = "", configuration: Any = None, residual: Any = None,
            condition: Any = None) -> FocalResult:
    diag = Diagnostics(message=message, configuration=configuration, residual=residual,
                       condition_number=condition, scores=scores)
    if status != Status.OK or f is None:
        return FocalResult(f1=None, f2=None, status=status, diagnostics=diag, inliers=inliers,
                           F=F, method=method)
    f1, f2 = f
    s1, s2 = std if std is not None else (None, None)
    if shared:
        return FocalResult(f1=f1, f2=f1, f=f1, status=status, diagnostics=diag, f1_std=s1,
                           f2_std=s1, f_std=s1, inliers=inliers, F=F, method=method)
    return FocalResult(f1=f1, f2=f2, status=status, diagnostics=diag, f1_std=s1, f2_std=s2,
                       inliers=inliers, F=F, method=method)


def estimate_focal_lengths(x1: np.ndarray, x2: np.ndarray,
                           principal_point1: Sequence[float] | None = None,
                           principal_point2: Sequence[float] | None = None, *,
                           shared_focal: bool = True, refine: bool = True,
                           rng: np.random.Generator | int | None = None,
                           image_size: Any = None, method: str = "auto",
                           threshold: float = 1.0,
                           fundamental: tuple[np.ndarray, np.ndarray] | None = None,
                           closed_form: str = "newsam",
                           loss: str = "huber", loss_scale: float | None = None,
                           inlier_threshold: float | None = None,
                           max_relative_std: float = MAX_RELATIVE_STD,
                           max_iterations: int = MAX_ITERATIONS,
                           distortion: str = "none") -> FocalResult:
    """Maximum-likelihood focal length(s) of two views from raw matches, with uncertainty.

    The two-view entry point: robust F (:func:`selfcal.estimate_fundamental`), closed-form
    focal lengths from F (Newsam et al.'s linear system, or the shared-focal quadratic), then
    bundle adjustment of the focal length(s) and the relative pose on the inliers (points
    eliminated exactly, see :func:`refine_calibration`), re-selection of the inliers by their
    geometric (reprojection) error and a refit, and the one-sigma uncertainty from the
    Gauss-Newton covariance. When the closed form is degenerate or imaginary, the refinement
    starts from the prior ``f = 1.2 max(w, h)`` (needs ``image_size``) and the result says so;
    when the data then cannot determine f, the status is DEGENERATE rather than a number.

    Parameters
    ----------
    x1, x2 : (N, 2) array_like, N >= 8
        Matching pixel coordinates in image 1 and image 2, possibly with outliers.
    principal_point1, principal_point2 : (2,) array_like, optional
        Principal points (px). Default: the centre ``((w - 1)/2, (h - 1)/2)`` of
        ``image_size`` (:func:`selfcal.geometry.image_center`); required when
        ``image_size`` is not given. ``principal_point2`` defaults to ``principal_point1``.
    shared_focal : bool
        One focal length for both views (same camera, ``f``) or one per view (``f1``, ``f2``).
    refine : bool
        Refine by bundle adjustment (default). ``False`` returns the closed form on the
        robust F, without uncertainty.
    rng : numpy.random.Generator, int or None
        Randomness of the robust F estimation.
    image_size : (w, h) or ((w1, h1), (w2, h2)), optional
        Image size(s) in pixels: the default principal points and the prior.
    method : str
        Robust F method of :func:`selfcal.estimate_fundamental` (``"auto"``, ``"magsac"``,
        ``"lo-ransac"``, ``"8pt"``).
    threshold : float
        Sampson-distance inlier threshold (px) of the robust F.
    fundamental : (F, inliers), optional
        A robust fit already made on these matches (e.g. ``(g.F, g.inliers)`` of a
        :class:`~selfcal.twoview.TwoViewGeometry` whose configuration is ``GENERAL``): F is
        not estimated again and its configuration not decided again; ``method`` and
        ``threshold`` are not used. Without it, F is fitted robustly and the configuration
        decided by :func:`selfcal.twoview.decide_configuration` (with one robust
        homography): a planar scene is ``PLANAR_SCENE``, a pure rotation ``PURE_ROTATION``,
        a pure translation or too little motion ``DEGENERATE``.
    closed_form : {"newsam", "sturm", "bougnoux"}
        Initialization: ``"newsam"`` (either model), ``"sturm"`` (shared), ``"bougnoux"``
        (two focal lengths).
    loss, loss_scale, inlier_threshold, max_relative_std, max_iterations
        As in :func:`refine_calibration`; ``inlier_threshold`` bounds the geometric error
        ``sqrt(|r1|^2 + |r2|^2)`` of a correspondence (px), by default the 99.9 % bound at
        the robustly estimated noise level.
    distortion : {"none", "division"}
        ``"division"`` (one camera, ``shared_focal``, ``image_size`` needed): F together with
        Fitzgibbon's division-model parameter (:func:`selfcal.fundamental.division.
        estimate_fundamental_division`, centred on the principal point), so that the closed
        form sees the F of the undistorted matches; everything above then runs on the
        matches undistorted by it, and the refinement ends with a bundle adjustment of f and
        k1 together (SIMPLE_RADIAL, on the normalized radius) on the distorted inliers, whose
        covariance gives ``f_std`` with the distortion's share. ``diagnostics.scores
        ["distortion"]`` has ``lambda``, ``k1`` and ``k1_std``. When k1 and f cannot be told
        apart from the two views the status is DEGENERATE.

    Returns
    -------
    FocalResult
        Truthy on success with ``f`` (shared) or ``f1``, ``f2`` in pixels, their ``*_std``
        (one sigma, from the covariance; None without refinement), ``inliers`` (N,) after
        re-selection and ``F`` of the refined cameras (unit norm). ``diagnostics.scores``:
        ``initialization`` (``"closed-form newsam"``, ... or ``"prior 1.2*max(w,h)"``),
        ``closed_form`` (its status, values, message), ``degeneracy`` (the closed form's
        degeneracy scores), ``fundamental`` (method, status and inlier count of the robust F),
        ``rms_error`` (px per observation), ``initial_rms_error``, ``sigma``, ``iterations``
        (function evaluations), ``passes``, ``num_inliers``, ``inlier_threshold``,
        ``relative_std``, ``hessian_condition``, ``pose`` (``(R, t)``, ``|t| = 1``) and, on
        failure, the would-be ``f``/``std``. Statuses: those of the robust F (e.g.
        ``TOO_FEW_INLIERS``), ``DEGENERATE`` (closed form degenerate without a prior, or f
        not determined after refinement: relative std above ``max_relative_std``),
        ``NOT_CONVERGED``.

    Raises
    ------
    InputError
        Fewer than 8 matches, shape mismatch, NaN or inf, neither principal points nor
        image size, unknown method, closed form, loss or option values.

    Notes
    -----
    Degenerate configurations are those of the closed forms: pure translation (no rotation),
    for two focal lengths optical axes coplanar with the baseline (Newsam et al. class (i)),
    for a shared focal length optical axes meeting at a point equidistant from both centres
    (a symmetric verging head; Sturm 2001). The reported std grows without bound as they are
    approached, so a near-degenerate pair returns a large ``f_std`` and, beyond
    ``max_relative_std``, status DEGENERATE.

    References
    ----------
    .. [1] G. N. Newsam, D. Q. Huynh, M. J. Brooks, H.-P. Pan, "Recovering unknown focal
       lengths in self-calibration: an essentially linear algorithm and degenerate
       configurations", ISPRS 1996.
    .. [2] P. Sturm, "On focal length calibration from two views", CVPR 2001.
    .. [3] R. Hartley, A. Zisserman, "Multiple View Geometry", 2nd ed., 2004, section 18.1.

    Examples
    --------
    >>> from selfcal.refinement import estimate_focal_lengths
    >>> from selfcal.simulation import general_motion, add_outliers
    >>> scene = general_motion(0, num_points=200)                    # f = 800 px, 640 x 480
    >>> x1, x2 = scene.observations(noise=1.0, rng=1)
    >>> x1, x2, _ = add_outliers(x1, x2, 0.2, scene.image_size, rng=2)
    >>> res = estimate_focal_lengths(x1, x2, image_size=scene.image_size, rng=0)
    >>> bool(res), abs(res.f - 800) < 4 * res.f_std
    (True, True)
    """
    choice(distortion, "distortion", ("none", "division"))
    if distortion == "division":
        return _with_division(x1, x2, principal_point1, principal_point2,
                              shared_focal=shared_focal, refine=refine, rng=rng,
                              image_size=image_size, method=method, threshold=threshold,
                              closed_form=closed_form, loss=loss, loss_scale=loss_scale,
                              inlier_threshold=inlier_threshold,
                              max_relative_std=max_relative_std, max_iterations=max_iterations)
    x1, x2 = as_point_pair(x1, x2, 8)
    sizes = _image_sizes(image_size)
    pp1, pp2 = principal_point1, principal_point2
    if pp1 is None and sizes is None:
        raise InputError("principal_point1: expected principal points or image_size (for the "
                         "image centre), got neither")
    p1 = (as_vector(pp1, "principal_point1", 2) if pp1 is not None
          else np.array(image_center(sizes[0])))
    if pp2 is not None:
        p2 = as_vector(pp2, "principal_point2", 2)
    elif pp1 is not None:
        p2 = p1.copy()
    else:
        p2 = np.array(image_center(sizes[1]))
    shared = as_flag(shared_focal, "shared_focal")
    refine = as_flag(refine, "refine")
    choice(closed_form, "closed_form", CLOSED_FORMS_SHARED if shared else CLOSED_FORMS_TWO)
    threshold = as_positive(threshold, "threshold")
    ls, it, mrs, max_iterations = check_options("f", loss, loss_scale, inlier_threshold,
                                                max_relative_std, max_iterations)
    g = as_rng(rng)
    if fundamental is None:
        fres = estimate_fundamental(x1, x2, method=method, threshold=threshold, rng=g)
    else:
        fres = _given_fundamental(fundamental, len(x1))
    fscores = {"status": str(fres.status), "method": fres.diagnostics.scores.get("method"),
               "num_inliers": fres.num_inliers, "threshold": threshold,
               "configuration": fres.diagnostics.configuration}
    scores: dict[str, Any] = {"fundamental": fscores, "model": "f" if shared else "f1f2"}
    if not fres:
        return _result(fres.status, f"robust fundamental matrix failed: "
                       f"{fres.diagnostics.message}", scores, shared=shared,
                       inliers=fres.inliers, method="robust F")
    F = fres.F
    assert F is not None and fres.inliers is not None
    if fundamental is None:
        # the configuration, decided once as for any pair: a plane, a rotation or a pure
        # translation explains the matches, and F then says nothing about f
        config, geo_scores, geo_message = _configuration(x1, x2, fres, p1, sizes, threshold, g)
        scores["configuration"] = {"configuration": str(config), **geo_scores.as_dict()}
        if config != Configuration.GENERAL:
            return _result(_CONFIGURATION_STATUS[config], f"{config}: {geo_message}", scores,
                           shared=shared, inliers=fres.inliers, F=F, method="two-view geometry",
                           configuration=str(config))
    cf = _closed_form(F, p1, p2, shared, closed_form)
    cf_values = _focal_values(cf, shared)
    scores["closed_form"] = {"method": closed_form, "status": str(cf.status),
                             "f1": cf.f1, "f2": cf.f2, "f": cf.f,
                             "message": cf.diagnostics.message}
    scores["degeneracy"] = dict(cf.diagnostics.scores)
    configuration = cf.diagnostics.configuration
    if cf_values is not None:
        init = cf_values
        scores["initialization"] = f"closed-form {closed_form}"
        init_note = f"initialized by the closed form ({closed_form})"
    elif sizes is not None:
        if shared:
            fp = PRIOR_FOCAL_FACTOR * max(*sizes[0], *sizes[1])
            init = (fp, fp)
        else:
            init = (PRIOR_FOCAL_FACTOR * max(sizes[0]), PRIOR_FOCAL_FACTOR * max(sizes[1]))
        scores["initialization"] = "prior 1.2*max(w,h)"
        scores["prior_f"] = init
        init_note = (f"the closed form ({closed_form}) failed ({cf.status}: "
                     f"{cf.diagnostics.message}); initialized from the prior f = 1.2 max(w, h) "
                     f"= {', '.join(f'{v:.1f}' for v in sorted(set(init)))} px")
    else:
        scores["initialization"] = None
        return _result(Status.DEGENERATE,
                       f"the closed form ({closed_form}) failed ({cf.status}: "
                       f"{cf.diagnostics.message}) and without image_size there is no prior "
                       "f = 1.2 max(w, h) to start from", scores, shared=shared,
                       inliers=fres.inliers, F=F, method="closed form",
                       configuration=configuration)
    if not refine:
        if cf_values is None:
            scores["f"] = init
            return _result(Status.DEGENERATE, f"{init_note}; only the prior remains and "
                           "refine=False, so f is not determined", scores, shared=shared,
                           inliers=fres.inliers, F=F, method="closed form",
                           configuration=configuration)
        return _result(Status.OK, f"closed form ({closed_form}) on the robust F, not refined",
                       scores, shared=shared, f=init, inliers=fres.inliers, F=F,
                       method=f"closed form {closed_form}", configuration=configuration)

    # refinement
    K1 = np.array([[init[0], 0.0, p1[0]], [0.0, init[0], p1[1]], [0.0, 0.0, 1.0]])
    K2 = np.array([[init[1], 0.0, p2[0]], [0.0, init[1], p2[1]], [0.0, 0.0, 1.0]])
    model = "f" if shared else "f1f2"
    intr = intrinsics_model(model, [K1, K2])
    inl = fres.inliers
    E = K2.T @ F @ K1
    R0, t0, _ = pose_from_essential(E, rays(K1, x1[inl]), rays(K2, x2[inl]))
    out = refine_two_view(x1, x2, intr, R0, t0, active=inl.copy(), loss=loss, loss_scale=ls,
                          inlier_threshold=it, max_nfev=int(max_iterations),
                          min_points=intr.size + 8)
    if isinstance(out, str):
        return _result(Status.TOO_FEW_INLIERS, f"{init_note}; refinement: {out}", scores,
                       shared=shared, inliers=inl, F=F, method="bundle adjustment",
                       configuration=configuration)
    return _finish(out, scores, init_note, shared, mrs, configuration)


def _finish(out: Outcome, scores: dict[str, Any], init_note: str, shared: bool,
            max_relative_std: float, configuration: Any) -> FocalResult:
    K1, K2 = out.Ks
    Fr = fundamental_from_pose(K1, K2, out.R[1], out.t[1])
    determined, std, rel, reason, _ = assess(out.names, out.theta, out.cov_theta,
                                             out.singular, max_relative_std, out.sigma)
    f = (float(out.theta[0]), float(out.theta[0])) if shared else (
        float(out.theta[0]), float(out.theta[1]))
    s = (std[out.names[0]], std[out.names[0]]) if shared else (std["f1"], std["f2"])
    scores.update({
        "rms_error": out.rms_error, "initial_rms_error": out.initial_rms_error,
        "sigma": out.sigma, "dof": out.dof, "iterations": out.nfev, "passes": out.passes,
        "num_inliers": int(out.active.sum()), "inlier_threshold": out.threshold,
        "loss_scale": out.loss_scale, "std": std, "relative_std": rel,
        "hessian_condition": out.condition, "pose": (out.R[1], out.t[1]),
        "covariance": out.cov_theta, "f": f, "solver_message": out.message})
    what = (f"{init_note}; bundle adjustment on {int(out.active.sum())} inliers, RMS "
            f"reprojection error {out.rms_error:.3g} px")
    common = dict(shared=shared, inliers=out.active, F=Fr, method="bundle adjustment",
                  configuration=configuration, residual=out.rms_error,
                  condition=out.condition)
    if not all(v > 0 and np.isfinite(v) for v in f):
        return _result(Status.NOT_CONVERGED, f"{what}; a focal length became non-positive",
                       scores, **common)
    if not determined:
        extra = (" (only the prior remains: the closed form was degenerate)"
                 if scores.get("initialization", "").startswith("prior") else "")
        return _result(Status.DEGENERATE, f"{what}; {reason}{extra}", scores, **common)
    if not out.converged:
        return _result(Status.NOT_CONVERGED, f"{what}; the solver stopped at its evaluation "
                       f"limit ({out.message})", scores, **common)
    values = ", ".join(f"{n} = {v:.2f} +- {std[n]:.2f} px" for n, v in
                       zip(out.names, out.theta))
    return _result(Status.OK, f"{what}; {values}", scores, f=f, std=s, **common)


def _with_division(x1: Any, x2: Any, pp1: Any, pp2: Any, *, shared_focal: bool, refine: bool,
                   rng: Any, image_size: Any, **kw: Any) -> FocalResult:
    """:func:`estimate_focal_lengths` with ``distortion="division"``."""
    x1, x2 = as_point_pair(x1, x2, 9)
    sizes = _image_sizes(image_size)
    if not as_flag(shared_focal, "shared_focal"):
        raise InputError("distortion='division': expected shared_focal=True (one camera, one "
                         "lens distortion)")
    if sizes is None or sizes[0] != sizes[1]:
        raise InputError("distortion='division': expected one image_size for both views (the "
                         "radius scale of one camera)")
    p1 = (image_center(sizes[0]) if pp1 is None
          else tuple(float(v) for v in as_vector(pp1, "principal_point1", 2)))
    p2 = p1 if pp2 is None else tuple(float(v) for v in as_vector(pp2, "principal_point2", 2))
    if p1 != p2:
        raise InputError("distortion='division': expected one principal point (the distortion "
                         f"centre of one camera), got {p1} and {p2}")
    g = as_rng(rng)
    d = estimate_fundamental_division(x1, x2, sizes[0], centre=p1,
                                      threshold=as_positive(kw["threshold"], "threshold"),
                                      rng=g)
    dsc: dict[str, Any] = {"model": "DIVISION", "lambda": d.distortion,
                           "status": str(d.status), "message": d.diagnostics.message}
    if not d:
        return _result(d.status, f"F with a division-model distortion failed: "
                       f"{d.diagnostics.message}", {"distortion": dsc}, shared=True,
                       inliers=d.inliers, method="robust F (division model)")
    lam = float(d.distortion)
    x1u = undistort_division(x1, lam, d.centre, d.scale)
    x2u = undistort_division(x2, lam, d.centre, d.scale)
    base = estimate_focal_lengths(x1u, x2u, p1, p2, shared_focal=True, refine=refine, rng=g,
                                  image_size=sizes, **kw)
    sc = base.diagnostics.scores
    sc["distortion"] = dsc
    note = f"on the matches undistorted by the division model (lambda = {lam:.4g})"
    if not base or not refine:
        return dataclasses.replace(base, diagnostics=dataclasses.replace(
            base.diagnostics, message=f"{base.diagnostics.message} ({note})"))
    # f and k1 together on the distorted inliers: the covariance then carries their
    # correlation, which a std at a fixed lambda would hide
    assert base.f is not None and base.inliers is not None
    R, t = sc["pose"]
    k1_0 = lam * (base.f / d.scale) ** 2  # the division model to first order, r = |x - c| / f
    inl = base.inliers
    tracks = Tracks.from_views([x1[inl], x2[inl]])
    cal = refine_calibration(tracks, {"K": intrinsics(base.f, p1),
                                      "poses": [(np.eye(3), np.zeros(3)), (R, t)],
                                      "distortion": (k1_0,)}, model="f+k1", motion="general",
                             loss=kw["loss"], loss_scale=kw["loss_scale"],
                             inlier_threshold=kw["inlier_threshold"],
                             max_relative_std=kw["max_relative_std"],
                             max_iterations=kw["max_iterations"])
    csc = cal.diagnostics.scores
    par, std = csc.get("parameters", {}), csc.get("std", {})
    dsc.update(k1=par.get("k1"), k1_std=std.get("k1"), k1_start=k1_0)
    what = (f"{note}, then f and k1 adjusted together on the {int(inl.sum())} distorted "
            f"inliers")
    inliers = np.zeros(len(x1), dtype=bool)
    # a correspondence is an inlier when both its observations are (its point is estimated)
    ok = np.asarray(csc.get("points_estimated", np.ones(int(inl.sum()), dtype=bool)), bool)
    inliers[np.nonzero(inl)[0][ok]] = True
    if not cal:
        return _result(cal.status, f"{what}: {cal.diagnostics.message} (two views may not tell "
                       "k1 from f)", sc, shared=True, inliers=inliers, F=base.F,
                       method="bundle adjustment (SIMPLE_RADIAL)")
    f, sd = float(par["f"]), float(std["f"])
    sc.update(f=(f, f), std=std, rms_error=cal.rms_error, camera_model="SIMPLE_RADIAL")
    Fr = fundamental_from_pose(cal.K, cal.K, *cal.poses[1])
    return _result(Status.OK, f"{what}: f = {f:.2f} +- {sd:.2f} px, k1 = {par['k1']:.4g} +- "
                   f"{std['k1']:.2g}, RMS {cal.rms_error:.3g} px", sc, shared=True,
                   f=(f, f), std=(sd, sd), inliers=inliers, F=Fr,
                   method="bundle adjustment (SIMPLE_RADIAL)", residual=cal.rms_error)
