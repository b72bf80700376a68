//! The figures of a scored detector: its summary over all frames and its recall binned by
//! each quantity.

use serde::{Deserialize, Serialize};

use super::{DetectionOutcome, FrameMatch, Positives, Quantity, TagOutcome};

/// The bin edges of each numeric quantity, lowest first; the last bin is open above.
pub const DEFAULT_EDGES: [(Quantity, &[f64]); 5] = [
    (Quantity::BlurPx, &[0.0, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0]),
    (
        Quantity::DistanceM,
        &[0.0, 0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 2.0, 3.0],
    ),
    (Quantity::SizePx, &[0.0, 5.0, 10.0, 15.0, 20.0, 30.0, 50.0]),
    (Quantity::VisibleFraction, &[0.0, 0.25, 0.5, 0.75, 1.0]),
    (Quantity::ExposureMs, &[0.0, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0]),
];

/// A mean and a 95th percentile.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ErrorStat {
    /// How many values.
    pub n: usize,
    /// Their mean.
    pub mean: f64,
    /// The nearest-rank 95th percentile.
    pub p95: f64,
}

impl ErrorStat {
    /// The statistic of `values`, if there are any.
    pub fn of(values: &[f64]) -> Option<Self> {
        (!values.is_empty()).then(|| ErrorStat {
            n: values.len(),
            mean: values.iter().sum::<f64>() / values.len() as f64,
            p95: percentile(values, 0.95),
        })
    }
}

/// The nearest-rank percentile `p` (0 to 1) of a non-empty set.
pub(super) fn percentile(values: &[f64], p: f64) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let rank = (p * v.len() as f64).ceil().max(1.0) as usize;
    v[rank.min(v.len()) - 1]
}

/// Every corner distance of the tags `found`, pixels.
fn corner_errors(found: &[&&TagOutcome]) -> Vec<f64> {
    found
        .iter()
        .filter_map(|t| t.corner_error_px)
        .flatten()
        .collect()
}

/// The root mean square of `v`, if it has any values.
fn rms(v: &[f64]) -> Option<f64> {
    (!v.is_empty()).then(|| (v.iter().map(|d| d * d).sum::<f64>() / v.len() as f64).sqrt())
}

/// A detector's figures over a set of frames.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Frames scored.
    pub frames: usize,
    /// Labelled tags (the tags scored: [`Positives`]).
    pub labelled: usize,
    /// Of them, found.
    pub found: usize,
    /// `found / labelled`; `None` without labelled tags.
    pub recall: Option<f64>,
    /// The detector's detections.
    pub detections: usize,
    /// Of them, on no labelled tag.
    pub false_detections: usize,
    /// `false_detections / frames`.
    pub false_per_frame: f64,
    /// Detections on a tag of another id.
    pub wrong_ids: usize,
    /// Second detections of a tag already found.
    pub duplicates: usize,
    /// Root mean square of the found labelled tags' corner distances, pixels.
    pub corner_rmse_px: Option<f64>,
    /// Their 95th percentile, pixels.
    pub corner_p95_px: Option<f64>,
    /// Found labelled tags whose detection gave a pose: its distance from the label's, metres.
    pub translation_error_m: Option<ErrorStat>,
    /// And the angle between the rotations, degrees.
    pub rotation_error_deg: Option<ErrorStat>,
}

/// The summary of `tags` (every labelled face of every frame) and `frames` (each frame's
/// match), scoring the tags `keep` lets through of those in [`Positives`] scope (relaxing
/// `relaxed`'s criterion).
pub fn summary(
    tags: &[TagOutcome],
    frames: &[FrameMatch],
    positives: &Positives,
    relaxed: &[Quantity],
    keep: impl Fn(&TagOutcome) -> bool,
) -> Summary {
    let scored: Vec<&TagOutcome> = tags
        .iter()
        .filter(|t| t.in_scope(positives, relaxed) && keep(t))
        .collect();
    let found: Vec<&&TagOutcome> = scored.iter().filter(|t| t.found).collect();
    let corners = corner_errors(&found);
    let count = |f: fn(&DetectionOutcome) -> bool| -> usize {
        frames
            .iter()
            .map(|m| m.outcomes.iter().filter(|o| f(o)).count())
            .sum()
    };
    let false_detections = count(|o| *o == DetectionOutcome::False);
    let translations: Vec<f64> = found.iter().filter_map(|t| t.translation_error_m).collect();
    let rotations: Vec<f64> = found.iter().filter_map(|t| t.rotation_error_deg).collect();
    Summary {
        frames: frames.len(),
        labelled: scored.len(),
        found: found.len(),
        recall: (!scored.is_empty()).then(|| found.len() as f64 / scored.len() as f64),
        detections: frames.iter().map(|m| m.outcomes.len()).sum(),
        false_detections,
        false_per_frame: if frames.is_empty() {
            0.0
        } else {
            false_detections as f64 / frames.len() as f64
        },
        wrong_ids: count(|o| matches!(o, DetectionOutcome::WrongId(_))),
        duplicates: count(|o| matches!(o, DetectionOutcome::Duplicate(_))),
        corner_rmse_px: rms(&corners),
        corner_p95_px: (!corners.is_empty()).then(|| percentile(&corners, 0.95)),
        translation_error_m: ErrorStat::of(&translations),
        rotation_error_deg: ErrorStat::of(&rotations),
    }
}

