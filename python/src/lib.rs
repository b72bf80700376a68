//! `swarmcam` for Python: the renderer, the detection core and datasets as numpy arrays, in the
//! user's own process. A thin front end over `swarmcam-app`, as the command line is: the same
//! shots, labels and dataset frames, byte for byte. The GIL is released while rendering and
//! detecting; an error raises the Python exception that fits it with the line the command
//! line prints.

use std::path::{Path, PathBuf};
use std::sync::Mutex;

use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::exceptions::{PyFileNotFoundError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;

use swarmcam_app::{frame, Error};
use swarmcam_core::dataset::{DatasetConfig, DatasetFile};
use swarmcam_core::detect::{Detector, DetectorConfig};
use swarmcam_core::gray::GrayImage;
use swarmcam_core::map::{self, MapModel, Observation};
use swarmcam_core::scene::Lighting;
use swarmcam_core::{CameraModel, Pose2, Scene, SceneFile};
mod dataset;
mod detectors;
mod frame_py;

use frame_py::{rgb_array, Frame, Rendered};

use swarmcam_renderer::{
    assets, Gpu, GpuScene, RenderError, RenderTarget, Renderer, Shot, ShotSpec, VIEWS_A_SUBMISSION,
};

/// An error as the Python exception that fits it, with the one line the command line prints:
/// a missing file `FileNotFoundError`, no usable GPU adapter `RuntimeError`, anything else a
/// user gave `ValueError`.
fn py_err(e: impl Into<Error>) -> PyErr {
    let e: Error = e.into();
    let message = swarmcam_core::error::compact_numbers(&e.to_string());
    let not_found = |r: &std::io::Error| r.kind() == std::io::ErrorKind::NotFound;
    match &e {
        Error::Core(swarmcam_core::Error::Io { reason, .. })
        | Error::Render(RenderError::Core(swarmcam_core::Error::Io { reason, .. }))
            if not_found(reason) =>
        {
            PyFileNotFoundError::new_err(message)
        }
        Error::Io { reason, .. } if not_found(reason) => PyFileNotFoundError::new_err(message),
        Error::Render(RenderError::AssetMissing { .. }) => PyFileNotFoundError::new_err(message),
        Error::Render(
            RenderError::NoAdapter
            | RenderError::AdapterNotFound { .. }
            | RenderError::Device { .. },
        ) => PyRuntimeError::new_err(message),
        Error::Render(RenderError::Gpu(_)) => PyRuntimeError::new_err(message),
        _ => PyValueError::new_err(message),
    }
}

/// A `ValueError` naming `key`.
fn bad(key: &str, value: impl std::fmt::Display, hint: &str) -> PyErr {
    PyValueError::new_err(format!("{key} {value}: {hint}"))
}

/// JSON text as Python objects, through Python's own `json` (so dicts, lists, floats and
/// `inf` come out as `json.loads` of the command line's files gives them).
fn json_to_py<'py>(py: Python<'py>, json: &[u8]) -> PyResult<Bound<'py, PyAny>> {
    let text = std::str::from_utf8(json).map_err(|e| PyValueError::new_err(e.to_string()))?;
    py.import("json")?.call_method1("loads", (text,))
}

/// A value serialised to JSON and loaded as Python objects.
fn to_py<'py>(py: Python<'py>, v: &impl serde::Serialize) -> PyResult<Bound<'py, PyAny>> {
    let json = serde_json::to_vec(v).map_err(|e| PyValueError::new_err(e.to_string()))?;
    json_to_py(py, &json)
}

/// A TOML source as the API takes it: `None`, the path of a file, or the TOML text itself.
enum Source {
    Default,
    File(PathBuf),
    Text(String),
}

impl Source {
    /// A string is a file when one exists there or it looks like a path (no `=` or `[`);
    /// TOML text otherwise.
    fn of(arg: Option<String>) -> Source {
        match arg {
            None => Source::Default,
            Some(s) if Path::new(&s).exists() || !(s.contains('=') || s.contains('[')) => {
                Source::File(PathBuf::from(s))
            }
            Some(s) => Source::Text(s),
        }
    }

