"""Focal lengths from one fundamental matrix: the two public entry points.

One path serves every method: validate, move the principal points to the origin, divide
pixels by a conditioning scale so that the focal lengths are of order 1, scale F so that
``||f3|| = 1`` (Newsam et al.'s conditioning), take the closed-form SVD pieces
(:mod:`selfcal.focal._svd`), run the method, classify the outcome and build a
:class:`~selfcal.results.FocalResult`. A batch ``(N, 3, 3)`` is processed elementwise in
chunks of :data:`CHUNK` matrices (numpy, no Python loop over N); a single F runs the same
kernels on Python floats, which is ~10x faster than a numpy batch of one.
"""

from __future__ import annotations

import math
from types import SimpleNamespace
from typing import Any

import numpy as np

from ..errors import InputError
from ..results import Diagnostics, FocalResult, Status
from ..validation import (
    NOT_RANK_TWO,
    as_float_array,
    as_matrix,
    choice,
    rank_two_violation,
    require_finite,
)
from . import _svd
from ._backend import NUMPY, SCALAR
from .bougnoux import bougnoux_closed_form
from .newsam import (
    degeneracy_factors,
    newsam_linear_system,
    solve_shared_quadratic,
    translation_score,
    two_focal_closed_form,
)
from .sturm import sturm_closed_form

__all__ = [
    "CHUNK",
    "DEGENERACY_THRESHOLD",
    "LINEAR_TOL",
    "SHARED_METHODS",
    "SHARED_THRESHOLD",
    "TRANSLATION_THRESHOLD",
    "TWO_FOCAL_METHODS",
    "focal_lengths_bougnoux",
    "focal_lengths_from_fundamental",
    "focal_lengths_newsam",
    "shared_focal_from_fundamental",
    "shared_focal_newsam",
    "shared_focal_sturm",
]

#: Matrices per elementwise pass: the working set stays in the L2 cache.
CHUNK = 8192

#: Two focal lengths: DEGENERATE when the class-(i) or class-(ii) score is below this.
#: Chosen from ``benchmarks/focal_two_view.py``'s degeneracy sweep: below it, at 1 px noise,
#: the median focal error exceeds 100 % and most estimates are imaginary, i.e. the estimate
#: carries no information; above it the focal lengths of an exact F are recovered exactly
#: and the error at 1 px falls roughly as 1.4 % / score (docs/focal.md).
DEGENERACY_THRESHOLD = 0.005

#: Shared focal length: DEGENERATE when the equation (39) (nearly) vanishes: ``|p'(mu)|``
#: at the chosen root over ``s1^2 + s2^2`` (for complex roots, the largest coefficient) is
#: below this. A noise-free verging head with 0.5 deg of asymmetry scores ~1e-3 and is solved
#: exactly; at 1 px noise scores below ~0.015 are noise-dominated (benchmark), so read
#: ``shared_score`` before trusting an estimate near it.
SHARED_THRESHOLD = 1e-3

#: F has the pattern of a pure translation ``K2^-T [t]x K1^-1`` (R = I) when its translation
#: score (:func:`selfcal.focal.newsam.translation_score`) is below this: a rotation below
#: ~1 deg. The shared-focal methods report it DEGENERATE; with noise their equations do not
#: vanish there, but they determine nothing.
TRANSLATION_THRESHOLD = 0.02

#: (39) is solved as the linear equation when ``|a| <= LINEAR_TOL (|b| + |c|)``.
LINEAR_TOL = 1e-10

TWO_FOCAL_METHODS = ("newsam", "bougnoux")
SHARED_METHODS = ("newsam", "sturm")

# ---------------------------------------------------------------------------------------------
# outcome codes: one table each for the status, the configuration and the message
OK, ZERO, RANK1, BOTH, TRANSLATION, CLASS_I, CLASS_II, IMAG_1, IMAG_2, IMAG_12 = range(10)
S_TRANSLATION, S_DEGENERATE, S_IMAGINARY, S_AMBIGUOUS = range(10, 14)

_OUTCOMES: dict[int, tuple[Status, str | None, str]] = {
    OK: (Status.OK, None, "ok"),
    ZERO: (Status.DEGENERATE, "pure rotation",
           "F is zero: no translation (pure rotation), F determines no focal length; "
           "use the rotation method"),
    RANK1: (Status.DEGENERATE, "rank-deficient F", "F has rank 1: not a fundamental matrix"),
    BOTH: (Status.DEGENERATE, "baseline along an optical axis",
           "degenerate classes (i) and (ii) together: the baseline is (nearly) along an "
           "optical axis, the focal lengths are not determined"),
    TRANSLATION: (Status.DEGENERATE, "pure translation",
                  "class (i) degenerate configuration, pure translation (R = I): parallel "
                  "optical axes, coplanar with the baseline; the focal lengths are not "
                  "determined"),
    CLASS_I: (Status.DEGENERATE, "coplanar optical axes",
              "class (i) degenerate configuration: the optical axes are (nearly) coplanar "
              "with the baseline (factor (28), F33 after the shift, ~ 0); two focal lengths "
              "are not determined, a shared one may be (shared_focal_from_fundamental)"),
    CLASS_II: (Status.DEGENERATE, "class (ii)",
               "class (ii) degenerate configuration: one optical axis, the baseline and the "
               "normal to the baseline and the other axis are (nearly) coplanar (factor (29) "
               "~ 0); the focal lengths are not determined"),
    IMAG_1: (Status.IMAGINARY_FOCAL, None,
             "f1^2 <= 0 (or not finite): no real focal length for the camera of x1 (noise or "
             "a wrong model, e.g. a wrong principal point)"),
    IMAG_2: (Status.IMAGINARY_FOCAL, None,
             "f2^2 <= 0 (or not finite): no real focal length for the camera of x2 (noise or "
             "a wrong model, e.g. a wrong principal point)"),
    IMAG_12: (Status.IMAGINARY_FOCAL, None,
              "f1^2 <= 0 and f2^2 <= 0 (or not finite): no real focal lengths (noise or a "
              "wrong model)"),
    S_TRANSLATION: (Status.DEGENERATE, "pure translation",
                    "pure translation (R = I, or a rotation below ~1 deg): the shared-focal "
                    "equations vanish, the focal length is not determined"),
    S_DEGENERATE: (Status.DEGENERATE, "shared focal not determined",
                   "the shared-focal equation vanishes or is singular at its root: the "
                   "focal length is not determined (parallel optical axes, optical axes "
                   "meeting at a point equidistant from the two centres, pure translation)"),
    S_IMAGINARY: (Status.IMAGINARY_FOCAL, None,
                  "no root with f^2 > 0: no real shared focal length (noise, or the focal "
                  "lengths differ)"),
    S_AMBIGUOUS: (Status.DEGENERATE, "shared focal not determined",
                  "the equations leave two positive f^2: the focal length is ambiguous"),
}
_N_CODES = max(_OUTCOMES) + 1
_STATUS = np.empty(_N_CODES, dtype=object)
_CONFIG = np.empty(_N_CODES, dtype=object)
_MESSAGE = np.empty(_N_CODES, dtype=object)
for _code, (_st, _cf, _msg) in _OUTCOMES.items():
    _STATUS[_code], _CONFIG[_code], _MESSAGE[_code] = _st, _cf, _msg


