"""A synthetic multi-view scene: 3D points seen by cameras with known intrinsics and poses.

Pose convention: view ``i`` maps world points to its camera frame by ``X_i = R_i X + t_i``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..geometry import fundamental_from_pose, projection_matrix
from ..validation import as_rng

__all__ = ["Scene"]


@dataclass(frozen=True)
class Scene:
    """Ground truth of a simulation.

    Attributes
    ----------
    points : (N, 3) world points.
    Ks : per-view intrinsics (3, 3).
    rotations, translations : per-view pose, ``X_i = R_i X + t_i``.
    image_size : (width, height) in pixels.
    name : a short description of the configuration.
    """

    points: np.ndarray
    Ks: tuple[np.ndarray, ...]
    rotations: tuple[np.ndarray, ...]
    translations: tuple[np.ndarray, ...]
    image_size: tuple[int, int] = (640, 480)
    name: str = ""

    @property
    def num_views(self) -> int:
        return len(self.Ks)

    @property
    def num_points(self) -> int:
        return len(self.points)


    def _check(self, i: int) -> None:
        if not 0 <= i < self.num_views:
            raise InputError(f"view: expected 0..{self.num_views - 1}, got {i}")

    def camera(self, i: int) -> np.ndarray:
        """Projection matrix ``P_i = K_i [R_i | t_i]``."""
        self._check(i)
        return projection_matrix(self.Ks[i], self.rotations[i], self.translations[i])

    def camera_points(self, i: int) -> np.ndarray:
        """Points in the frame of view ``i`` (N, 3)."""
        self._check(i)
        return self.points @ self.rotations[i].T + self.translations[i]

    def project(self, i: int) -> np.ndarray:
        """Noise-free pixel coordinates (N, 2) in view ``i``."""
        Xc = self.camera_points(i) @ self.Ks[i].T
        return Xc[:, :2] / Xc[:, 2:]

    def depths(self, i: int) -> np.ndarray:
        return self.camera_points(i)[:, 2]

    def in_image(self, i: int) -> np.ndarray:
        """Mask of points in front of view ``i`` and inside its image."""
        x = self.project(i)
        w, h = self.image_size
        return (self.depths(i) > 0) & (x[:, 0] >= 0) & (x[:, 0] < w) & (x[:, 1] >= 0) & (
            x[:, 1] < h)

    def relative_pose(self, i: int, j: int) -> tuple[np.ndarray, np.ndarray]:
        """``(R, t)`` with ``X_j = R X_i + t``."""
        self._check(i)
        self._check(j)
        R = self.rotations[j] @ self.rotations[i].T
        return R, self.translations[j] - R @ self.translations[i]

    def fundamental(self, i: int, j: int) -> np.ndarray:
        """Exact F (unit Frobenius norm) with ``x_j^T F x_i = 0``."""
        R, t = self.relative_pose(i, j)
        return fundamental_from_pose(self.Ks[i], self.Ks[j], R, t)

    def homography(self, i: int, j: int) -> np.ndarray:
        """Infinite homography ``K_j R K_i^-1`` (``H[2, 2] = 1`` when possible); it maps the
        images exactly only when the views share a centre (pure rotation)."""
        R, _ = self.relative_pose(i, j)
        H = self.Ks[j] @ R @ np.linalg.inv(self.Ks[i])
        return H / H[2, 2] if abs(H[2, 2]) > 1e-12 else H / np.linalg.norm(H)

    def observations(self, noise: float = 0.0, rng: np.random.Generator | int | None = None
                     ) -> list[np.ndarray]:
        """Pixel coordinates of every point in every view with Gaussian noise of ``noise`` px."""
        g = as_rng(rng)
        return [add_noise(self.project(i), noise, g) for i in range(self.num_views)]


def add_noise(x: np.ndarray, sigma: float, rng: np.random.Generator | int | None = None
              ) -> np.ndarray:
    """Add zero-mean isotropic Gaussian noise of standard deviation ``sigma`` pixels."""
    if sigma < 0:
        raise InputError(f"noise: expected sigma >= 0, got {sigma}")
    x = np.asarray(x, dtype=np.float64)
    if sigma == 0:
        return x.copy()
    return x + as_rng(rng).normal(0.0, sigma, size=x.shape)


def add_outliers(x1: np.ndarray, x2: np.ndarray, fraction: float, image_size: tuple[int, int],
                 rng: np.random.Generator | int | None = None
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Replace a ``fraction`` of the matches by uniformly random points in image 2.

    Returns ``(x1, x2_contaminated, inlier_mask)``; the outliers are chosen at random.
    """
    if not 0 <= fraction < 1:
        raise InputError(f"fraction: expected 0 <= fraction < 1, got {fraction}")
    g = as_rng(rng)
    n = len(x1)
    k = int(round(fraction * n))
    idx = g.choice(n, size=k, replace=False)
    x2 = np.array(x2, dtype=np.float64, copy=True)
    w, h = image_size
    x2[idx] = g.uniform([0, 0], [w, h], size=(k, 2))
    mask = np.ones(n, dtype=bool)
    mask[idx] = False
    return np.asarray(x1, dtype=np.float64), x2, mask
