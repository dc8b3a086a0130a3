"""The bundle-adjustment core: parameterization, residuals, analytic sparse Jacobian, the solve
with :func:`scipy.optimize.least_squares` and the Schur-complement covariance.

Everything here is private and unvalidated; :mod:`selfcal.refinement.calibration` checks the
input and builds the problem.

Parameterization (the minimal gauge)
------------------------------------
``x = [theta | poses of views 1..V-1 | points]``

* ``theta``: the intrinsic parameters of the model (:data:`MODELS`); every view's
  ``(fx, fy, cx, cy) = A_v theta + b_v`` is affine in ``theta`` (skew is fixed at 0).
* View 0 is the world frame (``R_0 = I``, ``t_0 = 0``) and carries no parameters. View ``v``
  has a rotation ``R_v = exp(hat(w_v)) R0_v`` (3 parameters, exact left Jacobian of SO(3)) and,
  unless the motion is a pure rotation, a translation: 3 free parameters, except for the
  *scale view* ``s`` whose translation lies on the unit sphere,
  ``t_s = (t0_s + B a) / |t0_s + B a|`` with ``B`` a basis of the tangent plane at the unit
  ``t0_s`` (2 parameters). That fixes the seven-dimensional gauge of a calibrated
  reconstruction (rotation, translation and scale of the world) exactly.
* Points are homogeneous 4-vectors ``X_j = X0_j + B_j d_j`` with ``X0_j`` of unit norm and
  ``B_j`` an orthonormal basis of its orthogonal complement (3 parameters). The projection is
  invariant to the scale of ``X_j``, so this chart is exact, never singular and covers points
  at infinity (small parallax, distant points). For a pure rotation the points are ray
  directions ``X_j = (d_j, 0)`` with ``d_j = d0_j + B_j e_j`` (2 parameters).

Residuals are ``projection - observation`` in pixels, two per observation.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
import scipy.sparse
from scipy.optimize import least_squares

from ..geometry import hat

MODELS = ("f", "f1f2", "f+pp", "full", "f+k1", "f+k1k2")

#: Smallest eigenvalue, relative to the largest, that the (Jacobi-scaled) Schur complement may
#: have before the intrinsics are declared undetermined by the data.
SINGULAR_RELATIVE_EIGENVALUE = 1e-14
#: Smallest |depth| (in units of the homogeneous chart) used in a projection.
MIN_DEPTH = 1e-12
#: Up to this many parameters the trust-region steps are solved exactly on the dense
#: Jacobian (faster and more accurate for small problems); beyond, LSMR on the sparse one.
DENSE_MAX_PARAMETERS = 250


@dataclass(frozen=True)
class IntrinsicsModel:
    """``(fx, fy, cx, cy)`` of view ``v`` is ``A[v] @ theta + b[v]``."""

    name: str
    names: tuple[str, ...]
    A: np.ndarray  # (V, 4, n_theta)
    b: np.ndarray  # (V, 4)
    theta0: np.ndarray  # (n_theta,)
    #: indices in theta of the radial coefficients (k1, k2) on the normalized radius, shared
    #: by every view (COLMAP's SIMPLE_RADIAL / RADIAL, OpenCV's k1, k2); empty: a pinhole
    radial: tuple[int, ...] = ()

    @property
    def size(self) -> int:
        return len(self.names)

    def at(self, theta: np.ndarray) -> IntrinsicsModel:
        """The same model started at ``theta``."""
        return replace(self, theta0=np.asarray(theta, dtype=np.float64))

    def radial_coefficients(self, theta: np.ndarray) -> tuple[float, float]:
        """``(k1, k2)`` at ``theta`` (zeros for what the model does not have)."""
        k = [float(theta[i]) for i in self.radial] + [0.0, 0.0]
        return k[0], k[1]

    def values(self, theta: np.ndarray) -> np.ndarray:
        """(V, 4) array of ``(fx, fy, cx, cy)``."""
        return np.einsum("vkp,p->vk", self.A, theta) + self.b

    def matrices(self, theta: np.ndarray) -> list[np.ndarray]:
        out = []
        for fx, fy, cx, cy in self.values(theta):
            out.append(np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]]))
        return out

    def focal_indices(self) -> list[int]:
        """Indices of the parameters that are focal lengths (the others are in pixels too)."""
        return [i for i, n in enumerate(self.names) if n.startswith("f")]


def intrinsics_model(model: str, Ks: list[np.ndarray],
                     distortion: tuple[float, float] = (0.0, 0.0)) -> IntrinsicsModel:
    """The affine map ``theta -> (fx, fy, cx, cy)`` per view for ``model``, started at ``Ks``.

    ``"f"``: one focal length ``fx = fy = f`` shared by all views, principal points fixed at
    each view's initial value; ``"f1f2"``: one focal length per view (named ``f1``, ``f2``,
    ...), principal points fixed; ``"f+pp"``: shared ``f`` and principal point ``(cx, cy)``;
    ``"full"``: shared ``fx``, ``fy``, ``cx``, ``cy`` (zero skew); ``"f+k1"``, ``"f+k1k2"``:
    shared ``f`` and radial distortion ``k1`` (``k2``) on the normalized radius, principal
    points fixed (COLMAP's SIMPLE_RADIAL and RADIAL), started at ``distortion`` ``(k1, k2)``.
    """
    V = len(Ks)
    fx0 = np.array([K[0, 0] for K in Ks])
    fy0 = np.array([K[1, 1] for K in Ks])
    cx0 = np.array([K[0, 2] for K in Ks])
    cy0 = np.array([K[1, 2] for K in Ks])
    f0 = 0.5 * (fx0 + fy0)
    if model == "f":
        A = np.zeros((V, 4, 1))
        A[:, 0, 0] = A[:, 1, 0] = 1.0
        b = np.stack([np.zeros(V), np.zeros(V), cx0, cy0], axis=1)
        return IntrinsicsModel(model, ("f",), A, b, np.array([f0.mean()]))
    if model == "f1f2":
        A = np.zeros((V, 4, V))
        for v in range(V):
            A[v, 0, v] = A[v, 1, v] = 1.0
        b = np.stack([np.zeros(V), np.zeros(V), cx0, cy0], axis=1)
        return IntrinsicsModel(model, tuple(f"f{v + 1}" for v in range(V)), A, b, f0.copy())
    if model == "f+pp":
        A = np.zeros((V, 4, 3))
        A[:, 0, 0] = A[:, 1, 0] = 1.0
        A[:, 2, 1] = A[:, 3, 2] = 1.0
        return IntrinsicsModel(model, ("f", "cx", "cy"), A, np.zeros((V, 4)),
                               np.array([f0.mean(), cx0.mean(), cy0.mean()]))
    if model in ("f+k1", "f+k1k2"):
        nk = 1 if model == "f+k1" else 2
        A = np.zeros((V, 4, 1 + nk))
        A[:, 0, 0] = A[:, 1, 0] = 1.0
        b = np.stack([np.zeros(V), np.zeros(V), cx0, cy0], axis=1)
        names = ("f", "k1", "k2")[:1 + nk]
        return IntrinsicsModel(model, names, A, b,
                               np.concatenate([[f0.mean()], distortion[:nk]]),
                               radial=tuple(range(1, 1 + nk)))
    if model == "full":
        A = np.tile(np.eye(4), (V, 1, 1))
        return IntrinsicsModel(model, ("fx", "fy", "cx", "cy"), A, np.zeros((V, 4)),
                               np.array([fx0.mean(), fy0.mean(), cx0.mean(), cy0.mean()]))
    raise ValueError(model)  # validated by the caller


def fixed_intrinsics(Ks: list[np.ndarray], radial: tuple[float, ...] = ()) -> IntrinsicsModel:
    """Every view's ``(fx, fy, cx, cy)`` held at ``Ks``: with no ``radial`` start the model
    has no free intrinsic (poses and points alone are adjusted: resection, profiles of a
    pinhole's focal length); with ``(k1,)`` or ``(k1, k2)`` those radial terms stay free
    (profiles of f in a radial model)."""
    b = np.array([[K[0, 0], K[1, 1], K[0, 2], K[1, 2]] for K in Ks], dtype=np.float64)
    nk = len(radial)
    return IntrinsicsModel("fixed", ("k1", "k2")[:nk], np.zeros((len(Ks), 4, nk)), b,
                           np.asarray(radial, dtype=np.float64), radial=tuple(range(nk)))


def safe_depth(z: np.ndarray) -> np.ndarray:
    """Depths bounded away from 0 (a point in a camera's focal plane, e.g. a wild outlier's
    initial triangulation, gets a huge but finite residual that the robust loss discards)."""
    return np.where(np.abs(z) < MIN_DEPTH, np.where(z < 0, -MIN_DEPTH, MIN_DEPTH), z)


def orthonormal_complement(X: np.ndarray) -> np.ndarray:
    """(N, d, d-1) orthonormal bases of the complements of the unit rows of ``X`` (N, d)."""
    d = X.shape[1]
    # Householder reflection mapping e_k (k = the largest |component|) to X: its other
    # columns span the orthogonal complement of X.
    k = np.argmax(np.abs(X), axis=1)
    sign = np.sign(X[np.arange(len(X)), k])
    sign[sign == 0] = 1.0
    e = np.zeros_like(X)
    e[np.arange(len(X)), k] = 1.0
    v = X * sign[:, None] - e
    nv = np.einsum("ij,ij->i", v, v)
    H = np.tile(np.eye(d), (len(X), 1, 1))
    ok = nv > 1e-300
    H[ok] -= 2.0 * v[ok, :, None] * v[ok, None, :] / nv[ok, None, None]
    cols = np.ones((len(X), d), dtype=bool)
    cols[np.arange(len(X)), k] = False
    return H.transpose(0, 2, 1)[cols].reshape(len(X), d - 1, d).transpose(0, 2, 1)


def exp_so3(w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Batched ``exp(hat(w))`` and the left Jacobian ``J_l(w)``, both (V, 3, 3)."""
    theta = np.linalg.norm(w, axis=1)
    Wh = hat(w)
    W2 = Wh @ Wh
    small = theta < 1e-6
    ts = np.where(small, 1.0, theta)
    a = np.where(small, 1.0 - theta**2 / 6.0, np.sin(ts) / ts)
    b = np.where(small, 0.5 - theta**2 / 24.0, (1.0 - np.cos(ts)) / ts**2)
    c = np.where(small, 1.0 / 6.0 - theta**2 / 120.0, (ts - np.sin(ts)) / ts**3)
    eye = np.eye(3)
    R = eye + a[:, None, None] * Wh + b[:, None, None] * W2
    J = eye + b[:, None, None] * Wh + c[:, None, None] * W2
    return R, J


@dataclass
class Problem:
    """A bundle-adjustment problem in the minimal gauge (see the module docstring)."""

    view: np.ndarray  # (M,) view index of each observation
    point: np.ndarray  # (M,) point index (0..N-1)
    xy: np.ndarray  # (M, 2) observed pixels
    intr: IntrinsicsModel
    R0: np.ndarray  # (V, 3, 3), R0[0] = I
    t0: np.ndarray  # (V, 3), t0[0] = 0; |t0[scale_view]| = 1 unless rotation-only
    X0: np.ndarray  # (N, 4) unit homogeneous points, or (N, 3) unit directions
    rotation_only: bool = False
    scale_view: int = 1
    # derived
    num_views: int = field(init=False)
    num_points: int = field(init=False)
    pdim: int = field(init=False)
    Bp: np.ndarray = field(init=False)
    Bt: np.ndarray = field(init=False)
    pose_cols: np.ndarray = field(init=False)  # (V, 6) column of each pose parameter or -1
    pose_off: int = field(init=False)
    point_off: int = field(init=False)
    n_params: int = field(init=False)

    def __post_init__(self) -> None:
        self.num_views = len(self.R0)
        self.num_points = len(self.X0)
        self.X0 = self.X0 / np.linalg.norm(self.X0, axis=1, keepdims=True)
        self.pdim = 2 if self.rotation_only else 3
        self.Bp = orthonormal_complement(self.X0)
        self.pose_cols = -np.ones((self.num_views, 6), dtype=np.int64)
        col = self.intr.size
        self.pose_off = col
        if not self.rotation_only:
            ts = self.t0[self.scale_view]
            self.t0 = self.t0.copy()
            self.t0[self.scale_view] = ts / np.linalg.norm(ts)
            self.Bt = orthonormal_complement(self.t0[self.scale_view][None])[0]
        else:
            self.t0 = np.zeros_like(self.t0)
            self.Bt = np.zeros((3, 2))
        for v in range(1, self.num_views):
            if self.rotation_only:
                k = 3
            else:
                k = 5 if v == self.scale_view else 6
            self.pose_cols[v, :k] = np.arange(col, col + k)
            col += k
        self.point_off = col
        self.n_params = col + self.pdim * self.num_points
        self._pattern()

    # ----------------------------------------------------------------------------------------
    def _pattern(self) -> None:
        """CSR structure of the Jacobian: per observation, two rows with the same columns."""
        M = len(self.view)
        nt = self.intr.size
        width = nt + 6 + self.pdim
        cols = np.empty((M, width), dtype=np.int64)
        cols[:, :nt] = np.arange(nt)
        cols[:, nt:nt + 6] = self.pose_cols[self.view]
        cols[:, nt + 6:] = self.point_off + self.pdim * self.point[:, None] + np.arange(self.pdim)
        valid = cols >= 0
        rows_valid = np.repeat(valid, 2, axis=0)
        self._rows_valid = rows_valid
        self._indices = np.repeat(cols, 2, axis=0)[rows_valid]
        counts = rows_valid.sum(axis=1)
        self._indptr = np.concatenate([[0], np.cumsum(counts)])
        self._width = width

    def x0(self) -> np.ndarray:
        x = np.zeros(self.n_params)
        x[:self.intr.size] = self.intr.theta0
        return x

    def sparsity(self) -> scipy.sparse.csr_matrix:
        """The Jacobian's structure (for ``jac_sparsity`` with finite differences)."""
        data = np.ones(len(self._indices))
        return scipy.sparse.csr_matrix(
            (data, self._indices, self._indptr), shape=(2 * len(self.view), self.n_params))

    # ----------------------------------------------------------------------------------------
    def decode(self, x: np.ndarray) -> dict[str, np.ndarray]:
        """Intrinsics (V, 4), poses and points (with their chart derivatives) at ``x``."""
        nt = self.intr.size
        V = self.num_views
        theta = x[:nt]
        w = np.zeros((V, 3))
        t = self.t0.copy()
        dt = np.zeros((V, 3, 3))
        for v in range(1, V):
            c = self.pose_cols[v]
            w[v] = x[c[:3]]
            if self.rotation_only:
                continue
            if v == self.scale_view:
                u = self.t0[v] + self.Bt @ x[c[3:5]]
                nu = np.linalg.norm(u)
                t[v] = u / nu
                dt[v, :, :2] = (np.eye(3) - np.outer(t[v], t[v])) @ self.Bt / nu
            else:
                t[v] = self.t0[v] + x[c[3:6]]
                dt[v] = np.eye(3)
        dR, Jl = exp_so3(w)
        R = dR @ self.R0
        d = x[self.point_off:].reshape(self.num_points, self.pdim)
        X = self.X0 + np.einsum("nij,nj->ni", self.Bp, d)
        if self.rotation_only:
            X = np.concatenate([X, np.zeros((self.num_points, 1))], axis=1)
        return {"theta": theta, "k": self.intr.values(theta), "R": R, "t": t, "Jl": Jl,
                "dt": dt, "X": X}

    def _project(self, s: dict[str, np.ndarray]) -> tuple[np.ndarray, ...]:
        v, j = self.view, self.point
        X = s["X"][j]
        RX = np.einsum("mij,mj->mi", s["R"][v], X[:, :3])
        Y = RX + X[:, 3:] * s["t"][v]
        return X, RX, Y

    def residuals(self, x: np.ndarray) -> np.ndarray:
        s = self.decode(x)
        _, _, Y = self._project(s)
        k = s["k"][self.view]
        z = safe_depth(Y[:, 2])
        n = Y[:, :2] / z[:, None]
        if self.intr.radial:
            k1, k2 = self.intr.radial_coefficients(s["theta"])
            r2 = np.sum(n * n, axis=1)
            n = n * (1.0 + k1 * r2 + k2 * r2 * r2)[:, None]
        pred = np.stack([k[:, 0] * n[:, 0] + k[:, 2], k[:, 1] * n[:, 1] + k[:, 3]], 1)
        return (pred - self.xy).ravel()

    def blocks(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per-observation dense Jacobian blocks: intrinsics (M, 2, nt), pose (M, 2, 6) and
        point (M, 2, pdim)."""
        s = self.decode(x)
        v, j = self.view, self.point
        X, RX, Y = self._project(s)
        k = s["k"][v]
        iz = 1.0 / safe_depth(Y[:, 2])
        n = Y[:, :2] * iz[:, None]
        M = len(v)
        # d n / d Y for the normalized point n = (Y_x, Y_y) / Y_z
        dn = np.zeros((M, 2, 3))
        dn[:, 0, 0] = dn[:, 1, 1] = iz
        dn[:, 0, 2] = -n[:, 0] * iz
        dn[:, 1, 2] = -n[:, 1] * iz
        radial = bool(self.intr.radial)
        if radial:
            # distorted u = n (1 + k1 r^2 + k2 r^4): du/dn = d I + 2 (k1 + 2 k2 r^2) n n^T
            k1, k2 = self.intr.radial_coefficients(s["theta"])
            r2 = np.sum(n * n, axis=1)
            d = 1.0 + k1 * r2 + k2 * r2 * r2
            u = n * d[:, None]
            dudn = d[:, None, None] * np.eye(2) + (2.0 * (k1 + 2.0 * k2 * r2))[:, None, None] \
                * np.einsum("mi,mj->mij", n, n)
            dn = dudn @ dn
        else:
            u = n
        # d pred / d (fx, fy, cx, cy)
        dk = np.zeros((M, 2, 4))
        dk[:, 0, 0] = u[:, 0]
        dk[:, 1, 1] = u[:, 1]
        dk[:, 0, 2] = 1.0
        dk[:, 1, 3] = 1.0
        Jt = dk @ self.intr.A[v]
        if radial:
            # d pred / d k1 = f r^2 n, d pred / d k2 = f r^4 n
            fk = k[:, :2] * n
            for power, idx in enumerate(self.intr.radial, start=1):
                Jt[:, :, idx] += fk * (r2**power)[:, None]
        # d pred / d Y
        dY = k[:, :2, None] * dn
        # d Y / d pose: rotation -hat(R X) J_l, translation X_4 dt
        dpose = np.zeros((M, 3, 6))
        dpose[:, :, :3] = -hat(RX) @ s["Jl"][v]
        if not self.rotation_only:
            dpose[:, :, 3:] = X[:, 3, None, None] * s["dt"][v]
        Jp = dY @ dpose
        # d Y / d point = [R | t] B
        P = np.concatenate([s["R"][v], s["t"][v][:, :, None]], axis=2)  # (M, 3, 4)
        B = self.Bp[j]
        if self.rotation_only:
            dX = np.einsum("mij,mjk->mik", P[:, :, :3], B)
        else:
            dX = np.einsum("mij,mjk->mik", P, B)
        Jx = dY @ dX
        return Jt, Jp, Jx

    def jacobian(self, x: np.ndarray) -> scipy.sparse.csr_matrix:
        Jt, Jp, Jx = self.blocks(x)
        full = np.concatenate([Jt, Jp, Jx], axis=2).reshape(-1, self._width)
        data = full[self._rows_valid]
        return scipy.sparse.csr_matrix(
            (data, self._indices, self._indptr), shape=(full.shape[0], self.n_params))

    # ----------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Solution:
    x: np.ndarray
    residuals: np.ndarray  # (M, 2) at x
    cost: float
    initial_cost: float
    nfev: int
    status: int
    message: str


def solve(problem: Problem, x0: np.ndarray, *, loss: str = "linear", f_scale: float = 1.0,
          max_nfev: int = 100, jac: str = "analytic", tol: float = 1e-10) -> Solution:
    """Minimize the (robustified) reprojection error with ``least_squares`` (TRF, sparse)."""
    dense = problem.n_params <= DENSE_MAX_PARAMETERS
    if jac == "analytic":
        jacobian = (lambda x: problem.jacobian(x).toarray()) if dense else problem.jacobian
        sparsity = None
    else:
        jacobian = jac
        sparsity = None if dense else problem.sparsity()
    r0 = problem.residuals(x0)
    res = least_squares(problem.residuals, x0, jac=jacobian, jac_sparsity=sparsity,
                        method="trf", x_scale="jac", loss=loss, f_scale=f_scale,
                        tr_solver="exact" if dense else "lsmr", max_nfev=max_nfev, ftol=tol,
                        xtol=tol, gtol=tol)
    return Solution(res.x, res.fun.reshape(-1, 2), float(0.5 * res.fun @ res.fun),
                    float(0.5 * r0 @ r0), int(res.nfev), int(res.status), str(res.message))


@dataclass(frozen=True)
class Covariance:
    """Covariance of the camera parameters (intrinsics then poses) with points eliminated."""

    camera: np.ndarray  # (nc, nc), sigma^2 S^-1
    sigma: float  # residual standard deviation per coordinate (dof-corrected)
    dof: int
    condition: float  # of the Jacobi-scaled Schur complement
    singular: bool

    def intrinsics(self, n: int) -> np.ndarray:
        return self.camera[:n, :n]


def covariance(problem: Problem, x: np.ndarray, residuals: np.ndarray | None = None
               ) -> Covariance:
    """Gauss-Newton covariance ``sigma^2 S^-1`` of the camera parameters at ``x``.

    ``S = U - W V^-1 W^T`` is the Schur complement of the point blocks ``V_j`` in the normal
    matrix ``J^T J`` (unweighted: the observations are the selected inliers), and
    ``sigma^2 = sum r^2 / (m - n)`` with ``m`` residuals and ``n`` parameters of the minimal
    gauge (points with fewer than two observations count neither way).
    """
    Jt, Jp, Jx = problem.blocks(x)
    r = problem.residuals(x) if residuals is None else residuals.ravel()
    nt = problem.intr.size
    nc = problem.point_off
    M = len(problem.view)
    # dense camera block per observation (M, 2, nc)
    Jc = np.zeros((M, 2, nc))
    Jc[:, :, :nt] = Jt
    pc = problem.pose_cols[problem.view]  # (M, 6)
    mi, ci = np.nonzero(pc >= 0)
    Jc[mi, :, pc[mi, ci]] = Jp[mi, :, ci]
    U = np.einsum("mri,mrj->ij", Jc, Jc)
    N, pd = problem.num_points, problem.pdim
    Vb = np.zeros((N, pd, pd))
    np.add.at(Vb, problem.point, np.einsum("mri,mrj->mij", Jx, Jx))
    Wb = np.zeros((N, nc, pd))
    np.add.at(Wb, problem.point, np.einsum("mri,mrj->mij", Jc, Jx))
    counts = np.bincount(problem.point, minlength=N)
    used = counts >= 2
    Vi = np.zeros_like(Vb)
    Vi[used] = np.linalg.pinv(Vb[used], hermitian=True)
    S = U - np.einsum("nip,npq,njq->ij", Wb[used], Vi[used], Wb[used])
    S = 0.5 * (S + S.T)
    m = 2 * int(np.count_nonzero(used[problem.point]))
    n = nc + pd * int(np.count_nonzero(used))
    dof = max(m - n, 0)
    mask = np.repeat(used[problem.point], 2)
    ss = float(r[mask] @ r[mask])
    sigma = float(np.sqrt(ss / dof)) if dof > 0 else float("nan")
    undetermined = Covariance(np.full_like(S, np.inf), sigma, dof, float("inf"), True)
    if not np.all(np.isfinite(S)):  # a diverged solution (points at infinity, say)
        return undetermined
    d = np.sqrt(np.clip(np.diag(S), 1e-300, None))
    with np.errstate(over="ignore", invalid="ignore"):
        Ss = S / np.outer(d, d)
    if not np.all(np.isfinite(Ss)):
        return undetermined
    try:
        lam, Q = np.linalg.eigh(Ss)
    except np.linalg.LinAlgError:
        return undetermined
    lmax = max(lam[-1], 1e-300)
    floor = lmax * SINGULAR_RELATIVE_EIGENVALUE
    singular = bool(lam[0] <= floor)
    lam_c = np.maximum(lam, floor)
    with np.errstate(over="ignore", invalid="ignore"):
        inv = (Q / lam_c) @ Q.T / np.outer(d, d)
    if not np.all(np.isfinite(inv)):
        return undetermined
    cond = float(lmax / lam[0]) if lam[0] > 0 else float("inf")
    cov = inv * (sigma**2 if np.isfinite(sigma) else np.inf)
    return Covariance(cov, sigma, dof, cond, singular)


def rho(z: np.ndarray, loss: str) -> np.ndarray:
    """least_squares' loss ``rho(z)`` of squared scaled residuals ``z`` (its derivative is
    :func:`loss_weights`)."""
    if loss == "linear":
        return z
    if loss == "huber":
        return np.where(z <= 1.0, z, 2.0 * np.sqrt(np.maximum(z, 1.0)) - 1.0)
    if loss == "soft_l1":
        return 2.0 * (np.sqrt(1.0 + z) - 1.0)
    if loss == "cauchy":
        return np.log1p(z)
    if loss == "arctan":
        return np.arctan(z)
    raise ValueError(loss)  # validated by the caller


def loss_weights(r: np.ndarray, loss: str, f_scale: float) -> np.ndarray:
    """IRLS weights ``rho'(z)``, ``z = (r / f_scale)^2``, of the least_squares losses."""
    if loss == "linear":
        return np.ones_like(r)
    z = (r / f_scale) ** 2
    if loss == "huber":
        return np.where(z <= 1.0, 1.0, 1.0 / np.sqrt(np.maximum(z, 1.0)))
    if loss == "soft_l1":
        return 1.0 / np.sqrt(1.0 + z)
    if loss == "cauchy":
        return 1.0 / (1.0 + z)
    if loss == "arctan":
        return 1.0 / (1.0 + z * z)
    raise ValueError(loss)  # validated by the caller
