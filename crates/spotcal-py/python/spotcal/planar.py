"""Planar pose of an LED plate (``spotcal planar calibrate | measure``)."""

from __future__ import annotations

import json
from typing import Any, Dict, Optional, Sequence

from . import _spotcal
from ._images import as_images
from ._result import Result

__all__ = ["PlanarCalibration", "PoseMeasurements", "calibrate", "measure"]


class PlanarCalibration(Result):
    """``spotcal planar calibrate``: a calibration file (``to_dict()`` is valid input of
    :func:`measure`), with ``image_from_ff`` and the command's other fields."""


class PoseMeasurements(Result):
    """``spotcal planar measure``: ``poses`` (per image ``a``, ``b`` (mm), ``phi`` (rad),
    ``std``, ``leds``, ``rms_mm``, or ``error``); with ``joint=True`` also
    :attr:`calibration`, the refined calibration (not part of ``to_dict()``, as the command
    writes it to ``-o``)."""

    @property
    def calibration(self) -> Optional[PlanarCalibration]:
        c = object.__getattribute__(self, "_refined")
        return None if c is None else PlanarCalibration(c)

    def __init__(self, data: Dict[str, Any], refined: Optional[Dict[str, Any]]) -> None:
        super().__init__(data)
        object.__setattr__(self, "_refined", refined)

    __slots__ = ("_refined",)


def calibrate(
    image: Any,
    layout: Dict[str, Any],
    pose: Sequence[float],
    *,
    polarity: str = "bright",
    method: str = "centre-ml",
    intrinsics: Optional[Dict[str, Any]] = None,
) -> PlanarCalibration:
    """Calibrate from one image (an array or a path) of the plate at the known ``pose``
    ``(a, b, phi)`` (mm, mm, rad), with the layout file's dict; ``method`` ``"centre-ml"``,
    ``"contours"`` or ``"closed-form"``; optional intrinsics (any ``--intrinsics`` dict)."""
    out = _spotcal.planar_calibrate(
        as_images([image]),
        json.dumps(layout),
        [list(map(float, pose))],
        polarity,
        method,
        None if intrinsics is None else json.dumps(intrinsics),
    )
    return PlanarCalibration(json.loads(out))


def measure(
    images: Any,
    calibration: Dict[str, Any],
    *,
    polarity: str = "bright",
    joint: bool = False,
) -> PoseMeasurements:
    """Measure the pose in each image (arrays or paths) with a calibration dict (the output
    of :func:`calibrate` or ``spotcal planar calibrate``)."""
    if isinstance(calibration, Result):
        calibration = calibration.to_dict()
    poses, refined = json.loads(
        _spotcal.planar_measure(as_images(images), json.dumps(calibration), polarity, joint)
    )
    return PoseMeasurements(poses, refined)
