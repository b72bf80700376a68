//! `swarmcam score`: any detector's output against a folder of labels
//! ([`swarmcam_core::score`] does the matching and the figures), as a text table, JSON and a
//! plot, with requirements for a CI gate.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::Serialize;

use swarmcam_core::score::{
    bins, score_frame, summary, Bin, FrameMatch, Positives, Quantity, Requirement, Summary,
    TagOutcome,
};

use crate::error::{Error, Result};

mod files;
pub mod plot;

pub use files::{read_detections, read_labels, Detections, FrameIndex, LabelledFrame};
pub use swarmcam_core::score::{parse_detection, parse_detection_line};

/// A detector's output to score: its name in tables and plots, and its detections.
#[derive(Clone, Debug, PartialEq)]
pub struct DetectorOutput {
    /// Its name.
    pub name: String,
    /// Its detections.
    pub detections: Detections,
}

impl DetectorOutput {
    /// `NAME=FILE`, or `FILE` (named by its file stem).
    pub fn parse(text: &str) -> Self {
        match text.split_once('=') {
            Some((name, file)) if !name.is_empty() && !name.contains(['/', '\\']) => {
                DetectorOutput {
                    name: name.to_string(),
                    detections: Detections::File(file.into()),
                }
            }
            _ => {
                let file = PathBuf::from(text);
                let name = file
                    .file_stem()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_else(|| text.to_string());
                DetectorOutput {
                    name,
                    detections: Detections::File(file),
                }
            }
        }
    }
}

/// One requirement's outcome for one detector.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RequirementResult {
    /// As written.
    pub requirement: String,
    /// The detector.
    pub detector: String,
    /// The figure measured (`None`: nothing to measure it on).
    pub value: Option<f64>,
    /// Whether it holds.
    pub met: bool,
}

/// A detector's figures.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DetectorScore {
    /// Its name.
    pub name: String,
    /// Its detections file (`None`: given in memory).
    pub file: Option<PathBuf>,
    /// Over every frame.
    pub summary: Summary,
    /// Recall by bins of each quantity that varies (or is known) in the labels.
    pub bins: Vec<QuantityBins>,
}

/// The bins of one quantity.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct QuantityBins {
    /// The quantity.
    pub quantity: Quantity,
    /// Its bins, lowest first.
    pub bins: Vec<Bin>,
}

/// What `swarmcam score` reports.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ScoreReport {
    /// The labels' folder.
    pub labels: PathBuf,
    /// Label files read.
    pub frames: usize,
    /// The tags scored.
    pub positives: Positives,
    /// The detectors' pixel convention (0.5: AprilTag's, the labels'; 0: OpenCV's).
    pub pixel_centre: f64,
    /// The parameter a sweep's frames swept (what `value` bins).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub swept: Option<String>,
    /// Each detector.
    pub detectors: Vec<DetectorScore>,
    /// Each requirement, for each detector.
    pub requirements: Vec<RequirementResult>,
}

impl ScoreReport {
    /// The requirements not met.
    pub fn unmet(&self) -> impl Iterator<Item = &RequirementResult> {
        self.requirements.iter().filter(|r| !r.met)
    }
}

/// A scoring run.
#[derive(Clone, Debug)]
pub struct Score {
    /// The labels' folder.
    pub labels: PathBuf,
    /// The detectors' outputs.
    pub detectors: Vec<DetectorOutput>,
    /// The detectors' pixel convention: 0.5 (AprilTag's, the labels') or 0 (OpenCV's).
    pub pixel_centre: f64,
    /// The tags scored.
    pub positives: Positives,
    /// Requirements to check.
    pub requirements: Vec<Requirement>,
}

/// One detector's outcomes, before they are summed.
struct Outcomes {
    tags: Vec<TagOutcome>,
    frames: Vec<FrameMatch>,
}

