"""selfcal calibrate: photos (or a video) of one camera -> its intrinsics K, with a diagnosis.

    selfcal calibrate photos/                      # every image in the folder
    selfcal calibrate a.jpg b.jpg c.jpg --colmap cameras.txt --opencv camera.yml
    selfcal calibrate clip.mp4 --max-frames 30 --json result.json

With no arguments it runs on the example shipped with selfcal (three Merton College I
photographs, Oxford VGG) and prints the error against their ground truth. A folder stands
for the images inside it, in natural order (img2 before img10). Output files are checked
before any work and written before the summary is printed; a failed calibration removes an
old --colmap / --opencv file rather than leave a stale camera behind."""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np

from ..datasets import example_ground_truth
from ..errors import InputError
from ..pipeline import CalibrationOptions, calibrate_images
from ..pipeline.plot import plot_calibration
from ._common import (
    EXIT_CODES_HELP,
    EXIT_FAILED,
    EXIT_OK,
    check_outputs,
    emit_json,
    integer_at_least,
    parse_xy,
    require_extra,
    warn,
)

#: Output options: attribute -> flag.
OUTPUTS = {"json": "--json", "colmap": "--colmap", "opencv": "--opencv", "plot": "--plot"}


def _principal_point(text: str) -> str | tuple[float, float]:
    if text in ("center", "centre", "auto"):
        return "center" if text == "centre" else text
    try:
        return parse_xy(text, "--principal-point")
    except InputError as exc:
        raise argparse.ArgumentTypeError(f"{exc} (or 'center' / 'auto')") from None


def _prior(text: str) -> float | str:
    if text == "exif":
        return text
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"--prior-focal: expected a focal length in px or 'exif', got {text!r}") from None
    if not np.isfinite(value) or value <= 0:
        raise argparse.ArgumentTypeError(f"--prior-focal: expected a positive number, got "
                                         f"{text!r}")
    return value


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "calibrate", help="intrinsics K from photos or a video of one camera",
        description=__doc__, epilog=EXIT_CODES_HELP + ". Exit code 3 here: calibration is "
        "impossible from these images (planar scene, pure translation, too little motion); "
        "the reason is printed.",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("inputs", nargs="*", metavar="IMAGES... | FOLDER | VIDEO",
                   help="two or more photos of one camera, folders of them, or one video "
                        "(default: the bundled example)")
    focal = p.add_mutually_exclusive_group()
    focal.add_argument("--shared-focal", dest="shared_focal", action="store_true",
                       default=True, help="one focal length for all images (default)")
    focal.add_argument("--varying-focal", dest="shared_focal", action="store_false",
                       help="one focal length per image (zoom)")
    p.add_argument("--principal-point", type=_principal_point, default="center",
                   metavar="X,Y | center | auto",
                   help="principal point in px, 'center' (default) or 'auto' (estimated "
                        "when the views determine it)")
    p.add_argument("--prior-focal", type=_prior, default=None, metavar="PX | exif",
                   help="a prior focal length in px, or 'exif' (from EXIF focal length and "
                        "sensor size); a prior, never a substitute for a failed estimate")
    p.add_argument("--camera-model", default="auto",
                   choices=("auto", "SIMPLE_PINHOLE", "SIMPLE_RADIAL", "RADIAL"),
                   help="camera model (COLMAP's names): 'auto' (default) keeps the radial "
                        "distortion terms the views determine")
    p.add_argument("--max-frames", type=integer_at_least(2), default=20, metavar="N",
                   help="at most N key frames from a video (default 20)")
    p.add_argument("--json", metavar="PATH", default=None,
                   help="write the result as JSON to PATH ('-' for stdout, which silences "
                        "the summary and the progress bar)")
    p.add_argument("--colmap", metavar="PATH", default=None,
                   help="write a COLMAP cameras.txt (SIMPLE_PINHOLE; one camera per image "
                        "with --varying-focal) to PATH")
    p.add_argument("--opencv", metavar="PATH", default=None,
                   help="write an OpenCV FileStorage YAML (camera_matrix, "
                        "distortion_coefficients, image_width, image_height) to PATH")
    p.add_argument("--plot", metavar="PATH", default=None,
                   help="write a PNG of the per-pair estimates to PATH (needs matplotlib: "
                        "pip install \"selfcal[plot]\")")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--quiet", action="store_true",
                   help="no progress bar (there is none either when stderr is not a terminal)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:

    # everything that can be refused is refused before minutes of work
    require_extra("cv2", "selfcal calibrate")
    check_outputs(args, OUTPUTS)
    if args.plot:
        require_extra("matplotlib", "--plot")

    to_stdout = args.json == "-"
    progress = False if (args.quiet or to_stdout) else None
    example = not args.inputs
    options = CalibrationOptions(shared_focal=args.shared_focal,
                                 principal_point=args.principal_point,
                                 prior_focal=args.prior_focal, max_frames=args.max_frames,
                                 camera_model=args.camera_model)
    result = calibrate_images(args.inputs or None, options, progress=progress, rng=args.seed)
    truth = None
    if example:

        truth = example_ground_truth()
    payload = None
    if args.json is not None:
        payload = result.as_dict()
        if truth is not None:
            err = None if result.f is None else (result.f - truth.focal) / truth.focal
            payload["ground_truth"] = {"K": truth.K.mean(axis=0), "focal": truth.focal,
                                       "focal_relative_error": err,
                                       "source": "Oxford VGG Merton College I cameras"}
    # files first (each atomic), then stdout: a closed pipe cannot lose them
    notes = _write_outputs(args, result, payload, truth)
    if args.prior_focal == "exif" and result.prior_focal is None:
        exif_notes = [n for n in result.diagnostics.scores.get("notes", []) if "EXIF" in n]
        warn("calibrate", "--prior-focal exif: " + (exif_notes[0] if exif_notes else
                                                     "no EXIF focal length, no prior used"))
    for note in notes:
        warn("calibrate", note)
    if to_stdout:
        emit_json(payload)
    else:
        K_true = None if truth is None else truth.K.mean(axis=0)
        if example:
            print("running on the bundled example: three Merton College I photos "
                  "(Oxford VGG, see selfcal/data/merton/SOURCE.txt)")
        print(result.summary(K_true))
        colmap = result.colmap_arguments()
        if colmap:
            print(f"COLMAP feature_extractor: {colmap}")
    if not result:
        print(f"selfcal calibrate: calibration impossible: {result.reason}", file=sys.stderr)
        return EXIT_FAILED
    return EXIT_OK


def _write_outputs(args: argparse.Namespace, result, payload, truth) -> list[str]:
    """Write the --json / --colmap / --opencv / --plot files; returns warnings to print."""
    notes = []
    if args.json not in (None, "-"):
        emit_json(payload, args.json)
    for attr, flag, write in (("colmap", "--colmap", result.write_colmap),
                              ("opencv", "--opencv", result.write_opencv)):
        path = getattr(args, attr)
        if not path:
            continue
        if result:
            write(path)
        elif os.path.lexists(path):
            os.remove(path)  # an old camera must not pass for this calibration's
            notes.append(f"{flag}: calibration failed, removed the old {path!r}")
        else:
            notes.append(f"{flag}: calibration failed, {path!r} not written")
    if args.plot:

        plot_calibration(result, args.plot,
                         ground_truth=None if truth is None else truth.focal)
    return notes
