#!/usr/bin/env python3
"""OpenCV's ArUco module with its AprilTag 36h11 dictionary as a detector for `swarmcam score`,
`swarmcam sweep --detector-cmd` and `swarmcam detector-bench --detector-cmd`.

Offline, on image files: a detection a line (the detections format of docs/detectors.md):

    python opencv_aruco_detector.py frames/*.png > aruco.jsonl
    swarmcam score --labels frames --detections aruco=aruco.jsonl --pixel-centre 0

As a long-running process (a request a line on standard input, a reply a line):

    swarmcam detector-bench --detector-cmd 'python opencv_aruco_detector.py --serve' \
        --detector-name cv2.aruco --detector-pixel-centre 0 --out bench-aruco

Its corners are OpenCV's: pixel centres at integers (hence `--pixel-centre 0`), and ArUco's
order (top-left, top-right, bottom-right, bottom-left of its upright marker), written here in
AprilTag's order (bottom-left, bottom-right, top-right, top-left of AprilTag's upright tag,
which is ArUco's turned half a turn). The detector runs at OpenCV's
default parameters, with AprilTag's own corner refinement (`CORNER_REFINE_APRILTAG`) unless
`--refine none|subpix|contour` says otherwise.
"""

import argparse
import json
import sys

import cv2

REFINE = {
    "none": cv2.aruco.CORNER_REFINE_NONE,
    "subpix": cv2.aruco.CORNER_REFINE_SUBPIX,
    "contour": cv2.aruco.CORNER_REFINE_CONTOUR,
    "apriltag": cv2.aruco.CORNER_REFINE_APRILTAG,
}


def make_detector(refine):
    params = cv2.aruco.DetectorParameters()
    params.cornerRefinementMethod = REFINE[refine]
    dictionary = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_APRILTAG_36h11)
    return cv2.aruco.ArucoDetector(dictionary, params)


def detections(detector, path):
    img = cv2.imread(path, cv2.IMREAD_GRAYSCALE)
    if img is None:
        raise SystemExit(f"{path}: not an image OpenCV can read")
    corners, ids, _ = detector.detectMarkers(img)
    out = []
    for c, i in zip(corners, [] if ids is None else ids.reshape(-1)):
        tl, tr, br, bl = (list(map(float, p)) for p in c.reshape(4, 2))
        # ArUco's upright AprilTag is AprilTag's turned half a turn: its top-right corner is
        # AprilTag's first (measured with `swarmcam score`: 41 px of corner error otherwise).
        out.append({"id": int(i), "corners_px": [tr, tl, bl, br], "family": "tag36h11"})
    return out


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("images", nargs="*", help="image files (offline mode)")
    p.add_argument("--serve", action="store_true", help="answer requests on standard input")
    p.add_argument("--refine", choices=sorted(REFINE), default="apriltag")
    a = p.parse_args()
    if a.serve == bool(a.images):
        p.error("give image files, or --serve")
    detector = make_detector(a.refine)
    if a.serve:
        for line in sys.stdin:
            if line.strip():
                print(json.dumps(detections(detector, json.loads(line)["image"])), flush=True)
        return
    for path in a.images:
        for d in detections(detector, path):
            d["image"] = path
            print(json.dumps(d))


if __name__ == "__main__":
    main()
