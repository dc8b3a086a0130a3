"""Video to key frames: keep frames with enough parallax, skip near-duplicates.

Every frame is compared with the last kept key frame by tracking corners with pyramidal
Lucas-Kanade optical flow on a small grayscale copy; a frame becomes a key frame when the
median displacement of the tracked corners exceeds ``min_flow`` (a fraction of the image
diagonal). Frames closer than that are near-duplicates of the key frame and are skipped. When
the tracking breaks down (fewer than a third of the corners survive, a cut or fast motion), the
frame is kept too, as a new start.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InputError
from ._native import captured_stderr, native_message
from ._progress import progress_bar

__all__ = ["VideoFrames", "is_video", "sample_video_frames"]

#: File extensions read as videos by :func:`is_video`.
VIDEO_EXTENSIONS = (".mp4", ".mov", ".avi", ".mkv", ".m4v", ".webm", ".mpg", ".mpeg", ".wmv")
#: Long side of the grayscale copy used for the flow.
FLOW_SIDE = 480
#: Default minimum median flow for a new key frame, as a fraction of the image diagonal.
DEFAULT_MIN_FLOW = 0.04
#: Corners tracked per key frame.
FLOW_CORNERS = 300


def is_video(path: str | Path) -> bool:
    """Whether ``path`` has a video file extension (:data:`VIDEO_EXTENSIONS`); False for
    anything that is not a path."""
    if not isinstance(path, (str, Path)):
        return False
    return Path(path).suffix.lower() in VIDEO_EXTENSIONS


@dataclass(frozen=True)
class VideoFrames:
    """Key frames sampled from a video.

    Attributes
    ----------
    path : str
    frames : list of (H, W, 3) uint8 BGR arrays (full resolution).
    indices : (K,) 0-based frame numbers of the key frames.
    flows : (K,) median flow (px, full resolution) of each key frame from the previous one
        (0 for the first).
    num_read : frames decoded.
    fps : frames per second reported by the container (0 if unknown).
    """

    path: str
    frames: list[np.ndarray] = field(repr=False)
    indices: np.ndarray
    flows: np.ndarray
    num_read: int
    fps: float

    def __len__(self) -> int:
        return len(self.frames)

    @property
    def names(self) -> list[str]:
        return [f"{Path(self.path).name}#frame{int(i)}" for i in self.indices]


def _gray_small(frame: np.ndarray, cv2) -> tuple[np.ndarray, float]:
    g = cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY) if frame.ndim == 3 else frame
    h, w = g.shape[:2]
    s = min(1.0, FLOW_SIDE / max(h, w))
    if s < 1.0:
        g = cv2.resize(g, (max(1, round(w * s)), max(1, round(h * s))),
                       interpolation=cv2.INTER_AREA)
    return g, s


def sample_video_frames(path: str | Path, max_frames: int = 20, *,
                        min_flow: float = DEFAULT_MIN_FLOW, stride: int = 1,
                        progress: bool | None = None) -> VideoFrames:
    """Read a video and keep up to ``max_frames`` key frames with enough parallax.

    Parameters
    ----------
    path : str or Path
        A video file OpenCV can decode.
    max_frames : int, >= 2
        At most this many key frames. When more qualify, an evenly spaced subset of them is
        kept (so a long video is covered from start to end).
    min_flow : float in (0, 1)
        Minimum median optical flow between key frames, as a fraction of the image diagonal.
    stride : int, >= 1
        Only look at every ``stride``-th frame (faster on long videos).
    progress : bool or None
        Show a progress bar (tqdm) on stderr; None: only when stderr is a terminal.

    Returns
    -------
    VideoFrames

    Raises
    ------
    InputError
        If the file is missing or unreadable, holds no frame, or an option is out of range.
    """
    import cv2

    p = Path(path)
    if not p.is_file():
        raise InputError(f"video: no such file {str(p)!r}")
    if int(max_frames) < 2:
        raise InputError(f"max_frames: expected at least 2, got {max_frames!r}")
    if not (0.0 < float(min_flow) < 1.0):
        raise InputError(f"min_flow: expected a fraction in (0, 1), got {min_flow!r}")
    if int(stride) < 1:
        raise InputError(f"stride: expected a positive integer, got {stride!r}")
    with captured_stderr() as native:
        cap = cv2.VideoCapture(str(p))
        opened = cap.isOpened()
    if not opened:
        said = native_message(native)
        raise InputError(f"video: OpenCV could not open {str(p)!r}"
                         + (f" ({said})" if said else ""))
    total = int(cap.get(cv2.CAP_PROP_FRAME_COUNT) or 0)
    fps = float(cap.get(cv2.CAP_PROP_FPS) or 0.0)

    # candidates are kept at full resolution; cap their number so memory stays bounded
    cap_candidates = 4 * int(max_frames)
    frames: list[np.ndarray] = []
    indices: list[int] = []
    flows: list[float] = []
    key_gray = key_pts = None
    key_scale = 1.0
    index = -1
    bar = progress_bar(total=total or None, desc="reading video", unit="frame",
                       enabled=progress)
    try:
        while True:
            ok, frame = cap.read()
            if not ok or frame is None:
                break
            index += 1
            bar.update(1)
            if index % stride:
                continue
            gray, s = _gray_small(frame, cv2)
            diag = float(np.hypot(*frame.shape[:2]))
            if key_gray is None:
                keep, flow = True, 0.0
            else:
                flow, tracked = _median_flow(key_gray, key_pts, gray, cv2)
                flow /= key_scale
                keep = flow >= min_flow * diag or tracked < 1 / 3
            if not keep:
                continue
            frames.append(frame)
            indices.append(index)
            flows.append(flow)
            key_gray, key_scale = gray, s
            key_pts = cv2.goodFeaturesToTrack(gray, FLOW_CORNERS, 0.01, 8)
            if len(frames) >= cap_candidates:
                # thin the candidates evenly, keep going with half the budget
                keep_idx = np.unique(np.linspace(0, len(frames) - 1, cap_candidates // 2
                                                 ).round().astype(int))
                frames = [frames[k] for k in keep_idx]
                indices = [indices[k] for k in keep_idx]
                flows = [flows[k] for k in keep_idx]
    finally:
        cap.release()
        bar.close()
    if index < 0:
        raise InputError(f"video: no frame could be decoded from {str(p)!r}")
    if len(frames) > max_frames:
        keep_idx = np.unique(np.linspace(0, len(frames) - 1, int(max_frames)).round().astype(int))
        frames = [frames[k] for k in keep_idx]
        indices = [indices[k] for k in keep_idx]
        flows = [flows[k] for k in keep_idx]
    return VideoFrames(path=str(p), frames=frames, indices=np.array(indices, dtype=np.int64),
                       flows=np.array(flows), num_read=index + 1, fps=fps)


def _median_flow(prev: np.ndarray, pts: np.ndarray | None, cur: np.ndarray, cv2
                 ) -> tuple[float, float]:
    """Median flow (px of the small copy) of ``pts`` from ``prev`` to ``cur`` and the
    fraction of points tracked (forward-backward consistent within 1 px)."""
    if pts is None or len(pts) == 0:
        return 0.0, 0.0
    nxt, st, _ = cv2.calcOpticalFlowPyrLK(prev, cur, pts, None, winSize=(21, 21), maxLevel=3)
    if nxt is None:
        return 0.0, 0.0
    back, st2, _ = cv2.calcOpticalFlowPyrLK(cur, prev, nxt, None, winSize=(21, 21), maxLevel=3)
    good = (st.ravel() == 1) & (st2.ravel() == 1)
    good &= np.linalg.norm((back - pts).reshape(-1, 2), axis=1) < 1.0
    if not np.any(good):
        return 0.0, 0.0
    d = np.linalg.norm((nxt - pts).reshape(-1, 2)[good], axis=1)
    return float(np.median(d)), float(np.mean(good))
