"""Newsam et al.'s two-focal algorithm run literally (``solver="svd"``): LAPACK SVD of the
conditioned F, the matrix ``C`` and vector ``s`` of (26) assembled
(:func:`selfcal.focal.newsam.newsam_linear_system`) and ``C w = s`` solved; the degeneracy
scores and the classification are those of the closed form. A cross-check, ~10x slower."""

from __future__ import annotations

import numpy as np

from ._backend import NUMPY
from .batching import solve
from .classify import IMAG_1, IMAG_2, IMAG_12, OK, RANK1, Request, TwoFocalValues
from .conditioning import condition
from .inputs import FocalInputs
from .newsam import newsam_linear_system

__all__ = ["solve_literal"]


def solve_literal(inputs: FocalInputs, request: Request) -> TwoFocalValues:
    """The record of :func:`selfcal.focal.batching.solve` for ``inputs`` with the estimates
    of the literal SVD construction (floats for one F, with LAPACK's singular values)."""
    single = not inputs.batch
    Fb = inputs.F[None] if single else inputs.F
    p1, p2 = (np.asarray(p, dtype=np.float64) for p in (inputs.p1, inputs.p2))
    v = solve(FocalInputs(Fb, None, p1, p2, inputs.scale, False), request)
    n = len(Fb)
    s = inputs.scale
    top = np.abs(Fb).max(axis=(1, 2), keepdims=True)
    F9 = (Fb / np.where(top > 0, top, 1.0)).reshape(n, 9).T

    def col(p: np.ndarray, j: int) -> object:
        return float(p[j]) if p.ndim == 1 else p[:, j]

    with np.errstate(all="ignore"):
        A = np.stack(condition(NUMPY, tuple(F9), col(p1, 0), col(p1, 1), col(p2, 0),
                               col(p2, 1), s)[0], -1).reshape(-1, 3, 3)
        good = np.all(np.isfinite(A), axis=(1, 2)) & (v.code != RANK1)
        f1sq = np.full(n, np.nan)
        f2sq = np.full(n, np.nan)
        sv = np.full((n, 3), np.nan)
        if np.any(good):
            Ag = A[good] / np.linalg.norm(A[good][:, :, 2], axis=1)[:, None, None]
            sv[good] = np.linalg.svd(Ag, compute_uv=False)
            C, rhs = newsam_linear_system(A[good])
            w = np.full((len(C), 3), np.nan)
            solvable = np.abs(np.linalg.det(C)) > 0
            if np.any(solvable):
                w[solvable] = np.linalg.solve(C[solvable], rhs[solvable][..., None])[..., 0]
            f1sq[good] = 1.0 / (1.0 - w[:, 0])
            f2sq[good] = 1.0 + w[:, 1] / w[:, 2]
        ok1 = (f1sq > 0) & (f1sq < np.inf)
        ok2 = (f2sq > 0) & (f2sq < np.inf)
        imag = np.where(ok1, np.where(ok2, OK, IMAG_2), np.where(ok2, IMAG_1, IMAG_12))
        # the closed form's classification holds (module docstring): where it finds f^2 <= 0
        # the literal solve differs only by rounding near w = 1 (f -> infinity) and must
        # not turn that into a focal length (f ~ 5e10 px once)
        closed_imag = np.isin(v.code, (IMAG_1, IMAG_2, IMAG_12))
        code = np.where(closed_imag, v.code, np.where(v.code == OK, imag, v.code))
        ss = s * s
        f1sq = np.where(closed_imag, np.asarray(v.f1_squared) / ss, f1sq)
        f2sq = np.where(closed_imag, np.asarray(v.f2_squared) / ss, f2sq)
        out = v._replace(code=code.astype(np.int8), f1=s * np.sqrt(f1sq), f2=s * np.sqrt(f2sq),
                         f1_squared=f1sq * ss, f2_squared=f2sq * ss)
    if single:
        return TwoFocalValues(*(x[0].item() if isinstance(x, np.ndarray) else x for x in out)
                              )._replace(singular_values=sv[0])
    return out
