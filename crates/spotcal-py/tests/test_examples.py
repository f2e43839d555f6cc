"""The examples run on the demo's data (`spotcal-tools demo`) and on renders."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from conftest import tools

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@pytest.fixture(scope="module")
def demo(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("demo")
    tools("demo", "--out", str(d))
    return d


@pytest.mark.parametrize(
    "example, needle",
    [
        ("planar_pose.py", "pose_00.png: a = "),
        ("laser_calibration.py", "camera position off by"),
        ("kinematic_calibration.py", "back to a = -5.000000"),
    ],
)
def test_demo_examples(demo: Path, example: str, needle: str) -> None:
    out = subprocess.run([sys.executable, str(EXAMPLES / example), str(demo)],
                         capture_output=True, text=True, check=True)
    assert needle in out.stdout


def test_handeye_example() -> None:
    out = subprocess.run([sys.executable, str(EXAMPLES / "handeye_calibration.py")],
                         capture_output=True, text=True, check=True)
    assert "ee_from_camera" in out.stdout and "warnings: []" in out.stdout


def test_camera_example(data: Path) -> None:
    out = subprocess.run([sys.executable, str(EXAMPLES / "detect_and_camera.py"), str(data / "camera")],
                         capture_output=True, text=True, check=True)
    assert "model k1" in out.stdout and "spots in view-001.png" in out.stdout
