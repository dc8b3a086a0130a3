"""Benchmark of the image pipeline: time per stage on a 1-megapixel pair, and accuracy of
:func:`selfcal.calibrate_images` on every set in ``../shared/data`` with ground truth.

Run: ``python benchmarks/pipeline.py [--quick] [--out PATH]``. Prints two tables and writes
``benchmarks/results/latest-pipeline.json`` (via ``_harness.report``). Target: under 1.5 s in
all for the 1-megapixel pair on a 2-core machine.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import selfcal  # noqa: E402
from _harness import report  # noqa: E402
from selfcal import datasets  # noqa: E402

#: The timing target for the whole 1-megapixel pair, seconds.
TARGET_SECONDS = 1.5
#: Repetitions of the timing (the median is reported).
REPEATS = 3


def _megapixel_pair(root: Path | None) -> tuple[list[np.ndarray], str]:
    """Two ~1-megapixel grayscale images: the UZH pair downscaled (or the bundled example
    upscaled when the shared data are absent)."""
    import cv2

    if root is not None:
        try:
            u = datasets.load_uzh_pair(root)
            imgs = [cv2.imread(str(p), cv2.IMREAD_GRAYSCALE) for p in u.images]
            h, w = imgs[0].shape
            s = np.sqrt(1e6 / (w * h))
            size = (round(w * s), round(h * s))
            return [cv2.resize(im, size, interpolation=cv2.INTER_AREA) for im in imgs], \
                f"UZH pair resized to {size[0]}x{size[1]}"
        except selfcal.InputError:
            pass
    imgs = [cv2.imread(str(p), cv2.IMREAD_GRAYSCALE) for p in datasets.example_images()[:2]]
    size = (1155, 866)
    return [cv2.resize(im, size, interpolation=cv2.INTER_CUBIC) for im in imgs], \
        f"bundled example upscaled to {size[0]}x{size[1]}"


def time_stages(images: list[np.ndarray]) -> list[dict[str, Any]]:
    """Median seconds of each stage of one pair, then of the whole call."""
    from selfcal.pipeline import analyze_pair, detect_features, match_features

    h, w = images[0].shape
    pp = ((w - 1) / 2.0, (h - 1) / 2.0)
    runs: dict[str, list[float]] = {}

    def add(name: str, dt: float) -> None:
        runs.setdefault(name, []).append(dt)

    for _ in range(REPEATS):
        t = time.perf_counter()
        f1 = detect_features(images[0])
        f2 = detect_features(images[1])
        add("features (2 images)", time.perf_counter() - t)
        t = time.perf_counter()
        m = match_features(f1, f2)
        add("matching", time.perf_counter() - t)
        t = time.perf_counter()
        analyze_pair(0, 1, m.x1, m.x2, principal_point=pp, image_size=(w, h),
                     index1=m.index1, index2=m.index2, rng=np.random.default_rng(0))
        add("pair analysis (F, H, focal, bootstrap)", time.perf_counter() - t)
        t = time.perf_counter()
        res = selfcal.calibrate_images(images, progress=False)
        add("calibrate_images, whole", time.perf_counter() - t)
        for k, v in res.timings.items():
            add(f"  calibrate_images: {k}", v)
    rows = []
    for name, vals in runs.items():
        rows.append({"stage": name, "median_s": float(np.median(vals)),
                     "min_s": float(np.min(vals)), "max_s": float(np.max(vals))})
    rows.append({"stage": "target (whole)", "median_s": TARGET_SECONDS, "min_s": "",
                 "max_s": ""})
    return rows


def _row(name: str, truth: float | None, res: Any, expected: str, seconds: float
         ) -> dict[str, Any]:
    ok = bool(res)
    f = res.f if ok else None
    err = (f - truth) / truth if ok and truth else None
    std = res.f_std if ok else None
    return {"dataset": name, "status": str(res.status), "expected": expected,
            "f_true": truth, "f_est": f, "f_std": std,
            "rel_error_pct": None if err is None else 100 * err,
            "error_in_std": None if err is None or not std else abs(f - truth) / std,
            "pairs_used": sum(p.used for p in res.pairs), "pairs": len(res.pairs),
            "seconds": seconds, "reason": res.reason[:120]}


def accuracy(root: Path | None, quick: bool) -> list[dict[str, Any]]:
    rows = []

    def run(name, paths, truth, expected, **kw):
        t = time.perf_counter()
        res = selfcal.calibrate_images(paths, selfcal.CalibrationOptions(**kw), progress=False)
        rows.append(_row(name, truth, res, expected, time.perf_counter() - t))
        print(f"  {name}: {res.status} {res.reason[:150]}", flush=True)

    gt = datasets.example_ground_truth()
    run("bundled example (Merton 512x384)", None, gt.focal, "within 3 %")
    run("bundled example, principal point 'auto'", None, gt.focal, "within 3 %",
        principal_point="auto")
    if root is None:
        return rows
    m = datasets.load_merton(root)
    run("Merton College I (1024x768)", m.images, m.focal, "within 3 %")
    u = datasets.load_uzh_pair(root)
    pp = (float(u.K[0, 2]), float(u.K[1, 2]))
    run("UZH two-view pair (images, K's principal point)", u.images, u.focal, "within 3 %",
        principal_point=pp)
    run("UZH two-view pair (images, centre assumed)", u.images, u.focal, "|err| <= 3 std")
    t0 = time.perf_counter()
    res = _uzh_matches(u, pp)
    rows.append(_row("UZH two-view pair (84 given matches, K's pp)", u.focal, res,
                     "|err| <= 3 std", time.perf_counter() - t0))
    mc = datasets.load_motorcycle(root)
    run("Middlebury motorcycle (rectified)", mc.images, mc.f, "DEGENERATE")
    t = datasets.load_temple_ring(root)
    temple = t.images[:8] if quick else t.images
    run(f"temple sparse ring ({len(temple)} views)", temple, t.focal,
        "refuse, or |err| <= 3 std")
    c = datasets.load_chessboard(root)
    frames = c.images[::6] if quick else c.images[::3]
    run(f"chessboard ({len(frames)} frames, distorted)", frames, c.focal,
        "refuse, or |err| <= 3 std")
    if not quick:
        s = datasets.load_sceaux(root)
        run("Sceaux castle (11, nominal K)", s.images, s.focal, "a few % (nominal)")
        run("Sceaux castle, EXIF prior", s.images, s.focal, "a few % (nominal)",
            prior_focal="exif")
    return rows


def _uzh_matches(u: Any, pp: tuple[float, float]) -> Any:
    """The UZH pair's curated matches through the pair stage alone (no feature detection)."""
    from selfcal.pipeline import analyze_pair
    from selfcal.results import Status

    rep = analyze_pair(0, 1, u.x1, u.x2, principal_point=pp, image_size=u.image_size,
                       rng=np.random.default_rng(0)).report

    class _R:  # the few fields _row reads
        status = Status.OK if rep.used else Status.DEGENERATE
        f = rep.f
        f_std = rep.f_std
        pairs = (rep,)
        reason = rep.message

        def __bool__(self) -> bool:
            return rep.used and rep.f is not None

    return _R()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="fewer views per data set")
    ap.add_argument("--out", default=None, help="JSON output path")
    args = ap.parse_args(argv)
    root = datasets.shared_data_dir()
    images, what = _megapixel_pair(root)
    print(f"timing: {what}", flush=True)
    timing = time_stages(images)
    print("accuracy:", flush=True)
    acc = accuracy(root, args.quick)
    report("pipeline", {"time per stage, 1-megapixel pair": timing,
                        "accuracy on real data": acc},
           params={"pair": what, "repeats": REPEATS, "quick": args.quick,
                   "shared_data": str(root) if root else None},
           out=args.out,
           key_fields={"time per stage, 1-megapixel pair": ["stage"],
                       "accuracy on real data": ["dataset"]})
    return 0


if __name__ == "__main__":
    sys.exit(main())
