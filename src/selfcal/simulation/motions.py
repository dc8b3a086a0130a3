"""Seeded generators of scenes and camera motions, one per configuration the papers discuss.

Every generator takes ``rng`` (a numpy Generator, an int seed or None) and returns a
:class:`~selfcal.simulation.scene.Scene` whose first view is the world frame
(``R_0 = I, t_0 = 0``) unless stated. Units are arbitrary (the scale of a scene is not
observable); pixel units are set by the intrinsics.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..errors import InputError
from ..geometry import intrinsics, rotation_about, rotation_from_axis_angle
from ..validation import as_rng, as_vector
from .scene import Scene

__all__ = [
    "AXES",
    "general_motion",
    "look_at",
    "motion_sequence",
    "orbital_motion",
    "planar_scene",
    "points_in_view",
    "pure_rotation",
    "pure_translation",
    "random_rotation",
    "verging_stereo_head",
]

#: Unit vectors named as in Ma et al.'s motion codes.
AXES = {"X": np.array([1.0, 0.0, 0.0]), "Y": np.array([0.0, 1.0, 0.0]),
        "Z": np.array([0.0, 0.0, 1.0])}


def _axis(a: str | Sequence[float] | np.ndarray, name: str) -> np.ndarray:
    if isinstance(a, str):
        if a.upper() not in AXES:
            raise InputError(f"{name}: expected 'X', 'Y', 'Z' or a 3-vector, got {a!r}")
        return AXES[a.upper()]
    v = as_vector(a, name, 3)
    n = np.linalg.norm(v)
    if n == 0:
        raise InputError(f"{name}: expected a non-zero vector")
    return v / n


def _default_K(K: np.ndarray | None, image_size: tuple[int, int], focal: float) -> np.ndarray:
    if K is not None:
        return np.asarray(K, dtype=np.float64)
    w, h = image_size
    # (w/2, h/2): half a pixel off the image centre, as real principal points are off it
    return intrinsics(focal, (w / 2.0, h / 2.0))


def look_at(centre: np.ndarray, target: np.ndarray, up: np.ndarray = (0.0, -1.0, 0.0),
            roll: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Pose ``(R, t)`` (``X_cam = R X + t``) of a camera at ``centre`` whose optical axis
    points at ``target``; image y runs along ``-up`` (y down), ``roll`` rad about the axis."""
    c = np.asarray(centre, dtype=np.float64)
    z = np.asarray(target, dtype=np.float64) - c
    nz = np.linalg.norm(z)
    if nz == 0:
        raise InputError("look_at: centre and target coincide")
    z /= nz
    u = np.asarray(up, dtype=np.float64)
    x = np.cross(-u, z)  # image x = right, with y = z cross x pointing "down" = -up
    if np.linalg.norm(x) < 1e-9:  # looking along up: any perpendicular will do
        x = np.cross([1.0, 0.0, 0.0], z) if abs(z[0]) < 0.9 else np.cross([0.0, 1.0, 0.0], z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    R = np.stack([x, y, z])
    if roll:
        R = rotation_about([0.0, 0.0, 1.0], roll) @ R
    return R, -R @ c


def random_rotation(rng: np.random.Generator | int | None, max_angle: float = np.pi
                    ) -> np.ndarray:
    """A rotation about a uniformly random axis by an angle uniform in [0, max_angle]."""
    g = as_rng(rng)
    axis = g.normal(size=3)
    axis /= np.linalg.norm(axis)
    return rotation_from_axis_angle(axis * g.uniform(0.0, max_angle))


def points_in_view(K: np.ndarray, image_size: tuple[int, int], n: int,
                   depth_range: tuple[float, float], rng: np.random.Generator | int | None,
                   margin: float = 0.0) -> np.ndarray:
    """``n`` points of camera ``K`` at the origin looking along +Z: pixels uniform in the image
    (shrunk by ``margin`` px each side), depths uniform in ``depth_range``."""
    g = as_rng(rng)
    w, h = image_size
    px = g.uniform([margin, margin], [w - margin, h - margin], size=(n, 2))
    z = g.uniform(depth_range[0], depth_range[1], size=n)
    rays = np.linalg.solve(K, np.column_stack([px, np.ones(n)]).T).T
    return rays / rays[:, 2:] * z[:, None]


def _scene(points, Ks, poses, image_size, name) -> Scene:
    return Scene(points=np.asarray(points, dtype=np.float64), Ks=tuple(Ks),
                 rotations=tuple(np.asarray(R, dtype=np.float64) for R, _ in poses),
                 translations=tuple(np.asarray(t, dtype=np.float64) for _, t in poses),
                 image_size=tuple(image_size), name=name)


def general_motion(rng: np.random.Generator | int | None = None, *, num_points: int = 100,
                   K1: np.ndarray | None = None, K2: np.ndarray | None = None,
                   focal: float = 800.0, image_size: tuple[int, int] = (640, 480),
                   depth_range: tuple[float, float] = (4.0, 8.0),
                   baseline: tuple[float, float] = (1.0, 2.0),
                   jitter_deg: float = 8.0) -> Scene:
    """Two views in general position: camera 2 at a random centre (distance ``baseline``
    from camera 1), looking at the cloud centre with a random jitter and roll, so that the
    rotation axis, translation and optical axes are in no special relation."""
    g = as_rng(rng)
    K1 = _default_K(K1, image_size, focal)
    K2 = K1 if K2 is None else np.asarray(K2, dtype=np.float64)
    X = points_in_view(K1, image_size, num_points, depth_range, g, margin=10)
    centre = np.array([0.0, 0.0, np.mean(depth_range)])
    d = g.normal(size=3)
    d[2] *= 0.5  # mostly sideways, as hand-held photos are
    d /= np.linalg.norm(d)
    C2 = d * g.uniform(*baseline)
    target = centre + g.normal(size=3) * np.tan(np.radians(jitter_deg)) * centre[2] / 2
    R2, t2 = look_at(C2, target, roll=g.uniform(-0.3, 0.3))
    return _scene(X, [K1, K2], [(np.eye(3), np.zeros(3)), (R2, t2)], image_size, "general")


def motion_sequence(motions: Sequence[tuple[object, object]], angle_deg: float,
                    tr_ratio: float, rng: np.random.Generator | int | None = None, *,
                    K: np.ndarray | None = None, num_points: int = 20,
                    image_size: tuple[int, int] = (500, 500),
                    depth_range: tuple[float, float] = (100.0, 400.0),
                    name: str = "") -> Scene:
    """A reference view and one view per motion ``(rotation_axis, translation_direction)``.

    View ``k`` (k = 1..n) relates to view 0 by ``X_k = R_k X_0 + T_k`` with
    ``R_k = exp(hat(axis_k) * angle)``. The T/R ratio is measured at the cloud's nominal
    centre ``c = (0, 0, mean(depth_range))``: ``|T_k| = tr_ratio * 2 sin(angle / 2) |c|``, the
    displacement that the rotation gives a point at the centre's distance from the camera
    (for an axis perpendicular to the line of sight). A ``None`` translation direction, or
    ``tr_ratio = 0``, means pure rotation.
    """
    g = as_rng(rng)
    K = _default_K(K, image_size, 250.0)
    X = points_in_view(K, image_size, num_points, depth_range, g)
    theta = np.radians(angle_deg)
    c = np.mean(depth_range)
    t_norm = tr_ratio * 2.0 * np.sin(theta / 2.0) * c
    poses = [(np.eye(3), np.zeros(3))]
    for rot_axis, trans_dir in motions:
        R = rotation_about(_axis(rot_axis, "rotation axis"), theta)
        t = np.zeros(3) if trans_dir is None or t_norm == 0 else (
            _axis(trans_dir, "translation direction") * t_norm)
        poses.append((R, t))
    return _scene(X, [K] * len(poses), poses, image_size, name or "motion sequence")


def orbital_motion(num_views: int = 3, step_deg: float = 20.0,
                   rng: np.random.Generator | int | None = None, *, radius: float = 10.0,
                   num_points: int = 100, K: np.ndarray | None = None, focal: float = 800.0,
                   image_size: tuple[int, int] = (640, 480), object_radius: float = 2.0,
                   elevation_deg: float = 0.0) -> Scene:
    """Cameras on a circle of ``radius`` about the world Y axis, all looking at the centre.

    Every relative motion rotates about an axis parallel to Y and translates in the circle's
    plane: the rotation axis is perpendicular to the translation (Ma et al.'s perpendicular
    case; Figure 1's orbital motion). ``elevation_deg`` raises the circle above the object.
    Here the world frame is the object's, not the first camera's.
    """
    g = as_rng(rng)
    K = _default_K(K, image_size, focal)
    X = g.uniform(-1.0, 1.0, size=(num_points, 3)) * object_radius / np.sqrt(3)
    start = g.uniform(0, 2 * np.pi)
    el = np.radians(elevation_deg)
    poses = []
    for k in range(num_views):
        a = start + np.radians(step_deg) * k
        C = radius * np.array([np.cos(el) * np.sin(a), -np.sin(el), -np.cos(el) * np.cos(a)])
        poses.append(look_at(C, np.zeros(3), up=(0.0, -1.0, 0.0)))
    return _scene(X, [K] * num_views, poses, image_size, "orbital")


def pure_rotation(axes: Sequence[object] = ("X", "Y"), angle_deg: float = 20.0,
                  rng: np.random.Generator | int | None = None, *, K: np.ndarray | None = None,
                  num_points: int = 50, image_size: tuple[int, int] = (640, 480),
                  focal: float = 800.0, depth_range: tuple[float, float] = (4.0, 8.0)
                  ) -> Scene:
    """A camera rotating about its centre: view k is rotated by ``angle_deg`` about ``axes[k-1]``
    relative to view 0. The pairs are related by homographies ``K R K^-1``; F is undefined."""
    g = as_rng(rng)
    K = _default_K(K, image_size, focal)
    X = points_in_view(K, image_size, num_points, depth_range, g, margin=10)
    poses = [(np.eye(3), np.zeros(3))] + [
        (rotation_about(_axis(a, "axis"), np.radians(angle_deg)), np.zeros(3)) for a in axes]
    return _scene(X, [K] * len(poses), poses, image_size, "pure rotation")


def pure_translation(direction: object = "X", rng: np.random.Generator | int | None = None,
                     *, K: np.ndarray | None = None, num_points: int = 100,
                     image_size: tuple[int, int] = (640, 480), focal: float = 800.0,
                     depth_range: tuple[float, float] = (4.0, 8.0), baseline: float = 1.0
                     ) -> Scene:
    """Two views with ``R = I``: F is skew-symmetric and says nothing about the focal length."""
    g = as_rng(rng)
    K = _default_K(K, image_size, focal)
    X = points_in_view(K, image_size, num_points, depth_range, g, margin=10)
    t = _axis(direction, "direction") * baseline
    return _scene(X, [K, K], [(np.eye(3), np.zeros(3)), (np.eye(3), t)], image_size,
                  "pure translation")


def verging_stereo_head(vergence_deg: tuple[float, float] = (5.0, 5.0),
                        rng: np.random.Generator | int | None = None, *,
                        K1: np.ndarray | None = None, K2: np.ndarray | None = None,
                        focal: float = 800.0, image_size: tuple[int, int] = (640, 480),
                        baseline: float = 1.0, distance: float = 6.0, num_points: int = 100,
                        elevation_deg: float = 0.0) -> Scene:
    """Two cameras at ``(-b/2, 0, 0)`` and ``(b/2, 0, 0)``, each turned inward about the world
    Y axis by its vergence angle: both optical axes lie in the plane of the baseline, the
    degenerate class (i) of Newsam et al. (coplanar optical axes). ``elevation_deg`` tilts
    camera 2's axis out of that plane (about its own x axis) to leave the degenerate class.
    Here the world frame is the head's; points are around ``(0, 0, distance)``.
    """
    g = as_rng(rng)
    K1 = _default_K(K1, image_size, focal)
    K2 = K1 if K2 is None else np.asarray(K2, dtype=np.float64)
    X = np.array([0.0, 0.0, distance]) + g.uniform(-1, 1, size=(num_points, 3)) * [
        1.5, 1.0, 1.5]
    poses = []
    for sign, v in ((-1.0, vergence_deg[0]), (1.0, vergence_deg[1])):
        C = np.array([sign * baseline / 2, 0.0, 0.0])
        # turning inward: camera on the left (sign -1) turns right, about +Y
        Ry = rotation_about([0.0, 1.0, 0.0], -sign * np.radians(v))
        R = Ry.T  # X_cam = R (X - C): the camera's axes are the columns of Ry
        poses.append((R, -R @ C))
    if elevation_deg:
        R2, _ = poses[1]
        R2 = rotation_about([1.0, 0.0, 0.0], np.radians(elevation_deg)) @ R2
        poses[1] = (R2, -R2 @ np.array([baseline / 2, 0.0, 0.0]))
    return _scene(X, [K1, K2], poses, image_size, "verging stereo head")


def planar_scene(rng: np.random.Generator | int | None = None, *, num_points: int = 100,
                 K: np.ndarray | None = None, focal: float = 800.0,
                 image_size: tuple[int, int] = (640, 480), distance: float = 6.0,
                 tilt_deg: float = 20.0) -> Scene:
    """General two-view motion over a plane: every match obeys one homography, and F is
    not determined by the matches (a one-parameter family fits them)."""
    g = as_rng(rng)
    base = general_motion(g, num_points=num_points, K1=K, focal=focal, image_size=image_size,
                          depth_range=(distance, distance))
    n = rotation_about([1.0, 0.0, 0.0], np.radians(tilt_deg)) @ np.array([0.0, 0.0, 1.0])
    # intersect each point's ray with the plane n . X = distance
    rays = base.points / base.points[:, 2:]
    X = rays * (distance / (rays @ n))[:, None]
    return Scene(points=X, Ks=base.Ks, rotations=base.rotations,
                 translations=base.translations, image_size=image_size, name="planar scene")
