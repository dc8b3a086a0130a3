"""Images to correspondences: SIFT features, RootSIFT, ratio test with a mutual check.

OpenCV (``selfcal[images]``) is imported lazily, inside the functions that need it.

Coordinates are full-resolution pixels with the origin at the centre of the top-left pixel
(OpenCV's convention, and selfcal's). Large images are downscaled for detection and matching
only; keypoints are mapped back with ``x_full = (x_small + 0.5) / s - 0.5`` for the scale
factor ``s`` that :func:`cv2.resize` applied, so that downscaling never biases a principal point.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from ._native import captured_stderr, native_message

__all__ = [
    "Features",
    "Matches",
    "detect_features",
    "load_image",
    "match_features",
    "match_images",
]

#: Images whose longer side exceeds this many pixels are downscaled for feature detection.
DEFAULT_MAX_SIDE = 1024
#: Lowe's ratio test threshold (nearest / second-nearest descriptor distance).
DEFAULT_RATIO = 0.8
#: Default cap on the number of SIFT features per image (strongest first).
DEFAULT_MAX_FEATURES = 3000


def _cv2() -> Any:
    try:
        import cv2
    except ImportError:  # pragma: no cover - depends on the environment
        raise ImportError("the image pipeline needs OpenCV: pip install 'selfcal[images]'"
                          ) from None
    return cv2


@dataclass(frozen=True)
class Features:
    """Keypoints and descriptors of one image.

    Attributes
    ----------
    points : (N, 2) keypoint positions in full-resolution pixels.
    descriptors : (N, 128) float32 descriptors (RootSIFT when ``root_sift``).
    sizes : (N,) keypoint diameters in full-resolution pixels.
    responses : (N,) detector responses.
    image_size : (width, height) of the full-resolution image.
    scale : factor the image was resized by for detection (1.0 = not resized).
    root_sift : whether the descriptors are RootSIFT.
    """

    points: np.ndarray
    descriptors: np.ndarray = field(repr=False)
    sizes: np.ndarray = field(repr=False)
    responses: np.ndarray = field(repr=False)
    image_size: tuple[int, int]
    scale: float = 1.0
    root_sift: bool = True

    def __len__(self) -> int:
        return int(self.points.shape[0])


@dataclass(frozen=True)
class Matches:
    """Putative correspondences between two images (``x2^T F x1 = 0`` once F is fitted).

    Attributes
    ----------
    x1, x2 : (M, 2) matched positions in full-resolution pixels.
    index1, index2 : (M,) indices into the two :class:`Features`.
    scores : (M,) ratio of nearest to second-nearest descriptor distance, in [0, 1);
        smaller is more distinctive.
    distances : (M,) descriptor distances of the matches.
    """

    x1: np.ndarray
    x2: np.ndarray
    index1: np.ndarray
    index2: np.ndarray
    scores: np.ndarray
    distances: np.ndarray

    def __len__(self) -> int:
        return int(self.x1.shape[0])


def load_image(image: str | Path | np.ndarray, *, grayscale: bool = True) -> np.ndarray:
    """Read an image file (or pass an array through) as uint8, grayscale by default.

    Raises
    ------
    InputError
        If the file does not exist or OpenCV cannot decode it.
    """
    cv2 = _cv2()
    if isinstance(image, np.ndarray):
        img = image
        if img.ndim not in (2, 3) or img.size == 0 or (img.ndim == 3 and
                                                       img.shape[2] not in (1, 3, 4)):
            raise InputError(f"image: expected an (H, W), (H, W, 1), (H, W, 3) or (H, W, 4) "
                             f"array, got shape {img.shape}")
        if img.dtype.kind not in "uif":
            raise InputError(f"image: expected a real (integer or float) array, got dtype "
                             f"{img.dtype}")
        if img.dtype != np.uint8:
            a = img.astype(np.float64)
            if not np.all(np.isfinite(a)):
                raise InputError("image: expected finite pixel values, got NaN or inf")
            mx = float(a.max())
            a = a * (255.0 / mx if mx > 1.0 else 255.0)
            img = np.clip(a, 0, 255).astype(np.uint8)
        if img.ndim == 3 and img.shape[2] == 1:
            img = img[:, :, 0]
        if grayscale and img.ndim == 3:
            img = cv2.cvtColor(np.ascontiguousarray(img), cv2.COLOR_BGR2GRAY
                               if img.shape[2] == 3 else cv2.COLOR_BGRA2GRAY)
        return img
    if not isinstance(image, (str, Path)):
        raise InputError(f"image: expected a file path or an array, got "
                         f"{type(image).__name__}")
    p = Path(image)
    if not p.is_file():
        raise InputError(f"image: no such file {str(p)!r}")
    with captured_stderr() as native:
        img = cv2.imread(str(p), cv2.IMREAD_GRAYSCALE if grayscale else cv2.IMREAD_COLOR)
    said = native_message([ln for ln in native if "WARN" not in ln or "imread" not in ln])
    if img is None:
        raise InputError(f"image: could not read {str(p)!r} as an image"
                         + (f" ({said})" if said else ""))
    if said:  # decoded, but the decoder complained: a truncated or damaged file
        raise InputError(f"image: {str(p)!r} is damaged ({said})")
    return img


def _resize_for_detection(img: np.ndarray, max_side: int | None) -> tuple[np.ndarray, float]:
    cv2 = _cv2()
    h, w = img.shape[:2]
    if not max_side or max(h, w) <= max_side:
        return img, 1.0
    s = max_side / max(h, w)
    size = (max(1, round(w * s)), max(1, round(h * s)))
    small = cv2.resize(img, size, interpolation=cv2.INTER_AREA)
    # the effective factor per axis is size / original; use the x factor (they agree to 1 px)
    return small, size[0] / w


def detect_features(image: str | Path | np.ndarray, *, max_side: int | None = DEFAULT_MAX_SIDE,
                    max_features: int = DEFAULT_MAX_FEATURES, root_sift: bool = True,
                    contrast_threshold: float = 0.02) -> Features:
    """SIFT keypoints and descriptors, detected on a downscaled copy of large images.

    Parameters
    ----------
    image : path or array
        An image file or an (H, W[, C]) uint8 array (BGR when colour).
    max_side : int or None
        Downscale so that the longer side is at most this many pixels before detection
        (None: never). Keypoints are mapped back to full resolution.
    max_features : int
        Keep at most this many keypoints (strongest responses).
    root_sift : bool
        Apply RootSIFT (Arandjelovic and Zisserman 2012): L1-normalize, then square-root, so
        that Euclidean distance compares descriptors as the Hellinger kernel does.
    contrast_threshold : float
        SIFT's contrast threshold (OpenCV's default is 0.04; lower finds more features in
        low-texture images).

    Returns
    -------
    Features

    Raises
    ------
    InputError
        If the image cannot be read.
    """
    cv2 = _cv2()
    img = load_image(image)
    h, w = img.shape[:2]
    small, s = _resize_for_detection(img, max_side)
    sift = cv2.SIFT_create(nfeatures=int(max_features), contrastThreshold=contrast_threshold)
    kps, desc = sift.detectAndCompute(small, None)
    if desc is None or len(kps) == 0:
        return Features(points=np.zeros((0, 2)), descriptors=np.zeros((0, 128), np.float32),
                        sizes=np.zeros(0), responses=np.zeros(0), image_size=(w, h), scale=s,
                        root_sift=root_sift)
    pts = np.array([k.pt for k in kps], dtype=np.float64)
    sizes = np.array([k.size for k in kps], dtype=np.float64)
    resp = np.array([k.response for k in kps], dtype=np.float64)
    if s != 1.0:
        pts = (pts + 0.5) / s - 0.5
        sizes = sizes / s
    desc = desc.astype(np.float32)
    if root_sift:
        desc /= np.maximum(desc.sum(axis=1, keepdims=True), 1e-7)
        desc = np.sqrt(desc)
    return Features(points=pts, descriptors=desc, sizes=sizes, responses=resp,
                    image_size=(w, h), scale=s, root_sift=root_sift)


#: Rows of the descriptor similarity matrix computed at once (bounds memory to ~32 MB).
_CHUNK = 2048


def _knn2(d1: np.ndarray, d2: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                   np.ndarray]:
    """Nearest neighbours both ways by brute force, one matrix product per chunk of rows.

    ``|a - b|^2 = |a|^2 + |b|^2 - 2 a.b``: several times faster than OpenCV's BFMatcher with
    k=2 on 2 cores, and exact. Returns, for each row of ``d1``, the index of its nearest row
    of ``d2`` and the nearest and second-nearest distances, and for each row of ``d2`` the
    index of its nearest row of ``d1`` (for the mutual check, from the same products).
    """
    a = np.ascontiguousarray(d1, dtype=np.float32)
    b = np.ascontiguousarray(d2, dtype=np.float32)
    na = np.einsum("ij,ij->i", a, a)
    nb = np.einsum("ij,ij->i", b, b)
    n = len(a)
    idx = np.empty(n, dtype=np.int64)
    best = np.empty(n)
    second = np.full(n, np.inf)
    col_best = np.full(len(b), np.inf)
    col_idx = np.zeros(len(b), dtype=np.int64)
    rows = np.arange(min(n, _CHUNK))
    for start in range(0, n, _CHUNK):
        stop = min(n, start + _CHUNK)
        r = rows[: stop - start]
        d = a[start:stop] @ b.T
        d *= -2.0
        d += nb[None, :]
        d += na[start:stop, None]  # full squared distances
        j = np.argmin(d, axis=1)
        best[start:stop] = d[r, j]
        idx[start:stop] = j
        ci = np.argmin(d, axis=0)
        cv = d[ci, np.arange(d.shape[1])]
        better = cv < col_best
        col_best[better] = cv[better]
        col_idx[better] = ci[better] + start
        if d.shape[1] >= 2:
            d[r, j] = np.inf
            second[start:stop] = d.min(axis=1)
    best = np.sqrt(np.maximum(best, 0.0))
    second = np.sqrt(np.maximum(second, 0.0))
    return idx, best, second, col_idx


def match_features(f1: Features, f2: Features, *, ratio: float = DEFAULT_RATIO,
                   mutual: bool = True) -> Matches:
    """Match descriptors: nearest neighbour, Lowe's ratio test and a mutual check.

    Parameters
    ----------
    f1, f2 : Features
        Features of image 1 and image 2 (descriptors of the same kind).
    ratio : float in (0, 1]
        Keep a match when ``d_nearest < ratio * d_second`` (Lowe 2004 uses 0.8).
    mutual : bool
        Keep a match only when each feature is the other's nearest neighbour.

    Returns
    -------
    Matches
        Sorted by ``scores`` (most distinctive first).
    """
    if not (0.0 < ratio <= 1.0):
        raise InputError(f"ratio: expected a number in (0, 1], got {ratio!r}")
    if f1.root_sift != f2.root_sift:
        raise InputError("f1, f2: expected descriptors of the same kind (RootSIFT or SIFT)")
    empty = Matches(np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0, np.int64),
                    np.zeros(0, np.int64), np.zeros(0), np.zeros(0))
    if len(f1) == 0 or len(f2) == 0:
        return empty
    idx12, best12, second12, idx21 = _knn2(f1.descriptors, f2.descriptors)
    with np.errstate(divide="ignore", invalid="ignore"):
        score = np.where(second12 > 0, best12 / second12, 1.0)
    keep = (idx12 >= 0) & (score < ratio)
    if mutual:
        i1 = np.arange(len(f1))
        keep &= idx21[np.clip(idx12, 0, None)] == i1
    i1 = np.flatnonzero(keep)
    i2 = idx12[i1]
    # a feature of image 2 matched twice (possible without the mutual check): keep the best
    order = np.argsort(score[i1], kind="stable")
    i1, i2 = i1[order], i2[order]
    _, first = np.unique(i2, return_index=True)
    first = np.sort(first)
    i1, i2 = i1[first], i2[first]
    return Matches(x1=f1.points[i1].copy(), x2=f2.points[i2].copy(), index1=i1, index2=i2,
                   scores=score[i1], distances=best12[i1])


def match_images(image1: str | Path | np.ndarray, image2: str | Path | np.ndarray, *,
                 max_side: int | None = DEFAULT_MAX_SIDE, ratio: float = DEFAULT_RATIO,
                 mutual: bool = True, root_sift: bool = True,
                 max_features: int = DEFAULT_MAX_FEATURES) -> tuple[np.ndarray, np.ndarray,
                                                                     np.ndarray]:
    """Convenience: detect and match two images; returns ``(x1, x2, scores)``.

    ``x1``, ``x2`` are (N, 2) full-resolution pixels, ``scores`` the ratio-test values
    (smaller is better). See :func:`detect_features` and :func:`match_features`.
    """
    f1 = detect_features(image1, max_side=max_side, root_sift=root_sift,
                         max_features=max_features)
    f2 = detect_features(image2, max_side=max_side, root_sift=root_sift,
                         max_features=max_features)
    m = match_features(f1, f2, ratio=ratio, mutual=mutual)
    return m.x1, m.x2, m.scores


