//! The blob pre-stage: AprilTag read only where [`swarmcam_core::blob`] finds a tag candidate.
//! Each candidate's box, widened by a margin for the tag's white border and the cube's face, is
//! cut out of the frame, enlarged when it is small (so that a far tag's cells are two pixels
//! or more when its quads are fitted), read by the detection core and put back in the frame's
//! pixels. A tag found in two overlapping cut-outs counts once, the read with the higher
//! decision margin.

use glam::{DMat3, DVec3};
use image::imageops::{self, FilterType};

use swarmcam_core::blob::{find_blobs, Blob, BlobConfig};
use swarmcam_core::detect::{sort_detections, Detection, Detector, MIN_IMAGE_SIDE_PX};
use swarmcam_core::gray::GrayImage;

use crate::error::Result;

/// How the candidates are cut out and enlarged.
#[derive(Clone, Debug, PartialEq)]
pub struct BlobStage {
    /// What counts as a candidate.
    pub blobs: BlobConfig,
    /// The margin around a candidate's box on every side, as a fraction of its longer side (a
    /// tag's white border is an eighth of its black square; the rest is the cube's face, where
    /// the quad's outer edge is fitted).
    pub margin_fraction: f64,
    /// ... and at least this many pixels.
    pub min_margin_px: u32,
    /// A candidate whose box is shorter than this on its longer side is enlarged ...
    pub enlarge_below_px: u32,
    /// ... by this factor, bilinearly (pixel centres kept aligned).
    pub enlarge_factor: u32,
    /// Two reads of one id whose centres are closer than this, frame pixels, are one tag.
    pub same_tag_px: f64,
}

impl Default for BlobStage {
    fn default() -> Self {
        BlobStage {
            blobs: BlobConfig::default(),
            margin_fraction: 0.3,
            min_margin_px: 6,
            // A black square of 24 px has cells of 3 px.
            enlarge_below_px: 24,
            enlarge_factor: 2,
            same_tag_px: 2.0,
        }
    }
}

/// A cut-out: its first column and row in the frame and its enlargement.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Window {
    x0: u32,
    y0: u32,
    x1: u32,
    y1: u32,
    scale: u32,
}

impl BlobStage {
    /// The tags `detector` reads in `image`'s candidates, in the frame's pixels and the
    /// detection core's order.
    pub fn detect(&self, detector: &mut Detector, image: &GrayImage) -> Result<Vec<Detection>> {
        let frame = image::GrayImage::from_raw(image.width(), image.height(), image.data().into())
            .unwrap_or_default();
        let mut found: Vec<Detection> = Vec::new();
        for window in self.windows(image)? {
            let cut = imageops::crop_imm(
                &frame,
                window.x0,
                window.y0,
                window.x1 - window.x0,
                window.y1 - window.y0,
            )
            .to_image();
            let cut = if window.scale > 1 {
                imageops::resize(
                    &cut,
                    cut.width() * window.scale,
                    cut.height() * window.scale,
                    FilterType::Triangle,
                )
            } else {
                cut
            };
            let gray = GrayImage::new(cut.width(), cut.height(), cut.into_raw())?;
            for read in detector.detect(&gray) {
                self.keep(&mut found, window.to_frame(read));
            }
        }
        sort_detections(&mut found);
        Ok(found)
    }

    /// The cut-outs of `image`'s candidates, overlapping ones joined (a tag seen obliquely, a
    /// cube's top face, can be two blobs, neither of them the whole tag), those too small to
    /// hold a tag left out.
    fn windows(&self, image: &GrayImage) -> Result<Vec<Window>> {
        let mut windows: Vec<Window> = Vec::new();
        for blob in find_blobs(image, &self.blobs)? {
            let mut window = self.window_of(&blob, image.width(), image.height());
            while let Some(i) = windows.iter().position(|o| o.overlaps(&window)) {
                window = window.join(&windows.swap_remove(i));
            }
            windows.push(window);
        }
        windows
            .retain(|o| ((o.x1 - o.x0).min(o.y1 - o.y0) * o.scale) as usize >= MIN_IMAGE_SIDE_PX);
        // In the frame's order, so that the reads (and which of two reads stays) never depend
        // on the order the blobs were joined in.
        windows.sort_by_key(|o| (o.y0, o.x0));
        Ok(windows)
    }

    /// `blob`'s cut-out in a frame of `w` x `h` pixels.
    fn window_of(&self, blob: &Blob, w: u32, h: u32) -> Window {
        let [bx0, by0, bx1, by1] = blob.bbox_px;
        let long = (bx1 - bx0).max(by1 - by0);
        let margin = ((long as f64 * self.margin_fraction).ceil() as u32).max(self.min_margin_px);
        Window {
            x0: bx0.saturating_sub(margin),
            y0: by0.saturating_sub(margin),
            x1: (bx1 + margin).min(w),
            y1: (by1 + margin).min(h),
            scale: if long < self.enlarge_below_px {
                self.enlarge_factor.max(1)
            } else {
                1
            },
        }
    }

    /// Adds `read` to `found` unless a read of the same tag is there; of two, the one with the
    /// higher decision margin stays.
    fn keep(&self, found: &mut Vec<Detection>, read: Detection) {
        let near = |d: &Detection| {
            d.id == read.id
                && (d.center_px[0] - read.center_px[0]).hypot(d.center_px[1] - read.center_px[1])
                    < self.same_tag_px
        };
        match found.iter_mut().find(|d| near(d)) {
            Some(d) if d.decision_margin < read.decision_margin => *d = read,
            Some(_) => {}
            None => found.push(read),
        }
    }
}

