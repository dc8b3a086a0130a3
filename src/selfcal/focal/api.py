"""Focal lengths from one fundamental matrix: the public entry points.

One path serves every method: validate (:mod:`~selfcal.focal.inputs`), move the principal
points to the origin, divide pixels by a conditioning scale so that the focal lengths are of
order 1, scale F so that ``||f3|| = 1`` (:mod:`~selfcal.focal.conditioning`), take the
closed-form SVD pieces, run the method and classify the outcome
(:mod:`~selfcal.focal.classify`), over a batch in chunks (:mod:`~selfcal.focal.batching`),
and build a :class:`~selfcal.results.FocalResult` (:mod:`~selfcal.focal.assembly`).
"""

from __future__ import annotations

from typing import Any

from ..results import FocalResult
from ..validation import choice
from .assembly import build_result, single_result
from .batching import solve, solve_one
from .classify import SHARED_METHODS, TWO_FOCAL_METHODS, Request
from .inputs import as_F, single_points, threshold_value, validate_inputs
from .literal import solve_literal
from .thresholds import DEGENERACY_THRESHOLD, SHARED_THRESHOLD

__all__ = [
    "focal_lengths_bougnoux",
    "focal_lengths_from_fundamental",
    "focal_lengths_newsam",
    "shared_focal_from_fundamental",
    "shared_focal_newsam",
    "shared_focal_sturm",
]


_DEFAULT_REQUESTS = {(shared, method): Request(shared, method, t)
                     for shared, methods, t in ((False, TWO_FOCAL_METHODS, DEGENERACY_THRESHOLD),
                                                (True, SHARED_METHODS, SHARED_THRESHOLD))
                     for method in methods}


def _request(shared: bool, method: Any, threshold: Any, default: float) -> Request:
    """The request, its method checked (built once for the default threshold: a tenth of a
    us per F)."""
    try:
        request = _DEFAULT_REQUESTS.get((shared, method))
    except TypeError:  # an unhashable method
        request = None
    if request is None:  # not a method of this family: InputError
        methods = SHARED_METHODS if shared else TWO_FOCAL_METHODS
        request = _DEFAULT_REQUESTS[shared, choice(method, "method", methods)]
    if threshold is None:
        return request
    return Request(shared, method, threshold_value(threshold, default))


_TWO_NAMES = ("principal_point1", "principal_point2")
_SHARED_NAMES = ("principal_point", "principal_point2")


def _solve(F: Any, pp1: Any, pp2: Any, scale: Any, request: Request,
           names: tuple[str, str]) -> FocalResult:
    """Validate, solve and assemble: one F through the lean path of
    :func:`selfcal.focal.batching.solve_one` (its Python around the kernel is most of a
    call's cost), a batch through the chunked driver."""
    Fa = as_F(F)
    if Fa.shape == (3, 3):
        p1, p2, s, auto = single_points(pp1, pp2, scale, names)
        return single_result(solve_one(Fa, p1, p2, s, auto, request), Fa, request)
    inputs = validate_inputs(Fa, pp1, pp2, scale, names)
    return build_result(solve(inputs, request), inputs.F, request)


