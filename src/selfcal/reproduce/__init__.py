"""Reproductions of both papers' experiments: ``selfcal reproduce EXPERIMENT``."""

from . import ma, newsam  # noqa: F401  (registers the experiments)
from ._runner import (
    EXPERIMENTS,
    FRAMES,
    PAIRINGS,
    ExperimentResult,
    Options,
    Progress,
    Series,
    parse_intrinsics,
    run_experiment,
    trial_rng,
    write_csv,
    write_plot,
)

__all__ = ["EXPERIMENTS", "FRAMES", "PAIRINGS", "ExperimentResult", "Options", "Progress",
           "Series", "parse_intrinsics", "run_experiment", "trial_rng", "write_csv",
           "write_plot"]
