"""Each Python function gives the command line's JSON on the same input (to the bit:
both call `spotcal::commands`, and JSON floats round-trip exactly)."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, Dict

import numpy as np
import pytest

import spotcal
from conftest import ROOT, cli, images, load

def close(a: Any, b: Any, rel: float = 1e-9) -> bool:
    """Equal JSON values, numbers within `rel` (they are equal in practice)."""
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(close(a[k], b[k], rel) for k in a)
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(close(x, y, rel) for x, y in zip(a, b))
    if isinstance(a, bool) or isinstance(b, bool):
        return bool(a is b)
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        return math.isclose(a, b, rel_tol=rel, abs_tol=1e-300)
    same: bool = a == b
    return same


def test_homography_matches_the_cli() -> None:
    pairs = load(ROOT / "fixtures" / "homography" / "pairs.json")["pairs"]
    im = np.array([p["image"] for p in pairs])
    pl = np.array([p["plane"] for p in pairs])
    for method in ("harker", "dlt"):
        for refine in ("ml", "none"):
            r = spotcal.estimate_homography(im, pl, method=method, refine=refine)
            want = cli("homography", "--pairs", str(ROOT / "fixtures/homography/pairs.json"),
                       "--method", method, "--refine", refine)
            assert close(r.to_dict(), want)
            assert r.plane_from_image.shape == (3, 3)
            assert r.image_from_plane[2, 2] == 1.0


def test_planar_calibrate_and_measure_match_the_cli(data: Path) -> None:
    layout = load(data / "layout.json")
    cal = spotcal.planar.calibrate(str(data / "cal.png"), layout, (0.0, 690.0, 0.0))
    cal_file = data / "cal.json"
    want = cli("planar", "calibrate", "--layout", str(data / "layout.json"), "--pose", "0,690,0",
               str(data / "cal.png"), "-o", str(cal_file))
    assert close(cal.to_dict(), want)
    ims = [str(data / "m1.png"), str(data / "m2.png")]
    got = spotcal.planar.measure(ims, cal.to_dict())
    assert close(got.to_dict(), cli("planar", "measure", "--calibration", str(cal_file), *ims))
    assert got.calibration is None
    joint = spotcal.planar.measure(ims, cal.to_dict(), joint=True)
    assert close(joint.to_dict(),
                 cli("planar", "measure", "--joint", "--calibration", str(cal_file), *ims))
    assert joint.calibration is not None


def test_planar_accepts_arrays_as_well_as_paths(data: Path) -> None:
    layout = load(data / "layout.json")
    by_path = spotcal.planar.calibrate(str(data / "cal.png"), layout, (0.0, 690.0, 0.0))
    px = _png(data / "cal.png")
    by_array = spotcal.planar.calibrate(px, layout, (0.0, 690.0, 0.0))
    a, b = by_path.to_dict(), by_array.to_dict()
    # The image's name differs (a path, "images[0]"); the numbers do not.
    for d in (a, b):
        d.pop("image")
        for v in d.get("views", []):
            v.pop("image")
    assert close(a, b, rel=0.0)


def _png(path: Path) -> "np.ndarray[Any, Any]":
    """A grayscale PNG as an array (Pillow, a test dependency)."""
    from PIL import Image

    a: "np.ndarray[Any, Any]" = np.asarray(Image.open(path))
    return a


def test_laser_matches_the_cli(data: Path) -> None:
    d = data / "laser"
    got = spotcal.laser.calibrate(load(d / "intrinsics.json"), load(d / "samples.json"))
    want = cli("laser", "calibrate", "--intrinsics", str(d / "intrinsics.json"),
               "--samples", str(d / "samples.json"))
    assert close(got.to_dict(), want)
    assert got.base_from_camera.shape == (4, 4)


def _handeye_poses() -> Dict[str, Any]:
    rng = np.random.default_rng(17)

    def rot(w: "np.ndarray[Any, Any]") -> "np.ndarray[Any, Any]":
        t = np.linalg.norm(w)
        k = w / t
        kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
        r: "np.ndarray[Any, Any]" = np.eye(3) + math.sin(t) * kx + (1 - math.cos(t)) * kx @ kx
        return r

    def iso(w: Any, t: Any) -> "np.ndarray[Any, Any]":
        m = np.eye(4)
        m[:3, :3] = rot(np.asarray(w, float))
        m[:3, 3] = t
        return m

    y = iso([0.3, -2.0, 0.5], [100.0, -50.0, 800.0])
    x = iso([0.1, -0.3, 0.7], [50.0, -20.0, 70.0])
    def entry(m: "np.ndarray[Any, Any]") -> Dict[str, Any]:
        return {"rotation": m[:3, :3].tolist(), "translation": m[:3, 3].tolist()}

    poses = []
    for _ in range(8):
        a = iso(rng.uniform(-0.6, 0.6, 3), rng.uniform(-200, 200, 3))
        b = y @ a @ x @ iso(rng.normal(0, 1e-3, 3), rng.normal(0, 0.3, 3))
        poses.append({"base_from_ee": entry(a), "camera_from_target": entry(b)})
    return {"poses": poses}


@pytest.mark.parametrize("setup", ["eye-to-hand", "eye-in-hand"])
def test_handeye_matches_the_cli(tmp_path: Path, setup: str) -> None:
    poses = _handeye_poses()
    f = tmp_path / "poses.json"
    f.write_text(json.dumps(poses))
    got = spotcal.handeye.calibrate(poses, setup=setup)
    assert close(got.to_dict(), cli("handeye", "--setup", setup, "--poses", str(f)))
    name = "camera_from_base" if setup == "eye-to-hand" else "ee_from_camera"
    m = getattr(got, name)
    assert m.shape == (4, 4) and np.allclose(m[:3, :3] @ m[:3, :3].T, np.eye(3))


def test_pdtpm_matches_the_cli(data: Path) -> None:
    d = data / "pdtpm"
    g = load(d / "nominal.json")
    ik = spotcal.pdtpm.ik(g, (-5.0, 690.0, 0.1))
    assert close(ik.to_dict(), cli("pdtpm", "ik", "--geometry", str(d / "nominal.json"),
                                   "--pose=-5,690,0.1"))
    readings = ik.readings
    dk = spotcal.pdtpm.dk(g, readings)
    assert close(dk.to_dict(), cli("pdtpm", "dk", "--geometry", str(d / "nominal.json"),
                                   "--readings=" + ",".join(repr(r) for r in readings)))
    cal = spotcal.pdtpm.calibrate(g, load(d / "measurements.json"))
    out = d / "calibrated.json"
    want = cli("pdtpm", "calibrate", "--geometry", str(d / "nominal.json"),
               "--measurements", str(d / "measurements.json"), "-o", str(out))
    assert close(cal.to_dict(), want)
    assert close(cal.geometry, load(out))


def test_camera_matches_the_cli(data: Path) -> None:
    d = data / "camera"
    ims = images(d, "view-*.png")
    got = spotcal.camera.calibrate(load(d / "target.json"), ims, model="k1k2")
    want = cli("camera", "calibrate", "--target", str(d / "target.json"), "--model", "k1k2", *ims)
    assert close(got.to_dict(), want)


def test_handeye_from_images_and_plan_match_the_cli(data: Path, tmp_path: Path) -> None:
    d = data / "handeye"
    ims = images(d, "view-*.png")
    robot = {p["image"]: p["base_from_ee"] for p in load(d / "robot_poses.json")["poses"]}
    poses = [spotcal.rigid_to_matrix(robot[Path(i).name]) for i in ims]
    got = spotcal.handeye.calibrate_images(load(d / "target.json"), load(d / "intrinsics.json"),
                                           ims, poses, setup="eye-in-hand")
    want = cli("handeye", "--setup", "eye-in-hand", "--target", str(d / "target.json"),
               "--intrinsics", str(d / "intrinsics.json"), "--robot-poses",
               str(d / "robot_poses.json"), *ims)
    # The CLI names the robot poses file in errors, Python the argument: the output is
    # the same.
    assert close(got.to_dict(), want, rel=1e-9)
    truth = load(d / "truth.json")
    err = np.linalg.inv(spotcal.rigid_to_matrix(truth["ee_from_camera"])) @ got.ee_from_camera
    assert np.linalg.norm(err[:3, 3]) < 0.05
    assert all(v["used"] for v in got.views)

    plan = {"poses": [{"base_from_ee": robot[Path(i).name]} for i in ims],
            "ee_from_camera": truth["ee_from_camera"],
            "base_from_target": truth["base_from_target"], "pixel_sigma": 0.02}
    f = tmp_path / "plan.json"
    f.write_text(json.dumps(plan))
    p = spotcal.handeye.plan(load(d / "target.json"), load(d / "intrinsics.json"), plan,
                             setup="eye-in-hand")
    assert close(p.to_dict(), cli("handeye", "--setup", "eye-in-hand", "--plan", str(f),
                                  "--target", str(d / "target.json"),
                                  "--intrinsics", str(d / "intrinsics.json")))
    assert p.visible == [45] * 6