    fn scene(&self) -> PyResult<Scene> {
        match self {
            Source::Default => Ok(Scene::default_arena()),
            Source::File(p) => Scene::from_file(p).map_err(py_err),
            Source::Text(t) => SceneFile::from_toml(t, Path::new("scene"))
                .and_then(|f| f.validate("scene"))
                .map_err(py_err),
        }
    }

    fn dataset(&self) -> PyResult<DatasetConfig> {
        let (file, ctx) = match self {
            Source::Default => (
                DatasetFile::default(),
                "built-in dataset config".to_string(),
            ),
            Source::File(p) => (
                DatasetFile::from_file(p).map_err(py_err)?,
                p.display().to_string(),
            ),
            Source::Text(t) => (
                DatasetFile::from_toml(t, Path::new("config")).map_err(py_err)?,
                "config".to_string(),
            ),
        };
        file.validate(&ctx).map_err(py_err)
    }
}

/// A camera preset name or `camera_info` YAML path.
fn camera(name: &str) -> PyResult<CameraModel> {
    CameraModel::from_name_or_file(name).map_err(py_err)
}

/// The renderer's state: the device, the scene on it (with the lighting it was uploaded with)
/// and the camera's target.
struct State {
    renderer: Renderer,
    scene: Scene,
    lit: Option<Lighting>,
    gpu_scene: GpuScene,
    camera: CameraModel,
    target: RenderTarget,
}

/// A shot as `render` takes it, with the scene's lighting preset.
struct Ask {
    pose: Pose2,
    spec: ShotSpec,
    lighting: Option<Lighting>,
    exr: bool,
}

impl State {
    fn render(&mut self, ask: &Ask) -> Result<Rendered, Error> {
        let mut one = self.render_many(std::slice::from_ref(ask))?;
        one.pop()
            .ok_or_else(|| RenderError::Gpu("a frame went missing".into()).into())
    }

    /// Renders `asks` (of one lighting) through the target in one submission
    /// (`Renderer::render_many`), each with its labels.
    fn render_many(&mut self, asks: &[Ask]) -> Result<Vec<Rendered>, Error> {
        let Some(lighting) = asks.first().map(|a| a.lighting) else {
            return Ok(Vec::new());
        };
        if lighting != self.lit {
            let mut scene = self.scene.clone();
            if let Some(l) = lighting {
                scene.set_lighting(l);
            }
            self.gpu_scene = self.renderer.upload_scene(&scene)?;
            self.lit = lighting;
        }
        let scene = &self.gpu_scene.scene;
        let shots = asks
            .iter()
            .map(|ask| {
                let mut shot = Shot::from_spec(scene, &self.camera, ask.pose, &ask.spec)?;
                shot.ids = true;
                shot.hdr = ask.exr;
                Ok(shot)
            })
            .collect::<Result<Vec<Shot>, Error>>()?;
        let views: Vec<_> = shots.iter().map(|s| (&self.gpu_scene, s)).collect();
        let frames = self.renderer.render_many(&self.target, &views)?;
        frames
            .into_iter()
            .zip(&shots)
            .map(|(f, shot)| {
                let labels =
                    frame::labels(self.renderer.adapter_name(), scene, &self.camera, shot, &f)?;
                Ok(Rendered {
                    frame: f,
                    labels_json: frame::labels_json(&labels)?,
                })
            })
            .collect()
    }
}

/// Renders what the Swarmie's camera sees.
///
/// Args:
///     scene: None for the built-in default arena, the path of a TOML scene file, or the TOML
///         text itself.
///     camera: a camera preset (`"swarmie"`, `"swarmie-rgb"`, `"gazebo"`) or a ROS
///         camera_info YAML path.
///     adapter: use the Vulkan adapter whose name contains this (default: a GPU if there is
///         one, else lavapipe).
///
/// Raises:
///     FileNotFoundError: a scene or camera file that does not exist.
///     ValueError: a scene or camera file that is not valid (the line names the key).
///     RuntimeError: no Vulkan adapter.
#[pyclass(module = "swarmcam", name = "Renderer")]
struct PyRenderer {
    state: Mutex<State>,
}

