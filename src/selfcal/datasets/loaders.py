"""Loaders for the real image sets with ground truth in ``../shared/data``.

Each loader returns a frozen dataclass of plain numpy arrays and :class:`~pathlib.Path` objects
and raises :class:`~selfcal.errors.InputError` when a file it needs is missing or malformed
(never a decoding, parsing or key error). The folder is
found by :func:`shared_data_dir` (``$SELFCAL_SHARED_DATA``, else ``../shared/data`` beside the
repository) unless ``root`` is passed. Pixel origin: top-left, x right, y down.

See ``../shared/data/MANIFEST.md`` and each folder's ``SOURCE.txt`` for origin and
attribution; only the Merton and Middlebury sets may be redistributed.
"""

from __future__ import annotations

import os
import zipfile
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..geometry import rotation_from_axis_angle
from ..validation import as_rng
from .io import decompose_projection, load_intrinsics, load_table, read_text, require_file

__all__ = [
    "ChessboardSequence",
    "MertonCollege",
    "SceauxCastle",
    "StereoPair",
    "TempleRing",
    "TwoViewPair",
    "load_chessboard",
    "load_merton",
    "load_motorcycle",
    "load_sceaux",
    "load_temple_ring",
    "load_uzh_pair",
    "shared_data_dir",
]

#: Environment variable naming the shared data folder.
ENV_VAR = "SELFCAL_SHARED_DATA"

MERTON = "oxford-merton-college-1"
UZH_PAIR = "uzh-vamr-two-view-pair"
TEMPLE = "middlebury-templeSparseRing"
MOTORCYCLE = "skimage-middlebury2014-motorcycle"
CHESSBOARD = "uzh-vamr-chessboard-poses"
SCEAUX = "openmvg-sceaux-castle"

#: K of both views of the UZH pair (from the course exercise, see its SOURCE.txt).
UZH_K = np.array([[1379.74, 0.0, 760.35], [0.0, 1382.08, 503.41], [0.0, 0.0, 1.0]])
#: Calibration of the down-sampled Middlebury 2014 Motorcycle pair (scikit-image docstring).
MOTORCYCLE_CALIBRATION = {"f": 994.978, "cx_left": 311.193, "cx_right": 342.279,
                          "cy": 254.877, "baseline_mm": 193.001}


def _candidate_dirs() -> list[Path]:
    here = Path(__file__).resolve()
    # src/selfcal/datasets/loaders.py -> repo = parents[3]; ../shared/data beside the repo
    out = []
    for up in (3, 4):
        if len(here.parents) > up:
            out.append(here.parents[up].parent / "shared" / "data")
    out.append(Path.cwd().parent / "shared" / "data")
    return out


def shared_data_dir() -> Path | None:
    """The folder of real data sets, or None when it is absent.

    Looked up in this order: the environment variable ``SELFCAL_SHARED_DATA`` (used as given;
    None if it names no directory), then ``../shared/data`` beside the repository of this
    source tree, then ``../shared/data`` relative to the working directory.
    """
    env = os.environ.get(ENV_VAR)
    if env:
        p = Path(env).expanduser()
        return p if p.is_dir() else None
    for p in _candidate_dirs():
        if p.is_dir():
            return p
    return None


def _folder(root: str | Path | None, name: str) -> Path:
    """The folder of data set ``name``: ``root/name``, or ``root`` itself if it is that set."""
    base = Path(root) if root is not None else shared_data_dir()
    if base is None:
        raise InputError(
            f"{name}: the shared data folder was not found (set ${ENV_VAR} or pass root=)")
    if (base / name).is_dir():
        return base / name
    if base.is_dir() and base.name == name:
        return base
    raise InputError(f"{name}: no such data folder {str(base / name)!r}")


