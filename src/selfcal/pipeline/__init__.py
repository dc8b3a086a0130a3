"""Images or video -> features -> matches -> F/H -> calibration: :func:`calibrate_images`.

* :func:`calibrate_images` - the whole pipeline, returning :class:`ImageCalibration`;
* :func:`detect_features`, :func:`match_features`, :func:`match_images` - SIFT / RootSIFT
  features, ratio test and mutual check, full-resolution coordinates;
* :func:`sample_video_frames` - key frames of a video with enough parallax;
* :func:`read_exif` - focal length (mm, 35 mm equivalent, px) and camera from EXIF;
* :func:`analyze_pair`, :func:`build_tracks`, :func:`fuse_estimates` - the stages.

OpenCV and Pillow (``pip install 'selfcal[images]'``) are imported only when used.
"""

from __future__ import annotations

from .calibrate import calibrate_images, select_pairs
from .exif import ExifInfo, read_exif
from .features import Features, Matches, detect_features, load_image, match_features, match_images
from .fusion import FusedEstimate, fuse_estimates, weighted_median
from .inputs import View, resolve_inputs
from .pairs import PairReport, analyze_pair, homography_check, rotation_consistency, skew_fraction
from .result import ImageCalibration, field_of_view
from .tracks import Tracks, build_tracks
from .video import VideoFrames, is_video, sample_video_frames

__all__ = [
    "ExifInfo",
    "Features",
    "FusedEstimate",
    "ImageCalibration",
    "Matches",
    "PairReport",
    "Tracks",
    "VideoFrames",
    "View",
    "analyze_pair",
    "build_tracks",
    "calibrate_images",
    "detect_features",
    "field_of_view",
    "fuse_estimates",
    "homography_check",
    "is_video",
    "load_image",
    "match_features",
    "match_images",
    "read_exif",
    "resolve_inputs",
    "rotation_consistency",
    "sample_video_frames",
    "select_pairs",
    "skew_fraction",
    "weighted_median",
]