# ---------------------------------------------------------------------------------------------
# validation


def _points(pp: object, name: str, n: int | None) -> np.ndarray:
    p = require_finite(as_float_array(pp, name), name)
    if p.shape == (2,):
        return p
    if p.ndim == 2 and p.shape[1] == 2 and n is not None and p.shape[0] == n:
        return p
    want = "(2,)" if n is None else f"(2,) or ({n}, 2)"
    raise InputError(f"{name}: expected a principal point of shape {want}, got shape {p.shape}")


def _scale(scale: object, p1: np.ndarray, p2: np.ndarray, n: int | None) -> Any:
    if scale is None:
        # half the image diagonal when the principal points are at the image centres
        if p1.ndim == 1 and p2.ndim == 1:
            d = 0.5 * (math.hypot(p1[0], p1[1]) + math.hypot(p2[0], p2[1]))
            return d if d > 0 else 1.0
        # sqrt of squares: pixel values cannot overflow, and np.hypot is 3x slower here
        d = 0.5 * (np.sqrt(p1[..., 0] ** 2 + p1[..., 1] ** 2)
                   + np.sqrt(p2[..., 0] ** 2 + p2[..., 1] ** 2))
        return np.where(d > 0, d, 1.0)
    s = require_finite(as_float_array(scale, "scale"), "scale")
    if not (s.shape == () or (n is not None and s.shape == (n,))):
        want = "a number" if n is None else f"a number or an array of shape ({n},)"
        raise InputError(f"scale: expected {want}, got shape {s.shape}")
    if np.any(s <= 0):
        raise InputError("scale: expected positive values (pixels), got a value <= 0")
    return s


def _unit(F: np.ndarray) -> np.ndarray:
    """F divided by its largest entry (zeros stay zero): the solvers square entries, and F
    is only defined up to scale, so 1e-200 F and 1e160 F must not under- or overflow."""
    top = np.abs(F).max(axis=(-2, -1), keepdims=True)
    return F / np.where(top > 0, top, 1.0)


def _inputs(F: object, pp1: object, pp2: object, scale: object
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray, Any]:
    Fa = as_matrix(F, "F", batch=True)
    n = Fa.shape[0] if Fa.ndim == 3 else None
    # a clearly rank-3 matrix is not an F: its "focal lengths" would be numbers about nothing
    bad = np.flatnonzero(np.atleast_1d(rank_two_violation(Fa)) > NOT_RANK_TWO)
    if len(bad):
        where = f" at indices {bad[:10].tolist()}" if n is not None else ""
        raise InputError(f"F: expected a rank-2 fundamental matrix, got rank 3{where} "
                         f"(|det F| / ||F||^3 > {NOT_RANK_TWO:g})")
    p1 = _points(pp1, "pp1", n)
    p2 = _points(pp2, "pp2", n)
    return Fa, p1, p2, _scale(scale, p1, p2, n)


def _threshold(value: object, default: float) -> float:
    if value is None:
        return default
    try:
        t = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise InputError(f"threshold: expected a number >= 0, got {value!r}") from None
    if not np.isfinite(t) or t < 0:
        raise InputError(f"threshold: expected a finite number >= 0, got {value!r}")
    return t


# ---------------------------------------------------------------------------------------------
# the elementwise pipeline (xp = NUMPY on a chunk, SCALAR on one F)


def _condition(xp: Any, F9: tuple, p1x: Any, p1y: Any, p2x: Any, p2y: Any, s: Any
               ) -> tuple[tuple, Any]:
    """``F_s = D T2^T F T1 D / k``: principal points to the origin (``x = T x_c``), pixels
    divided by ``s`` (``D = diag(s, s, 1)``), and ``k = ||f3||`` of the result (the paper's
    conditioning, end of its section 3). Returns the nine entries and ``k^2``."""
    a11, a12, a13, a21, a22, a23, a31, a32, a33 = F9
    a13 = a11 * p1x + a12 * p1y + a13
    a23 = a21 * p1x + a22 * p1y + a23
    a33 = a31 * p1x + a32 * p1y + a33
    a31 = a31 + p2x * a11 + p2y * a21
    a32 = a32 + p2x * a12 + p2y * a22
    a33 += p2x * a13 + p2y * a23
    a13 *= s
    a23 *= s
    k2 = a13 * a13
    k2 += a23 * a23
    k2 += a33 * a33
    inv = xp.div(1.0, xp.sqrt(k2))
    si = s * inv
    ss = s * si
    a13 *= inv
    a23 *= inv
    a33 *= inv
    return (a11 * ss, a12 * ss, a13, a21 * ss, a22 * ss, a23, a31 * si, a32 * si, a33), k2


