"""Focal lengths from one F: accuracy, degeneracy, throughput; side by side with PoseLib.

    python benchmarks/focal_two_view.py [--quick] [--trials N] [--rounds R] [--out PATH]
                                        [--seed S] [--only TABLE ...]

Tables:

* ``accuracy``: general two-view motion (640x480, principal points at the centre, focal
  lengths uniform in 600..1200 px, shared or varying), Gaussian noise 0, 0.5, 1, 2 px on 100
  points, F by the normalized 8-point algorithm or by the robust estimator with 20 %
  outliers. Relative focal error (both cameras pooled for the two-focal methods) over the
  cases where the method returned a number: median and p90 in %, and the % of cases with no
  number (ours: a status other than OK, with its reason; PoseLib: NaN, 0 or negative).
  ``silent`` counts results that are OK but not a finite positive number (must be 0).
* ``poselib_failures``: for every case where PoseLib answered NaN, 0 or a negative focal,
  the status we gave.
* ``degeneracy_class_i``: a verging stereo head (coplanar optical axes, class (i)) whose second
  camera is tilted out of the plane by 0..20 deg, 1 px noise, 8-point F: the focal error of
  the two-focal estimate (raw f^2, whatever the status) binned by the class-(i) score; the
  threshold (selfcal.focal.DEGENERACY_THRESHOLD) is read off this curve.
* ``degeneracy_shared``: the shared-focal quadratic on verging heads with 0..16 deg of
  vergence asymmetry (symmetric vergence is degenerate), 1 px noise.
* ``mu_roots``: how often the roots of (39) satisfy mu1 < -1 < mu2 (the paper's observation).
* ``throughput``: solves per CPU second, side by side with PoseLib's per-call rate measured
  in the same run (``x_poselib``; on random exact F with two focal lengths in 300..3000 px):
  batched (one call on N = 1e5 and 1e6 matrices, end to end with validation; each method on
  random exact F of its own model, two focal lengths or one shared) on numpy and, when
  numba is installed (``selfcal[fast]``), compiled (``first_call_s``: the first call of the
  process, a load from numba's on-disk cache when it holds the loop, else its
  compilation); and one F per call on Python floats and, with
  numba, compiled (``SELFCAL_NUMBA=1``; ``us_per_solve`` is its latency) and with the default
  setting after the process's first ``fast.SWITCH_CALLS`` calls of the method
  (``per call default``: compiled from there on). Every path is single-threaded, i.e. one
  core. Each row is the best of 5 calls in each of ``--rounds`` (3) runs of the section, one
  after the other: its best round and, ``x_poselib_worst``, its worst. PoseLib is timed
  before every method's rows in every round and every ratio uses its best rate of the whole
  run (on a shared machine a slow PoseLib measurement would otherwise inflate the ratios of
  the rows after it).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import selfcal  # noqa: E402
from _harness import report  # noqa: E402
from selfcal.focal import fast  # noqa: E402
from selfcal.fundamental import estimate_fundamental, fundamental_8pt  # noqa: E402
from selfcal.geometry import hat, intrinsics  # noqa: E402
from selfcal.simulation import (  # noqa: E402
    add_noise,
    add_outliers,
    general_motion,
    verging_stereo_head,
)

try:  # optional, for the side-by-side only
    import poselib
except ImportError:  # pragma: no cover
    poselib = None

PP = (320.0, 240.0)
NOISES = (0.0, 0.5, 1.0, 2.0)


def _pct(x: float) -> float | str:
    """A percentage, or "inf" when more than the quantile's share of estimates is imaginary."""
    return float(x * 100) if np.isfinite(x) else "inf"


def _stats(err: np.ndarray, failed: np.ndarray) -> dict[str, float]:
    e = err[~failed]
    return {"median_%": float(np.median(e) * 100) if e.size else np.nan,
            "p90_%": float(np.percentile(e, 90) * 100) if e.size else np.nan,
            "failed_%": float(np.mean(failed) * 100)}


def _poselib_focals(F: np.ndarray, pp: tuple[float, float], iterative: bool = False
                    ) -> tuple[float, float]:
    c1, c2 = poselib.focals_from_fundamental(F, np.array(pp), np.array(pp))
    if iterative:
        c1, c2, _ = poselib.focals_from_fundamental_iterative(F, c1, c2)
    return float(c1.focal()), float(c2.focal())


