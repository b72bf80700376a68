//! The `detect` stage: every tag36h11 tag in a frame, by the C AprilTag 3 library (the
//! `apriltag` crate). Corners come in the library's order and pixel convention, the same as
//! [`crate::labels::TagLabel::corners_px`], so a detection and its label compare corner by
//! corner.

use std::mem::ManuallyDrop;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::gray::GrayImage;

/// No decimation: at 320 x 240 a tag 1.4 m away has cells of 1.3 px, which halving would lose.
pub const DEFAULT_QUAD_DECIMATE: f32 = 1.0;
/// Gaussian blur for quad detection: AprilTag 3's default, none. (The base code's AprilTags v1
/// used a segment sigma of 0.8; with AprilTag 3 at 320 x 240, 0.8 loses half the small tags.)
pub const DEFAULT_QUAD_SIGMA: f32 = 0.0;
/// Snap edges to strong gradients: AprilTag 3's default.
pub const DEFAULT_REFINE_EDGES: bool = true;
/// Sharpening of the decoded bit samples: AprilTag 3's default (0.25).
pub const DEFAULT_DECODE_SHARPENING: f64 = 0.25;
/// Bit errors corrected: AprilTag 3's default for tag36h11 (2).
pub const DEFAULT_MAX_HAMMING: u32 = 2;
/// Two worker threads, the development machine's cores: the median frame takes 2.6 ms instead
/// of 3.7 ms (BENCHMARKS.md). [`Detector::detect`] sorts its output, so the thread count never
/// changes the result; a caller running frames in parallel may set 1.
pub const DEFAULT_THREADS: u8 = 2;

/// Images smaller than this on either side hold no readable tag (a tag is 10 cells across); the
/// detector returns nothing for them.
pub const MIN_IMAGE_SIDE_PX: usize = 16;

/// The detector's settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DetectorConfig {
    /// Decimation of the image for quad detection (1 = none).
    pub quad_decimate: f32,
    /// Gaussian sigma for quad detection, pixels (0 = none).
    pub quad_sigma: f32,
    /// Refine edges before decoding.
    pub refine_edges: bool,
    /// Sharpening of decoded samples.
    pub decode_sharpening: f64,
    /// Bits corrected at most (0 to 3).
    pub max_hamming: u32,
    /// Worker threads.
    pub threads: u8,
}

impl Default for DetectorConfig {
    fn default() -> Self {
        DetectorConfig {
            quad_decimate: DEFAULT_QUAD_DECIMATE,
            quad_sigma: DEFAULT_QUAD_SIGMA,
            refine_edges: DEFAULT_REFINE_EDGES,
            decode_sharpening: DEFAULT_DECODE_SHARPENING,
            max_hamming: DEFAULT_MAX_HAMMING,
            threads: DEFAULT_THREADS,
        }
    }
}

/// One tag found in a frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Detection {
    /// tag36h11 id.
    pub id: u32,
    /// Bits corrected.
    pub hamming: u32,
    /// Mean contrast of the decoded bits: the library's confidence.
    pub decision_margin: f32,
    /// Centre (the homography's image of the tag's origin).
    pub center_px: [f64; 2],
    /// Corners, the library's order and pixel convention.
    pub corners_px: [[f64; 2]; 4],
    /// Homography from tag coordinates (-1..1 across the black square) to pixels, row-major.
    pub homography: [[f64; 3]; 3],
}

/// Puts detections in the detection core's order: by id, then row, then column of the centre.
pub fn sort_detections(found: &mut [Detection]) {
    found.sort_by(|a, b| {
        a.id.cmp(&b.id)
            .then(a.center_px[1].total_cmp(&b.center_px[1]))
            .then(a.center_px[0].total_cmp(&b.center_px[0]))
    });
}

/// The C AprilTag 3 detector for tag36h11.
pub struct Detector {
    /// Taken apart in `Drop`, which frees what the wrapper leaks.
    inner: ManuallyDrop<apriltag::Detector>,
}

