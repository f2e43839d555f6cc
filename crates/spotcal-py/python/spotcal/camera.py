"""Camera calibration from images of a planar target (``spotcal camera calibrate``)."""

from __future__ import annotations

import json
from typing import Any, Dict

from . import _spotcal
from ._images import as_images
from ._result import Result

__all__ = ["CameraCalibration", "calibrate"]


class CameraCalibration(Result):
    """``spotcal camera calibrate``: a valid intrinsics dict (``camera_matrix``,
    ``dist_coeffs``, ``image_size``), ``std``, ``views`` (each with its
    ``camera_from_target``), ``cross_validation`` and the command's other fields."""


def calibrate(
    target: Dict[str, Any],
    images: Any,
    *,
    model: str = "auto",
    skew: bool = False,
) -> CameraCalibration:
    """Intrinsics from several images (arrays or paths) of the target file's dict;
    ``model`` ``"auto"``, ``"pinhole"``, ``"k1"``, ``"k1k2"`` or ``"opencv5"``."""
    out = _spotcal.camera_calibrate(json.dumps(target), as_images(images), model, skew)
    return CameraCalibration(json.loads(out))
