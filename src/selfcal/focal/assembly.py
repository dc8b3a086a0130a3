"""Result assembly: a kernel record (:mod:`selfcal.focal.classify`) becomes a
:class:`~selfcal.results.FocalResult` with its status, message and diagnostics."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from ..errors import InputError
from ..results import Diagnostics, FocalResult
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

__all__ = ["build_result"]

_SCORES_TWO = ("class_i", "class_ii", "factor_28", "factor_29", "det_C", "f1_squared",
               "f2_squared", "scale")
_SCORES_SHARED = ("shared_score", "translation", "class_i", "class_ii", "f_squared", "mu",
                  "mu_lo", "mu_hi", "quad_a", "quad_b", "quad_c", "linear", "linear_score",
                  "quadratic_score", "scale")
# each method's scores, in that order
_SCORES_NEWSAM = tuple(k for k in _SCORES_SHARED if k not in STURM_SCORES)
_SCORES_STURM = tuple(k for k in _SCORES_SHARED if k not in NEWSAM_SCORES)

O = Outcome


def _defaults(cls: type) -> dict[str, Any]:
    # _frozen skips __init__: a class that validates in __post_init__ must not take it
    if hasattr(cls, "__post_init__"):
        raise TypeError(f"{cls.__name__} has a __post_init__ that _frozen would skip")
    out = {}
    for f in dataclasses.fields(cls):
        if f.default is not dataclasses.MISSING:
            out[f.name] = f.default
    return out


_FOCAL_DEFAULTS = _defaults(FocalResult)
_DIAG_DEFAULTS = _defaults(Diagnostics)


def _frozen(cls: type, defaults: dict[str, Any], values: dict[str, Any]) -> Any:
    """``cls(**values)`` for a frozen dataclass without a ``__post_init__``, at a fifth of
    the cost (its ``__init__`` sets each field through ``object.__setattr__``): the same
    instance dict, fields without a given value at their defaults. ``values`` must hold
    every field whose default is a factory."""
    obj = object.__new__(cls)
    d = obj.__dict__
    d.update(defaults)
    d.update(values)
    return obj


def _raise_rank(code: Any, batch: bool) -> None:
    bad = np.flatnonzero(code == RANK1) if batch else ([0] if code == RANK1 else [])
    if len(bad):
        where = f" at indices {bad[:10].tolist()}" if batch else ""
        more = f" (and {len(bad) - 10} more)" if len(bad) > 10 else ""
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


def _summary(v: Any, method: str, solver: str) -> str:
    how = f"{method} ({solver})" if solver else method
    if isinstance(v, SharedValues):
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
    if keys is _SCORES_TWO:  # every field is set: one dict display (half the time)
        scores = {"class_i": v.class_i, "class_ii": v.class_ii, "factor_28": v.factor_28,
                  "factor_29": v.factor_29, "det_C": v.det_C, "f1_squared": v.f1_squared,
                  "f2_squared": v.f2_squared, "scale": v.scale}
    else:  # the other method's scores are None
        get = v.__getattribute__
        scores = {k: get(k) for k in keys}
        if any(x is None for x in scores.values()):
            scores = {k: x for k, x in scores.items() if x is not None}
    scores["threshold"] = threshold
    return scores


def build_result(v: TwoFocalValues | SharedValues, F: np.ndarray, request: Request,
                 solver: str = "") -> FocalResult:
    """The result of ``request`` for the kernel record ``v`` of ``F`` (batch or single).

    Raises InputError for a rank-1 F (no camera pair produces one)."""
    shared = isinstance(v, SharedValues)
    scores = _scores(v, (_SCORES_NEWSAM if request.method == "newsam" else _SCORES_STURM)
                     if shared else _SCORES_TWO, request.threshold)
    if F.ndim == 3:
        code = v.code
        _raise_rank(code, True)
        bad = np.flatnonzero(code != OK)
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
    code = int(v.code)
    if code == RANK1:
        _raise_rank(code, False)
    status, config, msg = OUTCOMES[code]
    if code == OK:
        msg = _summary(v, request.method, solver)
    else:
        detail = _detail(code, v, request.threshold)
        msg = f"{request.method}: {msg}" + (f" ({detail})" if detail else "")
    diag = _frozen(Diagnostics, _DIAG_DEFAULTS, {
        "message": msg, "configuration": config,
        "singular_values": np.array(v.singular_values, dtype=np.float64),
        "residual": float(v.residual), "scores": scores})
    if shared:
        f = float(v.f) if code == OK else None
        return _frozen(FocalResult, _FOCAL_DEFAULTS, {
            "f1": f, "f2": f, "f": f, "status": status, "diagnostics": diag, "F": F,
            "method": request.method})
    ok = code == OK
    return _frozen(FocalResult, _FOCAL_DEFAULTS, {
        "f1": float(v.f1) if ok else None, "f2": float(v.f2) if ok else None,
        "status": status, "diagnostics": diag, "F": F, "method": request.method})
