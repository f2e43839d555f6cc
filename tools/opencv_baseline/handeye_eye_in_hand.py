"""Eye-in-hand on seeded synthetic poses: `spotcal handeye --setup eye-in-hand` against
OpenCV's five `calibrateHandEye` methods on the same data (issue 16).

    python handeye_eye_in_hand.py target/release/spotcal [--trials 100] [--poses 15]

The poses are simulated here, independently of spotcal's own generators: a camera on the
hand (`ee_from_camera`), a fixed target (`base_from_target`), random hand poses rotating
20-60 degrees about random axes around a working point, and the camera's measurement of
the target `camera_from_target = (base_from_ee ee_from_camera)^-1 base_from_target` with
noise on the right: a rotation vector N(0, `--rot-noise-deg`) per axis and a translation
N(0, `--trans-noise-mm`) per axis (a PnP's errors; the robot's poses are exact).

Prints, per method, the RMS over trials of the error of `ee_from_camera` (rotation angle,
degrees; translation, mm), spotcal's ratio to the best OpenCV method, and spotcal's
z = error / reported sigma per translation axis and rotation component (RMS z).
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile

import cv2
import numpy as np


def rodrigues(w):
    r, _ = cv2.Rodrigues(np.asarray(w, float).reshape(3, 1))
    return r


def log_rotation(r):
    w, _ = cv2.Rodrigues(r)
    return w.ravel()


def pose(r, t):
    m = np.eye(4)
    m[:3, :3] = r
    m[:3, 3] = t
    return m


def inverse(m):
    r, t = m[:3, :3], m[:3, 3]
    return pose(r.T, -r.T @ t)


def random_rotation(rng, lo_deg, hi_deg):
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    return rodrigues(axis * np.radians(rng.uniform(lo_deg, hi_deg)))


def trial(rng, n, rot_noise, trans_noise):
    ee_from_camera = pose(random_rotation(rng, 10, 170), rng.uniform(-80, 80, 3))
    # The target about 500 mm in front of the working pose's camera.
    work = pose(rodrigues([np.pi, 0, 0]), [500.0, 0.0, 400.0])
    camera0 = work @ ee_from_camera
    base_from_target = camera0 @ pose(random_rotation(rng, 0, 20), [0.0, 0.0, 500.0])
    robot, measured = [], []
    for _ in range(n):
        # Rotate about a point 500 mm in front of the camera, so the target stays in view.
        turn = random_rotation(rng, 20, 60)
        pivot = camera0 @ pose(np.eye(3), [0, 0, 500.0])
        moved = pivot @ pose(turn, [0, 0, 0]) @ inverse(pivot) @ camera0
        moved[:3, 3] += rng.uniform(-50, 50, 3)
        base_from_ee = moved @ inverse(ee_from_camera)
        truth = inverse(base_from_ee @ ee_from_camera) @ base_from_target
        noisy_r = truth[:3, :3] @ rodrigues(rng.normal(0, np.radians(rot_noise), 3))
        noisy_t = truth[:3, 3] + rng.normal(0, trans_noise, 3)
        robot.append(base_from_ee)
        measured.append(pose(noisy_r, noisy_t))
    return ee_from_camera, robot, measured


def entry(m):
    return {"rotation": m[:3, :3].tolist(), "translation": m[:3, 3].tolist()}


def errors(est, truth):
    d = est[:3, :3].T @ truth[:3, :3]
    angle = np.degrees(np.linalg.norm(log_rotation(d)))
    return angle, np.linalg.norm(est[:3, 3] - truth[:3, 3])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("spotcal")
    ap.add_argument("--trials", type=int, default=100)
    ap.add_argument("--poses", type=int, default=15)
    ap.add_argument("--rot-noise-deg", type=float, default=0.1)
    ap.add_argument("--trans-noise-mm", type=float, default=0.5)
    ap.add_argument("--seed", type=int, default=16)
    a = ap.parse_args()
    rng = np.random.default_rng(a.seed)
    methods = {
        "Tsai": cv2.CALIB_HAND_EYE_TSAI,
        "Park": cv2.CALIB_HAND_EYE_PARK,
        "Horaud": cv2.CALIB_HAND_EYE_HORAUD,
        "Andreff": cv2.CALIB_HAND_EYE_ANDREFF,
        "Daniilidis": cv2.CALIB_HAND_EYE_DANIILIDIS,
    }
    sq = {k: [0.0, 0.0] for k in list(methods) + ["spotcal"]}
    z_t, z_r = [], []
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "poses.json")
        for _ in range(a.trials):
            truth, robot, measured = trial(rng, a.poses, a.rot_noise_deg, a.trans_noise_mm)
            json.dump(
                {"poses": [{"base_from_ee": entry(b), "camera_from_target": entry(c)}
                           for b, c in zip(robot, measured)]},
                open(path, "w"),
            )
            out = subprocess.run(
                [a.spotcal, "handeye", "--setup", "eye-in-hand", "--poses", path],
                capture_output=True, text=True, check=True,
            )
            v = json.loads(out.stdout)
            e = v["ee_from_camera"]
            est = pose(np.array(e["rotation"]), np.array(e["translation"]))
            ra, te = errors(est, truth)
            sq["spotcal"][0] += ra ** 2
            sq["spotcal"][1] += te ** 2
            s = v["std"]["ee_from_camera"]
            z_t.append((est[:3, 3] - truth[:3, 3]) / np.array(s["translation"]))
            # The rotation's local increment on the right (the library's convention).
            z_r.append(log_rotation(truth[:3, :3].T @ est[:3, :3]) / np.array(s["rotation_rad"]))
            rg = [b[:3, :3] for b in robot]
            tg = [b[:3, 3].reshape(3, 1) for b in robot]
            rt = [c[:3, :3] for c in measured]
            tt = [c[:3, 3].reshape(3, 1) for c in measured]
            for name, m in methods.items():
                r, t = cv2.calibrateHandEye(rg, tg, rt, tt, method=m)
                ra, te = errors(pose(r, t.ravel()), truth)
                sq[name][0] += ra ** 2
                sq[name][1] += te ** 2
    rms = {k: (np.sqrt(v[0] / a.trials), np.sqrt(v[1] / a.trials)) for k, v in sq.items()}
    best_r = min(rms[k][0] for k in methods)
    best_t = min(rms[k][1] for k in methods)
    print(f"{a.trials} trials x {a.poses} poses, noise {a.rot_noise_deg} deg / {a.trans_noise_mm} mm, seed {a.seed}")
    print("| method | rotation RMS (deg) | translation RMS (mm) |")
    print("|---|---|---|")
    for k, (r, t) in rms.items():
        print(f"| {k} | {r:.4f} | {t:.3f} |")
    print(f"spotcal / best OpenCV: rotation {rms['spotcal'][0] / best_r:.3f}, translation {rms['spotcal'][1] / best_t:.3f}")
    zt, zr = np.array(z_t), np.array(z_r)
    print("spotcal RMS z, translation x y z:", np.sqrt((zt ** 2).mean(axis=0)).round(2).tolist())
    print("spotcal RMS z, rotation x y z:", np.sqrt((zr ** 2).mean(axis=0)).round(2).tolist())


if __name__ == "__main__":
    sys.exit(main())
