"""Result assembly: a kernel record (:mod:`selfcal.focal.classify`) becomes a
:class:`~selfcal.results.FocalResult` with its status, message and diagnostics."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from ..errors import InputError
from ..results import Diagnostics, FocalResult
from ..validation import RANK_TOL
from .classify import (
    NEWSAM_SCORES,
    OK,
    RANK1,
    STURM_SCORES,
    Request,
    SharedValues,
    TwoFocalValues,
)
from .outcomes import CONFIGURATION, MESSAGE, OUTCOMES, STATUS, Outcome

__all__ = ["build_result", "single_result"]

_SCORES_TWO = ("class_i", "class_ii", "factor_28", "factor_29", "det_C", "f1_squared",
               "f2_squared", "scale")
_SCORES_SHARED = ("shared_score", "translation", "class_i", "class_ii", "f_squared", "mu",
                  "mu_lo", "mu_hi", "quad_a", "quad_b", "quad_c", "linear", "linear_score",
                  "quadratic_score", "scale")
# each method's scores, in that order
_SCORES_NEWSAM = tuple(k for k in _SCORES_SHARED if k not in STURM_SCORES)
_SCORES_STURM = tuple(k for k in _SCORES_SHARED if k not in NEWSAM_SCORES)

O = Outcome
_OK_STATUS = OUTCOMES[OK][0]


def _builder(cls: type) -> Any:
    """``make(*values)``: ``cls(*values)`` for a frozen, slotted dataclass without a
    ``__post_init__``, every field given in order, at a fifth of the cost: a mutable twin
    with the same slots is built by plain attribute stores, then becomes a ``cls`` (its
    ``__init__`` sets each field through ``object.__setattr__``, 0.15 us a field; one F
    per call builds two such objects)."""
    if hasattr(cls, "__post_init__"):  # it would be skipped
        raise TypeError(f"{cls.__name__} has a __post_init__ that the builder would skip")
    twin = dataclasses.make_dataclass(
        f"_{cls.__name__}Twin", [(f.name, Any) for f in dataclasses.fields(cls)],
        bases=cls.__bases__, slots=True, eq=False, repr=False)
    if twin.__slots__ != getattr(cls, "__slots__", None):  # type: ignore[attr-defined]
        raise TypeError(f"{cls.__name__}: a slotted dataclass expected")

    def make(*values: Any) -> Any:
        obj = twin(*values)
        obj.__class__ = cls  # same slots, same bases: the same memory layout
        return obj
    return make


# field order: message, configuration, singular_values, condition_number, residual, scores
_diagnostics = _builder(Diagnostics)
# f1, f2, status, diagnostics, f, f1_std, f2_std, f_std, inliers, F, method
_focal = _builder(FocalResult)


def _singular_values(sv: Any) -> np.ndarray:
    """The record's singular values as a float array (the compiled kernel's already are)."""
    if type(sv) is np.ndarray:
        return sv
    return np.array(sv, dtype=np.float64)


def _raise_rank(code: Any, F: np.ndarray, scale: Any, batch: bool, failed: Any = None
                ) -> None:
    """Raise for a rank-1 F: one F's ``code``, or a batch's codes at the indices ``failed``
    (those not OK: rank 1 is among them, so the other items need no look). Rank 1 is decided
    in the conditioned frame; an F whose own entries are rank 2 there was given a scale far
    from its focal lengths, and the error says so."""
    bad = failed[code[failed] == RANK1] if batch else ([0] if code == RANK1 else [])
    if not len(bad):
        return
    where = f" at indices {bad[:10].tolist()}" if batch else ""
    more = f" (and {len(bad) - 10} more)" if len(bad) > 10 else ""
    G = F[bad] if batch else F[None]
    G = G / np.abs(G).max(axis=(1, 2), keepdims=True)
    sv = np.linalg.svd(G, compute_uv=False)
    own = sv[:, 1] > RANK_TOL * sv[:, 0]
    if np.any(own):
        s = np.broadcast_to(np.asarray(scale, dtype=np.float64), (len(code),) if batch else ())
        at = float(s[bad[np.argmax(own)]] if batch else s)
        raise InputError(f"scale: F is rank 2, but numerically rank 1 in the frame "
                         f"conditioned at scale = {at:.3g} px{where}{more}: the scale must be "
                         "of the order of the focal lengths in pixels (default: half the sum "
                         "of the principal points' distances from the origin)")
    raise InputError(f"F: expected rank 2, got a rank-deficient F (rank 1){where}{more}")


def _detail(code: int, v: Any, threshold: float) -> str:
    """The numbers behind a single result's message."""
    if code in (O.CLASS_I, O.TRANSLATION, O.BOTH, O.CLASS_II):
        return (f"class (i) score {v.class_i:.3g}, class (ii) score {v.class_ii:.3g}, "
                f"threshold {threshold:g}")
    if code in (O.IMAG_1, O.IMAG_2, O.IMAG_12):
        return f"f1^2 = {v.f1_squared:.4g} px^2, f2^2 = {v.f2_squared:.4g} px^2"
    if code in (O.S_DEGENERATE, O.S_TRANSLATION):
        return f"score {v.shared_score:.3g} < threshold {threshold:g}"
    if code == O.S_IMAGINARY:
        if not np.isfinite(v.f_squared):  # no real root at all, not a negative one
            return "the quadratic (39) has complex roots"
        return f"f^2 = {v.f_squared:.4g} px^2"
    return ""


