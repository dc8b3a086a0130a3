"""Self-calibration of a purely rotating camera from homographies (Hartley 1997)."""

from .hartley import calibrate_rotating, rotating_camera_equations

__all__ = ["calibrate_rotating", "rotating_camera_equations"]
