"""The fundamental matrix together with one radial distortion parameter (Fitzgibbon 2001).

With the division model centred at ``c`` and coordinates scaled by ``s``,
``q = (x - c) / s``, an undistorted point is ``(q, 1 + lambda |q|^2)`` in homogeneous
coordinates, so the epipolar constraint of a correspondence is quadratic in ``lambda``:

    (D1 + lambda D2 + lambda^2 D3) f = 0,

one row of each ``D`` per correspondence, ``f`` the nine entries of F. Nine correspondences
make it a square quadratic eigenvalue problem, solved by its companion linearization (an
18 x 18 generalized eigenproblem, scipy.linalg.eig); every real finite eigenvalue is a
candidate. A robust estimator (LO-RANSAC with MSAC scoring, :mod:`._ransac`) draws nine
matches at a time; its refit takes ``lambda`` from the least-squares form of the QEP and F
from the normalized 8-point algorithm on the undistorted points.

Degenerate configurations: those of F (a plane, no translation), and a distortion that the
matches cannot tell from F: points only near the centre (``|q|`` small, so ``lambda |q|^2``
is lost in the noise) or on one line through it; near them lambda runs to its bound and is
reported as not determined. Every fit is scored by the first-order geometric error in the
distorted images (:func:`distorted_sampson`), where the noise is.

References: A. Fitzgibbon, "Simultaneous linear estimation of multiple view geometry and lens
distortion", CVPR 2001, sections 3-4.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg
import scipy.optimize

from ..errors import InputError
from ..geometry import rotation_from_axis_angle
from ..results import Diagnostics, ResultBase, Status
from ..validation import as_count, as_point_pair, as_positive, as_probability, as_rng, as_vector
from ._ransac import run_ransac
from .linear import enforce_rank2, solve_8pt

__all__ = ["DivisionFundamentalResult", "division_fundamental_9pt",
           "estimate_fundamental_division", "undistort_division"]

#: Eigenvalues with an imaginary part above this (relative) are not real.
IMAGINARY_TOL = 1e-8
#: Plausible distortion on the scaled radius (|lambda| above this bends the image corners
#: by more than they are far from the centre).
MAX_LAMBDA = 2.0
#: A fit with ``|lambda|`` this close to :data:`MAX_LAMBDA` has run to the bound: the
#: matches do not determine it.
BOUND_FRACTION = 0.99


@dataclass(frozen=True)
class DivisionFundamentalResult(ResultBase):
    """F of the undistorted pixels and the division-model parameter.

    Attributes
    ----------
    F : (3, 3) ndarray or None
        ``x2u^T F x1u = 0`` for undistorted pixels (:func:`undistort_division`).
    distortion : float or None
        ``lambda`` on the scaled radius ``|x - centre| / scale``.
    centre, scale : the distortion centre (px) and the radius scale (px).
    status : Status
    inliers : (N,) bool
    num_iterations : int
    diagnostics : Diagnostics
    """

    F: np.ndarray | None
    distortion: float | None
    centre: tuple[float, float]
    scale: float
    status: Status
    inliers: np.ndarray = field(repr=False, default=None)  # type: ignore[assignment]
    num_iterations: int = 0
    diagnostics: Diagnostics = field(default_factory=Diagnostics, repr=False)


def undistort_division(x: np.ndarray, distortion: float, centre: tuple[float, float],
                       scale: float) -> np.ndarray:
    """Undistorted pixels of ``x`` (N, 2): ``c + (x - c) / (1 + lambda |(x - c) / s|^2)``."""
    q = (np.asarray(x, dtype=np.float64) - centre) / scale
    return np.asarray(centre) + (x - np.asarray(centre)) / (
        1.0 + distortion * np.sum(q * q, axis=1))[:, None]


def _rows(q1: np.ndarray, q2: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """D1, D2, D3 (N, 9) of scaled correspondences (F row-major, ``x2^T F x1``)."""
    n = len(q1)
    a1 = np.column_stack([q1, np.ones(n)])
    a2 = np.column_stack([q2, np.ones(n)])
    b1 = np.zeros((n, 3))
    b2 = np.zeros((n, 3))
    b1[:, 2] = np.sum(q1 * q1, axis=1)
    b2[:, 2] = np.sum(q2 * q2, axis=1)

    def kron(u: np.ndarray, v: np.ndarray) -> np.ndarray:
        return np.einsum("ni,nj->nij", u, v).reshape(n, 9)

    return kron(a2, a1), kron(b2, a1) + kron(a2, b1), kron(b2, b1)


def _qep(D1: np.ndarray, D2: np.ndarray, D3: np.ndarray) -> list[tuple[float, np.ndarray]]:
    """Real finite eigenpairs ``(lambda, f)`` of ``(D1 + lambda D2 + lambda^2 D3) f = 0``
    (square 9 x 9), by the companion linearization."""
    Z = np.zeros((9, 9))
    eye = np.eye(9)
    A = np.block([[Z, eye], [-D1, -D2]])
    B = np.block([[eye, Z], [Z, D3]])
    with np.errstate(all="ignore"):
        w, v = scipy.linalg.eig(A, B)
    out = []
    for k in range(len(w)):
        lam = w[k]
        if not np.isfinite(lam) or abs(lam.imag) > IMAGINARY_TOL * max(1.0, abs(lam)):
            continue
        lam = float(lam.real)
        if abs(lam) > MAX_LAMBDA:
            continue
        f = np.real(v[:9, k])
        nf = np.linalg.norm(f)
        if nf > 0:
            out.append((lam, f / nf))
    return out


def distorted_sampson(F: np.ndarray, lam: float, q1: np.ndarray, q2: np.ndarray
                      ) -> np.ndarray:
    """First-order geometric error of distorted scaled matches to ``(F, lambda)``, measured
    where the noise is, in the distorted images: the epipolar residual of the undistorted
    points ``(q, 1 + lambda |q|^2)`` over the norm of its gradient with respect to both
    distorted points. At ``lambda = 0`` it is the Sampson distance. (The Sampson distance of
    the *undistorted* points would shrink as a large ``lambda`` pulls every point to the
    centre, and so reward a runaway ``lambda``.)"""
    X1 = np.column_stack([q1, 1.0 + lam * np.sum(q1 * q1, axis=1)])
    X2 = np.column_stack([q2, 1.0 + lam * np.sum(q2 * q2, axis=1)])
    l2 = X1 @ F.T  # F x1
    l1 = X2 @ F  # F^T x2
    e = np.sum(X2 * l2, axis=1)
    g1 = l1[:, :2] + (2.0 * lam * l1[:, 2])[:, None] * q1
    g2 = l2[:, :2] + (2.0 * lam * l2[:, 2])[:, None] * q2
    den = np.sqrt(np.sum(g1 * g1, axis=1) + np.sum(g2 * g2, axis=1))
    with np.errstate(divide="ignore", invalid="ignore"):
        d = np.abs(e) / den
    return np.where(den > 0, d, np.where(e == 0, 0.0, np.inf))


def division_fundamental_9pt(q1: np.ndarray, q2: np.ndarray) -> list[tuple[np.ndarray, float]]:
    """Every ``(F, lambda)`` of nine scaled correspondences (minimal solver, Fitzgibbon's
    QEP); F of the undistorted scaled points, rank 2 enforced."""
    D1, D2, D3 = _rows(q1, q2)
    return [(enforce_rank2(f.reshape(3, 3)), lam) for lam, f in _qep(D1, D2, D3)]


def _refit(q1: np.ndarray, q2: np.ndarray) -> tuple[np.ndarray, float] | None:
    """Least squares on many correspondences: the candidate ``lambda`` of the least-squares
    QEP ``D1^T (D1 + l D2 + l^2 D3) f = 0`` (Fitzgibbon's section 4), and 0, each with F by
    the 8-point algorithm on the points undistorted with it; the pair with the smallest sum
    of squared distorted-image errors (:func:`distorted_sampson`) wins."""
    D1, D2, D3 = _rows(q1, q2)
    best, best_cost = None, np.inf
    for lam in [0.0] + [c[0] for c in _qep(D1.T @ D1, D1.T @ D2, D1.T @ D3)]:
        u1 = q1 / (1.0 + lam * np.sum(q1 * q1, axis=1))[:, None]
        u2 = q2 / (1.0 + lam * np.sum(q2 * q2, axis=1))[:, None]
        F = solve_8pt(u1, u2, "isotropic")[0]
        if not np.all(np.isfinite(F)):
            continue
        # F of the undistorted points u = q / (1 + lam |q|^2): the same F for the
        # homogeneous (q, 1 + lam |q|^2)
        cost = float(np.sum(distorted_sampson(F, lam, q1, q2) ** 2))
        if cost < best_cost:
            best, best_cost = (F, lam), cost
    return best


def _polish(q1: np.ndarray, q2: np.ndarray, F: np.ndarray, lam: float
            ) -> tuple[np.ndarray, float]:
    """Minimize the distorted-image errors of the inliers over F (on the unit sphere,
    rank 2 by its SVD parameterization ``U diag(1, s, 0) V^T``) and ``lambda``: the
    algebraic QEP weights the matches unevenly and biases ``lambda`` under noise."""
    U, sv, Vt = np.linalg.svd(F)
    U = U * np.sign(np.linalg.det(U))
    Vt = Vt * np.sign(np.linalg.det(Vt))
    s0 = sv[1] / sv[0] if sv[0] > 0 else 0.0

    def unpack(p: np.ndarray) -> tuple[np.ndarray, float]:
        Ru = rotation_from_axis_angle(p[0:3])
        Rv = rotation_from_axis_angle(p[3:6])
        Fp = (Ru @ U) @ np.diag([1.0, p[6], 0.0]) @ (Vt @ Rv.T)
        return Fp, float(p[7])

    def res(p: np.ndarray) -> np.ndarray:
        Fp, lp = unpack(p)
        return distorted_sampson(Fp, lp, q1, q2)

    p0 = np.concatenate([np.zeros(6), [s0, lam]])
    bound = np.array([np.inf] * 7 + [MAX_LAMBDA])
    sol = scipy.optimize.least_squares(res, p0, method="trf", x_scale="jac", max_nfev=200,
                                       bounds=(-bound, bound))
    Fp, lp = unpack(sol.x)
    if not np.all(np.isfinite(Fp)) or np.sum(res(sol.x) ** 2) > np.sum(res(p0) ** 2):
        return F, lam
    return Fp / np.linalg.norm(Fp), lp


def estimate_fundamental_division(x1: np.ndarray, x2: np.ndarray,
                                  image_size: tuple[float, float], *,
                                  centre: tuple[float, float] | None = None,
                                  threshold: float = 1.0, confidence: float = 0.999,
                                  max_iterations: int = 5000,
                                  rng: np.random.Generator | int | None = 0
                                  ) -> DivisionFundamentalResult:
    """Robust F with one division-model distortion parameter from putative matches.

    Parameters
    ----------
    x1, x2 : (N, 2) arrays
        Distorted pixel matches (at least 9).
    image_size : (width, height)
        Sets the radius scale ``s = max(w, h) / 2``.
    centre : (cx, cy), optional
        Distortion centre (default: the image centre).
    threshold : float
        Inlier threshold (px) on the first-order geometric error in the distorted images
        (:func:`distorted_sampson`).
    confidence, max_iterations, rng
        Of the LO-RANSAC loop.

    Returns
    -------
    DivisionFundamentalResult
        F of the undistorted pixels, ``distortion`` (lambda on the scaled radius), inliers;
        status TOO_FEW_INLIERS when no model has 9 inliers, DEGENERATE when lambda runs to
        its bound :data:`MAX_LAMBDA` (not determined by the matches).

    Raises
    ------
    InputError
        Fewer than 9 matches, NaN, mismatched shapes, a bad image size or option.
    """
    x1, x2 = as_point_pair(x1, x2, 9)
    w, h = (float(v) for v in as_vector(image_size, "image_size", 2))
    if not (np.isfinite(w) and np.isfinite(h) and w > 0 and h > 0):
        raise InputError(f"image_size: expected a positive (width, height), got {image_size!r}")
    threshold = as_positive(threshold, "threshold")
    confidence = as_probability(confidence, "confidence")
    max_iterations = as_count(max_iterations, "max_iterations")
    c = ((w - 1) / 2.0, (h - 1) / 2.0) if centre is None else tuple(
        float(v) for v in as_vector(centre, "centre", 2))
    s = max(w, h) / 2.0
    q1 = (x1 - c) / s
    q2 = (x2 - c) / s
    gen = as_rng(rng)
    thr = threshold / s

    def residuals(model: tuple[np.ndarray, float]) -> np.ndarray:
        return distorted_sampson(*model, q1, q2)

    def refit(mask: np.ndarray) -> tuple[np.ndarray, float] | None:
        return _refit(q1[mask], q2[mask])

    def solve_minimal(idx: np.ndarray) -> list[tuple[np.ndarray, float]]:
        return division_fundamental_9pt(q1[idx], q2[idx])

    out = run_ransac(num_points=len(q1), sample_size=9, solve_minimal=solve_minimal,
                     residuals=residuals, refit=refit, min_refit=12, threshold=thr,
                     confidence=confidence, max_iterations=max_iterations, rng=gen)
    if out.model is None or out.residuals is None:
        return DivisionFundamentalResult(None, None, c, s, Status.TOO_FEW_INLIERS,
                                         np.zeros(len(q1), dtype=bool), out.num_iterations,
                                         Diagnostics(message="no model from 9-point samples"))
    inl = out.residuals < thr
    model = out.model
    if inl.sum() >= 12:
        final = refit(inl)
        if final is not None:
            r = residuals(final)
            if np.count_nonzero(r < thr) >= inl.sum():
                model, inl = final, r < thr
    if inl.sum() >= 12:
        polished = _polish(q1[inl], q2[inl], *model)
        r = residuals(polished)
        if np.count_nonzero(r < thr) >= inl.sum() - 1:
            model, inl = polished, r < thr
    if inl.sum() < 9:
        return DivisionFundamentalResult(None, None, c, s, Status.TOO_FEW_INLIERS, inl,
                                         out.num_iterations, Diagnostics(
                                             message=f"{int(inl.sum())} inliers (< 9)"))
    Fq, lam = model
    if abs(lam) >= BOUND_FRACTION * MAX_LAMBDA:
        return DivisionFundamentalResult(
            None, None, c, s, Status.DEGENERATE, inl, out.num_iterations, Diagnostics(
                message=f"the distortion is not determined: lambda runs to its bound "
                        f"({lam:.3g}, |lambda| <= {MAX_LAMBDA:g}), as it does when F and "
                        "lambda trade off (a nearly planar scene, a small baseline, matches "
                        "near the centre only)"))
    # back to pixels: q = T x with T = [[1/s, 0, -cx/s], [0, 1/s, -cy/s], [0, 0, 1]]
    T = np.array([[1 / s, 0, -c[0] / s], [0, 1 / s, -c[1] / s], [0, 0, 1.0]])
    F = T.T @ Fq @ T
    F = F / np.linalg.norm(F)
    msg = (f"F with a division-model distortion lambda = {lam:.4g} (scaled radius, centre "
           f"({c[0]:.1f}, {c[1]:.1f}), scale {s:g} px); {int(inl.sum())} of {len(q1)} inliers")
    return DivisionFundamentalResult(F, float(lam), c, s, Status.OK, inl, out.num_iterations,
                                     Diagnostics(message=msg))
