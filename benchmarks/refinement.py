"""Maximum-likelihood refinement: accuracy, honesty of the uncertainty, speed.

Tables (one run, side by side):

1. Two views, shared focal length, 200 points, 1 px noise, 20 % outliers:
   ``selfcal.estimate_focal_lengths`` vs PoseLib's ``estimate_shared_focal_relative_pose``
   (when installed) vs the closed form alone (``refine=False``), on identical scenes: median
   and 90th-percentile focal error, success rate (status OK and error < 10 %), median time
   per call, with a 95 % bootstrap interval of the median error over the trials. PoseLib runs
   at its best ``max_epipolar_error`` (RANSAC inlier threshold, px), tuned first on a separate
   seed (:data:`POSELIB_THRESHOLDS` on ``--tune-seed``, the lowest mean of the two families'
   median errors); the setting is stated in the table and the tuning rows are printed. Two
   scene families from :func:`selfcal.simulation.general_motion`: ``wide``
   (depths 2-6, baseline 2-3, 25 degree jitter of the second camera's aim; the issue's
   target scenes: PoseLib measures about 0.7 % there) and ``default`` (the generator's
   defaults: camera 2 aims at the cloud centre from nearly the same distance, close to the
   shared-focal degeneracy of axes meeting at equal distances, so every method is worse).
2. Calibration of the reported std: ``z = (f_est - f_true) / f_std`` over the trials of
   table 1 (500 by default; the issue asks std(z) in 0.8..1.25), and of the full intrinsics
   over the Ma et al. trials of table 3 (200 by default; with fewer trials than 500 the band
   is also given widened by the 99.9 % sampling spread of a standard deviation).
3. Ma et al.'s protocol at 2 px: the linear algorithms (Kruppa parallel / perpendicular,
   Hartley's rotation) and the bundle adjustment started from them (model "full", tracks
   across the four views), mean K error in % (Ma et al.'s Frobenius measure).

BLAS is limited to one thread before numpy loads (PoseLib is single-threaded; on a loaded
two-core machine a multithreaded BLAS makes the many small SVDs 10-100 times slower).

Usage: ``python benchmarks/refinement.py [--quick] [--trials N] [--ma-trials N] [--seed S]
[--tune-seed S] [--tune-trials N] [--out PATH]``
(``--out benchmarks/baselines/refinement.json`` rewrites the committed baseline).
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _harness import report  # noqa: E402
from selfcal.geometry import intrinsics_error  # noqa: E402
from selfcal.refinement import estimate_focal_lengths, refine_calibration  # noqa: E402
from selfcal.simulation import add_outliers, general_motion, ma_protocol  # noqa: E402

F_TRUE = 800.0
SUCCESS_ERROR = 0.10
SCENES = {
    "wide": {"depth_range": (2.0, 6.0), "baseline": (2.0, 3.0), "jitter_deg": 25.0},
    "default": {},
}
MA_CASES = [
    ("parallel", "XX-YY-ZZ", 20.0, 1.0),
    ("perpendicular", "XY-YZ-ZX", 30.0, 1.0),
    ("rotation", "X-Y", 20.0, 0.0),
]
MA_NOISE = 2.0
#: PoseLib's RANSAC ``max_epipolar_error`` candidates (px), tuned on ``--tune-seed``.
POSELIB_THRESHOLDS = (0.5, 1.0, 2.0, 3.0, 4.0, 6.0, 8.0)
BOOTSTRAP = 2000


def _poselib():
    try:
        import poselib
    except ImportError:
        return None
    return poselib


def z_band(n: int) -> tuple[float, float]:
    """The issue's band 0.8..1.25 for std(z), widened by the 99.9 % sampling spread of a
    standard deviation over ``n`` trials (as in tests/test_refinement_covariance.py)."""
    from scipy.stats import chi2

    lo = np.sqrt(chi2.ppf(0.0005, n - 1) / (n - 1))
    hi = np.sqrt(chi2.ppf(0.9995, n - 1) / (n - 1))
    return 0.8 * lo, 1.25 * hi


def _scene(seed: int, family: str) -> tuple:
    scene = general_motion(seed, num_points=200, **SCENES[family])
    x1, x2 = scene.observations(1.0, seed + 1)
    x1, x2, _ = add_outliers(x1, x2, 0.2, scene.image_size, seed + 2)
    return scene, x1, x2


def _trial_seeds(seed: int, trials: int) -> list[int]:
    """Scene seeds of one run; ``seed`` 0 is the committed baseline's set."""
    return [10_000 * (k + 1) + 7 + 1_000_003 * seed for k in range(trials)]


