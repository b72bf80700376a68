//! The pinhole camera the scene is first drawn with, and the look-up tables that take each
//! output pixel (and its sub-pixels) to it through the lens.

use glam::{DMat4, DVec2, DVec4};

use swarmcam_core::CameraModel;

use crate::error::{RenderError, Result};
use crate::shaders::DISTORT_TAPS;

use super::{COARSE_SCALE, FAR_M, NEAR_M, PINHOLE_MARGIN_PX, PINHOLE_SCALE};

/// The pinhole camera the scene is first drawn with: wide enough to cover the lens's whole
/// field once undistorted. Pixel coordinates in the corner convention.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pinhole {
    /// Columns.
    pub width: u32,
    /// Rows.
    pub height: u32,
    /// Focal length, pixels (square pixels).
    pub focal_px: f64,
    /// Principal point (corner convention).
    pub centre_px: DVec2,
}

impl Pinhole {
    /// Pinhole pixel of an undistorted normalised coordinate.
    pub fn pixel(&self, n: DVec2) -> DVec2 {
        n * self.focal_px + self.centre_px
    }

    /// The coarse sub-frames' pinhole: the same view at [`COARSE_SCALE`] of the pixels a side,
    /// its principal point shifted by `jitter` (its own pixels), with room for that shift.
    pub fn coarse(&self, jitter: DVec2) -> Pinhole {
        Pinhole {
            width: (self.width as f64 * COARSE_SCALE).ceil() as u32 + 1,
            height: (self.height as f64 * COARSE_SCALE).ceil() as u32 + 1,
            focal_px: self.focal_px * COARSE_SCALE,
            centre_px: self.centre_px * COARSE_SCALE + jitter,
        }
    }

    /// Clip from camera (OpenCV axes), depth 0 at [`NEAR_M`] and 1 at [`FAR_M`].
    pub(crate) fn clip_from_camera(&self) -> DMat4 {
        let (w, h) = (self.width as f64, self.height as f64);
        let (f, c) = (self.focal_px, self.centre_px);
        let a = FAR_M / (FAR_M - NEAR_M);
        DMat4::from_cols(
            DVec4::new(2.0 * f / w, 0.0, 0.0, 0.0),
            DVec4::new(0.0, -2.0 * f / h, 0.0, 0.0),
            DVec4::new(2.0 * c.x / w - 1.0, 1.0 - 2.0 * c.y / h, a, 1.0),
            DVec4::new(0.0, 0.0, -a * NEAR_M, 0.0),
        )
    }
}

/// Pinhole pixel positions, for one camera, of each output pixel centre and of each of its
/// [`DISTORT_TAPS`] x [`DISTORT_TAPS`] sub-pixels.
pub(crate) struct Luts {
    pub(crate) pinhole: Pinhole,
    pub(crate) centre: Vec<[f32; 2]>,
    /// cos^4 of each pixel centre's off-axis angle (natural vignetting).
    pub(crate) vignette: Vec<f32>,
    pub(crate) subpixel: Vec<[f32; 2]>,
}

pub(crate) fn build_luts(cam: &CameraModel) -> Result<Luts> {
    let (w, h) = (cam.resolution.width, cam.resolution.height);
    let undist = |px: DVec2| {
        cam.undistort(px)
            .map_err(|source| RenderError::Undistortion {
                camera: cam.name.clone(),
                x_px: px.x,
                y_px: px.y,
                source,
            })
    };
    let mut centre = Vec::with_capacity((w * h) as usize);
    for y in 0..h {
        for x in 0..w {
            centre.push(undist(DVec2::new(x as f64 + 0.5, y as f64 + 0.5))?);
        }
    }
    let s = DISTORT_TAPS;
    let mut subpixel = Vec::with_capacity((w * s * h * s) as usize);
    for y in 0..h * s {
        for x in 0..w * s {
            let px = DVec2::new((x as f64 + 0.5) / s as f64, (y as f64 + 0.5) / s as f64);
            subpixel.push(undist(px)?);
        }
    }
    // The image's outer edge bounds the footprint.
    let mut lo = DVec2::INFINITY;
    let mut hi = DVec2::NEG_INFINITY;
    let (wf, hf) = (w as f64, h as f64);
    let steps = 64;
    for i in 0..=steps {
        let t = i as f64 / steps as f64;
        for p in [
            DVec2::new(t * wf, 0.0),
            DVec2::new(t * wf, hf),
            DVec2::new(0.0, t * hf),
            DVec2::new(wf, t * hf),
        ] {
            let n = undist(p)?;
            lo = lo.min(n);
            hi = hi.max(n);
        }
    }
    for n in centre.iter().chain(&subpixel) {
        lo = lo.min(*n);
        hi = hi.max(*n);
    }
    let focal_px = cam.intrinsics.fx_px.max(cam.intrinsics.fy_px) * PINHOLE_SCALE;
    let m = PINHOLE_MARGIN_PX;
    let pinhole = Pinhole {
        width: ((hi.x - lo.x) * focal_px + 2.0 * m).ceil() as u32,
        height: ((hi.y - lo.y) * focal_px + 2.0 * m).ceil() as u32,
        focal_px,
        centre_px: DVec2::new(m - lo.x * focal_px, m - lo.y * focal_px),
    };
    let map = |v: &[DVec2]| -> Vec<[f32; 2]> {
        v.iter()
            .map(|n| pinhole.pixel(*n).as_vec2().to_array())
            .collect()
    };
    let vignette = centre
        .iter()
        .map(|n| {
            let c2 = 1.0 / (1.0 + n.length_squared());
            (c2 * c2) as f32
        })
        .collect();
    Ok(Luts {
        vignette,
        centre: map(&centre),
        subpixel: map(&subpixel),
        pinhole,
    })
}
