//! Whether the detection core reads a labelled tag in its frame ([`TagLabel::read`]), and the
//! classes of a frame's motion blur that datasets tally ([`BlurClass`]).

use glam::DVec2;
use serde::{Deserialize, Serialize};

use super::TagLabel;

/// How far each corner of a detection may lie from the label's for the tag to count as read
/// ([`TagLabel::read`]), pixels.
pub const READ_CORNER_TOLERANCE_PX: f64 = 2.0;

/// The detection of `found` that reads `label`'s tag in the sense of [`TagLabel::read`]: the
/// same id, every corner within [`READ_CORNER_TOLERANCE_PX`] of the label's (the nearest such,
/// by its worst corner, where there are several).
pub fn read_by<'a>(
    label: &TagLabel,
    found: &'a [crate::detect::Detection],
) -> Option<&'a crate::detect::Detection> {
    let worst = |d: &crate::detect::Detection| {
        (0..4)
            .map(|k| DVec2::from(d.corners_px[k]).distance(DVec2::from(label.corners_px[k])))
            .fold(0.0, f64::max)
    };
    found
        .iter()
        .filter(|d| d.id == label.id)
        .map(|d| (worst(d), d))
        .filter(|(w, _)| *w <= READ_CORNER_TOLERANCE_PX)
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, d)| d)
}

/// Fills in [`TagLabel::read`] and [`TagLabel::decision_margin`] from the detections of the
/// frame the labels describe.
pub fn set_read(labels: &mut [TagLabel], found: &[crate::detect::Detection]) {
    for l in labels.iter_mut() {
        let d = read_by(l, found);
        l.read = d.is_some();
        l.decision_margin = d.map(|d| d.decision_margin as f64);
    }
}

/// A frame's motion blur as datasets tally it, from [`super::ShotLabel::blur_px`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum BlurClass {
    /// Under [`BlurClass::LIGHT_PX`]: sharp.
    None,
    /// From [`BlurClass::LIGHT_PX`] to [`BlurClass::HEAVY_PX`]: about a tag cell at most at
    /// the distances the rover reads tags from.
    Light,
    /// [`BlurClass::HEAVY_PX`] and over: more than the cells of most tags in view.
    Heavy,
}

impl BlurClass {
    /// Where light blur starts, pixels of image motion.
    pub const LIGHT_PX: f64 = 0.5;
    /// Where heavy blur starts, pixels of image motion.
    pub const HEAVY_PX: f64 = 4.0;
    /// The class of an image motion of `blur_px` pixels.
    pub fn of(blur_px: f64) -> Self {
        if blur_px >= Self::HEAVY_PX {
            BlurClass::Heavy
        } else if blur_px >= Self::LIGHT_PX {
            BlurClass::Light
        } else {
            BlurClass::None
        }
    }

    /// Its name: `none`, `light`, `heavy`.
    pub fn name(self) -> &'static str {
        match self {
            BlurClass::None => "none",
            BlurClass::Light => "light",
            BlurClass::Heavy => "heavy",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A detection of tag `id` at `label`'s corners moved `dx` px right.
    fn detection_at(label: &TagLabel, id: u32, dx: f64) -> crate::detect::Detection {
        crate::detect::Detection {
            id,
            hamming: 0,
            decision_margin: 50.0 + dx as f32,
            center_px: [20.0 + dx, 20.0],
            corners_px: label.corners_px.map(|c| [c[0] + dx, c[1]]),
            homography: [[0.0; 3]; 3],
        }
    }

    #[test]
    fn read_needs_the_id_and_every_corner_within_two_px() {
        let square = [[10.0, 30.0], [30.0, 30.0], [30.0, 10.0], [10.0, 10.0]];
        let label = TagLabel::with_corners(0, square, [true; 4]);
        assert!(read_by(&label, &[detection_at(&label, 0, 1.99)]).is_some());
        assert!(read_by(&label, &[detection_at(&label, 0, 2.01)]).is_none());
        assert!(read_by(&label, &[detection_at(&label, 1, 0.0)]).is_none());
        // Of two, the nearer: its margin is the label's.
        let found = [detection_at(&label, 0, 1.5), detection_at(&label, 0, 0.25)];
        let mut labels = [label.clone()];
        set_read(&mut labels, &found);
        assert!(labels[0].read);
        assert_eq!(labels[0].decision_margin, Some(50.25));
        set_read(&mut labels, &[]);
        assert!(!labels[0].read && labels[0].decision_margin.is_none());
    }

    #[test]
    fn blur_classes_start_where_they_say() {
        assert_eq!(BlurClass::of(0.0), BlurClass::None);
        assert_eq!(BlurClass::of(0.4999), BlurClass::None);
        assert_eq!(BlurClass::of(BlurClass::LIGHT_PX), BlurClass::Light);
        assert_eq!(BlurClass::of(3.99), BlurClass::Light);
        assert_eq!(BlurClass::of(BlurClass::HEAVY_PX), BlurClass::Heavy);
        assert_eq!(BlurClass::of(f64::INFINITY), BlurClass::Heavy);
    }
}
