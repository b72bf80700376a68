//! The webcam's colour: a Bayer colour filter array (RGGB) whose filters overlap (spectral
//! crosstalk), and the cheap ISP behind it: bilinear demosaicing, a grey-world auto white
//! balance and a colour matrix, then the sRGB curve. The renderer runs this on the GPU
//! (`sensor.wgsl`); the functions here are its CPU reference, which the tests compare it with.
//!
//! The sensor has two photosites a side for each output pixel: the Swarmie's webcam is a VGA
//! part whose ISP scales its image to the 320 x 240 the rover asks for, so each output pixel
//! is the mean of four demosaiced photosites (an RGGB quad). Each photosite counts the light
//! its filter passes, so it has one channel of shot and read noise; demosaicing spreads that
//! noise over its neighbours' other channels and the colour matrix (the crosstalk's inverse)
//! amplifies it: the webcam's colour noise.

use glam::DMat3;
use serde::{Deserialize, Serialize};

/// The filters' overlap, rows the R, G and B photosites and columns the share of linear sRGB
/// R, G and B light each passes (each row sums to 1: white gives all three the same signal
/// before [`WEBCAM_WHITE_RESPONSE`]). Small-pixel CMOS sensors of the class mix about a fifth
/// of each channel into its neighbours (broad dye filters, and light and charge crossing into
/// the next photosite), which is why their colour matrices have diagonals of about 1.3-1.7.
pub const WEBCAM_CROSSTALK: [[f64; 3]; 3] =
    [[0.78, 0.18, 0.04], [0.10, 0.80, 0.10], [0.04, 0.20, 0.76]];
/// The R, G and B photosites' response to a D65 white, relative to green: silicon is less
/// sensitive in the blue and the red filter passes a narrower band, so a raw daylight white
/// is greenish (white-balance gains of about 1.8 for red and 1.4 for blue, typical of CMOS
/// sensors in daylight).
pub const WEBCAM_WHITE_RESPONSE: [f64; 3] = [0.55, 1.0, 0.70];
/// The auto white balance's gains, relative to green: a webcam ISP clamps them (here 1/4-4x)
/// so that a frame of one colour is not turned grey entirely.
pub const WEBCAM_AWB_GAIN_RANGE: [f64; 2] = [0.25, 4.0];
/// The white balance leaves out every RGGB quad with a photosite at or above 95 % of full
/// scale: a clipped pixel no longer tells the light's colour (ISPs exclude them from their
/// statistics; without it a sunlit frame, clipped in green first, turns green where it is not
/// clipped).
pub const WEBCAM_AWB_SATURATION: f64 = 0.95;

/// A colour filter array and the ISP that turns its mosaic into RGB.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ColourFilter {
    /// Each photosite's signal per unit of linear sRGB light (rows R, G, B photosites; columns
    /// the light's R, G, B), the green photosite's response to white 1.
    pub response: [[f64; 3]; 3],
    /// The ISP's colour matrix: white-balanced camera RGB to linear sRGB (rows).
    pub colour_matrix: [[f64; 3]; 3],
    /// The auto white balance's range of gains, relative to green.
    pub awb_gain_range: [f64; 2],
    /// The fraction of full scale from which a quad is left out of the white balance.
    pub awb_saturation: f64,
}

