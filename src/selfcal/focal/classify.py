"""One F (or a chunk of them) from raw entries to an outcome: condition, solve with the
chosen method, classify the degenerate configurations (Newsam et al. section 4 and 5), and
return the estimates with their scores as one typed record.

Degenerate configurations are rare in a batch and classifying them costs several passes, so
the classification runs on the flagged items only (:func:`_fix`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from ._backend import Backend
from ._svd import Decomposition, plane_pairs, select
from .bougnoux import bougnoux_closed_form
from .conditioning import prepare, rank_residual, singular_values
from .newsam import (
    degeneracy_factors,
    solve_shared_quadratic,
    translation_score,
    two_focal_closed_form,
)
from .outcomes import Outcome
from .sturm import sturm_closed_form
from .thresholds import RESCALE_FACTOR, TRANSLATION_THRESHOLD

__all__ = ["TWO_FOCAL_METHODS", "SHARED_METHODS", "Request", "SharedValues", "TwoFocalValues",
           "evaluate"]

TWO_FOCAL_METHODS = ("newsam", "bougnoux")
SHARED_METHODS = ("newsam", "sturm")

# plain ints: numpy's where() on enum members is slower
OK, ZERO, RANK1, BOTH, TRANSLATION = (int(Outcome.OK), int(Outcome.ZERO), int(Outcome.RANK1),
                                      int(Outcome.BOTH), int(Outcome.TRANSLATION))
CLASS_I, CLASS_II = int(Outcome.CLASS_I), int(Outcome.CLASS_II)
IMAG_1, IMAG_2, IMAG_12 = int(Outcome.IMAG_1), int(Outcome.IMAG_2), int(Outcome.IMAG_12)
S_TRANSLATION, S_DEGENERATE = int(Outcome.S_TRANSLATION), int(Outcome.S_DEGENERATE)
S_IMAGINARY, S_AMBIGUOUS = int(Outcome.S_IMAGINARY), int(Outcome.S_AMBIGUOUS)

#: Squares and fourth powers of RESCALE_FACTOR, the kernels' "far" flag.
_FAR2 = RESCALE_FACTOR ** 2
_FAR4 = RESCALE_FACTOR ** 4


@dataclass(frozen=True)
class Request:
    """What to compute: one shared focal length or two, by which method, at which
    degeneracy threshold."""

    shared_focal: bool
    method: str
    threshold: float


class TwoFocalValues(NamedTuple):
    """Two-focal estimates (pixels) and scores of one F (floats) or a chunk (arrays);
    ``far``: the estimate is more than RESCALE_FACTOR from the scale."""

    code: Any
    f1: Any
    f2: Any
    f1_squared: Any
    f2_squared: Any
    class_i: Any
    class_ii: Any
    factor_28: Any
    factor_29: Any
    det_C: Any
    residual: Any
    far: Any
    scale: Any = None
    singular_values: Any = None


class SharedValues(NamedTuple):
    """Shared-focal estimate (pixels) and scores; the method-specific scores are None for
    the other method."""

    code: Any
    f: Any
    f_squared: Any
    shared_score: Any
    translation: Any
    class_i: Any
    class_ii: Any
    residual: Any
    far: Any
    scale: Any = None
    singular_values: Any = None
    mu: Any = None
    mu_lo: Any = None
    mu_hi: Any = None
    quad_a: Any = None
    quad_b: Any = None
    quad_c: Any = None
    linear: Any = None
    linear_score: Any = None
    quadratic_score: Any = None


def _take(v: Any, idx: Any) -> Any:
    """Items ``idx`` of a chunk quantity (``None``: a single F, everything as is)."""
    if idx is None or not isinstance(v, np.ndarray) or v.ndim == 0:
        return v
    return v[:, idx] if v.ndim == 2 else v[idx]


def _fix(xp: Backend, flag: Any, code: Any, compute: Any) -> Any:
    """``where(flag, compute(items), code)`` evaluating ``compute`` on the flagged items only."""
    if not xp.array:
        return compute(None) if flag else code
    idx = np.flatnonzero(flag)
    if idx.size:
        code[idx] = compute(idx)
    return code


def _special_code(xp: Backend, F9: Any, flat: Any, rank1: Any, deg: Any) -> Any:
    """ZERO / BOTH for ``flat`` items, RANK1, else ``deg``."""
    zero = ~np.any(F9 != 0.0, axis=0) if xp.array else not any(F9)
    w = xp.where
    return w(flat, w(zero, ZERO, BOTH), w(rank1, RANK1, deg))


def _rho(xp: Backend, fsq: Any, valid: Any) -> Any:
    """The estimated focal length in conditioned units, clamped to [1/3, 3] (1 if none).

    A pure translation keeps R = I's pattern at every scale, but a rotation's signature (the
    upper-left block) is scaled away where the focal length is far above the scale, and a
    noisy translation's pattern is swamped where a (meaningless) estimate is extreme; the
    clamp bounds both effects to a factor 3."""
    x = xp.where(valid, fsq, 1.0)
    return xp.sqrt(xp.maximum(xp.where(x < 9.0, x, 9.0), 1.0 / 9.0))


def _pure_translation_at_estimate(xp: Backend, A: tuple, dec: Decomposition) -> Any:
    sol = solve_shared_quadratic(xp, plane_pairs(xp, A, dec))
    return translation_score(xp, A, _rho(xp, xp.div(1.0, 1.0 + sol.mu), sol.valid)
                             ) < TRANSLATION_THRESHOLD


def _pure_translation(xp: Backend, A: tuple, dec: Decomposition, idx: Any) -> Any:
    """R = I's pattern for items ``idx`` (None: a single F), evaluated at the shared-focal
    estimate (the two-focal estimate does not exist near class (i))."""
    sub = tuple(_take(a, idx) for a in A)
    pure = translation_score(xp, sub) < 3.0 * TRANSLATION_THRESHOLD  # cheap prefilter
    if not xp.array:
        return pure and _pure_translation_at_estimate(xp, sub, dec)
    keep = np.flatnonzero(pure)
    if keep.size:
        pure[keep] = _pure_translation_at_estimate(xp, tuple(a[keep] for a in sub),
                                                   select(dec, idx[keep]))
    return pure


def _two_focal(xp: Backend, F9: Any, p1x: Any, p1y: Any, p2x: Any, p2y: Any, s: Any,
               method: str, threshold: float) -> TwoFocalValues:
    A, dec, flat, _ = prepare(xp, F9, p1x, p1y, p2x, p2y, s)
    fac = degeneracy_factors(xp, A, dec)
    if method == "newsam":
        f1sq, f2sq = two_focal_closed_form(xp, A, dec, fac)
    else:
        f1sq, f2sq = bougnoux_closed_form(xp, A, dec)
    w = xp.where
    ok1 = (f1sq > 0.0) & (f1sq < np.inf)
    ok2 = (f2sq > 0.0) & (f2sq < np.inf)
    code = w(ok1, w(ok2, OK, IMAG_2), w(ok2, IMAG_1, IMAG_12))
    deg_i = fac.class_i < threshold
    deg_ii = fac.class_ii < threshold

    def degenerate(idx: Any) -> Any:
        di, dii = _take(deg_i, idx), _take(deg_ii, idx)
        pure = _pure_translation(xp, A, dec, idx)
        return _special_code(xp, _take(F9, idx), _take(flat, idx), _take(dec.rank1, idx), w(
            pure, TRANSLATION, w(di & dii, BOTH, w(di, CLASS_I, w(
                dii, CLASS_II, _take(code, idx))))))

    near_i = fac.class_i < 4.0 * threshold  # a noisy pure translation may sit above it
    code = _fix(xp, near_i | deg_ii | dec.rank1 | flat, code, degenerate)
    ss = s * s
    D28, D29 = abs(fac.D28), abs(fac.D29)
    g = f1sq * f2sq  # (estimate / scale)^4: re-solved where far from 1 (batching.solve)
    return TwoFocalValues(
        code=code, f1=s * xp.sqrt(f1sq), f2=s * xp.sqrt(f2sq), f1_squared=f1sq * ss,
        f2_squared=f2sq * ss, class_i=fac.class_i, class_ii=fac.class_ii, factor_28=D28,
        factor_29=D29, det_C=D28 * D29, residual=rank_residual(xp, dec, fac.T),
        far=(g > _FAR4) | (g < 1.0 / _FAR4),
        singular_values=None if xp.array else singular_values(xp, dec, fac.T))


def _shared(xp: Backend, F9: Any, p1x: Any, p1y: Any, p2x: Any, p2y: Any, s: Any,
            method: str, threshold: float) -> SharedValues:
    A, dec, flat, _ = prepare(xp, F9, p1x, p1y, p2x, p2y, s)
    fac = degeneracy_factors(xp, A, dec)
    pairs = plane_pairs(xp, A, dec)
    w = xp.where
    T = pairs.T
    extra: dict[str, Any]
    if method == "newsam":
        sol = solve_shared_quadratic(xp, pairs)
        big = xp.maximum(xp.maximum(abs(sol.a), abs(sol.b)), abs(sol.c))
        score = xp.div(w(xp.isfinite(sol.mu), sol.derivative, big), T)
        fsq = xp.div(1.0, 1.0 + sol.mu)
        degenerate = xp.logical_not(score >= threshold)
        ambiguous: Any = False
        valid = sol.valid
        residual = sol.residual
        extra = dict(mu=sol.mu, mu_lo=sol.mu_lo, mu_hi=sol.mu_hi, quad_a=xp.div(sol.a, T),
                     quad_b=xp.div(sol.b, T), quad_c=xp.div(sol.c, T), linear=sol.linear)
    else:
        st = sturm_closed_form(xp, pairs, threshold)
        score, fsq, degenerate, ambiguous = st.score, st.fsq, st.degenerate, st.ambiguous
        valid = st.valid
        residual = st.residual
        extra = dict(linear_score=st.linear_score, quadratic_score=st.quadratic_score)
    code = w(valid, OK, S_IMAGINARY)
    translation = translation_score(xp, A, _rho(xp, fsq, valid))
    pure = translation < TRANSLATION_THRESHOLD

    def special(idx: Any) -> Any:
        return _special_code(xp, _take(F9, idx), _take(flat, idx), _take(dec.rank1, idx), w(
            _take(pure, idx), S_TRANSLATION, w(_take(degenerate, idx), S_DEGENERATE,
                                               w(_take(ambiguous, idx), S_AMBIGUOUS,
                                                 _take(code, idx)))))

    code = _fix(xp, degenerate | ambiguous | pure | dec.rank1 | flat, code, special)
    return SharedValues(
        code=code, f=s * xp.sqrt(fsq), f_squared=fsq * s * s, shared_score=score,
        translation=translation, class_i=fac.class_i, class_ii=fac.class_ii,
        residual=residual, far=(fsq > _FAR2) | (fsq < 1.0 / _FAR2),
        singular_values=None if xp.array else singular_values(xp, dec, fac.T), **extra)


def evaluate(xp: Backend, F9: Any, p1x: Any, p1y: Any, p2x: Any, p2y: Any, s: Any,
             request: Request) -> TwoFocalValues | SharedValues:
    """Estimates, scores and outcome codes of unit-scaled F entries ``F9`` (nine values, a
    chunk's rows or floats), principal points ``(p1x, p1y)``, ``(p2x, p2y)`` and scale ``s``
    (pixels), for ``request``. Call inside ``np.errstate(all="ignore")`` for arrays."""
    kernel = _shared if request.shared_focal else _two_focal
    return kernel(xp, F9, p1x, p1y, p2x, p2y, s, request.method, request.threshold)
