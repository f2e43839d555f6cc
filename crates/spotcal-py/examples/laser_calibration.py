"""Laser eye-to-hand-workspace calibration (Hu & Chang 2012) on the demo's samples.

    spotcal-tools demo --out demo
    python laser_calibration.py demo
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

import spotcal


def main(demo: Path) -> None:
    intrinsics = json.loads((demo / "laser_intrinsics.json").read_text())
    samples = json.loads((demo / "laser_samples.json").read_text())
    cal = spotcal.laser.calibrate(intrinsics, samples)
    base_from_camera = cal.base_from_camera  # 4x4
    np.set_printoptions(precision=4, suppress=True)
    print("base_from_camera:\n", base_from_camera)
    print(f"rms {cal.rms_px:.3f} px; warnings: {cal.warnings}")
    truth = json.loads((demo / "laser_truth.json").read_text())
    t = np.asarray(truth["base_from_camera"]["translation"])
    print(f"camera position off by {np.linalg.norm(base_from_camera[:3, 3] - t):.3f} mm")


if __name__ == "__main__":
    main(Path(sys.argv[1] if len(sys.argv) > 1 else "demo"))
