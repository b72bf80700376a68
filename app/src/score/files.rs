//! The files `swarmcam score` reads: a folder of label files (a dataset's `labels/`, a sweep's
//! `--frames-out`) and a detector's JSON-lines detections (docs/detectors.md).

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use serde::Deserialize;

use swarmcam_core::labels::FrameLabels;
use swarmcam_core::score::{parse_detection, parse_detection_line, FrameContext, ScoredDetection};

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
                place(&mut out, frames, parse_detection_line(line, pixel_centre)).map_err(
                    |message| Error::BadFile {
                        path: path.to_path_buf(),
                        message: format!("line {}: {message}", n + 1),
                    },
                )?;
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