def _image_size(path: Path) -> tuple[int, int]:
    """(width, height) of an image file, read from its header with Pillow."""
    try:
        from PIL import Image
    except ImportError:  # pragma: no cover - pillow is in the images extra
        import cv2

        img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        if img is None:
            raise InputError(f"image: could not read {str(path)!r}") from None
        return int(img.shape[1]), int(img.shape[0])
    try:
        with Image.open(path) as im:
            return int(im.size[0]), int(im.size[1])
    except OSError as exc:
        raise InputError(f"image: could not read {str(path)!r} ({exc})") from None


# --------------------------------------------------------------------------------- Merton
@dataclass(frozen=True)
class MertonCollege:
    """Oxford VGG "Merton College I": three views, cameras, corners and n-view tracks.

    Attributes
    ----------
    images : tuple of Path
        ``images/001.jpg`` ... (1024x768).
    image_size : (width, height)
    P : (V, 3, 4) cameras ``x ~ P X``.
    K : (V, 3, 3) intrinsics from RQ of each P (positive diagonal, K33 = 1).
    R, t : (V, 3, 3) and (V, 3): world-to-camera poses, ``X_cam = R X + t``.
    corners : tuple of (n_v, 2) arrays, the Harris corners of each view.
    tracks : (M, V) int array, index into ``corners[v]`` or -1 where unseen.
    points3d : (M, 3) reconstructed points; row k is track k.
    source : str, the attribution text (SOURCE.txt).
    """

    images: tuple[Path, ...]
    image_size: tuple[int, int]
    P: np.ndarray
    K: np.ndarray
    R: np.ndarray
    t: np.ndarray
    corners: tuple[np.ndarray, ...]
    tracks: np.ndarray
    points3d: np.ndarray
    source: str = ""

    @property
    def num_views(self) -> int:
        return len(self.images)

    @property
    def focal(self) -> float:
        """Mean of fx and fy over the views: the one focal a shared-focal method estimates."""
        return float(np.mean(self.K[:, [0, 1], [0, 1]]))

    def matches(self, i: int, j: int) -> tuple[np.ndarray, np.ndarray]:
        """Ground-truth correspondences between views ``i`` and ``j`` (0-based): (N, 2) each."""
        seen = (self.tracks[:, i] >= 0) & (self.tracks[:, j] >= 0)
        return (self.corners[i][self.tracks[seen, i]].copy(),
                self.corners[j][self.tracks[seen, j]].copy())

    def track_points(self) -> tuple[np.ndarray, np.ndarray]:
        """Tracks as observations: ``(x, visible)`` of shapes (M, V, 2) and (M, V) bool."""
        M, V = self.tracks.shape
        x = np.full((M, V, 2), np.nan)
        vis = self.tracks >= 0
        for v in range(V):
            x[vis[:, v], v] = self.corners[v][self.tracks[vis[:, v], v]]
        return x, vis


def _read_nview(path: Path, num_views: int, num_corners: Sequence[int]) -> np.ndarray:
    """The n-view track table: one line per track, a corner index per view or ``*``."""
    rows = []
    for lineno, line in enumerate(read_text(path, "Merton tracks").splitlines(), start=1):
        parts = line.split()
        if not parts:
            continue
        if len(parts) != num_views:
            raise InputError(f"Merton tracks: line {lineno} of {str(path)!r}: expected "
                             f"{num_views} entries, got {len(parts)}")
        row = []
        for v, p in enumerate(parts):
            if p == "*":
                row.append(-1)
                continue
            try:
                k = int(p)
            except ValueError:
                raise InputError(f"Merton tracks: line {lineno} of {str(path)!r}: expected a "
                                 f"corner index or '*', got {p!r}") from None
            if not 0 <= k < num_corners[v]:
                raise InputError(f"Merton tracks: line {lineno} of {str(path)!r}: corner "
                                 f"index {k} of view {v + 1} is out of range (0 to "
                                 f"{num_corners[v] - 1})")
            row.append(k)
        rows.append(row)
    return np.array(rows, dtype=np.int64).reshape(-1, num_views)


