"""Benchmark of the image pipeline: time per stage on a 1-megapixel pair, and accuracy of
:func:`selfcal.calibrate_images` on every set in ``../shared/data`` with ground truth, side by
side with COLMAP (pycolmap, the ``bench`` extra; :mod:`colmap_peer` states its setting).

Run: ``python benchmarks/pipeline.py [--quick] [--no-colmap] [--out PATH]``. Prints the tables
and writes ``benchmarks/results/latest-pipeline.json`` (via ``_harness.report``). Targets: under
1.5 s in all for the 1-megapixel pair on a 2-core machine; photos to K on the 16-view temple ring
no slower than COLMAP's extraction + matching + mapping in the same run. COLMAP runs when
``import pycolmap`` succeeds (its columns say "not installed" otherwise, "skipped" with
``--no-colmap``).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import colmap_peer  # noqa: E402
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


def _selfcal_fields(truth: float | None, res: Any, seconds: float) -> dict[str, Any]:
    ok = bool(res)
    f = res.f if ok else None
    err = (f - truth) / truth if ok and truth else None
    std = res.f_std if ok else None
    k = getattr(res, "distortion", ()) if ok else ()
    return {"status": str(res.status), "f_est": f, "f_std": std,
            "camera_model": getattr(res, "camera_model", None) if ok else None,
            "k1": float(k[0]) if k else None, "k2": float(k[1]) if len(k) > 1 else None,
            "rel_error_pct": None if err is None else 100 * err,
            "error_in_std": None if err is None or not std else abs(f - truth) / std,
            "pairs_used": sum(p.used for p in res.pairs), "pairs": len(res.pairs),
            "seconds": seconds, "reason": res.reason[:160]}


def _colmap_fields(truth: float | None, col: Any) -> dict[str, Any]:
    """The COLMAP columns of one row: a :class:`colmap_peer.ColmapResult`, or a string saying
    why COLMAP did not run (``"not installed"``, ``"skipped"``, ``"n/a (...)"``)."""
    if isinstance(col, str):
        return {"colmap_status": col, "colmap_model": None, "colmap_f": None,
                "colmap_rel_error_pct": None, "colmap_k1": None, "colmap_k2": None,
                "colmap_registered": None, "colmap_seconds": None, "colmap_message": ""}
    err = (col.f - truth) / truth if col and truth else None
    return {"colmap_status": col.status, "colmap_model": col.camera_model, "colmap_f": col.f,
            "colmap_rel_error_pct": None if err is None else 100 * err, "colmap_k1": col.k1,
            "colmap_k2": col.distortion[1] if len(col.distortion) > 1 else None,
            "colmap_registered": f"{col.num_registered}/{col.num_images}",
            "colmap_seconds": col.seconds.get("total"),
            "colmap_message": col.message[:160],
            **{f"colmap_{k}_s": v for k, v in col.seconds.items() if k != "total"}}


def accuracy(root: Path | None, quick: bool, colmap: str) -> tuple[list[dict[str, Any]],
                                                                   dict[str, Any]]:
    """selfcal and COLMAP on every set with ground truth, side by side.

    ``colmap`` is ``"run"``, ``"not installed"`` or ``"skipped"``. Returns the rows and the
    photos-to-K seconds of both on the 16-view temple ring (issue's time target)."""
    rows = []
    cache: dict[Any, Any] = {}  # one COLMAP run per (images, principal point, EXIF, model)
    ring: dict[str, Any] = {}

    def peer(paths, principal_point=None, use_exif=False, na=None,
             camera_model="SIMPLE_RADIAL"):
        if colmap != "run":
            return colmap
        if na is not None:
            return f"n/a ({na})"
        key = (tuple(str(p) for p in paths), principal_point, use_exif, camera_model)
        if key not in cache:
            cache[key] = colmap_peer.run_colmap(paths, principal_point=principal_point,
                                                use_exif=use_exif, camera_model=camera_model)
        return cache[key]

    def run(name, paths, truth, expected, colmap_paths=None, colmap_kw=None, **kw):
        t = time.perf_counter()
        res = selfcal.calibrate_images(paths, selfcal.CalibrationOptions(**kw), progress=False)
        dt = time.perf_counter() - t
        col = peer(colmap_paths if colmap_paths is not None else paths, **(colmap_kw or {}))
        rows.append({"dataset": name, "expected": expected, "f_true": truth,
                     **_selfcal_fields(truth, res, dt), **_colmap_fields(truth, col)})
        what = col if isinstance(col, str) else f"{col.status} {col.message}"
        print(f"  {name}: selfcal {res.status} {res.reason[:120]} | COLMAP {what}",
              flush=True)
        return res, dt, col

    gt = datasets.example_ground_truth()
    example = datasets.example_images()
    run("bundled example (Merton 512x384)", None, gt.focal, "within 3 %", colmap_paths=example)
    run("bundled example, principal point 'auto'", None, gt.focal, "within 3 %",
        colmap_paths=example, principal_point="auto")
    if root is None:
        return rows, ring
    m = datasets.load_merton(root)
    run(f"Merton College I ({m.image_size[0]}x{m.image_size[1]})", m.images, m.focal,
        "within 3 %")
    u = datasets.load_uzh_pair(root)
    pp = (float(u.K[0, 2]), float(u.K[1, 2]))
    run("UZH two-view pair (images, K's principal point)", u.images, u.focal, "within 3 %",
        colmap_kw={"principal_point": pp}, principal_point=pp)
    run("UZH two-view pair (images, centre assumed)", u.images, u.focal, "|err| <= 3 std")
    t0 = time.perf_counter()
    res = _uzh_matches(u, pp)
    rows.append({"dataset": "UZH two-view pair (84 given matches, K's pp)",
                 "expected": "|err| <= 3 std", "f_true": u.focal,
                 **_selfcal_fields(u.focal, res, time.perf_counter() - t0),
                 **_colmap_fields(u.focal, peer(u.images, na="matches, not images"))})
    t = datasets.load_temple_ring(root)
    for k in ((8, 4) if quick else (16, 8, 4)):
        res, dt, col = run(f"temple sparse ring (first {k} of 16 views)", t.images[:k],
                           t.focal, "within 2 % and 3 std" if k == 16 else
                           "within 4 %" if k == 8 else "refuse, or |err| <= 3 std")
        if k == 16:
            ring = {"selfcal": (res, dt), "colmap": col, "f_true": t.focal}
            if colmap == "run":  # COLMAP's default threads (all cores), for the time only
                ring["colmap_all_cores"] = colmap_peer.run_colmap(t.images[:k], num_threads=-1)
    mc = datasets.load_motorcycle(root)
    run("Middlebury motorcycle (rectified)", mc.images, mc.f, "DEGENERATE")
    c = datasets.load_chessboard(root)
    frames = c.images[::10] if quick else c.images[::5]
    run(f"chessboard ({len(frames)} frames, every {10 if quick else 5}th, distorted; "
        f"k1 {c.normalized_distortion[0]:.3f})", frames, c.focal,
        "within 5 % and 3 std, k1 within 30 %" if not quick else "refuse, or |err| <= 3 std")
    if not quick:
        s = datasets.load_sceaux(root)
        run("Sceaux castle (11, nominal K)", s.images, s.focal, "a few % (nominal)")
        run("Sceaux castle, EXIF prior", s.images, s.focal, "a few % (nominal)",
            colmap_kw={"use_exif": True}, prior_focal="exif")
        # model for model: the same camera model forced in both (COLMAP's SIMPLE_RADIAL run
        # is the default row's)
        for model in ("SIMPLE_RADIAL", "RADIAL"):
            run(f"Sceaux castle, {model} in both", s.images, s.focal, "a few % (nominal)",
                colmap_kw={"camera_model": model}, camera_model=model)
    return rows, ring


def _cv2_threads() -> int:
    import cv2

    return int(cv2.getNumThreads())


def ring_timing(ring: dict[str, Any]) -> list[dict[str, Any]]:
    """Photos-to-K seconds on the 16-view temple ring: selfcal's whole call next to COLMAP's
    extraction + matching + mapping (issue target: selfcal no slower)."""
    if not ring:
        return []
    res, dt = ring["selfcal"]
    truth = ring["f_true"]
    rows = [{"method": f"selfcal.calibrate_images (photos to K, OpenCV threads "
                       f"{_cv2_threads()})", "stage": "whole",
             "seconds": dt, "status": str(res.status)}]
    rows += [{"method": "selfcal.calibrate_images", "stage": k, "seconds": v, "status": ""}
             for k, v in res.timings.items()]
    col = ring["colmap"]
    if isinstance(col, str):
        rows.append({"method": "COLMAP", "stage": "whole", "seconds": None, "status": col})
    else:
        rows.append({"method": "COLMAP (extraction + matching + mapping, 1 thread)",
                     "stage": "whole",
                     "seconds": col.seconds.get("total"),
                     "status": f"{col.status} {col.num_registered}/{col.num_images}"
                               + (f", f {100 * (col.f - truth) / truth:+.2f} %" if col else "")})
        rows += [{"method": "COLMAP", "stage": k, "seconds": v, "status": ""}
                 for k, v in col.seconds.items() if k != "total"]
    fast = ring.get("colmap_all_cores")
    if fast is not None:
        err = f", f {100 * (fast.f - truth) / truth:+.2f} %" if fast and truth else ""
        rows.append({"method": "COLMAP, num_threads = -1 (its default: all cores)",
                     "stage": "whole", "seconds": fast.seconds.get("total"),
                     "status": f"{fast.status} {fast.num_registered}/{fast.num_images}{err}"})
    return rows


def _uzh_matches(u: Any, pp: tuple[float, float]) -> Any:
    """The UZH pair's curated matches through the pair stage alone (no feature detection)."""
    from selfcal.pipeline import analyze_pair
    from selfcal.results import Status

    rep = analyze_pair(0, 1, u.x1, u.x2, principal_point=pp, image_size=u.image_size,
                       rng=np.random.default_rng(0)).report

    class _R:  # the few fields _selfcal_fields reads
        status = Status.OK if rep.used else Status.DEGENERATE
        f = rep.f
        f_std = rep.f_std
        pairs = (rep,)
        reason = rep.message

        def __bool__(self) -> bool:
            return rep.used and rep.f is not None

    return _R()


#: Columns of the printed accuracy table; the rest (reasons, COLMAP's seconds per stage) go to
#: the notes table (all are in the JSON).
ACCURACY_COLUMNS = ["dataset", "expected", "f_true", "status", "f_est", "rel_error_pct",
                    "f_std", "error_in_std", "camera_model", "k1", "pairs_used", "pairs",
                    "seconds", "colmap_status", "colmap_model",
                    "colmap_f", "colmap_rel_error_pct", "colmap_k1", "colmap_registered",
                    "colmap_seconds"]


def split_notes(rows: list[dict[str, Any]]) -> tuple[list[dict[str, Any]],
                                                      list[dict[str, Any]]]:
    """The accuracy rows' short columns, and the long ones keyed by data set."""
    table = [{c: r.get(c) for c in ACCURACY_COLUMNS} for r in rows]
    notes = [{"dataset": r["dataset"], **{k: v for k, v in r.items()
                                          if k not in ACCURACY_COLUMNS}} for r in rows]
    return table, notes


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="fewer views per data set")
    ap.add_argument("--no-colmap", action="store_true", help="skip the COLMAP peer")
    ap.add_argument("--out", default=None, help="JSON output path")
    args = ap.parse_args(argv)
    version = colmap_peer.available()
    colmap = "skipped" if args.no_colmap else "not installed" if version is None else "run"
    if colmap == "run":
        import pycolmap

        pycolmap.logging.minloglevel = 2  # COLMAP's errors only, not its progress log
    root = datasets.shared_data_dir()
    images, what = _megapixel_pair(root)
    print(f"timing: {what}", flush=True)
    timing = time_stages(images)
    print(f"accuracy (COLMAP: {colmap if colmap != 'run' else 'pycolmap ' + version}):",
          flush=True)
    acc, ring = accuracy(root, args.quick, colmap)
    table, notes = split_notes(acc)
    tables = {"time per stage, 1-megapixel pair": timing,
              "accuracy on real data": table,
              "accuracy on real data: reasons and COLMAP stages": notes}
    ring_rows = ring_timing(ring)
    if ring_rows:
        tables["photos to K, temple ring 16 views: selfcal vs COLMAP"] = ring_rows
    report("pipeline", tables,
           params={"pair": what, "repeats": REPEATS, "quick": args.quick,
                   "shared_data": str(root) if root else None,
                   "colmap": colmap, "pycolmap": version,
                   "colmap_setting": colmap_peer.SETTING},
           out=args.out,
           key_fields={"time per stage, 1-megapixel pair": ["stage"],
                       "accuracy on real data": ["dataset"]})
    return 0


if __name__ == "__main__":
    sys.exit(main())