def _refine(xp: Any, A: tuple, dec: SimpleNamespace, skip: Any) -> None:
    """Make ``dec.n`` the exact u3 where the adj(S) column is not (rank-3 F: power steps or
    LAPACK; ill-conditioned F: LAPACK, which also decides rank 1); update lam3 and rank1."""
    need = ((dec.r2 > _svd.FAST_RANK2 ** 2) | dec.suspect) & xp.logical_not(skip)
    if not xp.array:
        if not need:
            return
        if dec.r2 <= _svd.POWER_LIMIT ** 2 and not dec.suspect:
            dec.n = _svd.power_refine(xp, dec)
        else:
            u, sv = _svd.svd_refine(np.array(A, dtype=np.float64).reshape(3, 3))
            dec.n = tuple(float(c) for c in u)
            dec.rank1 = bool(sv[1] <= _svd.RANK_TOL * sv[0])
        dec.lam3 = _svd.residual_squared(A, dec.n)
        return
    idx = np.flatnonzero(need)
    if idx.size == 0:
        return
    n = [np.array(c, dtype=np.float64, copy=True) for c in dec.n]
    lam3 = np.array(dec.lam3, dtype=np.float64, copy=True)
    rank1 = np.zeros(len(lam3), dtype=bool)
    power = (dec.r2[idx] <= _svd.POWER_LIMIT ** 2) & ~dec.suspect[idx]
    for sel, use_power in ((idx[power], True), (idx[~power], False)):
        if sel.size == 0:
            continue
        if use_power:
            sub = SimpleNamespace(adj=tuple(c[sel] for c in dec.adj),
                                  n=tuple(c[sel] for c in dec.n))
            u = _svd.power_refine(xp, sub)
        else:
            M = np.stack([a[sel] for a in A], axis=-1).reshape(-1, 3, 3)
            uu, sv = _svd.svd_refine(M)
            u = tuple(uu.T)
            rank1[sel] = sv[:, 1] <= _svd.RANK_TOL * sv[:, 0]
        for k in range(3):
            n[k][sel] = u[k]
        lam3[sel] = _svd.residual_squared(tuple(a[sel] for a in A), u)
    dec.n = tuple(n)
    dec.lam3 = lam3
    dec.rank1 = rank1


def _prepare(xp: Any, F9: Any, p1x: Any, p1y: Any, p2x: Any, p2y: Any, s: Any
             ) -> tuple[tuple, SimpleNamespace, Any]:
    """Conditioned entries, closed-form SVD pieces, and ``flat``: ``||f3|| = 0`` after the
    shift (F is zero, or the epipole of image 1 is at its principal point)."""
    A, k2 = _condition(xp, tuple(F9), p1x, p1y, p2x, p2y, s)
    flat = xp.logical_not(k2 > 0.0)
    dec = _svd.decompose(xp, A)
    _refine(xp, A, dec, flat)
    return A, dec, flat


def _special_code(xp: Any, F9: Any, flat: Any, rank1: Any, deg: Any) -> Any:
    """ZERO / BOTH for ``flat`` items, RANK1, else ``deg``."""
    zero = ~np.any(F9 != 0.0, axis=0) if xp.array else not any(F9)
    w = xp.where
    return w(flat, w(zero, ZERO, BOTH), w(rank1, RANK1, deg))


def _take(v: Any, idx: Any) -> Any:
    """Items ``idx`` of a chunk quantity (``None``: a single F, everything as is)."""
    if idx is None or not isinstance(v, np.ndarray) or v.ndim == 0:
        return v
    return v[:, idx] if v.ndim == 2 else v[idx]


def _residual(xp: Any, dec: SimpleNamespace, T: Any) -> Any:
    """Distance of the conditioned F from rank 2: ``s3 sqrt(s1^2 + s2^2) / (s1 s2)``, which is
    ``s3 / s2`` within a factor sqrt(2) (0 for an exact rank-2 F)."""
    return xp.sqrt(xp.div(dec.lam3 * T, dec.c2 - dec.lam3 * T))


def _singular_values(xp: Any, dec: SimpleNamespace, T: Any) -> tuple[Any, Any, Any]:
    """s1 >= s2 >= s3 of the conditioned F from its invariants (exact for the exact u3)."""
    # tr adj(S) = s1^2 s2^2 + (s1^2 + s2^2) s3^2 and s3^2 = n^T S n
    p = dec.c2 - dec.lam3 * T
    c = xp.sqrt(xp.maximum(T * T - 4.0 * p, 0.0))
    s1sq = 0.5 * (T + c)
    return xp.sqrt(s1sq), xp.sqrt(xp.div(p, s1sq)), xp.sqrt(dec.lam3)


def _fix(xp: Any, flag: Any, code: Any, compute: Any) -> Any:
    """``where(flag, compute(items), code)`` evaluating ``compute`` on the flagged items only
    (degenerate configurations are rare in a batch; classifying them costs several passes)."""
    if not xp.array:
        return compute(None) if flag else code
    idx = np.flatnonzero(flag)
    if idx.size:
        code[idx] = compute(idx)
    return code


def _rho(xp: Any, fsq: Any, valid: Any) -> Any:
    """The estimated focal length in conditioned units, clamped to [1/3, 3] (1 if none).

    A pure translation keeps R = I's pattern at every scale, but a rotation's signature (the
    upper-left block) is scaled away where the focal length is far above the scale, and a
    noisy translation's pattern is swamped where a (meaningless) estimate is extreme; the
    clamp bounds both effects to a factor 3."""
    x = xp.where(valid, fsq, 1.0)
    return xp.sqrt(xp.maximum(xp.where(x < 9.0, x, 9.0), 1.0 / 9.0))


def _pure_translation(xp: Any, A: tuple, dec: SimpleNamespace, idx: Any) -> Any:
    """R = I's pattern for items ``idx`` (None: a single F), evaluated at the shared-focal
    estimate (the two-focal estimate does not exist near class (i))."""
    sub = tuple(_take(a, idx) for a in A)
    pure = translation_score(xp, sub) < 3.0 * TRANSLATION_THRESHOLD  # cheap prefilter
    if not xp.array:
        return pure and _pure_translation_at_estimate(xp, sub, dec)
    keep = np.flatnonzero(pure)
    if keep.size:
        sel = idx[keep]
        d = SimpleNamespace(S11=dec.S11[sel], S12=dec.S12[sel], S13=dec.S13[sel],
                            S22=dec.S22[sel], S23=dec.S23[sel], S33=dec.S33[sel],
                            trS=dec.trS[sel], lam3=_take(dec.lam3, sel),
                            n=tuple(c[sel] for c in dec.n))
        pure[keep] = _pure_translation_at_estimate(xp, tuple(a[keep] for a in sub), d)
    return pure


def _pure_translation_at_estimate(xp: Any, A: tuple, dec: SimpleNamespace) -> Any:
    pp = _svd.plane_pairs(xp, A, dec)
    sol = solve_shared_quadratic(xp, pp, LINEAR_TOL)
    return translation_score(xp, A, _rho(xp, xp.div(1.0, 1.0 + sol.mu), sol.valid)
                             ) < TRANSLATION_THRESHOLD