/// Parses the `lighting` argument.
fn lighting(name: Option<&str>) -> PyResult<Option<Lighting>> {
    name.map(|n| Lighting::from_name(n).map_err(py_err))
        .transpose()
}

/// The settings `render` and `render_many` share, checked once, for a pose still to come.
#[allow(clippy::too_many_arguments)]
fn ask(
    speed_mps: f64,
    turn_degps: f64,
    lighting_name: Option<&str>,
    exposure_ms: Option<f64>,
    min_exposure_ms: Option<f64>,
    polarizer: bool,
    exr: bool,
    jpeg_quality: Option<u8>,
    rolling_shutter_ms: f64,
) -> PyResult<Ask> {
    Ok(Ask {
        pose: Pose2::new_deg(0.0, 0.0, 0.0),
        spec: ShotSpec {
            polarizer,
            speed_mps,
            turn_degps,
            exposure_ms,
            min_exposure_ms,
            rolling_shutter_ms,
            jpeg_quality,
            ..ShotSpec::default()
        },
        lighting: lighting(lighting_name)?,
        exr,
    })
}

impl Ask {
    /// These settings from `pose` (x_m, y_m, heading_deg) with noise seed `seed`.
    fn at(&self, pose: (f64, f64, f64), seed: u64) -> PyResult<Ask> {
        let (x, y, heading) = pose;
        if ![x, y, heading].iter().all(|v| v.is_finite()) || x.abs() > 1e4 || y.abs() > 1e4 {
            return Err(bad(
                "pose",
                format!("({x}, {y}, {heading})"),
                "give finite x_m, y_m (within 10 km of the origin) and heading_deg",
            ));
        }
        Ok(Ask {
            pose: Pose2::new_deg(x, y, heading),
            spec: ShotSpec {
                seed,
                ..self.spec.clone()
            },
            lighting: self.lighting,
            exr: self.exr,
        })
    }
}

#[pymethods]
impl PyRenderer {
    #[new]
    #[pyo3(signature = (scene=None, camera="swarmie", adapter=None))]
    fn new(
        py: Python<'_>,
        scene: Option<String>,
        camera: &str,
        adapter: Option<String>,
    ) -> PyResult<Self> {
        let scene = Source::of(scene).scene()?;
        let cam = crate::camera(camera)?;
        let state = py
            .detach(|| -> Result<State, Error> {
                let gpu = Gpu::new(adapter.as_deref())?;
                let renderer = Renderer::new(&gpu, &assets::default_dir())?;
                let gpu_scene = renderer.upload_scene(&scene)?;
                let target = renderer.target(&cam)?;
                Ok(State {
                    renderer,
                    scene,
                    lit: None,
                    gpu_scene,
                    camera: cam,
                    target,
                })
            })
            .map_err(py_err)?;
        Ok(PyRenderer {
            state: Mutex::new(state),
        })
    }

    /// The Vulkan adapter it renders with.
    #[getter]
    fn adapter(&self) -> String {
        self.lock().renderer.adapter_name().to_string()
    }

