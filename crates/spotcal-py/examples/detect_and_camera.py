"""Spots of an image as numpy, a homography, and a camera calibration.

    spotcal-tools camera-renders --views 6 --out renders
    python detect_and_camera.py renders
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

import spotcal


def main(renders: Path) -> None:
    images = sorted(str(p) for p in renders.glob("view-*.png"))
    target = json.loads((renders / "target.json").read_text())
    cam = spotcal.camera.calibrate(target, images)
    k = np.asarray(cam.camera_matrix)
    print(f"model {cam.model}, rms {cam.rms_px:.4f} px, fx {k[0, 0]:.2f} +- {cam.std['fx']:.2f} px")
    # Any (H, W) uint8 / uint16 array works; here the first view, through Pillow if present.
    try:
        from PIL import Image
    except ImportError:
        return
    px = np.asarray(Image.open(images[0]))
    spots = spotcal.detect_spots(px)
    print(f"{len(spots)} spots in {Path(images[0]).name}; the first at ({spots[0].x:.3f}, {spots[0].y:.3f})")
    view = cam.views[0]
    pose = spotcal.rigid_to_matrix(view["camera_from_target"])
    print("the first view's camera_from_target:\n", np.round(pose, 3))


if __name__ == "__main__":
    main(Path(sys.argv[1] if len(sys.argv) > 1 else "renders"))
