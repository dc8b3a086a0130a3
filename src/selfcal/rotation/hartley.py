"""Hartley's linear self-calibration of a purely rotating camera."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..errors import InputError
from ..geometry import (
    congruence_rows,
    image_transform,
    implausible_intrinsics,
    intrinsics_from_preconditioned,
    null_vector,
    pixel_scale_from_homographies,
    positive_trace,
    scale_transform,
    sym_from_vec,
    transform_homography,
)
from ..results import Calibration, Candidate, Diagnostics, Status
from ..validation import RANK_TOL, as_flag, as_matrices, as_matrix, as_positive, unit_max

__all__ = ["calibrate_rotating", "rotating_camera_equations"]


#: A homography ``H = K R K^-1`` is conjugate to a rotation: the singular values of
#: ``K^-1 H K / det^(1/3)`` are all 1. The recovered K is refused when one of them differs
#: from 1 by more than this for some H (measured: 0.009 per pixel of noise on 500 px images
#: of the Ma protocol; homographies of a camera translating over a plane: 0.02 - 0.6).
ROTATION_TOL = 0.03


def _sl3(H: np.ndarray, name: str = "Hs") -> np.ndarray:
    """``H / det(H)^(1/3)`` for any finite scale of H (scaled to unit largest entry first)."""
    H = unit_max(np.asarray(H, dtype=np.float64))
    s = np.linalg.svd(H, compute_uv=False)
    if s[0] == 0 or s[2] <= RANK_TOL * s[0]:
        ratio = s[2] / s[0] if s[0] > 0 else 0.0
        raise InputError(f"{name}: expected non-singular homographies, got a singular matrix "
                         f"(s3 / s1 = {ratio:.3g})")
    return H / np.cbrt(np.linalg.det(H))


def rotation_deviation(H: np.ndarray, K: np.ndarray) -> float:
    """How far ``K^-1 H K`` is from a rotation: ``max(s1 - 1, 1 - s3)`` of its singular values
    after scaling to ``det = 1`` (0 exactly for ``H = K R K^-1``)."""
    M = _sl3(np.linalg.solve(K, _sl3(H) @ K), "H")
    s = np.linalg.svd(M, compute_uv=False)
    return float(max(s[0] - 1.0, 1.0 - s[2]))


def rotating_camera_equations(H: np.ndarray) -> np.ndarray:
    """Rows (6, 6) of ``H w H^T - w = 0`` in the 6-vector ``(w11, w12, w13, w22, w23, w33)``
    of ``w = K K^T``, for ``H`` scaled to ``det H = 1`` (done here).

    For ``H = K R K^-1`` the conjugate ``K R K^-1`` preserves ``w``; the rows have rank 4 for
    a generic rotation, 2 for a rotation by pi and 0 for the identity (Ma et al. Lemma 2,
    with ``C^T = H``).
    """
    Hn = _sl3(as_matrix(H, "H"), "H")
    return congruence_rows(Hn) - np.eye(6)


def calibrate_rotating(Hs: Sequence[np.ndarray] | np.ndarray, *,
                       image_size: Sequence[float] | None = None, precondition: bool = True,
                       rank_tol: float = RANK_TOL, rotation_tol: float = ROTATION_TOL
                       ) -> Calibration:
    """Full intrinsics ``K`` of a camera rotating about its centre, from inter-image
    homographies (Hartley 1997, linear algorithm).

    Parameters
    ----------
    Hs : sequence of (3, 3) arrays
        Homographies ``x_j ~ H x_i`` in pixels between views of the rotating camera
        (``H = K R K^-1`` up to scale; any pairs, any scale and sign). At least two, with
        different rotation axes.
    image_size : (width, height), optional
        Preconditions ``H' = T H T^-1`` (centre to 0, longer side to [-1, 1]). Without it a
        scale-only normalization is estimated from the homographies.
    precondition : bool
        Solve the linear system in the preconditioned frame (default: the image centre at
        the origin, the longer side on [-1, 1] with ``image_size``, else a scale from the
        data). False solves it in the coordinates as given (the papers' pixel frame, for
        reproducing their numbers); ``image_size`` then still bounds a plausible K.
    rank_tol : float
        Relative singular-value tolerance of the rank test.
    rotation_tol : float
        Largest accepted :func:`rotation_deviation` of any ``H`` under the recovered K
        (:data:`ROTATION_TOL`).

    Returns
    -------
    Calibration
        ``K`` (upper triangular, K33 = 1; principal point and skew included), status OK;
        ``RANK_DEFICIENT`` when the stacked system has rank < 5 (one rotation axis for
        all homographies, rotations by pi, identities; count in the message);
        ``DEGENERATE`` when every homography is the identity; ``NOT_POSITIVE_DEFINITE`` when
        the null vector is not a valid DIAC (noise or a translating camera);
        ``DEGENERATE`` also when some H is not conjugate to a rotation under the recovered K
        (``scores["rotation_deviation"]`` above ``rotation_tol``: the camera translates,
        e.g. over a planar scene, or the noise is large) or K is not a possible camera
        (:func:`selfcal.geometry.implausible_intrinsics`).
        ``diagnostics.scores``: ``constraints_per_H`` (rank of each H's rows),
        ``numerical_rank``, ``rotation_angles_deg`` (from ``trace H = 1 + 2 cos(theta)``,
        exact for ``det H = 1``), ``residual`` (``|M w| / |w|``), ``preconditioner``.

    Raises
    ------
    InputError
        For fewer than 2 matrices, wrong shapes, NaN/inf or singular matrices.

    Notes
    -----
    With ``det H = 1``, ``H = K R K^-1`` exactly and ``H w H^T = w`` for ``w = K K^T``: six
    linear equations per H in the six entries of ``w``, four of them independent. The
    stacked null vector (sign fixed by a positive trace) is ``w`` up to scale; an
    upper-triangular Cholesky factor gives ``K``. The pixel normalization ``T`` is applied
    to ``H`` and undone by ``K = T^-1 K'``, so the principal point need not be at the
    origin: OpenCV's ``cv2.detail.calibrateRotatingCamera`` assumes it is, and returns a
    wrong K otherwise (tested). Translation breaks the model (Ma et al. Figure 4).

    References
    ----------
    R. Hartley, "Self-calibration of stationary cameras", IJCV 22(1), 1997; Ma et al. 2001,
    section 4 (pure rotation case), Lemma 2.

    Examples
    --------
    >>> import numpy as np
    >>> from selfcal.simulation import ma_protocol
    >>> from selfcal import calibrate_rotating
    >>> trial = ma_protocol("X-Y", 20.0, tr_ratio=0.0, rng=0)
    >>> cal = calibrate_rotating(trial.exact_homographies(), image_size=(500, 500))
    >>> bool(cal), bool(np.allclose(cal.K, trial.K, atol=1e-8))
    (True, True)
    """
    H = as_matrices(Hs, "Hs", min_count=2)
    H = np.array([_sl3(h, f"Hs[{i}]") for i, h in enumerate(H)])
    rank_tol = as_positive(rank_tol, "rank_tol")
    rotation_tol = as_positive(rotation_tol, "rotation_tol")
    if not as_flag(precondition, "precondition"):
        T = np.eye(3)
    elif image_size is not None:
        T = image_transform(image_size)
    else:
        T = scale_transform(pixel_scale_from_homographies(H))
    Hp = [_sl3(transform_homography(h, T)) for h in H]
    blocks = [congruence_rows(h) - np.eye(6) for h in Hp]
    per_h = []
    for b in blocks:
        s = np.linalg.svd(b, compute_uv=False)
        per_h.append(int(np.sum(s > rank_tol * max(1.0, s[0]))))
    angles = [float(np.degrees(np.arccos(np.clip((np.trace(h) - 1) / 2, -1, 1)))) for h in Hp]
    M = np.vstack(blocks)
    v, sv = null_vector(M)
    v = positive_trace(v)
    rank = int(np.sum(sv > rank_tol * sv[0])) if sv[0] > 0 else 0
    residual = float(np.linalg.norm(M @ v))
    scores = {"constraints_per_H": per_h, "numerical_rank": rank,
              "rotation_angles_deg": angles, "residual": residual, "preconditioner": T}
    method = "hartley-rotating"

    def fail(status: Status, msg: str, cands: tuple[Candidate, ...] = ()) -> Calibration:
        return Calibration(K=None, status=status, candidates=cands, method=method,
                           diagnostics=Diagnostics(message=msg, configuration=status.value,
                                                   singular_values=sv, residual=residual,
                                                   scores=scores))

    if rank == 0 or sum(per_h) == 0:
        return fail(Status.DEGENERATE, f"all {len(H)} homographies are the identity (no "
                                       "rotation): they impose no constraint on K")
    if rank < 5:
        return fail(Status.RANK_DEFICIENT,
                    f"the stacked equations H w H^T = w have rank {rank} < 5 (per H "
                    f"{per_h}; tolerance {rank_tol:g}): K is not determined; use rotations "
                    "about at least two different axes, with angles other than 0 and pi")
    w = sym_from_vec(v)
    K = intrinsics_from_preconditioned(w, T)
    if K is None:
        return fail(Status.NOT_POSITIVE_DEFINITE,
                    "the null vector of H w H^T = w is not positive definite (eigenvalues "
                    f"{np.linalg.eigvalsh(w).round(6).tolist()}): noise too large, or the "
                    "camera translates")
    Kp = T @ K  # the deviation is computed in the well-scaled preconditioned frame
    deviation = max(rotation_deviation(h, Kp) for h in Hp)
    scores["rotation_deviation"] = deviation
    implausible = implausible_intrinsics(K, image_size)
    cand = Candidate(K=K, residual=residual, info={"numerical_rank": rank,
                                                   "rotation_deviation": deviation})
    if deviation > rotation_tol:
        return fail(Status.DEGENERATE,
                    f"the homographies are not conjugate to rotations under the recovered K "
                    f"(largest deviation of the singular values of K^-1 H K from 1: "
                    f"{deviation:.3g} > {rotation_tol:g}): the camera translates (a planar "
                    "scene seen from moving viewpoints) or the noise is too large", (cand,))
    if implausible is not None:
        return fail(Status.DEGENERATE, f"the recovered K is not a possible camera "
                                       f"({implausible})", (cand,))
    msg = (f"Hartley's linear algorithm: {len(H)} homographies, rank {rank}, residual "
           f"{residual:.3g}")
    return Calibration(K=K, status=Status.OK, candidates=(cand,), method=method,
                       diagnostics=Diagnostics(message=msg, configuration="pure rotation",
                                               singular_values=sv,
                                               condition_number=float(sv[0] / sv[-2]),
                                               residual=residual, scores=scores))
