//! Which detection finds which labelled tag in one frame, and what each other detection is.

use glam::DVec2;

use super::ScoredDetection;
use crate::labels::TagLabel;

/// What one detection is, against a frame's labels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DetectionOutcome {
    /// It finds the label at this index.
    Found(usize),
    /// It lies on the tag of the label at this index but carries another id.
    WrongId(usize),
    /// It lies on a tag another detection already found (the same id twice).
    Duplicate(usize),
    /// It lies on no labelled tag: a false detection.
    False,
}

/// The outcome of every label and every detection of one frame.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FrameMatch {
    /// For each label, the detection that finds it.
    pub label_match: Vec<Option<usize>>,
    /// For each detection, what it is.
    pub outcomes: Vec<DetectionOutcome>,
}

/// How near a detection's centre must come to a label's to lie on its tag: the sweep's 3 px
/// plus half the tag's blur (the centre of a smeared tag can fall anywhere along its path).
fn radius_px(label: &TagLabel) -> f64 {
    3.0 + label.blur_px / 2.0
}

/// Matches one frame's detections to its labels: every pair of the same id whose centres lie
/// within the label's radius, nearest first, each label and each detection taken once; then
/// each detection left over is a wrong id (on a tag of another id), a duplicate (on a tag of
/// its id already found) or false.
pub fn match_frame(labels: &[TagLabel], detections: &[ScoredDetection]) -> FrameMatch {
    let centres: Vec<DVec2> = detections.iter().map(|d| d.center_px()).collect();
    let gap = |l: &TagLabel, k: usize| centres[k].distance(DVec2::from(l.center_px));
    let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
    for (i, l) in labels.iter().enumerate() {
        for (k, d) in detections.iter().enumerate() {
            let g = gap(l, k);
            if d.id == l.id && d.is_tag36h11() && g < radius_px(l) {
                pairs.push((g, i, k));
            }
        }
    }
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
    let mut label_match = vec![None; labels.len()];
    let mut outcomes = vec![None; detections.len()];
    for (_, i, k) in pairs {
        if label_match[i].is_none() && outcomes[k].is_none() {
            label_match[i] = Some(k);
            outcomes[k] = Some(DetectionOutcome::Found(i));
        }
    }
    let outcomes = outcomes
        .into_iter()
        .enumerate()
        .map(|(k, o)| {
            o.unwrap_or_else(|| {
                let on = labels
                    .iter()
                    .enumerate()
                    .filter(|(_, l)| gap(l, k) < radius_px(l))
                    .min_by(|a, b| gap(a.1, k).total_cmp(&gap(b.1, k)));
                match on {
                    Some((i, l)) if l.id == detections[k].id && detections[k].is_tag36h11() => {
                        DetectionOutcome::Duplicate(i)
                    }
                    Some((i, _)) => DetectionOutcome::WrongId(i),
                    None => DetectionOutcome::False,
                }
            })
        })
        .collect();
    FrameMatch {
        label_match,
        outcomes,
    }
}
