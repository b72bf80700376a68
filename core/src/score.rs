//! Scoring any tag detector against the labels: which labelled tags a detector's output finds,
//! which of its detections are false or carry the wrong id, how far its corners and poses lie
//! from the truth, overall and binned by what makes detection hard (blur, distance, size,
//! visibility, light, exposure), and requirements on those figures for a CI gate.
//!
//! The rule that a detection finds a tag is the sweep's ([`crate::labels::detection_of`]):
//! the same id, and the detection's centre within 3 px plus half the tag's blur of the
//! label's, each detection finding one tag at most and each tag found once at most (nearest
//! pairs first). The tags a detector is scored on are the sweep's labelled ones: wholly in
//! view and at least 10 px on the shorter side ([`Positives`]); a detection of a tag outside
//! them is neither a find nor a false detection.

use glam::{DMat3, DVec2, DVec3};
use serde::{Deserialize, Serialize};

use crate::labels::TagLabel;

mod detections;
mod matching;
mod metrics;
mod require;

pub use detections::{parse_detection, parse_detection_line};
pub use matching::{match_frame, DetectionOutcome, FrameMatch};
pub use metrics::{bins, summary, Bin, ErrorStat, Summary, DEFAULT_EDGES};
pub use require::{Cmp, Filter, FilterValue, Metric, Requirement};

/// The family a detection must be of to find a label's tag.
pub const FAMILY: &str = crate::labels::TAG_FAMILY;

/// One detection as a detector reports it, its corners already in the labels' pixel
/// convention (pixel centres at +0.5) and AprilTag's order.
#[derive(Clone, Debug, PartialEq)]
pub struct ScoredDetection {
    /// Tag id.
    pub id: u32,
    /// Corners: bottom-left, bottom-right, top-right, top-left of the upright tag.
    pub corners_px: [[f64; 2]; 4],
    /// Its family, when the detector names one (`None`: taken as tag36h11).
    pub family: Option<String>,
    /// The tag's pose in the camera frame, when the detector estimates one.
    pub pose_camera: Option<DetectedPose>,
    /// The detector's confidence, when it gives one (kept, not scored).
    pub score: Option<f64>,
}

impl ScoredDetection {
    /// The centre: where the quad's diagonals cross (the image of the tag's centre under the
    /// homography its corners define); the corners' mean for a degenerate quad.
    pub fn center_px(&self) -> DVec2 {
        let c = self.corners_px.map(DVec2::from);
        let (d1, d2) = (c[2] - c[0], c[3] - c[1]);
        let den = d1.perp_dot(d2);
        if den.abs() < 1e-12 {
            return (c[0] + c[1] + c[2] + c[3]) / 4.0;
        }
        let s = (c[1] - c[0]).perp_dot(d2) / den;
        c[0] + d1 * s
    }

    /// Whether its family is the labels' (or unnamed).
    pub fn is_tag36h11(&self) -> bool {
        self.family.as_deref().is_none_or(|f| f == FAMILY)
    }
}

/// A detected tag's pose in the OpenCV camera frame, in the labels' tag frame
/// ([`crate::labels::TagPose`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DetectedPose {
    /// Rotation from the tag frame to the camera frame.
    pub r: DMat3,
    /// The tag's centre in the camera frame, metres.
    pub t_m: DVec3,
}

/// Which labelled tags a detector is scored on: the sweep's rule by default.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Positives {
    /// The shortest side of the black square in the image, pixels.
    pub min_side_px: f64,
    /// The least share of the black square the render shows.
    pub min_visible_fraction: f64,
}

impl Default for Positives {
    fn default() -> Self {
        Positives {
            min_side_px: crate::labels::MIN_LABELLED_SIDE_PX,
            min_visible_fraction: 1.0,
        }
    }
}

/// What a tag or frame is binned and filtered by.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Quantity {
    /// The tag centre's image path while the shutter was open, pixels.
    BlurPx,
    /// Lens to tag centre, metres.
    DistanceM,
    /// The shorter side of the black square in the image, pixels.
    SizePx,
    /// The share of the black square the render shows.
    VisibleFraction,
    /// The frame's lighting preset.
    Lighting,
    /// The frame's exposure, milliseconds.
    ExposureMs,
    /// The swept value of a sweep's frame.
    Value,
}

impl Quantity {
    /// Every quantity, in the order tables show them.
    pub const ALL: [Quantity; 7] = [
        Quantity::BlurPx,
        Quantity::DistanceM,
        Quantity::SizePx,
        Quantity::VisibleFraction,
        Quantity::Lighting,
        Quantity::ExposureMs,
        Quantity::Value,
    ];