def _summary(v: Any, method: str, solver: str, shared: bool) -> str:
    how = f"{method} ({solver})" if solver else method
    if shared:
        return f"{how}: f = {v.f:.6g} px (score {v.shared_score:.3g})"
    return (f"{how}: f1 = {v.f1:.6g} px, f2 = {v.f2:.6g} px (class (i) score "
            f"{v.class_i:.3g}, class (ii) score {v.class_ii:.3g})")


def _filled(table: np.ndarray, n: int, idx: np.ndarray, codes: np.ndarray) -> np.ndarray:
    """``table[code]`` for a batch of ``n`` that is OK except at ``idx`` (fill, then fix: 2x
    faster than indexing an object table everywhere)."""
    out = np.empty(n, dtype=object)  # numpy fills it with None
    if table[OK] is not None:
        out[:] = table[OK]
    out[idx] = table[codes]
    return out


def _scores(v: TwoFocalValues | SharedValues, keys: tuple[str, ...], threshold: float
            ) -> dict[str, Any]:
    # dict displays: a comprehension over the names costs three to five times as much (one
    # F per call); the tests check that each method's keys are these
    if keys is _SCORES_TWO:
        return {"class_i": v.class_i, "class_ii": v.class_ii, "factor_28": v.factor_28,
                "factor_29": v.factor_29, "det_C": v.det_C, "f1_squared": v.f1_squared,
                "f2_squared": v.f2_squared, "scale": v.scale, "threshold": threshold}
    if keys is _SCORES_NEWSAM:
        return {"shared_score": v.shared_score, "translation": v.translation,
                "class_i": v.class_i, "class_ii": v.class_ii, "f_squared": v.f_squared,
                "mu": v.mu, "mu_lo": v.mu_lo, "mu_hi": v.mu_hi, "quad_a": v.quad_a,
                "quad_b": v.quad_b, "quad_c": v.quad_c, "linear": v.linear,
                "scale": v.scale, "threshold": threshold}
    return {"shared_score": v.shared_score, "translation": v.translation,
            "class_i": v.class_i, "class_ii": v.class_ii, "f_squared": v.f_squared,
            "linear_score": v.linear_score, "quadratic_score": v.quadratic_score,
            "scale": v.scale, "threshold": threshold}


def build_result(v: TwoFocalValues | SharedValues, F: np.ndarray, request: Request,
                 solver: str = "") -> FocalResult:
    """The result of ``request`` for the kernel record ``v`` of ``F`` (batch or single).

    Raises InputError for a rank-1 F (no camera pair produces one)."""
    if F.ndim != 3:  # one F
        return single_result(v, F, request, solver)
    shared = isinstance(v, SharedValues)
    scores = _scores(v, (_SCORES_NEWSAM if request.method == "newsam" else _SCORES_STURM)
                     if shared else _SCORES_TWO, request.threshold)
    code = v.code
    bad = np.flatnonzero(code != OK)
    _raise_rank(code, F, v.scale, True, bad)
    est = {}
    for k in ("f",) if shared else ("f1", "f2"):
        x = getattr(v, k)
        x[bad] = np.nan
        est[k] = x
    sub = code[bad]
    n = len(code)
    diag = Diagnostics(message=_filled(MESSAGE, n, bad, sub), residual=v.residual,
                       configuration=_filled(CONFIGURATION, n, bad, sub), scores=scores)
    status = _filled(STATUS, n, bad, sub)
    if shared:
        return FocalResult(f1=est["f"], f2=est["f"], f=est["f"], status=status,
                           diagnostics=diag, F=F, method=request.method)
    return FocalResult(f1=est["f1"], f2=est["f2"], status=status, diagnostics=diag, F=F,
                       method=request.method)


def single_result(v: TwoFocalValues | SharedValues, F: np.ndarray, request: Request,
                  solver: str = "") -> FocalResult:
    """The result of ``request`` for the kernel record ``v`` of one F (floats).

    Raises InputError for a rank-1 F."""
    shared = request.shared_focal
    code = int(v.code)
    if code == OK:
        status, config, msg = _OK_STATUS, None, _summary(v, request.method, solver, shared)
    else:
        if code == RANK1:
            _raise_rank(code, F, v.scale, False)
        status, config, msg = OUTCOMES[code]
        detail = _detail(code, v, request.threshold)
        msg = f"{request.method}: {msg}" + (f" ({detail})" if detail else "")
    scores = _scores(v, (_SCORES_NEWSAM if request.method == "newsam" else _SCORES_STURM)
                     if shared else _SCORES_TWO, request.threshold)
    diag = _diagnostics(msg, config, _singular_values(v.singular_values), None,
                        float(v.residual), scores)
    if shared:
        f = float(v.f) if code == OK else None
        return _focal(f, f, status, diag, f, None, None, None, None, F, request.method)
    ok = code == OK
    return _focal(float(v.f1) if ok else None, float(v.f2) if ok else None, status, diag,
                  None, None, None, None, None, F, request.method)
