"""Images or video -> features -> matches -> F/H -> calibration: :func:`calibrate_images`.

* :func:`calibrate_images` - the whole pipeline, returning :class:`ImageCalibration`;
* :func:`detect_features`, :func:`match_features`, :func:`match_images` - SIFT / RootSIFT
  features, ratio test and mutual check, full-resolution coordinates;
* :func:`sample_video_frames` - key frames of a video with enough parallax;
* :func:`read_exif` - focal length (mm, 35 mm equivalent, px) and camera from EXIF;
* :func:`analyze_pair` (a pair's :class:`~selfcal.twoview.TwoViewGeometry`, then
  :func:`pair_focal`), :func:`~selfcal.tracks.build_tracks`, :func:`fuse_estimates`,
  :func:`refine_focal` - the stages; :class:`CalibrationOptions` - every choice.

OpenCV and Pillow (``pip install 'selfcal[images]'``) are imported only when used.
"""

from __future__ import annotations

from .calibrate import CalibrationOptions, calibrate_images, refine_focal, select_pairs
from .exif import ExifInfo, read_exif
from .features import Features, Matches, detect_features, load_image, match_features, match_images
from .fusion import FusedEstimate, fuse_estimates, weighted_median
from .inputs import View, resolve_inputs
from .pairs import ImagePair, PairRejection, PairReport, analyze_pair, pair_focal
from .result import ImageCalibration, field_of_view
from .video import VideoFrames, is_video, sample_video_frames

__all__ = [
    "CalibrationOptions",
    "ExifInfo",
    "Features",
    "FusedEstimate",
    "ImageCalibration",
    "ImagePair",
    "Matches",
    "PairRejection",
    "PairReport",
    "VideoFrames",
    "View",
    "analyze_pair",
    "calibrate_images",
    "detect_features",
    "field_of_view",
    "fuse_estimates",
    "is_video",
    "load_image",
    "match_features",
    "match_images",
    "pair_focal",
    "read_exif",
    "refine_focal",
    "resolve_inputs",
    "sample_video_frames",
    "select_pairs",
    "weighted_median",
]
