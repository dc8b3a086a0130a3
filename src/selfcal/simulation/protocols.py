"""The experiment protocol of Ma, Vidal, Kosecka and Sastry (2001), section 4.

How the paper's text is read here (it leaves these open):

- Image 500x500 px, 90 degree field of view, ``A = [[250, 0, 250], [0, 250, 250], [0, 0, 1]]``
  (eq. 18): the 2x2 focal-unit image mapped to pixels.
- 20 points with pixel positions uniform in the image of the reference view and depths
  uniform in [100, 400] (focal units), i.e. uniform inside the truncated viewing pyramid in
  image coordinates.
- The motion code (footnote 9) names, per image pair, the rotation axis then the translation
  axis: "XY-YZ-ZX" is rotation about X with translation along Y for the first pair, and so
  on. Every pair is (reference view 0, view k), so n pairs take n + 1 images ("3 to 4 frames").
  Axes are the reference camera's; translation is along the positive axis.
- The T/R ratio is measured at the cloud's nominal centre ``c = (0, 0, 250)``:
  ``|T| = ratio * 2 sin(theta / 2) |c|``, the displacement that the rotation alone gives a
  point at that distance (see :func:`selfcal.simulation.motion_sequence`).
- Pure-rotation codes ("X-Y") have no translation at ``tr_ratio = 0``; with
  ``tr_ratio > 0`` (Figure 4) each view gets a translation in a random direction drawn from
  the trial's rng.
- Gaussian noise of the given standard deviation is added to both coordinates of every
  point in every view; points that leave the image of a rotated view are kept (the paper
  does not say it clips them).
- Error: ``||A - A_est|| / ||A|| * 100`` (Frobenius, both with ``A33 = 1``):
  :func:`selfcal.geometry.intrinsics_error`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..fundamental import fundamental_8pt, homography_dlt
from ..validation import as_rng
from .motions import motion_sequence
from .scene import Scene

__all__ = ["MA_INTRINSICS", "MaTrial", "ma_protocol", "parse_motion_code"]

MA_INTRINSICS = np.array([[250.0, 0.0, 250.0], [0.0, 250.0, 250.0], [0.0, 0.0, 1.0]])
MA_IMAGE_SIZE = (500, 500)


def parse_motion_code(code: str) -> list[tuple[str, str | None]]:
    """``"XY-YZ-ZX"`` -> ``[("X", "Y"), ("Y", "Z"), ("Z", "X")]``; ``"X-Y"`` -> rotations only."""
    out: list[tuple[str, str | None]] = []
    for part in code.upper().split("-"):
        if len(part) not in (1, 2) or any(c not in "XYZ" for c in part):
            raise InputError(
                f"motion code: expected pairs like 'XY-YZ-ZX' or axes like 'X-Y', got {code!r}")
        out.append((part[0], part[1] if len(part) == 2 else None))
    return out


@dataclass(frozen=True)
class MaTrial:
    """One trial: the true scene, its noisy observations (one (N, 2) array per view) and the
    image pairs whose F or H are used (default: view 0 with each other view, the paper's
    reading; consecutive frames are another choice)."""

    scene: Scene
    observations: tuple[np.ndarray, ...]
    code: str
    pairs: tuple[tuple[int, int], ...] = ()

    def __post_init__(self) -> None:
        if not self.pairs:
            object.__setattr__(self, "pairs",
                               tuple((0, k) for k in range(1, self.scene.num_views)))

    @property
    def K(self) -> np.ndarray:
        return self.scene.Ks[0]

    def exact_fundamentals(self) -> list[np.ndarray]:
        return [self.scene.fundamental(i, j) for i, j in self.pairs]

    def exact_homographies(self) -> list[np.ndarray]:
        return [self.scene.homography(i, j) for i, j in self.pairs]

    def fundamentals(self, normalization: str = "isotropic") -> list[np.ndarray]:
        """F of each pair by the normalized 8-point algorithm on the noisy observations."""
        obs = self.observations
        return [fundamental_8pt(obs[i], obs[j], normalization=normalization)
                for i, j in self.pairs]

    def homographies(self) -> list[np.ndarray]:
        """H of each pair by the normalized DLT on the noisy observations."""
        obs = self.observations
        return [homography_dlt(obs[i], obs[j]) for i, j in self.pairs]


def ma_protocol(code: str = "XX-YY-ZZ", angle_deg: float = 20.0, tr_ratio: float = 1.0,
                noise: float = 0.0, rng: np.random.Generator | int | None = None, *,
                num_points: int = 20, motions: list[tuple[object, object]] | None = None
                ) -> MaTrial:
    """Draw one trial of Ma et al.'s section-4 protocol (see the module docstring).

    Parameters
    ----------
    code : motion code such as ``"XX-YY-ZZ"`` (parallel), ``"XY-YZ-ZX"`` (perpendicular) or
        ``"X-Y"`` (pure rotation).
    angle_deg : rotation angle of every pair, degrees.
    tr_ratio : T/R ratio at the cloud centre.
    noise : standard deviation of the pixel noise.
    motions : explicit ``(rotation_axis, translation_direction)`` vectors overriding ``code``
        (Figure 10's axes at an angle phi, say).
    """
    g = as_rng(rng)
    if motions is None:
        parsed = parse_motion_code(code)
        if all(t is None for _, t in parsed):
            # drawn even at tr_ratio = 0 so that a sweep over the ratio sees the same scenes
            dirs = g.normal(size=(len(parsed), 3))
            motions = [(r, d / np.linalg.norm(d) if tr_ratio > 0 else None)
                       for (r, _), d in zip(parsed, dirs)]
        else:
            motions = list(parsed)
    scene = motion_sequence(motions, angle_deg, tr_ratio, g, K=MA_INTRINSICS,
                            num_points=num_points, image_size=MA_IMAGE_SIZE, name=code)
    return MaTrial(scene=scene, observations=tuple(scene.observations(noise, g)), code=code)
