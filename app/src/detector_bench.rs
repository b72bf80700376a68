//! `swarmcam detector-bench`: a fixed, versioned, seeded suite of the conditions that defeat
//! tag detection, rendered once ([`suite`]), read by one detector (a built-in entry or a
//! command) and by the detection core as the reference, and scored into a report card
//! (`report.json`, `report.md`, `report.png`) that two teams' numbers compare on.

use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::Serialize;

use swarmcam_core::score::{Positives, Quantity, ScoredDetection, Summary};

use crate::detector::{DetectorCommand, ExternalDetector, FrameImage};
use crate::error::Result;
use crate::score::{read_labels, score_detections, LabelledFrame};
use crate::sweep::Param;
use crate::vision::read_rgb;

pub mod blob_stage;
pub mod builtin;
mod report;
pub mod suite;

pub use builtin::{Builtin, BuiltinDetector};
pub use report::{markdown, plot};
use suite::{axis_dir, Axis, SuiteInfo, AXES};

/// The detector a bench scores.
#[derive(Clone, Debug, PartialEq)]
pub enum Entry {
    /// A built-in entry.
    Builtin(Builtin),
    /// A command, as `sweep --detector-cmd` runs one.
    Command {
        /// The command.
        command: String,
        /// Its name in the report.
        name: String,
        /// Where its corners put pixel centres (0.5 or 0).
        pixel_centre: f64,
    },
}

/// A benchmark run.
#[derive(Clone, Debug)]
pub struct DetectorBench {
    /// The detector.
    pub entry: Entry,
    /// The suite's folder (rendered there when it does not hold this suite).
    pub suite: PathBuf,
    /// The Vulkan adapter to render the suite on (any, if `None`).
    pub adapter: Option<String>,
}

/// One value of one axis: the detector's recall beside the reference's.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ValueRow {
    /// The axis's value.
    pub value: f64,
    /// Labelled tags.
    pub labelled: usize,
    /// Found by the detector.
    pub found: usize,
    /// Its recall.
    pub recall: Option<f64>,
    /// Its corner error, root mean square, pixels.
    pub corner_rmse_px: Option<f64>,
    /// Found by the reference (the detection core).
    pub reference_found: usize,
    /// The reference's recall.
    pub reference_recall: Option<f64>,
}

/// One axis of the report card.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AxisCard {
    /// The axis as the suite defines it.
    pub axis: Axis,
    /// The detector over the axis.
    pub summary: Summary,
    /// A row a value.
    pub values: Vec<ValueRow>,
}

/// The report card.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ReportCard {
    /// The suite: version, hash, adapter, its images' hash.
    pub suite: SuiteInfo,
    /// The detector's name.
    pub detector: String,
    /// The reference's name.
    pub reference: String,
    /// The detector over the whole suite.
    pub summary: Summary,
    /// The reference over the whole suite.
    pub reference_summary: Summary,
    /// Each axis.
    pub axes: Vec<AxisCard>,
    /// Seconds the suite took to render, this time (0 when it was read from its folder).
    pub render_s: f64,
    /// Seconds the detector took over the suite's frames (its own calls, reading the PNGs
    /// aside).
    pub detect_s: f64,
}

/// The detector, ready.
enum Running {
    Builtin(Box<BuiltinDetector>),
    Command(DetectorCommand),
}

impl Running {
    fn name(&self) -> String {
        match self {
            Running::Builtin(b) => b.name().to_string(),
            Running::Command(c) => c.name().to_string(),
        }
    }

    fn detect(
        &mut self,
        frame: &LabelledFrame,
        png: &Path,
        rgb: &image::RgbImage,
    ) -> Result<Vec<ScoredDetection>> {
        match self {
            Running::Builtin(b) => b.detect(frame, rgb),
            Running::Command(c) => c.detect(&FrameImage {
                png,
                rgb: rgb.as_raw(),
                width: rgb.width(),
                height: rgb.height(),
                index: frame.index,
            }),
        }
    }
}

/// Every frame of the suite with what the detector and the reference found in it, by axis.
struct Readings {
    frames: Vec<Vec<LabelledFrame>>,
    found: Vec<Vec<Vec<ScoredDetection>>>,
    reference: Vec<Vec<Vec<ScoredDetection>>>,
    detect_s: f64,
}

