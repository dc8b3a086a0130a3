"""selfcal calibrate: photos (or a video) of one camera -> its intrinsics K, with a diagnosis.

With no arguments it runs on the example shipped with selfcal (three Merton College I
photographs, Oxford VGG) and prints the error against their ground truth."""

from __future__ import annotations

import argparse
import sys

import numpy as np

from ..errors import InputError
from ._common import EXIT_CODES_HELP, EXIT_FAILED, EXIT_OK, emit_json, parse_xy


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


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if value < 2:
        raise argparse.ArgumentTypeError(f"expected at least 2, got {value}")
    return value


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "calibrate", help="intrinsics K from photos or a video of one camera",
        description=__doc__, epilog=EXIT_CODES_HELP + ". Exit code 3 here: calibration is "
        "impossible from these images (planar scene, pure translation, too little motion); "
        "the reason is printed.",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("inputs", nargs="*", metavar="IMAGES... | VIDEO",
                   help="two or more photos of one camera, or one video (default: the "
                        "bundled example)")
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
    p.add_argument("--max-frames", type=_positive_int, default=20, metavar="N",
                   help="at most N key frames from a video (default 20)")
    p.add_argument("--json", metavar="PATH", default=None,
                   help="write the result as JSON to PATH ('-' for stdout, which silences "
                        "the summary and the progress bar)")
    p.add_argument("--colmap", metavar="PATH", default=None,
                   help="write a COLMAP cameras.txt (SIMPLE_PINHOLE, or PINHOLE) to PATH")
    p.add_argument("--plot", metavar="PATH", default=None,
                   help="write a PNG of the per-pair estimates to PATH")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..pipeline import CalibrationOptions, calibrate_images

    to_stdout = args.json == "-"
    progress = False if (args.quiet or to_stdout) else None
    example = not args.inputs
    options = CalibrationOptions(shared_focal=args.shared_focal,
                                 principal_point=args.principal_point,
                                 prior_focal=args.prior_focal, max_frames=args.max_frames)
    result = calibrate_images(args.inputs or None, options, progress=progress, rng=args.seed)
    truth = None
    if example:
        from ..datasets import example_ground_truth

        truth = example_ground_truth()
    if args.json is not None:
        payload = result.as_dict()
        if truth is not None:
            err = None if result.focal is None else (result.focal - truth.focal) / truth.focal
            payload["ground_truth"] = {"K": truth.K.mean(axis=0), "focal": truth.focal,
                                       "focal_relative_error": err,
                                       "source": "Oxford VGG Merton College I cameras"}
        emit_json(payload, args.json)
    if not to_stdout:
        K_true = None if truth is None else truth.K.mean(axis=0)
        if example:
            print("running on the bundled example: three Merton College I photos "
                  "(Oxford VGG, see selfcal/data/merton/SOURCE.txt)")
        print(result.summary(K_true))
    if result and args.colmap:
        from ..datasets import write_colmap_cameras

        write_colmap_cameras(args.colmap, result.K, result.image_size, pixel_centers=True)
    if args.plot:
        from ..pipeline.plot import plot_calibration

        plot_calibration(result, args.plot,
                         ground_truth=None if truth is None else truth.focal)
    if not result:
        print(f"selfcal calibrate: calibration impossible: {result.reason}", file=sys.stderr)
        return EXIT_FAILED
    return EXIT_OK
