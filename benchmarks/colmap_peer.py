"""COLMAP (pycolmap) as the benchmark peer of :func:`selfcal.calibrate_images`.

:func:`run_colmap` takes image paths and runs COLMAP's own photos-to-K pipeline: SIFT feature
extraction, exhaustive matching with geometric verification, and incremental mapping, with one
camera shared by all images (SIMPLE_RADIAL, COLMAP's default: f, cx, cy, k1; ``camera_model``
selects SIMPLE_PINHOLE or RADIAL, with k1 and k2, for a model-for-model comparison). It
returns the focal length of the largest reconstructed model and the seconds of each stage, or
a "failed" record (never an exception) when COLMAP reconstructs nothing.

Setting (COLMAP's documented defaults, pycolmap 4.2): ``ImageReaderOptions`` with
``camera_model = SIMPLE_RADIAL`` and ``default_focal_length_factor = 1.2`` (start
f = 1.2 max(w, h)); ``FeatureExtractionOptions`` defaults (SIFT, at most 8192 features, first
octave -1); ``FeatureMatchingOptions`` defaults (brute force, ratio 0.8, cross check);
``TwoViewGeometryOptions`` defaults (RANSAC max error 4 px); ``IncrementalPipelineOptions``
defaults (``ba_refine_focal_length`` and ``ba_refine_extra_params`` on, principal point fixed,
``init_min_tri_angle`` 16 deg, ``init_min_num_inliers`` 100, both relaxed by COLMAP itself when
no initial pair is found). Changed from the defaults, and only for reproducibility: every stage
single-threaded (``num_threads = 1``; ``num_threads=-1`` restores COLMAP's all-cores default,
for timing), CPU only, and the random seeds fixed (``pycolmap.set_random_seed`` and the
``random_seed`` of the mapper, the triangulator and the verification's RANSAC). COLMAP's
default also takes a focal length from the EXIF tags as a prior; here the start is
1.2 max(w, h) without a prior unless ``use_exif=True``, so that it is a self-calibration like
selfcal's.

Tried and not adopted: ``mapper.init_min_tri_angle`` from 16 down to 1 deg changes nothing on
the temple ring's views 9-12 nor on the UZH pair. COLMAP's incremental mapper cannot start from
two images alone: its log shows the initial pair's triangulation adding no observation, as its
default of ignoring tracks seen in only two images implies, so a two-view set is "failed" here.

Requires ``pycolmap`` (the ``bench`` extra); :func:`available` says whether it imports.
"""

from __future__ import annotations

import os
import tempfile
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

#: COLMAP's documented default for the starting focal length, times max(width, height).
DEFAULT_FOCAL_FACTOR = 1.2
#: The seed of every random choice COLMAP makes here.
SEED = 0
#: The setting, as recorded beside the benchmark's results.
SETTING = ("COLMAP defaults (SIFT extraction, exhaustive matching, incremental mapping), one "
           "shared SIMPLE_RADIAL camera (another model only where stated) started at "
           "f = 1.2 max(w, h) with no focal prior (EXIF prior only where stated), principal "
           "point fixed at the image centre or the given one; num_threads = 1, CPU, random "
           "seeds 0")
#: The camera models :func:`run_colmap` accepts: each has the parameters f, cx, cy first, then
#: its radial terms (COLMAP's order).
CAMERA_MODELS = ("SIMPLE_PINHOLE", "SIMPLE_RADIAL", "RADIAL")


def available() -> str | None:
    """The installed pycolmap version, or None when ``import pycolmap`` fails."""
    try:
        import pycolmap
    except ImportError:
        return None
    return str(getattr(pycolmap, "__version__", "installed"))


@dataclass(frozen=True)
class ColmapResult:
    """One COLMAP run.

    Attributes
    ----------
    ok : bool
        True when at least one model was reconstructed.
    status : str
        ``"ok"``, ``"failed"`` (nothing reconstructed) or ``"error"`` (COLMAP raised).
    f, k1, principal_point : estimated focal length (px), first radial coefficient (None for
        SIMPLE_PINHOLE) and principal point of the shared camera in the largest model (None
        when failed). COLMAP's pixel frame puts the top-left pixel's centre at (0.5, 0.5).
    camera_model, distortion : the camera model and all its radial terms (k1, or k1, k2).
    num_registered, num_images : images in the largest model, and images given.
    num_models : models COLMAP reconstructed.
    num_points : 3D points of the largest model.
    reprojection_error : its mean reprojection error, px.
    num_verified_pairs : image pairs that passed geometric verification.
    seconds : extraction, matching and mapping seconds, and their sum ``total``.
    message : why it failed, or a short summary.
    """

    ok: bool
    status: str
    f: float | None
    k1: float | None
    principal_point: tuple[float, float] | None
    num_registered: int
    num_images: int
    num_models: int
    num_points: int
    reprojection_error: float | None
    num_verified_pairs: int
    seconds: dict[str, float] = field(default_factory=dict)
    message: str = ""
    camera_model: str = "SIMPLE_RADIAL"
    distortion: tuple[float, ...] = ()

    def __bool__(self) -> bool:
        return self.ok

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def _failed(status: str, num_images: int, seconds: dict[str, float], message: str,
            num_verified_pairs: int = 0, camera_model: str = "SIMPLE_RADIAL") -> ColmapResult:
    return ColmapResult(ok=False, status=status, f=None, k1=None, principal_point=None,
                        num_registered=0, num_images=num_images, num_models=0, num_points=0,
                        reprojection_error=None, num_verified_pairs=num_verified_pairs,
                        seconds=seconds, message=message, camera_model=camera_model)


