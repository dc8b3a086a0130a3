"""Ma et al. (2001) section 4 protocol: K error of the linear Kruppa algorithms and of
Hartley's pure-rotation algorithm, 8-point F / DLT H from noisy simulated matches.

    python benchmarks/kruppa_ma_protocol.py [--trials 100] [--noise 2] [--out PATH]

Per configuration and noise level the same seeded trials are run through every selection
rule. Errors are ``||A - A_est|| / ||A|| * 100`` (Frobenius, A33 = 1), averaged over the
successful trials (``success`` is the fraction with status OK).

Columns: ``mean``/``median``/``p90`` (%), the calibrate_kruppa default (perpendicular: PD
candidates ranked by residual, no ground truth); ``chirality`` the same ranked by chirality
first (matches given); ``horizon`` eigenvalue_selection="horizon"; ``auto`` motion="auto"
(classification from F, no motion given); ``oracle`` the candidate closest to the ground
truth, as the paper reports Figures 7-8 -- it uses the truth and is for comparison only.
"""

from __future__ import annotations

import argparse
import sys
import time
import zlib
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import selfcal  # noqa: E402
from _harness import report  # noqa: E402
from selfcal.fundamental import fundamental_8pt, homography_dlt  # noqa: E402
from selfcal.geometry import intrinsics_error  # noqa: E402
from selfcal.simulation import ma_protocol  # noqa: E402

IMAGE = (500, 500)
#: (case, motion code, rotation angle in degrees, calibrate_kruppa motion or "rotation")
CASES = [
    ("parallel", "XX-YY-ZZ", 20.0, "parallel"),
    ("perpendicular", "XY-YZ-ZX", 20.0, "perpendicular"),
    ("perpendicular", "XY-YZ-ZX", 30.0, "perpendicular"),
    ("rotation", "X-Y", 20.0, "rotation"),
]
#: The issue's targets: mean K error (%) at 2 px.
TARGETS = {("XX-YY-ZZ", 20.0): 6.0, ("XY-YZ-ZX", 30.0): 20.0, ("X-Y", 20.0): 7.0}


def _stats(errs: list[float]) -> dict[str, float]:
    e = np.array([x for x in errs if np.isfinite(x)])
    if not len(e):
        return {"mean": float("nan"), "median": float("nan"), "p90": float("nan")}
    return {"mean": float(e.mean()), "median": float(np.median(e)),
            "p90": float(np.percentile(e, 90))}


def _err(trial, cal) -> float:
    return intrinsics_error(trial.K, cal.K) if cal else float("nan")


def run_case(code: str, angle: float, motion: str, noise: float, normalization: str,
             trials: int, seed: int) -> dict:
    g = np.random.default_rng(seed + zlib.crc32(f"{code}/{angle}/{noise}".encode()))
    cols: dict[str, list[float]] = {k: [] for k in
                                    ("selected", "chirality", "horizon", "auto", "oracle")}
    t0 = time.perf_counter()
    for _ in range(trials):
        rotation = motion == "rotation"
        trial = ma_protocol(code, angle, 0.0 if rotation else 1.0, noise, g)
        obs = trial.observations
        pairs = [(obs[i], obs[j]) for i, j in trial.pairs]
        if rotation:
            Hs = [homography_dlt(a, b, normalization=normalization) for a, b in pairs]
            cal = selfcal.calibrate_rotating(Hs, image_size=IMAGE)
            cols["selected"].append(_err(trial, cal))
            continue
        Fs = [fundamental_8pt(a, b, normalization=normalization) for a, b in pairs]
        cal = selfcal.calibrate_kruppa(Fs, motion, image_size=IMAGE)
        cols["selected"].append(_err(trial, cal))
        cols["oracle"].append(min((intrinsics_error(trial.K, c.K) for c in cal.candidates),
                                  default=float("nan")))
        cols["auto"].append(_err(trial, selfcal.calibrate_kruppa(Fs, "auto",
                                                                 image_size=IMAGE)))
        if motion == "perpendicular":
            cols["chirality"].append(_err(trial, selfcal.calibrate_kruppa(
                Fs, motion, image_size=IMAGE, matches=pairs)))
            cols["horizon"].append(_err(trial, selfcal.calibrate_kruppa(
                Fs, motion, image_size=IMAGE, eigenvalue_selection="horizon")))
    elapsed = time.perf_counter() - t0
    sel = cols["selected"]
    row = {"case": f"{code} {angle:g}deg", "noise_px": noise, "F_normalization": normalization,
           "trials": trials, "success": float(np.mean(np.isfinite(sel)))}
    row.update({f"{k}": v for k, v in _stats(sel).items()})
    for k in ("chirality", "horizon", "auto", "oracle"):
        row[f"{k}_mean"] = _stats(cols[k])["mean"] if cols[k] else float("nan")
    target = TARGETS.get((code, angle)) if noise == 2.0 else None
    row["target_mean"] = target if target is not None else float("nan")
    row["meets_target"] = ("-" if target is None else
                           ("yes" if row["mean"] <= target else "NO"))
    row["ms_per_trial"] = 1000.0 * elapsed / trials
    return row


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--trials", type=int, default=100)
    ap.add_argument("--noise", type=float, nargs="+", default=[2.0],
                    help="pixel noise sigma(s) (default 2)")
    ap.add_argument("--seed", type=int, default=20010411)
    ap.add_argument("--out", default=None, help="JSON path (default results/latest-...)")
    args = ap.parse_args(argv)
    rows = []
    for _, code, angle, motion in CASES:
        for noise in args.noise:
            for normalization in ("isotropic", "non-isotropic"):
                rows.append(run_case(code, angle, motion, noise, normalization, args.trials,
                                     args.seed))
    params = {"trials": args.trials, "noise": args.noise, "seed": args.seed,
              "image_size": IMAGE, "tr_ratio": 1.0, "num_points": 20,
              "error": "||A - A_est||_F / ||A||_F * 100, A33 = 1, mean over OK trials",
              "oracle": "best candidate against ground truth (paper's Figs. 7-8); not a method"}
    report("kruppa_ma_protocol", {"ma_protocol": rows}, params, out=args.out,
           key_fields={"ma_protocol": ["case", "noise_px", "F_normalization"]})
    failed = [r for r in rows if r["meets_target"] == "NO"]
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
