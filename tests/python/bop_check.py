"""Checks a swarmcam dataset's BOP files with OpenCV and numpy.

Usage: bop_check.py DATASET_DIR

For every frame of bop/scene_gt.json: each instance's visible mask (read by cv2) has
px_count_visib pixels inside bbox_visib, visib_fract is px_count_visib / px_count_all; each tag
instance's model corners (bop/models/obj_00000K.ply, read here), projected by cv2.projectPoints
through cam_R_m2c, cam_t_m2c, cam_K and the lens's cam_D, land on the label file's corners
within 0.05 px; and the depth PNG (0.1 mm units, read by cv2) at every pixel of a tag's mask is
within the depths of the tag's plane over that pixel's square (rays by cv2.undistortPoints).
Prints one line, "bop ok: N frames, M instances, P depth pixels", or raises.
"""

import json
import os
import sys

import cv2
import numpy as np


def read_ply(path):
    with open(path) as f:
        lines = f.read().splitlines()
    n = next(int(l.split()[2]) for l in lines if l.startswith("element vertex"))
    start = lines.index("end_header") + 1
    return np.array([[float(v) for v in l.split()[:3]] for l in lines[start : start + n]])


def load(root, name):
    with open(os.path.join(root, "bop", name)) as f:
        return json.load(f)


def check_mask(root, im_id, k, info):
    mask = cv2.imread(os.path.join(root, "bop", "mask_visib", f"{im_id:06d}_{k:06d}.png"), cv2.IMREAD_UNCHANGED)
    assert mask is not None and mask.dtype == np.uint8, (im_id, k)
    ys, xs = np.nonzero(mask)
    assert len(xs) == info["px_count_visib"], (im_id, k, len(xs), info)
    assert set(np.unique(mask)) <= {0, 255}, (im_id, k)
    if len(xs):
        box = [int(xs.min()), int(ys.min()), int(xs.max() - xs.min() + 1), int(ys.max() - ys.min() + 1)]
        assert box == info["bbox_visib"], (im_id, k, box, info["bbox_visib"])
    assert info["px_count_visib"] <= info["px_count_all"], info
    assert abs(info["visib_fract"] - info["px_count_visib"] / max(info["px_count_all"], 1)) < 1e-12
    return mask


def plane_depth(xs, ys, R, t_mm, K, D):
    """The depth (mm) of the tag's plane along the rays through pixel positions xs, ys."""
    pts = np.stack([xs, ys], axis=1).astype(np.float64).reshape(-1, 1, 2)
    rays = cv2.undistortPoints(pts, K, D).reshape(-1, 2)
    rays = np.concatenate([rays, np.ones((len(rays), 1))], axis=1)
    n = R[:, 2]
    return (n @ t_mm) / (rays @ n)


def check_tag_depth(depth, mask, R, t_mm, K, D, scale):
    """Returns the number of mask pixels whose depth was checked against the tag's plane: each
    within the plane's depths over the pixel's square (where the renderer sampled it), 1 mm and
    0.2 % of slack."""
    ys, xs = np.nonzero(mask)
    if not len(xs):
        return 0
    corners = [plane_depth(xs + dx, ys + dy, R, t_mm, K, D) for dx in (-0.5, 0.5) for dy in (-0.5, 0.5)]
    lo, hi = np.min(corners, axis=0), np.max(corners, axis=0)
    got = depth[ys, xs].astype(np.float64) * scale
    ok = got > 0
    slack = 1.0 + 0.002 * hi[ok]
    bad = (got[ok] < lo[ok] - slack) | (got[ok] > hi[ok] + slack)
    assert not bad.any(), (got[ok][bad][:5], lo[ok][bad][:5], hi[ok][bad][:5])
    return int(ok.sum())


def main(root):
    cameras, gts, infos = load(root, "scene_camera.json"), load(root, "scene_gt.json"), load(root, "scene_gt_info.json")
    models = {k: read_ply(os.path.join(root, "bop", "models", f"obj_{k:06d}.ply")) for k in (1, 2, 3)}
    assert np.allclose(np.abs(models[1][:, :2]), 19.0) and np.allclose(models[1][:, 2], 0.0)
    assert np.allclose(np.abs(models[3]), 25.0)
    assert sorted(cameras) == sorted(gts) == sorted(infos)
    instances = depth_pixels = 0
    for key in sorted(gts, key=int):
        im_id = int(key)
        cam = cameras[key]
        K = np.array(cam["cam_K"]).reshape(3, 3)
        D = np.array(cam["cam_D"])
        with open(os.path.join(root, "labels", f"frame_{im_id:06d}.json")) as f:
            tags = json.load(f)["tags"]
        depth = cv2.imread(os.path.join(root, "bop", "depth", f"{im_id:06d}.png"), cv2.IMREAD_UNCHANGED)
        assert depth is not None and depth.dtype == np.uint16, im_id
        entries = gts[key]
        assert len(entries) == len(infos[key]) and len(entries) >= len(tags), (im_id, len(entries), len(tags))
        for k, (gt, info) in enumerate(zip(entries, infos[key])):
            mask = check_mask(root, im_id, k, info)
            R = np.array(gt["cam_R_m2c"]).reshape(3, 3)
            t = np.array(gt["cam_t_m2c"])
            if k < len(tags):
                tag = tags[k]
                assert gt["obj_id"] == (2 if tag["id"] == 256 else 1), (im_id, k, gt["obj_id"])
                rvec, _ = cv2.Rodrigues(R)
                projected, _ = cv2.projectPoints(models[gt["obj_id"]], rvec, t, K, D)
                error = np.abs(projected.reshape(4, 2) - (np.array(tag["corners_px"]) - 0.5)).max()
                assert error < 0.05, (im_id, k, error)
                depth_pixels += check_tag_depth(depth, mask, R, t, K, D, cam["depth_scale"])
            else:
                assert gt["obj_id"] == 3, (im_id, k, gt)
            instances += 1
    assert depth_pixels > 0
    print(f"bop ok: {len(gts)} frames, {instances} instances, {depth_pixels} depth pixels")


if __name__ == "__main__":
    main(sys.argv[1])