def _two_focal(xp: Any, F9: Any, p1x: Any, p1y: Any, p2x: Any, p2y: Any, s: Any,
               method: str, threshold: float) -> dict[str, Any]:
    A, dec, flat = _prepare(xp, F9, p1x, p1y, p2x, p2y, s)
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
    g = f1sq * f2sq  # (estimate / scale)^4: re-solve where it is far from 1 (see _run)
    out = dict(code=code, f1=s * xp.sqrt(f1sq), f2=s * xp.sqrt(f2sq), f1_squared=f1sq * ss,
               f2_squared=f2sq * ss, class_i=fac.class_i, class_ii=fac.class_ii,
               factor_28=D28, factor_29=D29, det_C=D28 * D29,
               residual=_residual(xp, dec, fac.T), far=(g > _FAR4) | (g < 1.0 / _FAR4))
    if not xp.array:
        out["singular_values"] = _singular_values(xp, dec, fac.T)
    return out


def _two_focal_svd(F9: np.ndarray, p1x: Any, p1y: Any, p2x: Any, p2y: Any, s: Any,
                   threshold: float) -> dict[str, Any]:
    """The literal paper path for a batch: LAPACK SVD, (26) assembled, ``C w = s`` solved;
    degeneracy scores and classification as in the closed form."""
    with np.errstate(all="ignore"):
        out = _two_focal(NUMPY, F9, p1x, p1y, p2x, p2y, s, "newsam", threshold)
        A = np.stack(_condition(NUMPY, tuple(F9), p1x, p1y, p2x, p2y, s)[0], -1)
        A = A.reshape(-1, 3, 3)
        good = np.all(np.isfinite(A), axis=(1, 2)) & (out["code"] != RANK1)
        f1sq = np.full(len(A), np.nan)
        f2sq = np.full(len(A), np.nan)
        sv = np.full((len(A), 3), np.nan)
        if np.any(good):
            Ag = A[good] / np.linalg.norm(A[good][:, :, 2], axis=1)[:, None, None]
            sv[good] = np.linalg.svd(Ag, compute_uv=False)
            C, rhs = newsam_linear_system(A[good])
            wv = np.full((len(C), 3), np.nan)
            solvable = np.abs(np.linalg.det(C)) > 0
            if np.any(solvable):
                wv[solvable] = np.linalg.solve(C[solvable], rhs[solvable][..., None])[..., 0]
            f1sq[good] = 1.0 / (1.0 - wv[:, 0])
            f2sq[good] = 1.0 + wv[:, 1] / wv[:, 2]
        ok1 = (f1sq > 0) & (f1sq < np.inf)
        ok2 = (f2sq > 0) & (f2sq < np.inf)
        imag = np.where(ok1, np.where(ok2, OK, IMAG_2), np.where(ok2, IMAG_1, IMAG_12))
        code = out["code"]
        code = np.where(np.isin(code, (OK, IMAG_1, IMAG_2, IMAG_12)), imag, code)
        ss = s * s
        out.update(code=code, f1=s * np.sqrt(f1sq), f2=s * np.sqrt(f2sq), f1_squared=f1sq * ss,
                   f2_squared=f2sq * ss)
    return out, sv


def _shared(xp: Any, F9: Any, p1x: Any, p1y: Any, p2x: Any, p2y: Any, s: Any,
            method: str, threshold: float) -> dict[str, Any]:
    A, dec, flat = _prepare(xp, F9, p1x, p1y, p2x, p2y, s)
    fac = degeneracy_factors(xp, A, dec)
    pp = _svd.plane_pairs(xp, A, dec)
    w = xp.where
    T = pp.T
    if method == "newsam":
        sol = solve_shared_quadratic(xp, pp, LINEAR_TOL)
        big = xp.maximum(xp.maximum(abs(sol.a), abs(sol.b)), abs(sol.c))
        score = xp.div(w(xp.isfinite(sol.mu), sol.derivative, big), T)
        fsq = xp.div(1.0, 1.0 + sol.mu)
        degenerate = xp.logical_not(score >= threshold)
        ambiguous: Any = False
        valid = sol.valid
        extra = dict(mu=sol.mu, mu_lo=sol.mu_lo, mu_hi=sol.mu_hi, quad_a=xp.div(sol.a, T),
                     quad_b=xp.div(sol.b, T), quad_c=xp.div(sol.c, T), linear=sol.linear)
    else:
        sol = sturm_closed_form(xp, pp, threshold, LINEAR_TOL)
        score = sol.score
        fsq = sol.fsq
        degenerate = sol.degenerate
        ambiguous = sol.ambiguous
        valid = sol.valid
        extra = dict(linear_score=sol.linear_score, quadratic_score=sol.quadratic_score)
    code = w(valid, OK, S_IMAGINARY)
    translation = translation_score(xp, A, _rho(xp, fsq, valid))
    pure = translation < TRANSLATION_THRESHOLD

    def special(idx: Any) -> Any:
        return _special_code(xp, _take(F9, idx), _take(flat, idx), _take(dec.rank1, idx), w(
            _take(pure, idx), S_TRANSLATION, w(_take(degenerate, idx), S_DEGENERATE,
                                               w(_take(ambiguous, idx), S_AMBIGUOUS,
                                                 _take(code, idx)))))

    code = _fix(xp, degenerate | ambiguous | pure | dec.rank1 | flat, code, special)
    out = dict(code=code, f=s * xp.sqrt(fsq), f_squared=fsq * s * s, shared_score=score,
               translation=translation, class_i=fac.class_i, class_ii=fac.class_ii,
               residual=sol.residual, far=(fsq > _FAR2) | (fsq < 1.0 / _FAR2))
    if not xp.array:
        out["singular_values"] = _singular_values(xp, dec, fac.T)
    out.update(extra)
    return out


# ---------------------------------------------------------------------------------------------
# drivers

#: With the default scale, items whose estimate is more than this factor away from it are
#: solved again at the estimate (principal points near the pixel origin, say).
RESCALE_FACTOR = 8.0


def _dtype(key: str, x: Any) -> Any:
    if key == "code":
        return np.int8
    return bool if np.asarray(x).dtype == bool else np.float64


