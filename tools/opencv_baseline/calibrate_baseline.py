"""OpenCV's calibrateCamera on the points of spotcal's camera/calibrate_15x70 bench.

    cargo run --release -p spotcal-camera --example dump_points > /tmp/points.json
    python calibrate_baseline.py /tmp/points.json

Times cv2.calibrateCamera (k1 k2 only: CALIB_ZERO_TANGENT_DIST | CALIB_FIX_K3, as the
bench) with 1 thread and with OpenCV's default threads, median of 30 runs.
"""
import json
import sys
import time

import cv2
import numpy as np


def main(path):
    d = json.load(open(path))
    w, h = d["image_size"]
    obj = [np.array(v["object"], np.float32) for v in d["views"]]
    img = [np.array(v["image"], np.float32) for v in d["views"]]
    flags = cv2.CALIB_ZERO_TANGENT_DIST | cv2.CALIB_FIX_K3
    for threads in (1, -1):
        cv2.setNumThreads(threads)
        times = []
        for _ in range(30):
            t = time.perf_counter()
            rms, k, dist, _, _ = cv2.calibrateCamera(obj, img, (w, h), None, None, flags=flags)
            times.append(time.perf_counter() - t)
        times.sort()
        print(f"threads {threads}: median {1e3 * times[len(times) // 2]:.2f} ms; rms {rms:.4f}; "
              f"fx {k[0, 0]:.3f} fy {k[1, 1]:.3f} cx {k[0, 2]:.3f} cy {k[1, 2]:.3f} k1 {dist[0, 0]:.5f} k2 {dist[0, 1]:.5f}")


if __name__ == "__main__":
    main(sys.argv[1])
