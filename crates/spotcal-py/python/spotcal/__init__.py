"""spotcal: single-camera planar metrology and camera-aided robot calibration.

The functions mirror the ``spotcal`` command line (``cli-contract.md``): the same
computations, the same numbers, the same messages. Units are millimetres and radians;
pixels are x right, y down, with the centre of the top-left pixel at (0, 0); a transform
named ``a_from_b`` maps coordinates in frame b to frame a and reads as a 4x4 array.

- :func:`detect_spots`, :func:`estimate_homography`: numpy in, results out.
- :mod:`spotcal.planar`, :mod:`spotcal.laser`, :mod:`spotcal.handeye`,
  :mod:`spotcal.pdtpm`, :mod:`spotcal.camera`: one function per JSON command, taking the
  command's input files as dicts and returning a result whose ``to_dict()`` is the
  command's JSON output.

Errors raise :class:`SpotcalError` (a ``ValueError``): :class:`InputError` for bad input
(the command line's exit status 2), :class:`ComputationError` for a computation that
failed (exit status 1).
"""

from __future__ import annotations

import json
from typing import Any, List, Optional, Union

import numpy as np

from . import _spotcal
from ._images import as_image
from ._result import Result, rigid_to_matrix
from ._spotcal import ComputationError, InputError, SpotcalError

__version__: str = _spotcal.__version__

__all__ = [
    "ComputationError",
    "HomographyResult",
    "InputError",
    "Result",
    "Spot",
    "SpotcalError",
    "camera",
    "detect_spots",
    "estimate_homography",
    "handeye",
    "laser",
    "pdtpm",
    "planar",
    "rigid_to_matrix",
]


class Spot(Result):
    """One detected spot, as ``spotcal detect`` reports it: ``x``, ``y`` (px), ``area``
    (px), ``peak`` (DN above the background), ``saturated`` and the rest of its fields."""


class HomographyResult(Result):
    """``spotcal homography``: ``plane_from_image`` and ``image_from_plane`` (3x3 arrays,
    ``[2][2] = 1``), ``rms_px`` and the command's other fields."""


def detect_spots(
    image: Any,
    *,
    polarity: str = "bright",
    min_area: Optional[int] = None,
    max_area: Optional[int] = None,
    threshold: Union[str, float] = "auto",
    contours: bool = False,
) -> List[Spot]:
    """Detect the spots of one image, as ``spotcal detect`` does.

    ``image`` is a (H, W) ``uint8`` or ``uint16`` array (read in place when C-contiguous);
    ``polarity`` ``"bright"`` or ``"dark"``; ``min_area`` / ``max_area`` in pixels;
    ``threshold`` ``"auto"``, ``"otsu"`` or a number (DN) as a string or float. The GIL is
    released while it runs.
    """
    a = as_image(image)
    fn = _spotcal.detect_u8 if a.dtype.itemsize == 1 else _spotcal.detect_u16
    out = fn(a, polarity, min_area, max_area, str(threshold), contours)
    return [Spot(s) for s in json.loads(out)]


def estimate_homography(
    image_points: Any,
    plane_points: Any,
    *,
    method: str = "harker",
    refine: str = "ml",
) -> HomographyResult:
    """The image <-> plane homography from (N, 2) point arrays, as ``spotcal homography``
    (``method`` ``"harker"`` or ``"dlt"``, ``refine`` ``"ml"`` or ``"none"``)."""
    im = np.ascontiguousarray(image_points, dtype=float)
    pl = np.ascontiguousarray(plane_points, dtype=float)
    for name, a in (("image_points", im), ("plane_points", pl)):
        if a.ndim != 2 or a.shape[1] != 2:
            raise InputError(f"{name}: expected an (N, 2) array, got shape {a.shape}")
    return HomographyResult(json.loads(_spotcal.homography(im, pl, method, refine)))


from . import camera, handeye, laser, pdtpm, planar  # noqa: E402
