"""The example shipped inside the package: three Merton College I photographs.

``selfcal calibrate`` with no arguments runs on these. They are the Oxford VGG "Merton College
I" images (see ``SOURCE.txt`` beside them for the attribution), downscaled by
:data:`EXAMPLE_SCALE` with :func:`cv2.resize` (``INTER_AREA``) and stored as JPEG, with the
ground-truth intrinsics of every view (RQ decomposition of the VGG cameras) transformed to the
stored resolution in ``ground_truth.json``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from ..errors import InputError
from .loaders import load_merton

__all__ = [
    "EXAMPLE_SCALE",
    "ExampleGroundTruth",
    "build_example",
    "example_dir",
    "example_ground_truth",
    "example_images",
    "scale_intrinsics",
]

#: Factor by which the 1024x768 originals were downscaled for the bundled copy.
EXAMPLE_SCALE = 0.5
#: JPEG quality of the bundled copy.
EXAMPLE_JPEG_QUALITY = 90
_NAMES = ("001.jpg", "002.jpg", "003.jpg")


def example_dir() -> Path:
    """Folder of the bundled example (``selfcal/data/merton`` inside the installed package)."""
    root = resources.files("selfcal") / "data" / "merton"
    path = Path(str(root))
    if not path.is_dir():
        raise InputError(f"the bundled example is missing: no folder {str(path)!r} "
                         "(a broken installation?)")
    return path


def example_images() -> list[Path]:
    """Paths of the three bundled Merton College I photographs, in view order."""
    folder = example_dir()
    paths = [folder / n for n in _NAMES]
    missing = [str(p) for p in paths if not p.is_file()]
    if missing:
        raise InputError(f"the bundled example is incomplete: missing {', '.join(missing)}")
    return paths


@dataclass(frozen=True)
class ExampleGroundTruth:
    """Ground truth of the bundled example at its stored resolution.

    Attributes
    ----------
    K : (3, 3, 3) intrinsics of each view (RQ of the VGG cameras, rescaled).
    image_size : (width, height) of the stored images.
    scale : factor applied to the 1024x768 originals.
    source : attribution text.
    """

    K: np.ndarray
    image_size: tuple[int, int]
    scale: float
    source: str = ""

    @property
    def focal(self) -> float:
        """Mean of fx and fy over the views (what a shared-focal estimate is compared with)."""
        return float(np.mean(self.K[:, [0, 1], [0, 1]]))

    @property
    def focal_range(self) -> tuple[float, float]:
        f = self.K[:, [0, 1], [0, 1]]
        return float(f.min()), float(f.max())

    @property
    def principal_point(self) -> tuple[float, float]:
        """Mean principal point over the views."""
        c = self.K[:, :2, 2].mean(axis=0)
        return float(c[0]), float(c[1])


def example_ground_truth() -> ExampleGroundTruth:
    """Ground-truth intrinsics of the bundled example (see :class:`ExampleGroundTruth`)."""
    folder = example_dir()
    gt_path = folder / "ground_truth.json"
    if not gt_path.is_file():
        raise InputError(f"the bundled example is incomplete: missing {str(gt_path)!r}")
    data = json.loads(gt_path.read_text())
    src = folder / "SOURCE.txt"
    return ExampleGroundTruth(K=np.array(data["K"], dtype=np.float64),
                              image_size=(int(data["image_size"][0]),
                                          int(data["image_size"][1])),
                              scale=float(data["scale"]),
                              source=src.read_text() if src.is_file() else "")


def scale_intrinsics(K: np.ndarray, scale: float) -> np.ndarray:
    """K of an image resized by ``scale`` (pixel centres at integer coordinates).

    With the origin at the centre of the top-left pixel, resizing maps
    ``x' = scale * (x + 0.5) - 0.5``, so ``f' = scale * f`` and
    ``c' = scale * (c + 0.5) - 0.5``.
    """
    K = np.asarray(K, dtype=np.float64) / np.asarray(K, dtype=np.float64)[..., 2:3, 2:3]
    S = np.array([[scale, 0.0, 0.5 * scale - 0.5], [0.0, scale, 0.5 * scale - 0.5],
                  [0.0, 0.0, 1.0]])
    out = S @ K
    return out / out[..., 2:3, 2:3]


def build_example(out_dir: str | Path, root: str | Path | None = None,
                  scale: float = EXAMPLE_SCALE, quality: int = EXAMPLE_JPEG_QUALITY) -> Path:
    """Regenerate the bundled example from ``../shared/data`` (how it was made).

    Writes the three downscaled JPEGs, ``ground_truth.json`` (K per view at the stored
    resolution) and ``SOURCE.txt`` (the data set's attribution plus a note on the
    processing) into ``out_dir``.
    """
    import cv2


    m = load_merton(root)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    size = None
    for src, name in zip(m.images, _NAMES):
        img = cv2.imread(str(src), cv2.IMREAD_COLOR)
        if img is None:
            raise InputError(f"image: could not read {str(src)!r}")
        h, w = img.shape[:2]
        size = (round(w * scale), round(h * scale))
        small = cv2.resize(img, size, interpolation=cv2.INTER_AREA)
        cv2.imwrite(str(out / name), small, [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
    assert size is not None
    K = scale_intrinsics(m.K, scale)
    gt = {"description": ("Ground-truth intrinsics of each view: RQ decomposition of the VGG "
                          "camera matrices 2D/00N.P (positive diagonal, K33 = 1), transformed "
                          "to the stored resolution by x' = s (x + 0.5) - 0.5."),
          "image_size": list(size), "scale": scale, "original_size": list(m.image_size),
          "K": (np.round(K, 4) + 0.0).tolist(),
          "focal_mean": round(float(np.mean(K[:, [0, 1], [0, 1]])), 4)}
    (out / "ground_truth.json").write_text(json.dumps(gt, indent=2) + "\n")
    note = (f"\nBundled copy: the three images downscaled by {scale:g} to {size[0]}x{size[1]} "
            f"(OpenCV INTER_AREA), JPEG quality {quality}; ground_truth.json holds K of each "
            "view at that resolution. Regenerate with "
            "selfcal.datasets.example.build_example(folder).\n")
    (out / "SOURCE.txt").write_text(m.source.rstrip("\n") + "\n" + note)
    return out