def focal_lengths_from_fundamental(F: Any, principal_point1: Any, principal_point2: Any,
                                   method: str = "newsam", *, scale: Any = None,
                                   threshold: float | None = None) -> FocalResult:
    """Focal lengths of both cameras from one fundamental matrix (pixels).

    Newsam, Huynh, Brooks and Pan's essentially linear algorithm (default): self-calibration
    of two unknown focal lengths from F with known principal points, square pixels and no
    skew, with its degenerate configurations reported as such. Use
    :func:`shared_focal_from_fundamental` when both images come from one camera with one
    focal length (it also works on coplanar optical axes, where this cannot), and a
    maximum-likelihood refinement when more than an initial estimate is needed.

    Parameters
    ----------
    F : (3, 3) or (N, 3, 3) array_like
        Fundamental matrices with ``x2^T F x1 = 0`` for pixels ``x1`` (image 1) and ``x2``
        (image 2), any scale and sign, rank 2 (a rank-3 estimate is used through its best
        rank-2 approximation).
    principal_point1, principal_point2 : (2,) or (N, 2) array_like
        Principal points of the camera of ``x1`` and of ``x2``, pixels.
    method : {"newsam", "bougnoux"}
        ``"newsam"``: the linear system (26) solved in closed form (:mod:`selfcal.focal.newsam`).
        ``"bougnoux"``: Bougnoux's formula (:mod:`selfcal.focal.bougnoux`), the reference that
        PoseLib and Theia ship, under the same conventions, conditioning and classification.
    scale : float or (N,) array_like, optional
        Conditioning scale in pixels: centred pixel coordinates are divided by it so that the
        focal lengths are of order 1, and the degeneracy scores are evaluated in those units.
        Default: half the sum of the distances of ``principal_point1`` and
        ``principal_point2`` from the pixel origin,
        i.e. half the image diagonal when the principal points are at the image centres
        (typical focal lengths are 1-3 times that); 1 when both are at the origin (already
        centred coordinates). The estimates do not depend on it except through rounding.
    threshold : float, optional
        Degeneracy threshold on the class scores, default :data:`DEGENERACY_THRESHOLD`.

    Returns
    -------
    FocalResult
        Truthy iff ``status`` is OK. ``f1``, ``f2`` in pixels (None on failure; ``f`` is None).
        For a batch: arrays ``f1``, ``f2`` of shape (N,) (NaN only where ``ok[i]`` is False),
        ``status`` (N,) object array, ``ok`` (N,) bool, and the diagnostics as arrays.

        Status ``DEGENERATE`` (message and ``diagnostics.configuration`` name the class) when
        ``class_i`` or ``class_ii`` is below ``threshold``, or F is zero (pure rotation);
        ``IMAGINARY_FOCAL`` when ``f1^2 <= 0`` or ``f2^2 <= 0`` (raw values in the scores).

        ``diagnostics.scores``: ``class_i``, ``class_ii`` (the scale-free factors (28), (29),
        see :func:`selfcal.focal.newsam.degeneracy_factors`; about [0, 1]); ``factor_28``,
        ``factor_29``, ``det_C`` (the paper's factors and ``|det C|`` in its conditioning
        ``||f3|| = 1``); ``f1_squared``, ``f2_squared`` (raw,
        px^2, also when negative); ``scale``; ``threshold``.
        ``diagnostics.residual``: the distance of the conditioned F from rank 2,
        ``s3 (s1^2 + s2^2)^(1/2) / (s1 s2)`` (``s3 / s2`` within sqrt(2); 0 for an exact
        rank-2 F); ``diagnostics.singular_values``: ``s1, s2, s3`` of the conditioned F
        (``||f3|| = 1``) for a single F (None for a batch, where they would cost ~10 % of the
        time; ``residual`` carries the rank information).

    Raises
    ------
    InputError
        F not (3, 3) or (N, 3, 3), NaN or inf, rank 1; principal points not (2,) or (N, 2),
        not numbers, or beyond 1e9 px (``validation.MAX_PIXEL``); bad ``scale``,
        ``threshold`` or ``method``.

    Notes
    -----
    Conventions: ``x2^T F x1 = 0`` in pixels; ``f1`` is the focal length of the camera of
    ``x1`` (F's right factor ``K1^-1``), ``f2`` that of ``x2``. Newsam et al. write
    ``q = (x, y, -f)`` and ``m'^T F m = 0`` with the right factor ``A^-1`` of the unprimed
    camera: their ``f`` is our ``f1``, their ``f'`` our ``f2`` (only ``f^2`` enters (16, 17),
    so the sign of ``-f`` is immaterial).

    Algorithm (method "newsam"): with the principal points at the origin and F scaled to
    ``||f3|| = 1`` (9), (14) reduces to ``F F^T + mu f3 f3^T = lambda (I - u3 u3^T) + lambda nu
    G2`` (21), three independent equations (26) in ``w = (-mu, lambda nu, lambda)`` (22);
    ``f1^2 = 1 / (1 + mu)`` (18), ``f2^2 = 1 + nu`` (19). They are solved by Cramer's rule
    in a basis-free form (:mod:`selfcal.focal.newsam`); the result equals the paper's SVD
    construction and ``C w = s`` solve (``focal_lengths_newsam(..., solver="svd")``).
    (26) involves F only through ``s1, s2, u1, u2, u3``, so rank 2 is enforced implicitly.

    Degeneracy (section 4): ``det C`` (27) is the product of (28), which equals F33 (31) and
    vanishes iff the optical axes and the baseline are coplanar (class (i): stereo heads with
    vergence only, pure translation, parallel axes), and (29), which vanishes iff one optical
    axis, the baseline and the normal to the baseline and the other axis are coplanar
    (class (ii)). Both are reported as continuous scores, ``class_i``, ``class_ii``
    (:func:`selfcal.focal.newsam.degeneracy_factors`), evaluated in the conditioned
    coordinates: they are the geometric quantities ``|det[t, z1, z2]|`` and ``|z1p . z2p|``
    (unit baseline, optical axes, components perpendicular to the baseline) when the scale
    equals the focal lengths, and within a factor ~2-3 of them for focal lengths 0.7-3 times
    the scale. The default threshold 0.005 comes from the benchmark's degeneracy sweep: at
    1 px noise, below it more than half of the estimates are imaginary (the median error is
    unbounded); above it the median error falls from ~70 % (0.005-0.01) to ~10 % (0.1-0.2)
    and ~2 % (> 0.5), while an exact F is solved exactly (docs/focal.md). Pure translation is
    named when F also has the pattern of ``K2^-T [t]x K1^-1`` (R = I), also above the
    threshold; the baseline along an optical axis makes both scores vanish.

    References
    ----------
    .. [1] G. N. Newsam, D. Q. Huynh, M. J. Brooks, H.-P. Pan, "Recovering unknown focal
       lengths in self-calibration: an essentially linear algorithm and degenerate
       configurations", ISPRS Congress, Vienna, 1996.
    .. [2] S. Bougnoux, "From projective to Euclidean space under any practical situation,
       a criticism of self-calibration", ICCV 1998.

    Examples
    --------
    >>> import numpy as np
    >>> import selfcal
    >>> from selfcal.simulation import general_motion
    >>> from selfcal.geometry import intrinsics
    >>> K1, K2 = intrinsics(700.0, (320, 240)), intrinsics(900.0, (310, 250))
    >>> F = general_motion(rng=1, K1=K1, K2=K2).fundamental(0, 1)
    >>> r = selfcal.focal_lengths_from_fundamental(F, (320, 240), (310, 250))
    >>> bool(r), round(r.f1, 6), round(r.f2, 6)
    (True, 700.0, 900.0)
    """
    request = _request(False, method, threshold, DEGENERACY_THRESHOLD)
    return _solve(F, principal_point1, principal_point2, scale, request, _TWO_NAMES)


