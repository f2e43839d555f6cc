"""PDTPM kinematics and kinematic calibration (``spotcal pdtpm ik | dk | calibrate``)."""

from __future__ import annotations

import json
from typing import Any, Dict, Optional, Sequence

from . import _spotcal
from ._result import Result

__all__ = ["IkResult", "DkResult", "KinematicCalibration", "calibrate", "dk", "ik"]


class IkResult(Result):
    """``spotcal pdtpm ik``: ``readings``, ``q``, ``s`` and ``singularity``."""


class DkResult(Result):
    """``spotcal pdtpm dk``: ``solutions``, each ``a``, ``b``, ``phi`` and ``mode``."""


class KinematicCalibration(Result):
    """``spotcal pdtpm calibrate``: the report; :attr:`geometry` is the calibrated geometry
    file (what the command writes to ``-o``, not part of ``to_dict()``)."""

    __slots__ = ("_geometry",)

    def __init__(self, data: Dict[str, Any], geometry: Dict[str, Any]) -> None:
        super().__init__(data)
        object.__setattr__(self, "_geometry", geometry)

    @property
    def geometry(self) -> Dict[str, Any]:
        g: Dict[str, Any] = json.loads(json.dumps(object.__getattribute__(self, "_geometry")))
        return g


def ik(geometry: Dict[str, Any], pose: Sequence[float]) -> IkResult:
    """Joint readings at ``pose`` ``(a, b, phi)`` (mm, mm, rad)."""
    return IkResult(json.loads(_spotcal.pdtpm_ik(json.dumps(geometry), [float(v) for v in pose])))


def dk(geometry: Dict[str, Any], readings: Sequence[float]) -> DkResult:
    """Every pose at the joint readings ``(m1, m2, m3)``."""
    return DkResult(
        json.loads(_spotcal.pdtpm_dk(json.dumps(geometry), [float(v) for v in readings]))
    )


def calibrate(
    geometry: Dict[str, Any],
    measurements: Dict[str, Any],
    *,
    method: str = "ik",
    pose_std: Optional[Sequence[float]] = None,
    reading_std: Optional[float] = None,
) -> KinematicCalibration:
    """Kinematic calibration of a nominal geometry from measured poses and readings."""
    report, geo = json.loads(
        _spotcal.pdtpm_calibrate(
            json.dumps(geometry),
            json.dumps(measurements),
            method,
            None if pose_std is None else [float(v) for v in pose_std],
            reading_std,
        )
    )
    return KinematicCalibration(report, geo)
