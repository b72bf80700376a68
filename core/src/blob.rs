//! Tag candidates: the cheap detector behind issue 22's blob-triggered slow-down. In the image a
//! tag36h11 tag is a dark square (its black border and the dark cells touching it, one connected
//! blob) inside a light margin (its white border, a cell wide, and the cube's white face). This
//! finds such blobs with one integral image, one pass of thresholding against the local mean and
//! one connected-component labelling: no quads, no decoding. It finds candidates, not tags: a
//! cube's shadow on a light floor or a dark gap between white cubes can pass too, and a tag too
//! blurred to decode still shows as a blob, which is the point (a rover that sees one slows down
//! so that the next frames can read it).

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::gray::GrayImage;

/// What counts as a tag candidate.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BlobConfig {
    /// Side of the square window whose mean each pixel is compared with, pixels (odd). Inside a
    /// tag the window's mean is its cells' mix of black and white, so a tag's black pixels stay
    /// dark however large it is, as long as no solid black patch of it fills the window.
    pub window_px: u32,
    /// A pixel is dark below this fraction of its window's mean.
    pub dark_ratio: f32,
    /// ... and at least this many 8-bit codes below it (so sensor noise on a dark floor is not
    /// dark).
    pub min_step: u8,
    /// The blob's bounding box is at least this many pixels on its shorter side (a tag's black
    /// square at 1 px a cell: 8 px; a foreshortened top face less).
    pub min_side_px: u32,
    /// ... and at most this fraction of the image's shorter side on its longer one.
    pub max_side_fraction: f32,
    /// Longer side over shorter side of the bounding box, at most (a tag seen obliquely is
    /// foreshortened).
    pub max_aspect: f32,
    /// Dark pixels' share of the bounding box, at least (in rendered frames a tag's 0.4 to 0.6,
    /// less where the border is thin against the window; a foreshortened or smeared one less).
    pub min_fill: f32,
    /// The margin (a ring an eighth of the box's shorter side wide, at least a pixel, around the
    /// box) is at least this many times brighter than the blob's dark pixels on average.
    pub min_margin_ratio: f32,
}

impl Default for BlobConfig {
    fn default() -> Self {
        BlobConfig {
            window_px: 31,
            dark_ratio: 0.8,
            min_step: 16,
            min_side_px: 5,
            max_side_fraction: 0.9,
            max_aspect: 4.0,
            min_fill: 0.25,
            min_margin_ratio: 1.6,
        }
    }
}

impl BlobConfig {
    /// Refuses settings out of range, naming the key.
    pub fn check(&self) -> Result<()> {
        let bad = |key: &str, v: &dyn std::fmt::Display, hint: &str| {
            Err(Error::invalid("blob detector", key, v, hint))
        };
        if self.window_px < 3 || self.window_px % 2 == 0 || self.window_px > 255 {
            return bad(
                "window_px",
                &self.window_px,
                "use an odd number from 3 to 255",
            );
        }
        if !(self.dark_ratio > 0.0 && self.dark_ratio < 1.0) {
            return bad(
                "dark_ratio",
                &self.dark_ratio,
                "use more than 0 and less than 1",
            );
        }
        if self.min_side_px == 0 {
            return bad("min_side_px", &self.min_side_px, "use at least 1");
        }
        if !(self.max_side_fraction > 0.0 && self.max_side_fraction <= 1.0) {
            return bad(
                "max_side_fraction",
                &self.max_side_fraction,
                "use more than 0 and at most 1",
            );
        }
        if !(self.max_aspect >= 1.0 && self.max_aspect.is_finite()) {
            return bad("max_aspect", &self.max_aspect, "use a number >= 1");
        }
        if !(self.min_fill >= 0.0 && self.min_fill <= 1.0) {
            return bad("min_fill", &self.min_fill, "use 0 to 1");
        }
        if !(self.min_margin_ratio >= 1.0 && self.min_margin_ratio.is_finite()) {
            return bad(
                "min_margin_ratio",
                &self.min_margin_ratio,
                "use a number >= 1",
            );
        }
        Ok(())
    }
}

/// One tag candidate.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Blob {
    /// Bounding box, pixels: first column and row, and one past the last.
    pub bbox_px: [u32; 4],
    /// Centre of the dark pixels.
    pub center_px: [f64; 2],
    /// Dark pixels.
    pub area_px: u32,
    /// Dark pixels' share of the bounding box.
    pub fill: f32,
    /// The margin's mean over the dark pixels' mean.
    pub margin_ratio: f32,
}

impl Blob {
    /// Whether the point lies in the bounding box.
    pub fn contains(&self, p: [f64; 2]) -> bool {
        let [x0, y0, x1, y1] = self.bbox_px.map(f64::from);
        (x0..=x1).contains(&p[0]) && (y0..=y1).contains(&p[1])
    }
}

/// Sums over rectangles in constant time (64-bit: an image of more than 16.8 million pixels
/// would overflow 32).
struct Integral {
    w: usize,
    sums: Vec<u64>,
}

