"""Eye-in-hand calibration from robot poses and the camera's target poses.

    python handeye_calibration.py [poses.json]

With a poses file (``{"poses": [{"base_from_ee": .., "camera_from_target": ..}, ..]}``,
``camera_from_target`` as OpenCV's rvec/tvec or ViSP's cMo give it) it calibrates that;
without, a simulated camera on a hand looking at a fixed target.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any, Dict

import numpy as np

import spotcal


def rotation(w: "np.ndarray[Any, Any]") -> "np.ndarray[Any, Any]":
    t = float(np.linalg.norm(w))
    k = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]]) / t
    r: "np.ndarray[Any, Any]" = np.eye(3) + np.sin(t) * k + (1 - np.cos(t)) * k @ k
    return r


def transform(w: Any, t: Any) -> "np.ndarray[Any, Any]":
    m = np.eye(4)
    m[:3, :3] = rotation(np.asarray(w, float))
    m[:3, 3] = t
    return m


def simulated() -> Dict[str, Any]:
    rng = np.random.default_rng(7)
    ee_from_camera = transform([0.05, -0.1, 1.2], [35.0, -20.0, 60.0])
    base_from_target = transform([0.1, 3.05, 0.2], [650.0, 40.0, -30.0])
    poses = []
    for _ in range(12):
        base_from_ee = transform(rng.uniform(-0.5, 0.5, 3) + [0, 3.0, 0], rng.uniform(-100, 100, 3) + [500, 0, 300])
        camera_from_target = np.linalg.inv(base_from_ee @ ee_from_camera) @ base_from_target
        noise = transform(rng.normal(0, 1e-3, 3) + 1e-12, rng.normal(0, 0.2, 3))
        b = camera_from_target @ noise
        poses.append({
            "base_from_ee": {"rotation": base_from_ee[:3, :3].tolist(), "translation": base_from_ee[:3, 3].tolist()},
            "camera_from_target": {"rotation": b[:3, :3].tolist(), "translation": b[:3, 3].tolist()},
        })
    return {"poses": poses}


def main() -> None:
    poses = json.loads(Path(sys.argv[1]).read_text()) if len(sys.argv) > 1 else simulated()
    cal = spotcal.handeye.calibrate(poses, setup="eye-in-hand")
    np.set_printoptions(precision=4, suppress=True)
    print("ee_from_camera:\n", cal.ee_from_camera)
    print("std (rotation rad, translation mm):", cal.std["ee_from_camera"])
    print("warnings:", cal.warnings)


if __name__ == "__main__":
    main()
