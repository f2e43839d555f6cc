"""Eye-in-hand from rendered images: `spotcal handeye --setup eye-in-hand --target
--intrinsics --robot-poses IMAGE...` against OpenCV's pipeline on the same images
(issue 16): `findCirclesGrid` (asymmetric grid) + `solvePnP` per image, then the best of
the five `calibrateHandEye` methods.

    python handeye_from_images.py target/release/spotcal target/release/spotcal-tools \
        [--trials 20] [--views 15] [--noise 1.0] [--first-seed 1]

Each trial renders `--views` images with `spotcal-tools handeye-renders --seed S` (the
exact plane-disc renderer through the lens; the robot poses exact). OpenCV is given the
true intrinsics and the right correspondence: its grid points are matched to the target's
circles by projecting the true pose (so a labelling error never counts against it), and
`solvePnP` (SOLVEPNP_ITERATIVE) fits the circles' centres to the blob centres, as OpenCV's
pipeline does. Prints, per method, the RMS over trials of the error of `ee_from_camera`
(rotation angle, degrees; translation, mm), of spotcal's pose-level stage (`from_poses`)
and its final answer, spotcal's ratio to the best OpenCV method, and spotcal's RMS z = error / reported sigma (rotation components and translation axes).
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile

import cv2
import numpy as np

METHODS = {
    "tsai": cv2.CALIB_HAND_EYE_TSAI,
    "park": cv2.CALIB_HAND_EYE_PARK,
    "horaud": cv2.CALIB_HAND_EYE_HORAUD,
    "andreff": cv2.CALIB_HAND_EYE_ANDREFF,
    "daniilidis": cv2.CALIB_HAND_EYE_DANIILIDIS,
}


def rigid(d):
    m = np.eye(4)
    m[:3, :3] = np.asarray(d["rotation"], float)
    m[:3, 3] = np.asarray(d["translation"], float)
    return m


def angle(r):
    return np.degrees(np.arccos(np.clip((np.trace(r) - 1) / 2, -1, 1)))


def target_points(t):
    """The asymmetric grid as spotcal lays it out: rows of `cols`, odd rows shifted by half
    the pitch, rows pitch/2 apart (z = 0)."""
    pts = []
    for r in range(t["rows"]):
        for c in range(t["cols"]):
            shift = t["pitch"] / 2 if r % 2 == 1 else 0.0
            pts.append([c * t["pitch"] + shift, r * t["pitch"] / 2, 0.0])
    return np.array(pts)


def opencv_trial(d):
    t = json.load(open(os.path.join(d, "target.json")))
    intr = json.load(open(os.path.join(d, "intrinsics.json")))
    truth = json.load(open(os.path.join(d, "truth.json")))
    robot = json.load(open(os.path.join(d, "robot_poses.json")))["poses"]
    k = np.asarray(intr["camera_matrix"], float)
    dist = np.asarray(intr["dist_coeffs"], float)
    obj = target_points(t)
    params = cv2.SimpleBlobDetector_Params()
    params.maxArea = 1e5
    params.minArea = 20
    blob = cv2.SimpleBlobDetector_create(params)
    r_g2b, t_g2b, r_t2c, t_t2c = [], [], [], []
    for p, v in zip(robot, truth["views"]):
        img = cv2.imread(os.path.join(d, p["image"]), cv2.IMREAD_GRAYSCALE)
        ok, centres = cv2.findCirclesGrid(
            img, (t["cols"], t["rows"]), flags=cv2.CALIB_CB_ASYMMETRIC_GRID, blobDetector=blob
        )
        if not ok:
            continue
        centres = centres.reshape(-1, 2)
        # The correspondence from the true pose (OpenCV's ordering is its own).
        ct = rigid(v["camera_from_target"])
        rv, _ = cv2.Rodrigues(ct[:3, :3])
        proj, _ = cv2.projectPoints(obj, rv, ct[:3, 3], k, dist)
        proj = proj.reshape(-1, 2)
        order = [int(np.argmin(np.linalg.norm(centres - q, axis=1))) for q in proj]
        if len(set(order)) != len(order):
            continue
        img_pts = centres[order]
        ok, rvec, tvec = cv2.solvePnP(obj, img_pts, k, dist, flags=cv2.SOLVEPNP_ITERATIVE)
        if not ok:
            continue
        be = rigid(p["base_from_ee"])
        r_g2b.append(be[:3, :3])
        t_g2b.append(be[:3, 3].reshape(3, 1))
        r_t2c.append(cv2.Rodrigues(rvec)[0])
        t_t2c.append(tvec.reshape(3, 1))
    truth_x = rigid(truth["ee_from_camera"])
    out = {"views": len(r_g2b)}
    for name, m in METHODS.items():
        r, tt = cv2.calibrateHandEye(r_g2b, t_g2b, r_t2c, t_t2c, method=m)
        out[name] = (angle(truth_x[:3, :3].T @ r), float(np.linalg.norm(tt.ravel() - truth_x[:3, 3])))
    return out


def spotcal_trial(spotcal, d, n):
    images = [os.path.join(d, f"view-{i:03d}.png") for i in range(1, n + 1)]
    res = subprocess.run(
        [spotcal, "handeye", "--setup", "eye-in-hand",
         "--target", os.path.join(d, "target.json"),
         "--intrinsics", os.path.join(d, "intrinsics.json"),
         "--robot-poses", os.path.join(d, "robot_poses.json")] + images,
        capture_output=True, text=True, check=True,
    )
    o = json.loads(res.stdout)
    truth = json.load(open(os.path.join(d, "truth.json")))
    tx = rigid(truth["ee_from_camera"])
    ex = rigid(o["ee_from_camera"])
    # The covariance's coordinates: the rotation's right increment (ex = tx exp(w)), the
    # translation vector's own change.
    e = np.linalg.inv(tx) @ ex
    # The rotation vector of a small rotation (cv2.Rodrigues rounds tiny angles to 0).
    r = e[:3, :3]
    w = 0.5 * np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    v = ex[:3, 3] - tx[:3, 3]
    s = o["std"]["ee_from_camera"]
    z = list(w / np.array(s["rotation_rad"])) + list(v / np.array(s["translation"]))
    used = sum(1 for x in o["views"] if x["used"])
    # The pose-level stage (PnP poses weighted by their covariances) before the pixel ML.
    px = rigid(o["from_poses"]["ee_from_camera"])
    stage = (angle(tx[:3, :3].T @ px[:3, :3]), float(np.linalg.norm(px[:3, 3] - tx[:3, 3])))
    return angle(e[:3, :3]), float(np.linalg.norm(ex[:3, 3] - tx[:3, 3])), z, used, stage


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("spotcal")
    ap.add_argument("tools")
    ap.add_argument("--trials", type=int, default=20)
    ap.add_argument("--views", type=int, default=15)
    ap.add_argument("--noise", type=float, default=1.0)
    ap.add_argument("--first-seed", type=int, default=1)
    a = ap.parse_args()
    rows = {name: [] for name in METHODS}
    ours, zs, used, cv_views, stages = [], [], [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        for s in range(a.first_seed, a.first_seed + a.trials):
            d = os.path.join(tmp, f"t{s}")
            subprocess.run(
                [a.tools, "handeye-renders", "--views", str(a.views), "--seed", str(s),
                 "--noise", str(a.noise), "--out", d],
                check=True, capture_output=True,
            )
            cv = opencv_trial(d)
            cv_views.append(cv["views"])
            for name in METHODS:
                rows[name].append(cv[name])
            r, t, z, u, stage = spotcal_trial(a.spotcal, d, a.views)
            ours.append((r, t))
            stages.append(stage)
            zs.append(z)
            used.append(u)
    rms = lambda xs: float(np.sqrt(np.mean(np.square(xs))))
    print(f"{a.trials} trials x {a.views} views, noise {a.noise} DN; views used: "
          f"OpenCV {min(cv_views)}-{max(cv_views)}, spotcal {min(used)}-{max(used)}")
    print(f"{'method':<12} {'rot RMS deg':>12} {'trans RMS mm':>13}")
    best_r = best_t = None
    for name, vals in rows.items():
        rr, tt = rms([v[0] for v in vals]), rms([v[1] for v in vals])
        best_r = rr if best_r is None else min(best_r, rr)
        best_t = tt if best_t is None else min(best_t, tt)
        print(f"{name:<12} {rr:12.5f} {tt:13.4f}")
    sr, st = rms([o[0] for o in stages]), rms([o[1] for o in stages])
    print(f"{'spotcal pose stage':<12} {sr:12.5f} {st:13.4f}")
    rr, tt = rms([o[0] for o in ours]), rms([o[1] for o in ours])
    print(f"{'spotcal':<12} {rr:12.5f} {tt:13.4f}")
    print(f"spotcal / best OpenCV: rotation {rr / best_r:.3f}, translation {tt / best_t:.3f}")
    z = np.array(zs)
    print("spotcal RMS z (w_x w_y w_z t_x t_y t_z):",
          " ".join(f"{x:.2f}" for x in np.sqrt(np.mean(z ** 2, axis=0))))


if __name__ == "__main__":
    sys.exit(main())