impl Integral {
    fn new(image: &GrayImage) -> Self {
        let (w, h) = (image.width() as usize, image.height() as usize);
        let mut sums = vec![0u64; (w + 1) * (h + 1)];
        for (y, row) in image.data().chunks_exact(w).enumerate() {
            let mut run = 0u64;
            for (x, &v) in row.iter().enumerate() {
                run += u64::from(v);
                sums[(y + 1) * (w + 1) + x + 1] = sums[y * (w + 1) + x + 1] + run;
            }
        }
        Integral { w, sums }
    }

    /// Sum over columns `x0..x1`, rows `y0..y1`.
    fn sum(&self, x0: usize, y0: usize, x1: usize, y1: usize) -> u64 {
        let s = |x: usize, y: usize| self.sums[y * (self.w + 1) + x];
        s(x1, y1) + s(x0, y0) - s(x1, y0) - s(x0, y1)
    }
}

/// Which pixels are dark against their window's mean (compared as sums, no division: the
/// mask is most of the detector's time).
fn dark_mask(image: &GrayImage, integral: &Integral, config: &BlobConfig) -> Vec<bool> {
    let (w, h) = (image.width() as usize, image.height() as usize);
    let r = config.window_px as usize / 2;
    let stride = w + 1;
    let sums = &integral.sums;
    let (ratio, step) = (config.dark_ratio, u64::from(config.min_step));
    let mut dark = vec![false; w * h];
    for (y, (row, out)) in image
        .data()
        .chunks_exact(w)
        .zip(dark.chunks_exact_mut(w))
        .enumerate()
    {
        let (y0, y1) = (y.saturating_sub(r), (y + r + 1).min(h));
        let (top, bottom) = (
            &sums[y0 * stride..][..stride],
            &sums[y1 * stride..][..stride],
        );
        let rows = (y1 - y0) as u64;
        for (x, (&v, d)) in row.iter().zip(out.iter_mut()).enumerate() {
            let (x0, x1) = (x.saturating_sub(r), (x + r + 1).min(w));
            let sum = bottom[x1] + top[x0] - bottom[x0] - top[x1];
            let n = rows * (x1 - x0) as u64;
            let v = u64::from(v);
            *d = ((v * n) as f32) < ratio * sum as f32 && (v + step) * n < sum;
        }
    }
    dark
}

/// A connected set of dark pixels (8-connected): its box, size and sums.
struct Component {
    bbox: [usize; 4],
    area: u32,
    sum_x: u64,
    sum_y: u64,
    sum_v: u64,
}

/// Floods the component of dark pixels that holds `start`, clearing them from `dark`.
fn flood(
    dark: &mut [bool],
    data: &[u8],
    w: usize,
    start: usize,
    stack: &mut Vec<usize>,
) -> Component {
    let h = dark.len() / w;
    let mut c = Component {
        bbox: [start % w, start / w, start % w + 1, start / w + 1],
        area: 0,
        sum_x: 0,
        sum_y: 0,
        sum_v: 0,
    };
    dark[start] = false;
    stack.push(start);
    while let Some(i) = stack.pop() {
        let (x, y) = (i % w, i / w);
        c.area += 1;
        c.sum_x += x as u64;
        c.sum_y += y as u64;
        c.sum_v += u64::from(data[i]);
        c.bbox = [
            c.bbox[0].min(x),
            c.bbox[1].min(y),
            c.bbox[2].max(x + 1),
            c.bbox[3].max(y + 1),
        ];
        for ny in y.saturating_sub(1)..(y + 2).min(h) {
            for nx in x.saturating_sub(1)..(x + 2).min(w) {
                let j = ny * w + nx;
                if dark[j] {
                    dark[j] = false;
                    stack.push(j);
                }
            }
        }
    }
    c
}

/// The candidate a component makes, if its shape and margin pass.
fn candidate(
    c: &Component,
    integral: &Integral,
    w: usize,
    h: usize,
    config: &BlobConfig,
) -> Option<Blob> {
    let [x0, y0, x1, y1] = c.bbox;
    let (bw, bh) = (x1 - x0, y1 - y0);
    let (short, long) = (bw.min(bh), bw.max(bh));
    if short < config.min_side_px as usize
        || long as f32 > config.max_side_fraction * w.min(h) as f32
        || long as f32 > config.max_aspect * short as f32
    {
        return None;
    }
    let fill = c.area as f32 / (bw * bh) as f32;
    if fill < config.min_fill {
        return None;
    }
    // The margin must lie wholly in the image: a tag cut by the image's edge cannot be read.
    let m = (short / 8).max(1);
    if x0 < m || y0 < m || x1 + m > w || y1 + m > h {
        return None;
    }
    let outer = integral.sum(x0 - m, y0 - m, x1 + m, y1 + m);
    let inner = integral.sum(x0, y0, x1, y1);
    let ring_n = ((bw + 2 * m) * (bh + 2 * m) - bw * bh) as f32;
    let ring_mean = (outer - inner) as f32 / ring_n;
    let dark_mean = c.sum_v as f32 / c.area as f32;
    let margin_ratio = ring_mean / dark_mean.max(1.0);
    if margin_ratio < config.min_margin_ratio {
        return None;
    }
    Some(Blob {
        bbox_px: c.bbox.map(|v| v as u32),
        center_px: [
            c.sum_x as f64 / f64::from(c.area) + 0.5,
            c.sum_y as f64 / f64::from(c.area) + 0.5,
        ],
        area_px: c.area,
        fill,
        margin_ratio,
    })
}

