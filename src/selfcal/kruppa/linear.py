"""The linear algorithms of Ma et al. section 3.2 on preconditioned fundamental matrices.

Each F' comes with its candidate scales (one for the parallel case, two for the
perpendicular case); every combination of choices gives one stacked normalized system
(eq. 9) whose null vector is a DIAC candidate.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..geometry import is_positive_definite, null_vector, positive_trace, sym_from_vec
from .equations import kruppa_parts

__all__: list[str] = []


@dataclass(frozen=True)
class LinearSolution:
    """One eigenvalue combination: its null vector, singular values and residual."""

    choice: tuple[int, ...]
    scales: tuple[float, ...]
    w: np.ndarray  # symmetric 3x3, positive trace, unit Frobenius norm of the 6-vector
    singular_values: np.ndarray
    residual: float  # |M w| / |Q w|: relative error of the stacked normalized equation
    positive_definite: bool


def _solve(P: Sequence[np.ndarray], Q: Sequence[np.ndarray], scales: Sequence[float],
           choice: tuple[int, ...]) -> LinearSolution:
    lam = [scales_i[c] for scales_i, c in zip(scales, choice)]
    M = np.vstack([p / s**2 - q for p, q, s in zip(P, Q, lam)])
    Qs = np.vstack(Q)
    v, s = null_vector(M)
    v = positive_trace(v)
    den = np.linalg.norm(Qs @ v)
    residual = float(np.linalg.norm(M @ v) / den) if den > 0 else float("inf")
    w = sym_from_vec(v)
    return LinearSolution(choice=choice, scales=tuple(float(x) for x in lam), w=w,
                          singular_values=s, residual=residual,
                          positive_definite=is_positive_definite(w))


def solve_linear(Fps: Sequence[np.ndarray], scales: Sequence[Sequence[float]],
                 max_combinations: int = 4096) -> tuple[list[LinearSolution], str]:
    """Every combination of scale choices (or a greedy search when there are too many).

    Returns the solutions (unsorted) and a note on how the combinations were searched.
    """
    parts = [kruppa_parts(F) for F in Fps]
    P = [p for p, _ in parts]
    Q = [q for _, q in parts]
    sizes = [len(s) for s in scales]
    total = int(np.prod(sizes))
    if total <= max_combinations:
        sols = [_solve(P, Q, scales, c)
                for c in itertools.product(*(range(k) for k in sizes))]
        return sols, f"all {total} combinations of the scale candidates"
    # Greedy coordinate descent on the residual (documented in calibrate_kruppa).
    seen: dict[tuple[int, ...], LinearSolution] = {}

    def get(c: tuple[int, ...]) -> LinearSolution:
        if c not in seen:
            seen[c] = _solve(P, Q, scales, c)
        return seen[c]

    def key(sol: LinearSolution) -> tuple[bool, float]:
        return (not sol.positive_definite, sol.residual)

    current = tuple(0 for _ in sizes)
    improved = True
    while improved:
        improved = False
        for i, k in enumerate(sizes):
            for c in range(k):
                trial = current[:i] + (c,) + current[i + 1:]
                if key(get(trial)) < key(get(current)):
                    current, improved = trial, True
    return list(seen.values()), (f"{total} combinations exceed max_combinations="
                                 f"{max_combinations}: greedy search over {len(seen)}")
