//! YOLO detection and pose labels of a dataset, in Ultralytics' layout: one text file a frame,
//! one line a labelled tag (its class, its box, its four corners as keypoints), then one a
//! rover in view (class `rover`, its box, its keypoints unlabelled), and `data.yaml`, which
//! names the classes and the keypoints.

use std::fmt::Write;

use glam::DVec2;

use super::coco::{
    category_of, BOUNDARY_CATEGORY, HOME_CATEGORY, RESOURCE_CATEGORY, ROVER_CATEGORY,
};
use crate::labels::{clipped_box, RoverLabel, TagLabel};

/// The class names by class number (COCO's category ids less one).
pub const CLASS_NAMES: [&str; 4] = ["resource", "home", "boundary", "rover"];

/// A keypoint's visibility as YOLO-pose writes it: inside the image and seen.
pub const VISIBLE: u8 = 2;
/// Inside the image but behind a nearer surface.
pub const OCCLUDED: u8 = 1;
/// Outside the image (its coordinates written as 0 0, as Ultralytics wants them).
pub const OUTSIDE: u8 = 0;

/// The class number of a tag id.
pub fn class_of(tag_id: u32) -> u32 {
    category_of(tag_id) - 1
}

/// The label file of one frame of `width` x `height`: a line a tag whose black square shows
/// inside the image (the tags COCO annotates, in the same order):
/// `class cx cy w h x0 y0 v0 x1 y1 v1 x2 y2 v2 x3 y3 v3`, every coordinate divided by the
/// image's size, the box that of COCO, the corners in AprilTag's order; then a line a rover in
/// view, its box the pixels that show it and its keypoints `0 0 0` (none: Ultralytics reads
/// v = 0 as unlabelled). Numbers are written in the shortest form that reads back to the same
/// f64.
pub fn label_file(tags: &[TagLabel], rovers: &[RoverLabel], width: u32, height: u32) -> String {
    let (w, h) = (width as f64, height as f64);
    let mut out = String::new();
    for t in tags {
        let corners = t.corners_px.map(DVec2::from);
        let Some([x, y, bw, bh]) = clipped_box(&corners, w, h) else {
            continue;
        };
        let _ = write!(
            out,
            "{} {} {} {} {}",
            class_of(t.id),
            (x + bw / 2.0) / w,
            (y + bh / 2.0) / h,
            bw / w,
            bh / h
        );
        for (c, &seen) in corners.iter().zip(&t.corners_visible) {
            let inside = c.x >= 0.0 && c.y >= 0.0 && c.x <= w && c.y <= h;
            if !inside {
                let _ = write!(out, " 0 0 {OUTSIDE}");
            } else {
                let v = if seen { VISIBLE } else { OCCLUDED };
                let _ = write!(out, " {} {} {v}", c.x / w, c.y / h);
            }
        }
        out.push('\n');
    }
    for r in rovers {
        let [x, y, bw, bh] = r.bbox_px;
        let _ = writeln!(
            out,
            "{} {} {} {} {}{}",
            ROVER_CATEGORY - 1,
            (x + bw / 2.0) / w,
            (y + bh / 2.0) / h,
            bw / w,
            bh / h,
            " 0 0 0".repeat(4)
        );
    }
    out
}

/// `yolo/data.yaml`: where the images and labels are, the classes, the keypoint shape and the
/// keypoints' order under a horizontal flip, with why a flip is not an augmentation for tags.
pub fn data_yaml() -> String {
    debug_assert_eq!(
        [
            RESOURCE_CATEGORY,
            HOME_CATEGORY,
            BOUNDARY_CATEGORY,
            ROVER_CATEGORY
        ],
        [1, 2, 3, 4]
    );
    let mut names = String::new();
    for (k, n) in CLASS_NAMES.iter().enumerate() {
        let _ = writeln!(names, "  {k}: {n}");
    }
    format!(
        "# YOLO detection and pose labels of a swarmcam dataset (Ultralytics' layout).
# yolo/images is a link to the dataset's images/; yolo/labels/frame_NNNNNN.txt has a line a
# labelled tag: class cx cy w h, then its four corners in AprilTag's order as x y v, all
# divided by the image's size; v 2 visible, 1 behind a nearer surface, 0 outside the image
# (written 0 0 0); then a line a rover in view (class 3, its keypoints all 0 0 0). Every frame is in both splits: split the frames as your study needs.
train: images
val: images
names:
{names}kpt_shape: [4, 3]
# Do not train with horizontal flips (Ultralytics: fliplr: 0.0). A mirrored tag is another
# bit pattern: it reads as no tag36h11 code, or as another one, so a flipped image shows no
# tag where its label says there is one. flip_idx says what a flip does to the corners (0
# and 1 swap, 2 and 3 swap) for tools that need one.
flip_idx: [1, 0, 3, 2]
"
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::HOME_TAG_ID;

    fn tag(id: u32, corners: [[f64; 2]; 4], corners_visible: [bool; 4]) -> TagLabel {
        TagLabel::with_corners(id, corners, corners_visible)
    }

    #[test]
    fn lines_boxes_and_keypoints() {
        // A 32 px home tag with its third corner hidden, one hanging over the left edge, one
        // wholly outside.
        let home = tag(
            HOME_TAG_ID,
            [[16.0, 48.0], [48.0, 48.0], [48.0, 16.0], [16.0, 16.0]],
            [true, true, false, true],
        );
        let over = tag(
            0,
            [[-16.0, 48.0], [16.0, 48.0], [16.0, 16.0], [-16.0, 16.0]],
            [false, true, true, false],
        );
        let gone = tag(
            0,
            [[-48.0, 48.0], [-16.0, 48.0], [-16.0, 16.0], [-48.0, 16.0]],
            [false; 4],
        );
        // And a rover in view, 64 x 48 px at (32, 24).
        let rover = RoverLabel {
            index: 0,
            position_m: [1.0, 0.0],
            heading_deg: 0.0,
            distance_m: 1.0,
            bbox_px: [32.0, 24.0, 64.0, 48.0],
            visible_px: 3000,
            mask: crate::labels::Rle {
                size: [240, 320],
                counts: vec![76800],
            },
        };
        let text = label_file(&[home, over, gone], &[rover], 320, 240);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 3, "{text}");
        assert_eq!(lines[2], "3 0.2 0.2 0.2 0.2 0 0 0 0 0 0 0 0 0 0 0 0");
        assert_eq!(
            lines[0],
            "1 0.1 0.13333333333333333 0.1 0.13333333333333333 \
             0.05 0.2 2 0.15 0.2 2 0.15 0.06666666666666667 1 0.05 0.06666666666666667 2"
        );
        assert_eq!(
            lines[1],
            "0 0.025 0.13333333333333333 0.05 0.13333333333333333 \
             0 0 0 0.05 0.2 2 0.05 0.06666666666666667 2 0 0 0"
        );
        assert!(data_yaml().contains("  1: home\n  2: boundary\n  3: rover\nkpt_shape: [4, 3]\n"));
    }
}
