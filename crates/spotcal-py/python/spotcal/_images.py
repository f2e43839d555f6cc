"""Images given to spotcal: (H, W) uint8 / uint16 arrays (read in place when C-contiguous
and native-endian) or paths."""

from __future__ import annotations

import os
from typing import Any, List, Union

import numpy as np

from ._spotcal import InputError


def as_image(image: Any, name: str = "image") -> "np.ndarray[Any, Any]":
    """A (H, W) native-endian uint8 or uint16 array.

    (H, W, 1) arrays are squeezed; big-endian 16-bit arrays (ROS ``mono16`` with
    ``is_bigendian``) are converted to native order (a copy); other shapes and dtypes
    raise :class:`spotcal.InputError`.
    """
    a = np.asarray(image)
    if a.ndim == 3 and a.shape[2] == 1:
        a = a[:, :, 0]
    if a.ndim != 2:
        raise InputError(f"{name}: expected a (H, W) array, got shape {a.shape}")
    if a.dtype.kind != "u" or a.dtype.itemsize not in (1, 2):
        raise InputError(f"{name}: expected uint8 or uint16 pixels, got {a.dtype}")
    if a.dtype.itemsize == 2 and not a.dtype.isnative:
        a = a.astype(a.dtype.newbyteorder("="))
    return a


ImageLike = Union["np.ndarray[Any, Any]", str, "os.PathLike[str]"]


def as_images(images: Any) -> List[Any]:
    """Each image as a path string or a normalised array."""
    if isinstance(images, (str, os.PathLike, np.ndarray)):
        images = [images]
    out: List[Any] = []
    for i, im in enumerate(images):
        if isinstance(im, (str, os.PathLike)):
            out.append(os.fspath(im))
        else:
            out.append(as_image(im, f"images[{i}]"))
    return out
