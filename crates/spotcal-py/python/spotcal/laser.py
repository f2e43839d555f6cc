"""Laser eye-to-hand-workspace calibration (``spotcal laser calibrate``)."""

from __future__ import annotations

import json
from typing import Any, Dict, Optional

from . import _spotcal
from ._result import Result

__all__ = ["LaserCalibration", "calibrate"]


class LaserCalibration(Result):
    """``spotcal laser calibrate``: ``base_from_camera`` (4x4), the plane, the beam, their
    ``std``, ``warnings`` and the command's other fields."""


def calibrate(
    intrinsics: Dict[str, Any],
    samples: Dict[str, Any],
    *,
    outliers: str = "robust",
    threshold: float = 4.0,
    keep: Optional[int] = None,
    sigma_px: Optional[float] = None,
) -> LaserCalibration:
    """All 13 parameters from laser-spot samples (the samples file's dict) seen by the
    camera (any ``--intrinsics`` dict)."""
    out = _spotcal.laser_calibrate(
        json.dumps(intrinsics), json.dumps(samples), outliers, float(threshold), keep, sigma_px
    )
    return LaserCalibration(json.loads(out))