def _source(path: Path) -> str:
    """The attribution text beside a data set ('' when absent)."""
    return read_text(path, "source") if path.is_file() else ""


def load_merton(root: str | Path | None = None) -> MertonCollege:
    """Load Oxford VGG "Merton College I" (3 views, general hand-held motion).

    Parameters
    ----------
    root : str or Path, optional
        The shared data folder (or the set's own folder); default :func:`shared_data_dir`.

    Returns
    -------
    MertonCollege

    Raises
    ------
    InputError
        If the folder or one of its files is missing or malformed (the message names the file
        and line; a track's corner index out of range is refused).
    """
    folder = _folder(root, MERTON)
    images = tuple(require_file(folder / "images" / f"{v:03d}.jpg", "Merton image")
                   for v in (1, 2, 3))
    Ps, Ks, Rs, ts, corners = [], [], [], [], []
    for v in (1, 2, 3):
        P = load_table(folder / "2D" / f"{v:03d}.P", "Merton camera", columns=4)
        if P.shape != (3, 4):
            raise InputError(f"Merton camera: expected a 3x4 matrix, got {P.shape}")
        K, R, t = decompose_projection(P)
        Ps.append(P)
        Ks.append(K)
        Rs.append(R)
        ts.append(t)
        corners.append(load_table(folder / "2D" / f"{v:03d}.corners", "Merton corners",
                                  columns=2))
    tracks = _read_nview(folder / "2D" / "nview-corners", 3, [len(c) for c in corners])
    points = load_table(folder / "3D" / "p3d", "Merton 3D points", columns=3)
    if len(points) != len(tracks):
        raise InputError(f"Merton: expected one 3D point per track, got {len(points)} points "
                         f"and {len(tracks)} tracks")
    source = _source(folder / "SOURCE.txt")
    return MertonCollege(images=images, image_size=_image_size(images[0]), P=np.array(Ps),
                         K=np.array(Ks), R=np.array(Rs), t=np.array(ts), corners=tuple(corners),
                         tracks=tracks, points3d=points, source=source)


# ------------------------------------------------------------------------------- UZH pair
@dataclass(frozen=True)
class TwoViewPair:
    """Two images of one camera with curated matches and the ground-truth K.

    Attributes
    ----------
    images : (Path, Path)
    image_size : (width, height)
    x1, x2 : (N, 2) outlier-free correspondences in pixels (``x2^T F x1 = 0``).
    K : (3, 3) intrinsics of both views.
    """

    images: tuple[Path, Path]
    image_size: tuple[int, int]
    x1: np.ndarray
    x2: np.ndarray
    K: np.ndarray
    source: str = ""

    @property
    def focal(self) -> float:
        return float(0.5 * (self.K[0, 0] + self.K[1, 1]))


def load_uzh_pair(root: str | Path | None = None) -> TwoViewPair:
    """Load the UZH VAMR two-view pair (1536x1024, 84 curated matches, known K).

    Licence undocumented: use in tests, never ship it inside the repository.
    """
    folder = _folder(root, UZH_PAIR)
    images = (require_file(folder / "0001.jpg", "UZH image"),
              require_file(folder / "0002.jpg", "UZH image"))
    m1 = load_table(folder / "matches0001.txt", "UZH matches")
    m2 = load_table(folder / "matches0002.txt", "UZH matches")
    if m1.shape[0] != 2 or m1.shape != m2.shape:
        raise InputError(f"UZH matches: expected two 2xN tables, got {m1.shape} and {m2.shape}")
    source = _source(folder / "SOURCE.txt")
    return TwoViewPair(images=images, image_size=_image_size(images[0]), x1=m1.T.copy(),
                       x2=m2.T.copy(), K=UZH_K.copy(), source=source)


