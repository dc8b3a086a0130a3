"""selfcal undistort: write undistorted copies of images with a calibration from
`selfcal calibrate --json` (its K, camera_model and distortion), by OpenCV's remap. The
output images keep K: what a pinhole with the same focal length and principal point sees."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from ..datasets.io import atomic_output, read_text
from ..errors import InputError
from ..geometry import Camera
from ._common import EXIT_OK, require_extra

#: The image files ``undistort`` reads from a folder.
IMAGE_SUFFIXES = (".jpg", ".jpeg", ".png", ".tif", ".tiff", ".bmp")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("undistort", help="write undistorted copies of images",
                       description=__doc__,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("inputs", nargs="+", metavar="IMAGE", help="image files or folders")
    p.add_argument("--calibration", required=True, metavar="JSON",
                   help="the --json output of selfcal calibrate")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (created)")
    p.set_defaults(func=run)


def load_camera(path: str | Path) -> Camera:
    """The :class:`~selfcal.geometry.Camera` of a ``selfcal calibrate --json`` file."""
    try:
        data = json.loads(read_text(path, "calibration"))
    except json.JSONDecodeError as exc:
        raise InputError(f"calibration: {str(path)!r} is not JSON ({exc.msg})") from None
    K = data.get("K") if isinstance(data, dict) else None
    if K is None:
        raise InputError(f"calibration: {str(path)!r} has no K (status "
                         f"{data.get('status') if isinstance(data, dict) else None})")
    K = np.asarray(K, dtype=np.float64)
    if K.shape != (3, 3):
        raise InputError(f"calibration: K must be 3x3, got shape {K.shape}")
    model = data.get("camera_model", "SIMPLE_PINHOLE")
    dist = tuple(float(v) for v in data.get("distortion", ()) or ())
    return Camera(model, float(K[0, 0]), float(K[0, 2]), float(K[1, 2]), dist)


def _images(inputs: list[str]) -> list[Path]:
    out: list[Path] = []
    for name in inputs:
        p = Path(name)
        if p.is_dir():
            out += sorted(q for q in p.iterdir() if q.suffix.lower() in IMAGE_SUFFIXES)
        elif p.is_file():
            out.append(p)
        else:
            raise InputError(f"{name}: no such file or folder")
    if not out:
        raise InputError("no images to undistort")
    return out


def run(args: argparse.Namespace) -> int:
    require_extra("cv2", "undistort")
    import cv2

    cam = load_camera(args.calibration)
    images = _images(list(args.inputs))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    K = cam.K
    coeffs = cam.opencv_coefficients()
    for path in images:
        img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        if img is None:
            raise InputError(f"{path}: not an image OpenCV can read")
        if cam.model == "DIVISION":
            # the exact inverse map: each output (pinhole) pixel's distorted source pixel
            h, w = img.shape[:2]
            gx, gy = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
            n = (np.column_stack([gx.ravel(), gy.ravel()]) - [cam.cx, cam.cy]) / cam.f
            src = cam.distort(n) * cam.f + [cam.cx, cam.cy]
            mx = src[:, 0].reshape(h, w).astype(np.float32)
            my = src[:, 1].reshape(h, w).astype(np.float32)
            result = cv2.remap(img, mx, my, cv2.INTER_LINEAR)
        else:
            result = cv2.undistort(img, K, coeffs)
        target = out / path.name
        with atomic_output(target) as tmp:
            ok, buf = cv2.imencode(path.suffix or ".png", result)
            if not ok:
                raise InputError(f"{target}: OpenCV cannot write this format")
            tmp.write_bytes(buf.tobytes())
        print(target)
    return EXIT_OK