def _bad(f: float) -> bool:
    return not (np.isfinite(f) and f > 0)


def accuracy(trials: int, rng: np.random.Generator) -> tuple[list[dict], list[dict]]:
    rows: list[dict[str, Any]] = []
    failures: dict[str, int] = {}
    for mode in ("shared", "varying"):
        for source in ("8pt", "robust-20%"):
            for noise in NOISES:
                Fs, f1s, f2s = [], [], []
                for _ in range(trials):
                    f1 = rng.uniform(600, 1200)
                    f2 = f1 if mode == "shared" else rng.uniform(600, 1200)
                    scene = general_motion(rng, K1=intrinsics(f1, PP), K2=intrinsics(f2, PP))
                    x1 = add_noise(scene.project(0), noise, rng)
                    x2 = add_noise(scene.project(1), noise, rng)
                    if source == "8pt":
                        F = fundamental_8pt(x1, x2)
                    else:
                        x1, x2, _ = add_outliers(x1, x2, 0.2, scene.image_size, rng)
                        fr = estimate_fundamental(x1, x2, threshold=max(1.0, 2.6 * noise),
                                                  rng=rng)
                        if not fr:
                            continue
                        F = fr.F
                    Fs.append(F)
                    f1s.append(f1)
                    f2s.append(f2)
                F, f1, f2 = np.array(Fs), np.array(f1s), np.array(f2s)
                base = {"mode": mode, "F": source, "noise_px": noise, "n": len(F)}
                for method in ("newsam", "bougnoux"):
                    r = selfcal.focal_lengths_from_fundamental(F, PP, PP, method)
                    err = np.concatenate([np.abs(r.f1 / f1 - 1), np.abs(r.f2 / f2 - 1)])
                    failed = np.concatenate([~r.ok, ~r.ok])
                    silent = int(np.sum(r.ok & ~(np.isfinite(r.f1) & (r.f1 > 0)
                                                 & np.isfinite(r.f2) & (r.f2 > 0))))
                    rows.append({**base, "method": method, **_stats(err, failed),
                                 "silent": silent})
                if poselib is not None:
                    for it in (False, True):
                        pf = np.array([_poselib_focals(G, PP, it) for G in F])
                        bad = np.array([_bad(a) or _bad(b) for a, b in pf])
                        err = np.concatenate([np.abs(pf[:, 0] / f1 - 1), np.abs(pf[:, 1] / f2 - 1)])
                        rows.append({**base, "method": "poselib-iterative" if it else "poselib",
                                     **_stats(err, np.concatenate([bad, bad])), "silent": None})
                        if not it and bad.any():
                            r = selfcal.focal_lengths_from_fundamental(F[bad], PP, PP)
                            for st, cf in zip(r.status, r.diagnostics.configuration):
                                key = f"{st}: {cf}" if cf else f"{st}"
                                failures[key] = failures.get(key, 0) + 1
                if mode == "shared":
                    for method in ("newsam", "sturm"):
                        r = selfcal.shared_focal_from_fundamental(F, PP, method)
                        silent = int(np.sum(r.ok & ~(np.isfinite(r.f) & (r.f > 0))))
                        rows.append({**base, "method": f"shared-{method}",
                                     **_stats(np.abs(r.f / f1 - 1), ~r.ok), "silent": silent})
                print(f"accuracy {mode} {source} {noise} px done", file=sys.stderr)
    fail_rows = [{"our status where poselib gives NaN/0/negative": k, "cases": v}
                 for k, v in sorted(failures.items(), key=lambda kv: -kv[1])]
    return rows, fail_rows


def _raw_error(r: Any, f1: float, f2: float) -> float:
    q1, q2 = r.diagnostics["f1_squared"], r.diagnostics["f2_squared"]
    if not (q1 > 0 and q2 > 0 and np.isfinite(q1) and np.isfinite(q2)):
        return np.inf
    return max(abs(np.sqrt(q1) / f1 - 1), abs(np.sqrt(q2) / f2 - 1))


