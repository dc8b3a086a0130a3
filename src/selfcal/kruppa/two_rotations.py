"""Calibration from two rotations by chirality (Ma et al. 2001, Theorem 4, Figure 2,
Comment 4)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ..errors import InputError
from ..geometry.conics import positive_trace, sym_from_vec
from ..geometry.intrinsics import intrinsics_from_preconditioned
from ..geometry.normalization import (
    image_transform,
    pixel_scale_from_fundamentals,
    scale_transform,
    transform_fundamental,
)
from ..results import Calibration, Candidate, Diagnostics, MotionClass, Status
from ..validation import as_count, as_flag, as_fundamentals, as_point_pair, choice
from .chirality import chirality_counts
from .classify import classify_motion
from .equations import kruppa_equations, renormalize_fundamental

__all__ = ["calibrate_two_rotations"]

_MOTIONS = ("auto", "parallel", "perpendicular")
#: Relative singular-value tolerance: the 4 constraints of two special F must be independent.
INDEPENDENCE_TOL = 1e-8
#: Bisection steps that locate each end of the chirality interval (in the angle t).
BISECTION_STEPS = 30
#: Zoom levels (ZOOM_SAMPLES each) used when the interval spans fewer than ZOOM_MIN_RUN
#: samples of the coarser grid.
ZOOM_LEVELS, ZOOM_SAMPLES, ZOOM_MIN_RUN = 8, 32, 4


def _longest_run(flags: Sequence[bool]) -> tuple[int, int]:
    """First and last index of the longest run of True (the first such run)."""
    best, k, n = (0, -1), 0, len(flags)
    while k < n:
        if flags[k]:
            j = k
            while j + 1 < n and flags[j + 1]:
                j += 1
            if j - k > best[1] - best[0]:
                best = (k, j)
            k = j + 1
        else:
            k += 1
    return best


def _family_member(t: float, basis: np.ndarray, T: np.ndarray) -> np.ndarray | None:
    W = sym_from_vec(positive_trace(np.cos(t) * basis[0] + np.sin(t) * basis[1]))
    return intrinsics_from_preconditioned(W, T)


def calibrate_two_rotations(Fs: Sequence[np.ndarray] | np.ndarray, x1: Sequence[np.ndarray],
                            x2: Sequence[np.ndarray], motion: str = "auto", *,
                            image_size: Sequence[float] | None = None,
                            precondition: bool = True, num_samples: int = 720) -> Calibration:
    """Intrinsics ``K`` from the fundamental matrices of two motions with independent
    rotation axes, the missing fifth constraint coming from chirality (Theorem 4).

    Two renormalized special F give 2 + 2 = 4 linear constraints on the 5 degrees of freedom
    of ``omega^-1 = K K^T`` (Theorem 3), which :func:`calibrate_kruppa` reports as
    ``RANK_DEFICIENT``: their solutions form a one-parameter family
    ``w(t) = cos(t) w_a + sin(t) w_b``. By Theorem 4 only the true ``K`` makes ``K R K^-1``
    a rotation for both motions; every other member pushes a plane N to infinity, and the
    points beyond N get negative depths. This scans the family, counts the points behind
    either camera for each positive-definite member (:func:`select_by_chirality`'s
    criterion), and keeps the interval of members with the fewest: with finitely many
    points it is an interval containing the truth (Comment 4: quasi-affine
    reconstructions), which shrinks as points fill the space (Figure 2: three lines through
    the scene suffice in the limit). The estimate is the middle of that interval.

    Parameters
    ----------
    Fs : two (3, 3) arrays
        Fundamental matrices ``x2^T F x1 = 0`` in pixels of two motions of one camera, each
        with the rotation axis parallel or perpendicular to the translation.
    x1, x2 : two (N, 2) arrays each
        The matches behind each F (pixels).
    motion : {"auto", "parallel", "perpendicular"}
        The class of both motions; ``"auto"`` classifies each F (:func:`classify_motion`).
    image_size : (width, height), optional
        Preconditions as :func:`calibrate_kruppa` (recommended).
    precondition : bool
        Solve the linear system in the preconditioned frame (default: the image centre at
        the origin, the longer side on [-1, 1] with ``image_size``, else a scale from the
        data). False solves it in the coordinates as given (the papers' pixel frame, for
        reproducing their numbers); ``image_size`` then still bounds a plausible K.
    num_samples : int
        Members of the family scanned over ``t`` in [0, pi) before the interval ends are
        located by bisection.

    Returns
    -------
    Calibration
        ``K`` (the middle of the chirality interval) and ``status`` OK; ``candidates``: the
        estimate, then the two ends of the interval. ``RANK_DEFICIENT`` when the two F do
        not give 4 independent constraints (parallel rotation axes, say);
        ``NOT_POSITIVE_DEFINITE`` when no member of the family is positive definite;
        ``DEGENERATE`` when chirality rejects no positive-definite member (the points leave
        the calibration undetermined; Comment 4) or an F is not parallel/perpendicular
        under ``"auto"``. ``diagnostics.scores``: ``interval`` (t at both ends, radians),
        ``interval_spread_percent`` (``||K_lo - K_hi|| / ||K|| * 100``), ``min_behind``,
        ``num_positive_definite``, ``num_feasible`` (samples), ``eigenvalue_choice``,
        ``scales``, ``singular_values``, ``motion_classes``.

    Raises
    ------
    InputError
        For a number of F other than two, bad F, matches that do not pair with the F, fewer
        than 8 matches per pair, an unknown ``motion`` or ``num_samples`` < 8.

    Notes
    -----
    For the perpendicular case both eigenvalues of ``F^T e^`` are tried (Comment 3); the
    combination whose 6 x 6 system is closest to rank 4 (smallest 5th singular value) is
    used. General motions (no renormalization) are not handled: their Kruppa equations are
    nonlinear and the family is not a line.

    References
    ----------
    Ma, Vidal, Kosecka, Sastry 2001: Theorems 3 and 4, Comment 4, Figure 2. R. Hartley,
    "Chirality", IJCV 26(1), 1998.
    """
    Fs_arr = as_fundamentals(Fs, min_count=2)
    if len(Fs_arr) != 2:
        raise InputError(f"Fs: expected exactly two fundamental matrices, got {len(Fs_arr)}")
    motion = choice(motion, "motion", _MOTIONS)
    num_samples = as_count(num_samples, "num_samples")
    if num_samples < 8:
        raise InputError(f"num_samples: expected at least 8, got {num_samples}")
    if not isinstance(x1, (list, tuple)) or not isinstance(x2, (list, tuple)) or len(
            x1) != 2 or len(x2) != 2:
        raise InputError("x1, x2: expected two (N, 2) arrays each, one per F")
    pairs = [as_point_pair(a, b, 8) for a, b in zip(x1, x2)]
    if not as_flag(precondition, "precondition"):
        T = np.eye(3)
    elif image_size is not None:
        T = image_transform(image_size)
    else:
        T = scale_transform(pixel_scale_from_fundamentals(Fs_arr))
    Fps = [transform_fundamental(F, T) for F in Fs_arr]
    if motion == "auto":
        classes = [classify_motion(F, image_size=image_size).motion for F in Fs_arr]
    else:
        classes = [MotionClass(motion.upper())] * 2
    scores: dict[str, Any] = {"motion_classes": [str(c) for c in classes]}

    def fail(status: Status, msg: str, sv: np.ndarray | None = None) -> Calibration:
        scores["reason"] = msg
        return Calibration(K=None, status=status, method="two-rotations-chirality",
                           diagnostics=Diagnostics(message=msg, configuration=status.value,
                                                   singular_values=sv, scores=scores))

    bad = [i for i, c in enumerate(classes)
           if c not in (MotionClass.PARALLEL, MotionClass.PERPENDICULAR)]
    if bad:
        return fail(Status.DEGENERATE, f"F {bad} classified {classes[bad[0]]}: the linear "
                    "family needs motions with the rotation axis parallel or perpendicular "
                    "to the translation")
    options = []
    for F, c in zip(Fps, classes):
        r = renormalize_fundamental(F, "parallel" if c == MotionClass.PARALLEL
                                    else "perpendicular")
        sc = list(r.scales)
        options.append(sc[:1] if len(sc) == 2 and r.imag[0] != 0 else sc)
    best = None
    for i in range(len(options[0])):
        for j in range(len(options[1])):
            lam = (options[0][i], options[1][j])
            M = np.vstack([kruppa_equations(F, scale=s) for F, s in zip(Fps, lam)])
            _, sv, Vt = np.linalg.svd(M)
            key = sv[4] / sv[0]
            if best is None or key < best[0]:
                best = (key, [i, j], list(lam), sv, Vt[-2:])
    _, choice_, scales, sv, basis = best
    scores.update(eigenvalue_choice=choice_, scales=scales, singular_values=sv.tolist())
    if sv[3] <= INDEPENDENCE_TOL * sv[0]:
        return fail(Status.RANK_DEFICIENT,
                    f"the two renormalized F give fewer than 4 independent constraints "
                    f"(singular values {np.array2string(sv, precision=3)}): the rotation "
                    "axes are not independent", sv)

    def behind(t: float) -> int | None:
        K = _family_member(t, basis, T)
        if K is None:
            return None
        return sum(b for _, b in chirality_counts(K, Fs_arr, pairs))

    ts = np.arange(num_samples) * (np.pi / num_samples)
    counts = [behind(t) for t in ts]
    pd = [c is not None for c in counts]
    scores["num_positive_definite"] = int(sum(pd))
    if not any(pd):
        return fail(Status.NOT_POSITIVE_DEFINITE,
                    "no member of the two-parameter Kruppa family is positive definite", sv)
    lo_count = min(c for c in counts if c is not None)
    feasible = [c == lo_count for c in counts]
    scores.update(min_behind=int(lo_count), num_feasible=int(sum(feasible)))
    if sum(feasible) == sum(pd):
        return fail(Status.DEGENERATE,
                    f"chirality rejects none of the {sum(pd)} positive-definite members of "
                    "the family: no plane N cuts the points (Comment 4), K is not "
                    "determined", sv)
    # longest circular run of feasible samples (t and t + pi are the same conic)
    n = num_samples
    first = next(k for k in range(n) if not feasible[k])
    a, b = _longest_run([feasible[(first + k) % n] for k in range(n)])
    step = np.pi / n
    t_first, t_last = (first + a) * step, (first + b) * step
    # With many points the feasible interval can be narrower than the grid: zoom in around
    # the best run until it spans several samples (the count grows away from it).
    for _ in range(ZOOM_LEVELS):
        if b - a + 1 >= ZOOM_MIN_RUN:
            break
        lo_t, hi_t = t_first - step, t_last + step
        step = (hi_t - lo_t) / ZOOM_SAMPLES
        ts = lo_t + step * np.arange(ZOOM_SAMPLES + 1)
        counts = [behind(t) for t in ts]
        valid = [c for c in counts if c is not None]
        if not valid:
            break
        lo_count = min(lo_count, min(valid))
        a, b = _longest_run([c == lo_count for c in counts])
        t_first, t_last = float(ts[a]), float(ts[b])
    scores.update(min_behind=int(lo_count))

    def edge(inside: float, outside: float) -> float:
        for _ in range(BISECTION_STEPS):
            mid = 0.5 * (inside + outside)
            if behind(mid) == lo_count:
                inside = mid
            else:
                outside = mid
        return inside

    t_lo = edge(t_first, t_first - step)
    t_hi = edge(t_last, t_last + step)
    t_mid = 0.5 * (t_lo + t_hi)
    K, K_lo, K_hi = (_family_member(t, basis, T) for t in (t_mid, t_lo, t_hi))
    if K is None:  # the middle of a feasible arc of a convex PD sector is PD; guard anyway
        return fail(Status.NOT_POSITIVE_DEFINITE, "the middle of the chirality interval is "
                    "not positive definite", sv)
    spread = 100.0 * float(np.linalg.norm(K_lo - K_hi) / np.linalg.norm(K))
    scores.update(interval=[float(t_lo % np.pi), float(t_hi % np.pi)],
                  interval_spread_percent=spread)
    cands = (Candidate(K=K, residual=float(sv[4] / sv[0]), info={"t": float(t_mid % np.pi)}),
             Candidate(K=K_lo, residual=float(sv[4] / sv[0]), info={"t": float(t_lo % np.pi)}),
             Candidate(K=K_hi, residual=float(sv[4] / sv[0]), info={"t": float(t_hi % np.pi)}))
    msg = (f"two rotations: 4 Kruppa constraints leave a one-parameter family; chirality "
           f"keeps {sum(feasible)} of {sum(pd)} positive-definite samples ({lo_count} points "
           f"behind at best); K spread over the interval {spread:.3g} %")
    return Calibration(K=K, status=Status.OK, candidates=cands,
                       method="two-rotations-chirality",
                       diagnostics=Diagnostics(message=msg, configuration="two-rotations",
                                               singular_values=sv,
                                               residual=float(sv[4] / sv[0]), scores=scores))
