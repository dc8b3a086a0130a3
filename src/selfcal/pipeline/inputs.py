"""The views to calibrate: the bundled example, image files, arrays or a video's key frames."""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..datasets import example_images
from ..errors import InputError
from .exif import ExifInfo, read_exif
from .features import load_image
from .video import is_video, sample_video_frames

__all__ = ["DEFAULT_MAX_FRAMES", "IMAGE_EXTENSIONS", "View", "folder_images", "natural_key",
           "resolve_inputs"]

#: Default cap on key frames taken from a video.
DEFAULT_MAX_FRAMES = 20

#: File extensions taken from a folder as images (case-insensitive; what OpenCV reads).
IMAGE_EXTENSIONS = frozenset({".jpg", ".jpeg", ".png", ".tif", ".tiff", ".bmp", ".webp",
                              ".pgm", ".ppm", ".pnm", ".pbm", ".jp2", ".exr", ".hdr"})


@dataclass(frozen=True)
class View:
    """One input image: a display name, the pixels (grayscale uint8) and its EXIF."""

    name: str
    gray: np.ndarray
    exif: ExifInfo | None = None

    @property
    def size(self) -> tuple[int, int]:
        return int(self.gray.shape[1]), int(self.gray.shape[0])


def natural_key(name: str) -> list[str | int]:
    """Sort key putting ``img2`` before ``img10`` (digit runs compare as numbers)."""
    return [int(part) if part.isdigit() else part.lower()
            for part in re.split(r"(\d+)", name)]


def folder_images(folder: str | Path) -> list[Path]:
    """The image files directly inside ``folder`` (:data:`IMAGE_EXTENSIONS`, hidden files
    skipped), in natural order of their names."""
    d = Path(folder)
    found = [p for p in d.iterdir()
             if p.is_file() and not p.name.startswith(".")
             and p.suffix.lower() in IMAGE_EXTENSIONS]
    return sorted(found, key=lambda p: natural_key(p.name))


def _expand(items: list[str | Path | np.ndarray]) -> tuple[list[str | Path | np.ndarray], str]:
    """Folders -> their images; each file once. Returns the items and a note."""
    out: list[str | Path | np.ndarray] = []
    seen: set[Path] = set()
    folders: list[Path] = []
    dropped = 0
    for item in items:
        if isinstance(item, np.ndarray):
            out.append(item)
            continue
        if not isinstance(item, (str, Path)):
            raise InputError(f"images: expected file paths, folders or arrays, got "
                             f"{type(item).__name__}")
        p = Path(item)
        if p.is_dir():
            inside = folder_images(p)
            if not inside:
                raise InputError(f"images: no image files ({', '.join(sorted(IMAGE_EXTENSIONS))})"
                                 f" in the folder {str(p)!r}")
            folders.append(p)
            files: list[Path] = inside
        elif not p.exists():
            hint = next((str(f / p) for f in folders if (f / p).is_file()), None)
            raise InputError(f"images: no such file or folder {str(p)!r}"
                             + (f" (did you mean {hint!r}?)" if hint else ""))
        else:
            files = [p]
        for f in files:
            key = f.resolve()
            if key in seen:
                dropped += 1
                continue
            seen.add(key)
            out.append(item if f is p else str(f))  # a file as given, a folder's by path
    note = ""
    if folders:
        note = f"images of the folder(s) {', '.join(str(f) for f in folders)}"
    if dropped:
        note += ("; " if note else "") + f"{dropped} repeated file(s) taken once"
    return out, note


def resolve_inputs(paths: str | Path | Sequence[str | Path | np.ndarray] | None, *,
                   max_frames: int = DEFAULT_MAX_FRAMES, progress: bool | None = None
                   ) -> tuple[list[View], str]:
    """The views to calibrate and a note on where they came from.

    ``None`` -> the bundled Merton College I example; one video file (or a one-element list
    holding one) -> its key frames (:func:`~selfcal.pipeline.video.sample_video_frames`);
    otherwise image files, folders of images (:func:`folder_images`: natural order, so
    ``img2`` before ``img10``) or arrays, at least two images in all. A file given twice (or
    inside a folder also given) is taken once.

    Raises
    ------
    InputError
        Fewer than two images, a missing or unreadable file, an empty folder, images of
        different sizes.
    """
    note = ""
    if paths is None:

        paths = list(example_images())
        note = "the bundled example (Merton College I, Oxford VGG)"
    if isinstance(paths, (str, Path)):
        paths = [paths]
    items = list(paths)
    views: list[View] = []
    if len(items) == 1 and not isinstance(items[0], np.ndarray) and is_video(items[0]) \
            and not Path(items[0]).is_dir():
        frames = sample_video_frames(items[0], max_frames=max_frames, progress=progress)
        for name, frame in zip(frames.names, frames.frames):
            views.append(View(name=name, gray=load_image(frame)))
        note = (f"{len(views)} key frames of {frames.num_read} in {Path(items[0]).name}")
        if len(views) < 2:
            raise InputError(f"video: only {len(views)} key frame(s) with enough parallax in "
                             f"{str(items[0])!r}; the camera must move")
    else:
        items, note = _expand(items) if not note else (items, note)
        if len(items) < 2:
            raise InputError(f"images: expected at least two images of one camera, got "
                             f"{len(items)}" + (f" ({note})" if note else ""))
        for k, item in enumerate(items):
            if isinstance(item, np.ndarray):
                views.append(View(name=f"image {k}", gray=load_image(item)))
                continue
            if is_video(item):
                raise InputError(f"images: {str(item)!r} is a video; pass one video alone")
            gray = load_image(item)
            views.append(View(name=str(item), gray=gray, exif=read_exif(item)))
    sizes = {v.size for v in views}
    if len(sizes) > 1:
        raise InputError("images: expected images of one camera at one size, got sizes "
                         + ", ".join(f"{w}x{h}" for w, h in sorted(sizes)))
    return views, note