    /// Its name in tables, JSON and requirements.
    pub fn name(self) -> &'static str {
        match self {
            Quantity::BlurPx => "blur_px",
            Quantity::DistanceM => "distance_m",
            Quantity::SizePx => "size_px",
            Quantity::VisibleFraction => "visible_fraction",
            Quantity::Lighting => "lighting",
            Quantity::ExposureMs => "exposure_ms",
            Quantity::Value => "value",
        }
    }

    /// The quantity of a name.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|q| q.name() == name)
    }

    /// Whether its values are names (binned by each name) rather than numbers.
    pub fn is_named(self) -> bool {
        self == Quantity::Lighting
    }
}

/// What a frame adds to its tags' quantities.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FrameContext {
    /// The lighting preset, where the label file records it.
    pub lighting: Option<String>,
    /// The exposure, milliseconds.
    pub exposure_ms: f64,
    /// The swept value, for a sweep's frame.
    pub value: Option<f64>,
}

/// One labelled tag face of one frame and what the detector made of it.
#[derive(Clone, Debug, PartialEq)]
pub struct TagOutcome {
    /// The frame's place in the scored set.
    pub frame: usize,
    /// Tag id.
    pub id: u32,
    /// Its blur, pixels.
    pub blur_px: f64,
    /// Lens to centre, metres.
    pub distance_m: f64,
    /// Shorter side, pixels.
    pub size_px: f64,
    /// Share shown.
    pub visible_fraction: f64,
    /// The frame's light, exposure and swept value.
    pub context: FrameContext,
    /// Whether a detection found it.
    pub found: bool,
    /// That detection's corner distances from the label's, pixels, in corner order.
    pub corner_error_px: Option<[f64; 4]>,
    /// That detection's pose's distance from the label's, metres.
    pub translation_error_m: Option<f64>,
    /// The angle between that pose's rotation and the label's, degrees.
    pub rotation_error_deg: Option<f64>,
}

impl TagOutcome {
    /// The value of a numeric quantity (`None` for the lighting, or a value the frame lacks).
    pub fn number(&self, q: Quantity) -> Option<f64> {
        match q {
            Quantity::BlurPx => Some(self.blur_px),
            Quantity::DistanceM => Some(self.distance_m),
            Quantity::SizePx => Some(self.size_px),
            Quantity::VisibleFraction => Some(self.visible_fraction),
            Quantity::ExposureMs => Some(self.context.exposure_ms),
            Quantity::Value => self.context.value,
            Quantity::Lighting => None,
        }
    }

    /// Whether the tag is one the detector is scored on, leaving out the criteria on the
    /// `relaxed` quantities (a tag binned by its size is scored whatever its size; by its
    /// visible fraction, however much of it shows).
    pub fn in_scope(&self, positives: &Positives, relaxed: &[Quantity]) -> bool {
        (relaxed.contains(&Quantity::SizePx) || self.size_px >= positives.min_side_px)
            && (relaxed.contains(&Quantity::VisibleFraction)
                || self.visible_fraction >= positives.min_visible_fraction)
    }
}

/// Every detection's outcome in one frame and the outcome of each of its labelled tags.
pub fn score_frame(
    frame: usize,
    labels: &[TagLabel],
    context: &FrameContext,
    detections: &[ScoredDetection],
) -> (Vec<TagOutcome>, FrameMatch) {
    let m = match_frame(labels, detections);
    let tags = labels
        .iter()
        .zip(&m.label_match)
        .map(|(l, found)| {
            let d = found.map(|k| &detections[k]);
            let corner_error_px = d.map(|d| {
                [0, 1, 2, 3]
                    .map(|k| DVec2::from(d.corners_px[k]).distance(DVec2::from(l.corners_px[k])))
            });
            let pose = d.and_then(|d| d.pose_camera);
            TagOutcome {
                frame,
                id: l.id,
                blur_px: l.blur_px,
                distance_m: l.distance_m,
                size_px: l.short_side_px(),
                visible_fraction: l.visible_fraction,
                context: context.clone(),
                found: found.is_some(),
                corner_error_px,
                translation_error_m: pose.map(|p| p.t_m.distance(DVec3::from(l.pose_camera.t_m))),
                rotation_error_deg: pose.map(|p| rotation_between_deg(&p.r, &l.pose_camera.r)),
            }
        })
        .collect();
    (tags, m)
}

/// The angle of the rotation taking `r` to the row-major `truth`, degrees.
fn rotation_between_deg(r: &DMat3, truth: &[[f64; 3]; 3]) -> f64 {
    let t = DMat3::from_cols_array_2d(truth).transpose();
    let d = t.transpose() * *r;
    // atan2 of the sine (from the skew part) and the cosine (from the trace): exact near 0,
    // where acos of the trace alone loses half the digits.
    let cos = (d.x_axis.x + d.y_axis.y + d.z_axis.z - 1.0) / 2.0;
    let skew = DVec3::new(
        d.y_axis.z - d.z_axis.y,
        d.z_axis.x - d.x_axis.z,
        d.x_axis.y - d.y_axis.x,
    );
    (skew.length() / 2.0).atan2(cos).to_degrees()
}

#[cfg(test)]
mod tests;
