"""Benchmark aid (never run by the tests): the time OpenCV's `imread` takes to decode the PNG
frames of each folder given, as `dff_ref_pipeline.py` reads them (`IMREAD_GRAYSCALE`, one
thread), best of five passes over all frames.

    VENV/bin/python crates/dff/benches/imread_time.py FOLDER [FOLDER ...]

VENV: a venv with `pip install numpy==2.4.6 opencv-contrib-python-headless==5.1.0.95` (the
baseline's). Prints one line per folder: milliseconds per frame.
"""
import glob
import os
import sys
import time

import cv2

cv2.setNumThreads(1)
for folder in sys.argv[1:]:
    files = sorted(glob.glob(os.path.join(folder, "*.png")))
    if not files:
        raise SystemExit(f"{folder}: no PNG files")
    best = float("inf")
    for _ in range(5):
        t = time.perf_counter()
        for f in files:
            if cv2.imread(f, cv2.IMREAD_GRAYSCALE) is None:
                raise SystemExit(f"{f}: cannot decode")
        best = min(best, time.perf_counter() - t)
    print(f"{folder}: {len(files)} frames, imread {1e3 * best / len(files):.2f} ms/frame")
