//! `swarmcam.Frame`: one rendered frame as numpy arrays and a dict, and what a rendered shot
//! gives Python.

use numpy::ndarray::{Array2, Array3};
use numpy::{IntoPyArray, PyArray2, PyArray3, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;

use swarmcam_app::Error;

use crate::{json_to_py, py_err};

/// One rendered frame: the 8-bit image, the range and instance ids, the radiance (with
/// `exr=True`) and the labels, as numpy arrays and a dict.
#[pyclass(module = "swarmcam", frozen)]
pub(crate) struct Frame {
    /// The 8-bit sRGB image, (rows, columns, 3) uint8: the bytes `swarmcam render` writes.
    #[pyo3(get)]
    image: Py<PyArray3<u8>>,
    /// Range from the lens of the surface at each pixel centre, (rows, columns) float32
    /// metres; inf where nothing was hit.
    #[pyo3(get)]
    range: Py<PyArray2<f32>>,
    /// Instance id at each pixel centre, (rows, columns) uint32: (model + 1) << 24 | object
    /// index, 0 for nothing (the EXR's `id`).
    #[pyo3(get)]
    ids: Py<PyArray2<u32>>,
    /// Linear radiance before the sensor, (rows, columns, 3) float32 cd/m^2; None unless
    /// rendered with `exr=True`.
    #[pyo3(get)]
    radiance: Option<Py<PyArray3<f32>>>,
    /// The labels' JSON, made into a dict on first access (a caller who never reads them does
    /// not pay for the conversion).
    labels_json: Vec<u8>,
    labels_dict: std::sync::OnceLock<Py<PyAny>>,
}

#[pymethods]
impl Frame {
    /// The labels: exactly the JSON `swarmcam render --labels` writes, as a dict.
    #[getter]
    fn labels(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        if let Some(v) = self.labels_dict.get() {
            return Ok(v.clone_ref(py));
        }
        let v = json_to_py(py, &self.labels_json)?.unbind();
        Ok(self.labels_dict.get_or_init(|| v).clone_ref(py))
    }

    /// The frame with its labels drawn on it, as `swarmcam render --overlay` draws them: each
    /// tag's quad green where the detection core read it and red where not, its first corner
    /// dotted, hidden corners crossed, id and visible fraction; other rovers' boxes and masks;
    /// the legend in a band below. A (rows * scale + band, columns * scale, 3) uint8 array.
    ///
    /// Args:
    ///     scale: output pixels per image pixel (1 to 8); a label at image point p is drawn
    ///         at p * scale.
    ///     legend: whether the legend band goes below the image.
    #[pyo3(signature = (scale=2, legend=true))]
    fn overlay<'py>(
        &self,
        py: Python<'py>,
        scale: u32,
        legend: bool,
    ) -> PyResult<Bound<'py, PyArray3<u8>>> {
        let labels: swarmcam_core::labels::FrameLabels =
            serde_json::from_slice(&self.labels_json).map_err(|e| py_err(Error::from(e)))?;
        let image = self.image.bind(py).readonly();
        let (h, w) = (image.shape()[0] as u32, image.shape()[1] as u32);
        let rgb = image.as_slice()?.to_vec();
        let style = swarmcam_app::overlay::OverlayStyle { scale, legend };
        let drawn = py
            .detach(|| swarmcam_app::overlay::overlay(w, h, &rgb, &labels, style))
            .map_err(py_err)?;
        rgb_array(py, drawn)
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        let shape = self.image.bind(py).shape().to_vec();
        format!("<swarmcam.Frame {}x{}>", shape[1], shape[0])
    }
}

/// An RGB image as a (rows, columns, 3) uint8 array.
pub(crate) fn rgb_array(py: Python<'_>, img: image::RgbImage) -> PyResult<Bound<'_, PyArray3<u8>>> {
    let (w, h) = (img.width() as usize, img.height() as usize);
    let a = Array3::from_shape_vec((h, w, 3), img.into_raw())
        .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    Ok(a.into_pyarray(py))
}

/// What a rendered shot gives Python: the frame (with radiance when asked) and its labels' JSON.
pub(crate) struct Rendered {
    pub(crate) frame: swarmcam_renderer::Frame,
    pub(crate) labels_json: Vec<u8>,
}

impl Rendered {
    pub(crate) fn into_py(self, py: Python<'_>) -> PyResult<Frame> {
        let f = self.frame;
        let (w, h) = (f.width as usize, f.height as usize);
        let shape_err = |e: numpy::ndarray::ShapeError| PyRuntimeError::new_err(e.to_string());
        let image = Array3::from_shape_vec((h, w, 3), f.rgb).map_err(shape_err)?;
        let range = Array2::from_shape_vec((h, w), f.range.range_m).map_err(shape_err)?;
        let ids = f
            .ids
            .ok_or_else(|| PyRuntimeError::new_err("the renderer returned no instance ids"))?;
        let ids = Array2::from_shape_vec((h, w), ids).map_err(shape_err)?;
        let radiance = match f.hdr {
            Some(hdr) => {
                let flat: Vec<f32> = hdr.radiance.into_iter().flatten().collect();
                let a = Array3::from_shape_vec((h, w, 3), flat).map_err(shape_err)?;
                Some(a.into_pyarray(py).unbind())
            }
            None => None,
        };
        Ok(Frame {
            image: image.into_pyarray(py).unbind(),
            range: range.into_pyarray(py).unbind(),
            ids: ids.into_pyarray(py).unbind(),
            radiance,
            labels_json: self.labels_json,
            labels_dict: std::sync::OnceLock::new(),
        })
    }
}
