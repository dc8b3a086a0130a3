"""Maximum-likelihood refinement: accuracy, honesty of the uncertainty, speed.

Tables (one run, side by side):

1. Two views, shared focal length, 200 points, 1 px noise, 20 % outliers:
   ``selfcal.estimate_focal_lengths`` vs PoseLib's ``estimate_shared_focal_relative_pose``
   (when installed) vs the closed form alone (``refine=False``), on identical scenes: median
   and 90th-percentile focal error, success rate (status OK and error < 10 %), median time
   per call. Two scene families from :func:`selfcal.simulation.general_motion`: ``wide``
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

Usage: ``python benchmarks/refinement.py [--quick] [--trials N] [--ma-trials N] [--out PATH]``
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


def two_view_trial(seed: int, family: str, poselib) -> dict:
    scene = general_motion(seed, num_points=200, **SCENES[family])
    x1, x2 = scene.observations(1.0, seed + 1)
    x1, x2, _ = add_outliers(x1, x2, 0.2, scene.image_size, seed + 2)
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
        pp = np.array(scene.image_size, dtype=np.float64) / 2.0
        t0 = time.perf_counter()
        pair, _ = poselib.estimate_shared_focal_relative_pose(
            x1, x2, pp, {"max_epipolar_error": 1.0}, {})
        out["poselib_time"] = time.perf_counter() - t0
        out["poselib_f"] = float(pair.camera1.focal())
        out["poselib_ok"] = True
    return out


def _summary(name: str, family: str, f: np.ndarray, ok: np.ndarray, times: np.ndarray
             ) -> dict:
    err = np.abs(f / F_TRUE - 1.0)
    good = ok & np.isfinite(err)
    e = np.where(good, err, np.inf)
    success = good & (err < SUCCESS_ERROR)
    return {"scenes": family, "method": name, "trials": len(f),
            "median_error_pct": float(100 * np.median(e)),
            "p90_error_pct": float(100 * np.quantile(e, 0.9)),
            "success_pct": float(100 * np.mean(success)),
            "median_ms": float(1000 * np.median(times))}


def two_view_tables(trials: int) -> tuple[list[dict], list[dict], dict]:
    poselib = _poselib()
    rows, calib = [], []
    raw: dict = {}
    for family in SCENES:
        results = [two_view_trial(10_000 * (k + 1) + 7, family, poselib) for k in range(trials)]
        col = {k: np.array([r.get(k, np.nan) for r in results]) for k in results[0]}
        rows.append(_summary("selfcal estimate_focal_lengths", family, col["ours_f"],
                             col["ours_ok"].astype(bool), col["ours_time"]))
        if poselib is not None:
            rows.append(_summary("PoseLib estimate_shared_focal_relative_pose", family,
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
    ap.add_argument("--out", default=None, help="JSON output path")
    args = ap.parse_args(argv)
    trials = args.trials or (50 if args.quick else 500)
    ma_trials = args.ma_trials or (20 if args.quick else 200)
    t0 = time.perf_counter()
    two_view, calib, raw = two_view_tables(trials)
    ma, ma_calib = ma_tables(ma_trials)
    tables = {
        "two views, shared f, 200 points, 1 px, 20 % outliers": two_view,
        "calibration of the reported std, z = (est - true) / std": calib + ma_calib,
        f"Ma et al. protocol at {MA_NOISE:g} px: linear vs refined (mean K error %)": ma,
    }
    params = {"trials": trials, "ma_trials": ma_trials, "f_true": F_TRUE,
              "success_error": SUCCESS_ERROR, "scenes": SCENES, "noise_px": 1.0,
              "outliers": 0.2, "num_points": 200, "prior_initializations": raw,
              "seconds": round(time.perf_counter() - t0, 1),
              "blas_threads": os.environ.get("OPENBLAS_NUM_THREADS")}
    key_fields = {list(tables)[0]: ["scenes", "method"], list(tables)[1]: ["case"],
                  list(tables)[2]: ["motion"]}
    report("refinement", tables, params, out=args.out, key_fields=key_fields)
    return 0


if __name__ == "__main__":
    sys.exit(main())
