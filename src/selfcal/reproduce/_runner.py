"""Experiment registry and the machinery every experiment shares: the coordinate frame and
camera of a run, seeded trials, error statistics, seed spread, progress, CSV / JSON / PNG
output."""

from __future__ import annotations

import csv
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from ..simulation import MA_INTRINSICS
from ..threads import limit_threads
from ..validation import as_intrinsics

__all__ = ["EXPERIMENTS", "FRAMES", "PAIRINGS", "ExperimentResult", "Options", "Progress",
           "Series", "experiment", "parse_intrinsics", "run_experiment", "trial_rng",
           "write_csv", "write_plot"]

#: Coordinates the linear self-calibration systems are solved in. ``"pixels"`` is the
#: papers' reading (Ma et al. section 4 works in pixels); ``"preconditioned"`` is what the
#: calibrators do by default (image centre to 0, longer side to [-1, 1]).
FRAMES = ("pixels", "preconditioned")
#: Image pairs of a multi-view trial: every view with the reference view 0, or each view
#: with the one before it (Figs 5-6: "between consecutive frames").
PAIRINGS = ("reference", "consecutive")


class Progress:
    """A progress bar over trials (tqdm on stderr when enabled), a no-op otherwise.

    Experiments call :meth:`add` with the number of trials they will run and :meth:`update`
    after each; several calls to :meth:`add` (several seeds) extend one bar.
    """

    def __init__(self, enabled: bool = False, desc: str = "") -> None:
        self.enabled, self.desc, self._bar = bool(enabled), desc, None

    def add(self, total: int) -> None:
        if not self.enabled:
            return
        if self._bar is None:
            try:
                from tqdm import tqdm
            except ImportError:  # optional: progress only
                self.enabled = False
                return
            self._bar = tqdm(total=0, desc=self.desc, unit="trial", file=sys.stderr,
                             leave=False)
        self._bar.total += int(total)
        self._bar.refresh()

    def update(self, n: int = 1) -> None:
        if self._bar is not None:
            self._bar.update(n)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None


@dataclass(frozen=True)
class Options:
    """How an experiment is run (what the CLI flags choose).

    Attributes
    ----------
    frame : {"pixels", "preconditioned"}
        Coordinates of the linear Kruppa / rotation systems (see :data:`FRAMES`).
    K : (3, 3) array
        The true camera of Ma et al.'s protocol (default the paper's ``A``).
    pairing : {"reference", "consecutive"}
        Image pairs of a multi-view trial (see :data:`PAIRINGS`).
    refine : bool
        Add the maximum-likelihood refinement curve (beyond the papers; the slowest part).
    progress : Progress
        Where each trial is counted.
    """

    frame: str = "pixels"
    K: np.ndarray = field(default_factory=lambda: MA_INTRINSICS.copy())
    pairing: str = "reference"
    refine: bool = True
    progress: Progress = field(default_factory=Progress)

    def describe(self) -> dict[str, Any]:
        K = self.K
        return {"frame": self.frame, "pairing": self.pairing,
                "intrinsics": [float(K[0, 0]), float(K[1, 1]), float(K[0, 2]), float(K[1, 2])]}


@dataclass(frozen=True)
class Series:
    """One curve: per x value, the mean and median error (%) over successful trials and the
    number of trials that failed (falsy result) or returned no estimate."""

    label: str
    mean_error: list[float]
    median_error: list[float]
    failures: list[int]
    trials: int


