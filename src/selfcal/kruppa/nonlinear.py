"""The classical nonlinear Kruppa equations (eq. 8/10 with the scale eliminated), solved for
``K`` by ``scipy.optimize.least_squares`` from several starts."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from ..geometry import vec_from_sym
from .equations import kruppa_parts

__all__: list[str] = []

_WEIGHT = np.array([1.0, 1.0, np.sqrt(2.0)])
#: Smallest accepted singular-value ratio of ``K'`` (preconditioned), see ``converged``.
MIN_K_CONDITION = 1e-4


def params_from_intrinsics(K: np.ndarray) -> np.ndarray:
    K = K / K[2, 2]
    return np.array([K[0, 0], K[1, 1], K[0, 1], K[0, 2], K[1, 2]])


def intrinsics_from_params(p: np.ndarray) -> np.ndarray:
    fx, fy, s, cx, cy = p
    return np.array([[fx, s, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class NonlinearRun:
    start: str
    K: np.ndarray  # in the preconditioned coordinates, K33 = 1, positive diagonal
    cost: float  # sqrt(mean squared residual)
    status: int  # least_squares status (> 0: converged)
    nfev: int
    jacobian_singular_values: np.ndarray

    @property
    def converged(self) -> bool:
        """least_squares converged to a finite, non-degenerate K.

        The scale-free residuals also vanish on singular DIACs (``K`` of rank < 3, e.g.
        ``w = x x^T``): runs whose ``K`` has a singular-value ratio below ``MIN_K_CONDITION``
        are not solutions of the calibration problem and count as not converged.
        """
        if self.status <= 0 or not np.all(np.isfinite(self.K)):
            return False
        s = np.linalg.svd(self.K, compute_uv=False)
        return bool(s[-1] > MIN_K_CONDITION * s[0])


class KruppaResiduals:
    """Scale-free residuals ``a/|a| - b/|b|`` per F (``a``: ``U^T F w F^T U``, ``b``:
    ``U^T e^ w e^T U``, as (1,1), (2,2), sqrt(2) (1,2) entries) for ``w = K K^T``."""

    def __init__(self, Fps: Sequence[np.ndarray]):
        parts = [kruppa_parts(F) for F in Fps]
        self.P = np.stack([p for p, _ in parts])  # (n, 3, 6)
        self.Q = np.stack([q for _, q in parts])

    def __call__(self, p: np.ndarray) -> np.ndarray:
        K = intrinsics_from_params(p)
        v = vec_from_sym(K @ K.T)
        a = (self.P @ v) * _WEIGHT
        b = (self.Q @ v) * _WEIGHT
        na = np.linalg.norm(a, axis=1, keepdims=True)
        nb = np.linalg.norm(b, axis=1, keepdims=True)
        with np.errstate(invalid="ignore", divide="ignore"):
            r = a / na - b / nb
        r[~np.isfinite(r)] = 1.0
        return r.ravel()


def solve_nonlinear(Fps: Sequence[np.ndarray], starts: Sequence[tuple[str, np.ndarray]],
                    max_nfev: int = 2000) -> list[NonlinearRun]:
    """Run Levenberg-Marquardt from every start (``K`` in preconditioned coordinates)."""
    fun = KruppaResiduals(Fps)
    runs = []
    for name, K0 in starts:
        p0 = params_from_intrinsics(K0)
        try:
            res = least_squares(fun, p0, method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15,
                                max_nfev=max_nfev)
            p, status, nfev, jac = res.x, int(res.status), int(res.nfev), res.jac
            r = res.fun
        except (ValueError, np.linalg.LinAlgError):
            p, status, nfev, jac = p0, -1, 0, np.zeros((1, 5))
            r = fun(p0)
        K = intrinsics_from_params(p)
        # fx or fy < 0 describe the same DIAC: return the positive-diagonal factor
        w = K @ K.T
        try:
            L = np.linalg.cholesky(np.eye(3)[::-1] @ w @ np.eye(3)[::-1])
            K = np.eye(3)[::-1] @ L @ np.eye(3)[::-1]
            K = K / K[2, 2]
        except np.linalg.LinAlgError:
            status = -1
        sv = np.linalg.svd(jac, compute_uv=False) if jac.size else np.zeros(5)
        runs.append(NonlinearRun(name, K, float(np.sqrt(np.mean(r**2))), status, nfev, sv))
    return runs