def shared_focal_from_fundamental(F: Any, principal_point: Any, method: str = "newsam", *,
                                  principal_point2: Any = None, scale: Any = None,
                                  threshold: float | None = None) -> FocalResult:
    """One focal length shared by both cameras from one fundamental matrix (pixels).

    Newsam et al.'s section 5 (default): the quadratic (39) in ``mu = f^-2 - 1``. Unlike the
    two-focal system it determines f on stereo heads whose optical axes are coplanar with the
    baseline (class (i): the quadratic becomes linear), except where the axes meet at a point
    equidistant from the two centres, or are parallel. Use
    :func:`focal_lengths_from_fundamental` when the focal lengths may differ.

    Parameters
    ----------
    F : (3, 3) or (N, 3, 3) array_like
        Fundamental matrices, ``x2^T F x1 = 0`` in pixels (any scale; rank 2 enforced
        implicitly).
    principal_point : (2,) or (N, 2) array_like
        Principal point, pixels (of both cameras unless ``principal_point2`` is given).
    method : {"newsam", "sturm"}
        ``"newsam"``: the quadratic (39) (:mod:`selfcal.focal.newsam`). ``"sturm"``: Sturm's
        linear equations from the SVD form of the Kruppa equations, with the quadratic Kruppa
        equation where those vanish (:mod:`selfcal.focal.sturm`), the reference.
    principal_point2 : (2,) or (N, 2) array_like, optional
        Principal point of the camera of ``x2`` when it differs from ``principal_point``.
    scale : float or (N,) array_like, optional
        Conditioning scale in pixels, as in :func:`focal_lengths_from_fundamental`.
    threshold : float, optional
        Degeneracy threshold on ``shared_score``, default :data:`SHARED_THRESHOLD`.

    Returns
    -------
    FocalResult
        Truthy iff OK; ``f == f1 == f2`` in pixels (None on failure; NaN in a batch where
        ``ok[i]`` is False). Status ``DEGENERATE`` when the equation does not determine f
        (``shared_score`` below ``threshold``; also F = 0, pure rotation), ``IMAGINARY_FOCAL``
        when no root gives ``f^2 > 0`` (raw ``f_squared`` in the scores).

        ``diagnostics.scores`` (method "newsam"): ``mu`` (chosen root), ``mu_lo <= mu_hi`` (the
        real roots of (39), NaN where absent), ``quad_a, quad_b, quad_c`` (coefficients of
        ``a mu^2 + b mu + c`` over ``s1^2 + s2^2``), ``linear`` (the mu^2 coefficient vanished
        and the linear equation was solved), ``shared_score`` (``|p'(mu)| / (s1^2 + s2^2)``,
        the sensitivity of the root: ``delta f / f ~ f^2 delta p / (2 p'(mu))`` in scaled
        units), ``f_squared`` (raw, px^2), ``class_i``, ``class_ii``,
        ``scale``, ``threshold``; ``diagnostics.residual`` is the relative residual of the
        off-diagonal entries of (36) at the root. Method "sturm": ``shared_score`` (size of
        the linear equations), ``quadratic`` (the fallback was used), ``f_squared``, ...

    Raises
    ------
    InputError
        As :func:`focal_lengths_from_fundamental`.

    Notes
    -----
    With ``A = A'`` (36) holds; its (1, 1) and (2, 2) entries in the singular basis of F are
    equal (37), which reads (38) and expands to the quadratic (39) in ``mu``:
    ``0 = s1^2 - s2^2 + [(u1z^2 + v1z^2) s1^2 - (u2z^2 + v2z^2) s2^2] mu +
    [u1z v1z s1 - u2z v2z s2] F33 mu^2``.

    Root selection: the mu^2 coefficient carries F33 (factor (28)); where it vanishes
    relative to the others (``|a| <= 1e-10 (|b| + |c|)``, class-(i) heads) the linear
    equation is solved. Otherwise a root is admissible when it is real with ``mu > -1``
    (``f^2 = 1 / (1 + mu) > 0``); the paper observes ``mu1 < -1 < mu2`` (one admissible root)
    without a proof: the test suite checks it on 10^4 random configurations, where it held
    in every one (docs/focal.md). If both roots are admissible, the one with the smaller
    residual in the off-diagonal entries of (36) is taken.

    References
    ----------
    .. [1] G. N. Newsam, D. Q. Huynh, M. J. Brooks, H.-P. Pan, ISPRS 1996, section 5.
    .. [2] P. Sturm, "On focal length calibration from two views", CVPR 2001; P. Sturm,
       Z. L. Cheng, P. C. Y. Chen, A. N. Poo, "Focal length calibration from two views: method
       and analysis of singular cases", CVIU 99, 2005.

    Examples
    --------
    >>> import selfcal
    >>> from selfcal.simulation import verging_stereo_head
    >>> F = verging_stereo_head((5.0, 12.0), rng=0, focal=750.0).fundamental(0, 1)
    >>> two = selfcal.focal_lengths_from_fundamental(F, (320, 240), (320, 240))
    >>> two.status.value, two.diagnostics.configuration
    ('DEGENERATE', 'coplanar optical axes')
    >>> one = selfcal.shared_focal_from_fundamental(F, (320, 240))
    >>> bool(one), round(one.f, 6)
    (True, 750.0)
    """
    request = _request(True, method, threshold, SHARED_THRESHOLD)
    second = principal_point if principal_point2 is None else principal_point2
    return _solve(F, principal_point, second, scale, request, _SHARED_NAMES)


