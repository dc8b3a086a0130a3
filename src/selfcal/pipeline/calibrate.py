"""Photos or video of one camera -> its intrinsics K, with a diagnosis: :func:`calibrate_images`.

Stages (each a small function of this module or of :mod:`selfcal.pipeline`):

1. :func:`resolve_inputs` - the bundled example, image files or a video's key frames;
2. :func:`~selfcal.pipeline.features.detect_features` and
   :func:`~selfcal.pipeline.features.match_features` on every selected pair
   (:func:`select_pairs`);
3. :func:`~selfcal.pipeline.pairs.analyze_pair` - the pair's
   :class:`~selfcal.twoview.TwoViewGeometry` (robust F once, robust H once, the
   configuration once), then the closed-form focal length with its degeneracy scores and std;
4. :func:`~selfcal.pipeline.fusion.fuse_estimates` - weighted, robust fusion over pairs;
5. :func:`refine_focal` - bundle adjustment over the multi-view :class:`~selfcal.tracks.Tracks`
   (:func:`selfcal.refinement.refine_calibration`), initialized with the pairs' poses, and
   the principal point when the views determine it.

Every choice is a field of :class:`CalibrationOptions`.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..degeneracy import count_kruppa_constraints
from ..errors import InputError
from ..geometry import image_center, intrinsics
from ..multiview import MultiViewOptions, calibrate_views, sweep_focal_lengths
from ..refinement import CAMERA_MODELS, focal_profile, refine_calibration, select_camera_model
from ..results import Calibration, Diagnostics, Status
from ..rotation import calibrate_rotating
from ..threads import limit_threads
from ..tracks import Tracks, build_tracks
from ..twoview import Configuration, TwoViewOptions
from ..validation import as_count, as_flag, as_positive, as_rng, as_vector, choice
from ._progress import progress_bar
from .features import DEFAULT_MAX_SIDE, Features, detect_features, match_features
from .fusion import fuse_estimates
from .inputs import DEFAULT_MAX_FRAMES, View, resolve_inputs
from .pairs import ImagePair, PairRejection, PairReport, analyze_pair, focal_pp_sensitivity
from .result import ImageCalibration, field_of_view

__all__ = ["CalibrationOptions", "calibrate_images", "select_pairs"]

#: A prior focal length outside these multiples of the image's longer side is a mistake
#: (fields of view of about 0.6 to 180 degrees).
PLAUSIBLE_FOCAL_FACTORS = (0.005, 100.0)
#: The principal point is estimated from at least this many views: with fewer, no view can
#: be left out to check it (see ``_estimate_principal_point``).
MIN_VIEWS_PRINCIPAL_POINT = 4

@dataclass(frozen=True)
class CalibrationOptions:
    """Every choice of :func:`calibrate_images`, each with one documented default.

    Attributes
    ----------
    shared_focal : bool
        One focal length for all images (default). False: one per image (zoom); the
        two-focal closed form per pair and a per-image refinement.
    principal_point : "center", "auto" or (x, y)
        ``"center"``: assumed at the image centre ``((w - 1) / 2, (h - 1) / 2)``;
        ``(x, y)``: assumed there; ``"auto"``: estimated by the bundle adjustment when the
        views determine it (std below ``max_principal_point_std``), else the centre, and the
        result says which.
    prior_focal : float, "exif" or None
        A prior focal length in px, or ``"exif"`` to derive it from the EXIF focal length and
        sensor size. It enters the fusion as one more estimate with ``prior_relative_std``
        and is reported beside the estimate; it never replaces a failed estimate.
    max_frames : int
        At most this many key frames from a video.
    max_side : int or None
        Images are downscaled for feature detection so that the longer side is at most this
        (coordinates are mapped back to full resolution).
    refine : bool
        Run the bundle adjustment (else stop after the fusion).
    two_view : TwoViewOptions
        Thresholds of each pair's geometry (its ``threshold`` is in px at the resolution of
        the features: it is scaled up with the downscaling).
    all_pairs_up_to : int
        Up to this many images every pair is matched, so that unordered photos of a ring or
        a walk-around find the views that overlap. Beyond it (and always for a video's
        frames) the images are taken as ordered: pairs at most ``pair_window`` apart, the
        pairs that close the loop, and a few long-range ones (:func:`select_pairs`).
    pair_window : int
    prior_relative_std : float
        Relative std of a focal prior when it enters the fusion.
    assumed_principal_point_std : float
        Std of an *assumed* principal point as a fraction of the longer image side: the
        sensitivity of f to it is added to the reported std (real principal points sit
        within a few percent of the image centre).
    max_tracks : int
        At most this many tracks (the longest first) enter the bundle adjustment ...
    max_tracks_two_views : int
        ... and this many for two views, where the points are eliminated in closed form.
    bundle_max_iterations : int
        Cap on function evaluations of each least-squares solve of the bundle adjustment.
    max_relative_spread : float
        With three or more informative pairs, a robust relative spread of their focal
        lengths (1.4826 MAD / median) above this means the pinhole model does not explain
        the images (strong lens distortion, a dominant plane, moving objects): K is refused.
    min_informative_fraction : float
        With at least ``min_pairs_for_evidence`` pairs with parallax, at least this fraction
        of them must inform K, else K is refused: near a critical motion (an orbit, a
        turntable) every pair is near-degenerate, and the 1-3 of 135 that pass the per-pair
        gates by chance gave f = -54 % at 4.6 reported sigmas on a 47-view orbit.
    min_pairs_for_evidence : int
    max_principal_point_std : float
        Estimate the principal point only when the refinement pins it to within this
        fraction of the longer image side (one sigma) ...
    min_kruppa_constraints : int
        ... and when the Kruppa equations of the informative pairs give at least this many
        independent constraints on the DIAC (5 = all its degrees of freedom).
    camera_model : {"auto", "SIMPLE_PINHOLE", "SIMPLE_RADIAL", "RADIAL"}
        COLMAP's names. ``"auto"`` keeps the radial distortion terms the views determine
        (:func:`selfcal.refinement.select_camera_model`), from three views on (two views do
        not separate the distortion from f); a name forces that model. Applies to the bundle
        adjustment of a shared focal length with pairs that inform K, and to all the views
        reconstructed together when the pairs' focal lengths disagree (reconstructed with
        RADIAL, then the radial terms the data do not determine are dropped,
        :func:`selfcal.refinement.reduce_camera_model`).
    """

    shared_focal: bool = True
    principal_point: str | tuple[float, float] = "center"
    prior_focal: float | str | None = None
    max_frames: int = DEFAULT_MAX_FRAMES
    max_side: int | None = DEFAULT_MAX_SIDE
    refine: bool = True
    two_view: TwoViewOptions = field(default_factory=TwoViewOptions)
    all_pairs_up_to: int = 20
    pair_window: int = 3
    prior_relative_std: float = 0.2
    assumed_principal_point_std: float = 0.03
    max_tracks: int = 500
    max_tracks_two_views: int = 1000
    bundle_max_iterations: int = 100
    max_relative_spread: float = 0.4
    min_informative_fraction: float = 0.1
    min_pairs_for_evidence: int = 10
    max_principal_point_std: float = 0.01
    min_kruppa_constraints: int = 5
    camera_model: str = "auto"

    def __post_init__(self) -> None:
        for name in ("shared_focal", "refine"):
            as_flag(getattr(self, name), name)
        if not isinstance(self.two_view, TwoViewOptions):
            raise InputError(f"two_view: expected TwoViewOptions, got "
                             f"{type(self.two_view).__name__}")
        for name in ("max_frames", "all_pairs_up_to", "pair_window", "max_tracks",
                     "max_tracks_two_views", "bundle_max_iterations", "min_kruppa_constraints",
                     "min_pairs_for_evidence"):
            as_count(getattr(self, name), name)
        if self.max_side is not None and as_count(self.max_side, "max_side") < 64:
            raise InputError(f"max_side: expected None or an integer >= 64, got "
                             f"{self.max_side!r}")
        for name in ("prior_relative_std", "assumed_principal_point_std", "max_relative_spread",
                     "max_principal_point_std", "min_informative_fraction"):
            as_positive(getattr(self, name), name)
        _principal_point(self.principal_point, (100, 100))  # validates the option
        choice(self.camera_model, "camera_model", ("auto", *CAMERA_MODELS))
        if self.prior_focal is not None and not (isinstance(self.prior_focal, str)
                                                 and self.prior_focal == "exif"):
            _prior(self.prior_focal, [])


def select_pairs(num_images: int, *, sequential: bool = False, all_pairs_up_to: int = 20,
                 window: int = 3) -> list[tuple[int, int]]:
    """Image pairs to match.

    All of them up to ``all_pairs_up_to`` images (not for a video's frames). Beyond, the view
    graph of an ordered capture: the pairs at most ``window`` apart in index order, the pairs
    that close the loop (the last ``window`` views with the first ones: a ring, a turntable,
    a walk around a building end where they began), and long-range pairs every
    :data:`LONG_RANGE_PARTNERS`-th of the sequence apart, which tie distant parts together
    when the path crosses itself; about ``(window + 1 + LONG_RANGE_PARTNERS) n`` pairs.
    """
    n = num_images
    if n < 2:
        return []
    if n <= all_pairs_up_to and not sequential:
        return [(i, j) for i in range(n) for j in range(i + 1, n)]
    pairs = {(i, j) for i in range(n) for j in range(i + 1, min(n, i + 1 + window))}
    # loop closure: index distance counted around the ring
    pairs |= {(j, i) if j < i else (i, j) for i in range(n) for d in range(1, window + 1)
              for j in [(i + d) % n] if i != j}
    stride = max(window + 1, n // LONG_RANGE_PARTNERS)
    pairs |= {(i, i + d) for i in range(n) for d in range(stride, n, stride) if i + d < n}
    return sorted(pairs)


#: Each view of a long ordered capture is also matched with about this many distant ones.
LONG_RANGE_PARTNERS = 6


def _principal_point(principal_point: Any, size: tuple[int, int]) -> tuple[tuple[float, float],
                                                                            bool]:
    """(pp, estimate?) from the ``principal_point`` option."""
    w, h = size
    centre = image_center(size)
    if isinstance(principal_point, str):
        if principal_point in ("center", "centre"):
            return centre, False
        if principal_point == "auto":
            return centre, True
        raise InputError(f"principal_point: expected 'center', 'auto' or (x, y), got "
                         f"{principal_point!r}")
    try:
        x, y = (float(v) for v in as_vector(principal_point, "principal_point", 2))
    except InputError:
        raise InputError(f"principal_point: expected 'center', 'auto' or (x, y), got "
                         f"{principal_point!r}") from None
    return (x, y), False


def _prior(prior_focal: Any, views: list[View]) -> tuple[float | None, str, str]:
    """(prior focal px or None, source, note)."""
    if prior_focal is None:
        return None, "", ""
    if isinstance(prior_focal, str):
        if prior_focal != "exif":
            raise InputError(f"prior_focal: expected a number, 'exif' or None, got "
                             f"{prior_focal!r}")
        fs = [v.exif.focal_px for v in views if v.exif is not None and v.exif.focal_px]
        if not fs:
            return None, "", "no EXIF focal length was found, so no prior was used"
        return float(np.median(fs)), "exif", ""
    try:
        f = float(prior_focal)
    except (TypeError, ValueError):
        raise InputError(f"prior_focal: expected a number, 'exif' or None, got "
                         f"{prior_focal!r}") from None
    if not np.isfinite(f) or f <= 0:
        raise InputError(f"prior_focal: expected a positive focal length in px, got {f!r}")
    if views:
        side = max(views[0].size)
        lo, hi = PLAUSIBLE_FOCAL_FACTORS
        if not lo * side <= f <= hi * side:
            raise InputError(f"prior_focal: expected a focal length within {lo:g} to {hi:g} "
                             f"times the image's longer side ({side} px), got {f!r}")
    return f, "user", ""


def _threshold(features: list[Features], base: float) -> float:
    """F inlier threshold (px at full resolution): ``base`` px at the resolution the features
    were detected at."""
    return float(base * max(1.0, 1.0 / min(f.scale for f in features)))


def _pp_sensitivity(pairs: list[ImagePair], pp: tuple[float, float], delta: float,
                    shared_focal: bool) -> float:
    """Median over the used pairs with parallax of how far f moves when the assumed principal
    point moves by ``delta`` px (:func:`~selfcal.pipeline.pairs.focal_pp_sensitivity`)."""
    out = []
    for p in pairs:
        if p.used and p.geometry.has_parallax:
            v = focal_pp_sensitivity(p, pp, delta, shared_focal=shared_focal)
            if v is not None and np.isfinite(v):
                out.append(v)
    return float(np.median(out)) if out else 0.0


def _tracks(features: list[Features], pairs: list[ImagePair], *, used_only: bool = True
            ) -> Tracks:
    """Tracks of the pairs' model inliers (F-inliers; H-inliers of a pure rotation), of the
    used pairs only unless ``used_only`` is false."""
    pm = []
    for p in pairs:
        mask = p.geometry.model_inliers()
        if (used_only and not p.used) or p.index1 is None or p.index2 is None or mask is None:
            continue
        pm.append((p.i, p.j, p.index1[mask], p.index2[mask]))
    return build_tracks([f.points for f in features], pm)


def _max_tracks(tracks: Tracks, options: CalibrationOptions) -> int:
    two = int(np.count_nonzero(tracks.views_seen())) == 2
    return options.max_tracks_two_views if two else options.max_tracks


def _pair_poses(pairs: list[ImagePair], K0s: np.ndarray, kept: np.ndarray
                ) -> dict[tuple[int, int], tuple[np.ndarray, np.ndarray]]:
    """Relative poses of the used pairs at the initial intrinsics, in the refinement's view
    ids (``kept`` maps them to the images)."""
    new_id = {int(v): k for k, v in enumerate(kept)}
    out = {}
    for p in pairs:
        if not p.used or p.i not in new_id or p.j not in new_id:
            continue
        g = p.geometry.with_pose(K0s[p.i], K0s[p.j])
        if g.R is not None and g.t is not None:
            out[(new_id[p.i], new_id[p.j])] = (g.R, g.t)
    return out


def _bundle_tracks(tracks: Tracks, options: CalibrationOptions) -> tuple[Tracks, np.ndarray]:
    """The tracks a bundle adjustment of :func:`refine_focal` uses (the longest
    ``max_tracks``, the views without observations removed) and the image id of each view."""
    sel = tracks.select_points(np.arange(len(tracks)) < _max_tracks(tracks, options))
    return sel.compact_views()


def refine_focal(tracks: Tracks, K0s: np.ndarray, options: CalibrationOptions, *,
                 model: str = "f", motion: str = "general",
                 pairs: list[ImagePair] | None = None) -> tuple[Calibration | None, list[int]]:
    """Bundle adjustment of the intrinsics over multi-view tracks.

    The longest ``options.max_tracks`` tracks enter (``max_tracks_two_views`` for two views);
    views without observations are left out. ``K0s`` holds one initial K per image; the
    poses of ``pairs`` (their :meth:`~selfcal.twoview.TwoViewGeometry.with_pose` at ``K0s``)
    initialize the chained poses.

    Returns ``(calibration, views)``: the :class:`~selfcal.results.Calibration` of
    :func:`selfcal.refinement.refine_calibration` (``model`` "f", "f1f2" or "f+pp") and the
    image ids of the views it covers, or ``(None, [])`` when there are too few tracks.
    """
    sel, kept = _bundle_tracks(tracks, options)
    if len(kept) < 2 or len(tracks) < 8:
        return None, []
    poses = _pair_poses(pairs, K0s, kept) if pairs else None
    try:
        cal = refine_calibration(sel, K0s[kept], model=model, motion=motion, pair_poses=poses,
                                 max_iterations=options.bundle_max_iterations)
    except InputError:
        return None, []
    return cal, [int(v) for v in kept]


def _fail(status: Status, reason: str, common: dict[str, Any]) -> ImageCalibration:
    return ImageCalibration(status=status, K=None, f=None, f_std=None, reason=reason,
                            diagnostics=Diagnostics(message=reason,
                                                    scores=common.pop("scores", {})),
                            **common)


def _failure_reason(reports: list[PairReport]) -> tuple[Status, str]:
    """Status and reason when no pair informs K, naming the configuration."""
    n = len(reports)
    if not n:
        return Status.DEGENERATE, "no image pairs to analyse"
    groups: dict[PairRejection, list[PairReport]] = {}
    for r in reports:
        groups.setdefault(r.rejection or PairRejection.OTHER, []).append(r)

    def example(cat: PairRejection) -> str:
        r = groups[cat][0]
        return f"pair ({r.i}, {r.j}): {r.rejected}"

    unmatched = (PairRejection.TOO_FEW_MATCHES, PairRejection.NO_MODEL)
    only = next(iter(groups)) if len(groups) == 1 else None
    if only == PairRejection.PURE_TRANSLATION:
        return Status.DEGENERATE, (f"pure translation: every pair's F is degenerate for "
                                   f"calibration ({example(only)})")
    if only == PairRejection.PLANAR_SCENE:
        return Status.PLANAR_SCENE, (f"planar scene: a homography explains every pair, so "
                                     f"F-based calibration is impossible ({example(only)})")
    if only == PairRejection.TOO_LITTLE_MOTION:
        return Status.DEGENERATE, f"too little motion between the images ({example(only)})"
    if only in unmatched:
        return Status.TOO_FEW_INLIERS, f"no pair of images could be matched ({example(only)})"
    informative = {k: v for k, v in groups.items() if k not in unmatched}
    main = max(informative, key=lambda k: len(informative[k])) if informative else \
        next(iter(groups))
    counts = ", ".join(f"{len(v)} {k}" for k, v in sorted(groups.items(),
                                                           key=lambda kv: -len(kv[1])))
    status = Status.PLANAR_SCENE if main == PairRejection.PLANAR_SCENE else Status.DEGENERATE
    return status, (f"{main}: no pair informs K ({counts} of {n} pairs); e.g. "
                    f"{example(main)}")


def calibrate_images(paths: str | Path | Sequence[str | Path | np.ndarray] | None = None,
                     options: CalibrationOptions | None = None, *,
                     progress: bool | None = None,
                     rng: np.random.Generator | int | None = 0) -> ImageCalibration:
    """Intrinsics of one camera from its photos (or one video), with a diagnosis.

    Detects SIFT features (RootSIFT) and matches every pair (ratio test and mutual check),
    estimates each pair's two-view geometry once (robust F, robust H and the configuration:
    a planar scene is refused, a purely rotating camera goes to the rotation method),
    computes the closed-form focal length of every pair with parallax with its degeneracy
    scores and a bootstrap std, fuses the pairs robustly with inverse-variance weights, and
    refines the result by bundle adjustment over all views (tracks across views), started
    from the pairs' poses.

    Parameters
    ----------
    paths : sequence of image paths (or arrays), one video path, or None
        None runs on the bundled example (three Merton College I photos,
        :func:`selfcal.datasets.example_images`).
    options : CalibrationOptions, optional
        Every choice (shared or varying focal length, principal point, prior, downscaling,
        thresholds) with its documented default.
    progress : bool or None
        Progress bar on stderr; None: only when stderr is a terminal.
    rng : Generator, int or None
        Seeds the robust estimators and the bootstrap (fixed by default: reproducible).

    Returns
    -------
    ImageCalibration
        Truthy on success. ``status`` is ``DEGENERATE`` (with ``reason`` naming the
        configuration, e.g. "pure translation: ...") when no pair informs K,
        ``PLANAR_SCENE`` when every pair sees a plane, ``TOO_FEW_INLIERS`` when no pair
        could be matched.

    Raises
    ------
    InputError
        Fewer than two images, an unreadable file, images of different sizes, bad options.

    Notes
    -----
    The reported ``f_std`` is the larger of the refinement's standard deviation and the
    fused per-pair one, combined in quadrature with the sensitivity of f to the principal
    point when that is *assumed* at the image centre (``assumed_principal_point_std`` of the
    longer side, one sigma): a first-order covariance alone ignores that model error, which
    dominates near degenerate configurations. A principal point given as ``(x, y)`` is taken
    as known.

    Pairs are fused only if they agree: with three or more informative pairs whose focal
    lengths spread by more than ``max_relative_spread`` (robustly), K is refused (status
    DEGENERATE, "inconsistent pairs"), the typical sign of strong lens distortion, a
    dominant plane or moving objects.

    The numerics run single-threaded (:func:`selfcal.threads.limit_threads`): on these small
    matrices a BLAS thread pool only oversubscribes the cores.

    Examples
    --------
    >>> import selfcal
    >>> result = selfcal.calibrate_images()              # the bundled example  # doctest: +SKIP
    >>> bool(result), round(result.f)                                     # doctest: +SKIP
    (True, 542)
    >>> opts = selfcal.CalibrationOptions(prior_focal=550.0)
    >>> opts.shared_focal, opts.two_view.homography_ratio
    (True, 0.8)
    """
    opts = CalibrationOptions() if options is None else options
    if not isinstance(opts, CalibrationOptions):
        raise InputError(f"options: expected CalibrationOptions, got {type(opts).__name__}")
    with limit_threads(1):
        return _calibrate(paths, opts, progress, as_rng(rng))


def _calibrate(paths: Any, opts: CalibrationOptions, progress: bool | None,
               gen: np.random.Generator) -> ImageCalibration:
    t_start = time.perf_counter()
    timings: dict[str, float] = {}
    shared = bool(opts.shared_focal)
    views, source_note = resolve_inputs(paths, max_frames=opts.max_frames, progress=progress)
    size = views[0].size
    pp, estimate_pp = _principal_point(opts.principal_point, size)
    prior, prior_source, prior_note = _prior(opts.prior_focal, views)
    timings["read"] = time.perf_counter() - t_start
    t = time.perf_counter()
    bar = progress_bar(total=len(views), desc="features", unit="image", enabled=progress)
    features = []
    for v in views:
        features.append(detect_features(v.gray, max_side=opts.max_side))
        bar.update(1)
    bar.close()
    timings["features"] = time.perf_counter() - t
    sequential = any("#frame" in v.name for v in views)
    pair_ids = select_pairs(len(views), sequential=sequential,
                            all_pairs_up_to=opts.all_pairs_up_to, window=opts.pair_window)
    threshold = _threshold(features, opts.two_view.threshold)
    two_view = dataclasses.replace(opts.two_view, threshold=threshold)
    pairs: list[ImagePair] = []
    t = time.perf_counter()
    t_match = 0.0
    bar = progress_bar(total=len(pair_ids), desc="pairs", unit="pair", enabled=progress)
    for i, j in pair_ids:
        tm = time.perf_counter()
        m = match_features(features[i], features[j])
        t_match += time.perf_counter() - tm
        pairs.append(analyze_pair(i, j, m.x1, m.x2, image_size=size, principal_point=pp,
                                  shared_focal=shared, options=two_view, index1=m.index1,
                                  index2=m.index2, rng=gen))
        bar.update(1)
    bar.close()
    timings["matching"] = t_match
    timings["pairs"] = time.perf_counter() - t - t_match
    reports = [p.report for p in pairs]
    exif = tuple(v.exif.as_dict() for v in views if v.exif is not None)
    notes = [n for n in (source_note and f"input: {source_note}", prior_note) if n]
    common: dict[str, Any] = dict(
        principal_point=pp, pairs=tuple(reports), images=tuple(v.name for v in views),
        image_size=size, exif=exif, prior_focal=prior, prior_focal_source=prior_source,
        timings=timings, scores={"notes": notes, "threshold": threshold})
    general = [p for p in pairs if p.used and p.geometry.has_parallax]
    with_parallax = [p for p in pairs if p.geometry.has_parallax]
    common["scores"]["informative_fraction"] = (len(general) / len(with_parallax)
                                                if with_parallax else 0.0)
    rotation = [p for p in pairs
                if p.used and p.geometry.configuration == Configuration.PURE_ROTATION]
    rotating_camera = not general and bool(rotation)
    if shared and len(views) >= 3 and not rotating_camera and (
            not general or not _enough_evidence(len(general), len(with_parallax), opts)):
        # no pair can tell (a ring, a turntable, forward motion), or too few to trust: the
        # views together may
        multi = _calibrate_multiview(pairs, features, pp, prior, opts, common, t_start)
        if multi is not None:
            return multi
    if general and not _enough_evidence(len(general), len(with_parallax), opts):
        timings["total"] = time.perf_counter() - t_start
        reason = (f"too little evidence: only {len(general)} of the {len(with_parallax)} pairs "
                  f"with parallax inform K (< {100 * opts.min_informative_fraction:.0f} %); "
                  "that few pairs pass the per-pair gates by chance near a critical motion "
                  "(an orbit, a turntable), so no K is reported")
        return _fail(Status.DEGENERATE, reason, common)
    if rotating_camera:
        return _calibrate_rotation(rotation, pairs, features, pp, estimate_pp, opts, common,
                                   t_start)
    if not general:
        status, reason = _failure_reason(reports)
        if prior is not None:
            reason += f"; the {prior_source} prior ({prior:.0f} px) is not used as a substitute"
        timings["total"] = time.perf_counter() - t_start
        return _fail(status, reason, common)
    out = _calibrate_general(general, pairs, features, views, pp, estimate_pp, prior, opts,
                             common, t_start)
    spread = out.diagnostics.scores.get("relative_spread", 0.0)
    if (not out and shared and len(views) >= 3 and opts.camera_model != "SIMPLE_PINHOLE"
            and spread > opts.max_relative_spread):
        # the pairs' focal lengths disagree: the pinhole model does not explain the images,
        # most often because of a strong lens distortion, which all the views together with
        # radial terms may determine
        common["scores"] = out.diagnostics.scores
        rescue = _calibrate_multiview(pairs, features, pp, prior, opts, common, t_start,
                                      camera_model=opts.camera_model)
        if rescue is not None and rescue:
            return rescue
        why = "nothing to reconstruct" if rescue is None else rescue.reason
        model = "radial (auto)" if opts.camera_model == "auto" else opts.camera_model
        reason = f"{out.reason}; all the views with a {model} camera did not determine K " \
                 f"either ({why})"
        return dataclasses.replace(out, reason=reason, diagnostics=dataclasses.replace(
            out.diagnostics, message=reason))
    return out


def _general_pairs(pairs: list[ImagePair]) -> list[ImagePair]:
    """The matched pairs whose geometry is a general F (parallax, no plane): what a
    multi-view reconstruction is built from, whether or not the pair informs K alone."""
    return [p for p in pairs if p.geometry.configuration == Configuration.GENERAL
            and p.geometry.F is not None]


def _calibrate_multiview(pairs: list[ImagePair], features: list[Features],
                         pp: tuple[float, float], prior: float | None,
                         opts: CalibrationOptions, common: dict[str, Any], t_start: float,
                         camera_model: str = "SIMPLE_PINHOLE") -> ImageCalibration | None:
    """K from all the views (:func:`selfcal.multiview.calibrate_views`) when the pairs alone
    cannot tell; None when there is nothing to reconstruct from (the pairs' own reasons are
    then reported). With a radial ``camera_model`` or ``"auto"`` (the pairs' focal lengths
    disagreed, the sign of a lens distortion; ``"auto"`` keeps the radial terms the views
    determine) the sensitivity to an assumed principal point comes from re-adjusting the
    reconstruction, since the pairs' distorted F cannot tell it."""
    timings = common["timings"]
    scores = common["scores"]
    size = common["image_size"]
    usable = _general_pairs(pairs)
    if len(usable) < 2:
        return None
    tracks = _tracks(features, usable, used_only=False)
    if tracks.num_points < 20:
        return None
    sweep = sweep_focal_lengths(size)
    lo, hi = min(sweep) / 1.5, max(sweep) * 1.5
    # only the pairs that inform K alone: the others' closed forms are noise near a critical
    # configuration, and a start from them costs a registration round
    pair_f = [r.f for r in (p.report for p in usable)
              if r.used and r.f is not None and np.isfinite(r.f) and lo <= r.f <= hi]
    hyps = [float(np.median(pair_f))] if pair_f else []

    def poses_at(K: np.ndarray) -> dict[tuple[int, int], tuple[np.ndarray, np.ndarray]]:
        out = {}
        for p in usable:
            g = p.geometry.with_pose(K, K)
            if g.R is not None and g.t is not None:
                out[(p.i, p.j)] = (g.R, g.t)
        return out

    t = time.perf_counter()
    radial = camera_model != "SIMPLE_PINHOLE"
    centre = pp == image_center(size)
    res = calibrate_views(tracks, size, principal_point=pp, focal_hypotheses=hyps,
                          prior_focal=prior, pair_poses_at=poses_at,
                          principal_point_std=(opts.assumed_principal_point_std * max(size)
                                               if radial and centre else None),
                          options=MultiViewOptions(
                              bundle_max_iterations=opts.bundle_max_iterations,
                              camera_model=camera_model),
                          rng=0)
    timings["multiview"] = time.perf_counter() - t
    timings["total"] = time.perf_counter() - t_start
    scores["multiview"] = {"status": str(res.status), "message": res.reason,
                           "hypotheses": list(res.hypotheses),
                           "registered": list(res.registered),
                           "unregistered": {str(k): v for k, v in res.unregistered.items()},
                           "motion": None if res.motion is None else str(res.motion)}
    profile = None if res.profile is None else tuple(
        (float(a), float(b)) for a, b in res.profile.as_list())
    if res.status == Status.TOO_FEW_INLIERS:
        return None
    if not res:
        out = _fail(Status.DEGENERATE, res.reason, common)
        return dataclasses.replace(out, focal_profile=profile)
    assert res.f is not None and res.f_std is not None
    # an assumed image-centre principal point is a model error the covariance ignores (with
    # a radial model, calibrate_views has added it)
    sens = 0.0
    if centre and not radial:
        sens = _pp_sensitivity(pairs, pp, opts.assumed_principal_point_std * max(size), True)
    std = float(np.hypot(res.f_std, sens))
    scores["principal_point_sensitivity"] = (
        res.diagnostics.scores.get("principal_point_sensitivity", 0.0) if radial else sens)
    method = "multi-view bundle adjustment (focal hypotheses, profile likelihood)"
    if radial:
        method += f" ({res.camera_model} camera)"
        if "camera_model_selection" in res.diagnostics.scores:
            scores["camera_model_selection"] = res.diagnostics.scores["camera_model_selection"]
    reason = res.reason
    if sens > 0:
        reason += (f"; +- {std:.1f} px with the sensitivity to the principal point assumed at "
                   "the image centre")
    if res.unregistered:
        reason += f"; {len(res.unregistered)} view(s) not registered"
    sc = common.pop("scores")
    return ImageCalibration(status=Status.OK, K=res.K, f=res.f, f_std=std, reason=reason,
                            method=method, field_of_view_deg=field_of_view(res.f, size),
                            num_tracks=res.num_tracks, rms_error=res.rms_error,
                            focal_profile=profile, camera_model=res.camera_model,
                            distortion=res.distortion, distortion_std=res.distortion_std,
                            diagnostics=Diagnostics(message=reason, scores=sc), **common)


