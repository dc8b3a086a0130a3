"""Hartley's linear self-calibration of a purely rotating camera."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..errors import InputError
from ..geometry import (
    congruence_rows,
    image_transform,
    intrinsics_from_preconditioned,
    null_vector,
    pixel_scale_from_homographies,
    positive_trace,
    scale_transform,
    sym_from_vec,
)
from ..results import Calibration, Candidate, Diagnostics, Status
from ..validation import RANK_TOL, as_matrices, as_positive

__all__ = ["calibrate_rotating", "rotating_camera_equations"]


def _sl3(H: np.ndarray) -> np.ndarray:
    d = np.linalg.det(H)
    if not np.isfinite(d) or abs(d) < 1e-300:
        raise InputError("Hs: expected non-singular homographies, got det = 0")
    return H / np.cbrt(d)


def rotating_camera_equations(H: np.ndarray) -> np.ndarray:
    """Rows (6, 6) of ``H w H^T - w = 0`` in the 6-vector ``(w11, w12, w13, w22, w23, w33)``
    of ``w = K K^T``, for ``H`` scaled to ``det H = 1`` (done here).

    For ``H = K R K^-1`` the conjugate ``K R K^-1`` preserves ``w``; the rows have rank 4 for
    a generic rotation, 2 for a rotation by pi and 0 for the identity (Ma et al. Lemma 2,
    with ``C^T = H``).
    """
    Hn = _sl3(np.asarray(H, dtype=np.float64))
    return congruence_rows(Hn) - np.eye(6)


def calibrate_rotating(Hs: Sequence[np.ndarray] | np.ndarray, *,
                       image_size: Sequence[float] | None = None,
                       rank_tol: float = RANK_TOL) -> Calibration:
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
    rank_tol : float
        Relative singular-value tolerance of the rank test.

    Returns
    -------
    Calibration
        ``K`` (upper triangular, K33 = 1; principal point and skew included), status OK;
        ``RANK_DEFICIENT`` when the stacked system has rank < 5 (one rotation axis for
        all homographies, rotations by pi, identities; count in the message);
        ``DEGENERATE`` when every homography is the identity; ``NOT_POSITIVE_DEFINITE`` when
        the null vector is not a valid DIAC (noise or a translating camera).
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
    rank_tol = as_positive(rank_tol, "rank_tol")
    if image_size is not None:
        T = image_transform(image_size)
    else:
        T = scale_transform(pixel_scale_from_homographies(H / H[:, 2:, 2:]
                                                          if np.all(H[:, 2, 2] != 0) else H))
    Ti = np.linalg.inv(T)
    Hp = [_sl3(T @ h @ Ti) for h in H]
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
    cand = Candidate(K=K, residual=residual, info={"numerical_rank": rank})
    msg = (f"Hartley's linear algorithm: {len(H)} homographies, rank {rank}, residual "
           f"{residual:.3g}")
    return Calibration(K=K, status=Status.OK, candidates=(cand,), method=method,
                       diagnostics=Diagnostics(message=msg, configuration="pure rotation",
                                               singular_values=sv,
                                               condition_number=float(sv[0] / sv[-2]),
                                               residual=residual, scores=scores))