    /// Renders one frame from `pose`.
    ///
    /// Args:
    ///     pose: the rover's base link (x_m, y_m, heading_deg): metres in the arena frame,
    ///         degrees counter-clockwise from +x.
    ///     speed_mps: forward speed during the exposure, m/s (motion blur).
    ///     turn_degps: turn rate during the exposure, deg/s counter-clockwise (motion blur).
    ///     lighting: None for the scene's light, or a preset replacing it: "indoor",
    ///         "overcast", "midday-sun".
    ///     exposure_ms: a fixed exposure, ms; None for the sensor's auto-exposure.
    ///     min_exposure_ms: the shortest exposure the auto-exposure chooses, ms; None for the
    ///         camera's own (the webcam's 0.7 ms, fitted to the report's Fig. 7; one row,
    ///         0.065 ms, is the sensor's floor).
    ///     polarizer: a linear polariser in front of the lens.
    ///     seed: seed of the sensor noise (the same seed gives the same bytes).
    ///     exr: also return the linear radiance (`Frame.radiance`).
    ///     jpeg_quality: compress as the webcam's MJPEG stream does, 1 to 100; None: raw.
    ///     rolling_shutter_ms: read-out time from the top row to the bottom, ms; 0: global.
    ///
    /// Returns:
    ///     Frame: `image` (rows, cols, 3) uint8, `range` (rows, cols) float32 metres, `ids`
    ///     (rows, cols) uint32, `radiance` (rows, cols, 3) float32 cd/m^2 or None, `labels`
    ///     (dict, as `swarmcam render --labels`).
    ///
    /// Raises:
    ///     ValueError: a value out of range (the message names it and what would do).
    #[pyo3(signature = (pose, speed_mps=0.0, turn_degps=0.0, lighting=None, exposure_ms=None,
        min_exposure_ms=None, polarizer=false, seed=0, exr=false, jpeg_quality=None,
        rolling_shutter_ms=0.0))]
    #[allow(clippy::too_many_arguments)]
    fn render(
        &self,
        py: Python<'_>,
        pose: (f64, f64, f64),
        speed_mps: f64,
        turn_degps: f64,
        lighting: Option<&str>,
        exposure_ms: Option<f64>,
        min_exposure_ms: Option<f64>,
        polarizer: bool,
        seed: u64,
        exr: bool,
        jpeg_quality: Option<u8>,
        rolling_shutter_ms: f64,
    ) -> PyResult<Frame> {
        let a = ask(
            speed_mps,
            turn_degps,
            lighting,
            exposure_ms,
            min_exposure_ms,
            polarizer,
            exr,
            jpeg_quality,
            rolling_shutter_ms,
        )?
        .at(pose, seed)?;
        let rendered = py.detach(|| self.lock().render(&a)).map_err(py_err)?;
        rendered.into_py(py)
    }

    /// Renders one frame from each of `poses` with the same settings, in one call (a list of
    /// Frames, each equal to `render` of its pose and seed). Takes the keyword arguments of
    /// `render`; `seed` is the first frame's, the next frames' seed + 1, + 2, ... All settings
    /// are checked before any frame is rendered.
    #[pyo3(signature = (poses, speed_mps=0.0, turn_degps=0.0, lighting=None, exposure_ms=None,
        min_exposure_ms=None, polarizer=false, seed=0, exr=false, jpeg_quality=None,
        rolling_shutter_ms=0.0))]
    #[allow(clippy::too_many_arguments)]
    fn render_many(
        &self,
        py: Python<'_>,
        poses: Vec<(f64, f64, f64)>,
        speed_mps: f64,
        turn_degps: f64,
        lighting: Option<&str>,
        exposure_ms: Option<f64>,
        min_exposure_ms: Option<f64>,
        polarizer: bool,
        seed: u64,
        exr: bool,
        jpeg_quality: Option<u8>,
        rolling_shutter_ms: f64,
    ) -> PyResult<Vec<Frame>> {
        let settings = ask(
            speed_mps,
            turn_degps,
            lighting,
            exposure_ms,
            min_exposure_ms,
            polarizer,
            exr,
            jpeg_quality,
            rolling_shutter_ms,
        )?;
        let asks = poses
            .iter()
            .enumerate()
            .map(|(k, &pose)| settings.at(pose, seed.wrapping_add(k as u64)))
            .collect::<PyResult<Vec<Ask>>>()?;
        // A submission of views at a time (`Renderer::render_many`), each batch's frames
        // converted while their data is warm.
        let mut frames = Vec::with_capacity(asks.len());
        for batch in asks.chunks(VIEWS_A_SUBMISSION) {
            let rendered = py
                .detach(|| self.lock().render_many(batch))
                .map_err(py_err)?;
            for r in rendered {
                frames.push(r.into_py(py)?);
            }
        }
        Ok(frames)
    }
}