@dataclass(frozen=True)
class ExperimentResult:
    """A reproduced figure or table. ``series[0]`` is the main curve (selfcal's answer).

    ``seed_means`` (when several seeds were run) maps each series label to one list of
    per-x means per seed; ``mean_interval`` to per-x ``[min, max]`` of those means.
    """

    experiment: str
    title: str
    x: list[float]
    x_label: str
    series: list[Series]
    paper_claim: str = ""
    notes: str = ""
    rows: list[dict[str, Any]] | None = None  # for table experiments
    extra: dict[str, Any] = field(default_factory=dict)
    y_label: str = "error of K, %"

    def as_dict(self) -> dict[str, Any]:
        if self.rows is not None and not self.series:
            return {"experiment": self.experiment, "title": self.title, "rows": self.rows,
                    "paper_claim": self.paper_claim, "notes": self.notes, **self.extra}
        main = self.series[0]
        return {
            "experiment": self.experiment, "title": self.title, "x": self.x,
            "x_label": self.x_label, "y_label": self.y_label,
            "mean_error": main.mean_error,
            "median_error": main.median_error, "failures": main.failures,
            "trials": main.trials,
            "series": [s.__dict__ for s in self.series],
            "paper_claim": self.paper_claim, "notes": self.notes, **self.extra,
        }

    def table(self) -> list[dict[str, Any]]:
        if self.rows is not None and not self.series:
            return self.rows
        spread = self.extra.get("mean_interval", {})
        out = []
        for i, xv in enumerate(self.x):
            row: dict[str, Any] = {self.x_label: xv}
            for s in self.series:
                row[f"{s.label} mean %"] = s.mean_error[i]
                if s.label in spread:
                    lo, hi = spread[s.label][i]
                    row[f"{s.label} mean over seeds"] = f"{lo:.3g}-{hi:.3g}"
                row[f"{s.label} median %"] = s.median_error[i]
                row[f"{s.label} failed"] = s.failures[i]
            out.append(row)
        return out


ExperimentFn = Callable[[int, int, Options], ExperimentResult]
EXPERIMENTS: dict[str, tuple[ExperimentFn, str, int]] = {}


def experiment(name: str, description: str, default_trials: int = 100
               ) -> Callable[[ExperimentFn], ExperimentFn]:
    """Register ``fn(trials, seed, options) -> ExperimentResult`` under ``name``."""

    def deco(fn: ExperimentFn) -> ExperimentFn:
        EXPERIMENTS[name] = (fn, description, default_trials)
        return fn

    return deco


def trial_rng(seed: int, trial: int) -> np.random.Generator:
    """The rng of one trial. It does not depend on the x value, so every point of a curve sees
    the same scenes and the same unit noise draws (common random numbers: smooth curves)."""
    return np.random.default_rng(np.random.SeedSequence([seed, trial]))


def summarize(label: str, errors: list[list[float | None]], trials: int) -> Series:
    """Errors per x value (None = failed trial) -> a Series."""
    mean, median, failed = [], [], []
    for errs in errors:
        ok = np.array([e for e in errs if e is not None and np.isfinite(e)], dtype=float)
        failed.append(len(errs) - len(ok))
        mean.append(float(ok.mean()) if len(ok) else float("nan"))
        median.append(float(np.median(ok)) if len(ok) else float("nan"))
    return Series(label, mean, median, failed, trials)


def parse_intrinsics(text: str | Sequence[float] | np.ndarray) -> np.ndarray:
    """``"fx,fy,cx,cy"`` (or 4 numbers, or a (3, 3) K) -> K with zero skew."""
    if isinstance(text, np.ndarray) and text.shape == (3, 3):
        return as_intrinsics(text, "intrinsics")
    if isinstance(text, str):
        try:
            vals = [float(v) for v in text.replace(" ", "").split(",")]
        except ValueError:
            raise InputError(f"intrinsics: expected fx,fy,cx,cy (4 numbers), got {text!r}"
                             ) from None
    else:
        vals = [float(v) for v in np.ravel(text)]
    if len(vals) != 4 or not np.all(np.isfinite(vals)) or vals[0] <= 0 or vals[1] <= 0:
        raise InputError(f"intrinsics: expected fx,fy,cx,cy with positive focal lengths, got "
                         f"{text!r}")
    fx, fy, cx, cy = vals
    return np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])


def _seed_spread(results: list[ExperimentResult]) -> dict[str, Any]:
    means = {s.label: [t.mean_error for r in results for t in r.series if t.label == s.label]
             for s in results[0].series}
    interval = {k: [[float(np.nanmin(c)), float(np.nanmax(c))]
                    if np.any(np.isfinite(c)) else [float("nan")] * 2
                    for c in np.array(v, dtype=float).T] for k, v in means.items()}
    return {"seeds": [int(r.extra["seed"]) for r in results], "seed_means": means,
            "mean_interval": interval}


