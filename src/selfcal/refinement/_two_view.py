"""Two-view bundle adjustment with the points eliminated in closed form.

For two views the maximum-likelihood problem over intrinsics, pose and N points reduces
exactly to a problem over the cameras alone: the minimum over a point ``X`` of the
reprojection error ``|pi(P1 X) - x1|^2 + |pi(P2 X) - x2|^2`` is the squared distance in R^4
from ``(x1, x2)`` to the epipolar variety ``{(y1, y2): y2^T F y1 = 0}`` of the cameras'
fundamental matrix ``F`` (every pair on it is the image of some, possibly infinite, point).
That distance is computed by the iterated first-order correction (Sampson's correction
repeated to convergence; Lindstrom 2010), vectorized over the correspondences.

Each correspondence gives one *signed* residual, ``e = n^T (y - y_hat)`` with ``n`` the unit
normal of the variety at the corrected pair ``y_hat``. Its derivative with respect to any
parameter ``c`` of F follows from the envelope theorem (Lagrangian of the correction):
``de/dc = (x2_hat^T dF/dc x1_hat) / |grad_y g(y_hat)|`` with ``g(y) = y2^T F y1``. The rows
``de_j/dc`` are the rows of the point-eliminated Jacobian: ``J^T J`` equals the Schur
complement ``U - W V^-1 W^T`` of the full bundle adjustment, so the covariance computed here
is the same as the full one (a test checks both against each other).

Parameters ``c = [theta | w | a]``: the intrinsics of :class:`~._bundle.IntrinsicsModel`, the
rotation ``R = exp(hat(w)) R0`` and the unit translation ``t = (t0 + B a) / |t0 + B a|``
(the gauge: camera 1 at the origin, ``|t| = 1``).

References
----------
.. [1] P. Lindstrom, "Triangulation made easy", CVPR 2010.
.. [2] R. Hartley, A. Zisserman, "Multiple View Geometry in Computer Vision", 2nd ed., 2004,
   sections 4.2.6 (Sampson error) and 12.5 (optimal triangulation).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from ..geometry import hat
from ._bundle import SINGULAR_RELATIVE_EIGENVALUE, IntrinsicsModel, exp_so3, orthonormal_complement

#: Iterations of the first-order correction; it converges quadratically: 3 reach the
#: rounding level (1e-13 px) for inliers, and leave at most ~1e-3 px on gross outliers.
CORRECTION_ITERATIONS = 3


def _kinv_partials(k: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``K^-1`` and its partial derivatives with respect to ``(fx, fy, cx, cy)`` (4, 3, 3)."""
    fx, fy, cx, cy = k
    Ki = np.array([[1.0 / fx, 0.0, -cx / fx], [0.0, 1.0 / fy, -cy / fy], [0.0, 0.0, 1.0]])
    d = np.zeros((4, 3, 3))
    d[0, 0, 0] = -1.0 / fx**2
    d[0, 0, 2] = cx / fx**2
    d[1, 1, 1] = -1.0 / fy**2
    d[1, 1, 2] = cy / fy**2
    d[2, 0, 2] = -1.0 / fx
    d[3, 1, 2] = -1.0 / fy
    return Ki, d


