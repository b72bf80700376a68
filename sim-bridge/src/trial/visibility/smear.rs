//! The visibility model's smear curve (the chance a side tag reads as its blur grows) and its
//! maximum-likelihood fit to tags a camera read (`swarmcam sweep --by-smear --smear-tags`, then
//! `swarmcam fit-smear`): how the model is refitted to another camera.

use serde::{Deserialize, Serialize};

use super::{BLUR_CELLS_READ, BLUR_CELLS_UNREAD, IMAGE_BLUR_PX, READ_CHANCE_STILL};

/// Edges of the smear bins (`sweep --by-smear`, `fit-smear`), cells; the last bin is open.
pub const SMEAR_BINS_CELLS: [f64; 11] = [0.0, 0.5, 0.85, 1.0, 1.1, 1.2, 1.3, 1.4, 1.5, 1.7, 2.0];

/// The bin of [`SMEAR_BINS_CELLS`] a smear of `cells` falls in.
pub fn smear_bin(cells: f64) -> usize {
    SMEAR_BINS_CELLS
        .iter()
        .rposition(|&e| cells >= e)
        .unwrap_or(0)
}

/// The smear curve: a tag blurred (its smear and the image's own blur in quadrature) up to
/// `read_cells` of its cells reads with the `still` chance, from `unread_cells` not at all,
/// linearly between.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SmearCurve {
    /// The chance with no blur to speak of.
    pub still: f64,
    /// Combined blur, cells, up to which the still chance holds.
    pub read_cells: f64,
    /// Combined blur, cells, from which nothing reads.
    pub unread_cells: f64,
    /// The image's own blur, px, added in quadrature to the smear.
    pub image_blur_px: f64,
}

/// One side tag a camera was shown: its smear and cell size (from its label) and whether the
/// detector read it. `sweep --by-smear --smear-tags` writes these with the model's own
/// reckoning beside them.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SmearTag {
    /// How far the exposure smeared it, in its cells.
    pub smear_cells: f64,
    /// The side of its cells in the image, px.
    pub cell_px: f64,
    /// Whether the detector read it.
    pub read: bool,
}

/// Chances are kept this far from 0 and 1 in the likelihood (a read where the curve says none
/// costs ln 1e-4, not infinity).
const CHANCE_FLOOR: f64 = 1e-4;

impl SmearCurve {
    /// The visibility model's curve ([`READ_CHANCE_STILL`], [`BLUR_CELLS_READ`],
    /// [`BLUR_CELLS_UNREAD`], [`IMAGE_BLUR_PX`]).
    pub const MODEL: SmearCurve = SmearCurve {
        still: READ_CHANCE_STILL,
        read_cells: BLUR_CELLS_READ,
        unread_cells: BLUR_CELLS_UNREAD,
        image_blur_px: IMAGE_BLUR_PX,
    };

    /// A tag's blur in its cells: a smear of `smear_cells` and the image's own blur, in
    /// quadrature, for cells of `cell_px` pixels.
    pub fn combined_cells(&self, smear_cells: f64, cell_px: f64) -> f64 {
        smear_cells.hypot(self.image_blur_px / cell_px.max(1e-6))
    }

    /// The chance a side tag blurred `blur_cells` (combined) reads.
    pub fn chance_at(&self, blur_cells: f64) -> f64 {
        let f = (self.unread_cells - blur_cells) / (self.unread_cells - self.read_cells);
        self.still * f.clamp(0.0, 1.0)
    }

    /// The chance a side tag smeared `smear_cells` with cells of `cell_px` reads.
    pub fn chance(&self, smear_cells: f64, cell_px: f64) -> f64 {
        self.chance_at(self.combined_cells(smear_cells, cell_px))
    }

    /// The log-likelihood of what the camera read of `tags` under this curve.
    pub fn log_likelihood(&self, tags: &[SmearTag]) -> f64 {
        let unscaled = SmearCurve {
            still: 1.0,
            ..*self
        };
        let shapes: Vec<(f64, bool)> = tags
            .iter()
            .map(|t| (unscaled.chance(t.smear_cells, t.cell_px), t.read))
            .collect();
        log_likelihood_scaled(&shapes, self.still)
    }

    /// The curve of greatest likelihood for `tags`: a grid over the three blur constants,
    /// coarse then fine, the still chance maximised for each. `None` where the tags cannot
    /// tell (fewer than 20, or all read, or none).
    pub fn fit(tags: &[SmearTag]) -> Option<SmearCurve> {
        let reads = tags.iter().filter(|t| t.read).count();
        if tags.len() < 20 || reads == 0 || reads == tags.len() {
            return None;
        }
        let coarse = Grid {
            read: (0.5, 2.5, 0.1),
            width: (0.05, 1.25, 0.1),
            blur: (0.0, 3.0, 0.3),
        };
        let (best, _) = coarse.search(tags);
        let fine = Grid {
            read: around(best.read_cells, 0.1, 0.025),
            width: around(best.unread_cells - best.read_cells, 0.1, 0.025),
            blur: around(best.image_blur_px, 0.3, 0.05),
        };
        Some(fine.search(tags).0)
    }
}

/// A grid's axis: from, to, step.
type Axis = (f64, f64, f64);

/// `centre` +- `half`, by `step`, kept non-negative.
fn around(centre: f64, half: f64, step: f64) -> Axis {
    ((centre - half).max(0.0), centre + half, step)
}