def _columns(p: np.ndarray) -> list[Any]:
    if p.ndim == 1:
        return [float(p[0]), float(p[1])]
    return [np.ascontiguousarray(p[:, 0]), np.ascontiguousarray(p[:, 1])]


def _run_batch(kernel: Any, F: np.ndarray, p1: np.ndarray, p2: np.ndarray, s: Any,
               **kw: Any) -> dict[str, np.ndarray]:
    n = F.shape[0]
    Fv = F.reshape(n, 9)
    cols = _columns(p1) + _columns(p2)
    sv = float(s) if np.ndim(s) == 0 else np.ascontiguousarray(s, dtype=np.float64)
    out: dict[str, np.ndarray] = {}
    with np.errstate(all="ignore"):
        for start in range(0, n, CHUNK):
            sl = slice(start, min(start + CHUNK, n))
            args = [c if isinstance(c, float) else c[sl] for c in cols]
            F9 = np.ascontiguousarray(Fv[sl].T)
            v = kernel(NUMPY, F9, *args, sv if isinstance(sv, float) else sv[sl], **kw)
            if not out:
                out = {k: np.empty(n, dtype=_dtype(k, x)) for k, x in v.items()}
            for k, x in v.items():
                out[k][sl] = x
    out["scale"] = np.broadcast_to(sv, (n,)).copy()
    return out


#: Squares and fourth powers of RESCALE_FACTOR, the kernels' "far" flag.
_FAR2 = RESCALE_FACTOR ** 2
_FAR4 = RESCALE_FACTOR ** 4


def _estimate_scale(v: dict[str, Any], shared: bool) -> Any:
    if shared:
        return v["f"]
    f1, f2 = v["f1"], v["f2"]
    return np.sqrt(f1 * f2) if isinstance(f1, np.ndarray) else (f1 * f2) ** 0.5


def _run(kernel: Any, F: np.ndarray, p1: np.ndarray, p2: np.ndarray, s: Any, auto: bool,
         shared: bool, **kw: Any) -> dict[str, Any]:
    """Run an elementwise kernel on one F (floats) or a batch (chunks of CHUNK); with the
    default scale (``auto``), re-solve once at the estimate where it is more than
    RESCALE_FACTOR away from the scale (precision, and scores with their geometric meaning)."""
    if F.ndim == 2:
        args = F.ravel().tolist(), float(p1[0]), float(p1[1]), float(p2[0]), float(p2[1])
        v = kernel(SCALAR, *args, float(s), **kw)
        v["scale"] = float(s)
        if auto and v["code"] == OK and v["far"]:
            est = _estimate_scale(v, shared)
            v2 = kernel(SCALAR, *args, est, **kw)
            v2["scale"] = est
            v = v2 if v2["code"] == OK else v
        sv = v.pop("singular_values")
        out = {k: (x if type(x) in (bool, int, float) else float(x)) for k, x in v.items()}
        out["singular_values"] = np.array([float(x) for x in sv])
        return out
    v = _run_batch(kernel, F, p1, p2, s, **kw)
    if auto:
        far = np.flatnonzero(v["far"] & (v["code"] == OK))
        if far.size:
            est = _estimate_scale({k: x[far] for k, x in v.items()}, shared)
            v2 = _run_batch(kernel, F[far], p1 if p1.ndim == 1 else p1[far],
                            p2 if p2.ndim == 1 else p2[far], est, **kw)
            good = v2["code"] == OK
            keep = far[good]
            for k in v:
                v[k][keep] = v2[k][good]
    return v


def _raise_rank(v: dict[str, Any], batch: bool) -> None:
    code = v["code"]
    bad = np.flatnonzero(code == RANK1) if batch else ([0] if code == RANK1 else [])
    if len(bad):
        where = f" at indices {bad[:10].tolist()}" if batch else ""
        more = f" (and {len(bad) - 10} more)" if len(bad) > 10 else ""
        raise InputError(f"F: expected rank 2, got a rank-deficient F (rank 1){where}{more}")


_SCORE_KEYS_TWO = ("class_i", "class_ii", "factor_28", "factor_29", "det_C", "f1_squared",
                   "f2_squared", "scale")
_SCORE_KEYS_SHARED = ("shared_score", "translation", "class_i", "class_ii", "f_squared",
                      "mu", "mu_lo", "mu_hi", "quad_a", "quad_b", "quad_c", "linear",
                      "linear_score", "quadratic_score", "scale")


def _detail(code: int, v: dict[str, Any], threshold: float) -> str:
    """The numbers behind a single result's message."""
    if code in (CLASS_I, TRANSLATION, BOTH, CLASS_II):
        return (f"class (i) score {v['class_i']:.3g}, class (ii) score {v['class_ii']:.3g}, "
                f"threshold {threshold:g}")
    if code in (IMAG_1, IMAG_2, IMAG_12):
        return f"f1^2 = {v['f1_squared']:.4g} px^2, f2^2 = {v['f2_squared']:.4g} px^2"
    if code in (S_DEGENERATE, S_TRANSLATION):
        return f"score {v['shared_score']:.3g} < threshold {threshold:g}"
    if code == S_IMAGINARY:
        if not np.isfinite(v["f_squared"]):  # no real root at all, not a negative one
            return "the quadratic (39) has complex roots"
        return f"f^2 = {v['f_squared']:.4g} px^2"
    return ""


def _filled(table: np.ndarray, n: int, idx: np.ndarray, codes: np.ndarray) -> np.ndarray:
    """``table[code]`` for a batch of ``n`` that is OK except at ``idx`` (fill, then fix: 2x
    faster than indexing an object table everywhere)."""
    out = np.empty(n, dtype=object)
    out[:] = table[OK]
    out[idx] = table[codes]
    return out