/// Matches one detector's detections with every frame's labels.
fn outcomes(
    frames: &[LabelledFrame],
    detections: &[Vec<swarmcam_core::score::ScoredDetection>],
) -> Outcomes {
    let mut out = Outcomes {
        tags: Vec::new(),
        frames: Vec::with_capacity(frames.len()),
    };
    for (k, (f, d)) in frames.iter().zip(detections).enumerate() {
        let (tags, m) = score_frame(k, &f.labels.tags, &f.context, d);
        out.tags.extend(tags);
        out.frames.push(m);
    }
    out
}

/// One detector's figures over `frames` from its detections a frame (`found`, in the labels'
/// pixel convention), and its outcome on each requirement.
pub fn score_detections(
    name: &str,
    frames: &[LabelledFrame],
    found: &[Vec<swarmcam_core::score::ScoredDetection>],
    positives: &Positives,
    requirements: &[Requirement],
) -> (DetectorScore, Vec<RequirementResult>) {
    let o = outcomes(frames, found);
    let bins = Quantity::ALL
        .into_iter()
        .filter(|q| known(*q, frames))
        .map(|q| QuantityBins {
            quantity: q,
            bins: bins(&o.tags, positives, q),
        })
        .collect();
    let met = requirements
        .iter()
        .map(|r| {
            let value = r.measure(&o.tags, &o.frames, positives);
            RequirementResult {
                requirement: r.text.clone(),
                detector: name.to_string(),
                value,
                met: r.met_by(value),
            }
        })
        .collect();
    let score = DetectorScore {
        name: name.to_string(),
        file: None,
        summary: summary(&o.tags, &o.frames, positives, &[], |_| true),
        bins,
    };
    (score, met)
}

/// Whether the labels tell `q` at all: a lighting or swept value recorded, a numeric quantity
/// (always).
fn known(q: Quantity, frames: &[LabelledFrame]) -> bool {
    match q {
        Quantity::Lighting => frames.iter().any(|f| f.context.lighting.is_some()),
        Quantity::Value => frames.iter().any(|f| f.context.value.is_some()),
        _ => true,
    }
}

impl Score {
    /// Checks the settings.
    fn check(&self) -> Result<()> {
        if self.detectors.is_empty() {
            return Err(Error::invalid(
                "--detections",
                "(none)",
                "give at least one detections file",
            ));
        }
        if self.pixel_centre != 0.0 && self.pixel_centre != 0.5 {
            return Err(Error::invalid(
                "--pixel-centre",
                self.pixel_centre,
                "use 0.5 (AprilTag's convention, the labels') or 0 (OpenCV's)",
            ));
        }
        let p = &self.positives;
        if !(p.min_side_px.is_finite() && p.min_side_px >= 0.0) {
            return Err(Error::invalid(
                "--min-side-px",
                p.min_side_px,
                "use 0 or more pixels",
            ));
        }
        if !(0.0..=1.0).contains(&p.min_visible_fraction) {
            return Err(Error::invalid(
                "--min-visible-fraction",
                p.min_visible_fraction,
                "use 0 to 1",
            ));
        }
        let mut names: Vec<&str> = self.detectors.iter().map(|d| d.name.as_str()).collect();
        names.sort();
        if let Some(w) = names.windows(2).find(|w| w[0] == w[1]) {
            return Err(Error::invalid(
                "--detections",
                w[0],
                "two detectors share this name: name each, NAME=FILE",
            ));
        }
        Ok(())
    }

    /// Reads the labels and every detections file and scores each detector.
    pub fn run(&self) -> Result<ScoreReport> {
        self.check()?;
        let frames = read_labels(&self.labels)?;
        let index = FrameIndex::of(&frames);
        let mut detectors = Vec::new();
        let mut requirements = Vec::new();
        for d in &self.detectors {
            let found = read_detections(&d.detections, &index, frames.len(), self.pixel_centre)?;
            let (mut score, met) = score_detections(
                &d.name,
                &frames,
                &found,
                &self.positives,
                &self.requirements,
            );
            score.file = match &d.detections {
                Detections::File(f) => Some(f.clone()),
                Detections::Values(_) => None,
            };
            detectors.push(score);
            requirements.extend(met);
        }
        Ok(ScoreReport {
            labels: self.labels.clone(),
            frames: frames.len(),
            positives: self.positives,
            pixel_centre: self.pixel_centre,
            swept: frames.iter().find_map(|f| f.swept.clone()),
            detectors,
            requirements,
        })
    }
}

