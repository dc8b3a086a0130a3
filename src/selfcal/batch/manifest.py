"""The manifest of a batch: one row per sequence (one camera), read into :class:`Task` objects.

A manifest is a CSV file with a header. Required columns: ``name`` (unique per row) and
``path``: a folder (the images inside, in natural order), one video, or a ``;``-separated list
of image files. Relative paths are relative to the manifest's folder. Optional columns, empty
meaning the default of :func:`selfcal.calibrate_images`:

* ``prior_focal`` - a focal length in px, or ``exif``;
* ``principal_point`` - ``center``, ``auto`` or ``x;y`` (also ``"x,y"`` quoted, or ``x y``);
* ``camera_model`` - ``SIMPLE_PINHOLE`` (one focal length, square pixels, zero skew, no
  distortion), the one model selfcal estimates; the column is reserved for other models;
* ``max_frames`` - at most this many key frames from a video.

Options are checked when the manifest is read (a typo stops the batch before it starts);
paths are resolved when a task runs, on the worker, which may see other disks than the client.
"""

from __future__ import annotations

import csv
import math
import re
from dataclasses import dataclass
from pathlib import Path

from ..errors import InputError
from ..pipeline import is_video

__all__ = [
    "CAMERA_MODELS",
    "IMAGE_EXTENSIONS",
    "Task",
    "images_in_folder",
    "natural_key",
    "read_manifest",
    "task_inputs",
]

#: File name endings taken as images when a manifest row names a folder.
IMAGE_EXTENSIONS = frozenset({".jpg", ".jpeg", ".png", ".tif", ".tiff", ".bmp", ".webp",
                              ".ppm", ".pgm", ".jp2"})
#: Camera models :func:`selfcal.calibrate_images` estimates (COLMAP's names).
CAMERA_MODELS = frozenset({"SIMPLE_PINHOLE"})
REQUIRED_COLUMNS = ("name", "path")
OPTIONAL_COLUMNS = ("prior_focal", "principal_point", "camera_model", "max_frames")


@dataclass(frozen=True)
class Task:
    """One manifest row: a sequence of one camera and its options.

    Attributes
    ----------
    name : str
        Unique name of the sequence (the key of its row in the results).
    path : str
        A folder, a video or ``;``-separated image files, relative paths already joined to
        the manifest's folder.
    prior_focal : float, "exif" or None
    principal_point : "center", "auto" or (x, y)
    camera_model : str
        ``"SIMPLE_PINHOLE"``.
    max_frames : int or None
        None: the default of :func:`selfcal.calibrate_images`.
    line : int
        Line of the manifest the row is on (for messages).
    """

    name: str
    path: str
    prior_focal: float | str | None = None
    principal_point: str | tuple[float, float] = "center"
    camera_model: str = "SIMPLE_PINHOLE"
    max_frames: int | None = None
    line: int = 0


def natural_key(text: str) -> tuple:
    """Sort key under which ``img2.jpg`` comes before ``img10.jpg`` (digit runs as numbers)."""
    parts = re.split(r"(\d+)", text)
    folded = tuple((0, int(p), "") if p.isdigit() else (1, 0, p.lower()) for p in parts if p)
    return folded, text  # case-insensitive, then by the exact name


def images_in_folder(folder: str | Path) -> list[Path]:
    """The image files directly inside ``folder`` (:data:`IMAGE_EXTENSIONS`), naturally sorted.

    Raises
    ------
    InputError
        The folder holds no image files.
    """
    folder = Path(folder)
    files = [p for p in folder.iterdir() if p.is_file() and p.suffix.lower() in IMAGE_EXTENSIONS]
    if not files:
        raise InputError(f"folder {str(folder)!r} holds no images (expected files ending in "
                         + ", ".join(sorted(IMAGE_EXTENSIONS)) + ")")
    return sorted(files, key=lambda p: natural_key(p.name))


def task_inputs(task: Task) -> list[str]:
    """The inputs of ``task`` for :func:`selfcal.calibrate_images`: the images of a folder, one
    video, or the listed images.

    Raises
    ------
    InputError
        A path that does not exist, a folder without images.
    """
    parts = [p.strip() for p in task.path.split(";") if p.strip()]
    if len(parts) == 1:
        path = Path(parts[0])
        if path.is_dir():
            return [str(p) for p in images_in_folder(path)]
        if not path.exists():
            raise InputError(f"{task.name}: no such file or folder {parts[0]!r}")
        if is_video(path):
            return [str(path)]
    missing = [p for p in parts if not Path(p).is_file()]
    if missing:
        raise InputError(f"{task.name}: no such image file(s): " + ", ".join(map(repr, missing)))
    return parts


