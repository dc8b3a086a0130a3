"""Reject calibration candidates by chirality (Ma et al. Theorem 4, Comment 4)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..errors import InputError
from ..fundamental import fundamental_8pt
from ..geometry import relative_pose_from_essential
from ..results import Calibration, Candidate, Diagnostics, Status
from ..validation import (
    as_float_array,
    as_fundamental,
    as_intrinsics,
    as_point_pair,
    as_probability,
)

__all__ = ["select_by_chirality"]


def _as_pairs(x1: object, x2: object) -> list[tuple[np.ndarray, np.ndarray]]:
    """One (x1, x2) pair, or a sequence of pairs (one per F)."""
    a = x1 if isinstance(x1, np.ndarray) else None
    if a is not None and a.ndim == 2:
        return [as_point_pair(x1, x2, 8)]
    if isinstance(x1, (list, tuple)) and isinstance(x2, (list, tuple)):
        if len(x1) and np.ndim(x1[0]) == 2:
            if len(x1) != len(x2):
                raise InputError(f"x1, x2: expected the same number of image pairs, got "
                                 f"{len(x1)} and {len(x2)}")
            return [as_point_pair(a, b, 8) for a, b in zip(x1, x2)]
    return [as_point_pair(x1, x2, 8)]


def _as_candidates(candidates: Sequence[object]) -> list[Candidate]:
    out = []
    for i, c in enumerate(candidates):
        if isinstance(c, Candidate):
            out.append(c)
        else:
            out.append(Candidate(K=as_intrinsics(c, f"candidates[{i}]"),
                                 residual=float("nan")))
    if not out:
        raise InputError("candidates: expected at least one candidate K")
    return out


def _essential(F: np.ndarray, K: np.ndarray) -> np.ndarray:
    """``K^T F K`` projected to the nearest essential matrix (singular values 1, 1, 0)."""
    U, _, Vt = np.linalg.svd(K.T @ F @ K)
    return U @ np.diag([1.0, 1.0, 0.0]) @ Vt


def chirality_counts(K: np.ndarray, Fs: Sequence[np.ndarray],
                     pairs: Sequence[tuple[np.ndarray, np.ndarray]]) -> list[tuple[int, int]]:
    """Per image pair ``(num_in_front, num_behind)`` for the best of the four poses of
    ``K^T F K``."""
    out = []
    for F, (a, b) in zip(Fs, pairs):
        _, _, mask = relative_pose_from_essential(_essential(F, K), a, b, K, K)
        n = int(mask.sum())
        out.append((n, len(a) - n))
    return out


def select_by_chirality(candidates: Sequence[Candidate | np.ndarray], x1: object, x2: object,
                        fundamentals: object = None, *, min_fraction: float = 1.0
                        ) -> Calibration:
    """Rank calibration candidates by chirality: reconstructions must put the points in front
    of both cameras.

    A K that solves Kruppa's equations but not the calibration problem makes
    ``K R K^-1`` a non-rotation; Theorem 4 shows it then pushes a plane N to infinity, so the
    points beyond N get negative depths. With each candidate, ``E = K^T F K`` (projected to
    the nearest essential matrix) is decomposed into the four poses, the matches are
    triangulated, and the pose with the most points in front of both cameras is kept; the
    number of points still behind counts against the candidate.

    Parameters
    ----------
    candidates : sequence of :class:`~selfcal.results.Candidate` or (3, 3) arrays
        The calibrations to test (e.g. ``calibrate_kruppa(...).candidates``).
    x1, x2 : (N, 2) arrays, or sequences of them (one pair per F)
        Matching pixels, ``x2^T F x1 = 0``.
    fundamentals : (3, 3) array or sequence of them, optional
        The F of each image pair; estimated with ``selfcal.fundamental.fundamental_8pt``
        when omitted.
    min_fraction : float
        A candidate passes when at least this fraction of all points is in front (1.0:
        every point, as Theorem 4 asks of noise-free data; lower it for noisy matches).

    Returns
    -------
    Calibration
        ``candidates`` sorted: passing first, then by residual (then points behind), each
        with ``info`` extended by
        ``num_in_front``, ``num_behind``, ``behind_per_pair`` and ``passes``; ``K`` is the first
        candidate when it passes. ``status`` OK, or DEGENERATE when no candidate passes
        (``K`` None). ``diagnostics.scores`` holds the counts of every candidate in input
        order (``num_behind``, ``num_in_front``, ``passes``).

    Raises
    ------
    InputError
        For bad shapes, fewer than 8 matches per pair, a number of pairs that differs from
        the number of F, no candidates, or ``min_fraction`` outside (0, 1].

    Notes
    -----
    With finitely many points a wrong candidate whose plane N misses the convex hull of the
    points and camera centres is not rejected (Comment 4: quasi-affine reconstructions);
    chirality then cannot decide and the residual ordering remains.

    References
    ----------
    Ma et al. 2001, Theorem 4 and Comment 4; R. Hartley, "Chirality", IJCV 26(1), 1998.

    Examples
    --------
    >>> import numpy as np
    >>> from selfcal.simulation import ma_protocol
    >>> from selfcal import select_by_chirality
    >>> trial = ma_protocol("XY-YZ-ZX", 30.0, rng=0)
    >>> obs, Fs = trial.observations, trial.exact_fundamentals()
    >>> x1 = [obs[0]] * 3
    >>> x2 = [obs[k] for k in (1, 2, 3)]
    >>> res = select_by_chirality([trial.K, trial.K * [[1.3], [1.3], [1]]], x1, x2, Fs)
    >>> res.candidates[0].info["num_behind"]
    0
    """
    cands = _as_candidates(candidates)
    pairs = _as_pairs(x1, x2)
    if as_probability(min_fraction, "min_fraction", closed=True) == 0:
        raise InputError(f"min_fraction: expected a number in (0, 1], got {min_fraction!r}")
    if fundamentals is None:
        Fs = [fundamental_8pt(a, b) for a, b in pairs]
    else:
        arr = as_float_array(fundamentals, "fundamentals")
        if arr.ndim not in (2, 3):
            raise InputError("fundamentals: expected a (3, 3) array or a sequence of them, got "
                             f"shape {arr.shape}")
        Fs = [as_fundamental(f, "fundamentals") for f in (arr[None] if arr.ndim == 2 else arr)]
    if len(Fs) != len(pairs):
        raise InputError(f"fundamentals: expected one F per image pair ({len(pairs)}), got "
                         f"{len(Fs)}")
    total = sum(len(a) for a, _ in pairs)
    annotated = []
    for c in cands:
        counts = chirality_counts(c.K, Fs, pairs)
        behind = sum(b for _, b in counts)
        info = dict(c.info)
        info.update(num_in_front=total - behind, num_behind=behind,
                    behind_per_pair=[b for _, b in counts],
                    passes=bool(total - behind >= min_fraction * total - 1e-9))
        annotated.append(Candidate(K=c.K, residual=c.residual, info=info))
    order = sorted(range(len(annotated)), key=lambda i: (
        not annotated[i].info["passes"],
        annotated[i].residual if np.isfinite(annotated[i].residual) else np.inf,
        annotated[i].info["num_behind"]))
    ranked = tuple(annotated[i] for i in order)
    best = ranked[0]
    scores = {"num_behind": [a.info["num_behind"] for a in annotated],
              "num_in_front": [a.info["num_in_front"] for a in annotated],
              "passes": [a.info["passes"] for a in annotated], "num_points": total,
              "order": order}
    n_pass = sum(a.info["passes"] for a in annotated)
    if best.info["passes"]:
        msg = (f"{n_pass} of {len(annotated)} candidates put at least {min_fraction:.0%} of "
               f"the {total} points in front of both cameras; best has "
               f"{best.info['num_behind']} behind")
        return Calibration(K=best.K, status=Status.OK, candidates=ranked, method="chirality",
                           diagnostics=Diagnostics(message=msg, scores=scores))
    msg = (f"no candidate puts {min_fraction:.0%} of the {total} points in front of both "
           f"cameras (fewest behind: {best.info['num_behind']}); Theorem 4 rejects them all")
    return Calibration(K=None, status=Status.DEGENERATE, candidates=ranked, method="chirality",
                       diagnostics=Diagnostics(message=msg, configuration="chirality",
                                               scores=scores))
