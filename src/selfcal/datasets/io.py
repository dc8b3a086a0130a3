"""Correspondence and calibration I/O: tables, match files, COLMAP and OpenCV camera files.

Formats
-------
* Tables: whitespace or comma separated numbers, ``#`` comments, the same count on every
  line; :func:`parse_table` is the one parser (its errors give the line number), and it
  refuses ``nan`` and ``inf``.
* Matches: one correspondence per line, ``x1 y1 x2 y2`` in pixels, as read by
  :func:`load_matches` and written by :func:`save_matches`.
* Matrices: 3x3 matrices as blocks of three lines of three numbers, or one line of nine
  numbers each, row-major (:func:`load_matrices`); intrinsics (:func:`load_intrinsics`).
* COLMAP: ``cameras.txt`` with one ``PINHOLE`` (fx, fy, cx, cy) or ``SIMPLE_PINHOLE``
  (f, cx, cy) camera per K (:func:`write_colmap_cameras`), or the same as options of
  COLMAP's feature extractor (:func:`colmap_camera_arguments`). COLMAP's pixel convention
  puts the centre of the top-left pixel at (0.5, 0.5); selfcal's (and OpenCV's) at (0, 0).
  ``pixel_centers=True`` adds 0.5 px to the principal point.
* OpenCV: a FileStorage YAML file with ``camera_matrix`` and ``distortion_coefficients``
  (:func:`write_opencv_camera`).

Every writer validates K first (finite, K22 != 0, positive focal lengths) and writes
atomically: a temporary file in the same folder, then a rename (:func:`atomic_output`).
"""

from __future__ import annotations

import os
import secrets
from collections.abc import Iterator, Sequence
from contextlib import contextmanager, suppress
from pathlib import Path
from typing import Any

import numpy as np
from scipy.linalg import rq

from ..errors import InputError
from ..validation import as_matrix, as_point_pair

__all__ = [
    "atomic_output",
    "check_output_path",
    "colmap_camera",
    "colmap_camera_arguments",
    "decompose_projection",
    "load_intrinsics",
    "load_matches",
    "load_matrices",
    "load_table",
    "opencv_points",
    "parse_table",
    "read_text",
    "require_file",
    "save_matches",
    "write_colmap_cameras",
    "write_opencv_camera",
    "write_text_atomic",
]


def require_file(path: str | Path, what: str) -> Path:
    """``Path(path)`` if it is an existing file, else :class:`InputError` naming ``what``."""
    p = Path(path)
    if not p.is_file():
        raise InputError(f"{what}: no such file {str(p)!r}")
    return p


def read_text(path: str | Path, what: str) -> str:
    """The text of an existing file; :class:`InputError` if it is missing, unreadable or not
    UTF-8 text (a binary file, say)."""
    p = require_file(path, what)
    try:
        return p.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise InputError(f"{what}: {str(p)!r} is not a text file (not UTF-8)") from None
    except OSError as exc:
        raise InputError(f"{what}: could not read {str(p)!r} ({exc.strerror or exc})") from None


def parse_table(text: str, what: str = "table", source: str = "", *,
                columns: int | Sequence[int] | None = None,
                finite: bool = True) -> np.ndarray:
    """Parse a whitespace/comma separated numeric table (``#`` starts a comment).

    The one table parser of selfcal: matches, matrices, cameras and tracks files all go
    through it, so every error names the line it found.

    Parameters
    ----------
    text : str
        The file's text.
    what : str
        Name used in error messages (e.g. ``"--matches"``).
    source : str
        Where the text came from (a path), quoted in error messages.
    columns : int or sequence of int, optional
        The allowed numbers per line; default: any, but the same on every line.
    finite : bool
        Refuse ``nan`` and ``inf`` entries (default): no data selfcal reads may hold them.

    Returns
    -------
    ndarray of shape (rows, columns), float64

    Raises
    ------
    InputError
        No numbers, a non-number, a non-finite number or a line of the wrong length; the
        message gives the line number (1-based).
    """
    where = f" of {source!r}" if source else ""
    allowed = None if columns is None else (
        (columns,) if isinstance(columns, int) else tuple(columns))
    rows: list[list[float]] = []
    width: int | None = None
    for lineno, line in enumerate(text.splitlines(), start=1):
        fields = line.split("#", 1)[0].replace(",", " ").split()
        if not fields:
            continue
        try:
            values = [float(v) for v in fields]
        except ValueError:
            bad = next(v for v in fields if not _is_float(v))
            raise InputError(f"{what}: line {lineno}{where}: expected numbers, got "
                             f"{bad!r}") from None
        if finite and not all(np.isfinite(values)):
            bad = next(v for v, x in zip(fields, values) if not np.isfinite(x))
            raise InputError(f"{what}: line {lineno}{where}: expected finite numbers, got "
                             f"{bad!r}")
        n = len(values)
        if allowed is not None and n not in allowed:
            want = " or ".join(str(c) for c in allowed)
            raise InputError(f"{what}: line {lineno}{where}: expected {want} numbers, got {n}")
        if width is None:
            width = n
        elif n != width:
            raise InputError(f"{what}: line {lineno}{where}: expected {width} numbers like the "
                             f"lines before it, got {n}")
        rows.append(values)
    if not rows:
        raise InputError(f"{what}: no numbers in {source!r}" if source else
                         f"{what}: no numbers")
    return np.array(rows, dtype=np.float64)


