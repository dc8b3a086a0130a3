"""Photos or video of one camera -> its intrinsics K, with a diagnosis: :func:`calibrate_images`.

Stages (each a small function of this module or of :mod:`selfcal.pipeline`):

1. :func:`resolve_inputs` - the bundled example, image files or a video's key frames;
2. :func:`~selfcal.pipeline.features.detect_features` and
   :func:`~selfcal.pipeline.features.match_features` on every selected pair
   (:func:`select_pairs`);
3. :func:`~selfcal.pipeline.pairs.analyze_pair` - robust F, the homography check, the motion
   class, the closed-form focal length with its degeneracy scores and std;
4. :func:`~selfcal.pipeline.fusion.fuse_estimates` - weighted, robust fusion over pairs;
5. :func:`refine_focal` - bundle adjustment over multi-view tracks
   (:func:`selfcal.refinement.refine_calibration`), and the principal point when the views
   determine it.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from ..geometry import image_center
from ..results import Diagnostics, Status
from ..validation import as_rng
from .features import DEFAULT_MAX_SIDE, Features, detect_features, match_features
from .fusion import fuse_estimates
from .inputs import DEFAULT_MAX_FRAMES, View, resolve_inputs
from .pairs import PairReport, PairWork, analyze_pair, focal_pp_sensitivity
from .result import ImageCalibration, field_of_view
from .tracks import Tracks, build_tracks

__all__ = ["calibrate_images", "select_pairs"]

#: With more images than this, only pairs up to :data:`PAIR_WINDOW` apart are matched.
ALL_PAIRS_UP_TO = 10
PAIR_WINDOW = 3
#: Relative std of a focal prior when it enters the fusion as one more estimate.
PRIOR_RELATIVE_STD = 0.2
#: Std of an *assumed* principal point, as a fraction of the longer image side: the
#: sensitivity of f to it is added to the reported std (real principal points sit within a
#: few percent of the image centre).
ASSUMED_PP_STD = 0.03
#: At most this many tracks go into the bundle adjustment (the longest first).
MAX_TRACKS = 500
#: ... and this many for two views, where the points are eliminated in closed form.
MAX_TRACKS_TWO_VIEWS = 1000
#: Cap on function evaluations of each least-squares solve of the bundle adjustment.
BUNDLE_MAX_ITERATIONS = 100
#: With three or more informative pairs, their focal lengths must agree: a robust relative
#: spread (1.4826 MAD / median) above this means the pinhole model does not explain the
#: images (strong lens distortion, a dominant plane, moving objects) and K is refused.
MAX_RELATIVE_SPREAD = 0.4
#: Estimate the principal point only when the refinement pins it to within this fraction
#: of the longer image side (one sigma).
MAX_PP_STD = 0.01
#: ... and when the Kruppa equations of the informative pairs give at least this many
#: independent constraints on the DIAC (5 = all its degrees of freedom).
MIN_KRUPPA_CONSTRAINTS = 5


def select_pairs(n: int, sequential: bool = False) -> list[tuple[int, int]]:
    """Image pairs to match: all of them up to :data:`ALL_PAIRS_UP_TO` images, else those at
    most :data:`PAIR_WINDOW` apart in index order (videos and ordered captures)."""
    if n < 2:
        return []
    if n <= ALL_PAIRS_UP_TO and not sequential:
        return [(i, j) for i in range(n) for j in range(i + 1, n)]
    return [(i, j) for i in range(n) for j in range(i + 1, min(n, i + 1 + PAIR_WINDOW))]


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
        x, y = (float(v) for v in principal_point)
    except (TypeError, ValueError):
        raise InputError(f"principal_point: expected 'center', 'auto' or (x, y), got "
                         f"{principal_point!r}") from None
    if not (np.isfinite(x) and np.isfinite(y)):
        raise InputError(f"principal_point: expected finite numbers, got {principal_point!r}")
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
    return f, "user", ""


def _threshold(features: list[Features]) -> float:
    """F inlier threshold (px): 1 px at the resolution the features were detected at."""
    return float(max(1.0, 1.0 / min(f.scale for f in features)))


def _pp_sensitivity(works: list[PairWork], reports: list[PairReport],
                    pp: tuple[float, float], delta: float, shared: bool,
                    size: tuple[int, int], threshold: float) -> float:
    """Median over the used pairs of how far f moves when the assumed principal point moves
    by ``delta`` px (:func:`~selfcal.pipeline.pairs.focal_pp_sensitivity`)."""
    out = []
    for w, r in zip(works, reports):
        if r.used and r.verdict == "general":
            v = focal_pp_sensitivity(r, w, pp, delta, shared, size, threshold)
            if v is not None and np.isfinite(v):
                out.append(v)
    return float(np.median(out)) if out else 0.0


def _tracks(features: list[Features], reports: list[PairReport], works: list[PairWork],
            use: str = "F") -> Tracks:
    pm = []
    for r, w in zip(reports, works):
        if not r.used or w.index1 is None:
            continue
        mask = w.f_inliers if use == "F" else w.h_inliers
        if mask is None:
            continue
        pm.append((r.i, r.j, w.index1[mask], w.index2[mask]))
    return build_tracks([f.points for f in features], pm)


def _max_tracks(tracks: Tracks) -> int:
    views = int(np.count_nonzero(tracks.visible.any(axis=0))) if len(tracks) else 0
    return MAX_TRACKS_TWO_VIEWS if views == 2 else MAX_TRACKS


def _observation_table(tracks: Tracks, max_tracks: int | None = None
                       ) -> tuple[np.ndarray, list[int]]:
    """(M, 4) rows (view, point, x, y) for refine_calibration, views renumbered 0..V'-1 over
    the views that have observations; returns the table and the original view ids."""
    if max_tracks is None:
        max_tracks = _max_tracks(tracks)
    sel = tracks.select(np.arange(len(tracks)) < max_tracks)
    v, p, xy = sel.observations()
    views = sorted(set(v.tolist()))
    remap = {old: new for new, old in enumerate(views)}
    vv = np.array([remap[x] for x in v.tolist()], dtype=np.float64)
    return np.column_stack([vv, p.astype(np.float64), xy]), views


def refine_focal(tracks: Tracks, K0: np.ndarray, *, model: str = "f",
                 motion: str = "general") -> tuple[Any, list[int]]:
    """Bundle adjustment of the intrinsics over multi-view tracks.

    Returns ``(calibration, views)``: the :class:`~selfcal.results.Calibration` of
    :func:`selfcal.refinement.refine_calibration` (``model`` "f", "f1f2" or "f+pp") and the
    ids of the views it covers (views without tracks are left out), or ``(None, [])`` when
    there are too few tracks.
    """
    from ..refinement import refine_calibration

    table, views = _observation_table(tracks)
    if len(views) < 2 or len(tracks) < 8:
        return None, []
    try:
        cal = refine_calibration(table, K0, model=model, motion=motion,
                                 max_iterations=BUNDLE_MAX_ITERATIONS)
    except InputError:
        return None, []
    return cal, views


def _fail(status: Status, reason: str, common: dict[str, Any]) -> ImageCalibration:
    return ImageCalibration(status=status, K=None, focal=None, focal_std=None, reason=reason,
                            diagnostics=Diagnostics(message=reason,
                                                    scores=common.pop("scores", {})),
                            **common)


def _category(r: PairReport) -> str:
    """A short name for why a pair was dropped (groups the reasons in a failure message)."""
    if r.verdict in ("translation", "planar", "small motion", "rotation"):
        return {"translation": "pure translation", "planar": "planar scene",
                "small motion": "too little motion", "rotation": "pure rotation"}[r.verdict]
    text = r.rejected or ""
    if text.startswith(("too few matches", "too few inliers", "no fundamental")):
        return "too few matches"
    if "DEGENERATE" in text:
        return "degenerate for the focal length"
    if "IMAGINARY" in text:
        return "imaginary focal length"
    if text.startswith("ill-conditioned"):
        return "ill-conditioned"
    return "other"


def _failure_reason(reports: list[PairReport]) -> tuple[Status, str]:
    """Status and reason when no pair informs K, naming the configuration."""
    n = len(reports)
    groups: dict[str, list[PairReport]] = {}
    for r in reports:
        groups.setdefault(_category(r), []).append(r)
    if not n:
        return Status.DEGENERATE, "no image pairs to analyse"

    def example(cat: str) -> str:
        r = groups[cat][0]
        return f"pair ({r.i}, {r.j}): {r.rejected}"

    only = next(iter(groups)) if len(groups) == 1 else None
    if only == "pure translation":
        return Status.DEGENERATE, (f"pure translation: every pair's F is degenerate for "
                                   f"calibration ({example(only)})")
    if only == "planar scene":
        return Status.PLANAR_SCENE, (f"planar scene: a homography explains every pair, so "
                                     f"F-based calibration is impossible ({example(only)})")
    if only == "too little motion":
        return Status.DEGENERATE, f"too little motion between the images ({example(only)})"
    if only == "too few matches":
        return Status.TOO_FEW_INLIERS, f"no pair of images could be matched ({example(only)})"
    informative = {k: v for k, v in groups.items() if k != "too few matches"}
    main = max(informative, key=lambda k: len(informative[k])) if informative else \
        next(iter(groups))
    counts = ", ".join(f"{len(v)} {k}" for k, v in sorted(groups.items(),
                                                           key=lambda kv: -len(kv[1])))
    status = Status.PLANAR_SCENE if main == "planar scene" else Status.DEGENERATE
    return status, (f"{main}: no pair informs K ({counts} of {n} pairs); e.g. "
                    f"{example(main)}")


def calibrate_images(paths: str | Path | Sequence[str | Path | np.ndarray] | None = None, *,
                     shared_focal: bool = True,
                     principal_point: str | tuple[float, float] = "center",
                     prior_focal: float | str | None = None,
                     max_frames: int = DEFAULT_MAX_FRAMES,
                     max_side: int | None = DEFAULT_MAX_SIDE,
                     refine: bool = True,
                     progress: bool | None = None,
                     rng: np.random.Generator | int | None = 0) -> ImageCalibration:
    """Intrinsics of one camera from its photos (or one video), with a diagnosis.

    Detects SIFT features (RootSIFT) and matches every pair (ratio test and mutual check),
    fits F robustly and checks it against a homography (a planar scene is refused, a purely
    rotating camera goes to the rotation method), classifies the motion, computes the
    closed-form focal length of every informative pair with its degeneracy scores and a
    bootstrap std, fuses the pairs robustly with inverse-variance weights, and refines the
    result by bundle adjustment over all views (tracks across views).

    Parameters
    ----------
    paths : sequence of image paths (or arrays), one video path, or None
        None runs on the bundled example (three Merton College I photos,
        :func:`selfcal.datasets.example_images`).
    shared_focal : bool
        One focal length for all images (default). False: one per image (zoom); the
        two-focal closed form per pair and a per-image refinement.
    principal_point : "center", "auto" or (x, y)
        ``"center"``: assumed at the image centre ``((w - 1) / 2, (h - 1) / 2)``;
        ``(x, y)``: assumed there; ``"auto"``: estimated by the bundle adjustment when the
        views determine it (std below 1 % of the image), else the centre, and the
        result says which.
    prior_focal : float, "exif" or None
        A prior focal length in px, or ``"exif"`` to derive it from the EXIF focal length
        and sensor size. It enters the fusion as one more estimate with a 20 % std and is
        reported beside the estimate; it never replaces a failed estimate.
    max_frames : int
        At most this many key frames from a video.
    max_side : int or None
        Images are downscaled for feature detection so that the longer side is at most
        this (coordinates are mapped back to full resolution).
    refine : bool
        Run the bundle adjustment (else stop after the fusion).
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
    The reported ``focal_std`` is the larger of the refinement's standard deviation and the
    fused per-pair one, combined in quadrature with the sensitivity of f to the principal
    point when that is *assumed* at the image centre (3 % of the longer side, one sigma;
    :data:`ASSUMED_PP_STD`): a first-order covariance alone ignores that model error, which
    dominates near degenerate configurations. A principal point given as ``(x, y)`` is taken
    as known.

    Pairs are fused only if they agree: with three or more informative pairs whose focal
    lengths spread by more than :data:`MAX_RELATIVE_SPREAD` (robustly), K is refused
    (status DEGENERATE, "inconsistent pairs"), the typical sign of strong lens distortion,
    a dominant plane or moving objects.

    Examples
    --------
    >>> import selfcal
    >>> result = selfcal.calibrate_images()              # the bundled example  # doctest: +SKIP
    >>> bool(result), round(result.focal)                                     # doctest: +SKIP
    (True, 565)
    """
    t_start = time.perf_counter()
    timings: dict[str, float] = {}
    gen = as_rng(rng)
    if not isinstance(shared_focal, (bool, np.bool_)):
        raise InputError(f"shared_focal: expected True or False, got {shared_focal!r}")
    views, source_note = resolve_inputs(paths, max_frames=max_frames, progress=progress)
    size = views[0].size
    pp, estimate_pp = _principal_point(principal_point, size)
    prior, prior_source, prior_note = _prior(prior_focal, views)
    timings["read"] = time.perf_counter() - t_start
    from ._progress import progress_bar

    t = time.perf_counter()
    bar = progress_bar(total=len(views), desc="features", unit="image", enabled=progress)
    features = []
    for v in views:
        features.append(detect_features(v.gray, max_side=max_side))
        bar.update(1)
    bar.close()
    timings["features"] = time.perf_counter() - t
    sequential = any("#frame" in v.name for v in views)
    pairs = select_pairs(len(views), sequential=sequential)
    threshold = _threshold(features)
    reports: list[PairReport] = []
    works: list[PairWork] = []
    t = time.perf_counter()
    t_match = 0.0
    bar = progress_bar(total=len(pairs), desc="pairs", unit="pair", enabled=progress)
    for i, j in pairs:
        tm = time.perf_counter()
        m = match_features(features[i], features[j])
        t_match += time.perf_counter() - tm
        rep, work = analyze_pair(i, j, m.x1, m.x2, principal_point=pp, image_size=size,
                                 shared_focal=bool(shared_focal), threshold=threshold,
                                 index1=m.index1, index2=m.index2, rng=gen)
        reports.append(rep)
        works.append(work)
        bar.update(1)
    bar.close()
    timings["matching"] = t_match
    timings["pairs"] = time.perf_counter() - t - t_match
    exif = tuple(v.exif.as_dict() for v in views if v.exif is not None)
    notes = [n for n in (source_note and f"input: {source_note}", prior_note) if n]
    common: dict[str, Any] = dict(
        principal_point=pp, pairs=tuple(reports), images=tuple(v.name for v in views),
        image_size=size, exif=exif, focal_prior=prior, focal_prior_source=prior_source,
        timings=timings, scores={"notes": notes, "threshold": threshold})
    general = [r for r in reports if r.used and r.verdict == "general"]
    rotation = [r for r in reports if r.used and r.verdict == "rotation"]
    if not general and rotation:
        return _calibrate_rotation(rotation, reports, works, features, pp, estimate_pp,
                                   shared_focal, refine, common, t_start)
    if not general:
        status, reason = _failure_reason(reports)
        if prior is not None:
            reason += f"; the {prior_source} prior ({prior:.0f} px) is not used as a substitute"
        timings["total"] = time.perf_counter() - t_start
        return _fail(status, reason, common)
    return _calibrate_general(general, reports, works, features, views, pp, estimate_pp,
                              bool(shared_focal), prior, refine, common, t_start)


def _fuse(general: list[PairReport], n_views: int, shared: bool, prior: float | None,
          scores: dict[str, Any]) -> tuple[np.ndarray, np.ndarray, str | None]:
    """Per-view fused focal lengths and stds (all equal when shared), and a refusal reason
    when the pairs disagree (:data:`MAX_RELATIVE_SPREAD`)."""
    def with_prior(vals: list[float], stds: list[float]) -> tuple[np.ndarray, np.ndarray]:
        if prior is not None:
            vals = [*vals, prior]
            stds = [*stds, PRIOR_RELATIVE_STD * prior]
        return np.array(vals, dtype=np.float64), np.array(stds, dtype=np.float64)

    refusal = None
    if shared:
        raw = np.array([r.focal for r in general], dtype=np.float64)
        fused = fuse_estimates(*with_prior([r.focal for r in general],
                                           [r.focal_std for r in general]))
        f_views = np.full(n_views, fused.value)
        std_views = np.full(n_views, fused.std)
        scores.update(fused_focal=fused.value, fused_std=fused.std,
                      fusion_inliers=fused.inliers.tolist(), chi2_per_dof=fused.chi2_per_dof)
        if len(raw) >= 3:
            med = float(np.median(raw))
            spread = 1.4826 * float(np.median(np.abs(raw - med))) / med
            scores["relative_spread"] = spread
            if spread > MAX_RELATIVE_SPREAD:
                refusal = (f"inconsistent pairs: the focal lengths of the {len(raw)} "
                           f"informative pairs range from {raw.min():.0f} to {raw.max():.0f} "
                           f"px (robust spread {100 * spread:.0f} % > "
                           f"{100 * MAX_RELATIVE_SPREAD:.0f} %): the pinhole model does not "
                           "explain these images (strong lens distortion, a dominant plane "
                           "or moving objects), so no K is reported")
        return f_views, std_views, refusal
    f_views = np.full(n_views, np.nan)
    std_views = np.full(n_views, np.inf)
    for v in range(n_views):
        vals, stds = [], []
        for r in general:
            if r.i == v and r.focal1 is not None:
                vals.append(r.focal1)
                stds.append(r.scores.get("focal1_std", r.focal_std))
            elif r.j == v and r.focal2 is not None:
                vals.append(r.focal2)
                stds.append(r.scores.get("focal2_std", r.focal_std))
        if vals:
            fz = fuse_estimates(*with_prior(vals, stds))
            f_views[v], std_views[v] = fz.value, fz.std
    scores.update(fused_focals=f_views.tolist(), fused_stds=std_views.tolist())
    return f_views, std_views, refusal


def _calibrate_general(general: list[PairReport], reports: list[PairReport],
                       works: list[PairWork], features: list[Features], views: list[View],
                       pp: tuple[float, float], estimate_pp: bool, shared: bool,
                       prior: float | None, refine: bool, common: dict[str, Any],
                       t_start: float) -> ImageCalibration:
    """Fusion, bundle adjustment and the principal point for the pairs with parallax."""
    timings = common["timings"]
    scores = common["scores"]
    size = common["image_size"]
    n_views = len(views)
    t = time.perf_counter()
    f_views, std_views, refusal = _fuse(general, n_views, shared, prior, scores)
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
        sens = _pp_sensitivity(works, reports, pp, ASSUMED_PP_STD * max(size), shared, size,
                               scores["threshold"])
    scores["principal_point_sensitivity"] = sens
    timings["uncertainty"] = time.perf_counter() - t
    # ---------------------------------------------------------------- refinement
    t = time.perf_counter()
    methods = sorted({r.method.split(" (")[0] for r in general})
    method_all = " / ".join(methods) + (" + fusion" if len(general) > 1 else "")
    refined, pp_estimated, pp_std, num_tracks, rms = False, False, None, 0, None
    only_ml_pair = n_views == 2 and all(r.scores.get("rescued") for r in general)
    if refine and not only_ml_pair:
        tracks = _tracks(features, reports, works)
        scores["num_tracks"] = len(tracks)
        scores["track_lengths"] = (np.bincount(tracks.lengths, minlength=n_views + 1)[2:]
                                   .tolist() if len(tracks) else [])
        covered = [v for v in range(n_views) if np.isfinite(f_views[v])]
        f0 = float(np.nanmedian(f_views))
        K0s = np.array([[[f if np.isfinite(f) else f0, 0.0, pp[0]],
                         [0.0, f if np.isfinite(f) else f0, pp[1]], [0.0, 0.0, 1.0]]
                        for f in f_views])
        model = "f" if shared else "f1f2"
        cal, covered = refine_focal(tracks, K0s, model=model)
        if cal is not None and len(covered) < n_views:
            cal, covered = refine_focal(tracks, K0s[covered], model=model)
        scores["refinement"] = _refinement_notes(cal)
        ref = _refined(cal)
        if ref is not None:
            refined = True
            num_tracks = min(len(tracks), _max_tracks(tracks))
            rms = ref.rms
            sd = ref.std
            if ref.note:
                scores["notes"].append(ref.note)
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
                Fs = [w.F for r, w in zip(reports, works)
                      if r.used and r.verdict == "general" and w.F is not None]
                pp_res = _estimate_principal_point(tracks, float(f_views[0]), pp, size, Fs)
                scores["kruppa_constraints"] = pp_res.get("kruppa_constraints")
                scores["principal_point_estimation"] = pp_res["note"]
                if pp_res["ok"]:
                    pp, pp_std, pp_estimated = pp_res["pp"], pp_res["std"], True
                    f_views[:] = pp_res["f"]
                    f_std = pp_res["f_std"]
                    std_views[:] = max(f_std, fused_std[0]) if np.isfinite(f_std) else \
                        fused_std[0]
                    method_all += " (principal point estimated)"
    timings["refinement"] = time.perf_counter() - t
    if not pp_estimated:
        std_views = np.sqrt(std_views**2 + sens**2)
    f_ref = float(f_views[0])
    if not np.isfinite(f_ref):
        timings["total"] = time.perf_counter() - t_start
        return _fail(Status.DEGENERATE, "no informative pair contains image 0, so its focal "
                     "length is not determined (varying focal lengths)", common)
    std_ref = float(std_views[0])
    K = np.array([[f_ref, 0.0, pp[0]], [0.0, f_ref, pp[1]], [0.0, 0.0, 1.0]])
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
        if scores.get("refinement", {}).get("status") == "NOT_CONVERGED":
            reason += " (bundle adjustment stopped at its evaluation limit)"
    elif refine and not only_ml_pair:
        reason += "; the bundle adjustment did not succeed, the fused estimate is reported"
    if dropped:
        reason += f"; {len(dropped)} pair(s) dropped"
    scores["notes"].append(pp_text)
    common["principal_point"] = pp
    timings["total"] = time.perf_counter() - t_start
    extra: dict[str, Any] = {}
    if not shared:
        extra = dict(Ks=tuple(np.array([[f, 0.0, pp[0]], [0.0, f, pp[1]], [0.0, 0.0, 1.0]])
                              for f in f_views),
                     focals=tuple(float(f) for f in f_views),
                     focal_stds=tuple(float(v) for v in std_views))
    sc = common.pop("scores")
    return ImageCalibration(status=Status.OK, K=K, focal=f_ref, focal_std=std_ref,
                            reason=reason, method=method_all,
                            principal_point_estimated=pp_estimated,
                            principal_point_std=pp_std,
                            field_of_view_deg=field_of_view(f_ref, size),
                            num_tracks=num_tracks, rms_error=rms,
                            diagnostics=Diagnostics(message=reason, scores=sc),
                            **common, **extra)


@dataclass(frozen=True)
class _Refined:
    """What the pipeline takes from a bundle adjustment."""

    Ks: tuple[np.ndarray, ...]
    std: dict[str, float]
    rms: float | None
    note: str = ""

    @property
    def K(self) -> np.ndarray:
        return self.Ks[0]


def _refined(cal: Any) -> _Refined | None:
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
    if cal.status == Status.NOT_CONVERGED and "evaluation limit" in cal.diagnostics.message:
        Ks = sc.get("Ks")
        std = sc.get("std") or {}
        rel = sc.get("relative_std") or {}
        if Ks is not None and std and all(np.isfinite(v) and v < 0.25 for v in rel.values()):
            return _Refined(tuple(Ks), {k: float(v) for k, v in std.items()},
                            sc.get("rms_error"),
                            note="the bundle adjustment stopped at its evaluation limit; "
                                 "its last iterate is used")
    return None


def _refinement_notes(cal: Any) -> dict[str, Any]:
    if cal is None:
        return {"status": "not run", "message": "too few tracks"}
    sc = cal.diagnostics.scores
    return {"status": str(cal.status), "message": cal.diagnostics.message,
            "rms_error": sc.get("rms_error"), "num_inliers": sc.get("num_inliers"),
            "iterations": sc.get("iterations"), "sigma": sc.get("sigma")}


def _estimate_principal_point(tracks: Tracks, f0: float, pp0: tuple[float, float],
                              size: tuple[int, int], Fs: list[np.ndarray]
                              ) -> dict[str, Any]:
    """Refine a shared focal length and principal point; accept the principal point only
    when the views determine it: the informative pairs' Kruppa equations give at least
    :data:`MIN_KRUPPA_CONSTRAINTS` independent constraints at the current K
    (:func:`selfcal.degeneracy.count_kruppa_constraints`), and the bundle adjustment pins it
    to within :data:`MAX_PP_STD` of the image size."""
    n_views = tracks.num_views
    if n_views < 3 or len(Fs) < 2:
        return {"ok": False, "note": "two views never determine the principal point "
                "(one Kruppa pair gives 2 constraints for the 3 unknowns f, cx, cy)"}
    K0 = np.array([[f0, 0.0, pp0[0]], [0.0, f0, pp0[1]], [0.0, 0.0, 1.0]])
    try:
        from ..degeneracy import count_kruppa_constraints

        count = int(count_kruppa_constraints(np.array(Fs), K0, normalized=False).count)
    except (ImportError, InputError):
        count = None
    if count is not None and count < MIN_KRUPPA_CONSTRAINTS:
        return {"ok": False, "note": f"the {len(Fs)} informative pairs give {count} "
                f"independent Kruppa constraints, fewer than {MIN_KRUPPA_CONSTRAINTS}: the "
                "principal point is not determined", "kruppa_constraints": count}
    cal, _ = refine_focal(tracks, K0, model="f+pp")
    ref = _refined(cal)
    if ref is None:
        msg = cal.diagnostics.message if cal is not None else "too few tracks"
        return {"ok": False, "note": f"the principal point is not determined: {msg}"}
    sd = ref.std
    scx, scy = float(sd.get("cx", np.inf)), float(sd.get("cy", np.inf))
    lim = MAX_PP_STD * max(size)
    if not (scx <= lim and scy <= lim):
        note = (f"the principal point is poorly determined (std {scx:.1f}, {scy:.1f} px > "
                f"{lim:.1f} px); kept at the image centre")
        return {"ok": False, "note": note}
    K = ref.K
    return {"ok": True, "pp": (float(K[0, 2]), float(K[1, 2])), "std": (scx, scy),
            "kruppa_constraints": count,
            "f": float(K[0, 0]), "f_std": float(sd.get("f", np.nan)),
            "note": f"principal point estimated with std ({scx:.1f}, {scy:.1f}) px"}


def _calibrate_rotation(rotation: list[PairReport], reports: list[PairReport],
                        works: list[PairWork], features: list[Features],
                        pp: tuple[float, float], estimate_pp: bool, shared: bool,
                        refine: bool, common: dict[str, Any], t_start: float
                        ) -> ImageCalibration:
    """A purely rotating camera: focal length from the homographies (Hartley), refined by a
    rotation-only bundle adjustment over the tracks."""
    timings = common["timings"]
    scores = common["scores"]
    size = common["image_size"]
    t = time.perf_counter()
    fr = np.array([r.scores["rotation_focal"] for r in rotation])
    f0 = float(np.median(fr))
    scores["rotation_focals"] = fr.tolist()
    Hs = [w.H for r, w in zip(reports, works) if r.used and r.verdict == "rotation"]
    method = "rotation (homographies)"
    if len(Hs) >= 2:
        try:
            from ..rotation import calibrate_rotating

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
    if refine:
        tracks = _tracks(features, reports, works, use="H")
        K0 = np.array([[f0, 0.0, pp[0]], [0.0, f0, pp[1]], [0.0, 0.0, 1.0]])
        cal, covered = refine_focal(tracks, K0, model="f", motion="rotation")
        scores["refinement"] = _refinement_notes(cal)
        ref = _refined(cal)
        if ref is not None:
            f_final = float(ref.K[0, 0])
            sd = ref.std.get("f", np.nan)
            std_final = max(float(sd), std0) if np.isfinite(sd) else std0
            rms = ref.rms
            num_tracks = min(len(tracks), _max_tracks(tracks))
            method += " + bundle adjustment"
    timings["refinement"] = time.perf_counter() - t
    timings["total"] = time.perf_counter() - t_start
    K = np.array([[f_final, 0.0, pp[0]], [0.0, f_final, pp[1]], [0.0, 0.0, 1.0]])
    reason = (f"pure rotation: f = {f_final:.1f} +- {std_final:.1f} px from {len(rotation)} "
              f"of {len(reports)} pairs ({method}); principal point "
              f"{'from the homographies' if estimate_pp else 'assumed'}")
    sc = common.pop("scores")
    return ImageCalibration(status=Status.OK, K=K, focal=f_final, focal_std=std_final,
                            reason=reason, method=method,
                            field_of_view_deg=field_of_view(f_final, size),
                            num_tracks=num_tracks, rms_error=rms,
                            diagnostics=Diagnostics(message=reason, scores=sc),
                            **{**common, "principal_point": pp})
