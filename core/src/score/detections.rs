//! One detection as a detector writes it: a line of the JSON-lines detections file that
//! `swarmcam score` reads, or one element of a detector command's reply (docs/detectors.md).
//! Kept here, beside the scoring and without a GPU, so that its fuzz target builds alone.

use glam::{DMat3, DQuat, DVec3};
use serde::Deserialize;

use super::{DetectedPose, ScoredDetection};

/// A pose as a detection line gives it.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PoseLine {
    #[serde(rename = "R")]
    r: Option<[[f64; 3]; 3]>,
    rvec: Option<[f64; 3]>,
    t_m: [f64; 3],
}

/// One line of a detections file.
#[derive(Deserialize)]
struct DetectionLine {
    image: Option<String>,
    frame: Option<u64>,
    id: u32,
    corners_px: [[f64; 2]; 4],
    family: Option<String>,
    pose_camera: Option<PoseLine>,
    score: Option<f64>,
}

/// A detection as one line of a detections file (or one element of a detector command's
/// reply) gives it: the frame it names (image file name or index) and the detection, its
/// corners moved from the detector's pixel convention (pixel centres at `pixel_centre`) to the
/// labels' (at 0.5). The error names the field and what is wrong, without the line.
pub fn parse_detection<'de>(
    de: impl serde::Deserializer<'de>,
    pixel_centre: f64,
) -> std::result::Result<(Option<String>, Option<u64>, ScoredDetection), String> {
    // The field's path and serde's message quote the line's keys and values, decoded: a key
    // holding an escaped newline would split the one line (fuzz target `detections_jsonl`).
    let d: DetectionLine = serde_path_to_error::deserialize(de).map_err(|e| {
        let field = e.path().to_string();
        let inner = e.into_inner();
        crate::error::shown(&if field == "." {
            format!("{inner} (each detection is one object: {{\"image\": ..., \"id\": ..., \"corners_px\": [[x, y] x 4]}})")
        } else {
            format!("`{field}`: {inner}")
        })
    })?;
    if d.corners_px.iter().flatten().any(|v| !v.is_finite()) {
        return Err("`corners_px`: every coordinate must be a finite number".into());
    }
    let pose_camera = d
        .pose_camera
        .map(|p| pose(&p))
        .transpose()
        .map_err(|m| format!("`pose_camera`: {m}"))?;
    let shift = 0.5 - pixel_centre;
    let det = ScoredDetection {
        id: d.id,
        corners_px: d.corners_px.map(|c| [c[0] + shift, c[1] + shift]),
        family: d.family,
        pose_camera,
        score: d.score,
    };
    Ok((d.image, d.frame, det))
}

/// [`parse_detection`] of one line of a detections file: the line must hold one JSON object
/// and nothing after it (two detections on a line would otherwise lose the second).
pub fn parse_detection_line(
    line: &str,
    pixel_centre: f64,
) -> std::result::Result<(Option<String>, Option<u64>, ScoredDetection), String> {
    let mut de = serde_json::Deserializer::from_str(line);
    let parsed = parse_detection(&mut de, pixel_centre)?;
    de.end()
        .map_err(|e| format!("{e} after the detection: write one detection a line"))?;
    Ok(parsed)
}

/// A pose line's rotation (R, or the Rodrigues vector) and translation, checked.
fn pose(p: &PoseLine) -> std::result::Result<DetectedPose, String> {
    let r = match (p.r, p.rvec) {
        (Some(r), _) => DMat3::from_cols_array_2d(&r).transpose(),
        (None, Some(v)) => {
            let v = DVec3::from(v);
            if v.length() < 1e-15 {
                DMat3::IDENTITY
            } else {
                DMat3::from_quat(DQuat::from_scaled_axis(v))
            }
        }
        (None, None) => return Err("give `R` (3 x 3, row-major) or `rvec` (Rodrigues)".into()),
    };
    let t_m = DVec3::from(p.t_m);
    let finite = r.to_cols_array().iter().all(|v| v.is_finite()) && t_m.is_finite();
    if !finite {
        return Err("every number must be finite".into());
    }
    let orthonormal = (r.transpose() * r - DMat3::IDENTITY)
        .to_cols_array()
        .iter()
        .all(|v| v.abs() < 1e-3)
        && r.determinant() > 0.0;
    if !orthonormal {
        return Err("`R` is not a rotation (orthonormal, determinant 1, to 1e-3)".into());
    }
    Ok(DetectedPose { r, t_m })
}
