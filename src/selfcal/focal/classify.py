"""One F (or a chunk of them) from raw entries to an outcome: condition, solve with the
chosen method, classify the degenerate configurations (Newsam et al. section 4 and 5), and
return the estimates with their scores as one typed record.

Degenerate configurations are rare in a batch and classifying them costs several passes, so
the classification runs on the flagged items only (:func:`_fix`).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from ._backend import Backend
from ._svd import Decomposition, exact_u3, plane_pairs, select
from .bougnoux import bougnoux_closed_form
from .conditioning import Conditioned, rank_residual, singular_values
from .newsam import (
    Factors,
    degeneracy_factors,
    factors_of_pairs,
    solve_shared_quadratic,
    translation_score,
    translation_scores,
    two_focal_closed_form,
)
from .outcomes import Outcome
from .sturm import sturm_closed_form
from .thresholds import (
    RESCALE_FACTOR,
    SKEW_GUARD,
    SKEW_THRESHOLD,
    TRANSLATION_BLOCK_THRESHOLD,
    TRANSLATION_THRESHOLD,
)

__all__ = ["NEWSAM_SCORES", "PENDING", "SHARED_METHODS", "STURM_SCORES", "TWO_FOCAL_METHODS",
           "Request", "SharedValues", "TwoFocalValues", "evaluate", "pure_translation",
           "shared_code", "shared_newsam_core", "shared_sturm_core", "special_code",
           "two_focal_code", "two_focal_core"]

TWO_FOCAL_METHODS = ("newsam", "bougnoux")
SHARED_METHODS = ("newsam", "sturm")

# plain ints: numpy's where() on enum members is slower
OK, ZERO, RANK1, BOTH, TRANSLATION = (int(Outcome.OK), int(Outcome.ZERO), int(Outcome.RANK1),
                                      int(Outcome.BOTH), int(Outcome.TRANSLATION))
CLASS_I, CLASS_II = int(Outcome.CLASS_I), int(Outcome.CLASS_II)
IMAG_1, IMAG_2, IMAG_12 = int(Outcome.IMAG_1), int(Outcome.IMAG_2), int(Outcome.IMAG_12)
S_TRANSLATION, S_DEGENERATE = int(Outcome.S_TRANSLATION), int(Outcome.S_DEGENERATE)
S_IMAGINARY, S_AMBIGUOUS = int(Outcome.S_IMAGINARY), int(Outcome.S_AMBIGUOUS)

#: The code of an item whose classification :func:`evaluate` deferred.
PENDING = -1

#: Squares and fourth powers of RESCALE_FACTOR, the kernels' "far" flag.
_FAR2 = RESCALE_FACTOR ** 2
_FAR4 = RESCALE_FACTOR ** 4


class Request(NamedTuple):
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


def _is_zero(xp: Backend, F9: Any) -> Any:
    return ~np.any(F9 != 0.0, axis=0) if xp.array else not any(F9)


def special_code(xp: Backend, zero: Any, flat: Any, rank1: Any, deg: Any) -> Any:
    """ZERO (``zero``: F = 0) / BOTH for ``flat`` items, RANK1, else ``deg``."""
    w = xp.where
    return w(flat, w(zero, ZERO, BOTH), w(rank1, RANK1, deg))


def two_focal_code(xp: Backend, pure: Any, class_i: Any, class_ii: Any, code: Any,
                   threshold: float) -> Any:
    """The outcome of a two-focal item that may be degenerate (before
    :func:`special_code`): TRANSLATION where ``pure``, the degenerate classes by their
    scores, else ``code``."""
    w = xp.where
    di = class_i < threshold
    dii = class_ii < threshold
    return w(pure, TRANSLATION, w(di & dii, BOTH, w(di, CLASS_I, w(dii, CLASS_II, code))))


def shared_code(xp: Backend, pure: Any, degenerate: Any, ambiguous: Any, code: Any) -> Any:
    """The outcome of a shared-focal item (before :func:`special_code`)."""
    w = xp.where
    return w(pure, S_TRANSLATION, w(degenerate, S_DEGENERATE, w(ambiguous, S_AMBIGUOUS, code)))


def rho(xp: Backend, f: Any, valid: Any) -> Any:
    """The estimated focal length ``f`` in conditioned units (the square root of its
    ``f^2``), clamped to [1/3, 3] (1 if none). This is ``f^2`` clamped to [1/9, 9] and then
    its square root, bit for bit (``sqrt(1/9)`` rounds to ``1/3``), so the caller's one
    square root serves both for the focal length and for this.

    A pure translation keeps R = I's pattern at every scale, but a rotation's signature (the
    upper-left block) is scaled away where the focal length is far above the scale, and a
    noisy translation's pattern is swamped where a (meaningless) estimate is extreme; the
    clamp bounds both effects to a factor 3."""
    # no estimate is rare: set item by item (into a copy: f is the caller's)
    x = xp.scatter(xp.copy(f), xp.find(xp.logical_not(valid)), 1.0)
    return xp.maximum(xp.where(x < 3.0, x, 3.0), 1.0 / 3.0)


def _pure_translation_at_estimate(xp: Backend, A: tuple, dec: Decomposition) -> Any:
    sol = solve_shared_quadratic(xp, plane_pairs(xp, A, dec))
    return translation_score(xp, A, rho(xp, xp.sqrt(xp.div(1.0, 1.0 + sol.mu)), sol.valid)
                             ) < TRANSLATION_THRESHOLD


def pure_translation(xp: Backend, A: tuple, dec: Decomposition) -> bool:
    """R = I's pattern of one F (floats), evaluated at the shared-focal estimate (the
    two-focal estimate does not exist near class (i))."""
    return (translation_score(xp, A) < 3.0 * TRANSLATION_THRESHOLD  # cheap prefilter
            and _pure_translation_at_estimate(xp, A, dec))


def _pure_translation(xp: Backend, A: tuple, dec: Decomposition, idx: Any) -> Any:
    """:func:`pure_translation` for items ``idx`` of a chunk (None: a single F)."""
    if not xp.array:
        return pure_translation(xp, A, dec)
    sub = tuple(_take(a, idx) for a in A)
    pure = translation_score(xp, sub) < 3.0 * TRANSLATION_THRESHOLD  # cheap prefilter
    keep = np.flatnonzero(pure)
    if keep.size:
        pure[keep] = _pure_translation_at_estimate(xp, tuple(a[keep] for a in sub),
                                                   select(dec, idx[keep]))
    return pure


def two_focal_core(xp: Backend, A: tuple, dec: Decomposition, flat: Any, s: Any,
                   newsam: bool, threshold: float) -> tuple[Any, tuple]:
    """The arithmetic of the two-focal methods on a conditioned F: ``(fix, values)`` with
    ``values`` the first twelve fields of :class:`TwoFocalValues` (code OK or IMAG_*) and
    ``fix`` where a degenerate configuration may apply (classified by :func:`_two_focal`)."""
    fac = degeneracy_factors(xp, A, dec)
    if newsam:
        f1sq, f2sq = two_focal_closed_form(xp, A, dec, fac)
    else:
        f1sq, f2sq = bougnoux_closed_form(xp, A, dec)
    w = xp.where
    ok1 = (f1sq > 0.0) & (f1sq < np.inf)
    ok2 = (f2sq > 0.0) & (f2sq < np.inf)
    code = w(ok1, w(ok2, OK, IMAG_2), w(ok2, IMAG_1, IMAG_12))
    # class (i) up to 4x the threshold: a noisy pure translation may sit above it
    fix = (fac.class_i < 4.0 * threshold) | (fac.class_ii < threshold) | dec.rank1 | flat
    ss = s * s
    D28, D29 = abs(fac.D28), abs(fac.D29)
    g = f1sq * f2sq  # (estimate / scale)^4: re-solved where far from 1 (batching.solve)
    return fix, (code, s * xp.sqrt(f1sq), s * xp.sqrt(f2sq), f1sq * ss, f2sq * ss,
                 fac.class_i, fac.class_ii, D28, D29, D28 * D29,
                 rank_residual(xp, dec, fac.T), (g > _FAR4) | (g < 1.0 / _FAR4))


def shared_tail(xp: Backend, A: tuple, dec: Decomposition, flat: Any, fac: Factors, s: Any,
                 fsq: Any, valid: Any, score: Any, degenerate: Any, ambiguous: Any,
                 residual: Any) -> tuple[Any, Any, tuple]:
    """What both shared-focal methods share: ``(fix, pure, values)``, ``values`` the first
    nine fields of :class:`SharedValues`."""
    # one camera: the whole symmetric part, first order in the rotation for any motion; R = I
    # seen by two different cameras keeps an exactly skew upper-left block
    f = xp.sqrt(fsq)
    r = rho(xp, f, valid)
    translation, block2 = translation_scores(xp, A, r)  # the block score squared
    pure = ((translation < SKEW_THRESHOLD) | (block2 < TRANSLATION_BLOCK_THRESHOLD ** 2)
            | ((block2 < TRANSLATION_THRESHOLD ** 2) & (translation < SKEW_GUARD)))
    fix = degenerate | ambiguous | pure | dec.rank1 | flat
    return fix, pure, (xp.where(valid, OK, S_IMAGINARY), s * f, fsq * s * s, score,
                       translation, fac.class_i, fac.class_ii, residual,
                       (fsq > _FAR2) | (fsq < 1.0 / _FAR2))


def shared_newsam_core(xp: Backend, A: tuple, dec: Decomposition, flat: Any, s: Any,
                       threshold: float) -> tuple:
    """The arithmetic of (39): ``(fix, pure, degenerate, ambiguous, values, extra)``,
    ``extra`` the scores of :data:`NEWSAM_SCORES`."""
    pairs = plane_pairs(xp, A, dec)
    fac = factors_of_pairs(xp, A, dec, pairs.nf3, pairs.F33, pairs.T)
    inv_T = xp.div(1.0, pairs.T)  # one division for the four scores over s1^2 + s2^2
    sol = solve_shared_quadratic(xp, pairs)
    # no root (rare): the largest coefficient instead of |p'(mu)|
    t = xp.take
    idx = xp.find(xp.logical_not(xp.isfinite(sol.mu)))
    big = xp.maximum(xp.maximum(abs(t(sol.a, idx)), abs(t(sol.b, idx))), abs(t(sol.c, idx)))
    score = xp.scatter(sol.derivative * inv_T, idx, big * t(inv_T, idx))
    degenerate = xp.logical_not(score >= threshold)
    ambiguous = degenerate & False  # (39) picks one root: never ambiguous
    fix, pure, values = shared_tail(xp, A, dec, flat, fac, s, xp.div(1.0, 1.0 + sol.mu),
                                     sol.valid, score, degenerate, ambiguous, sol.residual)
    return fix, pure, degenerate, ambiguous, values, (
        sol.mu, sol.mu_lo, sol.mu_hi, sol.a * inv_T, sol.b * inv_T, sol.c * inv_T, sol.linear)


def shared_sturm_core(xp: Backend, A: tuple, dec: Decomposition, flat: Any, s: Any,
                      threshold: float) -> tuple:
    """As :func:`shared_newsam_core` for Sturm's equations (``extra``:
    :data:`STURM_SCORES`)."""
    pairs = plane_pairs(xp, A, dec)
    fac = factors_of_pairs(xp, A, dec, pairs.nf3, pairs.F33, pairs.T)
    st = sturm_closed_form(xp, pairs, threshold)
    fix, pure, values = shared_tail(xp, A, dec, flat, fac, s, st.fsq, st.valid, st.score,
                                     st.degenerate, st.ambiguous, st.residual)
    return fix, pure, st.degenerate, st.ambiguous, values, (st.linear_score,
                                                            st.quadratic_score)


#: The method-specific scores of the shared-focal cores, in order.
NEWSAM_SCORES = ("mu", "mu_lo", "mu_hi", "quad_a", "quad_b", "quad_c", "linear")
STURM_SCORES = ("linear_score", "quadratic_score")


def _two_focal(xp: Backend, c: Conditioned, F9: Any, s: Any, request: Request, defer: bool
               ) -> TwoFocalValues:
    A, flat = c.A, c.flat
    dec = exact_u3(xp, A, c.dec, flat)
    threshold = request.threshold
    fix, values = two_focal_core(xp, A, dec, flat, s, request.method == "newsam", threshold)
    class_i, class_ii = values[5], values[6]

    def degenerate(idx: Any) -> Any:
        code = two_focal_code(xp, _pure_translation(xp, A, dec, idx), _take(class_i, idx),
                              _take(class_ii, idx), _take(values[0], idx), threshold)
        return special_code(xp, _is_zero(xp, _take(F9, idx)), _take(flat, idx),
                            _take(dec.rank1, idx), code)

    if defer and xp.array:
        code = np.where(fix, PENDING, values[0])
    else:
        code = _fix(xp, fix, values[0], degenerate)
    return TwoFocalValues(code, *values[1:], scale=s, singular_values=None if xp.array else
                          singular_values(xp, dec, dec.trS - dec.lam3))


def _shared(xp: Backend, c: Conditioned, F9: Any, s: Any, request: Request) -> SharedValues:
    A, flat = c.A, c.flat
    dec = exact_u3(xp, A, c.dec, flat)
    newsam = request.method == "newsam"
    core = shared_newsam_core if newsam else shared_sturm_core
    fix, pure, degenerate, ambiguous, values, extra = core(xp, A, dec, flat, s,
                                                           request.threshold)

    def special(idx: Any) -> Any:
        code = shared_code(xp, _take(pure, idx), _take(degenerate, idx), _take(ambiguous, idx),
                           _take(values[0], idx))
        return special_code(xp, _is_zero(xp, _take(F9, idx)), _take(flat, idx),
                            _take(dec.rank1, idx), code)

    code = _fix(xp, fix, values[0], special)
    return SharedValues(code, *values[1:], scale=s, singular_values=None if xp.array else
                        singular_values(xp, dec, dec.trS - dec.lam3),
                        **dict(zip(NEWSAM_SCORES if newsam else STURM_SCORES, extra)))


def evaluate(xp: Backend, c: Conditioned, F9: Any, s: Any, request: Request, *,
             defer: bool = False) -> TwoFocalValues | SharedValues:
    """Estimates, scores and outcome codes for ``request`` of the conditioned F ``c``
    (:func:`selfcal.focal.conditioning.prepare` of the unit-scaled entries ``F9``, a chunk's
    rows or floats, at the scale ``s`` in pixels). Call inside ``np.errstate(all="ignore")``
    for arrays.

    ``defer`` (arrays, two focal lengths): the possibly degenerate items get the code
    :data:`PENDING` instead of their classification, which costs ~200 small numpy calls
    whatever their number; the caller classifies them all at once (evaluate them again)."""
    if request.shared_focal:
        return _shared(xp, c, F9, s, request)
    return _two_focal(xp, c, F9, s, request, defer)
