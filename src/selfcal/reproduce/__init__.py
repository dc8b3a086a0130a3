"""Reproductions of both papers' experiments: ``selfcal reproduce EXPERIMENT``."""

from . import ma, newsam  # noqa: F401  (registers the experiments)
from ._runner import EXPERIMENTS, ExperimentResult, Series, run_experiment, write_csv, write_plot

__all__ = ["EXPERIMENTS", "ExperimentResult", "Series", "run_experiment", "write_csv",
           "write_plot"]
