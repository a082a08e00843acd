#!/usr/bin/env python3
"""Plain opencv-contrib-python ChArUco calibration: the baseline of `make bench-calib`.

What a typical user would write with OpenCV's Python API (>= 4.7): for each image, in
turn and in a single process, read it grey, detect the ChArUco board with
cv2.aruco.CharucoDetector, collect the corners; then cv2.calibrateCamera (5-coefficient
model, default flags and criteria) on the views with at least 8 corners.

Measures the time spent detecting (including reading the images), the time spent in
calibrateCamera, and the total. Prints one line of JSON to stdout:
{"views_used", "rms_px", "fx", "fy", "cx", "cy", "dist", "detect_s", "calibrate_s",
"total_s", "opencv"}.

Usage: calib_baseline.py --board board.toml IMAGE...
"""
import argparse
import json
import os
import sys
import time
import tomllib

import cv2
import numpy as np

MIN_CORNERS = 8


def fail(msg):
    print(f"calib_baseline: {msg}", file=sys.stderr)
    sys.exit(2)


def load_board(path):
    try:
        with open(path, "rb") as f:
            cfg = tomllib.load(f)
        name = cfg["dictionary"]
        if not (name.startswith("DICT_") and hasattr(cv2.aruco, name)):
            raise ValueError(f"unknown dictionary {name!r}")
        dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, name))
        board = cv2.aruco.CharucoBoard(
            (int(cfg["squares_x"]), int(cfg["squares_y"])),
            float(cfg["square_m"]), float(cfg["marker_m"]), dictionary)
    except (OSError, tomllib.TOMLDecodeError, KeyError, TypeError, ValueError) as e:
        fail(f"cannot read board file {path}: {e!r}")
    board.setLegacyPattern(bool(cfg.get("legacy_pattern", False)))
    detector_params = cv2.aruco.DetectorParameters()
    detector_params.detectInvertedMarker = bool(cfg.get("inverted", False))
    detector = cv2.aruco.CharucoDetector(board, cv2.aruco.CharucoParameters(), detector_params)
    return board, detector


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--board", required=True, help="board definition (TOML)")
    ap.add_argument("images", nargs="+", help="calibration images")
    args = ap.parse_args()
    for path in args.images:
        if not os.path.isfile(path):
            fail(f"no such image file: {path}")

    t0 = time.perf_counter()
    board, detector = load_board(args.board)

    obj_points, img_points, size = [], [], None
    for path in args.images:
        gray = cv2.imread(path, cv2.IMREAD_GRAYSCALE)
        if gray is None:
            fail(f"cannot read image {path}")
        size = gray.shape[::-1]
        corners, ids, _, _ = detector.detectBoard(gray)
        if ids is None or len(ids) < MIN_CORNERS:
            continue
        obj, img = board.matchImagePoints(corners, ids)
        obj_points.append(obj)
        img_points.append(img)
    t1 = time.perf_counter()

    if len(obj_points) < 3:
        fail(f"board found (>= {MIN_CORNERS} corners) in only {len(obj_points)} images")
    rms, K, dist, _, _ = cv2.calibrateCamera(obj_points, img_points, size, None, None)
    t2 = time.perf_counter()

    print(json.dumps({
        "views_used": len(obj_points),
        "rms_px": rms,
        "fx": K[0, 0], "fy": K[1, 1], "cx": K[0, 2], "cy": K[1, 2],
        "dist": np.ravel(dist).tolist(),
        "detect_s": t1 - t0,
        "calibrate_s": t2 - t1,
        "total_s": t2 - t0,
        "opencv": cv2.__version__,
    }))


if __name__ == "__main__":
    main()