def _is_float(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def load_table(path: str | Path, what: str = "table", *,
               columns: int | Sequence[int] | None = None) -> np.ndarray:
    """A numeric table file (see :func:`parse_table`) as a 2-D float array.

    Raises
    ------
    InputError
        If the file is missing or not text, or :func:`parse_table` refuses it.
    """
    return parse_table(read_text(path, what), what, str(path), columns=columns)


def load_matrices(path: str | Path, what: str = "matrices") -> np.ndarray:
    """3x3 matrices from a file: one per three lines of three numbers, or one per line of nine
    numbers (row-major). Returns an (N, 3, 3) array.

    Raises
    ------
    InputError
        A malformed table, or a number of lines of three that is not a multiple of three.
    """
    arr = load_table(path, what, columns=(3, 9))
    if arr.shape[1] == 3 and arr.shape[0] % 3 != 0:
        raise InputError(f"{what}: expected lines of 9 numbers or blocks of 3 lines of 3 "
                         f"numbers in {str(path)!r}, got {arr.shape[0]} lines of 3")
    return arr.reshape(-1, 3, 3)


def load_matches(path: str | Path, what: str = "matches") -> tuple[np.ndarray, np.ndarray]:
    """Read correspondences ``x1 y1 x2 y2`` (one per line) as two (N, 2) pixel arrays.

    Raises
    ------
    InputError
        If the file is missing or a line does not hold four finite numbers (the message
        names the line).
    """
    arr = load_table(path, what, columns=4)
    return arr[:, :2].copy(), arr[:, 2:].copy()


def save_matches(path: str | Path, x1: np.ndarray, x2: np.ndarray) -> Path:
    """Write correspondences as ``x1 y1 x2 y2`` lines (the format of :func:`load_matches`).

    Points may be (N, 2) or OpenCV's (N, 1, 2). The file is written atomically.
    """
    a, b = as_point_pair(opencv_points(x1), opencv_points(x2), 1)
    header = "# x1 y1 x2 y2 (pixels, origin top-left)\n"
    body = "".join(f"{u:.6f} {v:.6f} {s:.6f} {t:.6f}\n" for (u, v), (s, t) in zip(a, b))
    return write_text_atomic(path, header + body)


def opencv_points(x: Any) -> Any:
    """OpenCV's ``(N, 1, 2)`` point layout as ``(N, 2)``; anything else unchanged."""
    shape = np.shape(x)
    if len(shape) == 3 and shape[1] == 1:
        return np.reshape(x, (shape[0], shape[2]))
    return x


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
    P = as_matrix(P, "P", (3, 4))
    top = float(np.abs(P).max())
    if top == 0.0:
        raise InputError("P: expected a finite camera (det P[:, :3] != 0), got zeros")
    P = P / top  # any scale: the decomposition is scale-free
    M = P[:, :3]
    d = np.linalg.det(M)
    if abs(d) < 1e-12:  # relative to |P| = 1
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


# -------------------------------------------------------------------------------- writers
@contextmanager
def atomic_output(path: str | Path) -> Iterator[Path]:
    """Write a file all at once: yield a temporary path beside ``path``, then rename it.

    The temporary file is in the same folder (so the final ``os.replace`` is atomic: a
    reader sees the old file or the new one, never half of one) and is removed if the
    body raises.
    """
    target = Path(path)
    folder = target.parent if str(target.parent) else Path(".")
    while True:
        tmp = folder / f".{target.name}.{secrets.token_hex(4)}.tmp"
        try:  # mode 0o666 less the umask, as a plain open() would give
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
            break
        except FileExistsError:
            continue
    os.close(fd)
    try:
        if target.is_file():  # keep the permissions of the file being replaced
            os.chmod(tmp, target.stat().st_mode & 0o7777)
        yield tmp
        os.replace(tmp, target)
    except BaseException:
        with suppress(OSError):
            os.unlink(tmp)
        raise


def write_text_atomic(path: str | Path, text: str) -> Path:
    """Write ``text`` to ``path`` atomically (:func:`atomic_output`); returns the path."""
    with atomic_output(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)


def check_output_path(path: str | Path, what: str) -> Path:
    """Check, before any work, that ``path`` can be written: its folder exists and is
    writable, and it is not a folder itself.

    Raises
    ------
    InputError
        Naming ``what`` (e.g. ``"--colmap"``) and the reason.
    """
    p = Path(path)
    if p.is_dir():
        raise InputError(f"{what}: {str(p)!r} is a folder, expected a file name")
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        raise InputError(f"{what}: no such folder {str(parent)!r} for {str(p)!r}")
    if not os.access(parent, os.W_OK | os.X_OK) or (p.exists() and not os.access(p, os.W_OK)):
        raise InputError(f"{what}: cannot write {str(p)!r} (permission denied)")
    return p


def _intrinsics(matrix: object, what: str = "K") -> np.ndarray:
    """A finite pinhole K with K22 != 0, scaled to K22 = 1, positive focal lengths."""
    K = as_matrix(matrix, what)
    if not abs(K[2, 2]) > 0:
        raise InputError(f"{what}: expected K[2, 2] != 0, got {K[2, 2]!r}")
    K = K / K[2, 2]
    if not (np.all(np.isfinite(K)) and K[0, 0] > 0 and K[1, 1] > 0):
        raise InputError(f"{what}: expected finite, positive focal lengths, got "
                         f"fx = {K[0, 0]:g}, fy = {K[1, 1]:g}")
    if abs(K[1, 0]) + abs(K[2, 0]) + abs(K[2, 1]) > 1e-9 * K[0, 0]:
        raise InputError(f"{what}: expected an upper-triangular intrinsic matrix")
    return K


def _image_size(image_size: Sequence[float]) -> tuple[int, int]:
    try:
        w, h = (float(v) for v in image_size)
    except (TypeError, ValueError):
        raise InputError(f"image_size: expected (width, height), got {image_size!r}") from None
    if not (np.isfinite(w) and np.isfinite(h) and w >= 1 and h >= 1 and w == int(w)
            and h == int(h)):
        raise InputError(f"image_size: expected positive whole pixel counts, got "
                         f"{image_size!r}")
    return int(w), int(h)


def colmap_camera(K: np.ndarray, *, model: str = "auto", pixel_centers: bool = False,
                  distortion: Sequence[float] = ()) -> tuple[str, list[float]]:
    """COLMAP's camera model and parameters for a K (and radial distortion).

    Parameters
    ----------
    K : (3, 3) array
        Intrinsics in pixels (any scale); skew is not representable and must be ~0.
    model : {"auto", "PINHOLE", "SIMPLE_PINHOLE"}
        ``"auto"``: ``SIMPLE_PINHOLE`` (f, cx, cy) when ``fx == fy`` to 1e-9 relative, else
        ``PINHOLE`` (fx, fy, cx, cy).
    pixel_centers : bool
        Add 0.5 px to the principal point: COLMAP puts the centre of the top-left pixel at
        (0.5, 0.5), selfcal and OpenCV at (0, 0).
    distortion : sequence of float
        Radial coefficients on the normalized radius: ``(k1,)`` gives ``SIMPLE_RADIAL``
        (f, cx, cy, k1), ``(k1, k2)`` ``RADIAL`` (f, cx, cy, k1, k2); ``model`` is then
        ignored (both need ``fx == fy``).

    Returns
    -------
    (model, params)

    Raises
    ------
    InputError
        A non-finite K, K22 = 0, non-positive focal lengths, skew, an unknown model.
    """
    K = _intrinsics(K)
    if abs(K[0, 1]) > 1e-6 * K[0, 0]:
        raise InputError(f"K: COLMAP pinhole models have no skew, got K[0, 1] = {K[0, 1]:g}")
    fx, fy, cx, cy = (float(v) for v in (K[0, 0], K[1, 1], K[0, 2], K[1, 2]))
    if pixel_centers:
        cx, cy = cx + 0.5, cy + 0.5
    k = [float(v) for v in distortion]
    if k:
        if len(k) > 2 or not all(np.isfinite(k)):
            raise InputError(f"distortion: expected (k1,) or (k1, k2), finite, got {k}")
        if abs(fx - fy) > 1e-9 * fx:
            raise InputError("distortion: COLMAP's radial models have one focal length")
        return ("SIMPLE_RADIAL" if len(k) == 1 else "RADIAL"), [fx, cx, cy, *k]
    if model == "auto":
        model = "SIMPLE_PINHOLE" if abs(fx - fy) <= 1e-9 * fx else "PINHOLE"
    if model == "SIMPLE_PINHOLE":
        return model, [0.5 * (fx + fy), cx, cy]
    if model == "PINHOLE":
        return model, [fx, fy, cx, cy]
    raise InputError(f"model: expected 'auto', 'PINHOLE' or 'SIMPLE_PINHOLE', got {model!r}")


def colmap_camera_arguments(K: np.ndarray, *, model: str = "auto",
                            pixel_centers: bool = True, distortion: Sequence[float] = ()
                            ) -> str:
    """The camera as options of COLMAP's ``feature_extractor``.

    For example ``--ImageReader.camera_model SIMPLE_PINHOLE --ImageReader.camera_params
    565.0,256.0,192.0``; the principal point in COLMAP's convention by default (see
    :func:`colmap_camera`).
    """
    name, params = colmap_camera(K, model=model, pixel_centers=pixel_centers,
                                 distortion=distortion)
    return (f"--ImageReader.camera_model {name} "
            f"--ImageReader.camera_params {','.join(f'{v:.6g}' for v in params)}")


def write_colmap_cameras(path: str | Path, K: np.ndarray, image_size: Sequence[int], *,
                         model: str = "auto", camera_id: int = 1,
                         pixel_centers: bool = False, distortion: Sequence[float] = ()
                         ) -> Path:
    """Write a COLMAP ``cameras.txt`` with one pinhole camera per K.

    Parameters
    ----------
    path : str or Path
        Output file, written atomically (:func:`atomic_output`).
    K : (3, 3) or (N, 3, 3) array
        Intrinsics in pixels; several matrices give cameras ``camera_id``, ``camera_id + 1``,
        ... (one per image of a zoom sequence).
    image_size : (width, height)
        Image size in pixels.
    model : {"auto", "PINHOLE", "SIMPLE_PINHOLE"}
        See :func:`colmap_camera`.
    camera_id : int
        COLMAP id of the first camera.
    pixel_centers : bool
        Add 0.5 px to the principal point (COLMAP puts the top-left pixel centre at 0.5).
    distortion : sequence of float
        Radial coefficients shared by the cameras (see :func:`colmap_camera`).

    Returns
    -------
    Path of the file written.

    Raises
    ------
    InputError
        A non-finite or invalid K (K22 = 0, non-positive focal, skew), a bad image size;
        nothing is written then.
    """
    Ks = as_matrix(K, "K", batch=True)
    Ks = Ks[None] if Ks.ndim == 2 else Ks
    w, h = _image_size(image_size)
    rows = [colmap_camera(k, model=model, pixel_centers=pixel_centers, distortion=distortion)
            for k in Ks]
    lines = [
        "# Camera list with one line of data per camera:",
        "#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]",
        f"# Number of cameras: {len(rows)}",
    ]
    for k, (name, params) in enumerate(rows):
        lines.append(f"{int(camera_id) + k} {name} {w} {h} "
                     + " ".join(f"{v:.6f}" for v in params))
    return write_text_atomic(path, "\n".join(lines) + "\n")


def write_opencv_camera(path: str | Path, K: np.ndarray, image_size: Sequence[int], *,
                        per_image: Sequence[np.ndarray] | None = None,
                        distortion: Sequence[float] = ()) -> Path:
    """Write the camera as an OpenCV FileStorage YAML file (OpenCV's own writer).

    Nodes: ``camera_matrix`` (3x3), ``distortion_coefficients`` (1x5, OpenCV's
    ``(k1, k2, p1, p2, k3)``: the radial ``distortion`` ``(k1[, k2])`` on the normalized
    radius is the same convention, zeros for a pinhole),
    ``image_width``, ``image_height``, and with ``per_image`` also ``camera_matrices``
    (3N x 3, the K of every image stacked). OpenCV and selfcal share the pixel convention
    (centre of the top-left pixel at (0, 0)), so K is written unchanged. Read it back with
    ``cv2.FileStorage(path, cv2.FILE_STORAGE_READ).getNode("camera_matrix").mat()``.

    Raises
    ------
    InputError
        A non-finite or invalid K, a bad image size.
    ImportError
        Without OpenCV (``pip install "selfcal[images]"``).
    """
    K = _intrinsics(K)
    w, h = _image_size(image_size)
    stack = None if per_image is None else np.vstack([_intrinsics(k) for k in per_image])
    import cv2

    with atomic_output(path) as tmp:
        fs = cv2.FileStorage(str(tmp), cv2.FILE_STORAGE_WRITE | cv2.FILE_STORAGE_FORMAT_YAML)
        try:
            fs.write("image_width", w)
            fs.write("image_height", h)
            fs.write("camera_matrix", K)
            coeffs = np.zeros((1, 5))
            coeffs[0, :len(distortion)] = [float(v) for v in distortion][:2]
            fs.write("distortion_coefficients", coeffs)
            if stack is not None:
                fs.write("camera_matrices", stack)
        finally:
            fs.release()
    return Path(path)
