"""Regression: a view whose initial pose is far off must not leave the bundle adjustment.

On the openMVG Sceaux castle set (11 photos, a walk past a facade) the pose of the last
view, chained from a weak pair (12 shared points, some of them wrong tracks), started
hundreds of pixels off; the inlier re-selection rejected all its observations, its pose was
then constrained by nothing and the normal equations were singular (DEGENERATE). A view
left without inliers is now resected from the current points before the next re-selection.

A synthetic reproduction (a walk past a facade with a weak last view) is still missing:
the scenes tried so far either recover without the resection or fail with it too.
"""

from __future__ import annotations

import numpy as np
import pytest

#: The refined Sceaux focal length against the data set's K (2905.88 px): the pinhole model
#: without distortion lands about 7 % above it.
SCEAUX_FOCAL_TOLERANCE = 0.10
SCEAUX_FOCAL = 2905.88


@pytest.mark.slow
def test_sceaux_bundle_adjustment_converges(shared_data):
    import selfcal
    from selfcal.datasets import load_sceaux

    r = selfcal.calibrate_images(load_sceaux(shared_data).images)
    assert r
    sc = r.diagnostics.scores
    assert sc["refinement"]["status"] == "OK", sc["refinement"]["message"]
    assert abs(sc["refined_focal"] / SCEAUX_FOCAL - 1) < SCEAUX_FOCAL_TOLERANCE
    assert np.isfinite(sc["refined_std"]) and 0 < sc["refined_std"] < 0.02 * SCEAUX_FOCAL
    assert abs(r.f / SCEAUX_FOCAL - 1) < SCEAUX_FOCAL_TOLERANCE