def _enough_evidence(num_informative: int, num_with_parallax: int,
                     opts: CalibrationOptions) -> bool:
    """Whether the informative pairs are more than the few that pass the per-pair gates by
    chance: with at least ``min_pairs_for_evidence`` pairs with parallax, at least
    ``min_informative_fraction`` of them must inform K."""
    if num_with_parallax < opts.min_pairs_for_evidence:
        return True
    return num_informative >= opts.min_informative_fraction * num_with_parallax


def _fuse(general: list[PairReport], num_views: int, shared_focal: bool, prior: float | None,
          opts: CalibrationOptions, scores: dict[str, Any]
          ) -> tuple[np.ndarray, np.ndarray, str | None]:
    """Per-view fused focal lengths and stds (all equal when shared), and a refusal reason
    when the pairs disagree (``max_relative_spread``)."""
    def with_prior(vals: list[float], stds: list[float]) -> tuple[np.ndarray, np.ndarray]:
        if prior is not None:
            vals = [*vals, prior]
            stds = [*stds, opts.prior_relative_std * prior]
        return np.array(vals, dtype=np.float64), np.array(stds, dtype=np.float64)

    refusal = None
    if shared_focal:
        raw = np.array([r.f for r in general], dtype=np.float64)
        fused = fuse_estimates(*with_prior([r.f for r in general], [r.f_std for r in general]))
        f_views = np.full(num_views, fused.value)
        std_views = np.full(num_views, fused.std)
        scores.update(fused_focal=fused.value, fused_std=fused.std,
                      fusion_inliers=fused.inliers.tolist(), chi2_per_dof=fused.chi2_per_dof)
        if len(raw) >= 3:
            med = float(np.median(raw))
            spread = 1.4826 * float(np.median(np.abs(raw - med))) / med
            scores["relative_spread"] = spread
            if spread > opts.max_relative_spread:
                refusal = (f"inconsistent pairs: the focal lengths of the {len(raw)} "
                           f"informative pairs range from {raw.min():.0f} to {raw.max():.0f} "
                           f"px (robust spread {100 * spread:.0f} % > "
                           f"{100 * opts.max_relative_spread:.0f} %): the pinhole model does "
                           "not explain these images (strong lens distortion, a dominant "
                           "plane or moving objects), so no K is reported")
        return f_views, std_views, refusal
    f_views = np.full(num_views, np.nan)
    std_views = np.full(num_views, np.inf)
    for v in range(num_views):
        vals, stds = [], []
        for r in general:
            if r.i == v and r.f1 is not None:
                vals.append(r.f1)
                stds.append(r.f1_std)
            elif r.j == v and r.f2 is not None:
                vals.append(r.f2)
                stds.append(r.f2_std)
        if vals:
            fz = fuse_estimates(*with_prior(vals, stds))
            f_views[v], std_views[v] = fz.value, fz.std
    scores.update(fused_focals=f_views.tolist(), fused_stds=std_views.tolist())
    return f_views, std_views, refusal


