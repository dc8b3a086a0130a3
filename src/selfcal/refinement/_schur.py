"""Levenberg-Marquardt on the bundle-adjustment problem with the points eliminated by the
Schur complement: the solver that scales to thousands of tracks.

Each iteration linearizes the (IRLS-weighted) residuals once, eliminates every point's 2x2 or
3x3 block from the damped normal equations, solves the reduced camera system (intrinsics and
poses, ``n_theta + 6 (V - 1) - 1`` unknowns, dense) and back-substitutes the points. The
reduced matrix is assembled from observation pairs of the same point, so memory follows the
number of observations and of cameras, never ``points x cameras``. Same minimum and same
parameterization as :func:`~._bundle.solve` (:class:`~._bundle.Problem`); robust losses are
the least-squares names, applied per residual coordinate by iteratively reweighted least
squares (the weights ``rho'`` at the current residuals).

References: B. Triggs, P. McLauchlan, R. Hartley, A. Fitzgibbon, "Bundle adjustment - a
modern synthesis", 2000, sections 4.3 (damping) and 6.1 (the reduced camera system).
"""

from __future__ import annotations

import numpy as np

from ._bundle import Problem, Solution, loss_weights, rho

#: Initial damping, relative to the diagonal of the normal matrix (Marquardt scaling).
INITIAL_DAMPING = 1e-4
#: Damping bounds: below, Gauss-Newton; above, the step is negligible and the solve stops.
MIN_DAMPING = 1e-12
MAX_DAMPING = 1e12
#: Gauss-Newton iterations on the points alone after every accepted camera step.
POINT_ITERATIONS = 1


def robust_cost(r: np.ndarray, loss: str, f_scale: float) -> float:
    """``0.5 sum f_scale^2 rho((r / f_scale)^2)`` with least_squares' loss ``rho``."""
    if loss == "linear":
        return float(0.5 * np.sum(r * r))
    return float(0.5 * f_scale**2 * np.sum(rho((r / f_scale) ** 2, loss)))


class _Layout:
    """Index arrays of one problem: each observation's camera columns and its pairs with the
    other observations of the same point."""

    def __init__(self, p: Problem) -> None:
        nt = p.intr.size
        M = len(p.view)
        self.nc = p.point_off
        self.cols = np.concatenate([np.broadcast_to(np.arange(nt), (M, nt)),
                                    p.pose_cols[p.view]], axis=1)  # (M, nt + 6)
        self.valid = self.cols >= 0
        self.safe = np.where(self.valid, self.cols, 0)
        order = np.argsort(p.point, kind="stable")
        counts = np.bincount(p.point, minlength=p.num_points)
        starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
        # every ordered pair (a, b) of observations of one point, a == b included
        rep = np.repeat(counts, counts)  # per sorted observation: its point's length
        first = np.repeat(starts, counts)
        a = np.repeat(order, rep)
        offs = np.arange(len(a)) - np.repeat(np.cumsum(rep) - rep, rep)
        b = order[np.repeat(first, rep) + offs]
        # the reduced matrix is symmetric: the pairs a < b and their transposes, plus a == b
        upper = a < b
        self.pair_a, self.pair_b = a[upper], b[upper]


def _sum_by(index: np.ndarray, values: np.ndarray, n: int) -> np.ndarray:
    """``out[k] = sum of values[index == k]`` for (M, ...) values (bincount per entry)."""
    flat = values.reshape(len(values), -1)
    out = np.empty((n, flat.shape[1]))
    for c in range(flat.shape[1]):
        out[:, c] = np.bincount(index, weights=flat[:, c], minlength=n)
    return out.reshape((n, *values.shape[1:]))


def _scatter_square(nc: int, cols: np.ndarray, valid: np.ndarray, blocks: np.ndarray,
                    cols2: np.ndarray | None = None, valid2: np.ndarray | None = None
                    ) -> np.ndarray:
    """Dense (nc, nc) sum of the (k, k) ``blocks`` placed at ``(cols, cols2)``."""
    cols2 = cols if cols2 is None else cols2
    valid2 = valid if valid2 is None else valid2
    idx = cols[:, :, None] * nc + cols2[:, None, :]
    ok = valid[:, :, None] & valid2[:, None, :]
    flat = np.bincount(idx[ok], weights=blocks[ok], minlength=nc * nc)
    return flat.reshape(nc, nc)


