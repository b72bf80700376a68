//! `swarmcam.sweep` with a Python callable as a second detector, and `swarmcam.score`: any
//! detector against the labels (issue 42), as the command line's `sweep --detector-cmd` and
//! `score`.

use std::path::PathBuf;

use numpy::ndarray::Array3;
use numpy::IntoPyArray;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString};

use swarmcam_app::detector::{ExternalDetector, FrameImage};
use swarmcam_app::score::{parse_detection, Detections, DetectorOutput, Score};
use swarmcam_app::sweep::{Param, Sweep};
use swarmcam_app::Error;
use swarmcam_core::score::{Positives, Requirement, ScoredDetection};

use crate::{py_err, to_py};

/// A Python callable as a detector: it takes the frame as a (rows, cols, 3) uint8 RGB array
/// and returns a list of detection dicts (docs/detectors.md; `image` and `frame` not needed).
struct Callable {
    f: Py<PyAny>,
    name: String,
    pixel_centre: f64,
    /// The exception it raised, raised again when the sweep stops.
    raised: Option<PyErr>,
}

impl Callable {
    fn call(&self, py: Python<'_>, frame: &FrameImage<'_>) -> PyResult<Vec<serde_json::Value>> {
        let (w, h) = (frame.width as usize, frame.height as usize);
        let a = Array3::from_shape_vec((h, w, 3), frame.rgb.to_vec())
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        let found = self.f.bind(py).call1((a.into_pyarray(py),))?;
        let text: String = py
            .import("json")?
            .call_method1("dumps", (found,))?
            .extract()?;
        match serde_json::from_str(&text) {
            Ok(serde_json::Value::Array(items)) => Ok(items),
            _ => Err(PyValueError::new_err(format!(
                "detector {}: it returned {}, not a list of detection dicts",
                self.name,
                text.chars().take(80).collect::<String>()
            ))),
        }
    }
}

impl ExternalDetector for Callable {
    fn name(&self) -> &str {
        &self.name
    }

    fn detect(&mut self, frame: &FrameImage<'_>) -> swarmcam_app::Result<Vec<ScoredDetection>> {
        let items = Python::attach(|py| self.call(py, frame));
        let items = items.map_err(|e| {
            let message = format!("detector {}: {e}", self.name);
            self.raised = Some(e);
            Error::ExternalDetector(message)
        })?;
        items
            .iter()
            .enumerate()
            .map(|(k, v)| {
                parse_detection(v, self.pixel_centre)
                    .map(|(_, _, d)| d)
                    .map_err(|m| {
                        let message = format!(
                            "detector {}: frame {}, detection {}: {m}",
                            self.name,
                            frame.index,
                            k + 1
                        );
                        self.raised = Some(PyValueError::new_err(message.clone()));
                        Error::ExternalDetector(message)
                    })
            })
            .collect()
    }
}

/// `sweep(param, values, ...)`: how detection degrades as one condition changes, over many
/// rendered frames, as `swarmcam sweep --json` reports it (`{"adapter": ..., "points": [...]}`),
/// with `detector` (a callable taking an RGB array and returning detection dicts) read on every
/// frame beside the detection core: each point's `external`.
///
/// Args:
///     param: `speed`, `turn`, `exposure`, `min-exposure`, `sun-elevation`, `sun-bearing` or
///         `distance`.
///     values: its values.
///     frames: frames a value.
///     seed: seed of poses, layouts and noise.
///     speed_mps, turn_degps, exposure_ms: the motion and exposure where not swept.
///     lighting: `indoor`, `overcast` or `midday-sun`.
///     camera: a preset name or camera_info file.
///     detector: the callable, or None.
///     detector_name: its name in the points.
///     pixel_centre: where its corners put pixel centres, 0.5 (AprilTag's) or 0 (OpenCV's).
///     frames_out: also keep every frame and its labels in this folder (`score` reads it).
#[pyfunction]
#[pyo3(signature = (param, values, *, frames=20, seed=0, speed_mps=0.0, turn_degps=0.0,
    exposure_ms=None, lighting="indoor", camera="swarmie", detector=None,
    detector_name="callable", pixel_centre=0.5, frames_out=None))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn sweep<'py>(
    py: Python<'py>,
    param: &str,
    values: Vec<f64>,
    frames: u32,
    seed: u64,
    speed_mps: f64,
    turn_degps: f64,
    exposure_ms: Option<f64>,
    lighting: &str,
    camera: &str,
    detector: Option<Py<PyAny>>,
    detector_name: &str,
    pixel_centre: f64,
    frames_out: Option<PathBuf>,
) -> PyResult<Bound<'py, PyAny>> {
    if pixel_centre != 0.0 && pixel_centre != 0.5 {
        return Err(PyValueError::new_err(format!(
            "pixel_centre {pixel_centre}: use 0.5 (AprilTag's convention, the labels') or 0 (OpenCV's)"
        )));
    }
    let s = Sweep {
        frames,
        seed,
        speed_mps,
        turn_degps,
        exposure_ms,
        lighting: crate::lighting(Some(lighting))?
            .unwrap_or(swarmcam_core::scene::Lighting::Indoor),
        frames_out,
        ..Sweep::new(
            Param::from_name(param).map_err(py_err)?,
            values,
            crate::camera(camera)?,
        )
    };
    let mut callable = detector.map(|f| Callable {
        f,
        name: detector_name.to_string(),
        pixel_centre,
        raised: None,
    });
    let result = py.detach(|| {
        let external = callable.as_mut().map(|c| c as &mut dyn ExternalDetector);
        s.run_with(None, external)
    });
    let result = match result {
        Ok(r) => r,
        Err(e) => return Err(callable.and_then(|c| c.raised).unwrap_or_else(|| py_err(e))),
    };
    let v = serde_json::json!({
        "param": s.param.name(),
        "adapter": result.adapter,
        "points": result.points,
    });
    to_py(py, &v)
}

