"""The result of :func:`~selfcal.pipeline.calibrate_images` and its readable summary."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..datasets.io import colmap_camera_arguments, write_colmap_cameras, write_opencv_camera
from ..errors import InputError
from ..results import Diagnostics, ResultBase, Status, to_jsonable
from .pairs import PairReport

__all__ = ["ImageCalibration", "field_of_view"]


def field_of_view(focal: float, image_size: tuple[int, int]) -> tuple[float, float, float]:
    """Horizontal, vertical and diagonal field of view in degrees of a pinhole of focal
    ``focal`` px (principal point at the centre): ``2 atan(size / 2f)``."""
    w, h = image_size
    d = math.hypot(w, h)
    return tuple(math.degrees(2.0 * math.atan(s / (2.0 * focal))) for s in (w, h, d))  # type: ignore[return-value]


@dataclass(frozen=True)
class ImageCalibration(ResultBase):
    """Intrinsics of one camera from its photos or video, with the diagnosis behind them.

    Truthy exactly when ``status`` is OK. On failure ``K``, ``f`` and ``f_std`` are
    None and ``reason`` names the configuration (e.g. ``"pure translation: ..."``).

    Attributes
    ----------
    status : Status
        ``OK``; ``DEGENERATE`` (no pair informs K: pure translation, too little motion,
        ill-conditioned configurations; the reason says which); ``PLANAR_SCENE`` (every
        pair sees a plane); ``TOO_FEW_INLIERS`` (no pair has enough matches).
    K : (3, 3) array or None
        Intrinsics (``K[2, 2] = 1``, zero skew, ``fx = fy``). With ``shared_focal=False`` the
        K of the first image (see ``Ks``).
    f, f_std : float or None
        Focal length and its one-sigma uncertainty in px (first image when varying).
    principal_point : (cx, cy)
        The principal point used (assumed or estimated, see ``principal_point_estimated``).
    principal_point_estimated : bool
        Whether the principal point was estimated from the images (else assumed).
    principal_point_std : (float, float) or None
        Its std when estimated.
    reason : str
        One sentence: what was found and how, or why calibration is impossible.
    method : str
        The overall method, e.g. ``"shared-focal closed form + fusion + bundle adjustment"``.
    pairs : tuple of PairReport
        Every pair examined, with its configuration and, when dropped, the reason.
    images : tuple of str
        The images (or video frames) in index order.
    image_size : (width, height)
    field_of_view_deg : (horizontal, vertical, diagonal) or None
    exif : tuple of dicts
        What EXIF says per image (focal in mm, 35 mm equivalent, focal in px, make/model).
    prior_focal : float or None
        The prior focal length used (from the ``prior_focal`` option or EXIF), px.
    prior_focal_source : str
        Where the prior came from (``""``, ``"user"``, ``"exif"``).
    Ks, f_per_image, f_std_per_image : per-image values (varying focal), else None.
    focal_profile : tuple of (f, cost) or None
        The profile likelihood of f from the multi-view reconstruction
        (:func:`selfcal.refinement.focal_profile`): the reprojection cost (px^2) re-minimised
        over the poses and points at each fixed f. A single valley means f is determined; a
        flat or multi-modal one a critical motion.
    camera_model : str
        COLMAP's name of the camera model: ``SIMPLE_PINHOLE``, or ``SIMPLE_RADIAL`` /
        ``RADIAL`` when the radial distortion the views determine was kept
        (``CalibrationOptions.camera_model``).
    distortion, distortion_std : tuple of float
        ``(k1,)`` or ``(k1, k2)`` on the normalized radius (COLMAP's and OpenCV's convention)
        and their standard deviations; empty for a pinhole.
    num_tracks : number of multi-view tracks used by the refinement (0 if not refined).
    rms_error : reprojection RMS of the refinement in px, or None.
    timings : seconds per stage.
    diagnostics : Diagnostics
        ``message`` = ``reason``; ``scores`` hold the fusion details (``fused_focal``,
        ``fused_std``, ``fusion_inliers``, ``chi2_per_dof``), ``refined_focal``,
        ``refined_std``, ``principal_point_sensitivity`` (px of f per assumed-pp std),
        ``kruppa_constraints`` and the notes of every stage.
    """

    status: Status
    K: np.ndarray | None
    f: float | None
    f_std: float | None
    principal_point: tuple[float, float]
    reason: str
    pairs: tuple[PairReport, ...] = ()
    method: str = ""
    principal_point_estimated: bool = False
    principal_point_std: tuple[float, float] | None = None
    images: tuple[str, ...] = ()
    image_size: tuple[int, int] = (0, 0)
    field_of_view_deg: tuple[float, float, float] | None = None
    exif: tuple[Mapping[str, Any], ...] = ()
    prior_focal: float | None = None
    prior_focal_source: str = ""
    Ks: tuple[np.ndarray, ...] | None = None
    f_per_image: tuple[float, ...] | None = None
    f_std_per_image: tuple[float, ...] | None = None
    num_tracks: int = 0
    rms_error: float | None = None
    focal_profile: tuple[tuple[float, float], ...] | None = None
    camera_model: str = "SIMPLE_PINHOLE"
    distortion: tuple[float, ...] = ()
    distortion_std: tuple[float, ...] = ()
    timings: Mapping[str, float] = field(default_factory=dict)
    diagnostics: Diagnostics = field(default_factory=Diagnostics)

    @property
    def message(self) -> str:
        return self.reason

    @property
    def rejected_pairs(self) -> list[PairReport]:
        return [p for p in self.pairs if not p.used]

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready dict: ``status``, ``K`` (3x3 list or None), ``f``, ``f_std``,
        ``principal_point``, ``reason``, ``pairs`` (list of dicts) and the other fields."""
        d = {k: to_jsonable(getattr(self, k)) for k in self.__dataclass_fields__}
        d["pairs"] = [p.as_dict() for p in self.pairs]
        return d

    @property
    def camera_matrices(self) -> tuple[np.ndarray, ...]:
        """The K of every image (varying focal), else the one K; empty on failure."""
        if self.Ks is not None:
            return tuple(self.Ks)
        return () if self.K is None else (self.K,)

    def _require_ok(self, what: str) -> None:
        if not self:
            raise InputError(f"{what}: calibration failed ({self.status}): nothing to write")

    def write_colmap(self, path: str | Path) -> Path:
        """Write COLMAP's ``cameras.txt`` (atomically): one camera, or one per image with a
        varying focal length; the principal point in COLMAP's convention (+0.5 px, see
        :func:`selfcal.datasets.colmap_camera`).

        Raises
        ------
        InputError
            If the calibration failed (no K to write).
        """
        self._require_ok("COLMAP cameras")
        return write_colmap_cameras(path, np.array(self.camera_matrices), self.image_size,
                                    pixel_centers=True, distortion=self.distortion)

    def write_opencv(self, path: str | Path) -> Path:
        """Write an OpenCV FileStorage YAML (atomically): ``camera_matrix`` (K, or the first
        image's K with a varying focal length, then all of them as ``camera_matrices``),
        ``distortion_coefficients`` (zeros), ``image_width``, ``image_height``.

        Raises
        ------
        InputError
            If the calibration failed (no K to write).
        """
        self._require_ok("OpenCV camera")
        assert self.K is not None
        return write_opencv_camera(path, self.K, self.image_size, per_image=self.Ks,
                                   distortion=self.distortion)

    def colmap_arguments(self) -> str | None:
        """COLMAP ``feature_extractor`` options for this camera (``--ImageReader.camera_model
        SIMPLE_PINHOLE --ImageReader.camera_params f,cx,cy``, COLMAP's pixel convention), or
        None on failure or with a focal length per image."""
        if not self or self.K is None or self.Ks is not None:
            return None
        return colmap_camera_arguments(self.K, pixel_centers=True, distortion=self.distortion)

    def summary(self, ground_truth: np.ndarray | None = None) -> str:
        """A readable multi-line summary (what ``selfcal calibrate`` prints).

        Parameters
        ----------
        ground_truth : (3, 3) array, optional
            A reference K; the relative error of the focal length against it is printed.
        """
        return format_summary(self, ground_truth)


