"""PDTPM kinematics and kinematic calibration on the demo's measurements.

    spotcal-tools demo --out demo
    python kinematic_calibration.py demo
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import spotcal


def main(demo: Path) -> None:
    nominal = json.loads((demo / "pdtpm_nominal.json").read_text())
    ik = spotcal.pdtpm.ik(nominal, (-5.0, 690.0, 0.1))
    print("readings at (-5 mm, 690 mm, 0.1 rad):", ik.readings)
    for s in spotcal.pdtpm.dk(nominal, ik.readings).solutions:
        print(f"  back to a = {s['a']:.6f}, b = {s['b']:.6f}, phi = {s['phi']:.8f} ({s['mode']})")
    measurements = json.loads((demo / "pdtpm_measurements.json").read_text())
    cal = spotcal.pdtpm.calibrate(nominal, measurements)
    report = cal.to_dict()
    print("calibration report fields:", sorted(report))
    (demo / "pdtpm_calibrated_py.json").write_text(json.dumps(cal.geometry, indent=1))


if __name__ == "__main__":
    main(Path(sys.argv[1] if len(sys.argv) > 1 else "demo"))