/// The detections argument of `score` as the detectors to score: a path (named by its stem),
/// a dict of names to paths or to lists of detection dicts, or one list of detection dicts
/// (named `detections`).
fn detector_outputs(py: Python<'_>, d: &Bound<'_, PyAny>) -> PyResult<Vec<DetectorOutput>> {
    let values = |v: &Bound<'_, PyAny>| -> PyResult<Detections> {
        let text: String = py.import("json")?.call_method1("dumps", (v,))?.extract()?;
        let items: Vec<serde_json::Value> = serde_json::from_str(&text)
            .map_err(|e| PyValueError::new_err(format!("detections: {e}")))?;
        Ok(Detections::Values(items))
    };
    let one = |name: String, v: &Bound<'_, PyAny>| -> PyResult<DetectorOutput> {
        let detections = if v.is_instance_of::<PyList>() {
            values(v)?
        } else {
            Detections::File(v.extract::<PathBuf>()?)
        };
        Ok(DetectorOutput { name, detections })
    };
    if let Ok(dict) = d.cast::<PyDict>() {
        return dict
            .iter()
            .map(|(k, v)| one(k.extract::<String>()?, &v))
            .collect();
    }
    if d.is_instance_of::<PyList>() {
        return Ok(vec![one("detections".into(), d)?]);
    }
    if d.is_instance_of::<PyString>() || d.extract::<PathBuf>().is_ok() {
        let path: PathBuf = d.extract()?;
        let text = path.display().to_string();
        return Ok(vec![DetectorOutput::parse(&text)]);
    }
    Err(PyValueError::new_err(
        "detections: give a path, a list of detection dicts, or a dict of names to either",
    ))
}

/// `score(labels, detections, ...)`: any detector's output against a dataset's or a sweep's
/// labels, as `swarmcam score --json` reports it: recall, false detections, wrong ids, corner
/// and pose error, binned by blur, distance, size, visibility, light and exposure, and each
/// requirement's outcome (`requirements`; none raise).
///
/// Args:
///     labels: a dataset's folder or a sweep's `frames_out`.
///     detections: a detections file (JSON lines), a list of detection dicts, or a dict of
///         detector names to either.
///     pixel_centre: where the detectors put pixel centres, 0.5 (AprilTag's) or 0 (OpenCV's).
///     require: requirements such as `recall[blur_px<2]>=0.95`.
///     min_side_px, min_visible_fraction: which tags are scored (the sweep's 10 and 1).
#[pyfunction]
#[pyo3(signature = (labels, detections, *, pixel_centre=0.5, require=Vec::new(),
    min_side_px=swarmcam_core::labels::MIN_LABELLED_SIDE_PX, min_visible_fraction=1.0))]
pub(crate) fn score<'py>(
    py: Python<'py>,
    labels: PathBuf,
    detections: &Bound<'py, PyAny>,
    pixel_centre: f64,
    require: Vec<String>,
    min_side_px: f64,
    min_visible_fraction: f64,
) -> PyResult<Bound<'py, PyAny>> {
    let requirements = require
        .iter()
        .map(|r| Requirement::parse(r))
        .collect::<Result<Vec<_>, _>>()
        .map_err(py_err)?;
    let run = Score {
        labels,
        detectors: detector_outputs(py, detections)?,
        pixel_centre,
        positives: Positives {
            min_side_px,
            min_visible_fraction,
        },
        requirements,
    };
    let report = py.detach(|| run.run()).map_err(py_err)?;
    to_py(py, &report)
}