def _result(v: dict[str, Any], F: np.ndarray, method: str, threshold: float, shared: bool,
            what: str) -> FocalResult:
    _raise_rank(v, F.ndim == 3)
    keys = _SCORE_KEYS_SHARED if shared else _SCORE_KEYS_TWO
    scores: dict[str, Any] = {k: v[k] for k in keys if k in v}
    scores["threshold"] = threshold
    if F.ndim == 3:
        code = v["code"]
        ok = code == OK
        bad = np.flatnonzero(~ok)
        est = {}
        for k in (("f",) if shared else ("f1", "f2")):
            x = v[k]
            x[bad] = np.nan
            est[k] = x
        sub = code[bad]
        n = len(code)
        diag = Diagnostics(message=_filled(_MESSAGE, n, bad, sub), residual=v["residual"],
                           configuration=_filled(_CONFIG, n, bad, sub), scores=scores)
        status = _filled(_STATUS, n, bad, sub)
    else:
        code = int(v["code"])
        ok = code == OK
        st, config, msg = _OUTCOMES[code]
        if ok:
            msg = what.format(**v)
        else:
            detail = _detail(code, v, threshold)
            msg = f"{method}: {msg}" + (f" ({detail})" if detail else "")
        est = {k: (v[k] if ok else None) for k in (("f",) if shared else ("f1", "f2"))}
        diag = Diagnostics(message=msg, configuration=config,
                           singular_values=v["singular_values"], residual=v["residual"],
                           scores=scores)
        status = st
    if shared:
        return FocalResult(f1=est["f"], f2=est["f"], f=est["f"], status=status,
                           diagnostics=diag, F=F, method=method)
    return FocalResult(f1=est["f1"], f2=est["f2"], status=status, diagnostics=diag, F=F,
                       method=method)


# ---------------------------------------------------------------------------------------------
# public entry points

_NOTES_TWO = """
    Conventions: ``x2^T F x1 = 0`` in pixels; ``f1`` is the focal length of the camera of
    ``x1`` (F's right factor ``K1^-1``), ``f2`` that of ``x2``. Newsam et al. write
    ``q = (x, y, -f)`` and ``m'^T F m = 0``: their unprimed ``f`` is our ``f1``, their ``f'``
    our ``f2`` (only ``f^2`` enters, so the sign of ``-f`` is immaterial).
"""


def focal_lengths_from_fundamental(F: Any, pp1: Any, pp2: Any, method: str = "newsam", *,
                                   scale: Any = None, threshold: float | None = None
                                   ) -> FocalResult:
    """Focal lengths of both cameras from one fundamental matrix (pixels).

    Newsam, Huynh, Brooks and Pan's essentially linear algorithm (default): self-calibration
    of two unknown focal lengths from F with known principal points, square pixels and no
    skew, with its degenerate configurations reported as such. Use
    :func:`shared_focal_from_fundamental` when both images come from one camera with one
    focal length (it also works on coplanar optical axes, where this cannot), and a
    maximum-likelihood refinement when more than an initial estimate is needed.

    Parameters
    ----------
    F : (3, 3) or (N, 3, 3) array_like
        Fundamental matrices with ``x2^T F x1 = 0`` for pixels ``x1`` (image 1) and ``x2``
        (image 2), any scale and sign, rank 2 (a rank-3 estimate is used through its best
        rank-2 approximation).
    pp1, pp2 : (2,) or (N, 2) array_like
        Principal points of the camera of ``x1`` and of ``x2``, pixels.
    method : {"newsam", "bougnoux"}
        ``"newsam"``: the linear system (26) solved in closed form (:mod:`selfcal.focal.newsam`).
        ``"bougnoux"``: Bougnoux's formula (:mod:`selfcal.focal.bougnoux`), the reference that
        PoseLib and Theia ship, under the same conventions, conditioning and classification.
    scale : float or (N,) array_like, optional
        Conditioning scale in pixels: centred pixel coordinates are divided by it so that the
        focal lengths are of order 1, and the degeneracy scores are evaluated in those units.
        Default: half the sum of the distances of ``pp1`` and ``pp2`` from the pixel origin,
        i.e. half the image diagonal when the principal points are at the image centres
        (typical focal lengths are 1-3 times that); 1 when both are at the origin (already
        centred coordinates). The estimates do not depend on it except through rounding.
    threshold : float, optional
        Degeneracy threshold on the class scores, default :data:`DEGENERACY_THRESHOLD`.

    Returns
    -------
    FocalResult
        Truthy iff ``status`` is OK. ``f1``, ``f2`` in pixels (None on failure; ``f`` is None).
        For a batch: arrays ``f1``, ``f2`` of shape (N,) (NaN only where ``ok[i]`` is False),
        ``status`` (N,) object array, ``ok`` (N,) bool, and the diagnostics as arrays.

        Status ``DEGENERATE`` (message and ``diagnostics.configuration`` name the class) when
        ``class_i`` or ``class_ii`` is below ``threshold``, or F is zero (pure rotation);
        ``IMAGINARY_FOCAL`` when ``f1^2 <= 0`` or ``f2^2 <= 0`` (raw values in the scores).

        ``diagnostics.scores``: ``class_i``, ``class_ii`` (the scale-free factors (28), (29),
        see :func:`selfcal.focal.newsam.degeneracy_factors`; about [0, 1]); ``factor_28``,
        ``factor_29``, ``det_C`` (the paper's factors and ``|det C|`` in its conditioning
        ``||f3|| = 1``); ``f1_squared``, ``f2_squared`` (raw,
        px^2, also when negative); ``scale``; ``threshold``.
        ``diagnostics.residual``: the distance of the conditioned F from rank 2,
        ``s3 (s1^2 + s2^2)^(1/2) / (s1 s2)`` (``s3 / s2`` within sqrt(2); 0 for an exact
        rank-2 F); ``diagnostics.singular_values``: ``s1, s2, s3`` of the conditioned F
        (``||f3|| = 1``) for a single F (None for a batch, where they would cost ~10 % of the
        time; ``residual`` carries the rank information).

    Raises
    ------
    InputError
        F not (3, 3) or (N, 3, 3), NaN or inf, rank 1; principal points not (2,) or (N, 2);
        bad ``scale``, ``threshold`` or ``method``.

    Notes
    -----
    Conventions: ``x2^T F x1 = 0`` in pixels; ``f1`` is the focal length of the camera of
    ``x1`` (F's right factor ``K1^-1``), ``f2`` that of ``x2``. Newsam et al. write
    ``q = (x, y, -f)`` and ``m'^T F m = 0`` with the right factor ``A^-1`` of the unprimed
    camera: their ``f`` is our ``f1``, their ``f'`` our ``f2`` (only ``f^2`` enters (16, 17),
    so the sign of ``-f`` is immaterial).

    Algorithm (method "newsam"): with the principal points at the origin and F scaled to
    ``||f3|| = 1`` (9), (14) reduces to ``F F^T + mu f3 f3^T = lambda (I - u3 u3^T) + lambda nu
    G2`` (21), three independent equations (26) in ``w = (-mu, lambda nu, lambda)`` (22);
    ``f1^2 = 1 / (1 + mu)`` (18), ``f2^2 = 1 + nu`` (19). They are solved by Cramer's rule
    in a basis-free form (:mod:`selfcal.focal.newsam`); the result equals the paper's SVD
    construction and ``C w = s`` solve (``focal_lengths_newsam(..., solver="svd")``).
    (26) involves F only through ``s1, s2, u1, u2, u3``, so rank 2 is enforced implicitly.

    Degeneracy (section 4): ``det C`` (27) is the product of (28), which equals F33 (31) and
    vanishes iff the optical axes and the baseline are coplanar (class (i): stereo heads with
    vergence only, pure translation, parallel axes), and (29), which vanishes iff one optical
    axis, the baseline and the normal to the baseline and the other axis are coplanar
    (class (ii)). Both are reported as continuous scores, ``class_i``, ``class_ii``
    (:func:`selfcal.focal.newsam.degeneracy_factors`), evaluated in the conditioned
    coordinates: they are the geometric quantities ``|det[t, z1, z2]|`` and ``|z1p . z2p|``
    (unit baseline, optical axes, components perpendicular to the baseline) when the scale
    equals the focal lengths, and within a factor ~2-3 of them for focal lengths 0.7-3 times
    the scale. The default threshold 0.005 comes from the benchmark's degeneracy sweep: at
    1 px noise, below it more than half of the estimates are imaginary (the median error is
    unbounded); above it the median error falls from ~70 % (0.005-0.01) to ~10 % (0.1-0.2)
    and ~2 % (> 0.5), while an exact F is solved exactly (docs/focal.md). Pure translation is
    named when F also has the pattern of ``K2^-T [t]x K1^-1`` (R = I), also above the
    threshold; the baseline along an optical axis makes both scores vanish.

    References
    ----------
    .. [1] G. N. Newsam, D. Q. Huynh, M. J. Brooks, H.-P. Pan, "Recovering unknown focal
       lengths in self-calibration: an essentially linear algorithm and degenerate
       configurations", ISPRS Congress, Vienna, 1996.
    .. [2] S. Bougnoux, "From projective to Euclidean space under any practical situation,
       a criticism of self-calibration", ICCV 1998.

    Examples
    --------
    >>> import numpy as np
    >>> import selfcal
    >>> from selfcal.simulation import general_motion
    >>> from selfcal.geometry import intrinsics
    >>> K1, K2 = intrinsics(700.0, (320, 240)), intrinsics(900.0, (310, 250))
    >>> F = general_motion(rng=1, K1=K1, K2=K2).fundamental(0, 1)
    >>> r = selfcal.focal_lengths_from_fundamental(F, (320, 240), (310, 250))
    >>> bool(r), round(r.f1, 6), round(r.f2, 6)
    (True, 700.0, 900.0)
    """
    Fa, p1, p2, s = _inputs(F, pp1, pp2, scale)
    choice(method, "method", TWO_FOCAL_METHODS)
    t = _threshold(threshold, DEGENERACY_THRESHOLD)
    v = _run(_two_focal, _unit(Fa), p1, p2, s, scale is None, False, method=method, threshold=t)
    return _result(v, Fa, method, t, False,
                   f"{method}: f1 = {{f1:.6g}} px, f2 = {{f2:.6g}} px (class (i) score "
                   f"{{class_i:.3g}}, class (ii) score {{class_ii:.3g}})")