def _calibrate_general(general: list[ImagePair], pairs: list[ImagePair],
                       features: list[Features], views: list[View], pp: tuple[float, float],
                       estimate_pp: bool, prior: float | None, opts: CalibrationOptions,
                       common: dict[str, Any], t_start: float) -> ImageCalibration:
    """Fusion, bundle adjustment and the principal point for the pairs with parallax."""
    timings = common["timings"]
    scores = common["scores"]
    size = common["image_size"]
    shared = bool(opts.shared_focal)
    num_views = len(views)
    reports = [p.report for p in pairs]
    general_reports = [p.report for p in general]
    t = time.perf_counter()
    f_views, std_views, refusal = _fuse(general_reports, num_views, shared, prior, opts,
                                        scores)
    timings["fusion"] = time.perf_counter() - t
    if refusal is not None:
        timings["total"] = time.perf_counter() - t_start
        return _fail(Status.DEGENERATE, refusal, common)
    fused_std = std_views.copy()
    t = time.perf_counter()
    sens = 0.0
    # an assumed image-centre principal point is a model error the covariance ignores; a
    # principal point the caller states (x, y) is taken as known
    if pp == image_center(size):
        sens = _pp_sensitivity(pairs, pp, opts.assumed_principal_point_std * max(size), shared)
    scores["principal_point_sensitivity"] = sens
    timings["uncertainty"] = time.perf_counter() - t
    # ---------------------------------------------------------------- refinement
    t = time.perf_counter()
    methods = sorted({r.method.split(" (")[0] for r in general_reports})
    method_all = " / ".join(methods) + (" + fusion" if len(general) > 1 else "")
    refined, pp_estimated, pp_std, num_tracks, rms = False, False, None, 0, None
    focal_profile_list: tuple[tuple[float, float], ...] | None = None
    camera_model = "SIMPLE_PINHOLE"
    distortion: tuple[float, ...] = ()
    distortion_std: tuple[float, ...] = ()
    only_ml_pair = num_views == 2 and all(r.rescued for r in general_reports)
    if opts.refine and not only_ml_pair:
        tracks = _tracks(features, pairs)
        scores["num_tracks"] = len(tracks)
        scores["track_lengths"] = (np.bincount(tracks.lengths, minlength=num_views + 1)[2:]
                                   .tolist() if len(tracks) else [])
        f0 = float(np.nanmedian(f_views))
        K0s = np.array([intrinsics(f if np.isfinite(f) else f0, pp) for f in f_views])
        model = "f" if shared else "f1f2"
        cal, covered = refine_focal(tracks, K0s, opts, model=model, pairs=pairs)
        scores["refinement"] = _refinement_notes(cal)
        ref = _refined(cal)
        if ref is not None and shared and cal and len(covered) >= 3:
            # the profile likelihood of f over the same tracks: one valley, or no K
            profile = focal_profile(_bundle_tracks(tracks, opts)[0], cal)
            focal_profile_list = tuple((float(a), float(b)) for a, b in profile.as_list())
            scores.update(profile_std=profile.f_std, profile_interval=profile.interval)
            if profile.flat or profile.second_minimum:
                timings["total"] = time.perf_counter() - t_start
                why = "flat" if profile.flat else "has a second valley as deep as the first"
                reason = (f"critical motion sequence: the profile likelihood of f over all "
                          f"the views {why}, so the views do not determine f (the pairs "
                          f"gave {f_views[0]:.0f} px)")
                out = _fail(Status.DEGENERATE, reason, common)
                return dataclasses.replace(out, focal_profile=focal_profile_list)
        if ref is not None:
            refined = True
            num_tracks = min(len(tracks), _max_tracks(tracks, opts))
            rms = ref.rms
            sd = ref.std
            if ref.note:
                scores["notes"].append(ref.note)
            # two views do not separate the distortion from f and the motion (the forced
            # models still apply)
            if shared and cal and opts.camera_model != "SIMPLE_PINHOLE" and (
                    len(covered) >= 3 or opts.camera_model != "auto"):
                camera_model, chosen, model_notes = select_camera_model(
                    _bundle_tracks(tracks, opts)[0], cal, opts.camera_model,
                    max_iterations=opts.bundle_max_iterations)
                scores["camera_model_selection"] = model_notes
                if chosen is not cal:
                    ref = _refined(chosen)
                    assert ref is not None
                    rms, sd = ref.rms, ref.std
                    distortion, distortion_std = chosen.distortion, chosen.distortion_std
            if shared:
                fr, sr = float(ref.K[0, 0]), float(sd.get("f", np.nan))
                scores.update(refined_focal=fr, refined_std=sr)
                f_views[:] = fr
                std_views[:] = max(sr, fused_std[0]) if np.isfinite(sr) else fused_std[0]
            else:
                for k, v in enumerate(covered):
                    f_views[v] = float(ref.Ks[k][0, 0])
                    sv = float(sd.get(f"f{k + 1}", np.nan))
                    if np.isfinite(sv):
                        std_views[v] = max(sv, fused_std[v]) if np.isfinite(fused_std[v]) \
                            else sv
                scores["refined_focals"] = f_views.tolist()
            method_all += " + bundle adjustment"
            if estimate_pp and shared:
                Fs = [p.geometry.F for p in general if p.geometry.F is not None]
                pp_res = _estimate_principal_point(tracks, float(f_views[0]), pp, size, Fs,
                                                   opts, pairs)
                scores["kruppa_constraints"] = pp_res.get("kruppa_constraints")
                scores["principal_point_estimation"] = pp_res["note"]
                if pp_res["ok"]:
                    pp, pp_std, pp_estimated = pp_res["pp"], pp_res["std"], True
                    # that f comes from a pinhole fit with the principal point free
                    camera_model, distortion, distortion_std = "SIMPLE_PINHOLE", (), ()
                    f_views[:] = pp_res["f"]
                    f_std = pp_res["f_std"]
                    std_views[:] = max(f_std, fused_std[0]) if np.isfinite(f_std) else \
                        fused_std[0]
                    method_all += " (principal point estimated)"
            if camera_model != "SIMPLE_PINHOLE":
                method_all += f" ({camera_model} camera)"
    timings["refinement"] = time.perf_counter() - t
    if not pp_estimated:
        std_views = np.sqrt(std_views**2 + sens**2)
    f_ref = float(f_views[0])
    if not np.isfinite(f_ref):
        timings["total"] = time.perf_counter() - t_start
        return _fail(Status.DEGENERATE, "no informative pair contains image 0, so its focal "
                     "length is not determined (varying focal lengths)", common)
    std_ref = float(std_views[0])
    K = intrinsics(f_ref, pp)
    used = [r for r in reports if r.used]
    dropped = [r for r in reports if not r.used]
    centre = image_center(size)
    if pp_estimated:
        pp_text = "principal point estimated"
    elif estimate_pp:
        pp_text = ("principal point not determined by the views, kept at the image centre "
                   f"({scores.get('principal_point_estimation', 'not attempted')})")
    elif pp == centre:
        pp_text = "principal point assumed at the image centre"
    else:
        pp_text = "principal point assumed at the given position"
    reason = (f"f = {f_ref:.1f} +- {std_ref:.1f} px from {len(used)} of {len(reports)} "
              f"pair(s) ({method_all}); {pp_text}")
    if refined:
        reason += f"; {num_tracks} tracks, reprojection RMS {rms:.2f} px"
        if scores.get("refinement", {}).get("evaluation_limit"):
            reason += " (bundle adjustment stopped at its evaluation limit)"
    elif opts.refine and not only_ml_pair:
        reason += "; the bundle adjustment did not succeed, the fused estimate is reported"
    if dropped:
        reason += f"; {len(dropped)} pair(s) dropped"
    scores["notes"].append(pp_text)
    common["principal_point"] = pp
    timings["total"] = time.perf_counter() - t_start
    extra: dict[str, Any] = {}
    if not shared:
        extra = dict(Ks=tuple(intrinsics(float(f), pp) for f in f_views),
                     f_per_image=tuple(float(f) for f in f_views),
                     f_std_per_image=tuple(float(v) for v in std_views))
    sc = common.pop("scores")
    return ImageCalibration(status=Status.OK, K=K, f=f_ref, f_std=std_ref,
                            reason=reason, method=method_all,
                            principal_point_estimated=pp_estimated,
                            principal_point_std=pp_std,
                            field_of_view_deg=field_of_view(f_ref, size),
                            num_tracks=num_tracks, rms_error=rms,
                            focal_profile=focal_profile_list, camera_model=camera_model,
                            distortion=distortion, distortion_std=distortion_std,
                            diagnostics=Diagnostics(message=reason, scores=sc),
                            **common, **extra)