def degeneracy_class_i(trials: int, rng: np.random.Generator) -> list[dict]:
    scores, errors, flagged = [], [], []
    for elevation in (0.0, 0.1, 0.25, 0.5, 1.0, 2.0, 3.0, 5.0, 8.0, 12.0, 20.0):
        for _ in range(trials):
            f1, f2 = rng.uniform(600, 1200, 2)
            v = rng.uniform(3.0, 12.0, 2)
            scene = verging_stereo_head(tuple(v), rng, K1=intrinsics(f1, PP),
                                        K2=intrinsics(f2, PP), num_points=100,
                                        elevation_deg=elevation * rng.choice([-1.0, 1.0]))
            F = fundamental_8pt(add_noise(scene.project(0), 1.0, rng),
                                add_noise(scene.project(1), 1.0, rng))
            r = selfcal.focal_lengths_from_fundamental(F, PP, PP)
            scores.append(r.diagnostics["class_i"])
            errors.append(_raw_error(r, f1, f2))
            flagged.append(r.status == selfcal.Status.DEGENERATE)
    scores, errors, flagged = map(np.array, (scores, errors, flagged))
    edges = [0.0, 0.001, 0.002, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5, np.inf]
    rows = []
    for lo, hi in zip(edges[:-1], edges[1:]):
        m = (scores >= lo) & (scores < hi)
        if not m.any():
            continue
        e = errors[m]
        rows.append({"class_i_score": f"[{lo:g}, {hi:g})", "n": int(m.sum()),
                     "median_err_%": _pct(np.sort(e)[int(0.5 * (len(e) - 1))]),
                     "p90_err_%": _pct(np.sort(e)[int(0.9 * (len(e) - 1))]),
                     "imaginary_%": float(np.mean(~np.isfinite(e)) * 100),
                     "flagged_%": float(np.mean(flagged[m]) * 100)})
    return rows


def degeneracy_shared(trials: int, rng: np.random.Generator) -> list[dict]:
    rows = []
    for asym in (0.0, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0):
        score, err, status = [], [], []
        for _ in range(trials):
            f = rng.uniform(600, 1200)
            v0 = rng.uniform(2.0, 8.0)
            scene = verging_stereo_head((v0, v0 + asym), rng, focal=f, num_points=100)
            F = fundamental_8pt(add_noise(scene.project(0), 1.0, rng),
                                add_noise(scene.project(1), 1.0, rng))
            r = selfcal.shared_focal_from_fundamental(F, PP)
            score.append(r.diagnostics["shared_score"])
            q = r.diagnostics["f_squared"]
            err.append(abs(np.sqrt(q) / f - 1) if q > 0 else np.inf)
            status.append(str(r.status))
        err = np.array(err)
        exact = selfcal.shared_focal_from_fundamental(
            verging_stereo_head((5.0, 5.0 + asym), 0, focal=800.0).fundamental(0, 1), PP)
        rows.append({"asymmetry_deg": asym, "shared_score_median": float(np.median(score)),
                     "median_err_%": _pct(np.sort(err)[int(0.5 * (len(err) - 1))]),
                     "p90_err_%": _pct(np.sort(err)[int(0.9 * (len(err) - 1))]),
                     "OK_%": float(np.mean(np.array(status) == "OK") * 100),
                     "noise_free": f"{exact.status}" + (
                         f" (rel err {abs(exact.f / 800 - 1):.1e})" if exact else "")})
    return rows


