"""Focal lengths from one fundamental matrix (Newsam et al.'s closed forms).

Run: python examples/one_fundamental_matrix.py
"""

import numpy as np

import selfcal
from selfcal.simulation import general_motion

# A simulated camera (f = 800 px, 640 x 480) seen from two positions: its exact F.
scene = general_motion(0)
F = scene.fundamental(0, 1)
pp = tuple(scene.Ks[0][:2, 2])  # the simulated camera's own principal point

shared = selfcal.shared_focal_from_fundamental(F, pp)  # one camera: eq. (39)
if shared:
    print(f"shared focal length: f = {shared.f:.3f} px")
else:
    print(shared.status, shared.diagnostics.message)

both = selfcal.focal_lengths_from_fundamental(F, pp, pp)  # two cameras: eq. (26)
if both:
    print(f"two focal lengths: f1 = {both.f1:.3f} px, f2 = {both.f2:.3f} px")
else:
    print(both.status, both.diagnostics.message)

# A degenerate configuration is a status with a reason, never a number.
translation = selfcal.simulation.pure_translation("X", 0)
r = selfcal.shared_focal_from_fundamental(translation.fundamental(0, 1), pp)
print(f"pure translation: {r.status} ({r.diagnostics.message})")
assert bool(shared) and abs(shared.f - 800.0) < 1e-6 and not r
assert np.isfinite(both.f1) if both else True