/// Every tag candidate in `image`, in raster order of the first pixel of each.
pub fn find_blobs(image: &GrayImage, config: &BlobConfig) -> Result<Vec<Blob>> {
    config.check()?;
    let (w, h) = (image.width() as usize, image.height() as usize);
    let integral = Integral::new(image);
    let mut dark = dark_mask(image, &integral, config);
    let mut stack = Vec::new();
    let mut found = Vec::new();
    for start in 0..w * h {
        if dark[start] {
            let c = flood(&mut dark, image.data(), w, start, &mut stack);
            found.extend(candidate(&c, &integral, w, h, config));
        }
    }
    // A dark data cell standing alone inside a tag's square is a blob of its own: the tag's.
    let boxes: Vec<[u32; 4]> = found.iter().map(|b| b.bbox_px).collect();
    let inside = |a: &[u32; 4], b: &[u32; 4]| {
        a != b && a[0] >= b[0] && a[1] >= b[1] && a[2] <= b[2] && a[3] <= b[3]
    };
    found.retain(|b| !boxes.iter().any(|o| inside(&b.bbox_px, o)));
    Ok(found)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tag36h11;

    /// A grey image with a tag of `cell_px` pixels a cell pasted at (`x`, `y`).
    fn with_tag(w: u32, h: u32, ground: u8, x: usize, y: usize, cell_px: usize) -> GrayImage {
        let mut data = vec![ground; (w * h) as usize];
        let tag = tag36h11::image(5, cell_px).unwrap();
        let side = tag36h11::TOTAL_WIDTH * cell_px;
        for ty in 0..side {
            for tx in 0..side {
                if x + tx < w as usize && y + ty < h as usize {
                    data[(y + ty) * w as usize + x + tx] = tag[ty * side + tx];
                }
            }
        }
        GrayImage::new(w, h, data).unwrap()
    }

    #[test]
    fn a_tag_is_one_candidate_with_its_black_square_as_box() {
        for cell in [1, 2, 3, 5, 7] {
            let img = with_tag(160, 120, 120, 40, 30, cell);
            let blobs = find_blobs(&img, &BlobConfig::default()).unwrap();
            assert_eq!(blobs.len(), 1, "cell {cell}: {blobs:?}");
            // The black square: cells 1 to 9 of the tag's 10.
            let (x0, y0) = (40 + cell as u32, 30 + cell as u32);
            let side = 8 * cell as u32;
            assert_eq!(
                blobs[0].bbox_px,
                [x0, y0, x0 + side, y0 + side],
                "cell {cell}"
            );
            assert!(
                blobs[0].fill > 0.5 && blobs[0].margin_ratio > 2.0,
                "{:?}",
                blobs[0]
            );
        }
    }

    #[test]
    fn flat_noisy_and_marginless_images_have_no_candidates() {
        let cfg = BlobConfig::default();
        let flat = GrayImage::new(64, 48, vec![90; 64 * 48]).unwrap();
        assert!(find_blobs(&flat, &cfg).unwrap().is_empty());
        // Noise of +-12 codes on a mid grey: no pixel is 16 codes below its mean.
        let noisy: Vec<u8> = (0..64 * 48u32)
            .map(|i| (100 + (i.wrapping_mul(2_654_435_761) >> 27) as i32 - 12) as u8)
            .collect();
        let noisy = GrayImage::new(64, 48, noisy).unwrap();
        assert!(find_blobs(&noisy, &cfg).unwrap().is_empty());
        // A dark square on a floor barely lighter than it: no light margin.
        let mut d = vec![65u8; 64 * 48];
        for y in 10..30 {
            for x in 20..40 {
                d[y * 64 + x] = 45;
            }
        }
        let dim = GrayImage::new(64, 48, d).unwrap();
        assert!(find_blobs(&dim, &cfg).unwrap().is_empty());
        // A tag cut by the image's edge is no candidate.
        let cut = with_tag(64, 48, 120, 48, 10, 2);
        assert!(find_blobs(&cut, &cfg).unwrap().is_empty());
    }

    #[test]
    fn bad_settings_name_their_key() {
        let e = find_blobs(
            &GrayImage::new(8, 8, vec![0; 64]).unwrap(),
            &BlobConfig {
                window_px: 14,
                ..BlobConfig::default()
            },
        )
        .unwrap_err();
        assert!(e.to_string().contains("window_px"), "{e}");
    }
}
