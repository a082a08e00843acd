#!/usr/bin/env python3
"""Plain opencv-contrib-python ArUco tracking loop: the baseline of `make bench-track`.

What a typical user would write: cv2.VideoCapture the video and, for every frame,
convert to grey and run cv2.aruco.ArucoDetector (sub-pixel corner refinement) on the
full frame, keeping the marker with the wanted id.

Measures two passes over the same video: first decoding alone (read every frame, no
detection), then the whole detection loop, decoding included. Prints one line of JSON
to stdout: {"frames", "found", "loop_s", "loop_fps", "decode_only_s", "decode_fps",
"opencv"}.

With --corners FILE it also writes, after the timing, the wanted marker's corners in
every frame where it was found (CSV: frame,x0,y0,x1,y1,x2,y2,x3,y3, pixels, OpenCV
order), so the benchmark can score them against the ground truth.

Usage: track_baseline.py --dictionary DICT_4X4_50 --id 7 [--max-frames N] [--corners F] VIDEO
"""
import argparse
import json
import os
import sys
import time

import cv2


def fail(msg):
    print(f"track_baseline: {msg}", file=sys.stderr)
    sys.exit(2)


def open_video(path):
    cap = cv2.VideoCapture(path)
    if not cap.isOpened():
        fail(f"cannot open video {path}")
    return cap


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dictionary", required=True, help="OpenCV dictionary name, e.g. DICT_4X4_50")
    ap.add_argument("--id", type=int, required=True, help="id of the marker to track")
    ap.add_argument("--max-frames", type=int, default=None, help="stop after N frames")
    ap.add_argument("--corners", default=None, help="write the marker's corners per frame (CSV)")
    ap.add_argument("video")
    args = ap.parse_args()
    if not os.path.isfile(args.video):
        fail(f"no such video file: {args.video}")
    if not (args.dictionary.startswith("DICT_") and hasattr(cv2.aruco, args.dictionary)):
        fail(f"unknown dictionary {args.dictionary!r}")
    max_frames = args.max_frames if args.max_frames is not None else float("inf")

    # Pass 1: decoding alone.
    cap = open_video(args.video)
    t0 = time.perf_counter()
    decoded = 0
    while decoded < max_frames:
        ok, frame = cap.read()
        if not ok:
            break
        decoded += 1
    decode_s = time.perf_counter() - t0
    cap.release()

    # Pass 2: decode + grey + detect on the full frame.
    dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, args.dictionary))
    params = cv2.aruco.DetectorParameters()
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    detector = cv2.aruco.ArucoDetector(dictionary, params)

    cap = open_video(args.video)
    t0 = time.perf_counter()
    frames = found = 0
    hits = []
    while frames < max_frames:
        ok, frame = cap.read()
        if not ok:
            break
        gray = cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY)
        corners, ids, _ = detector.detectMarkers(gray)
        if ids is not None and args.id in ids.ravel():
            found += 1
            i = list(ids.ravel()).index(args.id)
            hits.append((frames, corners[i].reshape(4, 2)))
        frames += 1
    loop_s = time.perf_counter() - t0
    cap.release()

    if args.corners:
        tmp = args.corners + ".tmp"
        with open(tmp, "w") as f:
            f.write("frame,x0,y0,x1,y1,x2,y2,x3,y3\n")
            for k, c in hits:
                f.write(f"{k}," + ",".join(f"{v:.4f}" for v in c.ravel()) + "\n")
        os.replace(tmp, args.corners)

    if frames == 0:
        fail(f"no frame could be decoded from {args.video}")
    print(json.dumps({
        "frames": frames,
        "found": found,
        "loop_s": loop_s,
        "loop_fps": frames / loop_s,
        "decode_only_s": decode_s,
        "decode_fps": decoded / decode_s,
        "opencv": cv2.__version__,
    }))


if __name__ == "__main__":
    main()
