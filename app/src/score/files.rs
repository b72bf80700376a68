//! The files `swarmcam score` reads: a folder of label files (a dataset's `labels/`, a sweep's
//! `--frames-out`) and a detector's JSON-lines detections (docs/detectors.md).

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use glam::{DMat3, DQuat, DVec3};
use serde::Deserialize;

use swarmcam_core::labels::FrameLabels;
use swarmcam_core::score::{DetectedPose, FrameContext, ScoredDetection};

use crate::error::{Error, Result};

/// One labelled frame.
#[derive(Clone, Debug)]
pub struct LabelledFrame {
    /// Its label file.
    pub file: PathBuf,
    /// Its index (the dataset's, or the sweep's count of frames).
    pub index: u64,
    /// Its image, relative to the folder the labels are in (as the label file names it).
    pub image: String,
    /// The labels.
    pub labels: FrameLabels,
    /// Its light, exposure and swept value.
    pub context: FrameContext,
    /// The sweep's parameter, for a sweep's frame.
    pub swept: Option<String>,
}

/// Where a label file names its frame.
#[derive(Deserialize)]
struct FrameRef {
    index: u64,
    image: String,
}

/// The scenario's lighting, in a dataset's label file.
#[derive(Deserialize)]
struct ScenarioRef {
    lighting: String,
}

/// The swept parameter and value, in a sweep's label file.
#[derive(Deserialize)]
struct SweepRef {
    param: String,
    value: f64,
}

/// A label file as `score` reads it: `render --labels`'s keys and where the frame is.
#[derive(Deserialize)]
struct LabelFile {
    #[serde(flatten)]
    labels: FrameLabels,
    frame: Option<FrameRef>,
    scenario: Option<ScenarioRef>,
    lighting: Option<String>,
    sweep: Option<SweepRef>,
}

/// The label files of `dir`: `dir/labels/*.json` for a dataset's folder, else `dir/*.json`
/// (a sweep's `--frames-out`, or a dataset's `labels/` itself), in index order.
pub fn read_labels(dir: &Path) -> Result<Vec<LabelledFrame>> {
    let folder = if dir.join("labels").is_dir() {
        dir.join("labels")
    } else {
        dir.to_path_buf()
    };
    let entries = std::fs::read_dir(&folder).map_err(Error::io("read", &folder))?;
    let mut paths = Vec::new();
    for e in entries {
        let p = e.map_err(Error::io("read", &folder))?.path();
        if p.extension().is_some_and(|x| x == "json") {
            paths.push(p);
        }
    }
    paths.sort();
    let mut frames = Vec::new();
    for p in paths {
        let text = std::fs::read_to_string(&p).map_err(Error::io("read", &p))?;
        let de = &mut serde_json::Deserializer::from_str(&text);
        let file: LabelFile = serde_path_to_error::deserialize(de).map_err(|e| Error::BadFile {
            path: p.clone(),
            message: format!("not a label file: {e} (score reads the labels of a dataset or of `sweep --frames-out`)"),
        })?;
        let Some(frame) = file.frame else {
            return Err(Error::BadFile {
                path: p,
                message: "no `frame` with the frame's `index` and `image`: score reads the labels of a dataset or of `sweep --frames-out`".into(),
            });
        };
        let lighting = file.lighting.or(file.scenario.map(|s| s.lighting));
        let (swept, value) = file.sweep.map(|s| (s.param, s.value)).unzip();
        frames.push(LabelledFrame {
            file: p,
            index: frame.index,
            image: frame.image,
            context: FrameContext {
                lighting,
                exposure_ms: file.labels.shot.exposure_s * 1e3,
                value,
            },
            swept,
            labels: file.labels,
        });
    }
    if frames.is_empty() {
        return Err(Error::Folder {
            path: folder,
            message: "no label files (*.json): give a dataset's folder or a sweep's --frames-out"
                .into(),
        });
    }
    frames.sort_by_key(|f| f.index);
    Ok(frames)
}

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

/// How detection lines name their frames: by image file name or by index.
pub struct FrameIndex {
    by_name: HashMap<String, Option<usize>>,
    by_index: HashMap<u64, usize>,
}

