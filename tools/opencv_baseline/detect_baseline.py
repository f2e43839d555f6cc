#!/usr/bin/env python3
"""OpenCV baselines for spotcal's detector (docs/benchmarks.md, detect section).

Set up (OpenCV from PyPI, outside the repository):

    python3 -m venv /tmp/cvenv
    /tmp/cvenv/bin/pip install numpy opencv-python-headless

bench DIR
    Times cv2.threshold + cv2.connectedComponentsWithStats (8-connectivity) on the
    PNG frames that `cargo run --release -p spotcal-spots --example bench_frames -- DIR`
    writes (the frames of `benches/detect.rs`), median of 50 runs, with OpenCV's
    default thread count and with one thread (spotcal measures crowded frames on one
    thread per core by default; `detect/isolated_262k_one_thread` is its one-thread run).
    The thresholds are fixed levels between background and spots (20 DN on the LED
    frame, whose background is 12 DN; 100 DN on the lattice of 200 DN spots on 10 DN):
    any level in between gives the same components.

circles VISP_DIR
    The OpenCV reference for the ViSP circle-grid photos: findCirclesGrid((6, 6),
    CALIB_CB_SYMMETRIC_GRID), then findHomography(grid, centres, 0) from the 34-mm grid
    and the RMS and largest reprojection distance, px, per photo.
"""

import sys
import time
from pathlib import Path

import cv2
import numpy as np


def bench(folder: Path) -> None:
    frames = {
        "detect/1024x768": ("leds_1024x768.png", 20),
        "detect/isolated_262k": ("isolated_262k.png", 100),
    }
    print(f"OpenCV {cv2.__version__}, default threads {cv2.getNumThreads()}")
    default_threads = cv2.getNumThreads()
    for bench_id, (name, level) in frames.items():
        img = cv2.imread(str(folder / name), cv2.IMREAD_GRAYSCALE)
        if img is None:
            sys.exit(f"{folder / name}: cannot read (run the bench_frames example first)")
        for threads in (default_threads, 1):
            cv2.setNumThreads(threads)
            times = []
            count = 0
            for _ in range(50):
                t0 = time.perf_counter()
                _, binary = cv2.threshold(img, level, 255, cv2.THRESH_BINARY)
                count, _, _, _ = cv2.connectedComponentsWithStats(binary, connectivity=8)
                times.append(time.perf_counter() - t0)
            print(
                f"{bench_id}: threshold + connectedComponentsWithStats, {threads} thread(s): "
                f"{np.median(times) * 1e3:.3f} ms ({count - 1} components)"
            )
        cv2.setNumThreads(default_threads)


def circles(folder: Path) -> None:
    grid = np.array([[34.0 * (k % 6), 34.0 * (k // 6)] for k in range(36)], np.float64)
    for i in range(1, 6):
        path = folder / f"circles-0{i}.jpg"
        img = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
        if img is None:
            sys.exit(f"{path}: cannot read")
        found, centres = cv2.findCirclesGrid(img, (6, 6), flags=cv2.CALIB_CB_SYMMETRIC_GRID)
        if not found:
            print(f"{path.name}: grid not found")
            continue
        centres = centres.reshape(-1, 2).astype(np.float64)
        h, _ = cv2.findHomography(grid, centres, 0)
        back = cv2.perspectiveTransform(grid.reshape(-1, 1, 2), h).reshape(-1, 2)
        err = np.linalg.norm(back - centres, axis=1)
        print(
            f"{path.name}: 36 centres, homography RMS {np.sqrt((err**2).mean()):.3f} px, "
            f"max {err.max():.3f} px"
        )


def main() -> None:
    if len(sys.argv) != 3 or sys.argv[1] not in ("bench", "circles"):
        sys.exit(__doc__)
    {"bench": bench, "circles": circles}[sys.argv[1]](Path(sys.argv[2]))


if __name__ == "__main__":
    main()