def _poselib_focal(poselib, x1: np.ndarray, x2: np.ndarray, image_size: tuple,
                   max_epipolar_error: float) -> float:
    pp = np.array(image_size, dtype=np.float64) / 2.0
    pair, _ = poselib.estimate_shared_focal_relative_pose(
        x1, x2, pp, {"max_epipolar_error": max_epipolar_error}, {})
    return float(pair.camera1.focal())


def tune_poselib(poselib, seed: int, trials: int) -> tuple[float, list[dict]]:
    """PoseLib's best ``max_epipolar_error`` on a separate seed: the candidate with the lowest
    mean over the scene families of the median focal error."""
    rows = []
    for thr in POSELIB_THRESHOLDS:
        medians = {}
        for family in SCENES:
            f = []
            for s in _trial_seeds(seed, trials):
                scene, x1, x2 = _scene(s, family)
                f.append(_poselib_focal(poselib, x1, x2, scene.image_size, thr))
            medians[family] = float(100 * np.median(np.abs(np.array(f) / F_TRUE - 1.0)))
        rows.append({"max_epipolar_error_px": thr, "tune_seed": seed, "trials": trials,
                     **{f"median_error_pct_{k}": v for k, v in medians.items()},
                     "mean_of_medians_pct": float(np.mean(list(medians.values())))})
    best = min(rows, key=lambda r: r["mean_of_medians_pct"])["max_epipolar_error_px"]
    return best, rows


def two_view_trial(seed: int, family: str, poselib, max_epipolar_error: float) -> dict:
    scene, x1, x2 = _scene(seed, family)
    out: dict = {}
    t0 = time.perf_counter()
    res = estimate_focal_lengths(x1, x2, image_size=scene.image_size, rng=seed)
    out["ours_time"] = time.perf_counter() - t0
    out["ours_ok"] = bool(res)
    out["ours_f"] = res.f if res else np.nan
    out["ours_std"] = res.f_std if res else np.nan
    out["ours_init"] = res.diagnostics.scores.get("initialization")
    t0 = time.perf_counter()
    cf = estimate_focal_lengths(x1, x2, image_size=scene.image_size, rng=seed, refine=False)
    out["cf_time"] = time.perf_counter() - t0
    out["cf_ok"] = bool(cf)
    out["cf_f"] = cf.f if cf else np.nan
    if poselib is not None:
        t0 = time.perf_counter()
        out["poselib_f"] = _poselib_focal(poselib, x1, x2, scene.image_size,
                                          max_epipolar_error)
        out["poselib_time"] = time.perf_counter() - t0
        out["poselib_ok"] = True
    return out


def _median_interval(e: np.ndarray, seed: int) -> str:
    """95 % bootstrap interval of the median of ``e`` (trials resampled), in %."""
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, len(e), (BOOTSTRAP, len(e)))
    lo, hi = np.quantile(np.median(e[idx], axis=1), [0.025, 0.975])
    return f"{100 * lo:.3g}-{100 * hi:.3g}"


