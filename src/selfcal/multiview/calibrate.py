"""Self-calibration from all the views together: :func:`calibrate_views`.

Pairs alone cannot calibrate the sequences people shoot most (rings, turntables, forward
motion): each pair is near-critical, while the views together determine f. For each focal
hypothesis (the pairs' closed forms, a prior, a sweep over the plausible fields of view) the
views are registered incrementally at that K and bundle-adjusted with f free; the best
reconstruction by a robust cost over every observation wins, and the profile likelihood of f
around it decides whether f is determined (a single valley) or the motion is critical (a flat
or multi-modal profile).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import InputError
from ..geometry import image_center, intrinsics
from ..geometry.camera import Camera
from ..refinement import (
    CAMERA_MODELS,
    FocalProfile,
    focal_profile,
    reduce_camera_model,
    refine_calibration,
    register_views,
    undistorted_tracks,
)
from ..results import Calibration, Diagnostics, ResultBase, Status
from ..tracks import Tracks, as_tracks
from ..validation import (
    as_count,
    as_float_array,
    as_positive,
    as_rng,
    as_vector,
    choice,
    require_finite,
)
from .motion import SequenceMotion, describe_motion

__all__ = ["MultiViewOptions", "ViewsCalibration", "calibrate_views", "sweep_focal_lengths"]

#: Pair poses at one K: ``K -> {(i, j): (R, t)}`` (e.g. from the pairs' F, ``E = K^T F K``).
PairPosesAt = Callable[[np.ndarray], Mapping[tuple[int, int], tuple[np.ndarray, np.ndarray]]]


#: The registration rounds adjust 1 / this of the tracks (the longest).
QUICK_TRACKS_FRACTION = 4
#: A reconstruction that registers this fraction of the views settles the search: further
#: starts are for when the registration fails, and the profile of f (over f / 1.42 to
#: f * 1.42) looks for a second valley near it.
SETTLED_FRACTION = 0.75
#: Two reconstructions from different starts agree when their f are this close (log ratio).
AGREEMENT = 0.02


@dataclass(frozen=True)
class MultiViewOptions:
    """Choices of :func:`calibrate_views`, each with its documented default.

    Attributes
    ----------
    sweep_fov_deg : tuple of float
        Horizontal fields of view (degrees) tried as focal hypotheses when no other exists
        (and always, with the others): 20 to 120 degrees covers phones, compacts, DSLRs with
        standard lenses and action cameras.
    registration_threshold : float
        Reprojection error (px) within which an observation supports a pose or a point while
        registering.
    min_registered_views : int
        Fewest views a reconstruction must register.
    rounds : int
        Registration and bundle adjustment are repeated at the refined f up to this many
        times while they register more views.
    max_relative_std : float
        f is determined only if its standard deviation is at most this fraction of it.
    bundle_max_iterations : int
        Cap on the evaluations of each least-squares solve.
    max_tracks : int
        The longest this many tracks enter the bundle adjustments.
    profile : bool
        Compute the profile likelihood of f (it decides the critical motions; without it the
        covariance of the optimum alone does).
    camera_model : {"SIMPLE_PINHOLE", "SIMPLE_RADIAL", "RADIAL", "auto"}
        The model of every bundle adjustment: one f, and the radial terms k1 (and k2) on the
        normalized radius, shared by the views (COLMAP's names). ``"auto"``: the views are
        reconstructed with RADIAL (with SIMPLE_RADIAL, then the pinhole, where no
        reconstruction determines k2, then k1: a narrow field of view), then k2 and k1 are
        dropped while the data do not determine them
        (:func:`selfcal.refinement.reduce_camera_model`); the result names the model kept.
    sweep_distortion : tuple of float
        With a radial camera model, each focal hypothesis is tried with each of these
        starting distortions, as the division model's ``lambda`` (``n = u / (1 + lambda
        |u|^2)``, normalized radius; closed-form undistortion at any radius): the views are
        undistorted with it before they are registered, and the radial terms start at its
        polynomial equivalent (``k1 = lambda``, ``k2 = 2 lambda^2``). 0 to -0.3 covers
        standard lenses to wide-angle barrel distortion (a pixel at the image corner moved
        by up to a quarter of its radius), where an undistorted registration fails.
    """

    sweep_fov_deg: tuple[float, ...] = (20.0, 30.0, 45.0, 65.0, 90.0, 120.0)
    registration_threshold: float = 4.0
    min_registered_views: int = 3
    rounds: int = 3
    max_relative_std: float = 0.1
    bundle_max_iterations: int = 60
    max_tracks: int = 1000
    profile: bool = True
    camera_model: str = "SIMPLE_PINHOLE"
    sweep_distortion: tuple[float, ...] = (0.0, -0.15, -0.3)

    @property
    def reconstruction_model(self) -> str:
        """The camera model the views are reconstructed with (``"auto"``: RADIAL)."""
        return "RADIAL" if self.camera_model == "auto" else self.camera_model

    def __post_init__(self) -> None:
        choice(self.camera_model, "camera_model", (*CAMERA_MODELS, "auto"))
        lams = _sweep(self.sweep_distortion, "sweep_distortion")
        if not lams or not all(-1.0 < v < 1.0 for v in lams):
            raise InputError(f"sweep_distortion: expected values in (-1, 1), got {lams}")
        fovs = _sweep(self.sweep_fov_deg, "sweep_fov_deg")
        if not fovs or not all(0.0 < v < 180.0 for v in fovs):
            raise InputError(f"sweep_fov_deg: expected angles in (0, 180) degrees, got {fovs}")
        # kept as the tuples checked: a generator given would be empty at its next reading
        object.__setattr__(self, "sweep_distortion", lams)
        object.__setattr__(self, "sweep_fov_deg", fovs)
        for name in ("registration_threshold", "max_relative_std"):
            as_positive(getattr(self, name), name)
        for name in ("min_registered_views", "rounds", "bundle_max_iterations", "max_tracks"):
            as_count(getattr(self, name), name)


def _sweep(values: object, name: str) -> tuple[float, ...]:
    """A flat sequence of numbers as a tuple of floats (InputError for a number, nesting or
    non-numbers); a generator is read once, here."""
    arr = require_finite(as_float_array(
        tuple(values) if isinstance(values, Iterator) else values, name), name)
    if arr.ndim != 1:
        raise InputError(f"{name}: expected a flat sequence of numbers, got shape {arr.shape}")
    return tuple(arr.tolist())


@dataclass(frozen=True)
class ViewsCalibration(ResultBase):
    """One focal length from all the views, with the evidence for it.

    Attributes
    ----------
    status : Status
        OK, or DEGENERATE (a critical motion: ``motion`` names it when it can; a flat or
        multi-modal ``profile``), TOO_FEW_INLIERS (too few views could be registered).
    K : (3, 3) ndarray or None
    f, f_std : float or None
        Focal length (px) and its standard deviation (the profile's curvature, or the
        covariance's when larger).
    principal_point : (cx, cy)
        Held fixed (the given one, or the image centre).
    registered : tuple of int
        The views in the reconstruction.
    unregistered : dict
        View id -> why it could not be registered.
    poses : tuple of (R, t)
        Per registered view (``registered`` order), ``X_v = R X_0 + t``.
    profile : FocalProfile or None
    motion : SequenceMotion or None
        The motion of the best reconstruction.
    hypotheses : tuple of dict
        Each focal hypothesis tried: ``f0``, ``source``, the ``f`` it converged to, the
        ``registered`` count, the robust ``cost`` and the ``camera_model`` (with ``"auto"``,
        the attempts of every model it tried).
    rms_error : float or None
    num_tracks : int
    camera_model : str
        The camera model of the final bundle adjustment (``options.camera_model``, or the
        one ``"auto"`` kept; ``diagnostics.scores["camera_model_selection"]`` says why).
    distortion, distortion_std : tuple of float
        Its radial terms (k1, k2 on the normalized radius) and their standard deviations;
        empty for the pinhole.
    diagnostics : Diagnostics
    """

    status: Status
    K: np.ndarray | None
    f: float | None
    f_std: float | None
    principal_point: tuple[float, float]
    registered: tuple[int, ...] = ()
    unregistered: dict[int, str] = field(default_factory=dict)
    poses: tuple[tuple[np.ndarray, np.ndarray], ...] = field(default=(), repr=False)
    profile: FocalProfile | None = field(default=None, repr=False)
    motion: SequenceMotion | None = None
    hypotheses: tuple[dict[str, Any], ...] = field(default=(), repr=False)
    rms_error: float | None = None
    num_tracks: int = 0
    camera_model: str = "SIMPLE_PINHOLE"
    distortion: tuple[float, ...] = ()
    distortion_std: tuple[float, ...] = ()
    diagnostics: Diagnostics = field(default_factory=Diagnostics, repr=False)

    @property
    def reason(self) -> str:
        return self.diagnostics.message


def sweep_focal_lengths(image_size: tuple[float, float],
                        fov_deg: Sequence[float] = MultiViewOptions.sweep_fov_deg
                        ) -> list[float]:
    """Focal lengths (px) of the horizontal fields of view ``fov_deg``."""
    w = float(image_size[0])
    return [0.5 * w / np.tan(np.radians(v) / 2.0) for v in fov_deg]


def _from_division(lam: float, model: str) -> tuple[float, ...]:
    """The radial terms of ``model`` closest to the division model's ``lam`` near the centre
    (``u = n (1 + lam r^2 + 2 lam^2 r^4 + ...)``)."""
    return {"f": (), "f+k1": (lam,), "f+k1k2": (lam, 2.0 * lam * lam)}[model]


@dataclass
class _Reconstruction:
    f0: float
    source: str
    cal: Calibration | None
    tracks: Tracks | None  # the tracks of the registered views (compacted ids)
    views: np.ndarray  # their original ids
    unregistered: dict[int, str]
    cost: float
    note: str = ""
    status: Status = Status.TOO_FEW_INLIERS
    R: np.ndarray | None = None  # rotations of the registered views (for naming the motion)
    lam0: float = 0.0  # the starting distortion (division model)
    undetermined: str | None = None  # the intrinsic a failed bundle adjustment left so

    @property
    def f(self) -> float | None:
        return float(self.cal.K[0, 0]) if self.cal else None

    @property
    def k1(self) -> float:
        k = self.cal.distortion if self.cal else ()
        return k[0] if k else 0.0

    def summary(self) -> dict[str, Any]:
        return {"f0": self.f0, "distortion0": self.lam0, "source": self.source, "f": self.f,
                "distortion": list(self.cal.distortion) if self.cal else [],
                "registered": int(len(self.views)) if self.cal else 0, "cost": self.cost,
                "note": self.note}


def _robust_cost(tracks: Tracks, rec_tracks: Tracks | None, cal: Calibration | None,
                 tau: float) -> float:
    """Truncated squared reprojection error over every observation (px^2): each
    observation of an unregistered view or an unestimated point costs ``tau^2``."""
    M = len(tracks.view)
    if not cal or rec_tracks is None:
        return float(M * tau**2)
    K = cal.K
    P = np.asarray(cal.points)
    R = np.stack([r for r, _ in cal.poses])
    t = np.stack([v for _, v in cal.poses])
    X = P[rec_tracks.point]
    Y = np.einsum("mij,mj->mi", R[rec_tracks.view], X) + t[rec_tracks.view]
    k1, k2 = (*cal.distortion, 0.0, 0.0)[:2]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        n = Y[:, :2] / Y[:, 2:]
        r2 = np.sum(n * n, axis=1)
        n = n * (1.0 + k1 * r2 + k2 * r2 * r2)[:, None]
        p = np.stack([K[0, 0] * n[:, 0] + K[0, 2], K[1, 1] * n[:, 1] + K[1, 2]], 1)
        e2 = np.sum((p - rec_tracks.xy) ** 2, axis=1)
    e2 = np.where(np.isfinite(e2) & (Y[:, 2] > 0), e2, tau**2)
    seen = len(rec_tracks.view)
    return float(np.sum(np.minimum(e2, tau**2)) + (M - seen) * tau**2)


def _adjust(tracks: Tracks, registered: np.ndarray, K: np.ndarray,
            poses: Sequence[tuple[np.ndarray, np.ndarray]] | None, R: np.ndarray | None,
            t: np.ndarray | None, num_tracks: int, iterations: int, model: str = "f",
            distortion: tuple[float, ...] = ()) -> tuple[Tracks, np.ndarray, Calibration]:
    """Bundle adjustment (f and the radial terms of ``model`` free, from ``distortion``) of
    the registered views over their ``num_tracks`` longest tracks, from ``poses`` (one per
    registered view) or the registration's ``R``, ``t``."""
    sub, kept = tracks.select_views(registered).compact_views()
    lengths = sub.lengths
    keep = np.zeros(sub.num_points, dtype=bool)
    keep[np.argsort(-lengths, kind="stable")[:num_tracks]] = True
    sub = sub.select_points(keep & (lengths >= 2))
    if poses is None:
        assert R is not None and t is not None
        poses = [(R[v], t[v]) for v in kept]
    init: dict[str, Any] = {"K": K, "poses": list(poses)}
    if any(distortion):
        init["distortion"] = distortion
    cal = refine_calibration(sub, init, model=model, motion="general", max_iterations=iterations)
    return sub, kept, cal


def _reconstruct(tracks: Tracks, f0: float, source: str, pp: tuple[float, float],
                 pair_poses_at: PairPosesAt | None, opts: MultiViewOptions,
                 gen: np.random.Generator, lam0: float = 0.0) -> _Reconstruction:
    """Register at ``f0`` (the views undistorted by the division model's ``lam0``) and
    bundle-adjust with f (and the radial terms) free, repeated at the refined intrinsics
    while more views register (on :data:`QUICK_TRACKS_FRACTION` of the tracks: the rounds
    only move f and the poses near the optimum), then the full adjustment from the best
    round; when :data:`SETTLED_FRACTION` of the views register at once, the full adjustment
    directly."""
    model = CAMERA_MODELS[opts.reconstruction_model]
    f = f0
    radial = _from_division(lam0, model)
    camera = Camera("DIVISION", f0, pp[0], pp[1], (lam0,)) if any(radial) else None
    tau = opts.registration_threshold
    quick = max(opts.max_tracks // QUICK_TRACKS_FRACTION, 100)
    best: tuple[np.ndarray, Calibration, dict[int, str]] | None = None
    failure: _Reconstruction | None = None

    def failed(kept: np.ndarray, unregistered: dict[int, str], note: str,
               status: Status = Status.TOO_FEW_INLIERS, R: np.ndarray | None = None,
               cal: Calibration | None = None) -> _Reconstruction:
        which = cal.diagnostics.scores.get("undetermined") if cal is not None else None
        return _Reconstruction(f0, source, None, None, kept, unregistered,
                               _robust_cost(tracks, None, None, tau), note, status, R, lam0,
                               which)

    for _ in range(opts.rounds):
        K = intrinsics(f, pp)
        # the pairs' F saw the distorted pixels: their poses seed an undistorted registration
        known = pair_poses_at(K) if pair_poses_at is not None and camera is None else None
        seen = tracks if camera is None else undistorted_tracks(
            tracks, [camera] * tracks.num_views, drop=True)
        reg = register_views(seen, K, pair_poses=known, threshold=tau, rng=gen)
        n = int(reg.registered.sum())
        if best is not None and n <= int(best[0].sum()):
            break
        kept = np.nonzero(reg.registered)[0]
        if n < max(opts.min_registered_views, 2):
            failure = failed(kept, reg.unregistered,
                             f"only {n} views could be registered at f = {f:.0f} px")
            break
        # most views registered already: no round will add many, so adjust in full at once
        final = n >= SETTLED_FRACTION * tracks.num_views
        try:
            cal = None
            if not final:
                _, _, cal = _adjust(tracks, reg.registered, K, None, reg.R, reg.t, quick,
                                    max(opts.bundle_max_iterations // 2, 10), model, radial)
            if not cal:  # the quick adjustment is not the judge
                sub, kept_full, cal = _adjust(tracks, reg.registered, K, None, reg.R, reg.t,
                                              opts.max_tracks, opts.bundle_max_iterations,
                                              model, radial)
                if final and cal:
                    return _Reconstruction(f0, source, cal, sub, kept_full, reg.unregistered,
                                           _robust_cost(tracks, sub, cal, tau),
                                           status=Status.OK,
                                           R=np.stack([r for r, _ in cal.poses]), lam0=lam0)
        except InputError as exc:
            failure = failed(kept, reg.unregistered,
                             f"the bundle adjustment could not start: {exc}")
            break
        if not cal:
            # the data do not pin f at this start (or the solve failed): no reconstruction,
            # but its status and motion say why
            failure = failed(kept, reg.unregistered, cal.diagnostics.message, cal.status,
                             reg.R[kept], cal)
            break
        best = (reg.registered.copy(), cal, reg.unregistered)
        if n == tracks.num_views:
            break
        f, radial = float(cal.K[0, 0]), cal.distortion
        if radial:
            try:
                camera = Camera(opts.reconstruction_model, f, pp[0], pp[1], radial)
            except InputError:  # a diverged radial term: no better start than the last
                break
    if best is None:
        assert failure is not None
        return failure
    registered, cal, unregistered = best
    sub, kept, full = _adjust(tracks, registered, cal.K, cal.poses, None, None,
                              opts.max_tracks, opts.bundle_max_iterations, model,
                              cal.distortion)
    if not full:
        return failed(kept, unregistered, full.diagnostics.message, full.status,
                      np.stack([r for r, _ in cal.poses]), full)
    return _Reconstruction(f0, source, full, sub, kept, unregistered,
                           _robust_cost(tracks, sub, full, tau), status=Status.OK,
                           R=np.stack([r for r, _ in full.poses]), lam0=lam0)


def calibrate_views(observations: Tracks | np.ndarray | Sequence[np.ndarray],
                    image_size: tuple[float, float], *,
                    principal_point: tuple[float, float] | None = None,
                    focal_hypotheses: Sequence[float] = (),
                    prior_focal: float | None = None,
                    pair_poses_at: PairPosesAt | None = None,
                    principal_point_std: float | None = None,
                    options: MultiViewOptions | None = None,
                    rng: np.random.Generator | int | None = 0) -> ViewsCalibration:
    """One shared focal length from all the views: registration and bundle adjustment per
    focal hypothesis, and the profile likelihood of f.

    Parameters
    ----------
    observations : Tracks, (M, 4) array or sequence of (N, 2) arrays
        Tracks across the views (see :func:`selfcal.refinement.refine_calibration`).
    image_size : (width, height)
    principal_point : (cx, cy), optional
        Held fixed (default: the image centre).
    focal_hypotheses : sequence of float
        Starting focal lengths (px) to try besides the sweep, e.g. the pairs' closed forms.
    prior_focal : float, optional
        One more hypothesis (e.g. from EXIF); it only starts a reconstruction, it does not
        enter the cost.
    pair_poses_at : callable, optional
        ``K -> {(i, j): (R, t)}``: relative poses of view pairs at ``K`` (e.g. from each
        pair's robust F through ``E = K^T F K``) for the seed of the registration.
    principal_point_std : float, optional
        Standard deviation (px) of an assumed principal point (e.g. the image centre): the
        change of f when the best reconstruction is re-adjusted with the principal point
        moved by it in x, and in y, is added to ``f_std`` (in quadrature). Default: the
        principal point is taken as known.
    options : MultiViewOptions, optional
    rng : Generator, int or None
        Seeds the RANSAC of the registration.

    Returns
    -------
    ViewsCalibration
        Truthy when the profile of f has one valley and its standard deviation is within
        ``max_relative_std``; DEGENERATE for a critical motion (flat or multi-modal profile,
        or a covariance that does not pin f), naming the motion when it is a pure
        translation, a rotation about the optical axis or rotations about parallel axes;
        TOO_FEW_INLIERS when fewer than ``min_registered_views`` views can be registered.

    Raises
    ------
    InputError
        Malformed observations, sizes or options.
    """
    opts = MultiViewOptions() if options is None else options
    if not isinstance(opts, MultiViewOptions):
        raise InputError(f"options: expected MultiViewOptions, got {type(opts).__name__}")
    size = tuple(float(v) for v in as_vector(image_size, "image_size", 2))
    if not all(np.isfinite(size)) or min(size) <= 0:
        raise InputError(f"image_size: expected a positive (width, height), got {image_size!r}")
    pp = image_center(size) if principal_point is None else tuple(
        float(v) for v in as_vector(principal_point, "principal_point", 2))
    tracks = as_tracks(observations)
    gen = as_rng(rng)
    pp_std = None if principal_point_std is None else as_positive(principal_point_std,
                                                                  "principal_point_std")
    hyps: list[tuple[float, str]] = []
    for f in focal_hypotheses:
        hyps.append((as_positive(f, "focal_hypotheses"), "pair"))
    if prior_focal is not None:
        hyps.append((as_positive(prior_focal, "prior_focal"), "prior"))
    hyps += [(f, "sweep") for f in sweep_focal_lengths(size, opts.sweep_fov_deg)]
    hyps = _distinct(hyps)
    model = opts.reconstruction_model
    recs = _reconstructions(tracks, hyps, pp, pair_poses_at, opts, gen, model)
    good = [r for r in recs if r.cal]
    dropped: list[dict[str, Any]] = []
    tried = [{**r.summary(), "camera_model": model} for r in recs]
    # "auto": where no RADIAL reconstruction exists because a radial term is not determined
    # (a narrow field of view), the model without k2 (then without k1) is reconstructed
    # instead: every hypothesis again
    while (not good and opts.camera_model == "auto" and model != "SIMPLE_PINHOLE"
           and any(r.undetermined in ("k1", "k2") for r in recs)):
        why = next(r for r in recs if r.undetermined in ("k1", "k2"))
        lower = "SIMPLE_RADIAL" if model == "RADIAL" else "SIMPLE_PINHOLE"
        dropped.append({"model": model, "kept": False, "reconstructed": False,
                        "why": f"no reconstruction determines {why.undetermined}: {why.note}"})
        model = lower
        recs = _reconstructions(tracks, hyps, pp, pair_poses_at, opts, gen, model)
        tried += [{**r.summary(), "camera_model": model} for r in recs]
        good = [r for r in recs if r.cal]
    summaries = tuple(tried)
    notes: dict[str, Any] = {"hypotheses": summaries}
    if dropped:
        notes["camera_model_selection"] = dropped
    if not good:
        undetermined = [r for r in recs if r.status == Status.DEGENERATE and r.R is not None]
        if undetermined:
            r = max(undetermined, key=lambda r: len(r.views))
            assert r.R is not None
            motion = describe_motion(r.R)
            named = "" if motion == SequenceMotion.GENERAL else f"{motion}: "
            if r.undetermined in ("k1", "k2"):  # the lens model, not f: a narrow view?
                reason = (f"{named}from every focal hypothesis the bundle adjustment leaves "
                          f"{r.undetermined} of the {model} camera model undetermined "
                          f"({r.note})")
            else:
                reason = (f"{named}critical motion sequence: from every focal hypothesis the "
                          f"bundle adjustment leaves f undetermined ({r.note})")
            return ViewsCalibration(Status.DEGENERATE, None, None, None, pp,
                                    registered=tuple(int(v) for v in r.views),
                                    unregistered=r.unregistered, motion=motion,
                                    hypotheses=summaries,
                                    diagnostics=Diagnostics(message=reason, scores=notes))
        worst = max(recs, key=lambda r: len(r.views))
        reason = (f"too few views could be registered in any reconstruction (at most "
                  f"{len(worst.views)} of {tracks.num_views}; {worst.note})")
        return ViewsCalibration(Status.TOO_FEW_INLIERS, None, None, None, pp,
                                unregistered=worst.unregistered, hypotheses=summaries,
                                diagnostics=Diagnostics(message=reason, scores=notes))
    best = min(good, key=lambda r: r.cost)
    if opts.camera_model == "auto":
        assert best.cal and best.tracks is not None
        model, cal, selection = reduce_camera_model(
            best.tracks, best.cal, model, motion="general",
            max_iterations=opts.bundle_max_iterations)
        notes["camera_model_selection"] = dropped + selection
        best = dataclasses.replace(best, cal=cal)
    return _decide(best, tracks, pp, opts, summaries, notes, pp_std, model)


def _reconstructions(tracks: Tracks, hyps: list[tuple[float, str]], pp: tuple[float, float],
                     pair_poses_at: PairPosesAt | None, opts: MultiViewOptions,
                     gen: np.random.Generator, model: str) -> list[_Reconstruction]:
    """A reconstruction with the camera ``model`` from each focal hypothesis (and, with a
    radial model, each starting distortion) until :func:`_settled`."""
    opts = dataclasses.replace(opts, camera_model=model)
    recs: list[_Reconstruction] = []
    lams = opts.sweep_distortion if model != "SIMPLE_PINHOLE" else (0.0,)
    for f0, src, lam in [(f0, src, lam) for f0, src in hyps for lam in lams]:
        # a start that a previous reconstruction already converged near is not redone
        if any(r.f is not None and abs(np.log(f0 / r.f)) < 0.05 and abs(r.k1 - lam) < 0.05
               for r in recs):
            continue
        recs.append(_reconstruct(tracks, f0, src, pp, pair_poses_at, opts, gen, lam))
        if _settled(recs, tracks.num_views):
            break
    return recs


def _settled(recs: list[_Reconstruction], num_views: int) -> bool:
    """Whether the hypotheses tried so far settle the reconstruction: one registered
    :data:`SETTLED_FRACTION` of the views (a start from far off registers few), or two
    from different starts converged to the same f (within :data:`AGREEMENT`) with the
    most views registered. Whether f is determined there is the profile's question, which
    looks further than the remaining starts would."""
    ok = [r for r in recs if r.cal and r.f is not None]
    if any(len(r.views) >= SETTLED_FRACTION * num_views for r in ok):
        return True
    if len(ok) < 2:
        return False
    most = max(len(r.views) for r in ok)
    top = [r for r in ok if len(r.views) == most]
    return any(abs(np.log(a.f / b.f)) < AGREEMENT for k, a in enumerate(top)
               for b in top[k + 1:])


def _distinct(hyps: list[tuple[float, str]]) -> list[tuple[float, str]]:
    """Hypotheses at least 5 % apart, in the given order."""
    out: list[tuple[float, str]] = []
    for f, s in hyps:
        if all(abs(np.log(f / g)) >= 0.05 for g, _ in out):
            out.append((f, s))
    return out


def _pp_sensitivity(best: _Reconstruction, pp: tuple[float, float], delta: float,
                    opts: MultiViewOptions, camera_model: str) -> float:
    """How far f moves (px, x and y in quadrature) when the best reconstruction is
    re-adjusted with the principal point moved by ``delta`` px in x, and in y."""
    cal = best.cal
    assert cal and best.tracks is not None and best.f is not None
    init: dict[str, Any] = {"poses": list(cal.poses)}
    if any(cal.distortion):
        init["distortion"] = cal.distortion
    moves = []
    for dx, dy in ((delta, 0.0), (0.0, delta)):
        moved = refine_calibration(best.tracks, {**init, "K": intrinsics(best.f, (pp[0] + dx,
                                                                                  pp[1] + dy))},
                                   model=CAMERA_MODELS[camera_model], motion="general",
                                   max_iterations=opts.bundle_max_iterations)
        if not moved:
            return float("inf")
        moves.append(float(moved.K[0, 0]) - best.f)
    return float(np.hypot(*moves))


def _decide(best: _Reconstruction, tracks: Tracks, pp: tuple[float, float],
            opts: MultiViewOptions, summaries: tuple[dict[str, Any], ...],
            notes: dict[str, Any], pp_std: float | None, camera_model: str
            ) -> ViewsCalibration:
    """Accept the best reconstruction's f (its ``camera_model``) when its profile (or
    covariance) pins it."""
    cal = best.cal
    assert cal and best.tracks is not None
    f = float(cal.K[0, 0])
    sd = float((cal.std or {}).get("f", np.inf))
    R = np.stack([r for r, _ in cal.poses])
    motion = describe_motion(R)
    prof = focal_profile(best.tracks, cal) if opts.profile else None
    views = tuple(int(v) for v in best.views)
    radial, radial_std = cal.distortion, cal.distortion_std
    common = dict(principal_point=pp, registered=views, unregistered=best.unregistered,
                  poses=tuple(cal.poses), profile=prof, motion=motion, hypotheses=summaries,
                  rms_error=cal.rms_error, num_tracks=int(best.tracks.num_points),
                  camera_model=camera_model, distortion=radial, distortion_std=radial_std)
    scores = {**notes, "bundle_std": sd, "registered": views}
    if prof is not None:
        scores.update(profile_std=prof.f_std, profile_interval=prof.interval,
                      profile_flat=prof.flat, profile_second_minimum=prof.second_minimum)
    std = max(sd, prof.f_std) if prof is not None and np.isfinite(prof.f_std) else sd
    moved_fails = False
    if pp_std is not None:
        sens = _pp_sensitivity(best, pp, pp_std, opts, camera_model)
        scores["principal_point_sensitivity"] = sens
        moved_fails = not np.isfinite(sens)
        std = float(np.hypot(std, sens))
    lens = "".join(f", {k} = {v:.3g} +- {e:.2g}" for k, v, e in zip(("k1", "k2"), radial,
                                                                     radial_std))
    what = (f"{len(views)} of {tracks.num_views} views registered, {best.tracks.num_points} "
            f"tracks, RMS {cal.rms_error:.2f} px, {camera_model}{lens}")
    why = ""
    if prof is not None and prof.flat:
        why = "the profile of f is flat"
    elif prof is not None and prof.second_minimum:
        why = "the profile of f has a second valley as deep as the first"
    elif prof is not None and not prof.determined:
        why = "the profile of f does not rise on both sides of its minimum"
    elif moved_fails:
        why = (f"with the assumed principal point moved by its std ({pp_std:g} px) the "
               "bundle adjustment no longer determines f")
    elif not np.isfinite(std) or std > opts.max_relative_std * f:
        why = (f"f = {f:.0f} has a standard deviation of {std:.0f} px "
               f"(> {100 * opts.max_relative_std:.0f} %)")
    if why:
        named = "" if motion == SequenceMotion.GENERAL else f"{motion}: "
        reason = (f"{named}critical motion sequence, {why}, so the views do not determine f "
                  f"({what})")
        return ViewsCalibration(Status.DEGENERATE, None, None, None,
                                diagnostics=Diagnostics(message=reason, scores=scores),
                                **common)
    K = intrinsics(f, pp)
    reason = (f"f = {f:.1f} +- {std:.1f} px from all the views ({what}; started from "
              f"{best.source} f0 = {best.f0:.0f} px)")
    return ViewsCalibration(Status.OK, K, f, std, diagnostics=Diagnostics(message=reason,
                                                                         scores=scores),
                            **common)
