"""Focal length from EXIF (Pillow): a prior and a comparison, never a silent substitute.

The focal length in pixels is derived, in this order of preference, from

1. ``FocalLength`` (mm) and the sensor resolution tags ``FocalPlaneXResolution`` /
   ``FocalPlaneResolutionUnit`` (pixels per unit on the sensor, at the EXIF image width):
   ``f_px = f_mm * FocalPlaneXResolution / unit_mm`` scaled to the actual image width;
2. ``FocalLengthIn35mmFilm`` and the image diagonal (CIPA DC-008: the 35 mm equivalent is
   defined on the diagonal of a 36 x 24 mm frame, 43.27 mm):
   ``f_px = f35 * diagonal_px / 43.27``;

and is None when neither is present. The sensor width in mm is reported when derivable
(``width_px / pixels_per_mm``, or ``36 * f_mm / f35`` scaled by the aspect ratio).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import InputError

__all__ = ["ExifInfo", "read_exif"]

#: Diagonal of the 36 x 24 mm "full frame", mm.
FULL_FRAME_DIAGONAL_MM = math.hypot(36.0, 24.0)
#: EXIF FocalPlaneResolutionUnit -> millimetres per unit (2 = inch, 3 = cm, 4 = mm, 5 = um).
_UNIT_MM = {1: 25.4, 2: 25.4, 3: 10.0, 4: 1.0, 5: 1e-3}

_TAG_MAKE = 0x010F
_TAG_MODEL = 0x0110
_TAG_ORIENTATION = 0x0112
_IFD_EXIF = 0x8769
_TAG_FOCAL = 0x920A
_TAG_FOCAL_35 = 0xA405
_TAG_FP_XRES = 0xA20E
_TAG_FP_UNIT = 0xA210
_TAG_EXIF_WIDTH = 0xA002


@dataclass(frozen=True)
class ExifInfo:
    """What EXIF says about the lens and sensor of one image.

    Attributes
    ----------
    path : str
    image_size : (width, height) of the stored pixels.
    make, model : camera maker and model, or None.
    focal_mm : lens focal length in mm, or None.
    focal_35mm : 35 mm-equivalent focal length in mm, or None.
    sensor_width_mm : sensor width in mm when derivable, else None.
    focal_px : focal length in pixels of this image when derivable, else None.
    source : how ``focal_px`` was derived (``"focal plane resolution"``,
        ``"35 mm equivalent"``) or a sentence saying why it could not be.
    """

    path: str
    image_size: tuple[int, int]
    make: str | None = None
    model: str | None = None
    focal_mm: float | None = None
    focal_35mm: float | None = None
    sensor_width_mm: float | None = None
    focal_px: float | None = None
    source: str = ""

    def __bool__(self) -> bool:
        return self.focal_px is not None

    def as_dict(self) -> dict[str, Any]:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


def _num(value: Any) -> float | None:
    """EXIF rationals (IFDRational, (num, den) tuples) and numbers -> positive float or None."""
    if value is None:
        return None
    try:
        if isinstance(value, tuple) and len(value) == 2:
            v = float(value[0]) / float(value[1]) if value[1] else None
        else:
            v = float(value)
    except (TypeError, ValueError, ZeroDivisionError):
        return None
    if v is None or not math.isfinite(v) or v <= 0:
        return None
    return v


def _text(value: Any) -> str | None:
    if value is None:
        return None
    s = str(value).strip().strip("\x00").strip()
    return s or None


def read_exif(path: str | Path) -> ExifInfo:
    """Read make, model, focal length and (when derivable) the focal length in pixels.

    Parameters
    ----------
    path : str or Path
        An image file (JPEG, TIFF, ...; formats without EXIF give an info with no focal).

    Returns
    -------
    ExifInfo
        Truthy when ``focal_px`` could be derived. Image sizes are the stored pixel sizes; an
        EXIF orientation of 5-8 (a 90 degree rotation) does not change the focal length in
        pixels because both axes of the sensor have the same pitch.

    Raises
    ------
    InputError
        If the file is missing or is not an image Pillow can open.
    """
    p = Path(path)
    if not p.is_file():
        raise InputError(f"image: no such file {str(p)!r}")
    try:
        from PIL import Image
    except ImportError:  # pragma: no cover - pillow is in the images extra
        return ExifInfo(path=str(p), image_size=(0, 0), source="Pillow is not installed")
    try:
        with Image.open(p) as im:
            w, h = (int(v) for v in im.size)
            exif = im.getexif()
            sub = exif.get_ifd(_IFD_EXIF) if exif else {}
    except OSError as exc:
        raise InputError(f"image: could not read {str(p)!r} ({exc})") from None

    def tag(t: int) -> Any:
        if t in sub:
            return sub[t]
        return exif.get(t) if exif else None

    make = _text(tag(_TAG_MAKE))
    model = _text(tag(_TAG_MODEL))
    f_mm = _num(tag(_TAG_FOCAL))
    f35 = _num(tag(_TAG_FOCAL_35))
    xres = _num(tag(_TAG_FP_XRES))
    unit = tag(_TAG_FP_UNIT)
    exif_w = _num(tag(_TAG_EXIF_WIDTH))
    sensor_w: float | None = None
    focal_px: float | None = None
    source = ""
    try:
        unit_mm = _UNIT_MM.get(int(unit), 25.4) if unit is not None else 25.4
    except (TypeError, ValueError):
        unit_mm = 25.4
    if f_mm is not None and xres is not None:
        px_per_mm = xres / unit_mm  # at the EXIF (original) width
        ref_w = exif_w if exif_w else float(w)
        sensor_w = ref_w / px_per_mm
        focal_px = f_mm * px_per_mm * (w / ref_w)
        source = "focal plane resolution"
    if focal_px is None and f35 is not None:
        focal_px = f35 * math.hypot(w, h) / FULL_FRAME_DIAGONAL_MM
        source = "35 mm equivalent"
        if f_mm is not None and sensor_w is None:
            # crop factor on the diagonal: sensor diagonal = 43.27 * f_mm / f35
            diag_mm = FULL_FRAME_DIAGONAL_MM * f_mm / f35
            sensor_w = diag_mm * w / math.hypot(w, h)
    if focal_px is None:
        if f_mm is not None:
            source = ("EXIF gives the focal length in mm but no sensor size or 35 mm "
                      "equivalent, so it cannot be converted to pixels")
        else:
            source = "no focal length in EXIF"
    return ExifInfo(path=str(p), image_size=(w, h), make=make, model=model, focal_mm=f_mm,
                    focal_35mm=f35, sensor_width_mm=sensor_w, focal_px=focal_px,
                    source=source)
