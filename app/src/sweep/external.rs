//! Another detector beside the detection core as a sweep goes ([`crate::detector`]): its
//! running sums and its point, matched to the labels as `swarmcam score` matches.

use std::path::PathBuf;

use serde::Serialize;

use swarmcam_core::labels::TagLabel;
use swarmcam_core::score::{match_frame, DetectionOutcome, ScoredDetection};

/// What another detector read at one value.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ExternalPoint {
    /// The detector's name.
    pub name: String,
    /// Labelled tags it found (the sweep's rule: same id, centre within 3 px plus half the
    /// blur).
    pub detected: usize,
    /// Their share of the labelled tags.
    pub fraction_read: f64,
    /// Its detections on no tag in view, a frame.
    pub false_per_frame: f64,
    /// Its corner error on the labelled tags found, root mean square, pixels.
    pub corner_rmse_px: Option<f64>,
}

/// Its running sums at one value.
#[derive(Default)]
pub(super) struct ExternalSums {
    found: usize,
    false_detections: usize,
    corner_sq_px2: f64,
    corners: usize,
}

impl ExternalSums {
    /// Adds one frame: its labels and the detector's detections.
    pub(super) fn add(&mut self, labels: &[TagLabel], found: &[ScoredDetection]) {
        let m = match_frame(labels, found);
        for (l, d) in labels.iter().zip(&m.label_match) {
            let (true, Some(k)) = (l.is_labelled(), d) else {
                continue;
            };
            self.found += 1;
            for (c, t) in found[*k].corners_px.iter().zip(&l.corners_px) {
                self.corner_sq_px2 += (c[0] - t[0]).powi(2) + (c[1] - t[1]).powi(2);
                self.corners += 1;
            }
        }
        self.false_detections += m
            .outcomes
            .iter()
            .filter(|o| **o == DetectionOutcome::False)
            .count();
    }

    /// The point of `labelled` tags over `frames` frames.
    pub(super) fn point(&self, name: &str, labelled: usize, frames: u32) -> ExternalPoint {
        ExternalPoint {
            name: name.to_string(),
            detected: self.found,
            fraction_read: if labelled > 0 {
                self.found as f64 / labelled as f64
            } else {
                0.0
            },
            false_per_frame: self.false_detections as f64 / frames.max(1) as f64,
            corner_rmse_px: (self.corners > 0)
                .then(|| (self.corner_sq_px2 / self.corners as f64).sqrt()),
        }
    }
}

/// A folder for the frames the detector reads when the sweep keeps none: removed with it.
pub(super) struct Scratch(pub(super) PathBuf);

impl Scratch {
    /// A new folder under the system's temporary folder.
    pub(super) fn new() -> crate::Result<Self> {
        let dir = std::env::temp_dir().join(format!("swarmcam-sweep-{}", std::process::id()));
        std::fs::create_dir_all(&dir).map_err(crate::Error::io("create", &dir))?;
        Ok(Scratch(dir))
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}
