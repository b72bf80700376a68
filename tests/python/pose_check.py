"""Checks a swarmcam dataset's tag poses with OpenCV, an independent camera model.

Usage: pose_check.py DATASET_DIR

For every labelled tag of every label file: cv2.projectPoints of the tag's corner object points
(AprilTag's order, +-size_m/2) through the label's pose_camera, K and D (plumb_bob) lands on
corners_px within 0.05 px (swarmcam's labels put pixel centres at +0.5, OpenCV's at integers);
cv2.Rodrigues of rvec is R. For every tag at least 20 px wide with its four corners inside the
image, cv2.solvePnP with SOLVEPNP_IPPE_SQUARE on the labelled corners recovers pose_camera
within 1 mm and 0.5 deg. Prints one line, "pose ok: N tags projected, M solved", or raises.
"""

import json
import math
import os
import sys

import cv2
import numpy as np


def object_points(size):
    s = size / 2.0
    return np.array([[-s, s, 0.0], [s, s, 0.0], [s, -s, 0.0], [-s, -s, 0.0]])


def camera_matrices(camera):
    k = camera["intrinsics"]
    d = camera["distortion"]
    K = np.array([[k["fx_px"], 0.0, k["cx_px"]], [0.0, k["fy_px"], k["cy_px"]], [0.0, 0.0, 1.0]])
    D = np.array([d["k1"], d["k2"], d["p1"], d["p2"], d["k3"]])
    return K, D


def angle_between(Ra, Rb):
    cos = (np.trace(Ra.T @ Rb) - 1.0) / 2.0
    return math.degrees(math.acos(max(-1.0, min(1.0, cos))))


def check_tag(name, tag, camera, K, D):
    """Returns whether the tag was also solved with solvePnP."""
    pose = tag["pose_camera"]
    R = np.array(pose["R"])
    rvec = np.array(pose["rvec"])
    t = np.array(pose["t_m"])
    assert tag["family"] == "tag36h11", tag["family"]
    R_cv, _ = cv2.Rodrigues(rvec)
    assert np.abs(R_cv - R).max() < 1e-9, (name, R_cv, R)
    assert abs(np.linalg.det(R) - 1.0) < 1e-9, (name, R)
    obj = object_points(tag["size_m"])
    corners = np.array(tag["corners_px"]) - 0.5
    projected, _ = cv2.projectPoints(obj, rvec, t, K, D)
    error = np.abs(projected.reshape(4, 2) - corners).max()
    assert error < 0.05, (name, tag["face"], error, projected.reshape(4, 2), corners)
    width = min(np.linalg.norm(corners[i] - corners[(i + 1) % 4]) for i in range(4))
    inside = all(0.0 <= x <= camera["width"] and 0.0 <= y <= camera["height"] for x, y in corners)
    if width < 20.0 or not inside:
        return False
    ok, r_est, t_est = cv2.solvePnP(obj, corners, K, D, flags=cv2.SOLVEPNP_IPPE_SQUARE)
    assert ok, name
    R_est, _ = cv2.Rodrigues(r_est)
    dt = np.linalg.norm(t_est.reshape(3) - t)
    assert dt < 0.001, (name, tag["face"], dt, t_est.reshape(3), t)
    angle = angle_between(R_est, R)
    assert angle < 0.5, (name, tag["face"], angle)
    return True


def main(root):
    labels_dir = os.path.join(root, "labels")
    projected = solved = 0
    for name in sorted(f for f in os.listdir(labels_dir) if f.endswith(".json")):
        with open(os.path.join(labels_dir, name)) as f:
            labels = json.load(f)
        camera = labels["camera"]
        K, D = camera_matrices(camera)
        for tag in labels["tags"]:
            solved += check_tag(name, tag, camera, K, D)
            projected += 1
    assert solved > 0, "no tag was wide enough to solve"
    print(f"pose ok: {projected} tags projected, {solved} solved")


if __name__ == "__main__":
    main(sys.argv[1])