/// A figure to 3 decimals, or `-` where there is none.
pub(crate) fn fig(v: Option<f64>) -> String {
    v.map_or_else(|| "-".into(), |v| format!("{v:.3}"))
}

/// Pixels to 3 decimals, or `-`.
fn px(v: Option<f64>) -> String {
    v.map_or_else(|| "-".into(), |v| format!("{v:.3} px"))
}

/// The report as text: the summary of each detector, then recall by each quantity's bins,
/// one column a detector, then the requirements.
pub fn table(r: &ScoreReport) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{} frames of {}; tags scored: wholly in view (visible fraction >= {}) and >= {} px on the shorter side",
        r.frames,
        r.labels.display(),
        r.positives.min_visible_fraction,
        r.positives.min_side_px
    );
    let _ = writeln!(
        s,
        "{:<16} {:>8} {:>6} {:>7} {:>11} {:>9} {:>10} {:>11} {:>11} {:>12} {:>12}",
        "detector",
        "labelled",
        "found",
        "recall",
        "false/frame",
        "wrong ids",
        "duplicates",
        "corner rmse",
        "corner p95",
        "pose t mean",
        "pose r mean"
    );
    for d in &r.detectors {
        let m = &d.summary;
        let _ = writeln!(
            s,
            "{:<16} {:>8} {:>6} {:>7} {:>11.3} {:>9} {:>10} {:>11} {:>11} {:>12} {:>12}",
            d.name,
            m.labelled,
            m.found,
            fig(m.recall),
            m.false_per_frame,
            m.wrong_ids,
            m.duplicates,
            px(m.corner_rmse_px),
            px(m.corner_p95_px),
            m.translation_error_m
                .map_or("-".into(), |e| format!("{:.4} m", e.mean)),
            m.rotation_error_deg
                .map_or("-".into(), |e| format!("{:.2} deg", e.mean)),
        );
    }
    let Some(first) = r.detectors.first() else {
        return s;
    };
    for (qi, qb) in first.bins.iter().enumerate() {
        let _ = writeln!(s, "\nrecall by {} (found / labelled)", qb.quantity.name());
        let _ = write!(s, "{:<16}", qb.quantity.name());
        for d in &r.detectors {
            let _ = write!(s, " {:>18}", d.name);
        }
        s.push('\n');
        for (bi, b) in qb.bins.iter().enumerate() {
            let _ = write!(s, "{:<16}", b.label);
            for d in &r.detectors {
                // Every detector has the same bins: they are the labels'.
                let cell = d.bins.get(qi).and_then(|q| q.bins.get(bi)).map_or_else(
                    || "-".into(),
                    |b| format!("{} ({}/{})", fig(b.recall), b.found, b.labelled),
                );
                let _ = write!(s, " {cell:>18}");
            }
            s.push('\n');
        }
    }
    if !r.requirements.is_empty() {
        s.push('\n');
        for q in &r.requirements {
            let _ = writeln!(
                s,
                "{} {}: {} (measured {})",
                if q.met { "met  " } else { "UNMET" },
                q.requirement,
                q.detector,
                fig(q.value)
            );
        }
    }
    s
}

/// Draws the plot of `r` and writes it to `path`.
pub fn write_plot(r: &ScoreReport, path: &Path) -> Result<()> {
    let png = plot::recall_curves(r)?;
    crate::files::write_all_or_nothing(&[(path.to_path_buf(), png)])
}