# ---------------------------------------------------------------------------- temple ring
@dataclass(frozen=True)
class TempleRing:
    """Middlebury templeSparseRing: 16 views on a ring around the object (orbital motion).

    Attributes
    ----------
    images : tuple of Path (640x480 PNG)
    image_size : (width, height)
    K, R, t : (V, 3, 3), (V, 3, 3), (V, 3) with ``P = K [R | t]``, world to camera.
    """

    images: tuple[Path, ...]
    image_size: tuple[int, int]
    K: np.ndarray
    R: np.ndarray
    t: np.ndarray
    source: str = ""

    @property
    def focal(self) -> float:
        return float(np.mean(self.K[:, [0, 1], [0, 1]]))

    @property
    def centres(self) -> np.ndarray:
        """(V, 3) camera centres ``C = -R^T t``."""
        return -np.einsum("vji,vj->vi", self.R, self.t)

    def projection(self, v: int) -> np.ndarray:
        return self.K[v] @ np.hstack([self.R[v], self.t[v][:, None]])


def load_temple_ring(root: str | Path | None = None) -> TempleRing:
    """Load Middlebury templeSparseRing (16 views, K, R, t per view)."""
    folder = _folder(root, TEMPLE)
    par = folder / "templeSR_par.txt"
    lines = [ln.split() for ln in read_text(par, "temple parameters").splitlines()
             if ln.strip()]
    try:
        n = int(lines[0][0])
        rows = lines[1:1 + n]
        names = [r[0] for r in rows]
        nums = np.array([[float(v) for v in r[1:]] for r in rows if len(r) == 22])
    except (ValueError, IndexError) as exc:
        raise InputError(f"temple parameters: could not parse {str(par)!r} ({exc})") from None
    if n < 1 or nums.shape != (n, 21) or not np.all(np.isfinite(nums)):
        raise InputError(f"temple parameters: expected {n} lines of a name and 21 finite "
                         f"numbers in {str(par)!r}")
    images = tuple(require_file(folder / name, "temple image") for name in names)
    source = _source(folder / "SOURCE.txt")
    return TempleRing(images=images, image_size=_image_size(images[0]),
                      K=nums[:, :9].reshape(n, 3, 3), R=nums[:, 9:18].reshape(n, 3, 3),
                      t=nums[:, 18:21].copy(), source=source)


# ----------------------------------------------------------------------------- motorcycle
@dataclass(frozen=True)
class StereoPair:
    """A rectified stereo pair (pure sideways translation, R = I) with GT disparity.

    Attributes
    ----------
    images : (left, right) Paths
    image_size : (width, height)
    f : focal length in px (both views).
    cx_left, cx_right, cy : principal points in px (they differ in x: ``doffs``).
    baseline_mm : baseline in millimetres.
    disparity : (H, W) left-referenced disparity, ``x_right = x_left - d``; non-finite =
        unknown.
    """

    images: tuple[Path, Path]
    image_size: tuple[int, int]
    f: float
    cx_left: float
    cx_right: float
    cy: float
    baseline_mm: float
    disparity: np.ndarray = field(repr=False)
    source: str = ""

    @property
    def K_left(self) -> np.ndarray:
        return np.array([[self.f, 0.0, self.cx_left], [0.0, self.f, self.cy], [0.0, 0.0, 1.0]])

    @property
    def K_right(self) -> np.ndarray:
        return np.array([[self.f, 0.0, self.cx_right], [0.0, self.f, self.cy], [0.0, 0.0, 1.0]])

    def correspondences(self, step: int = 10, max_points: int | None = None,
                        rng: np.random.Generator | int | None = None
                        ) -> tuple[np.ndarray, np.ndarray]:
        """Ground-truth matches from the disparity on a grid of ``step`` px.

        Returns ``(x_left, x_right)`` of shape (N, 2); at most ``max_points`` of them, drawn
        at random with ``rng`` when given.
        """

        d = self.disparity[::step, ::step]
        rows, cols = np.mgrid[0:self.disparity.shape[0]:step, 0:self.disparity.shape[1]:step]
        ok = np.isfinite(d)
        xl = np.stack([cols[ok], rows[ok]], axis=1).astype(np.float64)
        xr = xl.copy()
        xr[:, 0] -= d[ok]
        inside = xr[:, 0] >= 0
        xl, xr = xl[inside], xr[inside]
        if max_points is not None and len(xl) > max_points:
            idx = np.sort(as_rng(rng).choice(len(xl), size=max_points, replace=False))
            xl, xr = xl[idx], xr[idx]
        return xl, xr