@dataclass(frozen=True)
class _Refined:
    """What the pipeline takes from a bundle adjustment."""

    Ks: tuple[np.ndarray, ...]
    std: dict[str, float] = field(default_factory=dict)
    rms: float | None = None
    note: str = ""

    @property
    def K(self) -> np.ndarray:
        return self.Ks[0]


def _refined(cal: Calibration | None) -> _Refined | None:
    """The estimate of a bundle adjustment, or None when it has none.

    An OK calibration is used as is. A NOT_CONVERGED one that only hit its evaluation limit
    (positive focal lengths, determined intrinsics) is used too, and the note says so: the
    last iterate of a solver stopped by its evaluation cap on a problem with tight tolerances
    is a refined estimate; a falsy result for any other reason is not.
    """
    if cal is None:
        return None
    sc = cal.diagnostics.scores
    if cal:
        return _Refined(tuple(cal.Ks or (cal.K,)), dict(cal.std or {}), cal.rms_error)
    only_the_cap = (cal.status == Status.NOT_CONVERGED and sc.get("evaluation_limit")
                    and sc.get("determined") and sc.get("focal_positive"))
    if only_the_cap:
        Ks = sc.get("Ks")
        std = sc.get("std") or {}
        rel = sc.get("relative_std") or {}
        if Ks is not None and std and all(np.isfinite(v) and v < 0.25 for v in rel.values()):
            return _Refined(tuple(Ks), {k: float(v) for k, v in std.items()},
                            sc.get("rms_error"),
                            note="the bundle adjustment stopped at its evaluation limit; "
                                 "its last iterate is used")
    return None


