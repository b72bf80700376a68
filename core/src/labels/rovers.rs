//! Labels of the other rovers in view (`[[rover]]`): which pixels show each, from the
//! renderer's instance ids, as a box, a pixel count and COCO's run-length mask.

use serde::{Deserialize, Serialize};

use crate::camera::CameraModel;
use crate::frames::{world_from_camera, Pose2};
use crate::scene::Scene;

/// A binary mask as COCO's uncompressed run-length encoding: the image read column by column
/// (top to bottom, left to right), the lengths of alternating runs of 0 and 1, starting with 0.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Rle {
    /// Rows, columns.
    pub size: [u32; 2],
    /// Run lengths.
    pub counts: Vec<u32>,
}

impl Rle {
    /// The mask of the pixels (row-major, `width` x `height`) where `hit` holds.
    pub fn of(width: usize, height: usize, hit: impl Fn(usize) -> bool) -> Self {
        let mut counts = Vec::new();
        let (mut run, mut value) = (0u32, false);
        for x in 0..width {
            for y in 0..height {
                if hit(y * width + x) != value {
                    counts.push(run);
                    run = 0;
                    value = !value;
                }
                run += 1;
            }
        }
        counts.push(run);
        Rle {
            size: [height as u32, width as u32],
            counts,
        }
    }

    /// Pixels in the mask.
    pub fn area(&self) -> u64 {
        self.counts
            .iter()
            .skip(1)
            .step_by(2)
            .map(|&c| c as u64)
            .sum()
    }
}

/// Another rover the frame shows.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RoverLabel {
    /// Its `[[rover]]` entry.
    pub index: usize,
    /// Its base link on the ground, world metres.
    pub position_m: [f64; 2],
    /// Its heading, degrees counter-clockwise from +x.
    pub heading_deg: f64,
    /// From the lens to its base link along the ground, metres.
    pub distance_m: f64,
    /// The pixels that show it: x, y, width, height (pixel edges: a one-pixel box at column
    /// c, row r is [c, r, 1, 1]).
    pub bbox_px: [f64; 4],
    /// How many pixels show it.
    pub visible_px: u64,
    /// Those pixels as COCO's uncompressed run-length mask.
    pub mask: Rle,
}

/// Every rover of `scene` that shows in `ids` (the frame's instance ids, row-major, at the
/// camera's size), `id_of(i)` being the id the renderer writes for rover `i`; rovers hidden
/// or out of view are left out.
pub fn rover_labels(
    scene: &Scene,
    cam: &CameraModel,
    pose: &Pose2,
    ids: &[u32],
    id_of: impl Fn(usize) -> u32,
) -> Vec<RoverLabel> {
    let (w, h) = (
        cam.resolution.width as usize,
        cam.resolution.height as usize,
    );
    if scene.rovers.is_empty() || ids.len() != w * h {
        return Vec::new();
    }
    let lens = world_from_camera(pose, &cam.mount).translation;
    let mut out = Vec::new();
    for (i, r) in scene.rovers.iter().enumerate() {
        let id = id_of(i);
        let (mut lo, mut hi, mut n) = ([usize::MAX; 2], [0usize; 2], 0u64);
        for (k, _) in ids.iter().enumerate().filter(|(_, &v)| v == id) {
            let (x, y) = (k % w, k / w);
            lo = [lo[0].min(x), lo[1].min(y)];
            hi = [hi[0].max(x), hi[1].max(y)];
            n += 1;
        }
        if n == 0 {
            continue;
        }
        out.push(RoverLabel {
            index: i,
            position_m: r.position_m.to_array(),
            heading_deg: r.heading_rad.to_degrees(),
            distance_m: (r.position_m - lens.truncate()).length(),
            bbox_px: [
                lo[0] as f64,
                lo[1] as f64,
                (hi[0] + 1 - lo[0]) as f64,
                (hi[1] + 1 - lo[1]) as f64,
            ],
            visible_px: n,
            mask: Rle::of(w, h, |k| ids[k] == id),
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn run_lengths_read_columns_and_start_with_zeros() {
        // 3 x 2, row-major: [0 1 1; 0 0 1]; by columns: 0 0 | 1 0 | 1 1.
        let px = [false, true, true, false, false, true];
        let rle = Rle::of(3, 2, |k| px[k]);
        assert_eq!(rle.size, [2, 3]);
        assert_eq!(rle.counts, vec![2, 1, 1, 2]);
        assert_eq!(rle.area(), 3);
        // A mask that starts with a set pixel opens with a zero-length run.
        let rle = Rle::of(1, 2, |k| k == 0);
        assert_eq!(rle.counts, vec![0, 1, 1]);
    }
}