def load_motorcycle(root: str | Path | None = None) -> StereoPair:
    """Load the Middlebury 2014 Motorcycle pair as shipped in scikit-image (741x500)."""
    folder = _folder(root, MOTORCYCLE)
    images = (require_file(folder / "motorcycle_left.png", "motorcycle image"),
              require_file(folder / "motorcycle_right.png", "motorcycle image"))
    npz = require_file(folder / "motorcycle_disp.npz", "motorcycle disparity")
    try:
        with np.load(npz, allow_pickle=False) as data:
            disp = np.asarray(data["arr_0"], dtype=np.float64)
    except (OSError, ValueError, KeyError, EOFError, TypeError, AttributeError,
            zipfile.BadZipFile) as exc:  # not an .npz, truncated, no arr_0, not numbers
        raise InputError(f"motorcycle disparity: could not read {str(npz)!r} "
                         f"({type(exc).__name__}: {exc})") from None
    if disp.ndim != 2:
        raise InputError(f"motorcycle disparity: expected a 2-D array in {str(npz)!r}, got "
                         f"shape {disp.shape}")
    source = _source(folder / "README.txt")
    c = MOTORCYCLE_CALIBRATION
    return StereoPair(images=images, image_size=_image_size(images[0]), f=c["f"],
                      cx_left=c["cx_left"], cx_right=c["cx_right"], cy=c["cy"],
                      baseline_mm=c["baseline_mm"], disparity=disp, source=source)


# ----------------------------------------------------------------------------- chessboard
@dataclass(frozen=True)
class ChessboardSequence:
    """UZH VAMR chessboard frames: a planar scene seen by a hand-held, distorted camera.

    Attributes
    ----------
    images : tuple of Path (752x480 JPEG, radially distorted)
    frames : (F,) int, 1-based frame number of each image (``img_%04d``).
    image_size : (width, height)
    K : (3, 3) intrinsics.
    D : (2,) radial distortion ``k1, k2`` on the pixel radius (see :meth:`distort`).
    rvecs, tvecs : (736, 3) each: world-to-camera pose of every frame of the full sequence
        (Rodrigues vector, metres), row ``i`` = frame ``i + 1``.
    board_size : (9, 6) inner corners; square : 0.04 m.
    """

    images: tuple[Path, ...]
    frames: np.ndarray
    image_size: tuple[int, int]
    K: np.ndarray
    D: np.ndarray
    rvecs: np.ndarray
    tvecs: np.ndarray
    board_size: tuple[int, int] = (9, 6)
    square: float = 0.04
    source: str = ""

    @property
    def focal(self) -> float:
        return float(0.5 * (self.K[0, 0] + self.K[1, 1]))

    @property
    def normalized_distortion(self) -> tuple[float, float]:
        """``(k1, k2)`` on the normalized radius ``r / f`` (COLMAP's and OpenCV's
        convention): ``k1 f^2`` and ``k2 f^4`` of the pixel-radius ``D``."""
        f = self.focal
        return float(self.D[0] * f**2), float(self.D[1] * f**4)

    def pose(self, frame: int) -> tuple[np.ndarray, np.ndarray]:
        """``(R, t)`` of 1-based ``frame``: ``X_cam = R X_world + t``."""
        return rotation_from_axis_angle(self.rvecs[frame - 1]), self.tvecs[frame - 1].copy()

    def board_points(self) -> np.ndarray:
        """(54, 3) world corners ``0.04 * (i, j, 0)``, i fast."""
        nx, ny = self.board_size
        j, i = np.mgrid[0:ny, 0:nx]
        return np.stack([i.ravel(), j.ravel(), np.zeros(nx * ny)], axis=1) * self.square

    def distort(self, x: np.ndarray) -> np.ndarray:
        """Apply the radial model ``x_d = c + (x_u - c)(1 + k1 r^2 + k2 r^4)``, r in px."""
        c = self.K[:2, 2]
        d = np.asarray(x, dtype=np.float64) - c
        r2 = np.sum(d * d, axis=-1, keepdims=True)
        return c + d * (1.0 + self.D[0] * r2 + self.D[1] * r2 * r2)

    def project(self, frame: int, distorted: bool = True) -> np.ndarray:
        """(54, 2) pixel positions of the board corners in 1-based ``frame``."""
        R, t = self.pose(frame)
        Xc = self.board_points() @ R.T + t
        x = Xc @ self.K.T
        x = x[:, :2] / x[:, 2:]
        return self.distort(x) if distorted else x