/// Rows of the inverse of a matrix given by rows.
fn inverse_rows(rows: [[f64; 3]; 3]) -> [[f64; 3]; 3] {
    // Rows read as columns are the transpose; the inverse of the transpose, read back as
    // columns, is the inverse's rows.
    DMat3::from_cols_array_2d(&rows)
        .inverse()
        .to_cols_array_2d()
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Which channel the photosite at (x, y) sees: 0 red, 1 green, 2 blue (RGGB: red at the
/// top-left, blue at odd row and column).
pub fn bayer_channel(x: usize, y: usize) -> usize {
    (x & 1) + (y & 1)
}

impl ColourFilter {
    /// The Swarmie webcam's: [`WEBCAM_CROSSTALK`] and [`WEBCAM_WHITE_RESPONSE`]; its ISP's
    /// colour matrix undoes the crosstalk (the white-balance gains undo the white response).
    pub fn webcam() -> Self {
        let response =
            std::array::from_fn(|r| WEBCAM_CROSSTALK[r].map(|c| c * WEBCAM_WHITE_RESPONSE[r]));
        ColourFilter {
            response,
            colour_matrix: inverse_rows(WEBCAM_CROSSTALK),
            awb_gain_range: WEBCAM_AWB_GAIN_RANGE,
            awb_saturation: WEBCAM_AWB_SATURATION,
        }
    }

    /// The signal of the photosite at (x, y) under linear sRGB light `rgb`.
    pub fn photosite(&self, rgb: [f64; 3], x: usize, y: usize) -> f64 {
        dot(self.response[bayer_channel(x, y)], rgb)
    }

    /// Grey-world white balance of a mosaic (`raw`, row-major, `width` columns, the ADC's
    /// fraction of full scale): the gains that make the mean red and blue signals of its
    /// unclipped RGGB quads equal their mean green, within the ISP's range; with no such quad,
    /// the gains for white.
    pub fn grey_world_gains(&self, raw: &[f32], width: usize) -> [f64; 3] {
        let height = raw.len() / width.max(1);
        let mut sum = [0.0f64; 3];
        let mut quads = 0usize;
        for y in (0..height.saturating_sub(1)).step_by(2) {
            for x in (0..width.saturating_sub(1)).step_by(2) {
                let at = |dx: usize, dy: usize| f64::from(raw[(y + dy) * width + x + dx]);
                let q = [at(0, 0), at(1, 0), at(0, 1), at(1, 1)];
                if q.iter().all(|v| *v < self.awb_saturation) {
                    sum[0] += q[0];
                    sum[1] += 0.5 * (q[1] + q[2]);
                    sum[2] += q[3];
                    quads += 1;
                }
            }
        }
        let mean = if quads > 0 && sum.iter().all(|s| *s > 0.0) {
            sum.map(|s| s / quads as f64)
        } else {
            self.response.map(|row| row.iter().sum())
        };
        let [lo, hi] = self.awb_gain_range;
        [
            (mean[1] / mean[0]).clamp(lo, hi),
            1.0,
            (mean[1] / mean[2]).clamp(lo, hi),
        ]
    }

    /// The ISP's whole work on a mosaic (`width` x `height` photosites, both even, the ADC's
    /// fraction of full scale), as the renderer's sensor pass does it: grey-world gains,
    /// bilinear demosaicing, the mean of each 2 x 2 photosites (the ISP scaling the sensor to
    /// half its size a side, as a VGA webcam gives 320 x 240), [`ColourFilter::finish`], the
    /// sRGB curve and 8-bit codes: (`width` / 2) x (`height` / 2) pixels, row-major RGB.
    pub fn develop(&self, raw: &[f32], width: usize, height: usize) -> Vec<[u8; 3]> {
        let gains = self.grey_world_gains(raw, width);
        let full = demosaic_bilinear(raw, width, height);
        let (w, h) = (width / 2, height / 2);
        let mut out = Vec::with_capacity(w * h);
        for y in 0..h {
            for x in 0..w {
                let mut camera = [0.0f32; 3];
                for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                    let v = full[(2 * y + dy) * width + 2 * x + dx];
                    for c in 0..3 {
                        camera[c] += 0.25 * v[c];
                    }
                }
                let rgb = self.finish(camera, gains);
                out.push(rgb.map(|c| (crate::colour::srgb_encode(c) * 255.0).round() as u8));
            }
        }
        out
    }

    /// White-balanced (each channel clipped at full scale, where green clips, so that a pixel
    /// clipped in every channel stays white), colour-corrected linear sRGB of demosaiced
    /// camera RGB.
    pub fn finish(&self, camera: [f32; 3], gains: [f64; 3]) -> [f64; 3] {
        let balanced: [f64; 3] =
            std::array::from_fn(|c| (f64::from(camera[c]) * gains[c]).min(1.0));
        self.colour_matrix.map(|row| dot(row, balanced))
    }
}

/// Bilinear demosaicing of an RGGB mosaic (row-major, `width` x `height`, at least 2 x 2):
/// each photosite keeps its own channel and takes each other one as the mean of its nearest
/// photosites of that channel (the two or four beside it, or the four at its corners). The
/// mosaic is mirrored at its edges (which keeps the pattern).
pub fn demosaic_bilinear(raw: &[f32], width: usize, height: usize) -> Vec<[f32; 3]> {
    let mirror = |v: isize, n: usize| -> usize {
        let n = n as isize;
        let m = if v < 0 {
            -v
        } else if v >= n {
            2 * n - 2 - v
        } else {
            v
        };
        m as usize
    };
    let at = |x: isize, y: isize| raw[mirror(y, height) * width + mirror(x, width)];
    let mut out = Vec::with_capacity(width * height);
    for y in 0..height as isize {
        for x in 0..width as isize {
            let own = at(x, y);
            let cross = 0.25 * (at(x - 1, y) + at(x + 1, y) + at(x, y - 1) + at(x, y + 1));
            let diagonal =
                0.25 * (at(x - 1, y - 1) + at(x + 1, y - 1) + at(x - 1, y + 1) + at(x + 1, y + 1));
            let across = 0.5 * (at(x - 1, y) + at(x + 1, y));
            let down = 0.5 * (at(x, y - 1) + at(x, y + 1));
            out.push(match (x & 1, y & 1) {
                (0, 0) => [own, cross, diagonal],
                (1, 1) => [diagonal, cross, own],
                // Green on a red row: red beside it, blue above and below.
                (1, 0) => [across, own, down],
                // Green on a blue row.
                _ => [down, own, across],
            });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn issue_21_the_colour_matrix_undoes_the_crosstalk_and_keeps_white() {
        let f = ColourFilter::webcam();
        for row in f.colour_matrix {
            assert!((row.iter().sum::<f64>() - 1.0).abs() < 1e-12, "{row:?}");
        }
        for r in 0..3 {
            assert!(f.colour_matrix[r][r] > 1.2 && f.colour_matrix[r][r] < 1.8);
        }
        // A colour through the filters, balanced for white, and corrected comes back.
        let rgb = [0.6, 0.3, 0.1];
        let camera: [f32; 3] = std::array::from_fn(|c| dot(f.response[c], rgb) as f32);
        let gains = WEBCAM_WHITE_RESPONSE.map(|w| 1.0 / w);
        let back = f.finish(camera, gains);
        for c in 0..3 {
            assert!((back[c] - rgb[c]).abs() < 1e-6, "{back:?}");
        }
    }

    #[test]
    fn issue_21_bilinear_demosaic_is_exact_on_linear_ramps() {
        // A plane in each channel is reconstructed exactly away from the edges (bilinear
        // interpolation is exact on linear functions), whatever its colour.
        let (w, h) = (12, 10);
        let plane = |c: usize, x: usize, y: usize| {
            [0.1, 0.3, 0.2][c]
                + [0.01, -0.02, 0.03][c] * x as f32
                + [0.02, 0.01, -0.01][c] * y as f32
        };
        let raw: Vec<f32> = (0..w * h)
            .map(|i| plane(bayer_channel(i % w, i / w), i % w, i / w))
            .collect();
        let rgb = demosaic_bilinear(&raw, w, h);
        for y in 1..h - 1 {
            for x in 1..w - 1 {
                for (c, v) in rgb[y * w + x].iter().enumerate() {
                    let d = v - plane(c, x, y);
                    assert!(d.abs() < 1e-5, "({x}, {y}) channel {c}: {d}");
                }
            }
        }
    }

    #[test]
    fn issue_21_grey_world_balances_a_tinted_grey_frame_within_its_range() {
        let f = ColourFilter::webcam();
        let (w, h) = (8, 6);
        // A grey world under 3,000 K light: raw means unequal, balanced equal.
        let light = crate::colour::light_rgb(3000.0);
        let raw: Vec<f32> = (0..w * h)
            .map(|i| f.photosite(light.map(|c| 0.3 * c), i % w, i / w) as f32)
            .collect();
        let gains = f.grey_world_gains(&raw, w);
        let rgb = demosaic_bilinear(&raw, w, h);
        let out = f.finish(rgb[w + 1], gains);
        assert!(
            (out[0] - out[1]).abs() < 1e-6 && (out[2] - out[1]).abs() < 1e-6,
            "{out:?}"
        );
        // A frame of pure red cannot be balanced: the gains stop at the range.
        let red: Vec<f32> = (0..w * h)
            .map(|i| f.photosite([1.0, 0.0, 0.0], i % w, i / w) as f32)
            .collect();
        let g = f.grey_world_gains(&red, w);
        assert_eq!(g[0], WEBCAM_AWB_GAIN_RANGE[0]);
        // Clipped quads are left out: a frame clipped but for one grey quad balances on it, and
        // one clipped everywhere gets the gains for white and stays white.
        let mut clipped = vec![1.0f32; w * h];
        for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
            clipped[(2 + dy) * w + 4 + dx] = raw[(2 + dy) * w + 4 + dx];
        }
        assert_eq!(f.grey_world_gains(&clipped, w), gains);
        let white = f.grey_world_gains(&vec![1.0; w * h], w);
        let out = f.finish([1.0; 3], white);
        assert!(out.iter().all(|c| (c - 1.0).abs() < 1e-9), "{out:?}");
    }
}
