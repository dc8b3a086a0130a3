"""The views to calibrate: the bundled example, image files, arrays or a video's key frames."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError
from .exif import ExifInfo, read_exif
from .features import load_image
from .video import is_video, sample_video_frames

__all__ = ["DEFAULT_MAX_FRAMES", "View", "resolve_inputs"]

#: Default cap on key frames taken from a video.
DEFAULT_MAX_FRAMES = 20


@dataclass(frozen=True)
class View:
    """One input image: a display name, the pixels (grayscale uint8) and its EXIF."""

    name: str
    gray: np.ndarray
    exif: ExifInfo | None = None

    @property
    def size(self) -> tuple[int, int]:
        return int(self.gray.shape[1]), int(self.gray.shape[0])


def resolve_inputs(paths: str | Path | Sequence[str | Path | np.ndarray] | None, *,
                   max_frames: int = DEFAULT_MAX_FRAMES, progress: bool | None = None
                   ) -> tuple[list[View], str]:
    """The views to calibrate and a note on where they came from.

    ``None`` -> the bundled Merton College I example; one video file (or a one-element list
    holding one) -> its key frames (:func:`~selfcal.pipeline.video.sample_video_frames`);
    otherwise image files or arrays, at least two.

    Raises
    ------
    InputError
        Fewer than two images, an unreadable file, images of different sizes.
    """
    note = ""
    if paths is None:
        from ..datasets import example_images

        paths = list(example_images())
        note = "the bundled example (Merton College I, Oxford VGG)"
    if isinstance(paths, (str, Path)):
        paths = [paths]
    items = list(paths)
    views: list[View] = []
    if len(items) == 1 and not isinstance(items[0], np.ndarray) and is_video(items[0]):
        frames = sample_video_frames(items[0], max_frames=max_frames, progress=progress)
        for name, frame in zip(frames.names, frames.frames):
            views.append(View(name=name, gray=load_image(frame)))
        note = (f"{len(views)} key frames of {frames.num_read} in {Path(items[0]).name}")
        if len(views) < 2:
            raise InputError(f"video: only {len(views)} key frame(s) with enough parallax in "
                             f"{str(items[0])!r}; the camera must move")
    else:
        if len(items) < 2:
            raise InputError(f"images: expected at least two images of one camera, got "
                             f"{len(items)}")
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
