//! `swarmcam.Dataset`: a dataset's frames by index, as a map-style sequence.

use std::sync::Mutex;

use numpy::ndarray::Array3;
use numpy::IntoPyArray;
use pyo3::exceptions::{PyIndexError, PyRuntimeError};
use pyo3::prelude::*;
use pyo3::types::PyTuple;

use swarmcam_app::dataset::FrameMaker;
use swarmcam_app::Error;
use swarmcam_core::dataset::DatasetConfig;

use swarmcam_renderer::VIEWS_A_SUBMISSION;

use crate::{bad, json_to_py, py_err, Source};

/// The frame maker of this process: made on first use, and again in a forked child (a GPU
/// device does not survive a fork).
struct Maker {
    pid: u32,
    maker: FrameMaker,
}

/// A synthetic detection dataset as a map-style sequence: `len(ds)` frames, `ds[i]` the image
/// and labels of frame i of `swarmcam dataset --seed SEED --config CONFIG`, the same bytes, in
/// any order. Picklable: each process makes its own renderer on first use, so a PyTorch
/// `DataLoader(ds, num_workers=N)` works as it is.
///
/// Args:
///     config: None for the built-in config, the path of a TOML dataset config, or its text.
///     seed: the dataset's seed.
///     count: frames in the dataset.
///     adapter: use the Vulkan adapter whose name contains this.
#[pyclass(module = "swarmcam")]
pub(crate) struct Dataset {
    config_arg: Option<String>,
    config: DatasetConfig,
    seed: u64,
    count: u64,
    adapter: Option<String>,
    maker: Mutex<Option<Maker>>,
}

impl Dataset {
    /// Frame `index` (negative counts from the end), checked.
    fn index(&self, index: i64) -> PyResult<u64> {
        let i = if index < 0 {
            index + self.count as i64
        } else {
            index
        };
        if i < 0 || i >= self.count as i64 {
            return Err(PyIndexError::new_err(format!(
                "frame {index}: the dataset has {} frames",
                self.count
            )));
        }
        Ok(i as u64)
    }

    /// Runs `f` with this process's frame maker, made on first use and again in a forked child.
    fn with_maker<T>(
        &self,
        f: impl FnOnce(&mut FrameMaker) -> Result<T, Error>,
    ) -> Result<T, Error> {
        let mut guard = self.maker.lock().unwrap_or_else(|p| p.into_inner());
        let pid = std::process::id();
        let fresh = || -> Result<Maker, Error> {
            Ok(Maker {
                pid,
                maker: FrameMaker::new(self.adapter.as_deref())?,
            })
        };
        let mut m = match guard.take() {
            Some(m) if m.pid == pid => m,
            Some(old) => {
                // Made before a fork: its device is the parent's; let it go unfreed.
                std::mem::forget(old);
                fresh()?
            }
            None => fresh()?,
        };
        let made = f(&mut m.maker);
        *guard = Some(m);
        made
    }
}

#[pymethods]
impl Dataset {
    #[new]
    #[pyo3(signature = (config=None, seed=0, count=1000, adapter=None))]
    fn new(
        config: Option<String>,
        seed: u64,
        count: u64,
        adapter: Option<String>,
    ) -> PyResult<Self> {
        if count == 0 || count > swarmcam_app::dataset::MAX_COUNT {
            return Err(bad(
                "count",
                count,
                &format!("use 1 to {}", swarmcam_app::dataset::MAX_COUNT),
            ));
        }
        Ok(Dataset {
            config: Source::of(config.clone()).dataset()?,
            config_arg: config,
            seed,
            count,
            adapter,
            maker: Mutex::new(None),
        })
    }

    fn __len__(&self) -> usize {
        self.count as usize
    }

    /// Frame `index` (negative counts from the end): `(image, labels)`, the image a (rows,
    /// cols, 3) uint8 array, the labels the dict of its `labels/frame_NNNNNN.json`.
    fn __getitem__<'py>(&self, py: Python<'py>, index: i64) -> PyResult<Bound<'py, PyTuple>> {
        let mut one = self.__getitems__(py, vec![index])?;
        one.pop()
            .ok_or_else(|| PyRuntimeError::new_err("the renderer returned no frame"))
    }

    /// Frames `indices` as a list of `ds[i]`, rendered a GPU submission of frames at a time
    /// (what PyTorch's `DataLoader` calls for a batch).
    fn __getitems__<'py>(
        &self,
        py: Python<'py>,
        indices: Vec<i64>,
    ) -> PyResult<Vec<Bound<'py, PyTuple>>> {
        let wanted = indices
            .iter()
            .map(|&index| self.index(index))
            .collect::<PyResult<Vec<u64>>>()?;
        let mut out = Vec::with_capacity(wanted.len());
        for batch in wanted.chunks(VIEWS_A_SUBMISSION) {
            let made = py
                .detach(|| self.with_maker(|m| m.labelled_frames(&self.config, self.seed, batch)))
                .map_err(py_err)?;
            for (made, labels) in made {
                let f = made.frame;
                let (w, h) = (f.width as usize, f.height as usize);
                let image = Array3::from_shape_vec((h, w, 3), f.rgb)
                    .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
                let image = image.into_pyarray(py).into_any();
                let labels = json_to_py(py, &labels)?;
                out.push(PyTuple::new(py, [image, labels])?);
            }
        }
        Ok(out)
    }

    /// The dataset's preview, the mosaic `swarmcam dataset` writes as `preview.png` (the same
    /// pixels): 16 frames spread evenly over the dataset, each with its labels drawn and a
    /// caption (index, lighting, exposure, blur, tags read), the legend below. A (rows,
    /// columns, 3) uint8 array.
    fn preview<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, numpy::PyArray3<u8>>> {
        let picks = swarmcam_app::dataset::preview_indices(0..self.count);
        let made = py
            .detach(|| self.with_maker(|m| m.labelled_frames(&self.config, self.seed, &picks)))
            .map_err(py_err)?;
        let mut parsed = Vec::with_capacity(made.len());
        for (frame, bytes) in &made {
            // As the command line does: from the label file's bytes.
            let labels: swarmcam_app::dataset::DatasetLabels =
                serde_json::from_slice(bytes).map_err(|e| py_err(Error::from(e)))?;
            parsed.push((labels, frame.frame.to_image()));
        }
        let frames: Vec<_> = parsed
            .iter()
            .map(|(l, image)| swarmcam_app::dataset::PreviewFrame {
                index: l.frame.index,
                lighting: l.scenario.lighting,
                labels: &l.labels,
                image,
            })
            .collect();
        let count = self.count;
        let img = py
            .detach(|| swarmcam_app::dataset::preview_image(&frames, count))
            .map_err(py_err)?;
        crate::rgb_array(py, img)
    }

    /// Pickles as its arguments: a copy makes its own renderer.
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyTuple>> {
        let py = slf.py();
        let d = slf.borrow();
        let args = (d.config_arg.clone(), d.seed, d.count, d.adapter.clone()).into_pyobject(py)?;
        PyTuple::new(py, [slf.get_type().into_any(), args.into_any()])
    }

    fn __repr__(&self) -> String {
        format!(
            "<swarmcam.Dataset of {} frames, seed {}>",
            self.count, self.seed
        )
    }
}
