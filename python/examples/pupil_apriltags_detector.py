#!/usr/bin/env python3
"""pupil-apriltags as a detector for `swarmcam score` and `swarmcam sweep --detector-cmd`.

Offline, on image files: a detection a line (the detections format of docs/detectors.md):

    python pupil_apriltags_detector.py frames/*.png > detections.jsonl
    swarmcam score --labels frames --detections pupil=detections.jsonl

As a long-running process for a sweep (the library loads once): a request a line on standard
input, `{"image": PATH, "frame": N, ...}`, and a reply a line, a JSON array of detections:

    swarmcam sweep --param turn --values 0,30,60 \
        --detector-cmd 'python pupil_apriltags_detector.py --serve' --detector-name pupil

pupil-apriltags wraps the same C AprilTag 3 library as swarmcam's detection core, so its
corners are in the library's order and pixel convention (pixel centres at +0.5), the labels'.
Its defaults differ from the core's: it decimates the image by 2 before finding quads
(`--quad-decimate 1` is the core's setting). With `--pose FX,FY,CX,CY` (the camera matrix in
OpenCV's convention, as `swarmcam camera --print` gives it) each detection gets the library's
pose estimate, which ignores lens distortion.
"""

import argparse
import json
import sys

import cv2
import numpy as np
from pupil_apriltags import Detector

TAG_SIZE_M = 0.038


def gray(path):
    """The image as 8-bit grey, with the detection core's weights (0.299, 0.587, 0.114)."""
    bgr = cv2.imread(path, cv2.IMREAD_COLOR)
    if bgr is None:
        raise SystemExit(f"{path}: not an image OpenCV can read")
    b, g, r = (bgr[..., k].astype(np.uint32) for k in range(3))
    return ((299 * r + 587 * g + 114 * b + 500) // 1000).astype(np.uint8)


def detections(detector, path, pose):
    """Every tag36h11 detection in the image at `path`, as detection objects."""
    img = gray(path)
    if pose is None:
        found = detector.detect(img)
    else:
        fx, fy, cx, cy = pose
        # The library's pixel convention puts pixel centres at +0.5: so does its camera centre.
        found = detector.detect(
            img, estimate_tag_pose=True, camera_params=(fx, fy, cx + 0.5, cy + 0.5), tag_size=TAG_SIZE_M
        )
    out = []
    for d in found:
        det = {
            "id": int(d.tag_id),
            "corners_px": [[float(x), float(y)] for x, y in d.corners],
            "family": d.tag_family.decode() if isinstance(d.tag_family, bytes) else d.tag_family,
            "score": float(d.decision_margin),
            "hamming": int(d.hamming),
        }
        if pose is not None and d.pose_R is not None:
            det["pose_camera"] = {
                "R": [[float(v) for v in row] for row in d.pose_R],
                "t_m": [float(v) for v in np.asarray(d.pose_t).reshape(3)],
            }
        out.append(det)
    return out


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("images", nargs="*", help="image files (offline mode)")
    p.add_argument("--serve", action="store_true", help="answer requests on standard input")
    p.add_argument("--quad-decimate", type=float, default=2.0, help="pupil-apriltags' default 2")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--pose", help="FX,FY,CX,CY: also estimate each tag's pose")
    a = p.parse_args()
    if a.serve == bool(a.images):
        p.error("give image files, or --serve")
    pose = None
    if a.pose:
        pose = [float(v) for v in a.pose.split(",")]
        if len(pose) != 4:
            p.error("--pose takes FX,FY,CX,CY")
    detector = Detector(families="tag36h11", quad_decimate=a.quad_decimate, nthreads=a.threads)
    if a.serve:
        for line in sys.stdin:
            if not line.strip():
                continue
            request = json.loads(line)
            print(json.dumps(detections(detector, request["image"], pose)), flush=True)
        return
    for path in a.images:
        for d in detections(detector, path, pose):
            d["image"] = path
            print(json.dumps(d))


if __name__ == "__main__":
    main()