def random_F(n: int, rng: np.random.Generator, *, shared_focal: bool = False
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    a, b, c, d = q.T
    R = np.stack([a * a + b * b - c * c - d * d, 2 * (b * c - a * d), 2 * (b * d + a * c),
                  2 * (b * c + a * d), a * a - b * b + c * c - d * d, 2 * (c * d - a * b),
                  2 * (b * d - a * c), 2 * (c * d + a * b), a * a - b * b - c * c + d * d],
                 -1).reshape(n, 3, 3)
    t = rng.normal(size=(n, 3))
    f1 = rng.uniform(300, 3000, n)
    f2 = f1 if shared_focal else rng.uniform(300, 3000, n)

    def K(f):
        k = np.zeros((n, 3, 3))
        k[:, 0, 0] = k[:, 1, 1] = f
        k[:, 0, 2], k[:, 1, 2], k[:, 2, 2] = PP[0], PP[1], 1.0
        return k

    F = np.linalg.inv(K(f2)).transpose(0, 2, 1) @ hat(t) @ R @ np.linalg.inv(K(f1))
    return F, f1, f2


def mu_roots(n: int, rng: np.random.Generator) -> list[dict]:
    F, f, _ = random_F(n, rng, shared_focal=True)
    r = selfcal.shared_focal_from_fundamental(F, PP)
    d = r.diagnostics
    quad = ~d["linear"] & (r.status != selfcal.Status.DEGENERATE)
    holds = (d["mu_lo"] < -1) & (d["mu_hi"] > -1)
    return [{"configurations": n, "quadratic_case": int(quad.sum()),
             "mu1<-1<mu2": int(holds[quad].sum()),
             "frequency": float(holds[quad].mean()),
             "recovered_exactly": int(np.sum(np.abs(r.f[quad] / f[quad] - 1) < 1e-9))}]


def _best_rate(fn: Any, n: int, repeats: int = 5) -> float:
    """Solves per CPU second of this process, best of ``repeats`` after one warm-up (CPU
    time is what one core delivers when other processes share the machine)."""
    fn()
    cpu = np.inf
    for _ in range(repeats):
        c0 = time.process_time()
        fn()
        cpu = min(cpu, time.process_time() - c0)
    return n / cpu


BATCH_CALLS = {
    "newsam": lambda G: selfcal.focal_lengths_from_fundamental(G, PP, PP, "newsam"),
    "bougnoux": lambda G: selfcal.focal_lengths_from_fundamental(G, PP, PP, "bougnoux"),
    "shared-newsam": lambda G: selfcal.shared_focal_from_fundamental(G, PP, "newsam"),
    "shared-sturm": lambda G: selfcal.shared_focal_from_fundamental(G, PP, "sturm"),
}


def _poselib_rate(Fc: list[np.ndarray]) -> float:
    pp = np.array(PP)
    return _best_rate(lambda: [poselib.focals_from_fundamental(G, pp, pp) for G in Fc],
                      len(Fc), 5)


def _each(call: Any, Fc: list[np.ndarray]) -> list[Any]:
    return [call(G) for G in Fc]


def throughput(sizes: tuple[int, ...], n_call: int, rng: np.random.Generator,
               rounds: int = 3) -> list[dict]:
    """Side by side in one run: PoseLib's per-call rate (measured again before every
    method's rows; the ratios use its best), ours batched on numpy (``SELFCAL_NUMBA=0``) and
    compiled (numba, when installed; the first call of the process excluded, it is timed
    once in ``first_call_s``), and ours one F per call, on floats and compiled.

    The whole section runs ``rounds`` times, one after the other: each row reports its best
    round and, in ``x_poselib_worst``, its worst (both against PoseLib's best rate of the
    run). On a shared machine a slow spell lasts tens of seconds, longer than one row's
    best of 5 (on this machine everything, PoseLib included, can run at half speed in
    one). Rounds a minute apart give every row, and PoseLib, a chance to be timed outside
    such a spell; the worst round shows how far one moved it."""
    # each family on the F of its own model: a shared focal length's solver given two
    # different focal lengths finds ~5 % of them imaginary and ~5 % far from the scale,
    # re-solved (13-16 % slower, docs/focal.md)
    F, _, _ = random_F(max(sizes), rng)
    Fs, _, _ = random_F(max(sizes), rng, shared_focal=True)
    Fc = list(F[:n_call])
    data = {label: (Fs if label.startswith("shared") else F) for label in BATCH_CALLS}
    calls = {label: list(data[label][:n_call]) for label in BATCH_CALLS}
    rates: dict[tuple[str, str, int], list[float]] = {}
    extras: dict[tuple[str, str, int], dict[str, Any]] = {}
    refs: list[float] = []

    def measure_poselib() -> None:
        if poselib is not None:
            refs.append(_poselib_rate(Fc))

    def row(path: str, method: str, n: int, rate: float, **extra: Any) -> None:
        key = (path, method, n)
        rates.setdefault(key, []).append(rate)
        extras.setdefault(key, extra)  # the first round's (first_call_s: the process's)

    previous = os.environ.get("SELFCAL_NUMBA")
    try:
        for rnd in range(rounds):
            for n in sizes:
                for label, call in BATCH_CALLS.items():
                    measure_poselib()
                    G = data[label][:n]
                    os.environ["SELFCAL_NUMBA"] = "0"
                    row("batch numpy", label, n, _best_rate(partial(call, G), n))
                    os.environ["SELFCAL_NUMBA"] = "1"
                    if fast.enabled(n):
                        t0 = time.perf_counter()
                        call(G[:fast.MIN_BATCH])
                        first_call_s = time.perf_counter() - t0
                        row("batch numba", label, n, _best_rate(partial(call, G), n),
                            first_call_s=round(first_call_s, 2))
            for label, call in BATCH_CALLS.items():
                measure_poselib()
                os.environ["SELFCAL_NUMBA"] = "0"
                one = calls[label]
                row("per call", label, n_call, _best_rate(partial(_each, call, one), n_call))
                os.environ["SELFCAL_NUMBA"] = "1"
                if fast.single_available():
                    row("per call numba", label, n_call,
                        _best_rate(partial(_each, call, one), n_call))
                    # the default setting, once the process has made SWITCH_CALLS calls
                    del os.environ["SELFCAL_NUMBA"]
                    if rnd == 0:
                        for _ in range(-(-fast.SWITCH_CALLS // n_call)):
                            _each(call, one)
                    row("per call default", label, n_call,
                        _best_rate(partial(_each, call, one), n_call),
                        after_calls=fast.SWITCH_CALLS)
            if poselib is not None:
                row("per call", "poselib-iterative", n_call,
                    _best_rate(lambda: [_poselib_focals(G, PP, True) for G in Fc], n_call))
            print(f"throughput round {rnd + 1} of {rounds} done", file=sys.stderr)
    finally:
        if previous is None:
            os.environ.pop("SELFCAL_NUMBA", None)
        else:
            os.environ["SELFCAL_NUMBA"] = previous
    best = max(refs) if refs else None
    if best is not None:
        rates = {("per call", "poselib", n_call): refs, **rates}
    rows = []
    for (path, method, n), r in rates.items():
        top = max(r)
        rows.append({"path": path, "method": method, "n": n,
                     "M_solves_per_cpu_s": top / 1e6, "us_per_solve": 1e6 / top,
                     "x_poselib": top / best if best else None,
                     "x_poselib_worst": min(r) / best if best else None,
                     **extras.get((path, method, n), {})})
    return rows


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="fewer trials, smaller batches")
    ap.add_argument("--trials", type=int, help="trials per accuracy cell and sweep step")
    ap.add_argument("--out", help="JSON output path (default benchmarks/results/...)")
    ap.add_argument("--seed", type=int, default=20260512)
    ap.add_argument("--rounds", type=int, default=3,
                    help="runs of the throughput section (each row: its best and worst)")
    ap.add_argument("--only", nargs="+", metavar="TABLE",
                    help="run only these tables (accuracy, degeneracy, mu_roots, throughput)")
    args = ap.parse_args(argv)
    trials = args.trials or (40 if args.quick else 300)
    sizes, n_call = ((100_000,), 5_000) if args.quick else ((100_000, 1_000_000), 20_000)
    rng = np.random.default_rng(args.seed)
    t0 = time.perf_counter()
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    want = set(args.only or ("accuracy", "degeneracy", "mu_roots", "throughput"))
    tables: dict[str, list[dict]] = {}
    if "accuracy" in want:
        tables["accuracy"], tables["poselib_failures"] = accuracy(trials, rng)
    if "degeneracy" in want:
        tables["degeneracy_class_i"] = degeneracy_class_i(max(trials // 3, 20), rng)
        tables["degeneracy_shared"] = degeneracy_shared(max(trials // 3, 20), rng)
    if "mu_roots" in want:
        tables["mu_roots"] = mu_roots(10_000, rng)
    if "throughput" in want:
        tables["throughput"] = throughput(sizes, n_call, rng, max(args.rounds, 1))
    params = {"trials": trials, "seed": args.seed, "batch_sizes": sizes, "n_call": n_call,
              "quick": args.quick, "rounds": max(args.rounds, 1), "principal_point": PP,
              "image": [640, 480],
              "degeneracy_threshold": selfcal.focal.DEGENERACY_THRESHOLD,
              "shared_threshold": selfcal.focal.SHARED_THRESHOLD,
              "seconds": round(time.perf_counter() - t0, 1), "load_average_1min": load}
    report("focal_two_view", tables, params, out=args.out,
           key_fields={"accuracy": ["mode", "F", "noise_px", "method"],
                       "throughput": ["path", "method", "n"],
                       "degeneracy_class_i": ["class_i_score"],
                       "degeneracy_shared": ["asymmetry_deg"]})


if __name__ == "__main__":
    main()