/// Reads every axis's frames with `detector` and the reference.
fn read_suite(suite: &Path, detector: &mut Running) -> Result<Readings> {
    let mut reference = BuiltinDetector::new(Builtin::Core)?;
    let mut r = Readings {
        frames: Vec::new(),
        found: Vec::new(),
        reference: Vec::new(),
        detect_s: 0.0,
    };
    for axis in &AXES {
        let dir = axis_dir(suite, axis);
        let frames = read_labels(&dir)?;
        let (mut found, mut refs) = (Vec::new(), Vec::new());
        for f in &frames {
            let png = dir.join(&f.image);
            let rgb = read_rgb(&png)?;
            let started = Instant::now();
            found.push(detector.detect(f, &png, &rgb)?);
            r.detect_s += started.elapsed().as_secs_f64();
            refs.push(reference.detect(f, &rgb)?);
        }
        r.frames.push(frames);
        r.found.push(found);
        r.reference.push(refs);
    }
    Ok(r)
}

/// The rows by value of an axis.
fn value_rows(
    values: &[f64],
    frames: &[LabelledFrame],
    found: &[Vec<ScoredDetection>],
    reference: &[Vec<ScoredDetection>],
) -> (Summary, Vec<ValueRow>) {
    let p = Positives::default();
    let (mine, _) = score_detections("detector", frames, found, &p, &[]);
    let (theirs, _) = score_detections("reference", frames, reference, &p, &[]);
    let by_value = |s: &crate::score::DetectorScore| {
        s.bins
            .iter()
            .find(|q| q.quantity == Quantity::Value)
            .map(|q| q.bins.clone())
            .unwrap_or_default()
    };
    let (mine_bins, their_bins) = (by_value(&mine), by_value(&theirs));
    // A row for every value, those without a labelled tag (far cubes under 10 px) too.
    let rows = values
        .iter()
        .map(|&value| {
            let at = |bins: &[swarmcam_core::score::Bin]| {
                bins.iter().find(|b| b.lo == Some(value)).cloned()
            };
            let (m, t) = (at(&mine_bins), at(&their_bins));
            ValueRow {
                value,
                labelled: m.as_ref().map_or(0, |b| b.labelled),
                found: m.as_ref().map_or(0, |b| b.found),
                recall: m.as_ref().and_then(|b| b.recall),
                corner_rmse_px: m.as_ref().and_then(|b| b.corner_rmse_px),
                reference_found: t.as_ref().map_or(0, |b| b.found),
                reference_recall: t.as_ref().and_then(|b| b.recall),
            }
        })
        .collect();
    (mine.summary, rows)
}

impl DetectorBench {
    /// Renders the suite if it must, reads it with the detector and the reference, and makes
    /// the report card.
    pub fn run(&self) -> Result<ReportCard> {
        let mut detector = match &self.entry {
            Entry::Builtin(b) => Running::Builtin(Box::new(BuiltinDetector::new(*b)?)),
            Entry::Command {
                command,
                name,
                pixel_centre,
            } => Running::Command(DetectorCommand::start(command, name, *pixel_centre)?),
        };
        let started = Instant::now();
        let (info, rendered) = suite::ensure(&self.suite, self.adapter.as_deref())?;
        let render_s = if rendered {
            started.elapsed().as_secs_f64()
        } else {
            0.0
        };
        let r = read_suite(&self.suite, &mut detector)?;
        let axes = AXES
            .iter()
            .enumerate()
            .map(|(k, axis)| {
                let (summary, values) =
                    value_rows(axis.values, &r.frames[k], &r.found[k], &r.reference[k]);
                AxisCard {
                    axis: *axis,
                    summary,
                    values,
                }
            })
            .collect();
        let all_frames: Vec<LabelledFrame> = r.frames.concat();
        let p = Positives::default();
        let name = detector.name();
        let (mine, _) = score_detections(&name, &all_frames, &r.found.concat(), &p, &[]);
        let (theirs, _) = score_detections("core", &all_frames, &r.reference.concat(), &p, &[]);
        Ok(ReportCard {
            suite: info,
            detector: name,
            reference: Builtin::Core.name().into(),
            summary: mine.summary,
            reference_summary: theirs.summary,
            axes,
            render_s,
            detect_s: r.detect_s,
        })
    }
}

/// The axis text of a parameter, with its unit.
pub(crate) fn param_unit(param: Param) -> &'static str {
    match param {
        Param::Speed => "m/s",
        Param::Turn => "deg/s",
        Param::Exposure | Param::MinExposure | Param::RollingShutter => "ms",
        Param::SunElevation | Param::SunBearing => "deg",
        Param::Distance => "m",
    }
}