def shared_focal_from_fundamental(F: Any, pp: Any, method: str = "newsam", *, pp2: Any = None,
                                  scale: Any = None, threshold: float | None = None
                                  ) -> FocalResult:
    """One focal length shared by both cameras from one fundamental matrix (pixels).

    Newsam et al.'s section 5 (default): the quadratic (39) in ``mu = f^-2 - 1``. Unlike the
    two-focal system it determines f on stereo heads whose optical axes are coplanar with the
    baseline (class (i): the quadratic becomes linear), except where the axes meet at a point
    equidistant from the two centres, or are parallel. Use
    :func:`focal_lengths_from_fundamental` when the focal lengths may differ.

    Parameters
    ----------
    F : (3, 3) or (N, 3, 3) array_like
        Fundamental matrices, ``x2^T F x1 = 0`` in pixels (any scale; rank 2 enforced
        implicitly).
    pp : (2,) or (N, 2) array_like
        Principal point, pixels (of both cameras unless ``pp2`` is given).
    method : {"newsam", "sturm"}
        ``"newsam"``: the quadratic (39) (:mod:`selfcal.focal.newsam`). ``"sturm"``: Sturm's
        linear equations from the SVD form of the Kruppa equations, with the quadratic Kruppa
        equation where those vanish (:mod:`selfcal.focal.sturm`), the reference.
    pp2 : (2,) or (N, 2) array_like, optional
        Principal point of the camera of ``x2`` when it differs from ``pp``.
    scale : float or (N,) array_like, optional
        Conditioning scale in pixels, as in :func:`focal_lengths_from_fundamental`.
    threshold : float, optional
        Degeneracy threshold on ``shared_score``, default :data:`SHARED_THRESHOLD`.

    Returns
    -------
    FocalResult
        Truthy iff OK; ``f == f1 == f2`` in pixels (None on failure; NaN in a batch where
        ``ok[i]`` is False). Status ``DEGENERATE`` when the equation does not determine f
        (``shared_score`` below ``threshold``; also F = 0, pure rotation), ``IMAGINARY_FOCAL``
        when no root gives ``f^2 > 0`` (raw ``f_squared`` in the scores).

        ``diagnostics.scores`` (method "newsam"): ``mu`` (chosen root), ``mu_lo <= mu_hi`` (the
        real roots of (39), NaN where absent), ``quad_a, quad_b, quad_c`` (coefficients of
        ``a mu^2 + b mu + c`` over ``s1^2 + s2^2``), ``linear`` (the mu^2 coefficient vanished
        and the linear equation was solved), ``shared_score`` (``|p'(mu)| / (s1^2 + s2^2)``,
        the sensitivity of the root: ``delta f / f ~ f^2 delta p / (2 p'(mu))`` in scaled
        units), ``f_squared`` (raw, px^2), ``class_i``, ``class_ii``,
        ``scale``, ``threshold``; ``diagnostics.residual`` is the relative residual of the
        off-diagonal entries of (36) at the root. Method "sturm": ``shared_score`` (size of
        the linear equations), ``quadratic`` (the fallback was used), ``f_squared``, ...

    Raises
    ------
    InputError
        As :func:`focal_lengths_from_fundamental`.

    Notes
    -----
    With ``A = A'`` (36) holds; its (1, 1) and (2, 2) entries in the singular basis of F are
    equal (37), which reads (38) and expands to the quadratic (39) in ``mu``:
    ``0 = s1^2 - s2^2 + [(u1z^2 + v1z^2) s1^2 - (u2z^2 + v2z^2) s2^2] mu +
    [u1z v1z s1 - u2z v2z s2] F33 mu^2``.

    Root selection: the mu^2 coefficient carries F33 (factor (28)); where it vanishes
    relative to the others (``|a| <= 1e-10 (|b| + |c|)``, class-(i) heads) the linear
    equation is solved. Otherwise a root is admissible when it is real with ``mu > -1``
    (``f^2 = 1 / (1 + mu) > 0``); the paper observes ``mu1 < -1 < mu2`` (one admissible root)
    without a proof: the test suite checks it on 10^4 random configurations, where it held
    in every one (docs/focal.md). If both roots are admissible, the one with the smaller
    residual in the off-diagonal entries of (36) is taken.

    References
    ----------
    .. [1] G. N. Newsam, D. Q. Huynh, M. J. Brooks, H.-P. Pan, ISPRS 1996, section 5.
    .. [2] P. Sturm, "On focal length calibration from two views", CVPR 2001; P. Sturm,
       Z. L. Cheng, P. C. Y. Chen, A. N. Poo, "Focal length calibration from two views: method
       and analysis of singular cases", CVIU 99, 2005.

    Examples
    --------
    >>> import selfcal
    >>> from selfcal.simulation import verging_stereo_head
    >>> F = verging_stereo_head((5.0, 12.0), rng=0, focal=750.0).fundamental(0, 1)
    >>> two = selfcal.focal_lengths_from_fundamental(F, (320, 240), (320, 240))
    >>> two.status.value, two.diagnostics.configuration
    ('DEGENERATE', 'coplanar optical axes')
    >>> one = selfcal.shared_focal_from_fundamental(F, (320, 240))
    >>> bool(one), round(one.f, 6)
    (True, 750.0)
    """
    Fa, p1, p2, s = _inputs(F, pp, pp if pp2 is None else pp2, scale)
    choice(method, "method", SHARED_METHODS)
    t = _threshold(threshold, SHARED_THRESHOLD)
    v = _run(_shared, _unit(Fa), p1, p2, s, scale is None, True, method=method, threshold=t)
    return _result(v, Fa, method, t, True,
                   f"{method}: f = {{f:.6g}} px (score {{shared_score:.3g}})")


