"""Degeneracy of self-calibration: constraint counting (Ma et al. Table I, Lemma 2)."""

from .constraints import ConstraintCount, count_kruppa_constraints, lyapunov_kernel_dimension

__all__ = ["ConstraintCount", "count_kruppa_constraints", "lyapunov_kernel_dimension"]
