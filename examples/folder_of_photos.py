"""K of one camera from a folder of its photos (the whole pipeline).

Run: python examples/folder_of_photos.py [FOLDER]   (default: the bundled Merton College photos)
Needs the images extra: pip install "selfcal[images]"
"""

import sys
from pathlib import Path

import selfcal
from selfcal.datasets import example_images

if len(sys.argv) > 1:
    folder = Path(sys.argv[1])
    photos = sorted(p for p in folder.iterdir()
                    if p.suffix.lower() in (".jpg", ".jpeg", ".png", ".tif", ".tiff"))
else:
    photos = example_images()

options = selfcal.CalibrationOptions(principal_point="center")  # every choice lives here
result = selfcal.calibrate_images(photos, options, progress=False)
print(result.summary())
if result:
    fx, fy, cx, cy = result.K[0, 0], result.K[1, 1], result.K[0, 2], result.K[1, 2]
    print(f"K: fx = {fx:.1f}, fy = {fy:.1f}, cx = {cx:.1f}, cy = {cy:.1f}")
