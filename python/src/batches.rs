//! A training run's batches as numpy arrays: the store (and the mixed-in one) read as
//! the variant reads them, step `s`'s chunks in the run's own seeded order, so that a
//! PyTorch program trains on what `dtzoo train` would.

use dtzoo::store::{Chunk, TrajectoryStore};
use dtzoo::train::{BatchOrder, Mix, TrainingData};
use dtzoo::zoo::Variant;
use numpy::IntoPyArray;
use numpy::ndarray::{Array2, Array5};
use pyo3::exceptions::{PyIOError, PyIndexError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;

#[pyclass(module = "dtzoo._dtzoo", unsendable)]
pub struct Batches {
    data: TrainingData,
    variant: Variant,
    order: BatchOrder,
}

#[pymethods]
impl Batches {
    /// `variant`: a shipped variant's name or a `.toml` file; `store`: its trajectory
    /// store; `mix`, `mix_ratio`: the store mixed into every batch, as `train --mix`.
    #[new]
    #[pyo3(signature = (variant, store, mix=None, mix_ratio=0.25))]
    fn new(variant: &str, store: PathBuf, mix: Option<PathBuf>, mix_ratio: f64) -> PyResult<Self> {
        let shipped = dtzoo::shipped::root()
            .map_err(|e| PyIOError::new_err(format!("unpacking the shipped variants: {e}")))?;
        let variant = Variant::find(&shipped.join("zoo/variants"), variant)
            .map_err(|e| PyValueError::new_err(format!("variant: {e}")))?;
        let mix = mix.map(|db| Mix {
            db,
            ratio: mix_ratio,
        });
        let data = TrainingData::open(&variant, &store, mix.as_ref())
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        Ok(Batches {
            data,
            variant,
            order: BatchOrder::default(),
        })
    }

    /// The run's steps (the variant's).
    fn __len__(&self) -> usize {
        self.variant.steps
    }

    /// Chunks in the training split of the store, and in its validation split.
    #[getter]
    fn train_chunks(&self) -> usize {
        self.data.train().len()
    }

    #[getter]
    fn validation_chunks(&self) -> usize {
        self.data.validation().len()
    }

    /// Step `step`'s batch, as training reads it.
    fn batch<'py>(&mut self, py: Python<'py>, step: usize) -> PyResult<Bound<'py, PyDict>> {
        if step >= self.variant.steps {
            return Err(PyIndexError::new_err(format!(
                "step {step} of a run of {} steps",
                self.variant.steps
            )));
        }
        let chunks = self
            .data
            .batch(&self.variant, step, &mut self.order)
            .map_err(|e| PyIOError::new_err(e.to_string()))?;
        arrays(py, self.data.train(), &chunks)
    }

    /// Validation chunks `start..start + count` (fewer at the end).
    fn validation<'py>(
        &self,
        py: Python<'py>,
        start: usize,
        count: usize,
    ) -> PyResult<Bound<'py, PyDict>> {
        let store = self.data.validation();
        let chunks = (start..store.len().min(start.saturating_add(count)))
            .map(|i| store.get(i))
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| PyIOError::new_err(e.to_string()))?;
        arrays(py, store, &chunks)
    }
}

/// Chunks as a dict of arrays: `observations [B, K, P, F, F]` (float32), `actions`,
/// `timesteps [B, K]` (int64), `returns_to_go [B, K]` (float32), `mask [B, K]` (bool:
/// the steps the loss counts).
fn arrays<'py>(
    py: Python<'py>,
    store: &TrajectoryStore,
    chunks: &[Chunk],
) -> PyResult<Bound<'py, PyDict>> {
    let (b, k, f) = (chunks.len(), store.context(), store.obs_size());
    let planes = store.obs_len() / (f * f);
    let obs = Array5::from_shape_vec((b, k, planes, f, f), joined(chunks, |c| &c.observations))
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    let out = PyDict::new(py);
    out.set_item("observations", obs.into_pyarray(py))?;
    put(&out, "actions", (b, k), joined(chunks, |c| &c.actions))?;
    put(&out, "timesteps", (b, k), joined(chunks, |c| &c.timesteps))?;
    put(
        &out,
        "returns_to_go",
        (b, k),
        joined(chunks, |c| &c.returns_to_go),
    )?;
    put(&out, "mask", (b, k), joined(chunks, |c| &c.mask))?;
    Ok(out)
}

/// `values` as a `[B, K]` array under `name`.
fn put<T: numpy::Element>(
    out: &Bound<'_, PyDict>,
    name: &str,
    shape: (usize, usize),
    values: Vec<T>,
) -> PyResult<()> {
    let array =
        Array2::from_shape_vec(shape, values).map_err(|e| PyValueError::new_err(e.to_string()))?;
    out.set_item(name, array.into_pyarray(out.py()))
}

/// One field of every chunk, end to end.
fn joined<T: Copy>(chunks: &[Chunk], field: impl Fn(&Chunk) -> &Vec<T>) -> Vec<T> {
    chunks
        .iter()
        .flat_map(|c| field(c).iter().copied())
        .collect()
}
