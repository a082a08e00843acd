#!/usr/bin/env python3
"""Independent reference calibration of the caliscope videos (data/caliscope/).

Not omnitrack: opencv-contrib-python's own ChArUco pipeline (cv2.aruco.CharucoDetector on
every frame of the video, cv2.calibrateCamera), so omnitrack's tests on these real
videos can be centred on a result omnitrack did not produce. Two fits per video: the
default 5-coefficient model and the same with k3 fixed at 0 (cam_2's views do not
constrain k3: the default fit overfits it). Prints one JSON line per video and model.

Usage: caliscope_reference.py data/caliscope/cam_0.mp4 data/caliscope/cam_2.mp4
"""
import json
import sys

import cv2
import numpy as np


def board():
    # data/caliscope/board.toml: 4 x 5 squares of 54 mm, markers 40.5 mm, DICT_4X4_1000,
    # printed inverted.
    d = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_1000)
    b = cv2.aruco.CharucoBoard((4, 5), 0.054, 0.0405, d)
    p = cv2.aruco.DetectorParameters()
    p.detectInvertedMarker = True
    return b, cv2.aruco.CharucoDetector(b, cv2.aruco.CharucoParameters(), p)


def main():
    b, det = board()
    for path in sys.argv[1:]:
        cap = cv2.VideoCapture(path)
        obj, img, size = [], [], None
        while True:
            ok, frame = cap.read()
            if not ok:
                break
            gray = cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY)
            size = gray.shape[::-1]
            corners, ids, _, _ = det.detectBoard(gray)
            if ids is None or len(ids) < 8:
                continue
            o, i = b.matchImagePoints(corners, ids)
            obj.append(o)
            img.append(i)
        for name, flags in [("default", 0), ("fix_k3", cv2.CALIB_FIX_K3)]:
            rms, k, dist, _, _ = cv2.calibrateCamera(obj, img, size, None, None, flags=flags)
            print(json.dumps({
                "video": path, "model": name, "views": len(obj), "rms_px": rms,
                "fx": k[0, 0], "fy": k[1, 1], "cx": k[0, 2], "cy": k[1, 2],
                "dist": np.ravel(dist).tolist(), "opencv": cv2.__version__,
            }))


if __name__ == "__main__":
    main()
