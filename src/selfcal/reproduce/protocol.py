"""Ma et al.'s section-4 trials for any camera and pairing, and the coordinate frame the
calibrators solve in.

The frame. Every calibrator preconditions its input by
:func:`selfcal.geometry.image_transform` (image centre to 0, longer side to [-1, 1]) before
solving its linear system. That choice is not innocent on the paper's camera: it maps
``A = [[250, 0, 250], [0, 250, 250], [0, 0, 1]]`` of a 500x500 image to exactly the identity,
where, for instance, the parallel renormalization is exact for every motion (docs). The
paper solved in pixels: the calibrators are then called with ``precondition=False``
(:func:`preconditions`), and the true image size still bounds a plausible K.
:func:`solver_frame` keeps the hook for a change of coordinates ``x_in = S x`` (identity in
both frames).
"""

from __future__ import annotations

import numpy as np

from ..geometry import rotation_about
from ..simulation import AXES, Scene, motion_sequence, parse_motion_code, points_in_view
from ..simulation.protocols import MA_IMAGE_SIZE, MaTrial
from ..validation import choice
from ._runner import Options

__all__ = ["FRAMES", "Trial", "from_solver", "make_trial", "preconditions", "solver_frame",
           "to_solver_fundamental", "to_solver_homography", "to_solver_points"]

#: The coordinate frames the calibrators can solve in.
FRAMES = ("pixels", "preconditioned")

DEPTH_RANGE = (100.0, 400.0)


def solver_frame(frame: str, image_size: tuple[int, int]
                 ) -> tuple[np.ndarray, tuple[int, int]]:
    """``(S, size)``: the calibrator gets ``x_in = S x`` and ``image_size=size``; both
    frames use the pixels as they are (``S = I``) and the true size, and differ only in
    :func:`preconditions`."""
    choice(frame, "frame", FRAMES)
    return np.eye(3), tuple(image_size)


def preconditions(frame: str) -> bool:
    """The calibrators' ``precondition`` flag of ``frame``: True for "preconditioned",
    False for "pixels" (the linear system solved in pixels, as the paper)."""
    return choice(frame, "frame", FRAMES) == "preconditioned"


def to_solver_fundamental(F: np.ndarray, S: np.ndarray) -> np.ndarray:
    """``F_in = S^-T F S^-1`` (``x2_in^T F_in x1_in = 0``), unit norm."""
    Si = np.linalg.inv(S)
    Fi = Si.T @ F @ Si
    return Fi / np.linalg.norm(Fi)


def to_solver_homography(H: np.ndarray, S: np.ndarray) -> np.ndarray:
    return S @ H @ np.linalg.inv(S)


def to_solver_points(x: np.ndarray, S: np.ndarray) -> np.ndarray:
    return x @ S[:2, :2].T + S[:2, 2]


def from_solver(K_in: np.ndarray, S: np.ndarray) -> np.ndarray:
    """Pixel ``K = S^-1 K_in`` (``K33 = 1``)."""
    K = np.linalg.solve(S, K_in)
    return K / K[2, 2]


#: One trial of the papers' protocols (:class:`selfcal.simulation.MaTrial`, any pairing).
Trial = MaTrial

def _axis(a: object) -> np.ndarray:
    return AXES[a] if isinstance(a, str) else np.asarray(a, dtype=float)


def _chain_scene(motions: list[tuple[object, object]], angle_deg: float, tr_ratio: float,
                 g: np.random.Generator, K: np.ndarray, num_points: int, name: str) -> Scene:
    """Views where motion k takes view k-1 to view k, in view k-1's axes (the paper's
    "between consecutive frames"). Same draws and T/R convention as
    :func:`selfcal.simulation.motion_sequence`."""
    X = points_in_view(K, MA_IMAGE_SIZE, num_points, DEPTH_RANGE, g)
    theta = np.radians(angle_deg)
    t_norm = tr_ratio * 2.0 * np.sin(theta / 2.0) * np.mean(DEPTH_RANGE)
    Rs, ts = [np.eye(3)], [np.zeros(3)]
    for rot_axis, trans_dir in motions:
        R = rotation_about(_axis(rot_axis), theta)
        T = np.zeros(3) if trans_dir is None or t_norm == 0 else (
            _axis(trans_dir) / np.linalg.norm(_axis(trans_dir)) * t_norm)
        Rs.append(R @ Rs[-1])
        ts.append(R @ ts[-1] + T)
    return Scene(points=X, Ks=tuple([K] * len(Rs)), rotations=tuple(Rs),
                 translations=tuple(ts), image_size=MA_IMAGE_SIZE, name=name)


def make_trial(code: str, angle_deg: float, tr_ratio: float, noise: float,
               g: np.random.Generator, opts: Options, *,
               motions: list[tuple[object, object]] | None = None,
               num_points: int = 20) -> Trial:
    """A trial of :func:`selfcal.simulation.ma_protocol` with ``opts.K`` and ``opts.pairing``.

    "reference": view k relates to view 0 by motion k (the protocol module's reading), pairs
    (0, k). "consecutive": motion k takes view k-1 to view k, pairs (k-1, k). With the
    paper's camera and the reference pairing the trial is exactly ``ma_protocol``'s (same
    draws in the same order).
    """
    if motions is None:
        parsed = parse_motion_code(code)
        if all(d is None for _, d in parsed):
            # as ma_protocol: drawn even at ratio 0, so a sweep over the ratio sees one scene
            dirs = g.normal(size=(len(parsed), 3))
            motions = [(r, d / np.linalg.norm(d) if tr_ratio > 0 else None)
                       for (r, _), d in zip(parsed, dirs)]
        else:
            motions = list(parsed)
    if opts.pairing == "reference":
        scene = motion_sequence(motions, angle_deg, tr_ratio, g, K=opts.K, num_points=num_points,
                                image_size=MA_IMAGE_SIZE, depth_range=DEPTH_RANGE, name=code)
        pairs = tuple((0, k) for k in range(1, scene.num_views))
    else:
        scene = _chain_scene(motions, angle_deg, tr_ratio, g, opts.K, num_points, code)
        pairs = tuple((k - 1, k) for k in range(1, scene.num_views))
    return Trial(scene, tuple(scene.observations(noise, g)), code, pairs)