impl Drop for Detector {
    /// Destroys the C detector and then its tag families: the `apriltag` crate hands each
    /// family to the C detector and never frees it, and `apriltag_detector_destroy` frees only
    /// the families' decode tables (216 bytes lost a detector; the fuzz target `detect_image`
    /// found it with LeakSanitizer, and `swarmcam.detect` in Python makes a detector a call).
    fn drop(&mut self) {
        // SAFETY: `inner` is never used again. The raw detector is the one
        // `apriltag::DetectorBuilder::build` made; its `tag_families` is a zarray of
        // `apriltag_family_t *`, each from `tag36h11_create` (the only family `new` adds), read
        // before the detector (which still uses them to free their tables) is destroyed.
        unsafe {
            let det = ManuallyDrop::take(&mut self.inner).into_raw().as_ptr();
            let det = det.cast::<apriltag_sys_03::apriltag_detector_t>();
            let families = (*det).tag_families;
            let mut owned = Vec::new();
            if !families.is_null() && !(*families).data.is_null() {
                let data = (*families)
                    .data
                    .cast::<*mut apriltag_sys_03::apriltag_family_t>();
                for i in 0..usize::try_from((*families).size).unwrap_or(0) {
                    owned.push(*data.add(i));
                }
            }
            apriltag_sys_03::apriltag_detector_destroy(det);
            for family in owned {
                apriltag_sys_03::tag36h11_destroy(family);
            }
        }
    }
}

impl Detector {
    /// A detector with `config`.
    pub fn new(config: &DetectorConfig) -> Result<Self> {
        let bad = |key: &str, v: &dyn std::fmt::Display, hint: &str| {
            Err(Error::invalid("detector", key, v, hint))
        };
        if !(config.quad_decimate >= 1.0 && config.quad_decimate <= 8.0) {
            return bad("quad_decimate", &config.quad_decimate, "use 1 to 8");
        }
        if !(config.quad_sigma >= 0.0 && config.quad_sigma <= 10.0) {
            return bad("quad_sigma", &config.quad_sigma, "use 0 to 10 pixels");
        }
        if config.max_hamming > 3 {
            return bad("max_hamming", &config.max_hamming, "use 0 to 3 bits");
        }
        if !(config.decode_sharpening >= 0.0 && config.decode_sharpening.is_finite()) {
            return bad(
                "decode_sharpening",
                &config.decode_sharpening,
                "use a number >= 0",
            );
        }
        if config.threads == 0 {
            return bad("threads", &config.threads, "use at least 1");
        }
        let mut inner = apriltag::DetectorBuilder::new()
            .add_family_bits(apriltag::Family::tag_36h11(), config.max_hamming as usize)
            .build()
            .map_err(|e| Error::invalid("detector", "family", "tag36h11", e.to_string()))?;
        inner.set_decimation(config.quad_decimate);
        inner.set_sigma(config.quad_sigma);
        inner.set_refine_edges(config.refine_edges);
        inner.set_shapening(config.decode_sharpening);
        inner.set_thread_number(config.threads);
        Ok(Detector {
            inner: ManuallyDrop::new(inner),
        })
    }

    /// Every tag in `image`, ordered by id, then row, then column of the centre (so that the
    /// order never depends on the library's worker threads).
    pub fn detect(&mut self, image: &GrayImage) -> Vec<Detection> {
        let mut found = self.detect_unordered(image);
        sort_detections(&mut found);
        found
    }

    fn detect_unordered(&mut self, image: &GrayImage) -> Vec<Detection> {
        let (w, h) = (image.width() as usize, image.height() as usize);
        // No tag fits in fewer pixels than its 10 cells, and the C library crashes on images
        // of a few pixels.
        if w < MIN_IMAGE_SIDE_PX || h < MIN_IMAGE_SIDE_PX {
            return Vec::new();
        }
        // The library wants 96-byte aligned rows; allocation fails only on exhausted memory.
        let Ok(mut buf) = apriltag::Image::zeros_with_alignment(w, h, 96) else {
            return Vec::new();
        };
        let stride = buf.stride();
        {
            let dst = buf.as_slice_mut();
            for (y, row) in image.data().chunks_exact(w).enumerate() {
                dst[y * stride..y * stride + w].copy_from_slice(row);
            }
        }
        self.inner
            .detect(&buf)
            .into_iter()
            .map(|d| {
                let m = d.homography();
                let v = m.data();
                let mut homography = [[0.0; 3]; 3];
                for (r, row) in homography.iter_mut().enumerate() {
                    for (c, x) in row.iter_mut().enumerate() {
                        *x = v.get(r * 3 + c).copied().unwrap_or(0.0);
                    }
                }
                Detection {
                    id: d.id() as u32,
                    hamming: d.hamming() as u32,
                    decision_margin: d.decision_margin(),
                    center_px: d.center(),
                    corners_px: d.corners(),
                    homography,
                }
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tiny_and_blank_images_give_no_tags() {
        let mut d = Detector::new(&DetectorConfig::default()).unwrap();
        for (w, h) in [(3, 2), (1, 1), (15, 200), (64, 48)] {
            let img = GrayImage::new(w, h, vec![128; (w * h) as usize]).unwrap();
            assert!(d.detect(&img).is_empty());
        }
    }
}
