"""Hand-eye calibration (``spotcal handeye --poses FILE``)."""

from __future__ import annotations

import json
from typing import Any, Dict, Optional, Sequence

import numpy as np

from . import _spotcal
from ._images import as_images
from ._result import Result

__all__ = ["HandEyeCalibration", "HandEyePlan", "calibrate", "calibrate_images", "plan"]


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


class HandEyePlan(Result):
    """``spotcal handeye --plan``: ``predicted_std`` of the setup's two transforms,
    ``visible`` (circles per planned pose), ``pixel_sigma`` and ``warnings``."""


def _rigid(t: Any, name: str) -> Dict[str, Any]:
    """A 4x4 array (or a rigid dict) as the files' ``{"rotation", "translation"}``."""
    if isinstance(t, dict):
        return t
    m = np.asarray(t, dtype=float)
    if m.shape != (4, 4):
        from ._spotcal import InputError

        raise InputError(f"{name}: expected a 4x4 transform, got shape {m.shape}")
    return {"rotation": m[:3, :3].tolist(), "translation": m[:3, 3].tolist()}


def calibrate_images(
    target: Dict[str, Any],
    intrinsics: Dict[str, Any],
    images: Any,
    base_from_ee: Sequence[Any],
    setup: str = "eye-to-hand",
) -> HandEyeCalibration:
    """Hand-eye from images of a known target (``spotcal handeye --target --intrinsics
    --robot-poses IMAGE...``): ``images`` (arrays or paths) and, for each, the robot's
    ``base_from_ee`` (a 4x4 array or a rigid dict, mm). The result has the setup's two
    transforms with ``std`` and per image ``views`` (``used``, ``reason``, ``rms_px``)."""
    ims = as_images(images)
    poses = [{"image": f"images[{i}]", "base_from_ee": _rigid(t, f"base_from_ee[{i}]")}
             for i, t in enumerate(base_from_ee)]
    out = _spotcal.handeye_images(
        json.dumps(target), json.dumps(intrinsics), ims, json.dumps({"poses": poses}), setup
    )
    return HandEyeCalibration(json.loads(out))


def plan(
    target: Dict[str, Any],
    intrinsics: Dict[str, Any],
    plan: Dict[str, Any],
    setup: str = "eye-to-hand",
) -> HandEyePlan:
    """The planning aid (``spotcal handeye --plan``): ``plan`` is the plan file's dict
    (planned ``poses``, guesses of the setup's two transforms, ``pixel_sigma``)."""
    out = _spotcal.handeye_plan(json.dumps(target), json.dumps(intrinsics), json.dumps(plan), setup)
    return HandEyePlan(json.loads(out))