def _options(pycolmap: Any, num_threads: int, camera_model: str
             ) -> tuple[Any, Any, Any, Any, Any]:
    """COLMAP's default options with ``num_threads``, fixed seeds (module docstring) and the
    shared camera's model."""
    reader = pycolmap.ImageReaderOptions()
    reader.camera_model = camera_model
    reader.default_focal_length_factor = DEFAULT_FOCAL_FACTOR
    extraction = pycolmap.FeatureExtractionOptions()
    extraction.num_threads = num_threads
    extraction.use_gpu = False
    matching = pycolmap.FeatureMatchingOptions()
    matching.num_threads = num_threads
    matching.use_gpu = False
    verification = pycolmap.TwoViewGeometryOptions()
    verification.ransac.random_seed = SEED
    mapping = pycolmap.IncrementalPipelineOptions()
    mapping.num_threads = num_threads
    mapping.random_seed = SEED
    mapping.mapper.num_threads = num_threads
    mapping.mapper.random_seed = SEED
    mapping.triangulation.random_seed = SEED
    mapping.extract_colors = False
    return reader, extraction, matching, verification, mapping


def run_colmap(images: Sequence[str | os.PathLike[str]], *,
               principal_point: tuple[float, float] | None = None,
               image_size: tuple[int, int] | None = None,
               use_exif: bool = False,
               mapper_overrides: dict[str, Any] | None = None,
               num_threads: int = 1,
               workdir: str | os.PathLike[str] | None = None,
               camera_model: str = "SIMPLE_RADIAL") -> ColmapResult:
    """Run COLMAP's SIFT extraction, exhaustive matching and incremental mapping on ``images``
    with one shared camera (SIMPLE_RADIAL by default), in a temporary directory.

    Parameters
    ----------
    images : image file paths (at least two, all the same size).
    principal_point : (cx, cy) in selfcal's pixel frame (top-left pixel centre at (0, 0)), fixed
        during mapping (COLMAP's default keeps the principal point fixed); default: COLMAP's
        image centre (w / 2, h / 2) in its own frame.
    image_size : (width, height), only to check the images against; read from the files.
    use_exif : keep COLMAP's EXIF focal prior when the files carry one (its default); off by
        default, so every start is 1.2 max(w, h) without a prior.
    mapper_overrides : attribute -> value set on ``IncrementalPipelineOptions`` (``"mapper."``
        prefix for its ``mapper`` options), for a documented option tried on a separate set.
    num_threads : threads of every stage; 1 (default here) is reproducible, -1 is COLMAP's
        default (all cores), for timing.
    workdir : keep the database and model there instead of a deleted temporary directory.
    camera_model : the shared camera's model, one of :data:`CAMERA_MODELS` (its radial terms
        start at 0 and are refined, as COLMAP's default refines SIMPLE_RADIAL's k1).

    Returns
    -------
    ColmapResult
        Falsy with ``status`` ``"failed"`` when nothing was reconstructed, or ``"error"`` with
        the exception text when COLMAP raised; never raises for COLMAP's own failures.
    """
    import pycolmap

    if camera_model not in CAMERA_MODELS:
        raise ValueError(f"camera_model: expected one of {CAMERA_MODELS}, got {camera_model!r}")
    paths = [Path(p).resolve() for p in images]
    n = len(paths)
    seconds: dict[str, float] = {}
    if n < 2:
        return _failed("failed", n, seconds, f"COLMAP needs two images or more, got {n}",
                       camera_model=camera_model)
    if workdir is not None:
        Path(workdir).mkdir(parents=True, exist_ok=True)
        return _run(pycolmap, paths, Path(workdir), principal_point, image_size, use_exif,
                    mapper_overrides or {}, num_threads, camera_model)
    with tempfile.TemporaryDirectory(prefix="colmap-peer-") as tmp:
        return _run(pycolmap, paths, Path(tmp), principal_point, image_size, use_exif,
                    mapper_overrides or {}, num_threads, camera_model)


