"""Correspondence and calibration I/O: match files, intrinsics files, COLMAP ``cameras.txt``.

Formats
-------
* Matches: one correspondence per line, ``x1 y1 x2 y2`` in pixels (whitespace or commas,
  ``#`` comments), as read by :func:`load_matches` and written by :func:`save_matches`.
* Intrinsics: a 3x3 matrix as three lines of three numbers (:func:`load_intrinsics`).
* COLMAP: ``cameras.txt`` with one ``PINHOLE`` (fx, fy, cx, cy) or ``SIMPLE_PINHOLE``
  (f, cx, cy) camera (:func:`write_colmap_cameras`). COLMAP's pixel convention puts the
  centre of the top-left pixel at (0.5, 0.5); selfcal's (and OpenCV's) at (0, 0). The writer
  adds 0.5 px to the principal point when ``pixel_centers=True`` (the default is to write the
  numbers unchanged, as most tools that emit cameras.txt do).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..validation import as_matrix, as_point_pair

__all__ = [
    "decompose_projection",
    "load_intrinsics",
    "load_matches",
    "load_table",
    "save_matches",
    "write_colmap_cameras",
]


def require_file(path: str | Path, what: str) -> Path:
    """``Path(path)`` if it is an existing file, else :class:`InputError` naming ``what``."""
    p = Path(path)
    if not p.is_file():
        raise InputError(f"{what}: no such file {str(p)!r}")
    return p


def load_table(path: str | Path, what: str = "table") -> np.ndarray:
    """A whitespace/comma separated numeric table (``#`` comments) as a 2-D float array.

    Parameters
    ----------
    path : str or Path
        The text file.
    what : str
        Name used in error messages.

    Returns
    -------
    ndarray of shape (rows, columns)

    Raises
    ------
    InputError
        If the file is missing, holds non-numbers or rows of unequal length.
    """
    p = require_file(path, what)
    try:
        text = p.read_text().replace(",", " ")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{what}: could not read {str(p)!r} ({exc})") from None
    rows = [line.split("#")[0].split() for line in text.splitlines()]
    rows = [r for r in rows if r]
    if not rows:
        raise InputError(f"{what}: no numbers in {str(p)!r}")
    if len({len(r) for r in rows}) != 1:
        raise InputError(f"{what}: expected rows of equal length in {str(p)!r}")
    try:
        return np.array([[float(v) for v in r] for r in rows], dtype=np.float64)
    except ValueError as exc:
        raise InputError(f"{what}: could not read numbers from {str(p)!r} ({exc})") from None


def load_matches(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Read correspondences ``x1 y1 x2 y2`` (one per line) as two (N, 2) pixel arrays.

    Raises
    ------
    InputError
        If the file is missing or a line does not hold four numbers.
    """
    arr = load_table(path, "matches")
    if arr.shape[1] != 4:
        raise InputError(
            f"matches: expected 4 numbers per line (x1 y1 x2 y2), got {arr.shape[1]} in {path!r}")
    return arr[:, :2].copy(), arr[:, 2:].copy()


def save_matches(path: str | Path, x1: np.ndarray, x2: np.ndarray) -> Path:
    """Write correspondences as ``x1 y1 x2 y2`` lines (the format of :func:`load_matches`)."""
    a, b = as_point_pair(x1, x2, 1)
    p = Path(path)
    header = "x1 y1 x2 y2 (pixels, origin top-left)"
    np.savetxt(p, np.hstack([a, b]), fmt="%.6f", header=header)
    return p


def load_intrinsics(path: str | Path) -> np.ndarray:
    """A 3x3 intrinsic matrix from a text file (three lines of three numbers, or nine numbers).

    The result is scaled so that ``K[2, 2] = 1``.
    """
    arr = load_table(path, "K")
    if arr.size != 9:
        raise InputError(f"K: expected 9 numbers in {str(path)!r}, got {arr.size}")
    K = arr.reshape(3, 3)
    if abs(K[2, 2]) < 1e-300:
        raise InputError(f"K: expected K[2, 2] != 0 in {str(path)!r}")
    return K / K[2, 2]


def decompose_projection(P: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``P ~ K [R | t]`` by RQ decomposition: K upper triangular, positive diagonal, K33 = 1.

    Parameters
    ----------
    P : (3, 4) array
        A finite camera, any scale and sign.

    Returns
    -------
    K : (3, 3) intrinsics with positive diagonal and ``K[2, 2] = 1``.
    R : (3, 3) rotation (det +1), world to camera.
    t : (3,) translation, so that ``X_cam = R X_world + t``.

    Notes
    -----
    The sign of P is chosen so that ``det(P[:, :3]) > 0``; then flipping the signs of the RQ
    factors to make K's diagonal positive leaves ``det R = +1``.
    """
    from scipy.linalg import rq

    P = as_matrix(P, "P", (3, 4))
    M = P[:, :3]
    d = np.linalg.det(M)
    if abs(d) < 1e-300:
        raise InputError("P: expected a finite camera (det P[:, :3] != 0)")
    if d < 0:
        P = -P
        M = -M
    K, R = rq(M)
    D = np.diag(np.sign(np.diag(K)))
    K = K @ D
    R = D @ R
    scale = K[2, 2]
    t = np.linalg.solve(K, P[:, 3])
    return K / scale, R, t


def write_colmap_cameras(path: str | Path, K: np.ndarray, image_size: Sequence[int], *,
                         model: str = "auto", camera_id: int = 1,
                         pixel_centers: bool = False) -> Path:
    """Write a COLMAP ``cameras.txt`` with one pinhole camera.

    Parameters
    ----------
    path : str or Path
        Output file.
    K : (3, 3) array
        Intrinsics in pixels (``K[2, 2] = 1``); skew is not representable and must be ~0.
    image_size : (width, height)
        Image size in pixels.
    model : {"auto", "PINHOLE", "SIMPLE_PINHOLE"}
        ``"auto"`` writes ``SIMPLE_PINHOLE`` when ``fx == fy`` (to 1e-9 relative), else
        ``PINHOLE``.
    camera_id : int
        COLMAP camera id.
    pixel_centers : bool
        Add 0.5 px to the principal point (COLMAP puts the top-left pixel centre at 0.5).

    Returns
    -------
    Path of the file written.
    """
    K = as_matrix(K, "K")
    K = K / K[2, 2]
    if abs(K[0, 1]) > 1e-6 * K[0, 0]:
        raise InputError(f"K: COLMAP pinhole models have no skew, got K[0, 1] = {K[0, 1]:g}")
    w, h = (int(v) for v in image_size)
    fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
    if pixel_centers:
        cx, cy = cx + 0.5, cy + 0.5
    if model == "auto":
        model = "SIMPLE_PINHOLE" if abs(fx - fy) <= 1e-9 * fx else "PINHOLE"
    if model == "SIMPLE_PINHOLE":
        params = [0.5 * (fx + fy), cx, cy]
    elif model == "PINHOLE":
        params = [fx, fy, cx, cy]
    else:
        raise InputError(f"model: expected 'auto', 'PINHOLE' or 'SIMPLE_PINHOLE', got {model!r}")
    lines = [
        "# Camera list with one line of data per camera:",
        "#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]",
        "# Number of cameras: 1",
        f"{camera_id} {model} {w} {h} " + " ".join(f"{v:.6f}" for v in params),
    ]
    p = Path(path)
    p.write_text("\n".join(lines) + "\n")
    return p
