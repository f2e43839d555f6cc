"""Mutated inputs never crash the interpreter: each call returns or raises a
SpotcalError (a Rust panic would surface as pyo3's PanicException, which is not one)."""

from __future__ import annotations

import copy
import random
from pathlib import Path
from typing import Any, Callable, Dict, List

import pytest

import spotcal
from conftest import ROOT, load

BAD_VALUES: List[Any] = [float("nan"), float("inf"), -1.0, 0, 1e308, -1e308, "x", None, [], {}, True]


def mutations(value: Any, rng: random.Random, n: int) -> List[Any]:
    """`n` copies of `value`, each with one leaf replaced or one key dropped."""
    paths: List[List[Any]] = []

    def walk(v: Any, path: List[Any]) -> None:
        paths.append(path)
        if isinstance(v, dict):
            for k, x in v.items():
                walk(x, path + [k])
        elif isinstance(v, list):
            for i, x in enumerate(v[:6]):
                walk(x, path + [i])

    walk(value, [])
    out = []
    for _ in range(n):
        v = copy.deepcopy(value)
        path = rng.choice(paths[1:])
        parent = v
        for k in path[:-1]:
            parent = parent[k]
        if isinstance(parent, dict) and rng.random() < 0.3:
            del parent[path[-1]]
        else:
            parent[path[-1]] = rng.choice(BAD_VALUES)
        out.append(v)
    return out


def survive(call: Callable[[], object]) -> None:
    try:
        call()
    except spotcal.SpotcalError:
        pass


@pytest.mark.parametrize("seed", range(3))
def test_mutated_files_raise_or_return(data: Path, seed: int) -> None:
    rng = random.Random(seed)
    layout = load(data / "layout.json")
    geometry = load(data / "pdtpm" / "nominal.json")
    measurements = load(data / "pdtpm" / "measurements.json")
    measurements["measurements"] = measurements["measurements"][:10]
    intrinsics = load(data / "laser" / "intrinsics.json")
    samples = load(data / "laser" / "samples.json")
    target = load(data / "camera" / "target.json")
    cal = spotcal.planar.calibrate(str(data / "cal.png"), layout, (0.0, 690.0, 0.0)).to_dict()
    cases: Dict[str, Callable[[Any], object]] = {
        "layout": lambda v: spotcal.planar.calibrate(str(data / "cal.png"), v, (0.0, 690.0, 0.0)),
        "calibration": lambda v: spotcal.planar.measure([str(data / "m1.png")], v),
        "geometry": lambda v: spotcal.pdtpm.ik(v, (0.0, 690.0, 0.0)),
        "measurements": lambda v: spotcal.pdtpm.calibrate(geometry, v),
        "intrinsics": lambda v: spotcal.laser.calibrate(v, samples),
        "target": lambda v: spotcal.camera.calibrate(v, [str(data / "cal.png")] * 3, model="pinhole"),
    }
    values = {"layout": layout, "calibration": cal, "geometry": geometry,
              "measurements": measurements, "intrinsics": intrinsics, "target": target}
    for name, fn in cases.items():
        for v in mutations(values[name], rng, 15):
            survive(lambda: fn(v))


def test_extreme_arguments_raise_or_return() -> None:
    import numpy as np

    geometry = load(ROOT / "fixtures" / "pdtpm" / "nominal.json")
    for pose in [(1e308, 0, 0), (float("nan"), 0, 0), (0, -1e300, 1e10)]:
        survive(lambda: spotcal.pdtpm.ik(geometry, pose))
        survive(lambda: spotcal.pdtpm.dk(geometry, pose))
    for shape in [(0, 0), (1, 1), (1, 100000), (3, 0)]:
        survive(lambda: spotcal.detect_spots(np.zeros(shape, np.uint8)))
    survive(lambda: spotcal.detect_spots(np.full((64, 64), 65535, np.uint16), min_area=0))
    survive(lambda: spotcal.estimate_homography(np.full((6, 2), 1e308), np.ones((6, 2))))
