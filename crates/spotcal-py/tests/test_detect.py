"""`detect_spots`: the CLI's spots for the same pixels, whatever the array's layout."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import spotcal
from conftest import cli
from test_commands import _png, close


def test_the_cli_spots_for_the_same_pixels(data: Path) -> None:
    path = data / "cal.png"
    px = _png(path)
    got = [s.to_dict() for s in spotcal.detect_spots(px)]
    want = cli("detect", str(path))["images"][0]["spots"]
    assert len(got) == len(want) > 0
    assert close(got, want)
    s = spotcal.detect_spots(px)[0]
    assert isinstance(s.x, float) and isinstance(s.saturated, bool)


def test_options_match_the_cli(data: Path, tmp_path: Path) -> None:
    from PIL import Image

    path = data / "cal.png"
    px = _png(path)
    got = [s.to_dict() for s in spotcal.detect_spots(px, min_area=30, threshold="otsu")]
    want = cli("detect", str(path), "--min-area", "30", "--threshold", "otsu")["images"][0]["spots"]
    assert close(got, want)
    negative = tmp_path / "negative.png"
    Image.fromarray(255 - px).save(negative)
    dark = [s.to_dict() for s in spotcal.detect_spots(255 - px, polarity="dark", max_area=5000)]
    want = cli("detect", str(negative), "--polarity", "dark", "--max-area", "5000")
    assert dark and close(dark, want["images"][0]["spots"])


def test_layouts_and_byte_orders_give_the_same_spots(data: Path) -> None:
    px = _png(data / "cal.png").astype(np.uint16) * 257
    base = [s.to_dict() for s in spotcal.detect_spots(px)]
    assert base
    variants = [
        px[:, :, None],  # (H, W, 1)
        px.astype(">u2"),  # big-endian (ROS mono16 with is_bigendian)
        np.asfortranarray(px),  # not C-contiguous: copied
        np.pad(px, ((0, 0), (0, 3)))[:, :-3],  # a strided view
    ]
    for v in variants:
        assert [s.to_dict() for s in spotcal.detect_spots(v)] == base


@pytest.mark.parametrize(
    "bad",
    [
        np.zeros((4, 4), dtype=np.float32),
        np.zeros((4, 4, 3), dtype=np.uint8),
        np.zeros(16, dtype=np.uint8),
        np.zeros((4, 4), dtype=np.int16),
    ],
)
def test_bad_images_raise(bad: "np.ndarray[Any, Any]") -> None:
    with pytest.raises(spotcal.InputError):
        spotcal.detect_spots(bad)


def test_bad_options_raise_with_the_cli_message() -> None:
    img = np.zeros((8, 8), dtype=np.uint8)
    with pytest.raises(spotcal.SpotcalError, match="expected auto, otsu or a number"):
        spotcal.detect_spots(img, threshold="sometimes")
    with pytest.raises(ValueError, match="polarity"):
        spotcal.detect_spots(img, polarity="grey")
    assert math.isfinite(len(spotcal.detect_spots(img, threshold=12.5)))
