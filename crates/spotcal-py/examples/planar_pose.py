"""Planar pose of the PDTPM's LED plate from the demo's images.

    spotcal-tools demo --out demo
    python planar_pose.py demo

Calibrates on ``images/calibration.png`` at its known pose (0, 690 mm, 0 rad) and
measures the pose in every ``images/pose_*.png``, each with its standard deviation.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import spotcal


def main(demo: Path) -> None:
    layout = json.loads((demo / "led_layout.json").read_text())
    cal = spotcal.planar.calibrate(str(demo / "images" / "calibration.png"), layout, (0.0, 690.0, 0.0))
    print(f"calibrated: {len(cal.identified)} LEDs identified, rms {cal.rms_px:.4f} px")
    images = sorted(str(p) for p in (demo / "images").glob("pose_*.png"))
    for p in spotcal.planar.measure(images, cal.to_dict()).poses:
        if "error" in p:
            print(f"{p['image']}: {p['error']}")
            continue
        s = p["std"]
        print(
            f"{Path(p['image']).name}: a = {p['a']:.4f} +- {s['a']:.4f} mm, "
            f"b = {p['b']:.4f} +- {s['b']:.4f} mm, phi = {p['phi']:.6f} +- {s['phi']:.6f} rad"
        )


if __name__ == "__main__":
    main(Path(sys.argv[1] if len(sys.argv) > 1 else "demo"))
