"""Which special motion one fundamental matrix shows, from F alone (Ma et al. Theorem 2)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..geometry import (
    epipoles,
    hat,
    image_transform,
    pixel_scale_from_fundamentals,
    scale_transform,
    transform_fundamental,
)
from ..results import Diagnostics, MotionClass, MotionResult, Status
from ..validation import as_fundamental, as_positive
from .equations import COINCIDENT_EPIPOLES, nonzero_eigenvalues

__all__ = ["classify_motion"]

#: Default tolerances of :func:`classify_motion` (see its docstring).
PARALLEL_TOL = 0.08
PERPENDICULAR_TOL = 0.05
DEGENERATE_TOL = 1e-6


def _preconditioner(F: np.ndarray, image_size: Sequence[float] | None) -> np.ndarray:
    if image_size is not None:
        return image_transform(image_size)
    return scale_transform(pixel_scale_from_fundamentals(F[None]))


def motion_scores(Fp: np.ndarray) -> dict[str, float]:
    """The scores of :func:`classify_motion` for an already preconditioned F."""
    s = np.linalg.svd(Fp, compute_uv=False)
    sym = 0.5 * (Fp + Fp.T)
    e1, e2 = epipoles(Fp)
    y = np.cross(e1, e2)
    epipole_sine = float(np.linalg.norm(y))
    M = Fp.T @ hat(e2)
    mu1, mu2 = nonzero_eigenvalues(M)
    if epipole_sine > COINCIDENT_EPIPOLES:
        y = y / epipole_sine
        My = M @ y
        nMy = np.linalg.norm(My)
        horizon_sine = float(np.linalg.norm(np.cross(My, y)) / nMy) if nMy > 0 else 1.0
    else:
        horizon_sine = float("nan")
    mag = max(abs(mu1), abs(mu2), 1e-300)
    return {
        "singular_value_ratio": float(s[1] / s[0]),
        "symmetric_fraction": float(np.linalg.norm(sym) / np.linalg.norm(Fp)),
        "epipole_sine": epipole_sine,
        "horizon_sine": horizon_sine,
        "eigenvalues": [mu1.real, mu2.real],
        "eigenvalue_imag": [mu1.imag, mu2.imag],
        "imag_ratio": float(abs(mu1.imag) / mag),
        "parallel_scale": float(np.sqrt(np.linalg.norm(Fp.T @ hat(e2) @ Fp, 2))),
    }


def classify_from_scores(scores: dict[str, float], parallel_tol: float,
                         perpendicular_tol: float, degenerate_tol: float
                         ) -> tuple[MotionClass, str]:
    if scores["singular_value_ratio"] < degenerate_tol:
        return (MotionClass.PURE_ROTATION_OR_DEGENERATE,
                "F has rank < 2 (singular value ratio "
                f"{scores['singular_value_ratio']:.2e}): not a fundamental matrix of a "
                "translating camera")
    if scores["symmetric_fraction"] < degenerate_tol:
        return (MotionClass.PURE_ROTATION_OR_DEGENERATE,
                "F is skew-symmetric (no rotation, or a rotation by pi about the "
                "translation): its Kruppa equations impose nothing (Comment 2)")
    parallel = scores["epipole_sine"] < parallel_tol
    perpendicular = bool(scores["horizon_sine"] < perpendicular_tol)  # False for NaN
    if parallel and perpendicular:
        # Both tests pass when the epipoles are close: the one passing by the larger margin
        # wins (an exact perpendicular F with nearby epipoles has horizon sine ~1e-16; a
        # parallel F has a line e1 x e2 of random direction, so its horizon sine is a coin)
        parallel = (scores["epipole_sine"] / parallel_tol
                    <= scores["horizon_sine"] / perpendicular_tol)
    if parallel:
        return (MotionClass.PARALLEL,
                f"the epipoles coincide (sine {scores['epipole_sine']:.2e} < {parallel_tol}): "
                "F^T e^ F is proportional to e^, rotation axis parallel to the translation")
    if perpendicular:
        return (MotionClass.PERPENDICULAR,
                f"the line through both epipoles is a real eigenvector of F^T e^ (sine "
                f"{scores['horizon_sine']:.2e} < {perpendicular_tol}): rotation axis "
                "perpendicular to the translation")
    return (MotionClass.GENERAL,
            f"epipole sine {scores['epipole_sine']:.3g} >= {parallel_tol} and horizon sine "
            f"{scores['horizon_sine']:.3g} >= {perpendicular_tol}: general motion")


def classify_motion(F: np.ndarray, *, image_size: Sequence[float] | None = None,
                    parallel_tol: float = PARALLEL_TOL,
                    perpendicular_tol: float = PERPENDICULAR_TOL,
                    degenerate_tol: float = DEGENERATE_TOL) -> MotionResult:
    """Classify the motion behind one F: rotation axis parallel or perpendicular to the
    translation, general, or degenerate, from F alone.

    Parameters
    ----------
    F : (3, 3) array
        Fundamental matrix, ``x2^T F x1 = 0``, pixels (any scale and sign).
    image_size : (width, height), optional
        Used to precondition F (image centre to 0, longer side to [-1, 1]) before the
        scores, which are angles between homogeneous vectors and so depend on the
        coordinates. Without it a scale-only normalization estimated from F is used.
    parallel_tol, perpendicular_tol : float
        Thresholds on ``epipole_sine`` and ``horizon_sine`` (defaults suit noise of a few
        pixels on ~500 px images; exact data gives ~1e-15).
        When both pass (epipoles close together), the test passed by the larger margin
        (the smaller score / tolerance) decides.
    degenerate_tol : float
        Threshold on ``singular_value_ratio`` and ``symmetric_fraction``.

    Returns
    -------
    MotionResult
        ``motion`` in :class:`~selfcal.results.MotionClass`; ``status`` OK, or DEGENERATE
        for ``PURE_ROTATION_OR_DEGENERATE``; ``diagnostics.scores`` holds:

        - ``epipole_sine``: ``|e1 x e2|`` of the unit epipoles. Theorem 2's parallel test:
          ``F^T e^ F`` is the skew matrix of a multiple of ``e1`` (``F e1 = 0`` makes it
          annihilate ``e1``), and equals ``lambda^2 e^`` iff ``R^T T = T``, i.e. iff the two
          epipoles coincide.
        - ``horizon_sine``: sine of the angle between ``M y`` and ``y`` with ``M = F^T e^``
          and ``y = e1 x e2``. In the perpendicular case the eigenvector of the true
          ``lambda`` is ``A^-T u`` (``u`` the rotation axis, from Theorem 2's proof), the
          image of the plane orthogonal to ``u``; it contains both epipoles because ``T`` and
          ``R^T T`` lie in that plane, so it is the line ``e1 x e2``. NaN when the epipoles
          coincide.
        - ``eigenvalues``, ``eigenvalue_imag``, ``imag_ratio``: the non-zero eigenvalues of
          ``F^T e^`` (real in the perpendicular case; complex in the parallel case, where
          they are ``lambda exp(+-i theta)`` when ``A`` is a rotation).
        - ``singular_value_ratio`` (``s2/s1`` of F) and ``symmetric_fraction``
          (``|F + F^T| / 2|F|``; 0 for pure translation or a rotation by pi about the
          translation, Comment 2).
        - ``parallel_scale``: ``sqrt(||F^T e^ F||)``, Theorem 2's parallel ``lambda``.

    Raises
    ------
    InputError
        For a non-finite or non-3x3 F, or non-positive tolerances.

    Notes
    -----
    The parallel F form a codimension-2 family and the perpendicular F a codimension-1
    family of the 7-dimensional fundamental matrices (measured Jacobian ranks 5 and 6), so
    each class has an equality test, given above; the eigenvalues being real is necessary
    but not sufficient for the perpendicular case (the paper's Figure 10 shows real
    eigenvalues for general motions with an angle over 50 degrees). A pure rotation has no
    F at all: an F estimated from such matches is arbitrary and cannot be recognised from
    the matrix; test the matches with a homography instead (``calibrate_rotating``).

    References
    ----------
    Ma et al. 2001, Theorem 2 (and its proof), Comment 2.

    Examples
    --------
    >>> from selfcal.simulation import ma_protocol
    >>> from selfcal import classify_motion
    >>> Fs = ma_protocol("XY-YZ-ZX", 20.0, rng=0).exact_fundamentals()
    >>> [str(classify_motion(F, image_size=(500, 500)).motion) for F in Fs]
    ['PERPENDICULAR', 'PERPENDICULAR', 'PERPENDICULAR']
    """
    F = as_fundamental(F)
    parallel_tol = as_positive(parallel_tol, "parallel_tol")
    perpendicular_tol = as_positive(perpendicular_tol, "perpendicular_tol")
    degenerate_tol = as_positive(degenerate_tol, "degenerate_tol")
    T = _preconditioner(F, image_size)
    Fp = transform_fundamental(F, T)
    scores = motion_scores(Fp)
    motion, why = classify_from_scores(scores, parallel_tol, perpendicular_tol, degenerate_tol)
    status = (Status.DEGENERATE if motion == MotionClass.PURE_ROTATION_OR_DEGENERATE
              else Status.OK)
    return MotionResult(motion=motion, status=status,
                        diagnostics=Diagnostics(message=why, configuration=str(motion),
                                                scores=scores))
