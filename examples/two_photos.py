"""Focal length from the matches of two photos: two-view geometry, then maximum likelihood.

Run: python examples/two_photos.py [photo1 photo2]   (default: two of the bundled photos)
Needs the images extra: pip install "selfcal[images]"
"""

import sys

import selfcal
from selfcal.datasets import example_images
from selfcal.pipeline import detect_features, load_image, match_features

paths = sys.argv[1:3] if len(sys.argv) >= 3 else example_images()[:2]
images = [load_image(p) for p in paths]
height, width = images[0].shape
matches = match_features(detect_features(images[0]), detect_features(images[1]))

# F once, H once, and what the pair can tell (general, planar, rotation, translation ...)
geometry = selfcal.estimate_two_view_geometry(matches.x1, matches.x2,
                                              image_size=(width, height), rng=0)
print(f"{len(matches.x1)} matches: {geometry.configuration} ({geometry.message})")

if geometry.has_parallax:
    result = selfcal.estimate_focal_lengths(
        matches.x1, matches.x2, image_size=(width, height), rng=0,
        fundamental=(geometry.F, geometry.inliers))  # reuse the robust F, do not refit it
    if result:
        print(f"f = {result.f:.1f} +- {result.f_std:.1f} px")
    else:
        print(result.status, result.diagnostics.message)