def focal_lengths_newsam(F: Any, principal_point1: Any, principal_point2: Any, *,
                         scale: Any = None, threshold: float | None = None,
                         solver: str = "closed-form") -> FocalResult:
    """Newsam et al.'s two focal lengths; :func:`focal_lengths_from_fundamental` with
    ``method="newsam"``.

    ``solver="svd"`` runs the paper literally instead: LAPACK SVD of the conditioned F, the
    matrix ``C`` and vector ``s`` of (26) assembled (:func:`selfcal.focal.newsam_linear_system`)
    and ``C w = s`` solved; the estimates agree with the closed form to rounding (the
    degeneracy scores and classification are shared). It is ~10x slower.
    """
    choice(solver, "solver", ("closed-form", "svd"))
    if solver == "closed-form":
        return focal_lengths_from_fundamental(F, principal_point1, principal_point2, "newsam",
                                              scale=scale, threshold=threshold)
    inputs = validate_inputs(F, principal_point1, principal_point2, scale)
    request = Request(False, "newsam", threshold_value(threshold, DEGENERACY_THRESHOLD))
    return build_result(solve_literal(inputs, request), inputs.F, request, solver="svd")


def focal_lengths_bougnoux(F: Any, principal_point1: Any, principal_point2: Any, *,
                           scale: Any = None, threshold: float | None = None) -> FocalResult:
    """Bougnoux's two focal lengths; :func:`focal_lengths_from_fundamental` with
    ``method="bougnoux"`` (same conventions, conditioning and failure semantics)."""
    return focal_lengths_from_fundamental(F, principal_point1, principal_point2, "bougnoux",
                                          scale=scale, threshold=threshold)


def shared_focal_newsam(F: Any, principal_point: Any, *, principal_point2: Any = None,
                        scale: Any = None, threshold: float | None = None) -> FocalResult:
    """Newsam et al.'s shared focal length (39); :func:`shared_focal_from_fundamental` with
    ``method="newsam"``."""
    return shared_focal_from_fundamental(F, principal_point, "newsam",
                                         principal_point2=principal_point2, scale=scale,
                                         threshold=threshold)


def shared_focal_sturm(F: Any, principal_point: Any, *, principal_point2: Any = None,
                       scale: Any = None, threshold: float | None = None) -> FocalResult:
    """Sturm's shared focal length; :func:`shared_focal_from_fundamental` with
    ``method="sturm"`` (same conventions, conditioning and failure semantics)."""
    return shared_focal_from_fundamental(F, principal_point, "sturm",
                                         principal_point2=principal_point2, scale=scale,
                                         threshold=threshold)