def load_chessboard(root: str | Path | None = None) -> ChessboardSequence:
    """Load the UZH VAMR chessboard frames (50 images, K, distortion, poses)."""
    folder = _folder(root, CHESSBOARD)
    K = load_intrinsics(folder / "K.txt")
    D = load_table(folder / "D.txt", "chessboard distortion").ravel()
    poses = load_table(folder / "poses.txt", "chessboard poses", columns=6)
    if poses.shape[1] != 6 or D.size != 2:
        raise InputError("chessboard: expected 6 numbers per pose line and 2 in D.txt")
    img_dir = folder / "images"
    paths = sorted(img_dir.glob("img_*.jpg")) if img_dir.is_dir() else []
    if not paths:
        raise InputError(f"chessboard: no images in {str(img_dir)!r}")
    try:
        frames = np.array([int(p.stem.split("_")[1]) for p in paths], dtype=np.int64)
    except (ValueError, IndexError):
        raise InputError(f"chessboard: expected images named img_NNNN.jpg in "
                         f"{str(img_dir)!r}") from None
    if frames.min() < 1 or frames.max() > len(poses):
        raise InputError(f"chessboard: frame numbers {frames.min()}-{frames.max()} outside "
                         f"the {len(poses)} poses of poses.txt")
    source = _source(folder / "SOURCE.txt")
    return ChessboardSequence(images=tuple(paths), frames=frames,
                              image_size=_image_size(paths[0]), K=K, D=D, rvecs=poses[:, :3],
                              tvecs=poses[:, 3:], source=source)


# -------------------------------------------------------------------------------- sceaux
@dataclass(frozen=True)
class SceauxCastle:
    """openMVG Sceaux Castle: 11 photos (2832x2128) with EXIF and a *nominal* K.

    ``K`` comes from EXIF and a sensor width, not from a calibration: a good
    self-calibration may differ from it by a few percent.
    """

    images: tuple[Path, ...]
    image_size: tuple[int, int]
    K: np.ndarray
    source: str = ""

    @property
    def focal(self) -> float:
        return float(0.5 * (self.K[0, 0] + self.K[1, 1]))


def load_sceaux(root: str | Path | None = None) -> SceauxCastle:
    """Load openMVG's Sceaux Castle sample (photographs (c) 2012 Pierre Moulon)."""
    folder = _folder(root, SCEAUX)
    paths = sorted((folder / "images").glob("*.JPG"))
    if not paths:
        raise InputError(f"Sceaux: no images in {str(folder / 'images')!r}")
    K = load_intrinsics(folder / "images" / "K.txt")
    source = _source(folder / "SOURCE.txt")
    return SceauxCastle(images=tuple(paths), image_size=_image_size(paths[0]), K=K,
                        source=source)