def _refinement_notes(cal: Calibration | None) -> dict[str, Any]:
    if cal is None:
        return {"status": "not run", "message": "too few tracks"}
    sc = cal.diagnostics.scores
    return {"status": str(cal.status), "message": cal.diagnostics.message,
            "rms_error": sc.get("rms_error"), "num_inliers": sc.get("num_inliers"),
            "iterations": sc.get("iterations"), "sigma": sc.get("sigma"),
            "evaluation_limit": bool(sc.get("evaluation_limit", False))}


def _estimate_principal_point(tracks: Tracks, f0: float, pp0: tuple[float, float],
                              size: tuple[int, int], Fs: list[np.ndarray],
                              opts: CalibrationOptions, pairs: list[ImagePair]
                              ) -> dict[str, Any]:
    """Refine a shared focal length and principal point; accept the principal point only
    when the views determine it: at least :data:`MIN_VIEWS_PRINCIPAL_POINT` views, the
    informative pairs' Kruppa equations give at least ``min_kruppa_constraints`` independent
    constraints at the current K (:func:`selfcal.degeneracy.count_kruppa_constraints`), and
    its std, the larger of the bundle adjustment's and the leave-one-view-out spread, is
    within ``max_principal_point_std`` of the image size."""
    num_views = tracks.num_views
    if num_views < 3 or len(Fs) < 2:
        return {"ok": False, "note": "two views never determine the principal point "
                "(one Kruppa pair gives 2 constraints for the 3 unknowns f, cx, cy)"}
    if num_views < MIN_VIEWS_PRINCIPAL_POINT:
        return {"ok": False, "note": f"{num_views} views leave none out to check the "
                "principal point against (its covariance alone understates the error: on "
                "Merton College I three views put it 42 sigmas from the truth)"}
    K0 = intrinsics(f0, pp0)
    try:
        count = int(count_kruppa_constraints(np.array(Fs), K0, normalized=False).count)
    except InputError:
        count = None
    if count is not None and count < opts.min_kruppa_constraints:
        return {"ok": False, "note": f"the {len(Fs)} informative pairs give {count} "
                f"independent Kruppa constraints, fewer than {opts.min_kruppa_constraints}: "
                "the principal point is not determined", "kruppa_constraints": count}
    K0s = np.array([K0] * num_views)
    cal, _ = refine_focal(tracks, K0s, opts, model="f+pp", pairs=pairs)
    ref = _refined(cal)
    if ref is None:
        msg = cal.diagnostics.message if cal is not None else "too few tracks"
        return {"ok": False, "note": f"the principal point is not determined: {msg}"}
    # leave one view out: the spread of the principal point over the subsets is the error
    # the covariance does not see (lens distortion, a weak view, the inlier selection)
    subsets = []
    for v in range(num_views):
        sub, _ = refine_focal(tracks.without_view(v), K0s, opts, model="f+pp", pairs=pairs)
        r = _refined(sub)
        if r is None:
            return {"ok": False, "note": f"the principal point is not determined without view "
                    f"{v} (leave-one-view-out check)"}
        subsets.append(r.K[:2, 2])
    jack = np.sqrt((num_views - 1) / num_views *
                   np.sum((np.array(subsets) - np.mean(subsets, axis=0)) ** 2, axis=0))
    sd = ref.std
    scx = max(float(sd.get("cx", np.inf)), float(jack[0]))
    scy = max(float(sd.get("cy", np.inf)), float(jack[1]))
    lim = opts.max_principal_point_std * max(size)
    if not (scx <= lim and scy <= lim):
        note = (f"the principal point is poorly determined (std {scx:.1f}, {scy:.1f} px, the "
                f"larger of the covariance's and the leave-one-view-out spread, > {lim:.1f} "
                "px); kept at the image centre")
        return {"ok": False, "note": note}
    K = ref.K
    return {"ok": True, "pp": (float(K[0, 2]), float(K[1, 2])), "std": (scx, scy),
            "kruppa_constraints": count,
            "f": float(K[0, 0]), "f_std": float(sd.get("f", np.nan)),
            "note": f"principal point estimated with std ({scx:.1f}, {scy:.1f}) px (the larger "
                    "of the covariance's and the leave-one-view-out spread)"}