def _run(pycolmap: Any, paths: list[Path], tmp: Path, principal_point: Any,
         image_size: Any, use_exif: bool, overrides: dict[str, Any], num_threads: int,
         camera_model: str) -> ColmapResult:
    n = len(paths)
    seconds: dict[str, float] = {}
    # The images as links in one folder, named in input order (COLMAP sorts by name).
    image_dir = tmp / "images"
    image_dir.mkdir()
    names = []
    for i, p in enumerate(paths):
        name = f"{i:04d}{p.suffix.lower()}"
        (image_dir / name).symlink_to(p)
        names.append(name)
    db_path = tmp / "database.db"
    out = tmp / "sparse"
    out.mkdir()
    reader, extraction, matching, verification, mapping = _options(pycolmap, num_threads,
                                                                   camera_model)
    for key, value in overrides.items():
        target = mapping
        if key.startswith("mapper."):
            target, key = mapping.mapper, key.removeprefix("mapper.")
        if not hasattr(target, key):
            raise ValueError(f"IncrementalPipelineOptions has no option {key!r}")
        setattr(target, key, value)
    pycolmap.set_random_seed(SEED)
    try:
        t = time.perf_counter()
        pycolmap.extract_features(db_path, image_dir, image_names=names,
                                  camera_mode=pycolmap.CameraMode.SINGLE,
                                  reader_options=reader, extraction_options=extraction,
                                  device=pycolmap.Device.cpu)
        seconds["extraction"] = time.perf_counter() - t
        _set_start_camera(pycolmap, db_path, principal_point, image_size, use_exif)
        t = time.perf_counter()
        pycolmap.match_exhaustive(db_path, matching_options=matching,
                                  verification_options=verification,
                                  device=pycolmap.Device.cpu)
        seconds["matching"] = time.perf_counter() - t
        with pycolmap.Database.open(db_path) as db:
            verified = int(db.num_verified_image_pairs())
            num_read = int(db.num_images())
        t = time.perf_counter()
        models = pycolmap.incremental_mapping(db_path, image_dir, out, options=mapping)
        seconds["mapping"] = time.perf_counter() - t
    except Exception as exc:  # COLMAP's failures surface as RuntimeError/ValueError
        seconds["total"] = sum(seconds.values())
        return _failed("error", n, seconds, f"{type(exc).__name__}: {exc}"[:300],
                       camera_model=camera_model)
    seconds["total"] = sum(seconds.values())
    unread = f", only {num_read} of {n} images read" if num_read < n else ""
    if not models:
        return _failed("failed", n, seconds,
                       f"COLMAP reconstructed nothing ({verified} verified pairs{unread})",
                       verified, camera_model)
    best = max(models.values(), key=lambda r: (r.num_reg_images(), r.num_points3D()))
    cam = next(iter(best.cameras.values()))
    params = [float(v) for v in cam.params]
    return ColmapResult(
        ok=True, status="ok", f=params[0], k1=params[3] if len(params) > 3 else None,
        principal_point=(params[1], params[2]),
        num_registered=int(best.num_reg_images()), num_images=n, num_models=len(models),
        num_points=int(best.num_points3D()),
        reprojection_error=float(best.compute_mean_reprojection_error()),
        num_verified_pairs=verified, seconds=seconds,
        message=f"{best.num_reg_images()}/{n} registered, {best.num_points3D()} points, "
                f"{len(models)} model(s){unread}",
        camera_model=camera_model, distortion=tuple(params[3:]))


def _set_start_camera(pycolmap: Any, db_path: Path, principal_point: Any, image_size: Any,
                      use_exif: bool) -> None:
    """The shared camera's start: f = 1.2 max(w, h) with no prior (unless the EXIF prior is
    kept), radial terms 0, and the given principal point (selfcal's frame + 0.5 = COLMAP's
    frame)."""
    with pycolmap.Database.open(db_path) as db:
        cams = db.read_all_cameras()
        if len(cams) != 1:
            raise RuntimeError(f"expected one shared camera, the database has {len(cams)}")
        cam = cams[0]
        w, h = int(cam.width), int(cam.height)
        if image_size is not None and (int(image_size[0]), int(image_size[1])) != (w, h):
            raise ValueError(f"image_size {tuple(image_size)} differs from the files' {(w, h)}")
        params = [float(v) for v in cam.params]
        f0, cx, cy = params[:3]  # every model of CAMERA_MODELS: f, cx, cy, then radial terms
        if not (use_exif and cam.has_prior_focal_length):
            f0 = DEFAULT_FOCAL_FACTOR * max(w, h)
            cam.has_prior_focal_length = False
        if principal_point is not None:
            cx, cy = float(principal_point[0]) + 0.5, float(principal_point[1]) + 0.5
        cam.params = [f0, cx, cy] + [0.0] * (len(params) - 3)
        db.update_camera(cam)