/// The values along an axis.
fn values((from, to, step): Axis) -> impl Iterator<Item = f64> {
    let n = ((to - from) / step + 1e-9).floor() as usize;
    (0..=n).map(move |k| from + step * k as f64)
}

/// A grid over the read limit, the width of the fall (unread minus read, kept positive) and
/// the image's blur.
struct Grid {
    read: Axis,
    width: Axis,
    blur: Axis,
}

impl Grid {
    /// The grid's curve of greatest likelihood for `tags`, and its log-likelihood.
    fn search(&self, tags: &[SmearTag]) -> (SmearCurve, f64) {
        let mut best = (SmearCurve::MODEL, f64::NEG_INFINITY);
        for blur in values(self.blur) {
            // The combined blur depends on the image's blur only: once per value.
            let blurred: Vec<(f64, bool)> = tags
                .iter()
                .map(|t| (t.smear_cells.hypot(blur / t.cell_px.max(1e-6)), t.read))
                .collect();
            for read in values(self.read) {
                for width in values(self.width).filter(|w| *w > 1e-3) {
                    let shapes: Vec<(f64, bool)> = blurred
                        .iter()
                        .map(|&(b, r)| (((read + width - b) / width).clamp(0.0, 1.0), r))
                        .collect();
                    let (still, ll) = best_still(&shapes);
                    if ll > best.1 {
                        best = (
                            SmearCurve {
                                still,
                                read_cells: read,
                                unread_cells: read + width,
                                image_blur_px: blur,
                            },
                            ll,
                        );
                    }
                }
            }
        }
        best
    }
}

/// The log-likelihood of reads `(shape, read)` with chances `still x shape`.
fn log_likelihood_scaled(shapes: &[(f64, bool)], still: f64) -> f64 {
    shapes
        .iter()
        .map(|&(shape, read)| {
            let p = (still * shape).clamp(CHANCE_FLOOR, 1.0 - CHANCE_FLOOR);
            if read {
                p.ln()
            } else {
                (1.0 - p).ln()
            }
        })
        .sum()
}

/// The still chance (0.5 to 1) of greatest likelihood for reads with chances `still x shape`,
/// and that likelihood: the likelihood is concave in it, so Newton's steps from 0.95 (the
/// reads the curve gives no chance count for nothing, as their floored chance does not move).
fn best_still(shapes: &[(f64, bool)]) -> (f64, f64) {
    let reads = shapes
        .iter()
        .filter(|(shape, read)| *read && *shape > 0.0)
        .count() as f64;
    let mut s: f64 = 0.95;
    for _ in 0..8 {
        let (mut g, mut h) = (reads / s, -reads / (s * s));
        for &(shape, read) in shapes {
            if !read {
                let q = shape / (1.0 - s * shape);
                g -= q;
                h -= q * q;
            }
        }
        if h >= 0.0 {
            break;
        }
        s = (s - g / h).clamp(0.5, 1.0 - CHANCE_FLOOR);
    }
    (s, log_likelihood_scaled(shapes, s))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Tags drawn from a known curve: smears and cell sizes spread as the sweeps' are.
    fn drawn(curve: &SmearCurve, n: usize, seed: u64) -> Vec<SmearTag> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..n)
            .map(|_| {
                let smear_cells = rng.random_range(0.0..2.5);
                let cell_px = rng.random_range(1.2..6.0);
                let p = curve.chance(smear_cells, cell_px);
                SmearTag {
                    smear_cells,
                    cell_px,
                    read: rng.random::<f64>() < p,
                }
            })
            .collect()
    }

    /// The fit recovers the curve the tags were drawn from, and is at least as likely as it.
    #[test]
    fn the_fit_recovers_a_known_curve() {
        let truth = SmearCurve {
            still: 0.9,
            read_cells: 1.2,
            unread_cells: 1.6,
            image_blur_px: 1.8,
        };
        let tags = drawn(&truth, 6000, 7);
        let fit = SmearCurve::fit(&tags).unwrap();
        assert!((fit.still - truth.still).abs() < 0.02, "{fit:?}");
        assert!((fit.read_cells - truth.read_cells).abs() < 0.06, "{fit:?}");
        assert!(
            (fit.unread_cells - truth.unread_cells).abs() < 0.06,
            "{fit:?}"
        );
        assert!(
            (fit.image_blur_px - truth.image_blur_px).abs() < 0.2,
            "{fit:?}"
        );
        assert!(fit.log_likelihood(&tags) >= truth.log_likelihood(&tags));
        // The model's own curve, drawn from, comes back too.
        let m = SmearCurve::fit(&drawn(&SmearCurve::MODEL, 6000, 8)).unwrap();
        assert!((m.read_cells - BLUR_CELLS_READ).abs() < 0.06, "{m:?}");
        assert!((m.unread_cells - BLUR_CELLS_UNREAD).abs() < 0.06, "{m:?}");
    }

    /// Tags that cannot tell a curve get none.
    #[test]
    fn too_few_or_uniform_tags_fit_nothing() {
        let tags = drawn(&SmearCurve::MODEL, 400, 9);
        assert!(SmearCurve::fit(&tags[..10]).is_none());
        let all: Vec<SmearTag> = tags.iter().map(|t| SmearTag { read: true, ..*t }).collect();
        assert!(SmearCurve::fit(&all).is_none());
        let none: Vec<SmearTag> = tags
            .iter()
            .map(|t| SmearTag { read: false, ..*t })
            .collect();
        assert!(SmearCurve::fit(&none).is_none());
    }
}
