"""Camera models with lens distortion, named as COLMAP names them and convertible to OpenCV's.

Every model maps a normalized point ``n = (X / Z, Y / Z)`` to a distorted normalized point
``u`` and then to pixels ``f u + (cx, cy)``:

* ``SIMPLE_PINHOLE`` (f, cx, cy): ``u = n``.
* ``SIMPLE_RADIAL`` (f, cx, cy, k1): ``u = n (1 + k1 r^2)``, ``r = |n|``.
* ``RADIAL`` (f, cx, cy, k1, k2): ``u = n (1 + k1 r^2 + k2 r^4)`` (OpenCV's k1, k2).
* ``DIVISION`` (f, cx, cy, lambda): Fitzgibbon's one-parameter division model, defined from
  the distorted side: ``n = u / (1 + lambda |u|^2)``.

Undistortion of the polynomial models is Newton's method on the radius (to 1e-12 relative);
the division model undistorts in closed form and distorts by the root of a quadratic.

References: A. Fitzgibbon, "Simultaneous linear estimation of multiple view geometry and lens
distortion", CVPR 2001; COLMAP's camera models (colmap.github.io/cameras.html).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError

__all__ = ["CAMERA_MODELS", "Camera"]

#: Model name -> the names of its distortion parameters.
CAMERA_MODELS = {"SIMPLE_PINHOLE": (), "SIMPLE_RADIAL": ("k1",), "RADIAL": ("k1", "k2"),
                 "DIVISION": ("lambda",)}
#: Newton iterations of the polynomial undistortion (it converges in 3-6 on real lenses).
UNDISTORT_ITERATIONS = 30


@dataclass(frozen=True)
class Camera:
    """One camera: ``model``, focal length ``f``, principal point, distortion ``params``."""

    model: str
    f: float
    cx: float
    cy: float
    params: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        if self.model not in CAMERA_MODELS:
            raise InputError(f"model: expected one of {sorted(CAMERA_MODELS)}, got "
                             f"{self.model!r}")
        want = len(CAMERA_MODELS[self.model])
        if len(self.params) != want:
            raise InputError(f"params: {self.model} has {want} distortion parameter(s), got "
                             f"{len(self.params)}")
        vals = (self.f, self.cx, self.cy, *self.params)
        if not all(np.isfinite(v) for v in vals) or self.f <= 0:
            raise InputError(f"camera: expected finite values and f > 0, got {vals}")

    @property
    def K(self) -> np.ndarray:
        return np.array([[self.f, 0.0, self.cx], [0.0, self.f, self.cy], [0.0, 0.0, 1.0]])

    # ------------------------------------------------------------------- normalized plane
    def distort(self, n: np.ndarray) -> np.ndarray:
        """Distorted normalized points ``u`` (N, 2) of undistorted ``n`` (N, 2)."""
        n = np.asarray(n, dtype=np.float64)
        if self.model == "SIMPLE_PINHOLE":
            return n.copy()
        r2 = np.sum(n * n, axis=1)
        if self.model == "DIVISION":
            (lam,) = self.params
            # n = u / (1 + lam |u|^2): with s = |u|, lam |n| s^2 - s + |n| = 0, the root
            # that tends to |n| as lam -> 0
            rn = np.sqrt(r2)
            disc = 1.0 - 4.0 * lam * r2
            if np.any(disc < 0):
                raise InputError("distort: points beyond the division model's image circle")
            s = np.where(rn > 0, 2.0 * rn / (1.0 + np.sqrt(disc)), 0.0)
            scale = np.divide(s, rn, out=np.ones_like(rn), where=rn > 0)
            return n * scale[:, None]
        return n * self._radial_factor(r2)[:, None]

    def undistort(self, u: np.ndarray, *, beyond: str = "raise") -> np.ndarray:
        """Undistorted normalized points ``n`` (N, 2) of distorted ``u`` (N, 2).

        A point beyond the radius the distortion reaches (a strong barrel polynomial, or a
        division model's ``1 + lambda |u|^2 <= 0``) has no undistorted point: ``beyond``
        ``"raise"`` raises InputError, ``"nan"`` returns NaN for it.
        """
        if beyond not in ("raise", "nan"):
            raise InputError(f"beyond: expected 'raise' or 'nan', got {beyond!r}")
        u = np.asarray(u, dtype=np.float64)
        if self.model == "SIMPLE_PINHOLE":
            return u.copy()
        ru2 = np.sum(u * u, axis=1)
        if self.model == "DIVISION":
            (lam,) = self.params
            den = 1.0 + lam * ru2
            if np.any(den <= 0) and beyond == "raise":
                raise InputError("undistort: points beyond the division model's image circle")
            with np.errstate(divide="ignore", invalid="ignore"):
                return np.where((den > 0)[:, None], u / den[:, None], np.nan)
        # Newton on the radius: rho (1 + k1 rho^2 + k2 rho^4) = |u|
        ru = np.sqrt(ru2)
        rho = ru.copy()
        k1, k2 = (*self.params, 0.0)[:2]
        for _ in range(UNDISTORT_ITERATIONS):
            g = rho * (1 + k1 * rho**2 + k2 * rho**4) - ru
            dg = 1 + 3 * k1 * rho**2 + 5 * k2 * rho**4
            step = np.divide(g, dg, out=np.zeros_like(g), where=dg != 0)
            rho = rho - step
            if np.all(np.abs(step) <= 1e-15 * np.maximum(ru, 1e-300)):
                break
        g = rho * (1 + k1 * rho**2 + k2 * rho**4) - ru
        # beyond the radius where the polynomial stops growing there is no undistorted
        # point: a strong barrel k1 < 0 reaches its maximum at rho^2 = -1 / (3 k1); the
        # root must also be on the rising branch that starts at 0
        dg = 1 + 3 * k1 * rho**2 + 5 * k2 * rho**4
        bad = ~np.isfinite(rho) | (np.abs(g) > 1e-9 * np.maximum(ru, 1.0)) | (dg <= 0)
        if np.any(bad) and beyond == "raise":
            raise InputError("undistort: points beyond the radius this distortion reaches")
        scale = np.divide(rho, ru, out=np.ones_like(ru), where=ru > 0)
        return np.where(bad[:, None], np.nan, u * scale[:, None])

    def _radial_factor(self, r2: np.ndarray) -> np.ndarray:
        k1, k2 = (*self.params, 0.0)[:2]
        return 1.0 + k1 * r2 + k2 * r2 * r2

    def distort_jacobian(self, n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(du/dn (N, 2, 2), du/dparams (N, 2, P))`` at undistorted ``n``."""
        n = np.asarray(n, dtype=np.float64)
        N = len(n)
        eye = np.broadcast_to(np.eye(2), (N, 2, 2))
        if self.model == "SIMPLE_PINHOLE":
            return eye.copy(), np.zeros((N, 2, 0))
        if self.model == "DIVISION":
            # u = n (1 + lam |u|^2), differentiated:
            # (I - 2 lam n u^T) du = (1 + lam |u|^2) dn + n |u|^2 dlam
            u = self.distort(n)
            (lam,) = self.params
            ru2 = np.sum(u * u, axis=1)
            Binv = np.linalg.inv(eye - 2.0 * lam * np.einsum("ni,nj->nij", n, u))
            dudn = (1.0 + lam * ru2)[:, None, None] * Binv
            dudl = np.einsum("nij,nj->ni", Binv, n * ru2[:, None])[:, :, None]
            return dudn, dudl
        r2 = np.sum(n * n, axis=1)
        k1, k2 = (*self.params, 0.0)[:2]
        d = self._radial_factor(r2)
        dudn = d[:, None, None] * eye + (2.0 * (k1 + 2.0 * k2 * r2))[:, None, None] * \
            np.einsum("ni,nj->nij", n, n)
        cols = [n * r2[:, None], n * (r2 * r2)[:, None]][:len(self.params)]
        return dudn, np.stack(cols, axis=2)

    # ------------------------------------------------------------------------ pixels
    def project(self, X: np.ndarray) -> np.ndarray:
        """Pixels (N, 2) of points ``X`` (N, 3) in the camera frame (Z > 0)."""
        X = np.asarray(X, dtype=np.float64)
        if X.ndim != 2 or X.shape[1] != 3 or np.any(X[:, 2] <= 0):
            raise InputError("project: expected (N, 3) points with Z > 0")
        u = self.distort(X[:, :2] / X[:, 2:])
        return u * self.f + [self.cx, self.cy]

    def undistort_pixels(self, xy: np.ndarray, *, beyond: str = "raise") -> np.ndarray:
        """The pixels (N, 2) a pinhole with the same f and principal point would see
        (``beyond`` as in :meth:`undistort`)."""
        xy = np.asarray(xy, dtype=np.float64)
        n = self.undistort((xy - [self.cx, self.cy]) / self.f, beyond=beyond)
        return n * self.f + [self.cx, self.cy]

    # ------------------------------------------------------------------- conversions
    def opencv_coefficients(self, max_radius: float | None = None) -> np.ndarray:
        """OpenCV's ``(k1, k2, p1, p2, k3)``: the polynomial models as they are; the division
        model by least squares of ``u = n (1 + k1 r^2 + k2 r^4 + k3 r^6)`` over undistorted
        radii up to ``max_radius`` (normalized; default that of a 60-degree half-angle)."""
        out = np.zeros(5)
        if self.model in ("SIMPLE_RADIAL", "RADIAL"):
            out[:len(self.params)] = self.params
            return out
        if self.model == "SIMPLE_PINHOLE":
            return out
        rmax = np.tan(np.radians(60.0)) if max_radius is None else float(max_radius)
        rho = np.linspace(1e-3, rmax, 200)
        try:
            s = self.distort(np.column_stack([rho, np.zeros_like(rho)]))[:, 0]
        except InputError:
            raise InputError("opencv_coefficients: the division model does not reach "
                             f"radius {rmax:g}; pass a smaller max_radius") from None
        A = np.column_stack([rho**3, rho**5, rho**7])
        k = np.linalg.lstsq(A, s - rho, rcond=None)[0]
        out[[0, 1, 4]] = k
        return out
