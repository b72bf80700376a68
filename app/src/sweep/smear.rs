//! `sweep --by-smear`: the side tags read by how far the exposure smeared them in units of
//! their cells, against the trial's visibility model.

use serde::Serialize;

use swarmcam_core::detect::Detection;
use swarmcam_core::labels::{detection_of, TagLabel};
use swarmcam_core::scene::{Face, TagObject, CUBE_SIZE_M};
use swarmcam_core::{Pose2, Scene};
use swarmcam_sim_bridge::trial::{smear_bin, SmearCurve, VisibilityModel, SMEAR_BINS_CELLS};

use super::labelled;

/// One `--by-smear` bin.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SmearBin {
    /// Smear from, to (cells; `None`: open).
    pub cells: [Option<f64>; 2],
    /// Side tags labelled in the bin.
    pub labelled: usize,
    /// Of them, read.
    pub read: usize,
    /// Their share.
    pub fraction_read: f64,
    /// The visibility model's mean chance for the bin's tags, from each tag's smear and cell
    /// size in its label (the smear and the image's own blur in quadrature).
    pub model: f64,
    /// The tags' mean smear, cells, from their labels (`blur_px` over a cell's side).
    pub mean_cells: f64,
    /// Their mean smear as the visibility model reckons it (turn x exposure x smear arm).
    pub mean_model_cells: f64,
    /// The side of their cells in the image, pixels, mean, from their labels.
    pub mean_cell_px: f64,
    /// The same as the visibility model reckons it ([`VisibilityModel::cell_px`]).
    pub mean_model_cell_px: f64,
}

/// One bin's sums.
#[derive(Clone, Copy, Default)]
struct SmearSums {
    tags: usize,
    read: usize,
    cells: f64,
    model_cells: f64,
    chance: f64,
    cell_px: f64,
    model_cell_px: f64,
}

/// `--by-smear`'s tallies, a bin each, and the tags.
#[derive(Clone, Default)]
pub(super) struct SmearTally {
    bins: [SmearSums; SMEAR_BINS_CELLS.len()],
    pub(super) tags: Vec<SmearTagRow>,
}

/// One side tag as `--by-smear` counts it: from its label, and as the visibility model sees it
/// (a row of `--smear-tags`; `fit-smear` reads `smear_cells`, `cell_px` and `read`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct SmearTagRow {
    /// The sweep's value of the frame.
    pub value: f64,
    /// How far the exposure smeared it, in its cells (its label's `blur_px` over a cell's side).
    pub smear_cells: f64,
    /// The side of its cells in the image, px, from its label.
    pub cell_px: f64,
    /// The smear as the visibility model reckons it (turn x exposure x smear arm), cells.
    pub model_smear_cells: f64,
    /// The cell size as the visibility model reckons it, px.
    pub model_cell_px: f64,
    /// Whether the detector read it.
    pub read: bool,
}

impl SmearTally {
    fn add(&mut self, t: SmearTagRow) {
        let b = &mut self.bins[smear_bin(t.smear_cells)];
        b.tags += 1;
        b.read += t.read as usize;
        b.cells += t.smear_cells;
        b.model_cells += t.model_smear_cells;
        b.chance += SmearCurve::MODEL.chance(t.smear_cells, t.cell_px);
        b.cell_px += t.cell_px;
        b.model_cell_px += t.model_cell_px;
        self.tags.push(t);
    }

    pub(super) fn rows(&self) -> Vec<SmearBin> {
        let mut rows = Vec::new();
        for (i, b) in self.bins.iter().enumerate() {
            if b.tags == 0 {
                continue;
            }
            let n = b.tags as f64;
            rows.push(SmearBin {
                cells: [
                    Some(SMEAR_BINS_CELLS[i]),
                    SMEAR_BINS_CELLS.get(i + 1).copied(),
                ],
                labelled: b.tags,
                read: b.read,
                fraction_read: b.read as f64 / n,
                model: b.chance / n,
                mean_cells: b.cells / n,
                mean_model_cells: b.model_cells / n,
                mean_cell_px: b.cell_px / n,
                mean_model_cell_px: b.model_cell_px / n,
            });
        }
        rows
    }
}

/// The tag's image area, px^2 (its corners' polygon).
fn quad_area(c: &[[f64; 2]; 4]) -> f64 {
    (0..4)
        .map(|i| {
            let (a, b) = (c[i], c[(i + 1) % 4]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum::<f64>()
        .abs()
        / 2.0
}

/// How far the exposure smears a tag in units of its cells: its centre's motion over the side
/// of a cell (an eighth of the black square's, from its image area).
fn smear_cells(l: &TagLabel) -> f64 {
    l.blur_px / cell_px(l).max(1e-9)
}

/// The side of a tag's cell in the image, pixels: an eighth of its black square's, from its area.
fn cell_px(l: &TagLabel) -> f64 {
    quad_area(&l.corners_px).sqrt() / 8.0
}

/// What a frame showed and what the detector read in it, at the sweep's `value`.
pub(super) struct FrameSeen<'a> {
    pub(super) value: f64,
    pub(super) scene: &'a Scene,
    pub(super) pose: &'a Pose2,
    pub(super) labels: &'a [TagLabel],
    pub(super) found: &'a [Detection],
}

/// Tallies a frame's side tags by smear: per cube, as the visibility model counts, the side
/// tag most squarely turned to the lens (the largest image).
pub(super) fn tally_smear(
    smear: &mut SmearTally,
    seen: &FrameSeen<'_>,
    model: &VisibilityModel,
    turn_radps: f64,
) {
    let (scene, pose) = (seen.scene, seen.pose);
    let faces = scene.tag_faces();
    let sides: Vec<&TagLabel> = seen
        .labels
        .iter()
        .filter(|l| labelled(l) && l.face != Face::PlusZ)
        .collect();
    for l in &sides {
        let frontal = sides
            .iter()
            .filter(|o| o.object == l.object)
            .all(|o| quad_area(&o.corners_px) <= quad_area(&l.corners_px));
        let face = faces
            .iter()
            .find(|f| f.object == l.object && f.face == l.face);
        if let (true, Some(f), TagObject::Cube { index }) = (frontal, face, l.object) {
            let cube = scene.cubes[index].position_m.extend(CUBE_SIZE_M / 2.0);
            let normal = (f.center - cube).normalize();
            let arm = model.smear_arm_m(pose, f.center, normal);
            smear.add(SmearTagRow {
                value: seen.value,
                smear_cells: smear_cells(l),
                cell_px: cell_px(l),
                model_smear_cells: model.blur_cells(turn_radps, arm),
                model_cell_px: model.cell_px(pose, f.center, normal),
                read: detection_of(l, seen.found).is_some(),
            });
        }
    }
}