class _Normal:
    """The (IRLS-weighted) normal equations at one linearization, in blocks."""

    def __init__(self, p: Problem, lay: _Layout, x: np.ndarray, r: np.ndarray, loss: str,
                 f_scale: float) -> None:
        N = p.num_points
        rr = r.reshape(-1, 2)
        w = loss_weights(rr, loss, f_scale)
        Jt, Jp, Jx = p.blocks(x)
        Jc = np.concatenate([Jt, Jp], axis=2)  # (M, 2, nt + 6), columns lay.cols
        wJc = Jc * w[:, :, None]
        wJx = Jx * w[:, :, None]
        self.U = _scatter_square(lay.nc, lay.safe, lay.valid,
                                 np.einsum("mri,mrj->mij", wJc, Jc))
        self.gc = np.bincount(lay.safe[lay.valid],
                              weights=np.einsum("mri,mr->mi", wJc, rr)[lay.valid],
                              minlength=lay.nc)
        self.V = _sum_by(p.point, np.einsum("mri,mrj->mij", wJx, Jx), N)
        self.gx = _sum_by(p.point, np.einsum("mri,mr->mi", wJx, rr), N)
        self.E = np.einsum("mri,mrj->mij", wJc, Jx)  # (M, nt + 6, pd): W per observation
        self.dU = np.diag(self.U).copy()
        self.dV = np.diagonal(self.V, axis1=1, axis2=2).copy()

    def step(self, p: Problem, lay: _Layout, lam: float) -> np.ndarray | None:
        """The damped Gauss-Newton step (cameras, then points), None when singular."""
        pd = p.pdim
        point = p.point
        E = self.E
        # Marquardt damping on the diagonals (relative: an absolute floor would bias the
        # step along the weakly determined directions, such as f along an orbit)
        Vd = self.V + (lam * self.dV + 1e-300)[:, :, None] * np.eye(pd)
        Vi = np.linalg.inv(Vd)
        Ud = self.U + np.diag(lam * self.dU + 1e-300)
        a, b = lay.pair_a, lay.pair_b
        EV = E @ Vi[point]  # (M, nt + 6, pd)
        off = _scatter_square(lay.nc, lay.safe[a], lay.valid[a],
                              EV[a] @ E[b].transpose(0, 2, 1), lay.safe[b], lay.valid[b])
        same = _scatter_square(lay.nc, lay.safe, lay.valid, EV @ E.transpose(0, 2, 1))
        S = Ud - same - off - off.T
        Vg = np.einsum("npq,nq->np", Vi, self.gx)
        rhs = self.gc - np.bincount(lay.safe[lay.valid],
                                    weights=np.einsum("mip,mp->mi", E, Vg[point])[lay.valid],
                                    minlength=lay.nc)
        # Jacobi scaling: the camera parameters differ in units by orders of magnitude
        d = np.sqrt(np.maximum(np.diag(S), 1e-300))
        try:
            # a parameter without effect (a zero diagonal) overflows: the caller rejects a
            # non-finite step and damps more
            with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
                dc = -np.linalg.solve(0.5 * (S + S.T) / np.outer(d, d), rhs / d) / d
        except np.linalg.LinAlgError:
            return None
        # back-substitution: dx_j = -V_j^-1 (g_j + W_j^T dc)
        wt = np.einsum("mip,mi->mp", E, np.where(lay.valid, dc[lay.safe], 0.0))
        dx = -np.einsum("npq,nq->np", Vi, self.gx + _sum_by(point, wt, p.num_points))
        return np.concatenate([dc, dx.ravel()])


def _point_costs(p: Problem, r: np.ndarray, loss: str, f_scale: float) -> np.ndarray:
    """Robust cost of each point's observations (per residual coordinate, summed)."""
    rr = r.reshape(-1, 2)
    c = f_scale**2 * np.sum(rho((rr / f_scale) ** 2, loss), axis=1)
    return np.bincount(p.point, weights=c, minlength=p.num_points)