def _summary(name: str, family: str, f: np.ndarray, ok: np.ndarray, times: np.ndarray
             ) -> dict:
    err = np.abs(f / F_TRUE - 1.0)
    good = ok & np.isfinite(err)
    e = np.where(good, err, np.inf)
    success = good & (err < SUCCESS_ERROR)
    return {"scenes": family, "method": name, "trials": len(f),
            "median_error_pct": float(100 * np.median(e)),
            "median_95%_interval": _median_interval(e, len(f)),
            "p90_error_pct": float(100 * np.quantile(e, 0.9)),
            "success_pct": float(100 * np.mean(success)),
            "median_ms": float(1000 * np.median(times))}


def two_view_tables(trials: int, seed: int, max_epipolar_error: float
                    ) -> tuple[list[dict], list[dict], dict]:
    poselib = _poselib()
    rows, calib = [], []
    raw: dict = {}
    for family in SCENES:
        results = [two_view_trial(s, family, poselib, max_epipolar_error)
                   for s in _trial_seeds(seed, trials)]
        col = {k: np.array([r.get(k, np.nan) for r in results]) for k in results[0]}
        rows.append(_summary("selfcal estimate_focal_lengths", family, col["ours_f"],
                             col["ours_ok"].astype(bool), col["ours_time"]))
        if poselib is not None:
            rows.append(_summary("PoseLib estimate_shared_focal_relative_pose "
                                 f"(max_epipolar_error {max_epipolar_error:g} px)", family,
                                 col["poselib_f"], col["poselib_ok"].astype(bool),
                                 col["poselib_time"]))
        rows.append(_summary("closed form only (refine=False)", family, col["cf_f"],
                             col["cf_ok"].astype(bool), col["cf_time"]))
        ok = col["ours_ok"].astype(bool)
        z = (col["ours_f"][ok] - F_TRUE) / col["ours_std"][ok]
        lo, hi = z_band(int(ok.sum()))
        calib.append({"case": f"two-view f ({family})", "trials": int(ok.sum()),
                      "std_z": float(np.std(z)), "mean_z": float(np.mean(z)),
                      "coverage_95_pct": float(100 * np.mean(np.abs(z) < 1.959964)),
                      "median_rel_std_pct": float(100 * np.median(
                          col["ours_std"][ok] / col["ours_f"][ok])),
                      "in_0.8_1.25": bool(0.8 <= np.std(z) <= 1.25),
                      "sampling_band": f"{lo:.2f}-{hi:.2f}",
                      "in_sampling_band": bool(lo <= np.std(z) <= hi)})
        raw[family] = {"prior_initializations": int(sum(
            1 for r in results if r["ours_init"] and str(r["ours_init"]).startswith("prior")))}
    return rows, calib, raw