def _fmt_k(K: np.ndarray) -> list[str]:
    rows = []
    for r in np.asarray(K):
        rows.append("  [" + "  ".join(f"{v:10.2f}" for v in r) + " ]")
    return rows


def format_summary(result: ImageCalibration, ground_truth: np.ndarray | None = None) -> str:
    """The text of :meth:`ImageCalibration.summary`."""
    lines: list[str] = []
    n = len(result.images)
    w, h = result.image_size
    lines.append(f"selfcal calibrate: {n} images of {w}x{h} px -> {result.status}")
    if result:
        assert result.K is not None and result.f is not None
        lines.append("K =")
        lines.extend(_fmt_k(result.K))
        std = result.f_std if result.f_std is not None else float("nan")
        lines.append(f"focal length: {result.f:.1f} +- {std:.1f} px "
                     f"({100 * std / result.f:.1f} %)")
        if result.field_of_view_deg:
            hf, vf, df = result.field_of_view_deg
            lines.append(f"field of view: {hf:.1f} x {vf:.1f} deg (diagonal {df:.1f} deg)")
        cx, cy = result.principal_point
        how = "estimated" if result.principal_point_estimated else "assumed"
        lines.append(f"principal point: ({cx:.1f}, {cy:.1f}) px, {how}")
        if result.distortion:
            terms = ", ".join(f"k{k + 1} = {v:+.4f} +- {s:.4f}" for k, (v, s) in
                              enumerate(zip(result.distortion, result.distortion_std)))
            lines.append(f"camera model: {result.camera_model} ({terms})")
        if result.f_per_image is not None and result.f_std_per_image is not None:
            for k, (f, s) in enumerate(zip(result.f_per_image, result.f_std_per_image)):
                lines.append(f"  image {k}: f = {f:.1f} +- {s:.1f} px")
        if ground_truth is not None:
            Kt = np.asarray(ground_truth, dtype=np.float64)
            ft = 0.5 * (Kt[0, 0] + Kt[1, 1])
            err = result.f - ft
            lines.append(f"ground truth: f = {ft:.1f} px; error {err:+.1f} px "
                         f"({100 * err / ft:+.2f} %, {abs(err) / std:.1f} std)")
    lines.append(f"reason: {result.reason}")
    if result.prior_focal is not None:
        src = result.prior_focal_source or "prior"
        line = f"{src} focal: {result.prior_focal:.1f} px"
        if result and result.f:
            line += f" ({100 * (result.prior_focal / result.f - 1):+.1f} % from the estimate)"
        lines.append(line)
    elif any(e.get("focal_px") for e in result.exif):
        fs = [e["focal_px"] for e in result.exif if e.get("focal_px")]
        line = f"EXIF focal (comparison only): {float(np.median(fs)):.1f} px"
        if result and result.f:
            line += f" ({100 * (float(np.median(fs)) / result.f - 1):+.1f} % from the estimate)"
        lines.append(line)
    if result.pairs:
        lines.append("pairs:")
        for p in result.pairs:
            head = f"  ({p.i}, {p.j}) {p.num_matches:5d} matches {p.num_inliers:5d} inliers " \
                   f"{p.configuration.value:17s}"
            if p.used and p.f is not None:
                unc = f" +- {p.f_std:6.1f}" if p.f_std is not None else " " * 10
                lines.append(f"{head} f = {p.f:8.1f}{unc} px  [{p.method}]")
            elif p.used:
                lines.append(f"{head} [{p.method}]")
            else:
                lines.append(f"{head} rejected: {p.rejected}")
    return "\n".join(lines)
