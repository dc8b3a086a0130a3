"""``calibrate_kruppa``: full K from n >= 3 fundamental matrices of one moving camera."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ..errors import InputError
from ..geometry import (
    epipoles,
    image_center,
    image_transform,
    implausible_intrinsics,
    intrinsics,
    intrinsics_from_preconditioned,
    pixel_scale_from_fundamentals,
    scale_transform,
    transform_fundamental,
)
from ..geometry.intrinsics import PRIOR_FOCAL_FACTOR
from ..results import Calibration, Candidate, Diagnostics, MotionClass, Status
from ..validation import (
    RANK_TOL,
    as_count,
    as_flag,
    as_fundamentals,
    as_intrinsics,
    as_point_pair,
    as_positive,
    as_probability,
    as_rng,
    choice,
)
from .chirality import select_by_chirality
from .classify import (
    DEGENERATE_TOL,
    PARALLEL_TOL,
    PERPENDICULAR_TOL,
    classify_from_scores,
    motion_scores,
)
from .equations import COINCIDENT_EPIPOLES, renormalize_fundamental
from .linear import LinearSolution, solve_linear
from .nonlinear import solve_nonlinear

__all__ = ["calibrate_kruppa"]

_MOTIONS = ("auto", "parallel", "perpendicular", "general")
_SELECTIONS = ("enumerate", "horizon")

#: Independent constraints on omega^-1 from one F (Table I, as measured by
#: :func:`selfcal.count_kruppa_constraints`; the paper claims 1 for unnormalized
#: perpendicular, see docs/kruppa.md).
NORMALIZED_CONSTRAINTS = {MotionClass.GENERAL: 3, MotionClass.PARALLEL: 2,
                          MotionClass.PERPENDICULAR: 2,
                          MotionClass.PURE_ROTATION_OR_DEGENERATE: 0}
UNNORMALIZED_CONSTRAINTS = {MotionClass.GENERAL: 2, MotionClass.PARALLEL: 2,
                            MotionClass.PERPENDICULAR: 2,
                            MotionClass.PURE_ROTATION_OR_DEGENERATE: 0}

#: Fraction of the matches that must be in front of both cameras for a candidate to pass
#: chirality inside calibrate_kruppa (noise puts the odd point behind the true K; 0.9 was
#: the best of 1.0, 0.95, 0.9, 0.8 on the Ma protocol, perpendicular 20 deg, 2 px).
CHIRALITY_MIN_FRACTION = 0.9
#: Rotation axes count as parallel (an orbit: a critical motion sequence, Sturm 1997; Ma et
#: al. Figure 1) when the second singular value of the stacked unit images of the axes is
#: below this fraction of the first: perpendicular F have the horizon line ``A^-T u``
#: through both epipoles, parallel F the epipole ``A u``. Exact orbits give ~1e-15, orbits
#: with 1 px noise 0.002 - 0.02, the Ma protocol's XY-YZ-ZX 0.95.
COMMON_AXIS_TOL = 0.05


def _common_axis(Fps: list[np.ndarray], classes: list[MotionClass]) -> float | None:
    """``s2 / s1`` of the stacked axis images when every F is of one special class (the
    axis image is only comparable within a class without K); None otherwise."""
    kinds = set(classes)
    if len(Fps) < 2 or len(kinds) != 1 or not kinds <= {MotionClass.PARALLEL,
                                                          MotionClass.PERPENDICULAR}:
        return None
    rows = []
    for F in Fps:
        e1, e2 = epipoles(F)
        v = np.cross(e1, e2) if classes[0] == MotionClass.PERPENDICULAR else e2
        n = np.linalg.norm(v)
        if n < COINCIDENT_EPIPOLES:
            return None
        rows.append(v / n)
    s = np.linalg.svd(np.array(rows), compute_uv=False)
    return float(s[1] / s[0])


def _plausible_first(cands: list[Candidate], image_size: Sequence[float] | None,
                     scores: dict[str, Any]) -> tuple[list[Candidate], str | None]:
    """Candidates whose K is a possible camera (:func:`implausible_intrinsics`) first, in
    their order; the reason the best one is refused when none is."""
    why = [implausible_intrinsics(c.K, image_size) for c in cands]
    scores["implausible"] = why
    good = [c for c, w in zip(cands, why) if w is None]
    bad = [c for c, w in zip(cands, why) if w is not None]
    return good + bad, (why[0] if cands and not good else None)


def _fail(status: Status, message: str, scores: dict[str, Any], method: str,
          candidates: tuple[Candidate, ...] = (), singular_values: np.ndarray | None = None
          ) -> Calibration:
    scores = dict(scores, reason=scores.get("reason", message))
    return Calibration(K=None, status=status, candidates=candidates, method=method,
                       diagnostics=Diagnostics(message=message, configuration=status.value,
                                               singular_values=singular_values,
                                               scores=scores))


def _check_matches(matches: object, n: int) -> list[tuple[np.ndarray, np.ndarray]] | None:
    if matches is None:
        return None
    if not isinstance(matches, (list, tuple)) or len(matches) != n:
        raise InputError(f"matches: expected a sequence of {n} (x1, x2) pairs, one per F, got "
                         f"{type(matches).__name__} of length "
                         f"{len(matches) if hasattr(matches, '__len__') else '?'}")
    out = []
    for i, m in enumerate(matches):
        if not isinstance(m, (list, tuple)) or len(m) != 2:
            raise InputError(f"matches[{i}]: expected a pair (x1, x2) of (N, 2) arrays")
        out.append(as_point_pair(m[0], m[1], 8))
    return out


def calibrate_kruppa(Fs: Sequence[np.ndarray] | np.ndarray, motion: str = "auto", *,
                     image_size: Sequence[float] | None = None, precondition: bool = True,
                     matches: Sequence[tuple[np.ndarray, np.ndarray]] | None = None,
                     K0: np.ndarray | None = None, num_starts: int = 6, max_nfev: int = 2000,
                     rng: np.random.Generator | int | None = 0,
                     eigenvalue_selection: str = "enumerate", max_combinations: int = 4096,
                     rank_tol: float = RANK_TOL, parallel_tol: float = PARALLEL_TOL,
                     perpendicular_tol: float = PERPENDICULAR_TOL,
                     chirality_min_fraction: float = CHIRALITY_MIN_FRACTION) -> Calibration:
    """Full intrinsics ``K`` (focal lengths, skew, principal point) of one camera from the
    fundamental matrices of n >= 3 motions, by Kruppa's equations.

    Use it when the camera is constant and translates; for a purely rotating camera use
    :func:`selfcal.calibrate_rotating` (there is no F).

    Parameters
    ----------
    Fs : sequence of (3, 3) arrays
        Fundamental matrices ``x2^T F x1 = 0`` in pixels, any scale and sign, all of the same
        camera (any image pairs).
    motion : {"auto", "parallel", "perpendicular", "general"}
        ``"parallel"``/``"perpendicular"``: the linear algorithms of section 3.2 (rotation
        axis parallel/perpendicular to the translation in every pair). ``"general"``: the
        classical nonlinear Kruppa equations. ``"auto"``: classify each F
        (:func:`classify_motion`) and choose: all parallel -> parallel; all parallel or
        perpendicular -> the linear algorithm with each F renormalized by its own class;
        any general -> nonlinear. ``diagnostics.scores["reason"]`` says why.
    image_size : (width, height), optional
        Preconditions F (centre to 0, longer side to [-1, 1]) and gives the nonlinear prior
        ``f = 1.2 max(w, h)`` with the principal point at the centre. Without it a scale-only
        normalization is estimated from the Fs (recommended: pass it).
    precondition : bool
        Solve the linear system in the preconditioned frame (default: the image centre at
        the origin, the longer side on [-1, 1] with ``image_size``, else a scale from the
        data). False solves it in the coordinates as given (the papers' pixel frame, for
        reproducing their numbers); ``image_size`` then still bounds a plausible K.
    matches : sequence of (x1, x2), optional
        The matches behind each F; candidates are then ranked by chirality first
        (:func:`select_by_chirality`: those that pass come first), residual second.
    K0 : (3, 3) array, optional
        An extra start for the nonlinear solver.
    num_starts : int
        Random perturbations of the deterministic starts tried by the nonlinear solver.
    max_nfev : int
        Residual evaluations allowed per nonlinear start (``least_squares``' ``max_nfev``).
    rng : Generator, int or None
        Seeds the perturbations (fixed by default, so results are reproducible).
    eigenvalue_selection : {"enumerate", "horizon"}
        Perpendicular case. ``"enumerate"`` (the paper, Comment 3): all ``2^n`` choices of
        the two eigenvalues of ``F^T e^``, positive-definite solutions ranked by residual
        (and chirality). ``"horizon"``: per F, the eigenvalue whose eigenvector is closest
        to the line through both epipoles (exact for a perpendicular motion, see
        :func:`renormalize_fundamental`) ranks first when positive definite; the rest of the
        enumeration follows in the default order and is still reported.
    max_combinations : int
        Above this many combinations a greedy coordinate search on the residual replaces
        the enumeration.
    rank_tol : float
        Relative singular-value tolerance of the rank tests.
    parallel_tol, perpendicular_tol : float
        Classification tolerances (``motion="auto"``), see :func:`classify_motion`.
    chirality_min_fraction : float
        Fraction of the matches that must be in front of both cameras for a candidate to
        pass chirality; passing candidates come first, each group ordered by residual.

    Returns
    -------
    Calibration
        ``K`` (K33 = 1) and ``status``: OK; ``RANK_DEFICIENT`` when the stacked constraints
        cannot determine the 5 unknowns (count in the message and in
        ``scores["constraint_count"]``); ``NOT_POSITIVE_DEFINITE`` when no candidate DIAC is
        positive definite; ``DEGENERATE`` when every F is degenerate (pure translation,
        rotation by pi about the translation, rank < 2), when excluding the degenerate
        ones leaves too few constraints, when every rotation axis is parallel (an orbit, a
        critical motion sequence: ``scores["axis_spread"]`` below :data:`COMMON_AXIS_TOL`),
        or when no solution is a possible camera
        (:func:`selfcal.geometry.implausible_intrinsics`, ``scores["implausible"]``: a focal
        length of a few pixels or an aspect ratio of 10 from unrelated or critical Fs);
        ``NOT_CONVERGED`` when no nonlinear start converged. ``candidates``: every
        positive-definite candidate with its residual, best first (``info``: eigenvalue
        choice, scales, or the nonlinear start).
        ``diagnostics.scores``: ``motion_classes`` and ``classification`` (per F),
        ``excluded``, ``method``, ``reason``, ``constraints_per_F``, ``constraint_count``,
        ``numerical_rank``, ``scale_candidates``, ``imag_parts``, ``horizon_residuals``,
        ``eigenvalue_choice``, ``scales``, ``num_combinations``, ``num_positive_definite``,
        ``combinations_note``, ``preconditioner``; for the nonlinear method ``starts``
        (name, least_squares status, cost, evaluations, converged, and ``singular_K`` when
        the run ended on a singular DIAC, which the scale-free residuals also accept) and
        ``converged``;
        ``chirality`` when matches are given. ``diagnostics.singular_values`` are those of the
        chosen stacked system (linear) or Jacobian (nonlinear).

    Raises
    ------
    InputError
        For fewer than 2 matrices, wrong shapes, NaN/inf, zero matrices, an unknown
        ``motion`` or ``eigenvalue_selection``, bad ``image_size``, or ``matches`` that do not
        pair with the Fs.

    Notes
    -----
    Linear algorithms (section 3.2): each preconditioned ``F' = T^-T F T^-1`` is divided by
    its scale ``lambda`` (Theorem 2), the normalized rows (eq. 9, :func:`kruppa_equations`)
    are stacked, the null vector is the DIAC ``w' = K' K'^T`` up to scale (sign fixed by a
    positive trace), checked positive definite and factored by an upper-triangular
    Cholesky; ``K = T^-1 K'``. Each special F gives 2 constraints (Theorem 3), so 3 F are
    needed; 2 give RANK_DEFICIENT with the count (Figure 1's orbital pair: 4 < 5).

    Nonlinear (eq. 8 with the scale eliminated): per F, the entries of
    ``U^T F w F^T U`` and ``U^T e^ w e^T U`` normalized to unit length must agree; the 5
    parameters of ``K'`` are fitted by Levenberg-Marquardt from the linear parallel-case
    estimate (close for small angles between axis and translation, Figure 10), ``K0``, the
    prior, and ``num_starts`` perturbations; the lowest-cost converged run wins. Each F gives
    2 constraints, so at least 3 are needed.

    Degenerate: a skew-symmetric F (pure translation, or rotation by pi about the
    translation) imposes nothing (Comment 2) and is excluded; pure rotation has no F.

    References
    ----------
    Ma, Vidal, Kosecka, Sastry, "Camera self-calibration: renormalization and degeneracy
    resolution for Kruppa's equations", 2001: Theorems 1-4, section 3.2, Table I.

    Examples
    --------
    >>> import numpy as np
    >>> from selfcal.simulation import ma_protocol
    >>> from selfcal import calibrate_kruppa
    >>> trial = ma_protocol("XX-YY-ZZ", 20.0, rng=0)
    >>> cal = calibrate_kruppa(trial.exact_fundamentals(), image_size=(500, 500))
    >>> str(cal.status), cal.diagnostics["method"]
    ('OK', 'linear-parallel')
    >>> bool(np.allclose(cal.K, trial.K, atol=1e-6))
    True
    """
    Fs_arr = as_fundamentals(Fs, "Fs", min_count=2)
    motion = choice(motion, "motion", _MOTIONS)
    eigenvalue_selection = choice(eigenvalue_selection, "eigenvalue_selection", _SELECTIONS)
    pairs = _check_matches(matches, len(Fs_arr))
    if K0 is not None:
        K0 = as_intrinsics(K0, "K0")
    if (isinstance(num_starts, bool) or not isinstance(num_starts, (int, np.integer))
            or num_starts < 0):
        raise InputError(f"num_starts: expected a whole number >= 0, got {num_starts!r}")
    max_nfev = as_count(max_nfev, "max_nfev")
    chirality_min_fraction = as_probability(chirality_min_fraction, "chirality_min_fraction",
                                            closed=True)
    rank_tol = as_positive(rank_tol, "rank_tol")
    parallel_tol = as_positive(parallel_tol, "parallel_tol")
    perpendicular_tol = as_positive(perpendicular_tol, "perpendicular_tol")
    max_combinations = as_count(max_combinations, "max_combinations")
    g = as_rng(rng)
    n = len(Fs_arr)

    # P: the preconditioning frame (scale-free tests run there); T: the frame of the solve
    if image_size is not None:
        P = image_transform(image_size)
    else:
        P = scale_transform(pixel_scale_from_fundamentals(Fs_arr))
    T = P if as_flag(precondition, "precondition") else np.eye(3)
    Fps = [transform_fundamental(F, T) for F in Fs_arr]

    cls_scores = [motion_scores(F) for F in Fps]
    classified = [classify_from_scores(s, parallel_tol, perpendicular_tol, DEGENERATE_TOL)
                  for s in cls_scores]
    classes = [c for c, _ in classified]
    excluded = [i for i, c in enumerate(classes) if c == MotionClass.PURE_ROTATION_OR_DEGENERATE]
    usable = [i for i in range(n) if i not in excluded]
    scores: dict[str, Any] = {
        "motion_classes": [str(c) for c in classes],
        "classification": [dict(s, reason=why) for s, (_, why) in zip(cls_scores, classified)],
        "excluded": excluded, "preconditioner": T, "requested_motion": motion,
    }
    excl_note = (f"; F {excluded} excluded as degenerate ({classified[excluded[0]][1]})"
                 if excluded else "")
    if not usable:
        return _fail(Status.DEGENERATE,
                     f"all {n} F are degenerate (skew-symmetric or rank < 2): "
                     f"{classified[0][1]}; a purely rotating camera needs calibrate_rotating",
                     scores, "kruppa")

    # -- choose the method --------------------------------------------------------------
    if motion == "auto":
        used = {classes[i] for i in usable}
        if used == {MotionClass.PARALLEL}:
            method, assumed = "parallel", [MotionClass.PARALLEL] * len(usable)
            reason = "every usable F is parallel (its epipoles coincide): Theorem 2's " \
                     "parallel renormalization and the linear algorithm"
        elif used <= {MotionClass.PARALLEL, MotionClass.PERPENDICULAR}:
            method = "perpendicular" if MotionClass.PARALLEL not in used else "mixed"
            assumed = [classes[i] for i in usable]
            reason = ("every usable F is parallel or perpendicular: each is renormalized by "
                      "its own class (perpendicular: eigenvalues of F^T e^) and the linear "
                      "algorithm is used")
        else:
            method, assumed = "general", [MotionClass.GENERAL] * len(usable)
            gen = [i for i in usable if classes[i] == MotionClass.GENERAL]
            reason = (f"F {gen} show a general motion (neither test passes): no "
                      "renormalization exists, the nonlinear Kruppa equations are solved")
    else:
        method = motion
        assumed = [{"parallel": MotionClass.PARALLEL, "perpendicular": MotionClass.PERPENDICULAR,
                    "general": MotionClass.GENERAL}[motion]] * len(usable)
        reason = f"motion={motion!r} requested by the caller"
    scores["reason"] = reason + excl_note
    linear = method != "general"
    table = NORMALIZED_CONSTRAINTS if linear else UNNORMALIZED_CONSTRAINTS
    per_f = [0] * n
    for i, c in zip(usable, assumed):
        per_f[i] = table[c]
    count = sum(per_f)
    scores.update(method=("linear-" + method) if linear else "nonlinear",
                  constraints_per_F=per_f, constraint_count=count,
                  constraint_equations="normalized (eq. 9)" if linear
                  else "unnormalized (eq. 8, scale eliminated)")
    name = "kruppa-" + scores["method"]
    if count < 5:
        # DEGENERATE when the excluded F are the reason for the shortfall
        status = (Status.DEGENERATE if excluded and count + 2 * len(excluded) >= 5
                  else Status.RANK_DEFICIENT)
        return _fail(status,
                     f"{len(usable)} usable F give at most {count} independent "
                     f"{scores['constraint_equations']} constraints on omega^-1 < 5 unknowns "
                     f"(per F {per_f}, Table I){excl_note}; add motions", scores, name)

    Fu = [Fps[i] for i in usable]
    if linear:
        return _linear(Fu, usable, assumed, T, P, scores, name, pairs, Fs_arr,
                       eigenvalue_selection, max_combinations, rank_tol,
                       chirality_min_fraction, excl_note, image_size)
    return _nonlinear(Fu, usable, T, scores, name, pairs, Fs_arr, image_size, K0, num_starts,
                      g, rank_tol, chirality_min_fraction, excl_note,
                      int(max_nfev))


_Pairs = list[tuple[np.ndarray, np.ndarray]] | None


def _rank_with_chirality(cands: list[Candidate], pairs: _Pairs, Fs_arr: np.ndarray,
                         usable: list[int], min_fraction: float, scores: dict[str, Any]
                         ) -> list[Candidate]:
    if pairs is None or not cands:
        return cands
    sel = select_by_chirality(cands, [pairs[i][0] for i in usable],
                              [pairs[i][1] for i in usable], [Fs_arr[i] for i in usable],
                              min_fraction=min_fraction)
    scores["chirality"] = {"message": sel.diagnostics.message,
                           "num_behind": [c.info["num_behind"] for c in sel.candidates],
                           "passes": [c.info["passes"] for c in sel.candidates]}
    return list(sel.candidates)


def _linear(Fu: list[np.ndarray], usable: list[int], assumed: list[MotionClass],
            T: np.ndarray, P: np.ndarray, scores: dict[str, Any], name: str, pairs: _Pairs,
            Fs_arr: np.ndarray, selection: str, max_combinations: int, rank_tol: float,
            min_fraction: float, excl_note: str, image_size: Sequence[float] | None
            ) -> Calibration:
    # the axis images are compared in the preconditioned frame, whatever frame solves
    spread = _common_axis([transform_fundamental(Fs_arr[i], P) for i in usable], assumed)
    scores["axis_spread"] = spread
    if spread is not None and spread < COMMON_AXIS_TOL:
        return _fail(Status.DEGENERATE,
                     f"every rotation axis is parallel to one direction (spread {spread:.2g} "
                     f"< {COMMON_AXIS_TOL:g} of the {str(assumed[0]).lower()} axis images): an "
                     "orbit about one axis is a critical motion sequence, K is not "
                     f"determined (Sturm 1997; Ma et al. Figure 1){excl_note}", scores, name)
    scales, imags, horizon = [], [], []
    for F, c in zip(Fu, assumed):
        kind = "perpendicular" if c == MotionClass.PERPENDICULAR else "parallel"
        r = renormalize_fundamental(F, kind)
        sc, im, hz = list(r.scales), list(r.imag), list(r.horizon_residuals)
        if len(sc) == 2 and im[0] != 0:  # complex pair: one modulus, one candidate
            sc, im, hz = sc[:1], [abs(im[0])], hz[:1]
        scales.append(sc)
        imags.append(im)
        horizon.append(hz)
    if any(not sc for sc in scales):
        empty = [usable[i] for i, sc in enumerate(scales) if not sc]
        scores.update(scale_candidates=scales)
        return _fail(Status.DEGENERATE,
                     f"F {empty}: F^T e^ has no non-zero eigenvalue, so no scale lambda "
                     f"exists (Theorem 2): not the F of a perpendicular motion{excl_note}",
                     scores, name)
    horizon_choice = [int(np.nanargmin(h)) if len(h) > 1 and np.all(np.isfinite(h)) else 0
                      for h in horizon]
    sols, note = solve_linear(Fu, scales, max_combinations)
    scores.update(scale_candidates=scales, imag_parts=imags, horizon_residuals=horizon,
                  horizon_choice=horizon_choice, num_combinations=len(sols),
                  combinations_note=note, eigenvalue_selection=selection)
    pd = [s for s in sols if s.positive_definite]
    scores["num_positive_definite"] = len(pd)
    # Rank first: the exact eigenvalue combination of a critical motion set has a null space
    # of dimension > 1 whose SVD vector is an arbitrary (often indefinite) member.
    exact = min(sols, key=lambda s: s.residual)
    sv_exact = exact.singular_values
    rank_exact = int(np.sum(sv_exact > rank_tol * sv_exact[0]))
    if rank_exact < 5:
        scores.update(eigenvalue_choice=list(exact.choice), scales=list(exact.scales),
                      numerical_rank=rank_exact)
        return _fail(Status.RANK_DEFICIENT,
                     f"the stacked normalized Kruppa system has numerical rank {rank_exact} "
                     f"< 5 (singular values {np.array2string(sv_exact, precision=3)}, "
                     f"tolerance {rank_tol:g}): omega^-1 is not determined (a critical motion "
                     f"set, e.g. orbits about one common centre){excl_note}", scores, name,
                     singular_values=sv_exact)
    scores["non_positive_definite_residuals"] = sorted(
        s.residual for s in sols if not s.positive_definite)

    def to_candidate(s: LinearSolution) -> Candidate | None:
        K = intrinsics_from_preconditioned(s.w, T)  # None when K overflows float64
        if K is None:
            return None
        return Candidate(K=K, residual=s.residual,
                         info={"eigenvalue_choice": list(s.choice), "scales": list(s.scales),
                               "smallest_singular_values": s.singular_values[-2:].tolist(),
                               "horizon": list(s.choice) == horizon_choice})

    pd.sort(key=lambda s: s.residual)
    built = [c for c in (to_candidate(s) for s in pd) if c is not None]
    cands = _rank_with_chirality(built, pairs, Fs_arr, usable, min_fraction, scores)
    if selection == "horizon":
        hz = [c for c in cands if c.info["horizon"]]
        cands = hz + [c for c in cands if not c.info["horizon"]]
    cands, implausible = _plausible_first(cands, image_size, scores)
    if implausible is not None:
        return _fail(Status.DEGENERATE,
                     f"every positive definite solution is physically implausible (best: "
                     f"{implausible}): the Fs do not describe one camera in a "
                     f"non-critical motion{excl_note}", scores, name, tuple(cands))
    if not cands:
        best = min(sols, key=lambda s: s.residual)
        return _fail(Status.NOT_POSITIVE_DEFINITE,
                     f"none of the {len(sols)} eigenvalue combinations gives a positive "
                     f"definite omega^-1 (smallest residual {best.residual:.3g}, "
                     f"eigenvalues {np.linalg.eigvalsh(best.w).round(6).tolist()})"
                     f"{excl_note}", scores, name, singular_values=best.singular_values)
    chosen = next(s for s in pd if list(s.choice) == cands[0].info["eigenvalue_choice"])
    sv = chosen.singular_values
    rank = int(np.sum(sv > rank_tol * sv[0]))
    scores.update(eigenvalue_choice=list(chosen.choice), scales=list(chosen.scales),
                  numerical_rank=rank)
    if rank < 5:
        return _fail(Status.RANK_DEFICIENT,
                     f"the stacked normalized Kruppa system has numerical rank {rank} < 5 "
                     f"(singular values {np.array2string(sv, precision=3)}, tolerance "
                     f"{rank_tol:g}): omega^-1 is not determined{excl_note}",
                     scores, name, tuple(cands), sv)
    why = scores["reason"]
    msg = (f"{scores['method']}: {len(Fu)} F, {scores['constraint_count']} constraints; "
           f"{len(pd)} of {len(sols)} eigenvalue combinations positive definite; best "
           f"residual {cands[0].residual:.3g}. Chosen because {why}")
    return Calibration(K=cands[0].K, status=Status.OK, candidates=tuple(cands), method=name,
                       diagnostics=Diagnostics(message=msg, configuration=scores["method"],
                                               singular_values=sv,
                                               condition_number=float(sv[0] / sv[-2]),
                                               residual=cands[0].residual, scores=scores))


def _nonlinear(Fu: list[np.ndarray], usable: list[int], T: np.ndarray,
               scores: dict[str, Any], name: str, pairs: _Pairs, Fs_arr: np.ndarray,
               image_size: Sequence[float] | None, K0: np.ndarray | None, num_starts: int,
               g: np.random.Generator, rank_tol: float, min_fraction: float, excl_note: str,
               max_nfev: int) -> Calibration:
    starts: list[tuple[str, np.ndarray]] = []
    # 1. the linear parallel-case estimate (Figure 10: close for moderate axis angles)
    par = [list(renormalize_fundamental(F, "parallel").scales) for F in Fu]
    lin = solve_linear(Fu, par)[0] if all(par) else []
    if lin and lin[0].positive_definite:
        Kp = intrinsics_from_preconditioned(lin[0].w, np.eye(3))
        if Kp is not None:
            starts.append(("linear-parallel", Kp))
    if K0 is not None:
        Kp = T @ K0
        starts.append(("K0", Kp / Kp[2, 2]))
    if image_size is not None:
        w, h = image_size
        Kprior = T @ intrinsics(PRIOR_FOCAL_FACTOR * max(w, h), image_center(image_size))
    else:
        Kprior = np.eye(3)  # preconditioned units: f ~ the estimated pixel scale
    starts.append(("prior", Kprior / Kprior[2, 2]))
    base = [K for _, K in starts]
    for k in range(int(num_starts)):
        Kb = base[k % len(base)]
        f = 0.5 * (Kb[0, 0] + Kb[1, 1])
        p = Kb.copy()
        p[0, 0] *= np.exp(g.normal(0.0, 0.3))
        p[1, 1] = p[0, 0] * np.exp(g.normal(0.0, 0.05))
        p[0, 1] = 0.0
        p[:2, 2] += g.normal(0.0, 0.1 * f, size=2)
        starts.append((f"perturbed-{k}", p))
    runs = solve_nonlinear(Fu, starts, max_nfev=max_nfev)
    scores["starts"] = [{"start": r.start, "status": r.status, "cost": r.cost,
                         "evaluations": r.nfev, "converged": r.converged,
                         "singular_K": r.status > 0 and not r.converged} for r in runs]
    ok = sorted((r for r in runs if r.converged), key=lambda r: r.cost)
    scores["converged"] = bool(ok)
    cands: list[Candidate] = []
    for r in ok:
        K = np.linalg.solve(T, r.K)
        K = K / K[2, 2]
        if not np.all(np.isfinite(K)):
            continue
        if any(np.linalg.norm(K - c.K) <= 1e-6 * np.linalg.norm(K) for c in cands):
            continue
        cands.append(Candidate(K=K, residual=r.cost, info={"start": r.start,
                                                           "status": r.status}))
    if not cands:
        return _fail(Status.NOT_CONVERGED,
                     f"none of the {len(runs)} nonlinear starts converged "
                     f"(statuses {[r.status for r in runs]}){excl_note}", scores, name)
    cands = _rank_with_chirality(cands, pairs, Fs_arr, usable, min_fraction, scores)
    cands, implausible = _plausible_first(cands, image_size, scores)
    if implausible is not None:
        return _fail(Status.DEGENERATE,
                     f"every converged solution is physically implausible (best: "
                     f"{implausible}): the Fs do not describe one camera in a "
                     f"non-critical motion{excl_note}", scores, name, tuple(cands))
    best_run = next(r for r in ok if r.start == cands[0].info["start"])
    sv = best_run.jacobian_singular_values
    rank = int(np.sum(sv > rank_tol**0.5 * sv[0])) if sv.size else 0
    scores["numerical_rank"] = rank
    if rank < 5:
        return _fail(Status.RANK_DEFICIENT,
                     f"the Jacobian of the unnormalized Kruppa residuals has rank {rank} < 5 "
                     f"at the solution: K is not determined{excl_note}", scores, name,
                     tuple(cands), sv)
    msg = (f"nonlinear Kruppa: {len(Fu)} F, {scores['constraint_count']} constraints; "
           f"{len(ok)} of {len(runs)} starts converged, best from {cands[0].info['start']!r} "
           f"(rms residual {cands[0].residual:.3g}). Chosen because {scores['reason']}")
    return Calibration(K=cands[0].K, status=Status.OK, candidates=tuple(cands), method=name,
                       diagnostics=Diagnostics(message=msg, configuration="nonlinear",
                                               singular_values=sv,
                                               condition_number=float(sv[0] / sv[-1])
                                               if sv[-1] > 0 else float("inf"),
                                               residual=cands[0].residual, scores=scores))
