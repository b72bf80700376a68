"""Checks a swarmcam dataset's COCO file with pycocotools, the reference COCO reader.

Usage: coco_check.py DATASET_DIR

Loads coco.json with pycocotools.coco.COCO, checks that every image is a frame of the dataset
with its size, that each frame's annotation count is its label file's tag and rover count, that
every tag's segmentation rasterises (pycocotools.mask) to about its stated area, that every
rover's run-length mask decodes to exactly its stated area and box (pycocotools.mask's area and
toBbox), and that the annotations, scored against themselves as detections with COCOeval, give
a bbox AP of 1. Prints one line, "coco ok: N images, M annotations (R rovers)", or raises.
"""

import json
import os
import sys

from pycocotools import mask as mask_utils
from pycocotools.coco import COCO
from pycocotools.cocoeval import COCOeval


def main(root):
    coco = COCO(os.path.join(root, "coco.json"))
    names = {c["name"] for c in coco.loadCats(coco.getCatIds())}
    assert names == {"resource", "home", "boundary", "rover"}, names
    labels_dir = os.path.join(root, "labels")
    label_files = sorted(f for f in os.listdir(labels_dir) if f.endswith(".json"))
    assert len(coco.getImgIds()) == len(label_files), (len(coco.getImgIds()), len(label_files))
    total = rovers = 0
    for name in label_files:
        with open(os.path.join(labels_dir, name)) as f:
            labels = json.load(f)
        index = labels["frame"]["index"]
        img = coco.loadImgs(index)[0]
        assert img["file_name"] == labels["frame"]["image"], img
        assert os.path.exists(os.path.join(root, img["file_name"])), img
        assert (img["width"], img["height"]) == (labels["camera"]["width"], labels["camera"]["height"])
        anns = coco.loadAnns(coco.getAnnIds(imgIds=[index]))
        labelled_rovers = labels.get("rovers", [])
        assert len(anns) == len(labels["tags"]) + len(labelled_rovers), (name, len(anns))
        rover_anns = [a for a in anns if a["category_id"] == 4]
        assert len(rover_anns) == len(labelled_rovers), (name, len(rover_anns))
        for a, r in zip(rover_anns, labelled_rovers):
            rle = mask_utils.frPyObjects(a["segmentation"], img["height"], img["width"])
            assert int(mask_utils.area(rle)) == a["area"] == r["visible_px"] > 0, (name, a["id"])
            assert [float(v) for v in mask_utils.toBbox(rle)] == a["bbox"] == r["bbox_px"], (
                name, a["id"], mask_utils.toBbox(rle), a["bbox"])
            assert a["rover_index"] == r["index"], (name, a["id"])
        rovers += len(rover_anns)
        for a in anns:
            if a["category_id"] == 4:
                continue
            assert len(a["keypoints"]) == 12 and a["tag_id"] in (0, 1, 256), a
            x, y, w, h = a["bbox"]
            assert w > 0 and h > 0 and x >= 0 and y >= 0, a["bbox"]
            assert x + w <= img["width"] + 1e-6 and y + h <= img["height"] + 1e-6, a["bbox"]
            rle = mask_utils.frPyObjects(a["segmentation"], img["height"], img["width"])
            raster = float(mask_utils.area(mask_utils.merge(rle)))
            # Rasterising a polygon of a few pixels gains or loses up to about its perimeter.
            slack = 2.0 * (w + h) + 2.0
            assert abs(raster - a["area"]) <= slack, (name, a["id"], raster, a["area"])
        total += len(anns)
    assert total == len(coco.getAnnIds()), (total, len(coco.getAnnIds()))
    if total:
        detections = [
            {"image_id": a["image_id"], "category_id": a["category_id"], "bbox": a["bbox"], "score": 1.0}
            for a in coco.loadAnns(coco.getAnnIds())
        ]
        evaluation = COCOeval(coco, coco.loadRes(detections), "bbox")
        # A frame looking at a pile holds over COCO's default 100 detections.
        evaluation.params.maxDets = [1, 10, 10000]
        sys.stdout = open(os.devnull, "w")
        evaluation.evaluate()
        evaluation.accumulate()
        sys.stdout = sys.__stdout__
        # AP over IoU 0.5:0.95, all areas, the largest detection count (summarize() reports
        # only for 100 detections an image).
        precision = evaluation.eval["precision"][:, :, :, 0, -1]
        ap = float(precision[precision > -1].mean())
        assert ap > 0.99, ap
    print(f"coco ok: {len(label_files)} images, {total} annotations ({rovers} rovers)")


if __name__ == "__main__":
    main(sys.argv[1])