/// The file name of a path as a detector may write it (either separator).
fn file_name(image: &str) -> &str {
    image.rsplit(['/', '\\']).next().unwrap_or(image)
}

impl FrameIndex {
    /// The index of `frames`.
    pub fn of(frames: &[LabelledFrame]) -> Self {
        let mut by_name: HashMap<String, Option<usize>> = HashMap::new();
        for (k, f) in frames.iter().enumerate() {
            by_name
                .entry(file_name(&f.image).to_string())
                .and_modify(|v| *v = None)
                .or_insert(Some(k));
        }
        FrameIndex {
            by_name,
            by_index: frames
                .iter()
                .enumerate()
                .map(|(k, f)| (f.index, k))
                .collect(),
        }
    }
}

/// A detection as one line of a detections file (or one element of a detector command's
/// reply) gives it: the frame it names (image file name or index) and the detection, its
/// corners moved from the detector's pixel convention (pixel centres at `pixel_centre`) to the
/// labels' (at 0.5). The error names the field and what is wrong, without the line.
pub fn parse_detection<'de>(
    de: impl serde::Deserializer<'de>,
    pixel_centre: f64,
) -> std::result::Result<(Option<String>, Option<u64>, ScoredDetection), String> {
    let d: DetectionLine = serde_path_to_error::deserialize(de).map_err(|e| {
        let field = e.path().to_string();
        let inner = e.into_inner();
        if field == "." {
            format!("{inner} (each detection is one object: {{\"image\": ..., \"id\": ..., \"corners_px\": [[x, y] x 4]}})")
        } else {
            format!("`{field}`: {inner}")
        }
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

/// Where a detector's detections are: a JSON-lines file, or detection objects in memory
/// (Python's `swarmcam.score`).
#[derive(Clone, Debug, PartialEq)]
pub enum Detections {
    /// A JSON-lines file, a detection a line.
    File(PathBuf),
    /// Detection objects.
    Values(Vec<serde_json::Value>),
}

/// Gives a parsed detection to its frame's place in `out`.
fn place(
    out: &mut [Vec<ScoredDetection>],
    frames: &FrameIndex,
    parsed: std::result::Result<(Option<String>, Option<u64>, ScoredDetection), String>,
) -> std::result::Result<(), String> {
    let (image, frame, det) = parsed?;
    let k = match (&image, frame) {
        (Some(image), _) => match frames.by_name.get(file_name(image)) {
            Some(Some(k)) => *k,
            Some(None) => {
                return Err(format!(
                    "`image` {image:?} names several frames: give `frame`, the frame's index"
                ))
            }
            None => return Err(format!("`image` {image:?} is not a labelled frame")),
        },
        (None, Some(i)) => *frames
            .by_index
            .get(&i)
            .ok_or_else(|| format!("`frame` {i} is not a labelled frame"))?,
        (None, None) => {
            return Err("no `image` or `frame`: name the frame of each detection".into())
        }
    };
    out[k].push(det);
    Ok(())
}

/// The detections of `source` (docs/detectors.md), each given to its frame's place in
/// `frames` (`count` of them), in the labels' pixel convention ([`parse_detection`]).
pub fn read_detections(
    source: &Detections,
    frames: &FrameIndex,
    count: usize,
    pixel_centre: f64,
) -> Result<Vec<Vec<ScoredDetection>>> {
    let mut out = vec![Vec::new(); count];
    match source {
        Detections::File(path) => {
            let text = std::fs::read_to_string(path).map_err(Error::io("read", path))?;
            for (n, line) in text.lines().enumerate() {
                if line.trim().is_empty() {
                    continue;
                }
                let de = &mut serde_json::Deserializer::from_str(line);
                place(&mut out, frames, parse_detection(de, pixel_centre)).map_err(|message| {
                    Error::BadFile {
                        path: path.to_path_buf(),
                        message: format!("line {}: {message}", n + 1),
                    }
                })?;
            }
        }
        Detections::Values(values) => {
            for (k, v) in values.iter().enumerate() {
                place(&mut out, frames, parse_detection(v, pixel_centre)).map_err(|message| {
                    Error::ExternalDetector(format!("detections[{k}]: {message}"))
                })?;
            }
        }
    }
    Ok(out)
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
