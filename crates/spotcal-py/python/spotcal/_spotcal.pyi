"""The compiled half of spotcal (Rust, PyO3). Use the functions of :mod:`spotcal`; these
take and return JSON text."""

from typing import Any, List, Optional, Sequence

import numpy as np

__version__: str

class SpotcalError(ValueError):
    """Any spotcal error; the message is the command line's."""

class InputError(SpotcalError):
    """Bad input (the command line's exit status 2)."""

class ComputationError(SpotcalError):
    """A computation that failed for another reason (exit status 1)."""

def detect_u8(
    image: "np.ndarray[Any, np.dtype[np.uint8]]",
    polarity: str,
    min_area: Optional[int],
    max_area: Optional[int],
    threshold: str,
    contours: bool,
) -> str: ...
def detect_u16(
    image: "np.ndarray[Any, np.dtype[np.uint16]]",
    polarity: str,
    min_area: Optional[int],
    max_area: Optional[int],
    threshold: str,
    contours: bool,
) -> str: ...
def homography(
    image_points: "np.ndarray[Any, np.dtype[np.float64]]",
    plane_points: "np.ndarray[Any, np.dtype[np.float64]]",
    method: str,
    refine: str,
) -> str: ...
def planar_calibrate(
    images: List[Any],
    layout: str,
    poses: Sequence[Sequence[float]],
    polarity: str,
    method: str,
    intrinsics: Optional[str],
) -> str: ...
def planar_measure(images: List[Any], calibration: str, polarity: str, joint: bool) -> str: ...
def laser_calibrate(
    intrinsics: str,
    samples: str,
    outliers: str,
    threshold: float,
    keep: Optional[int],
    sigma_px: Optional[float],
) -> str: ...
def handeye_calibrate(
    poses: str, setup: str, residual_frame: str, rotation_weight: Optional[float]
) -> str: ...
def handeye_images(
    target: str, intrinsics: str, images: List[Any], robot_poses: str, setup: str
) -> str: ...
def handeye_plan(target: str, intrinsics: str, plan: str, setup: str) -> str: ...
def pdtpm_ik(geometry: str, pose: Sequence[float]) -> str: ...
def pdtpm_dk(geometry: str, readings: Sequence[float]) -> str: ...
def pdtpm_calibrate(
    geometry: str,
    measurements: str,
    method: str,
    pose_std: Optional[Sequence[float]],
    reading_std: Optional[float],
) -> str: ...
def camera_calibrate(target: str, images: List[Any], model: str, skew: bool) -> str: ...