def focal_lengths_newsam(F: Any, pp1: Any, pp2: Any, *, scale: Any = None,
                         threshold: float | None = None, solver: str = "closed-form"
                         ) -> FocalResult:
    """Newsam et al.'s two focal lengths; :func:`focal_lengths_from_fundamental` with
    ``method="newsam"``.

    ``solver="svd"`` runs the paper literally instead: LAPACK SVD of the conditioned F, the
    matrix ``C`` and vector ``s`` of (26) assembled (:func:`selfcal.focal.newsam_linear_system`)
    and ``C w = s`` solved; the estimates agree with the closed form to rounding (the
    degeneracy scores and classification are shared). It is ~10x slower.
    """
    choice(solver, "solver", ("closed-form", "svd"))
    if solver == "closed-form":
        return focal_lengths_from_fundamental(F, pp1, pp2, "newsam", scale=scale,
                                              threshold=threshold)
    Fa, p1, p2, s = _inputs(F, pp1, pp2, scale)
    t = _threshold(threshold, DEGENERACY_THRESHOLD)
    Fb = _unit(Fa[None] if Fa.ndim == 2 else Fa)
    n = Fb.shape[0]

    def col(p: np.ndarray, j: int) -> Any:
        return float(p[j]) if p.ndim == 1 else p[:, j]

    sv = float(s) if np.ndim(s) == 0 else np.asarray(s, dtype=np.float64)
    v, singular = _two_focal_svd(np.ascontiguousarray(Fb.reshape(n, 9).T), col(p1, 0),
                                 col(p1, 1), col(p2, 0), col(p2, 1), sv, t)
    v["code"] = v["code"].astype(np.int8)
    v["scale"] = np.broadcast_to(sv, (n,)).copy()
    if Fa.ndim == 2:
        v = {k: (int(x[0]) if k == "code" else (bool(x[0]) if k == "far" else float(x[0])))
             for k, x in v.items()}
        v["singular_values"] = singular[0]
    return _result(v, Fa, "newsam", t, False,
                   "newsam (svd): f1 = {f1:.6g} px, f2 = {f2:.6g} px (class (i) score "
                   "{class_i:.3g}, class (ii) score {class_ii:.3g})")


def focal_lengths_bougnoux(F: Any, pp1: Any, pp2: Any, *, scale: Any = None,
                           threshold: float | None = None) -> FocalResult:
    """Bougnoux's two focal lengths; :func:`focal_lengths_from_fundamental` with
    ``method="bougnoux"`` (same conventions, conditioning and failure semantics)."""
    return focal_lengths_from_fundamental(F, pp1, pp2, "bougnoux", scale=scale,
                                          threshold=threshold)


def shared_focal_newsam(F: Any, pp: Any, *, pp2: Any = None, scale: Any = None,
                        threshold: float | None = None) -> FocalResult:
    """Newsam et al.'s shared focal length (39); :func:`shared_focal_from_fundamental` with
    ``method="newsam"``."""
    return shared_focal_from_fundamental(F, pp, "newsam", pp2=pp2, scale=scale,
                                         threshold=threshold)


def shared_focal_sturm(F: Any, pp: Any, *, pp2: Any = None, scale: Any = None,
                       threshold: float | None = None) -> FocalResult:
    """Sturm's shared focal length; :func:`shared_focal_from_fundamental` with
    ``method="sturm"`` (same conventions, conditioning and failure semantics)."""
    return shared_focal_from_fundamental(F, pp, "sturm", pp2=pp2, scale=scale,
                                         threshold=threshold)
