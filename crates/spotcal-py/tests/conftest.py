"""Shared fixtures: the `spotcal` and `spotcal-tools` binaries of the same checkout (the
CLI each Python function must agree with) and data they generate."""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path
from typing import Any, Dict, List

import pytest

ROOT = Path(__file__).resolve().parents[3]


def _binary(name: str, env: str) -> Path:
    given = os.environ.get(env)
    if given:
        return Path(given)
    for profile in ("release", "debug"):
        p = ROOT / "target" / profile / name
        if p.exists():
            return p
    raise RuntimeError(f"{name} not built: run `cargo build -p spotcal -p spotcal-tools` or set {env}")


SPOTCAL = _binary("spotcal", "SPOTCAL_BIN")
TOOLS = _binary("spotcal-tools", "SPOTCAL_TOOLS_BIN")


def cli(*args: str) -> Any:
    """Run `spotcal ARGS` and return its JSON (it must succeed)."""
    out = subprocess.run([str(SPOTCAL), *args], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


def cli_error(*args: str) -> "subprocess.CompletedProcess[str]":
    """Run `spotcal ARGS`, which must fail."""
    out = subprocess.run([str(SPOTCAL), *args], capture_output=True, text=True)
    assert out.returncode != 0
    return out


def tools(*args: str) -> None:
    subprocess.run([str(TOOLS), *args], check=True, capture_output=True)


def load(p: Path) -> Dict[str, Any]:
    v: Dict[str, Any] = json.loads(p.read_text())
    return v


@pytest.fixture(scope="session")
def data(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("spotcal")
    layout = ROOT / "fixtures" / "planar" / "layout.json"
    (d / "layout.json").write_text(layout.read_text())
    for name, pose in (("cal", "0,690,0"), ("m1", "-25,705,0.8"), ("m2", "30,678,-0.6")):
        tools("render-leds", "--layout", str(layout), "--pose", pose, "-o", str(d / f"{name}.png"),
              "--intrinsics", str(d / "leds_intrinsics.json"))
    tools("laser-samples", "--out", str(d / "laser"))
    tools("pdtpm-measurements", "--poses", "40", "--out", str(d / "pdtpm"))
    tools("camera-renders", "--views", "4", "--out", str(d / "camera"))
    tools("handeye-renders", "--views", "6", "--out", str(d / "handeye"))
    return d


def images(d: Path, pattern: str) -> List[str]:
    return sorted(str(p) for p in d.glob(pattern))