impl PyRenderer {
    /// The state; a call that panicked part-way leaves it usable (the GPU work is whole).
    fn lock(&self) -> std::sync::MutexGuard<'_, State> {
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }
}

/// Every tag36h11 tag the detection core finds in `image`, as `swarmcam detect --json`'s
/// `detections`: a list of dicts with `id`, `hamming`, `decision_margin`, `center_px`,
/// `corners_px` (AprilTag's order and pixel convention) and `homography`.
///
/// Args:
///     image: a (rows, cols, 3) RGB or (rows, cols) grey uint8 array.
#[pyfunction]
fn detect<'py>(py: Python<'py>, image: PyReadonlyArrayDyn<'py, u8>) -> PyResult<Bound<'py, PyAny>> {
    let shape = image.shape().to_vec();
    let data = image
        .as_slice()
        .map(<[u8]>::to_vec)
        .unwrap_or_else(|_| image.as_array().iter().copied().collect());
    let found = py
        .detach(|| -> Result<_, Error> {
            let gray = gray_of("detect", &shape, data)?;
            Ok(Detector::new(&DetectorConfig::default())?.detect(&gray))
        })
        .map_err(py_err)?;
    // Through a JSON value, as `swarmcam detect --json` writes them (f32 fields widened).
    let value = serde_json::to_value(&found).map_err(|e| PyValueError::new_err(e.to_string()))?;
    to_py(py, &value)
}

/// The grey image of `image`, from a (rows, cols, 3) RGB or (rows, cols) grey uint8 array.
fn gray_of(op: &str, shape: &[usize], data: Vec<u8>) -> Result<GrayImage, Error> {
    Ok(match shape[..] {
        [h, w, 3] => GrayImage::from_rgb(w as u32, h as u32, &data)?,
        [h, w] => GrayImage::new(w as u32, h as u32, data)?,
        _ => {
            return Err(Error::Core(swarmcam_core::Error::invalid(
                op,
                "image",
                format!("{shape:?}"),
                "give a (rows, cols, 3) RGB or (rows, cols) grey uint8 array",
            )))
        }
    })
}

/// The image deblurred from the rover's known motion during the exposure
/// (`swarmcam_core::deblur`: per tile, the camera model's blur path, a Wiener filter), as a
/// (rows, cols) grey uint8 array: what `swarmcam detect --deblur` detects on.
///
/// Args:
///     image: a (rows, cols, 3) RGB or (rows, cols) grey uint8 array of the camera's size.
///     exposure_ms: the exposure (a frame's labels give it as `shot.exposure_s`).
///     speed_mps: forward speed during the exposure.
///     turn_degps: turn rate, counter-clockwise.
///     camera: the camera that took it: a preset name or a camera_info YAML path.
///     nsr: the Wiener filter's noise-to-signal ratio (default: the image's noise over a
///         tag's contrast, plus 0.003).
#[pyfunction]
#[pyo3(signature = (image, exposure_ms, speed_mps=0.0, turn_degps=0.0, camera="swarmie", nsr=None))]
fn deblur<'py>(
    py: Python<'py>,
    image: PyReadonlyArrayDyn<'py, u8>,
    exposure_ms: f64,
    speed_mps: f64,
    turn_degps: f64,
    camera: &str,
    nsr: Option<f64>,
) -> PyResult<Bound<'py, PyArray2<u8>>> {
    use swarmcam_core::deblur::{DeblurSettings, Deblurrer};
    let shape = image.shape().to_vec();
    let data = image
        .as_slice()
        .map(<[u8]>::to_vec)
        .unwrap_or_else(|_| image.as_array().iter().copied().collect());
    let cam = crate::camera(camera)?;
    let sharp = py
        .detach(|| -> Result<_, Error> {
            let gray = gray_of("deblur", &shape, data)?;
            let settings = DeblurSettings {
                motion: swarmcam_core::motion::Motion::new(speed_mps, turn_degps)?,
                exposure_s: exposure_ms / 1e3,
                nsr,
            };
            Ok(Deblurrer::new(&cam).deblur(&gray, &settings)?)
        })
        .map_err(py_err)?;
    let (w, h) = (sharp.width() as usize, sharp.height() as usize);
    let arr = Array2::from_shape_vec((h, w), sharp.data().to_vec())
        .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    Ok(arr.into_pyarray(py))
}

