//! A grayscale frame: the detector's input, its own type.

use crate::error::{Error, Result};

/// An 8-bit grayscale image, row-major, no padding.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct GrayImage {
    width: u32,
    height: u32,
    data: Vec<u8>,
}

impl GrayImage {
    /// Wraps `data`; its length must be `width * height`.
    pub fn new(width: u32, height: u32, data: Vec<u8>) -> Result<Self> {
        if width == 0 || height == 0 || data.len() != width as usize * height as usize {
            return Err(Error::invalid(
                "gray image",
                "size",
                format!("{width}x{height} with {} bytes", data.len()),
                "width * height bytes, both sides above 0",
            ));
        }
        Ok(GrayImage {
            width,
            height,
            data,
        })
    }

    /// Luma of an 8-bit RGB image (ITU-R BT.601 weights on the sRGB codes, as webcam drivers
    /// and OpenCV's RGB2GRAY compute it).
    pub fn from_rgb(width: u32, height: u32, rgb: &[u8]) -> Result<Self> {
        if rgb.len() != width as usize * height as usize * 3 {
            return Err(Error::invalid(
                "rgb image",
                "size",
                format!("{width}x{height} with {} bytes", rgb.len()),
                "width * height * 3 bytes",
            ));
        }
        let data = rgb
            .chunks_exact(3)
            .map(|p| {
                ((299 * p[0] as u32 + 587 * p[1] as u32 + 114 * p[2] as u32 + 500) / 1000) as u8
            })
            .collect();
        Self::new(width, height, data)
    }

    /// Columns.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Rows.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// The pixels, row-major.
    pub fn data(&self) -> &[u8] {
        &self.data
    }
}
