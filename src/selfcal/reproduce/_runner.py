"""Experiment registry and the machinery every experiment shares: seeded trials, error
statistics, CSV / JSON / PNG output."""

from __future__ import annotations

import csv
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError

__all__ = ["EXPERIMENTS", "ExperimentResult", "Series", "experiment", "run_experiment",
           "trial_rng"]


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
    """A reproduced figure or table. ``series[0]`` is the main curve (selfcal's answer)."""

    experiment: str
    title: str
    x: list[float]
    x_label: str
    series: list[Series]
    paper_claim: str = ""
    notes: str = ""
    rows: list[dict[str, Any]] | None = None  # for table experiments
    extra: dict[str, Any] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        if self.rows is not None and not self.series:
            return {"experiment": self.experiment, "title": self.title, "rows": self.rows,
                    "paper_claim": self.paper_claim, "notes": self.notes, **self.extra}
        main = self.series[0]
        return {
            "experiment": self.experiment, "title": self.title, "x": self.x,
            "x_label": self.x_label, "mean_error": main.mean_error,
            "median_error": main.median_error, "failures": main.failures,
            "trials": main.trials,
            "series": [s.__dict__ for s in self.series],
            "paper_claim": self.paper_claim, "notes": self.notes, **self.extra,
        }

    def table(self) -> list[dict[str, Any]]:
        if self.rows is not None and not self.series:
            return self.rows
        out = []
        for i, xv in enumerate(self.x):
            row: dict[str, Any] = {self.x_label: xv}
            for s in self.series:
                row[f"{s.label} mean %"] = s.mean_error[i]
                row[f"{s.label} median %"] = s.median_error[i]
                row[f"{s.label} failed"] = s.failures[i]
            out.append(row)
        return out


ExperimentFn = Callable[[int, int], ExperimentResult]
EXPERIMENTS: dict[str, tuple[ExperimentFn, str, int]] = {}


def experiment(name: str, description: str, default_trials: int = 100
               ) -> Callable[[ExperimentFn], ExperimentFn]:
    """Register ``fn(trials, seed) -> ExperimentResult`` under ``name``."""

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


def run_experiment(name: str, trials: int | None = None, seed: int = 0) -> ExperimentResult:
    if name not in EXPERIMENTS:
        raise InputError(f"experiment: expected one of {', '.join(sorted(EXPERIMENTS))}, "
                         f"got {name!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InputError(f"seed: expected a non-negative whole number, got {seed!r}")
    fn, _, default = EXPERIMENTS[name]
    n = default if trials is None else int(trials)
    if n < 1:
        raise InputError(f"trials: expected a positive number, got {trials}")
    return fn(n, seed)


def write_csv(result: ExperimentResult, path: Path) -> None:
    rows = result.table()
    if not rows:
        return
    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


def write_plot(result: ExperimentResult, path: Path) -> bool:
    """A PNG of every series' mean error; False when matplotlib is absent or it is a table."""
    if result.rows is not None and not result.series:
        return False
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return False
    fig, ax = plt.subplots(figsize=(6, 4), dpi=110)
    for s in result.series:
        (line,) = ax.plot(result.x, s.mean_error, marker="o", label=f"{s.label} (mean)")
        ax.plot(result.x, s.median_error, linestyle="--", alpha=0.6, color=line.get_color(),
                label=f"{s.label} (median)")
    ax.set_xlabel(result.x_label)
    ax.set_ylabel("error of K, %")
    ax.set_title(result.title, fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return True
