//! The tag36h11 AprilTag family: its code table and bit layout, and the tag image drawn from them.
//!
//! A tag is a `TOTAL_WIDTH` x `TOTAL_WIDTH` grid of cells: a one-cell white border, a one-cell
//! black border (the `WIDTH_AT_BORDER`-cell black square the detector finds), and 6 x 6 data
//! cells. The image is the one the C library's `apriltag_to_image` draws, cell for cell.

#[path = "tag36h11_codes.rs"]
mod codes;

use crate::error::{Error, Result};

/// Number of codes in the family (AprilTag 3, `tag36h11.c`: `ncodes`).
pub const NCODES: u32 = 587;
/// Data bits per code (`nbits`).
pub const NBITS: usize = 36;
/// Cells across the black square (`width_at_border`).
pub const WIDTH_AT_BORDER: usize = 8;
/// Cells across the whole tag image, white border included (`total_width`).
pub const TOTAL_WIDTH: usize = 10;
/// Minimum Hamming distance between codes (`h`).
pub const MIN_HAMMING: u32 = 11;

/// Column of data bit `i` inside the black square (`bit_x` of `tag36h11.c`), MSB first.
const BIT_X: [u8; NBITS] = [
    1, 2, 3, 4, 5, 2, 3, 4, 3, 6, 6, 6, 6, 6, 5, 5, 5, 4, 6, 5, 4, 3, 2, 5, 4, 3, 4, 1, 1, 1, 1, 1,
    2, 2, 2, 3,
];
/// Row of data bit `i` inside the black square (`bit_y` of `tag36h11.c`), MSB first.
const BIT_Y: [u8; NBITS] = [
    1, 1, 1, 1, 1, 2, 2, 2, 3, 1, 2, 3, 4, 5, 2, 3, 4, 3, 6, 6, 6, 6, 6, 5, 5, 5, 4, 6, 5, 4, 3, 2,
    5, 4, 3, 4,
];

/// The 36-bit code of tag `id`.
pub fn code(id: u32) -> Result<u64> {
    codes::CODES
        .get(id as usize)
        .copied()
        .ok_or(Error::TagId(id))
}

/// The tag image of `id`: `TOTAL_WIDTH * TOTAL_WIDTH` cells, row-major from the top-left,
/// 255 for white and 0 for black, exactly as `apriltag_to_image` draws it.
pub fn cells(id: u32) -> Result<[u8; TOTAL_WIDTH * TOTAL_WIDTH]> {
    let code = code(id)?;
    let mut im = [0u8; TOTAL_WIDTH * TOTAL_WIDTH];
    // White outer ring.
    for i in 0..TOTAL_WIDTH {
        for j in 0..TOTAL_WIDTH {
            if i == 0 || j == 0 || i == TOTAL_WIDTH - 1 || j == TOTAL_WIDTH - 1 {
                im[i * TOTAL_WIDTH + j] = 255;
            }
        }
    }
    let border_start = (TOTAL_WIDTH - WIDTH_AT_BORDER) / 2;
    for i in 0..NBITS {
        if code & (1u64 << (NBITS - 1 - i)) != 0 {
            let x = BIT_X[i] as usize + border_start;
            let y = BIT_Y[i] as usize + border_start;
            im[y * TOTAL_WIDTH + x] = 255;
        }
    }
    Ok(im)
}

/// The tag image of `id` scaled up to `cell_px` texels a cell (nearest neighbour), row-major.
pub fn image(id: u32, cell_px: usize) -> Result<Vec<u8>> {
    let cells = cells(id)?;
    let side = TOTAL_WIDTH * cell_px;
    let mut out = vec![0u8; side * side];
    for y in 0..side {
        for x in 0..side {
            out[y * side + x] = cells[(y / cell_px) * TOTAL_WIDTH + x / cell_px];
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_are_distinct_and_far_apart() {
        // The family's defining property: any two codes differ in at least MIN_HAMMING bits,
        // under every rotation. Checked here for unrotated pairs of the first 100 ids.
        for a in 0..100 {
            for b in (a + 1)..100 {
                let d = (code(a).unwrap() ^ code(b).unwrap()).count_ones();
                assert!(d >= MIN_HAMMING, "ids {a} and {b} differ in {d} bits");
            }
        }
    }

    #[test]
    fn out_of_range_id_is_an_error() {
        assert!(matches!(code(NCODES), Err(Error::TagId(587))));
    }
}
