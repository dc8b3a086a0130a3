"""Maximum-likelihood calibration from tracks: :func:`refine_calibration`."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ..errors import InputError
from ..results import Calibration, Diagnostics, Status
from ..tracks import Tracks, as_tracks
from ..validation import as_count, as_positive, choice
from ._bundle import MODELS, IntrinsicsModel, intrinsics_model
from ._engine import Outcome, refine_tracks, refine_two_view
from ._init import PairPoses, initialize
from ._observations import MAX_RADIAL, parse_initial, radial_cameras, undistorted_tracks

__all__ = ["LOSSES", "MODELS", "refine_calibration", "tracks_from_views"]

#: Robust losses of :func:`scipy.optimize.least_squares`.
LOSSES = ("linear", "huber", "soft_l1", "cauchy", "arctan")
#: A refined intrinsic parameter whose one-sigma uncertainty exceeds this fraction of the
#: focal length is "not determined by the data": the result is DEGENERATE.
MAX_RELATIVE_STD = 0.25
#: Determinacy is judged at no less than this noise (px): see :func:`assess`.
DETERMINACY_NOISE_FLOOR = 0.1
#: With every view pair explained by a homography, the rotation-only model is kept when its
#: noise estimate is at most this multiple of the Gold Standard F's (else the scene is
#: planar, or the motion has a baseline after all).
ROTATION_ACCEPT = 3.0
#: Default cap on function evaluations of each least-squares solve.
MAX_ITERATIONS = 200
_MOTIONS = ("auto", "general", "rotation")
_SOLVERS = ("auto", "reduced", "sparse")
_GAUGE = ("view 0 is the world frame (R = I, t = 0); the translation of the scale view has "
          "unit length (a 2-parameter chart on the sphere); points are homogeneous 4-vectors "
          "(3-parameter charts), ray directions for a pure rotation")


def tracks_from_views(views: Sequence[np.ndarray], visibility: np.ndarray | None = None
                      ) -> np.ndarray:
    """The (M, 4) tracks table ``(view, point, x, y)`` of per-view (N, 2) arrays.

    Parameters
    ----------
    views : sequence of V (N, 2) arrays
        Pixel of point ``j`` in view ``v`` at row ``j`` of ``views[v]``.
    visibility : (V, N) bool array, optional
        Which entries are observed (all when omitted).

    Returns
    -------
    (M, 4) ndarray
        One row per observation, sorted by point then view.

    Raises
    ------
    InputError
        Shapes that do not match, NaN or inf, fewer than two views.
    """
    return Tracks.from_views(list(views), visibility).as_table()


def check_options(model: str, loss: str, loss_scale: float | None,
                  inlier_threshold: float | None, max_relative_std: float,
                  max_iterations: int) -> tuple[float | None, float | None, float, int]:
    """The refinement options shared by both entry points, checked (InputError)."""
    choice(model, "model", MODELS)
    choice(loss, "loss", LOSSES)
    ls = None if loss_scale is None else as_positive(loss_scale, "loss_scale")
    it = None if inlier_threshold is None else as_positive(inlier_threshold,
                                                           "inlier_threshold")
    mrs = as_positive(max_relative_std, "max_relative_std")
    return ls, it, mrs, as_count(max_iterations, "max_iterations")


def assess(names: tuple[str, ...], theta: np.ndarray, cov: np.ndarray, singular: bool,
           max_relative_std: float, sigma: float
           ) -> tuple[bool, dict[str, float], dict[str, float], str, str | None]:
    """``(determined, std, relative_std, reason, which)`` of refined intrinsics (``which``:
    the parameter found undetermined; None when every one is determined, or when the normal
    equations are singular).

    Every parameter is determined only if its uncertainty is at most ``max_relative_std``
    of the (mean) focal length; for the intrinsics in pixels (focal lengths, principal
    point) that is the test. The radial terms ``k1, k2`` (of the normalized radius, no
    unit), for which it decides only below ~100 px, must also lie in the range of real
    lenses that a start may take, ``|k| <= MAX_RADIAL``, and so must their uncertainty:
    on a narrow field of view k2 can wander to -50 +- 270 while f stays determined, and
    such a model is not one the data determine. Both are judged at a noise
    of at least :data:`DETERMINACY_NOISE_FLOOR` px: the covariance ``sigma^2 H^-1`` of
    noise-free data has ``sigma ~ 0`` and would call any configuration determined, a
    degenerate one too (identical views, two views of a plane, a class (i) pair for two
    focal lengths). The reported ``relative_std`` is every parameter's std over the focal
    length at the same floored noise; ``std`` is the covariance's own.
    """
    std = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    focal = float(np.mean([theta[i] for i, n in enumerate(names) if n.startswith("f")]))
    inflate = max(1.0, DETERMINACY_NOISE_FLOOR / sigma) if sigma > 0 else np.inf
    with np.errstate(invalid="ignore"):
        rel = std * inflate / focal if focal > 0 else np.full_like(std, np.inf)
    rel = np.where(np.isnan(rel), np.inf, rel)
    std_d = dict(zip(names, std.tolist()))
    rel_d = dict(zip(names, rel.tolist()))
    if singular:
        return False, std_d, rel_d, ("the normal equations are singular in the intrinsics: "
                                     "the configuration does not determine them, or the "
                                     "solution diverged from its start (see the RMS error)"
                                     ), None
    bad = [n for n, r in rel_d.items() if not np.isfinite(r) or r > max_relative_std]
    if bad:
        worst = max(bad, key=lambda n: rel_d[n])
        return False, std_d, rel_d, (
            f"{worst} is not determined by the data: its standard deviation is "
            f"{rel_d[worst]:.3g} of the focal length (limit {max_relative_std:g}); the "
            "configuration is (near) degenerate for this model"), worst
    for i, n in enumerate(names):
        if n not in _RADIAL_TERMS:
            continue
        k, sd = float(theta[i]), float(std[i] * inflate)
        if not abs(k) <= MAX_RADIAL or not sd <= MAX_RADIAL:
            return False, std_d, rel_d, (
                f"{n} is not determined by the data: {n} = {k:.3g} with a standard deviation "
                f"of {sd:.3g} (a radial term of a real lens stays within +-{MAX_RADIAL:g}, "
                "and so must its uncertainty); the views do not separate it from f and the "
                "motion (a narrow field of view?): use a model without it"), n
    return True, std_d, rel_d, "", None


#: The polynomial radial terms, judged by :func:`assess` against MAX_RADIAL.
_RADIAL_TERMS = ("k1", "k2")


def _pack(out: Outcome, tracks: Tracks, model: str, solver: str, notes: dict[str, Any],
          max_relative_std: float, loss: str) -> Calibration:
    M = len(tracks.view)
    inliers = np.zeros(M, dtype=bool)
    # ``order`` maps to the caller's rows; a subset of tracks keeps the rows' relative order
    inliers[np.argsort(np.argsort(tracks.order, kind="stable"), kind="stable")] = out.active
    if out.rotation_only:
        D = out.X / np.linalg.norm(out.X, axis=1, keepdims=True)
        points = np.where(out.points_ok[:, None], D, np.nan)
    else:
        X = out.X
        with np.errstate(divide="ignore", invalid="ignore"):
            P = X[:, :3] / X[:, 3:]
        P[~np.isfinite(P)] = np.inf
        points = np.where(out.points_ok[:, None], P, np.nan)
    determined, std, rel, reason, which = assess(out.names, out.theta, out.cov_theta,
                                                 out.singular, max_relative_std, out.sigma)
    focal_ok = all(out.theta[i] > 0 for i, n in enumerate(out.names) if n.startswith("f"))
    Ks = tuple(out.Ks)
    K = Ks[0]
    poses = tuple((out.R[v].copy(), out.t[v].copy()) for v in range(len(out.R)))
    scores: dict[str, Any] = {
        "model": model, "solver": solver, "loss": loss, "loss_scale": out.loss_scale,
        "motion": "rotation" if out.rotation_only else "general",
        "points_are_directions": out.rotation_only, "gauge": _GAUGE,
        "parameters": dict(zip(out.names, out.theta.tolist())), "std": std,
        "relative_std": rel, "K": K, "Ks": Ks, "covariance": out.cov_theta,
        "camera_covariance": out.cov_camera, "sigma": out.sigma, "dof": out.dof,
        "rms_error": out.rms_error, "initial_rms_error": out.initial_rms_error,
        "iterations": out.nfev, "passes": out.passes, "inliers": inliers,
        "num_inliers": int(inliers.sum()), "num_observations": M,
        "inlier_threshold": out.threshold, "points_estimated": out.points_ok,
        "hessian_condition": out.condition, "solver_message": out.message,
        # why a falsy result is falsy, as values (callers decide on these, not on messages)
        "evaluation_limit": not out.converged, "determined": bool(determined),
        "undetermined": which,
        "focal_positive": bool(focal_ok), **notes}
    what = (f"{'rotation-only' if out.rotation_only else 'bundle'} adjustment ({solver}) of "
            f"model {model!r} over {tracks.num_views} views, {int(out.points_ok.sum())} points, "
            f"{int(inliers.sum())} of {M} observations inliers; RMS reprojection error "
            f"{out.rms_error:.3g} px")
    if not focal_ok or not np.all(np.isfinite(out.theta)):
        status, message = Status.NOT_CONVERGED, f"{what}; a focal length became non-positive"
    elif not determined:
        status, message = Status.DEGENERATE, f"{what}; {reason}"
    elif not out.converged:
        status, message = Status.NOT_CONVERGED, (
            f"{what}; the solver stopped at its evaluation limit ({out.message})")
    else:
        status, message = Status.OK, what
    diag = Diagnostics(message=message, configuration=None, condition_number=out.condition,
                       residual=out.rms_error, scores=scores)
    if status != Status.OK:
        return Calibration(K=None, status=status, diagnostics=diag, method="bundle adjustment",
                           parameter_names=out.names)
    return Calibration(K=K, status=status, diagnostics=diag, method="bundle adjustment",
                       covariance=out.cov_theta, parameter_names=out.names, poses=poses,
                       points=points, rms_error=out.rms_error, Ks=Ks)


def _failure(status: Status, message: str, notes: dict[str, Any]) -> Calibration:
    return Calibration(K=None, status=status, method="bundle adjustment",
                       diagnostics=Diagnostics(message=message, scores=dict(notes)))


def refine_calibration(observations: Tracks | np.ndarray | Sequence[np.ndarray], initial: Any,
                       model: str = "f", loss: str = "huber", *,
                       visibility: np.ndarray | None = None, loss_scale: float | None = None,
                       inlier_threshold: float | None = None, motion: str = "auto",
                       pair_poses: PairPoses | None = None,
                       solver: str = "auto", max_relative_std: float = MAX_RELATIVE_STD,
                       max_iterations: int = MAX_ITERATIONS) -> Calibration:
    """Maximum-likelihood intrinsics, poses and points from tracks, with the covariance.

    Bundle adjustment: minimizes the (robustified) reprojection error in pixels over the
    intrinsics of ``model``, the poses of views 1..V-1 and the points, by
    :func:`scipy.optimize.least_squares` (trust-region reflective, Jacobian scaling,
    analytic Jacobian). It starts from ``initial`` (closed-form intrinsics such as those of
    Kruppa, Newsam or Hartley; poses and points are initialized from the tracks when not
    given), re-selects the inlier observations by their reprojection error after each fit
    and refits until the inlier set is stable. The covariance of the intrinsics comes from
    the Gauss-Newton normal equations at the solution with the points eliminated (Schur
    complement), scaled by the residual variance. Use it after a closed form whenever the
    correspondences are at hand: it is the estimate the closed forms approximate.

    Parameters
    ----------
    observations : Tracks, (M, 4) array or sequence of V (N, 2) arrays
        Tracks across views, without NaN: :class:`selfcal.tracks.Tracks` as they are, rows
        ``(view, point, x, y)`` (integer view and point ids, 0-based, each pair at most
        once; sparse point ids are compacted, ``points`` follow the sorted ids), or one
        (N, 2) pixel array per view with row ``j`` the same point ``j`` in every view, and
        ``visibility`` saying which entries are observed. Points seen fewer than two times
        are ignored.
    initial : Calibration, (3, 3) K, (V, 3, 3) Ks or dict
        Initial intrinsics (``K`` shared or ``Ks`` per view), optionally with ``poses``
        (``(R, t)`` per view, ``X_v = R X_0 + t``, any gauge) and ``points`` ((N, 3) in the
        frame of those poses; triangulated when missing). Without poses they come from the
        essential matrices of view pairs chained from view 0 (every view needs 8 points in
        common with an earlier one). Skew in the initial K is ignored.
    pair_poses : mapping ``(i, j) -> (R, t)``, optional
        Relative poses ``X_j = R X_i + t`` of view pairs already estimated (e.g. by
        :meth:`selfcal.twoview.TwoViewGeometry.with_pose`): the chained initialization uses
        them instead of estimating them again.
    model : {"f", "f1f2", "f+pp", "full", "f+k1", "f+k1k2"}
        Refined intrinsics (zero skew throughout): ``"f"`` one focal length ``fx = fy`` for
        all views, principal points held at their initial values; ``"f1f2"`` one focal
        length per view (``f1``, ``f2``, ...), principal points held; ``"f+pp"`` a shared
        focal length and principal point; ``"full"`` shared ``fx``, ``fy``, ``cx``, ``cy``;
        ``"f+k1"`` and ``"f+k1k2"`` a shared focal length and radial distortion on the
        normalized radius, ``u = n (1 + k1 |n|^2 + k2 |n|^4)`` (COLMAP's SIMPLE_RADIAL and
        RADIAL, OpenCV's k1 and k2), principal points held.
        Skew is fixed at 0: it is 0 on modern sensors and is the worst-determined
        intrinsic, so freeing it mostly adds variance.
    loss : {"huber", "linear", "soft_l1", "cauchy", "arctan"}
        Robust loss on each residual coordinate (the least_squares names); for two views the
        points-eliminated solver applies it to each correspondence's geometric error.
    visibility : (V, N) bool array, optional
        With per-view arrays: which entries are observed.
    loss_scale : float, optional
        Residual (px) where the loss departs from least squares. Default: 3 times the noise
        estimated robustly (1.4826 times the median absolute residual), re-estimated after
        every fit, so the inliers are fitted by least squares.
    inlier_threshold : float, optional
        Reprojection error (px) beyond which an observation is an outlier after a fit (for
        two views: the geometric error ``sqrt(|r1|^2 + |r2|^2)`` of a correspondence).
        Default: the 99.9 % chi-square bound at the estimated noise level.
    motion : {"auto", "general", "rotation"}
        ``"rotation"``: the views share one centre (no baseline), poses are rotations and
        points ray directions; ``"auto"`` detects it (initial poses without translation, or
        every view pair explained by a rotation as well as by an essential matrix).
    solver : {"auto", "reduced", "sparse"}
        ``"sparse"``: the full problem with its sparse Jacobian (exact trust-region steps on
        the dense Jacobian up to 250 parameters, LSMR beyond). ``"reduced"``: the points
        eliminated, for two views in closed form (each correspondence's signed distance to
        the epipolar variety), for more views by Levenberg-Marquardt on the reduced camera
        system (each point's block eliminated by the Schur complement, one Gauss-Newton
        iteration on the points after each step); the same minimum and the same
        covariance, 1.1-6x faster on the problems measured, 44 to 206 parameters
        (docs/refinement.md).
        ``"auto"``: reduced.
    max_relative_std : float
        Intrinsics whose standard deviation exceeds this fraction of the focal length are
        reported as not determined (status DEGENERATE); so are radial terms beyond
        ``|k| <= 10`` or with a standard deviation above 10 (:func:`assess`).
    max_iterations : int
        Cap on function evaluations of each least-squares solve.

    Returns
    -------
    Calibration
        Truthy on success: ``K`` (``Ks[0]`` for ``"f1f2"``), ``Ks`` per view, ``covariance``
        of ``parameter_names`` (pixels^2), per-view ``poses`` in the gauge (view 0 at the
        origin with ``R = I``, unit translation of the scale view), ``points`` (N, 3) (NaN
        where a point has fewer than two inlier observations, inf at infinity; unit
        directions for a pure rotation) and ``rms_error`` (px, the RMS over inlier
        observations of the 2-D reprojection error). ``diagnostics.scores``: ``std`` and
        ``relative_std`` per parameter, ``sigma`` (noise per coordinate, ``sum r^2 / (m -
        n)``), ``dof``, ``inliers`` (M,) over the input observations, ``num_inliers``,
        ``inlier_threshold``, ``loss_scale``, ``iterations`` (function evaluations),
        ``passes``, ``hessian_condition``, ``motion``, ``initialization``, ``rms_error``,
        ``initial_rms_error``, ``determined`` and ``undetermined`` (the parameter that is
        not, or None; both once an adjustment ran), and the would-be
        ``K``/``Ks``/``covariance`` also on failure.
        Status ``DEGENERATE`` when the data do not determine the intrinsics
        (``max_relative_std``, the radial terms' range, singular normal equations),
        ``TOO_FEW_INLIERS``,
        ``NOT_CONVERGED`` (evaluation limit, non-positive focal length).

    Raises
    ------
    InputError
        Malformed observations or initial values, unknown model/loss/motion/solver, a view
        that cannot be initialized without poses, non-positive options.

    Notes
    -----
    Gauge: view 0 is the world frame and the translation of the scale view (the view
    farthest from view 0 in the initial poses; the first view chained for two views) has
    unit norm, parameterized on the sphere with 2 parameters; the rotations are
    ``exp(hat(w)) R0``. The covariance is therefore computed in a minimal gauge, no
    pseudo-inverse is involved. Points are homogeneous 4-vectors on local charts, so far
    points and small baselines are not ill-conditioned; for a pure rotation they are ray
    directions (2 parameters) and the poses rotations only (Hartley's setting). The
    covariance ``sigma^2 (U - W V^-1 W^T)^-1`` uses the unweighted Jacobian of the inlier
    observations; ``sigma^2 = sum r^2 / (m - n)`` with ``m`` residuals and ``n`` parameters.
    It is first-order: it is calibrated when the noise is small compared with the image
    (checked over 500 seeded trials in ``benchmarks/refinement.py``).

    Degenerate configurations (the standard deviation grows without bound as they are
    approached): for two views those of the closed forms (pure translation, coplanar optical
    axes for ``"f1f2"``, axes meeting at equal distances for ``"f"``), a principal point
    from two views; for more views those of Kruppa's equations (Ma et al., Sturm), for
    example parallel rotation axes for ``"full"``.

    References
    ----------
    .. [1] B. Triggs, P. McLauchlan, R. Hartley, A. Fitzgibbon, "Bundle adjustment - a modern
       synthesis", Vision Algorithms: Theory and Practice, 2000 (Schur complement, gauge).
    .. [2] R. Hartley, A. Zisserman, "Multiple View Geometry in Computer Vision", 2nd ed.,
       2004, sections 5.2 (covariance) and 18.1 (bundle adjustment).

    Examples
    --------
    >>> import numpy as np
    >>> from selfcal.refinement import refine_calibration
    >>> from selfcal.simulation import ma_protocol
    >>> trial = ma_protocol("XY-YZ-ZX", angle_deg=30, noise=1.0, rng=0)
    >>> K0 = trial.K * [[1.1], [0.9], [1]]                  # a rough initial K
    >>> cal = refine_calibration(trial.observations, K0, model="full")
    >>> bool(cal), bool(np.abs(cal.K - trial.K).max() < 15)
    (True, True)
    """
    ls, thr, mrs, max_it = check_options(model, loss, loss_scale, inlier_threshold,
                                          max_relative_std, max_iterations)
    choice(motion, "motion", _MOTIONS)
    choice(solver, "solver", _SOLVERS)
    tracks = as_tracks(observations, visibility)
    init = parse_initial(initial, tracks.num_views, tracks.num_points)
    if model == "f1f2" and tracks.num_views < 2:
        raise InputError("model 'f1f2': expected at least two views")
    counts = tracks.lengths
    if np.count_nonzero(counts >= 2) < 6:
        raise InputError(f"observations: expected at least 6 points seen in two or more "
                         f"views, got {int(np.count_nonzero(counts >= 2))}")
    if any(init.distortion) and model not in ("f+k1", "f+k1k2"):
        raise InputError(f"initial distortion: given for model {model!r}, which has none; "
                         "use 'f+k1' or 'f+k1k2'")
    if model == "f+k1" and init.distortion[1] != 0.0:
        raise InputError("initial distortion: model 'f+k1' has no k2")
    # a radial start: the initial points are triangulated from the undistorted observations
    start = undistorted_tracks(tracks, radial_cameras(init.Ks, init.distortion))
    candidates, notes = initialize(start, init, motion, pair_poses)
    intr = intrinsics_model(model, init.Ks, init.distortion)
    out: Outcome | str = "no initialization"
    used = ""
    for k, (kind, R, t, X) in enumerate(candidates):
        out, used = _run(tracks, intr, kind, R, t, X, notes, solver, loss, ls, thr, max_it)
        if k + 1 < len(candidates):
            # a pure rotation is kept when it fits as well as F did (else: planar scene)
            noise_F = float(notes.get("noise_estimate_F", 0.0))
            ok = isinstance(out, Outcome) and out.sigma <= ROTATION_ACCEPT * noise_F + 1e-6
            notes["motion_selection"] = (
                f"every view pair is explained by a homography; the rotation-only model "
                f"{'fits' if ok else 'does not fit'} (noise {getattr(out, 'sigma', np.nan):.3g}"
                f" px vs {noise_F:.3g} px for F)")
            if ok:
                break
            if tracks.num_views == 2:
                # one homography explains both views and is no rotation: a plane seen from
                # two centres, which leaves f undetermined (8 equations for 9 unknowns)
                return _failure(Status.PLANAR_SCENE, "planar scene: one homography explains "
                                "the two views and it is no conjugate rotation "
                                f"({notes['motion_selection']}); two views of a plane do not "
                                "determine the intrinsics", notes)
    if isinstance(out, str):
        return _failure(Status.TOO_FEW_INLIERS, out, notes)
    return _pack(out, tracks, model, used, notes, mrs, loss)


def _run(tracks: Tracks, intr: IntrinsicsModel, kind: str, R: np.ndarray, t: np.ndarray,
         X: np.ndarray, notes: dict[str, Any], solver: str, loss: str, ls: float | None,
         thr: float | None, max_it: int) -> tuple[Outcome | str, str]:
    """One refinement from one initialization (gauge scaling, solver choice)."""
    rotation_only = kind == "rotation"
    n_theta = intr.size
    scale_view = 1
    if not rotation_only:
        norms = np.linalg.norm(t, axis=1)
        scale_view = int(np.argmax(norms[1:]) + 1)
        s = norms[scale_view]
        if s <= 0:
            return "no view has a baseline to view 0; use motion='rotation'", ""
        t = t / s
        X = np.column_stack([X[:, :3], X[:, 3] * s])
        X /= np.linalg.norm(X, axis=1, keepdims=True)
    notes["scale_view"] = scale_view if not rotation_only else None
    # (the closed-form two-view reduction has no lens distortion)
    if tracks.num_views == 2 and not rotation_only and solver in ("auto", "reduced") \
            and not intr.radial:
        ids, x1, x2 = tracks.pair(0, 1)
        out = refine_two_view(x1, x2, intr, R[1], t[1], active=None, loss=loss,
                              loss_scale=ls, inlier_threshold=thr, max_nfev=max_it,
                              min_points=n_theta + 5 + 3)
        if isinstance(out, Outcome):
            out = _expand_pair(out, ids, tracks)
        return out, "reduced"
    n_params = n_theta + (3 if rotation_only else 6) * (tracks.num_views - 1) - (
        0 if rotation_only else 1)
    reduced = solver != "sparse"
    out = refine_tracks(tracks, intr, R, t, X, rotation_only=rotation_only,
                        scale_view=scale_view, loss=loss, loss_scale=ls,
                        inlier_threshold=thr, max_nfev=max_it,
                        min_observations=n_params + 4, reduced=reduced)
    return out, "reduced" if reduced else "sparse"


def _expand_pair(out: Outcome, ids: np.ndarray, tracks: Tracks) -> Outcome:
    """Map a two-view outcome on the shared points ``ids`` back to all points/observations."""
    N = tracks.num_points
    point_active = np.zeros(N, dtype=bool)
    point_active[ids] = out.active
    X = np.tile([0.0, 0.0, 1.0, 1.0], (N, 1))
    X[ids] = out.X
    out.X = X
    out.points_ok = point_active
    out.active = point_active[tracks.point]
    return out