def _resolve(path: str, base: Path) -> str:
    parts = [p.strip() for p in path.split(";") if p.strip()]
    return ";".join(str(Path(p) if Path(p).is_absolute() else base / p) for p in parts)


def _prior_focal(text: str, where: str) -> float | str | None:
    if not text:
        return None
    if text.lower() == "exif":
        return "exif"
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value) or value <= 0:
        raise InputError(f"{where}: prior_focal: expected a positive focal length in px or "
                         f"'exif', got {text!r}")
    return value


def _principal_point(text: str, where: str) -> str | tuple[float, float]:
    if not text or text.lower() in ("center", "centre"):
        return "center"
    if text.lower() == "auto":
        return "auto"
    try:
        x, y = (float(v) for v in re.split(r"[;,\s]+", text.strip()))
    except ValueError:
        x = y = math.nan
    if not (math.isfinite(x) and math.isfinite(y)):
        raise InputError(f"{where}: principal_point: expected 'center', 'auto' or 'x;y' in px, "
                         f"got {text!r}")
    return x, y


def _camera_model(text: str, where: str) -> str:
    model = (text or "SIMPLE_PINHOLE").upper()
    if model not in CAMERA_MODELS:
        raise InputError(f"{where}: camera_model {text!r} is not supported: selfcal estimates "
                         f"SIMPLE_PINHOLE (one focal length, square pixels, zero skew, no "
                         f"distortion); the column is reserved for other models")
    return model


def _max_frames(text: str, where: str) -> int | None:
    if not text:
        return None
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 2:
        raise InputError(f"{where}: max_frames: expected an integer of at least 2, got {text!r}")
    return value


def read_manifest(path: str | Path) -> list[Task]:
    """The tasks of a manifest CSV (see the module docstring for its columns).

    Raises
    ------
    InputError
        No such file, a missing ``name`` or ``path`` column, an unknown column, an empty or
        repeated name, an empty path, or an option that is not valid.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f"manifest: no such file {str(path)!r}")
    base = path.resolve().parent
    with path.open(newline="", encoding="utf-8-sig") as fh:
        reader = csv.DictReader(fh)
        header = [(c or "").strip() for c in (reader.fieldnames or [])]
        missing = [c for c in REQUIRED_COLUMNS if c not in header]
        if missing:
            raise InputError(f"manifest {str(path)!r}: missing column(s) {', '.join(missing)} "
                             f"(the header must name at least: name,path)")
        unknown = [c for c in header if c not in REQUIRED_COLUMNS + OPTIONAL_COLUMNS]
        if unknown:
            raise InputError(f"manifest {str(path)!r}: unknown column(s) {', '.join(unknown)} "
                             f"(known: {', '.join(REQUIRED_COLUMNS + OPTIONAL_COLUMNS)})")
        reader.fieldnames = header
        tasks: list[Task] = []
        seen: dict[str, int] = {}
        for row in reader:
            line = reader.line_num
            where = f"manifest line {line}"
            if None in row:
                raise InputError(f"{where}: more fields than columns (quote a principal point "
                                 f"'x,y' or write it 'x;y')")
            values = {k: (v or "").strip() for k, v in row.items()}
            if not any(values.values()):
                continue  # a blank line
            name, where_path = values["name"], values["path"]
            if not name:
                raise InputError(f"{where}: empty name")
            if name in seen:
                raise InputError(f"{where}: name {name!r} repeats line {seen[name]} (names "
                                 f"must be unique: they key the results)")
            if not where_path:
                raise InputError(f"{where}: empty path for {name!r}")
            seen[name] = line
            tasks.append(Task(
                name=name, path=_resolve(where_path, base),
                prior_focal=_prior_focal(values.get("prior_focal", ""), where),
                principal_point=_principal_point(values.get("principal_point", ""), where),
                camera_model=_camera_model(values.get("camera_model", ""), where),
                max_frames=_max_frames(values.get("max_frames", ""), where),
                line=line))
    return tasks
