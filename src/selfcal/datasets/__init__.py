"""Real data sets with ground truth, the bundled example, and correspondence/calibration I/O.

* :func:`shared_data_dir` finds ``../shared/data`` (or ``$SELFCAL_SHARED_DATA``); the loaders
  (:func:`load_merton`, :func:`load_uzh_pair`, :func:`load_temple_ring`,
  :func:`load_motorcycle`, :func:`load_chessboard`, :func:`load_sceaux`) return frozen
  dataclasses of numpy arrays and paths, and raise :class:`~selfcal.errors.InputError` when a
  file is missing.
* :func:`example_images` / :func:`example_ground_truth`: the three Merton College I photos
  shipped inside the package, what ``selfcal calibrate`` runs on with no arguments.
* I/O: :func:`load_table` (the one table parser, line-numbered errors),
  :func:`load_matches` / :func:`save_matches` (``x1 y1 x2 y2`` lines), :func:`load_matrices`,
  :func:`load_intrinsics`, :func:`write_colmap_cameras`, :func:`colmap_camera_arguments`,
  :func:`write_opencv_camera` (all writers atomic), :func:`decompose_projection`.
"""

from __future__ import annotations

from .example import ExampleGroundTruth, example_ground_truth, example_images, scale_intrinsics
from .io import (
    atomic_output,
    check_output_path,
    colmap_camera_arguments,
    decompose_projection,
    load_intrinsics,
    load_matches,
    load_matrices,
    load_table,
    save_matches,
    write_colmap_cameras,
    write_opencv_camera,
    write_text_atomic,
)
from .loaders import (
    ChessboardSequence,
    MertonCollege,
    SceauxCastle,
    StereoPair,
    TempleRing,
    TwoViewPair,
    load_chessboard,
    load_merton,
    load_motorcycle,
    load_sceaux,
    load_temple_ring,
    load_uzh_pair,
    shared_data_dir,
)

__all__ = [
    "ChessboardSequence",
    "ExampleGroundTruth",
    "MertonCollege",
    "SceauxCastle",
    "StereoPair",
    "TempleRing",
    "TwoViewPair",
    "atomic_output",
    "check_output_path",
    "colmap_camera_arguments",
    "decompose_projection",
    "example_ground_truth",
    "example_images",
    "load_chessboard",
    "load_intrinsics",
    "load_matches",
    "load_matrices",
    "load_merton",
    "load_motorcycle",
    "load_sceaux",
    "load_table",
    "load_temple_ring",
    "load_uzh_pair",
    "save_matches",
    "scale_intrinsics",
    "shared_data_dir",
    "write_colmap_cameras",
    "write_opencv_camera",
    "write_text_atomic",
]
