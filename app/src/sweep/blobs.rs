//! `sweep --blobs`: the cheap tag-candidate detector ([`swarmcam_core::blob`]) on every frame,
//! against the labels and the tags the detection core read.

use serde::Serialize;

use swarmcam_core::blob::Blob;
use swarmcam_core::detect::Detection;
use swarmcam_core::labels::{detection_of, TagLabel};

use super::labelled;

/// What the tag-candidate blob detector found at one value: a labelled tag counts as found
/// when a candidate's box holds its centre; a candidate is false when its box holds no tag's
/// centre (of any tag in view, labelled or not).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BlobPoint {
    /// Labelled tags with a candidate on them.
    pub labelled_found: usize,
    /// Their share of the labelled tags.
    pub fraction_labelled_found: f64,
    /// Tags the detector read with a candidate on them.
    pub read_found: usize,
    /// Their share of the tags read.
    pub fraction_read_found: f64,
    /// Candidates a frame.
    pub candidates_per_frame: f64,
    /// Candidates on no tag, a frame.
    pub false_per_frame: f64,
}

/// The blob detector's running sums.
#[derive(Default)]
pub(super) struct BlobSums {
    labelled_found: usize,
    read: usize,
    read_found: usize,
    candidates: usize,
    false_candidates: usize,
}

impl BlobSums {
    pub(super) fn point(&self, labelled: usize, frames: u32) -> BlobPoint {
        let share = |a: usize, b: usize| if b > 0 { a as f64 / b as f64 } else { 0.0 };
        BlobPoint {
            labelled_found: self.labelled_found,
            fraction_labelled_found: share(self.labelled_found, labelled),
            read_found: self.read_found,
            fraction_read_found: share(self.read_found, self.read),
            candidates_per_frame: self.candidates as f64 / f64::from(frames.max(1)),
            false_per_frame: self.false_candidates as f64 / f64::from(frames.max(1)),
        }
    }
}

/// Tallies one frame's candidates against its labels and the tags read.
pub(super) fn tally_blobs(
    sums: &mut BlobSums,
    blobs: &[Blob],
    labels: &[TagLabel],
    found: &[Detection],
) {
    let on = |p: [f64; 2]| blobs.iter().any(|b| b.contains(p));
    for l in labels.iter().filter(|l| labelled(l)) {
        let hit = on(l.center_px);
        sums.labelled_found += usize::from(hit);
        if detection_of(l, found).is_some() {
            sums.read += 1;
            sums.read_found += usize::from(hit);
        }
    }
    sums.candidates += blobs.len();
    sums.false_candidates += blobs
        .iter()
        .filter(|b| !labels.iter().any(|l| b.contains(l.center_px)))
        .count();
}
