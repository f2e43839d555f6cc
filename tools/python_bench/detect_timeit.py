"""`spotcal.detect_spots` on the `detect/1024x768` bench frame, timed with timeit (issue
17: <= 1.2x the Rust bench in the same session).

    cargo run --release -p spotcal-spots --example bench_frames -- /tmp/bf
    python tools/python_bench/detect_timeit.py /tmp/bf/leds_1024x768.png
"""
import sys, timeit
import numpy as np
from PIL import Image
import spotcal
px = np.ascontiguousarray(np.asarray(Image.open(sys.argv[1])))
assert px.shape == (768, 1024) and px.dtype == np.uint8
assert len(spotcal.detect_spots(px)) == 7
n = 200
for rep in range(5):
    t = min(timeit.repeat(lambda: spotcal.detect_spots(px), number=n, repeat=3)) / n
    print(f"python detect_spots 1024x768: {t*1e3:.3f} ms")