/// One bin of one quantity: the labelled tags in it and the share found.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Bin {
    /// The quantity.
    pub quantity: Quantity,
    /// How the bin reads in a table: `[2, 4)`, `1`, `midday-sun`.
    pub label: String,
    /// Its lower edge (numeric quantities).
    pub lo: Option<f64>,
    /// Its upper edge, exclusive (`None`: open above, or a single value).
    pub hi: Option<f64>,
    /// Its named value (the lighting).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// Labelled tags in the bin.
    pub labelled: usize,
    /// Of them, found.
    pub found: usize,
    /// `found / labelled`.
    pub recall: Option<f64>,
    /// The found tags' corner error, pixels (root mean square).
    pub corner_rmse_px: Option<f64>,
}

/// The bins of `q` over `tags`: the default edges of a numeric quantity ([`DEFAULT_EDGES`];
/// the visible fraction's last bin is exactly 1), every distinct name or swept value
/// otherwise. Empty bins are left out. A tag binned by its size or its visible fraction is
/// scored whatever that quantity is ([`TagOutcome::in_scope`]).
pub fn bins(tags: &[TagOutcome], positives: &Positives, q: Quantity) -> Vec<Bin> {
    let scope: Vec<&TagOutcome> = tags
        .iter()
        .filter(|t| t.in_scope(positives, &[q]))
        .collect();
    let mut out = Vec::new();
    let mut push = |label: String, lo, hi, name: Option<String>, members: Vec<&TagOutcome>| {
        if members.is_empty() {
            return;
        }
        let found: Vec<&&TagOutcome> = members.iter().filter(|t| t.found).collect();
        let corners = corner_errors(&found);
        out.push(Bin {
            quantity: q,
            label,
            lo,
            hi,
            name,
            labelled: members.len(),
            found: found.len(),
            recall: Some(found.len() as f64 / members.len() as f64),
            corner_rmse_px: rms(&corners),
        });
    };
    if q.is_named() {
        let mut names: Vec<String> = scope
            .iter()
            .map(|t| {
                t.context
                    .lighting
                    .clone()
                    .unwrap_or_else(|| "unknown".into())
            })
            .collect();
        names.sort();
        names.dedup();
        for n in names {
            let members = scope
                .iter()
                .copied()
                .filter(|t| t.context.lighting.as_deref().unwrap_or("unknown") == n)
                .collect();
            push(n.clone(), None, None, Some(n), members);
        }
        return out;
    }
    let Some((_, edges)) = DEFAULT_EDGES.iter().find(|(e, _)| *e == q) else {
        // The swept value: a bin per value.
        let mut values: Vec<f64> = scope.iter().filter_map(|t| t.number(q)).collect();
        values.sort_by(f64::total_cmp);
        values.dedup();
        for v in values {
            let members = scope
                .iter()
                .copied()
                .filter(|t| t.number(q) == Some(v))
                .collect();
            push(format!("{v}"), Some(v), None, None, members);
        }
        return out;
    };
    let single_top = q == Quantity::VisibleFraction;
    for (k, &lo) in edges.iter().enumerate() {
        let hi = edges.get(k + 1).copied();
        let inside = |v: f64| v >= lo && hi.is_none_or(|hi| v < hi);
        let members = scope
            .iter()
            .copied()
            .filter(|t| t.number(q).is_some_and(inside))
            .collect();
        let label = match hi {
            Some(hi) => format!("[{lo}, {hi})"),
            None if single_top => format!("{lo}"),
            None => format!(">= {lo}"),
        };
        push(label, Some(lo), hi, None, members);
    }
    out
}