def optimal_correction(F: np.ndarray, x1: np.ndarray, x2: np.ndarray,
                       iterations: int = CORRECTION_ITERATIONS
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Nearest pair on the epipolar variety of ``F`` to each ``(x1, x2)``.

    Returns ``(x1_hat, x2_hat, e, grad_norm)``: the corrected pixels (N, 2), the signed
    distance ``e`` (N,) in pixels (``|e|`` is the two-view geometric error, the square root of
    the minimum over X of the reprojection error) and ``|grad_y g(y_hat)|``.

    Each iteration linearizes ``g(y) = y2^T F y1`` at the current corrected pair and projects
    the observation onto the linearized constraint (the first iteration is Sampson's
    correction); written out per component, because this runs at every cost evaluation.
    """
    (f00, f01, f02), (f10, f11, f12), (f20, f21, f22) = F.tolist()
    ax, ay = x1[:, 0], x1[:, 1]
    bx, by = x2[:, 0], x2[:, 1]
    px, py, qx, qy = ax, ay, bx, by  # current corrected pair
    for _ in range(iterations + 1):
        # gradient of g wrt y2: (F y1)_{1,2}; wrt y1: (F^T y2)_{1,2}
        l2x = f00 * px + f01 * py + f02
        l2y = f10 * px + f11 * py + f12
        l2z = f20 * px + f21 * py + f22
        l1x = f00 * qx + f10 * qy + f20
        l1y = f01 * qx + f11 * qy + f21
        g = qx * l2x + qy * l2y + l2z
        nn = l1x * l1x + l1y * l1y + l2x * l2x + l2y * l2y
        lin = g + l1x * (ax - px) + l1y * (ay - py) + l2x * (bx - qx) + l2y * (by - qy)
        if _ == iterations:
            break
        lam = np.divide(lin, nn, out=np.zeros_like(lin), where=nn > 0)
        px, py = ax - lam * l1x, ay - lam * l1y
        qx, qy = bx - lam * l2x, by - lam * l2y
    gn = np.sqrt(nn)
    e = np.divide(lin - g, gn, out=np.zeros_like(gn), where=gn > 0)
    return np.column_stack([px, py]), np.column_stack([qx, qy]), e, gn


@dataclass
class TwoViewProblem:
    """Reduced two-view problem over ``c = [theta | w (3) | a (2)]`` (module docstring)."""

    x1: np.ndarray
    x2: np.ndarray
    intr: IntrinsicsModel
    R0: np.ndarray
    t0: np.ndarray

    def __post_init__(self) -> None:
        self.t0 = self.t0 / np.linalg.norm(self.t0)
        self.Bt = orthonormal_complement(self.t0[None])[0]
        self.nt = self.intr.size
        self.n_params = self.nt + 5
        self._cache_key: bytes | None = None
        self._cache: tuple | None = None

    def x0(self) -> np.ndarray:
        return np.concatenate([self.intr.theta0, np.zeros(5)])

    def pose(self, c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        R, _ = exp_so3(c[None, self.nt:self.nt + 3])
        u = self.t0 + self.Bt @ c[self.nt + 3:]
        return R[0] @ self.R0, u / np.linalg.norm(u)

    def fundamental(self, c: np.ndarray, derivatives: bool = False):
        """``F = K2^-T [t]_x R K1^-1`` and, optionally, ``dF/dc`` as (9, n_params)."""
        nt = self.nt
        k = self.intr.values(c[:nt])
        A1, dA1 = _kinv_partials(k[0])
        A2, dA2 = _kinv_partials(k[1])
        dRw, Jl = exp_so3(c[None, nt:nt + 3])
        R = dRw[0] @ self.R0
        u = self.t0 + self.Bt @ c[nt + 3:]
        nu = np.linalg.norm(u)
        t = u / nu
        Tx = hat(t)
        E = Tx @ R
        F = A2.T @ E @ A1
        if not derivatives:
            return F
        dF = np.zeros((self.n_params, 3, 3))
        # intrinsics: through (fx, fy, cx, cy) of each view, then the affine model
        dk1 = np.einsum("ab,kbc->kac", A2.T @ E, dA1)  # wrt view 1's k (4, 3, 3)
        dk2 = np.einsum("kba,bc->kac", dA2, E @ A1)  # wrt view 2's k
        dF[:nt] = (np.einsum("kac,kp->pac", dk1, self.intr.A[0])
                   + np.einsum("kac,kp->pac", dk2, self.intr.A[1]))
        # rotation: dR/dw_k = hat(J_l e_k) R; translation through the sphere chart
        left, right = A2.T @ Tx, R @ A1
        dF[nt:nt + 3] = left @ hat(Jl[0].T) @ right
        dt = (np.eye(3) - np.outer(t, t)) @ self.Bt / nu
        dF[nt + 3:] = A2.T @ hat(dt.T) @ right
        return F, dF.reshape(self.n_params, 9).T

    def _evaluate(self, c: np.ndarray):
        key = c.tobytes()
        if key != self._cache_key:
            F = self.fundamental(c)
            y1, y2, e, gn = optimal_correction(F, self.x1, self.x2)
            self._cache_key = key
            self._cache = (F, y1, y2, e, gn)
        assert self._cache is not None
        return self._cache

    def residuals(self, c: np.ndarray) -> np.ndarray:
        return self._evaluate(c)[3]

    def jacobian(self, c: np.ndarray) -> np.ndarray:
        _, y1, y2, _, gn = self._evaluate(c)
        _, dF = self.fundamental(c, derivatives=True)
        h1 = np.column_stack([y1, np.ones(len(y1))])
        h2 = np.column_stack([y2, np.ones(len(y2))])
        G = (h2[:, :, None] * h1[:, None, :]).reshape(len(h1), 9)
        safe = np.where(gn > 0, gn, 1.0)
        return (G @ dF) / safe[:, None]

    def corrected(self, c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        _, y1, y2, _, _ = self._evaluate(c)
        return y1, y2

    def with_points(self, keep: np.ndarray, c: np.ndarray) -> tuple[TwoViewProblem, np.ndarray]:
        """The problem on the correspondences ``keep``, restarted at ``c``."""
        R, t = self.pose(c)
        intr = self.intr.at(c[:self.nt].copy())
        p = TwoViewProblem(self.x1[keep], self.x2[keep], intr, R, t)
        return p, p.x0()


@dataclass(frozen=True)
class TwoViewSolution:
    c: np.ndarray
    residuals: np.ndarray  # (N,) signed geometric errors at c
    cost: float
    initial_cost: float
    nfev: int
    status: int
    message: str


def solve_two_view(problem: TwoViewProblem, c0: np.ndarray, *, loss: str = "linear",
                   f_scale: float = 1.0, max_nfev: int = 100, tol: float = 1e-10
                   ) -> TwoViewSolution:
    """Minimize the (robustified) geometric error with ``least_squares`` (TRF, exact)."""
    r0 = problem.residuals(c0)
    res = least_squares(problem.residuals, c0, jac=problem.jacobian, method="trf",
                        x_scale="jac", loss=loss, f_scale=f_scale, tr_solver="exact",
                        max_nfev=max_nfev, ftol=tol, xtol=tol, gtol=tol)
    r = problem.residuals(res.x)
    return TwoViewSolution(res.x, r.copy(), float(0.5 * r @ r), float(0.5 * r0 @ r0),
                           int(res.nfev), int(res.status), str(res.message))


def covariance_two_view(problem: TwoViewProblem, c: np.ndarray
                        ) -> tuple[np.ndarray, float, int, float, bool]:
    """``(cov, sigma, dof, condition, singular)`` of ``c`` from the reduced ``J^T J``.

    ``sigma^2 = sum e^2 / (N - n)``: ``m - n`` of the full problem is ``4N - (3N + n)``.
    """

    J = problem.jacobian(c)
    e = problem.residuals(c)
    dof = len(e) - problem.n_params
    sigma = float(np.sqrt(e @ e / dof)) if dof > 0 else float("nan")
    H = J.T @ J
    d = np.sqrt(np.clip(np.diag(H), 1e-300, None))
    Hs = H / np.outer(d, d)
    lam, Q = np.linalg.eigh(Hs)
    lmax = max(lam[-1], 1e-300)
    floor = lmax * SINGULAR_RELATIVE_EIGENVALUE
    singular = bool(lam[0] <= floor)
    inv = (Q / np.maximum(lam, floor)) @ Q.T / np.outer(d, d)
    cond = float(lmax / lam[0]) if lam[0] > 0 else float("inf")
    cov = inv * (sigma**2 if np.isfinite(sigma) else np.inf)
    return cov, sigma, dof, cond, singular
