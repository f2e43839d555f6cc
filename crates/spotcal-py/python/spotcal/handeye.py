"""Hand-eye calibration (``spotcal handeye --poses FILE``)."""

from __future__ import annotations

import json
from typing import Any, Dict, Optional

from . import _spotcal
from ._result import Result

__all__ = ["HandEyeCalibration", "calibrate"]


class HandEyeCalibration(Result):
    """``spotcal handeye``: eye-to-hand ``camera_from_base`` and ``ee_from_target``, or
    eye-in-hand ``ee_from_camera`` and ``base_from_target`` (4x4 arrays), with ``std``,
    ``rms``, ``residuals``, ``warnings`` and the command's other fields."""


def calibrate(
    poses: Dict[str, Any],
    setup: str = "eye-to-hand",
    *,
    residual_frame: str = "target",
    rotation_weight: Optional[float] = None,
) -> HandEyeCalibration:
    """From the poses file's dict ``{"poses": [{"base_from_ee": .., "camera_from_target":
    ..}, ..]}``; ``setup`` ``"eye-to-hand"`` or ``"eye-in-hand"``."""
    out = _spotcal.handeye_calibrate(json.dumps(poses), setup, residual_frame, rotation_weight)
    return HandEyeCalibration(json.loads(out))