def run_experiment(name: str, trials: int | None = None, seed: int = 0, *,
                   frame: str = "pixels", intrinsics: object = None,
                   pairing: str = "reference", seeds: int = 1, refine: bool = True,
                   progress: Progress | None = None) -> ExperimentResult:
    """Run one registered experiment.

    Parameters
    ----------
    name : experiment name (``EXPERIMENTS``).
    trials : trials per x value (default the experiment's).
    seed : base seed; with ``seeds > 1`` the seeds ``seed .. seed + seeds - 1`` are run, the
        result is the first seed's and ``extra`` holds every seed's means and their
        per-x ``[min, max]`` (``seed_means``, ``mean_interval``). The refinement curve runs
        on the first seed only (it is beyond the papers and the slow part).
    frame, intrinsics, pairing, refine : see :class:`Options` (``intrinsics`` as
        ``"fx,fy,cx,cy"``, 4 numbers or a K; default the paper's ``A``).

    The numerics run single-threaded (:func:`selfcal.threads.limit_threads`): small matrices
    gain nothing from a BLAS pool and concurrent runs would oversubscribe the cores.
    """
    if name not in EXPERIMENTS:
        raise InputError(f"experiment: expected one of {', '.join(sorted(EXPERIMENTS))}, "
                         f"got {name!r}")
    for v, what in ((seed, "seed"), (seeds, "seeds")):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 0:
            raise InputError(f"{what}: expected a non-negative whole number, got {v!r}")
    if seeds < 1:
        raise InputError(f"seeds: expected at least 1, got {seeds}")
    if frame not in FRAMES:
        raise InputError(f"frame: expected one of {', '.join(FRAMES)}, got {frame!r}")
    if pairing not in PAIRINGS:
        raise InputError(f"pairing: expected one of {', '.join(PAIRINGS)}, got {pairing!r}")
    K = MA_INTRINSICS.copy() if intrinsics is None else parse_intrinsics(intrinsics)
    fn, _, default = EXPERIMENTS[name]
    n = default if trials is None else int(trials)
    if n < 1:
        raise InputError(f"trials: expected a positive number, got {trials}")
    opts = Options(frame=frame, K=K, pairing=pairing, refine=bool(refine),
                   progress=progress or Progress())
    results = []
    with limit_threads(1):
        for s in range(seed, seed + seeds):
            # the refinement curve (beyond the papers, the slow part) on the first seed only
            r = fn(n, s, opts if s == seed else replace(opts, refine=False))
            results.append(replace(r, extra={**r.extra, "seed": s, **opts.describe()}))
    opts.progress.close()
    if seeds == 1 or not results[0].series:
        return results[0]
    return replace(results[0], extra={**results[0].extra, **_seed_spread(results)})


def write_csv(result: ExperimentResult, path: Path) -> None:
    rows = result.table()
    if not rows:
        return
    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


def write_plot(result: ExperimentResult, path: Path) -> bool:
    """A PNG of every series' mean (and median) error; False when matplotlib is absent or
    the experiment is a table.

    A point where some trials failed is annotated with the count; a point where every trial
    failed (no mean to draw) is marked on the x axis with its count, so a gap is never
    silent. The legend goes below the axes, where it covers no data.
    """
    if result.rows is not None and not result.series:
        return False
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return False
    fig, ax = plt.subplots(figsize=(6.4, 4.8), dpi=110)
    x = np.asarray(result.x, dtype=float)
    spread = result.extra.get("mean_interval", {})
    for s in result.series:
        mean = np.asarray(s.mean_error, dtype=float)
        (line,) = ax.plot(x, mean, marker="o", label=f"{s.label} (mean)")
        c = line.get_color()
        ax.plot(x, s.median_error, linestyle="--", alpha=0.6, color=c,
                label=f"{s.label} (median)")
        if s.label in spread:
            lo, hi = np.asarray(spread[s.label], dtype=float).T
            ax.fill_between(x, lo, hi, color=c, alpha=0.15, linewidth=0)
        for xi, yi, nf in zip(x, mean, s.failures):
            if nf and np.isfinite(yi):
                ax.annotate(f"{nf} failed", (xi, yi), textcoords="offset points",
                            xytext=(3, 4), fontsize=6, color=c)
            elif nf:
                ax.plot([xi], [0.0], marker="x", color=c, markersize=8, clip_on=False)
                ax.annotate(f"all {nf} failed", (xi, 0.0), textcoords="offset points",
                            xytext=(3, 6), fontsize=6, color=c)
    ax.set_xlabel(result.x_label)
    ax.set_ylabel(result.y_label)
    ax.set_ylim(bottom=0.0)
    ax.set_title(result.title, fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=6, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2,
              frameon=False)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return True