impl Window {
    fn overlaps(&self, o: &Window) -> bool {
        self.x0 < o.x1 && o.x0 < self.x1 && self.y0 < o.y1 && o.y0 < self.y1
    }

    /// The box around both, enlarged as the more enlarged of the two.
    fn join(&self, o: &Window) -> Window {
        Window {
            x0: self.x0.min(o.x0),
            y0: self.y0.min(o.y0),
            x1: self.x1.max(o.x1),
            y1: self.y1.max(o.y1),
            scale: self.scale.max(o.scale),
        }
    }

    /// `read`, made in this cut-out, in the frame's pixels. The detection core puts pixel
    /// centres at +0.5, where a pixel's edges are whole numbers, so a point of the enlarged
    /// cut-out is the frame's at a scale and a shift (the bilinear enlargement keeps centres
    /// aligned).
    fn to_frame(self, mut read: Detection) -> Detection {
        let s = self.scale as f64;
        let (x0, y0) = (self.x0 as f64, self.y0 as f64);
        let point = |[x, y]: [f64; 2]| [x / s + x0, y / s + y0];
        read.corners_px = read.corners_px.map(point);
        read.center_px = point(read.center_px);
        // Frame pixels from the cut-out's: first scale, then shift (the homography is row-major,
        // glam's matrices column-major).
        let to_frame = DMat3::from_cols(
            DVec3::new(1.0 / s, 0.0, 0.0),
            DVec3::new(0.0, 1.0 / s, 0.0),
            DVec3::new(x0, y0, 1.0),
        );
        let h = DMat3::from_cols_array_2d(&read.homography).transpose();
        read.homography = (to_frame * h).transpose().to_cols_array_2d();
        read
    }
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;
    use swarmcam_core::detect::DetectorConfig;
    use swarmcam_core::tag36h11;

    /// A 320x240 grey frame with tags `(id, x, y, cell_px)` pasted in.
    pub(in crate::detector_bench) fn frame(tags: &[(u32, usize, usize, usize)]) -> GrayImage {
        let w = 320;
        let mut data = vec![190u8; w * 240];
        for &(id, x, y, cell) in tags {
            let tag = tag36h11::image(id, cell).unwrap();
            let side = tag36h11::TOTAL_WIDTH * cell;
            for ty in 0..side {
                data[(y + ty) * w + x..(y + ty) * w + x + side]
                    .copy_from_slice(&tag[ty * side..(ty + 1) * side]);
            }
        }
        GrayImage::new(w as u32, 240, data).unwrap()
    }

    #[test]
    fn reads_in_the_candidates_what_the_whole_frame_reads_at_its_corners() {
        let tags = [(3, 20, 20, 2), (17, 150, 40, 5), (40, 60, 150, 3)];
        let img = frame(&tags);
        let mut detector = Detector::new(&DetectorConfig::default()).unwrap();
        let whole = detector.detect(&img);
        let staged = BlobStage::default().detect(&mut detector, &img).unwrap();
        let ids = |v: &[Detection]| v.iter().map(|d| d.id).collect::<Vec<_>>();
        assert_eq!(ids(&whole), [3, 17, 40]);
        assert_eq!(ids(&staged), ids(&whole));
        for ((id, x, y, cell), (read, whole)) in tags.iter().zip(staged.iter().zip(&whole)) {
            assert_eq!(*id, read.id);
            // The black square's corners: a cell in from the pasted image's edges, on pixel
            // edges (whole numbers in the core's convention).
            let (lo, hi) = ((x + cell) as f64, (x + 9 * cell) as f64);
            let (top, bottom) = ((y + cell) as f64, (y + 9 * cell) as f64);
            for (p, q) in read.corners_px.iter().zip(&whole.corners_px) {
                let truth = [lo, hi]
                    .iter()
                    .flat_map(|cx| [top, bottom].map(|cy| (p[0] - cx).hypot(p[1] - cy)))
                    .fold(f64::INFINITY, f64::min);
                assert!(truth < 0.3, "tag {id}: corner {p:?} is {truth} px off");
                // The tag of 2 px cells is read enlarged, 0.10 px from the whole frame's read
                // (which is 0.19 px from the truth, the enlarged one 0.09): a cut-out put back
                // with the wrong pixel centre would be 0.35 px further.
                let err = (p[0] - q[0]).hypot(p[1] - q[1]);
                assert!(
                    err < 0.15,
                    "tag {id}: {p:?} against {q:?} in the whole frame"
                );
            }
            let h = &read.homography;
            let centre = [h[0][2] / h[2][2], h[1][2] / h[2][2]];
            assert!((centre[0] - read.center_px[0]).abs() < 1e-9, "{centre:?}");
            assert!((centre[1] - read.center_px[1]).abs() < 1e-9, "{centre:?}");
        }
    }

    #[test]
    fn a_frame_without_candidates_reads_nothing() {
        let img = GrayImage::new(320, 240, vec![128; 320 * 240]).unwrap();
        let mut detector = Detector::new(&DetectorConfig::default()).unwrap();
        assert!(BlobStage::default()
            .detect(&mut detector, &img)
            .unwrap()
            .is_empty());
    }
}