def refine_points(p: Problem, x: np.ndarray, r: np.ndarray, loss: str, f_scale: float,
                  iterations: int = POINT_ITERATIONS) -> tuple[np.ndarray, np.ndarray]:
    """A few Gauss-Newton iterations on every point with the cameras fixed (each point's
    step kept only where it lowers that point's cost): the embedded point iterations that
    make a joint step behave like variable projection in long, curved valleys."""
    nc, N, pd = p.point_off, p.num_points, p.pdim
    x = x.copy()
    cost = _point_costs(p, r, loss, f_scale)
    for _ in range(iterations):
        rr = r.reshape(-1, 2)
        w = loss_weights(rr, loss, f_scale)
        _, _, Jx = p.blocks(x)
        wJx = Jx * w[:, :, None]
        V = _sum_by(p.point, np.einsum("mri,mrj->mij", wJx, Jx), N)
        g = _sum_by(p.point, np.einsum("mri,mr->mi", wJx, rr), N)
        tr = np.trace(V, axis1=1, axis2=2)
        V += (1e-9 * tr + 1e-300)[:, None, None] * np.eye(pd)
        d = -np.linalg.solve(V, g[:, :, None])[:, :, 0]
        d[~np.all(np.isfinite(d), axis=1)] = 0.0  # a point with no finite step stays
        x_new = x.copy()
        x_new[nc:] += d.ravel()
        r_new = p.residuals(x_new)
        cost_new = _point_costs(p, r_new, loss, f_scale)
        better = cost_new < cost
        if not better.any():
            break
        keep = np.repeat(better, pd)
        x[nc:] = np.where(keep, x_new[nc:], x[nc:])
        r = p.residuals(x)
        cost = np.where(better, cost_new, cost)
    return x, r


def solve_schur(problem: Problem, x0: np.ndarray, *, loss: str = "linear",
                f_scale: float = 1.0, max_nfev: int = 100, tol: float = 1e-7) -> Solution:
    """Minimize the (robustified) reprojection error by Schur-complement Levenberg-Marquardt.

    The default ``tol`` stops where further decrease is far below the noise: a change of
    the cost by ``1e-7`` of itself moves the intrinsics by a negligible fraction of their
    standard deviation (the profile of f resolves ``0.5 sigma^2``, which is ``1 / dof`` of
    the cost). Stops when the relative decrease of the cost or the relative step falls below ``tol``
    (status 2; status 3 when the relative step falls below 1e-12), when the damping exceeds
    :data:`MAX_DAMPING` (status 4), or after ``max_nfev`` cost evaluations (status 0).
    """
    p = problem
    lay = _Layout(p)
    x = x0.copy()
    r = p.residuals(x)
    cost = robust_cost(r, loss, f_scale)
    initial = float(0.5 * r @ r)
    lam = INITIAL_DAMPING
    nfev, status, message = 1, 0, "the evaluation limit was reached"
    while nfev < max_nfev and not status:
        normal = _Normal(p, lay, x, r, loss, f_scale)
        while nfev < max_nfev:
            step = normal.step(p, lay, lam)
            if step is None or not np.all(np.isfinite(step)):  # singular at this damping
                lam *= 10.0
                if lam > MAX_DAMPING:
                    status, message = 4, "the damped reduced system stayed singular"
                    break
                continue
            x_new = x + step
            r_new = p.residuals(x_new)
            x_new, r_new = refine_points(p, x_new, r_new, loss, f_scale)
            nfev += 1
            cost_new = robust_cost(r_new, loss, f_scale)
            if np.isfinite(cost_new) and cost_new < cost:
                rel_drop = (cost - cost_new) / max(cost, 1e-300)
                rel_step = np.linalg.norm(step) / (np.linalg.norm(x) + tol)
                x, r, cost = x_new, r_new, cost_new
                lam = max(lam / 3.0, MIN_DAMPING)
                if rel_drop < tol:
                    status, message = 2, "the relative cost decrease fell below tol"
                elif rel_step < 1e-12:
                    status, message = 3, "the relative step fell below tol"
                break
            lam *= 4.0
            if lam > MAX_DAMPING:
                status, message = 4, "no step decreases the cost (damping at its bound)"
                break
    return Solution(x, r.reshape(-1, 2), float(0.5 * r @ r), initial, nfev, status, message)
