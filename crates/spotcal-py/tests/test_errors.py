"""Bad input raises (never crashes), with the command line's message; results are frozen."""

from __future__ import annotations

from pathlib import Path
from typing import Callable

import numpy as np
import pytest

import spotcal
from conftest import cli_error, load


def test_a_bad_layout_gives_the_cli_message(data: Path, tmp_path: Path) -> None:
    layout = load(data / "layout.json")
    layout["radius"] = -1.0
    f = tmp_path / "layout.json"
    import json

    f.write_text(json.dumps(layout))
    with pytest.raises(spotcal.InputError) as e:
        spotcal.planar.calibrate(str(data / "cal.png"), layout, (0, 690, 0))
    out = cli_error("planar", "calibrate", "--layout", str(f), "--pose", "0,690,0",
                    str(data / "cal.png"))
    assert out.returncode == 2
    # The same message, the file named by its path on the command line, "layout" here.
    assert str(e.value) == out.stderr.strip().removeprefix("spotcal: ").replace(str(f), "layout")


def test_degenerate_handeye_is_an_input_error() -> None:
    eye = {"rotation": np.eye(3).tolist(), "translation": [0.0, 0.0, 0.0]}
    with pytest.raises(spotcal.InputError, match="not enough poses"):
        spotcal.handeye.calibrate({"poses": [{"base_from_ee": eye, "camera_from_target": eye}] * 2})


@pytest.mark.parametrize(
    "call",
    [
        lambda: spotcal.handeye.calibrate({"poses": "nope"}),
        lambda: spotcal.handeye.calibrate({}, setup="sideways"),
        lambda: spotcal.pdtpm.ik({}, (0, 0, 0)),
        lambda: spotcal.pdtpm.dk({"legs": []}, (1, 2, 3)),
        lambda: spotcal.laser.calibrate({}, {}),
        lambda: spotcal.camera.calibrate({"kind": "circle-grid"}, []),
        lambda: spotcal.planar.measure([np.zeros((4, 4), np.uint8)], {}),
        lambda: spotcal.estimate_homography(np.zeros((3, 2)), np.zeros((3, 2))),
        lambda: spotcal.estimate_homography(np.zeros((4, 3)), np.zeros((4, 2))),
        lambda: spotcal.estimate_homography(np.full((5, 2), np.nan), np.zeros((5, 2))),
        lambda: spotcal.planar.calibrate(["/no/such/image.png"], {}, (0, 0, 0)),
    ],
)
def test_bad_input_raises_a_spotcal_error(call: Callable[[], object]) -> None:
    with pytest.raises(spotcal.SpotcalError):
        call()


def test_results_are_frozen_and_print() -> None:
    h = spotcal.estimate_homography(
        np.array([[0, 0], [100, 0], [100, 100], [0, 100], [50, 40]], float),
        np.array([[0, 0], [10, 0], [10, 10], [0, 10], [5, 4]], float),
    )
    with pytest.raises(AttributeError):
        h.rms_px = 0.0
    with pytest.raises(AttributeError):
        h.no_such_field
    d = h.to_dict()
    d["rms_px"] = -1.0
    assert h.rms_px != -1.0
    assert "HomographyResult(" in repr(h) and "rms_px=" in repr(h)
    assert issubclass(spotcal.SpotcalError, ValueError)
    assert issubclass(spotcal.InputError, spotcal.SpotcalError)
    assert issubclass(spotcal.ComputationError, spotcal.SpotcalError)