def _calibrate_rotation(rotation: list[ImagePair], pairs: list[ImagePair],
                        features: list[Features], pp: tuple[float, float], estimate_pp: bool,
                        opts: CalibrationOptions, common: dict[str, Any], t_start: float
                        ) -> ImageCalibration:
    """A purely rotating camera: focal length from the homographies (Hartley), refined by a
    rotation-only bundle adjustment over the tracks."""
    timings = common["timings"]
    scores = common["scores"]
    size = common["image_size"]
    reports = [p.report for p in pairs]
    t = time.perf_counter()
    fr = np.array([p.report.f for p in rotation])
    f0 = float(np.median(fr))
    scores["rotation_focals"] = fr.tolist()
    Hs = [p.geometry.H for p in rotation if p.geometry.H is not None]
    method = "rotation (homographies)"
    if len(Hs) >= 2:
        try:
            hc = calibrate_rotating(Hs, image_size=size)
            scores["hartley"] = {"status": str(hc.status), "message": hc.diagnostics.message,
                                 "K": hc.K}
            if hc and estimate_pp:
                pp = (float(hc.K[0, 2]), float(hc.K[1, 2]))
            if hc:
                f0 = float(0.5 * (hc.K[0, 0] + hc.K[1, 1]))
                method = "rotation (Hartley)"
        except InputError as exc:
            scores["hartley"] = {"status": "error", "message": str(exc)}
    std0 = float(1.4826 * np.median(np.abs(fr - np.median(fr)))) if len(fr) >= 3 else \
        float(0.1 * f0)
    std0 = max(std0, 0.005 * f0)
    f_final, std_final, rms, num_tracks = f0, std0, None, 0
    if opts.refine:
        tracks = _tracks(features, pairs)
        K0s = np.array([intrinsics(f0, pp)] * tracks.num_views)
        cal, _ = refine_focal(tracks, K0s, opts, model="f", motion="rotation", pairs=rotation)
        scores["refinement"] = _refinement_notes(cal)
        ref = _refined(cal)
        if ref is not None:
            f_final = float(ref.K[0, 0])
            sd = ref.std.get("f", np.nan)
            std_final = max(float(sd), std0) if np.isfinite(sd) else std0
            rms = ref.rms
            num_tracks = min(len(tracks), _max_tracks(tracks, opts))
            method += " + bundle adjustment"
    timings["refinement"] = time.perf_counter() - t
    timings["total"] = time.perf_counter() - t_start
    K = intrinsics(f_final, pp)
    reason = (f"pure rotation: f = {f_final:.1f} +- {std_final:.1f} px from {len(rotation)} "
              f"of {len(reports)} pairs ({method}); principal point "
              f"{'from the homographies' if estimate_pp else 'assumed'}")
    sc = common.pop("scores")
    return ImageCalibration(status=Status.OK, K=K, f=f_final, f_std=std_final,
                            reason=reason, method=method,
                            field_of_view_deg=field_of_view(f_final, size),
                            num_tracks=num_tracks, rms_error=rms,
                            diagnostics=Diagnostics(message=reason, scores=sc),
                            **{**common, "principal_point": pp})