/// A camera's ROS `sensor_msgs/CameraInfo` fields (`height`, `width`, `distortion_model`, `D`,
/// `K`, `R`, `P`, `binning_x`, `binning_y`, `roi`) as a dict.
///
/// Args:
///     camera: a preset name (`"swarmie"`, `"swarmie-rgb"`, `"gazebo"`) or a camera_info
///         YAML path.
#[pyfunction]
#[pyo3(signature = (camera="swarmie"))]
fn camera_info<'py>(py: Python<'py>, camera: &str) -> PyResult<Bound<'py, PyAny>> {
    let cam = crate::camera(camera)?;
    to_py(py, &swarmcam_sim_bridge::bridge::camera_info(&cam))
}

/// A pixel to the ground, as `swarmcam map --json`: `{"model", "pixel": {"row", "col"},
/// "robot": {"x_m", "y_m"}, "world": {"x_m", "y_m"}}`.
///
/// Args:
///     row, col: the pixel, from the top and the left, AprilTag convention (centres at +0.5).
///     model: "camera" (the inverse of the real camera model) or "paper" (the report's
///         equations 9-12).
///     pose: the rover (x_m, y_m, heading_deg) for the world position.
///     camera: a preset name or camera_info YAML path.
///     height_m: the height above the ground of the point seen (camera model only).
#[pyfunction]
#[pyo3(signature = (row, col, model="camera", pose=(0.0, 0.0, 0.0), camera="swarmie", height_m=0.0))]
fn map_pixel<'py>(
    py: Python<'py>,
    row: f64,
    col: f64,
    model: &str,
    pose: (f64, f64, f64),
    camera: &str,
    height_m: f64,
) -> PyResult<Bound<'py, PyAny>> {
    let model: MapModel = serde_json::from_value(serde_json::Value::String(model.into()))
        .map_err(|_| bad("model", model, "use \"camera\" or \"paper\""))?;
    let cam = crate::camera(camera)?;
    if !(height_m.is_finite() && height_m >= 0.0) {
        return Err(bad(
            "height_m",
            height_m,
            "use a height of 0 or more metres",
        ));
    }
    let pose = Pose2::new_deg(pose.0, pose.1, pose.2);
    let mapper = model.mapper(&cam);
    let obs = Observation {
        pixel: glam_pixel(row, col),
        height_m,
        corners_px: None,
    };
    let r = mapper
        .robot_point(&obs)
        .map_err(|e| PyValueError::new_err(format!("pixel ({row}, {col}): {e}")))?;
    let w = map::world_point(&pose, &cam, r);
    to_py(
        py,
        &serde_json::json!({
            "model": mapper.name(),
            "pixel": {"row": row, "col": col},
            "robot": {"x_m": r.x, "y_m": r.y},
            "world": {"x_m": w.x, "y_m": w.y},
        }),
    )
}

/// A pixel (row, col) as image coordinates (x right, y down).
fn glam_pixel(row: f64, col: f64) -> glam::DVec2 {
    glam::DVec2::new(col, row)
}

/// The extension module; `swarmcam/__init__.py` re-exports it.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    // Before the first renderer: Vulkan's loader complains once per instance without it.
    swarmcam_renderer::device::ensure_runtime_dir();
    m.add_class::<PyRenderer>()?;
    m.add_class::<Frame>()?;
    m.add_class::<dataset::Dataset>()?;
    m.add_function(wrap_pyfunction!(detect, m)?)?;
    m.add_function(wrap_pyfunction!(deblur, m)?)?;
    m.add_function(wrap_pyfunction!(camera_info, m)?)?;
    m.add_function(wrap_pyfunction!(map_pixel, m)?)?;
    m.add_function(wrap_pyfunction!(detectors::sweep, m)?)?;
    m.add_function(wrap_pyfunction!(detectors::score, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