def ma_tables(trials: int) -> tuple[list[dict], list[dict]]:
    from selfcal.kruppa import calibrate_kruppa
    from selfcal.rotation import calibrate_rotating

    rows, calib = [], []
    for label, code, angle, tr in MA_CASES:
        lin_err, ref_err, z, times = [], [], [], []
        lin_fail = ref_fail = 0
        for k in range(trials):
            trial = ma_protocol(code, angle_deg=angle, tr_ratio=tr, noise=MA_NOISE,
                                rng=20_000 + k)
            if label == "rotation":
                lin = calibrate_rotating(trial.homographies(), image_size=(500, 500))
            else:
                lin = calibrate_kruppa(trial.fundamentals(), motion=label,
                                       image_size=(500, 500))
            if not lin:
                lin_fail += 1
                continue
            lin_err.append(intrinsics_error(trial.K, lin.K))
            t0 = time.perf_counter()
            cal = refine_calibration(trial.observations, lin, model="full")
            times.append(time.perf_counter() - t0)
            if not cal:
                ref_fail += 1
                continue
            ref_err.append(intrinsics_error(trial.K, cal.K))
            p = cal.diagnostics.scores["parameters"]
            z.append([(p[n] - 250.0) / cal.std[n] for n in ("fx", "fy", "cx", "cy")])
        rows.append({"motion": label, "code": code, "angle_deg": angle, "noise_px": MA_NOISE,
                     "trials": trials, "linear_mean_error_pct": float(np.mean(lin_err)),
                     "linear_failures": lin_fail,
                     "refined_mean_error_pct": float(np.mean(ref_err)),
                     "refined_median_error_pct": float(np.median(ref_err)),
                     "refined_failures": ref_fail,
                     "refine_median_ms": float(1000 * np.median(times))})
        zz = np.array(z)
        sd = zz.std(axis=0)
        lo, hi = z_band(len(zz))
        calib.append({"case": f"Ma {label} (fx, fy, cx, cy)", "trials": len(zz),
                      "std_z": "/".join(f"{v:.2f}" for v in sd),
                      "mean_z": "/".join(f"{v:.2f}" for v in zz.mean(axis=0)),
                      "coverage_95_pct": float(100 * np.mean(np.abs(zz) < 1.959964)),
                      "in_0.8_1.25": bool(np.all((sd >= 0.8) & (sd <= 1.25))),
                      "sampling_band": f"{lo:.2f}-{hi:.2f}",
                      "in_sampling_band": bool(np.all((sd >= lo) & (sd <= hi)))})
    return rows, calib


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="50 two-view and 20 Ma trials")
    ap.add_argument("--trials", type=int, default=None, help="two-view trials (500)")
    ap.add_argument("--ma-trials", type=int, default=None, help="Ma protocol trials (200)")
    ap.add_argument("--seed", type=int, default=0, help="two-view scene set (0: baseline's)")
    ap.add_argument("--tune-seed", type=int, default=1,
                    help="scene set on which PoseLib's threshold is tuned (not --seed)")
    ap.add_argument("--tune-trials", type=int, default=None, help="tuning trials (200)")
    ap.add_argument("--out", default=None, help="JSON output path")
    args = ap.parse_args(argv)
    trials = args.trials or (50 if args.quick else 500)
    ma_trials = args.ma_trials or (20 if args.quick else 200)
    tune_trials = args.tune_trials or (30 if args.quick else 200)
    if args.tune_seed == args.seed:
        ap.error("--tune-seed must differ from --seed (tune on a separate seed)")
    t0 = time.perf_counter()
    poselib = _poselib()
    best, tuning = (tune_poselib(poselib, args.tune_seed, tune_trials) if poselib is not None
                    else (float("nan"), []))
    two_view, calib, raw = two_view_tables(trials, args.seed, best)
    ma, ma_calib = ma_tables(ma_trials)
    tables = {
        f"PoseLib max_epipolar_error tuned on seed {args.tune_seed}": tuning,
        "two views, shared f, 200 points, 1 px, 20 % outliers": two_view,
        "calibration of the reported std, z = (est - true) / std": calib + ma_calib,
        f"Ma et al. protocol at {MA_NOISE:g} px: linear vs refined (mean K error %)": ma,
    }
    params = {"trials": trials, "ma_trials": ma_trials, "f_true": F_TRUE,
              "success_error": SUCCESS_ERROR, "scenes": SCENES, "noise_px": 1.0,
              "outliers": 0.2, "num_points": 200, "prior_initializations": raw,
              "seed": args.seed, "tune_seed": args.tune_seed, "tune_trials": tune_trials,
              "poselib_max_epipolar_error": best,
              "seconds": round(time.perf_counter() - t0, 1),
              "blas_threads": os.environ.get("OPENBLAS_NUM_THREADS")}
    names = list(tables)
    key_fields = {names[0]: ["max_epipolar_error_px"], names[1]: ["scenes", "method"],
                  names[2]: ["case"], names[3]: ["motion"]}
    report("refinement", tables, params, out=args.out, key_fields=key_fields)
    return 0


if __name__ == "__main__":
    sys.exit(main())
