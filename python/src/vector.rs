//! Many POGEMA episodes stepped in one call: observations, rewards and flags as one
//! numpy array each, an episode that ends reset in the same call (as gymnasium's
//! vector environments do), its last observation and metrics kept aside.

use crate::{PogemaWorld, metrics_dict};
use dtzoo::env::{Cell, POGEMA_PLANES};
use numpy::ndarray::{Array2, Array4, Array5, ArrayView2};
use numpy::{Element, IntoPyArray, PyArray2, PyReadonlyArray2};
use pyo3::exceptions::{PyIndexError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// What one call to `step` returns: observations `[E, N, 3, F, F]`, rewards and
/// terminated flags `[E, N]`, truncated flags `[E]`, and per episode that ended its last
/// observations and POGEMA's metrics.
type Stepped<'py> = (
    Bound<'py, PyAny>,
    Bound<'py, PyArray2<f32>>,
    Bound<'py, PyArray2<bool>>,
    Vec<bool>,
    Vec<Option<(Bound<'py, PyAny>, Bound<'py, PyDict>)>>,
);

/// The episodes, their observations written as `float32` (POGEMA's) or `uint8`.
#[pyclass(module = "dtzoo._dtzoo")]
pub struct PogemaWorlds {
    worlds: Worlds,
}

enum Worlds {
    Floats(Batch<f32>),
    Bytes(Batch<u8>),
}

/// Calls `$body` with `$b` bound to the batch, whatever its cells.
macro_rules! each {
    ($w:expr, $b:ident => $body:expr) => {
        match $w {
            Worlds::Floats($b) => $body,
            Worlds::Bytes($b) => $body,
        }
    };
}

#[pymethods]
impl PogemaWorlds {
    /// Copies of `worlds`, which must have one agent count and one observation radius;
    /// `bytes`: the observations as `uint8` instead of `float32`.
    #[new]
    fn new(worlds: Vec<PyRef<'_, PogemaWorld>>, bytes: bool) -> PyResult<Self> {
        let worlds: Vec<PogemaWorld> = worlds.iter().map(|w| (**w).clone()).collect();
        Ok(PogemaWorlds {
            worlds: match bytes {
                false => Worlds::Floats(Batch::new(worlds)?),
                true => Worlds::Bytes(Batch::new(worlds)?),
            },
        })
    }

    /// Every episode back to its start; the observations `[E, N, 3, F, F]`.
    fn reset<'py>(&mut self, py: Python<'py>) -> Bound<'py, PyAny> {
        each!(&mut self.worlds, b => b.reset().into_pyarray(py).into_any())
    }

    /// Episode `index` replaced by `world` (at its start); its observations.
    fn replace<'py>(
        &mut self,
        py: Python<'py>,
        index: usize,
        world: PyRef<'_, PogemaWorld>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let world = (*world).clone();
        each!(&mut self.worlds, b => Ok(b.replace(index, world)?.into_pyarray(py).into_any()))
    }

    /// Plays `actions` (`[E, N]`, POGEMA's indices) in every episode; one that ends is
    /// reset at once, so its row of observations is its next episode's first.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: PyReadonlyArray2<'_, i64>,
    ) -> PyResult<Stepped<'py>> {
        each!(&mut self.worlds, b => b.step(py, actions.as_array()))
    }

    fn __len__(&self) -> usize {
        each!(&self.worlds, b => b.worlds.len())
    }
}

/// The episodes, one agent count and one window side, with cells of type `T`.
struct Batch<T> {
    worlds: Vec<PogemaWorld>,
    agents: usize,
    side: usize,
    cells: std::marker::PhantomData<T>,
}

impl<T: Cell + Element> Batch<T> {
    fn new(worlds: Vec<PogemaWorld>) -> PyResult<Self> {
        let first = worlds
            .first()
            .ok_or_else(|| PyValueError::new_err("grid_configs: none given"))?;
        let (agents, side) = (first.world.agents(), first.side());
        let batch = Batch {
            worlds: Vec::new(),
            agents,
            side,
            cells: std::marker::PhantomData,
        };
        for w in &worlds {
            batch.fits(w)?;
        }
        Ok(Batch { worlds, ..batch })
    }

    fn reset(&mut self) -> Array5<T> {
        let mut obs = self.planes();
        let per = self.per_world();
        let out = obs.as_slice_mut().expect("contiguous");
        for (w, row) in self.worlds.iter_mut().zip(out.chunks_exact_mut(per)) {
            w.rewind();
            w.observe_into(row);
        }
        obs
    }

    fn replace(&mut self, index: usize, world: PogemaWorld) -> PyResult<Array4<T>> {
        self.fits(&world)?;
        let count = self.worlds.len();
        let slot = self.worlds.get_mut(index).ok_or_else(|| {
            PyIndexError::new_err(format!("index: {index} of {count} environments"))
        })?;
        *slot = world;
        slot.rewind();
        let (n, f) = (self.agents, self.side);
        let mut obs = Array4::from_elem((n, POGEMA_PLANES, f, f), T::ZERO);
        slot.observe_into(obs.as_slice_mut().expect("contiguous"));
        Ok(obs)
    }

    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: ArrayView2<'_, i64>,
    ) -> PyResult<Stepped<'py>> {
        let (e, n) = (self.worlds.len(), self.agents);
        if actions.dim() != (e, n) {
            return Err(PyValueError::new_err(format!(
                "actions: shape {:?}, needs ({e}, {n}): environments × agents",
                actions.dim()
            )));
        }
        if let Some(bad) = actions.iter().find(|a| !(0..=4).contains(*a)) {
            return Err(PyValueError::new_err(format!(
                "actions: {bad} is not in 0..=4"
            )));
        }
        let (mut obs, mut rewards) = (self.planes(), Array2::zeros((e, n)));
        let mut terminated = Array2::from_elem((e, n), false);
        let truncated = self.play(
            actions,
            obs.as_slice_mut().expect("contiguous"),
            rewards.as_slice_mut().expect("contiguous"),
            terminated.as_slice_mut().expect("contiguous"),
        )?;
        let mut ended = Vec::with_capacity(e);
        let (per, shape) = (self.per_world(), (n, POGEMA_PLANES, self.side, self.side));
        let out = obs.as_slice_mut().expect("contiguous");
        for (i, w) in self.worlds.iter_mut().enumerate() {
            if !(truncated[i] || terminated.row(i).iter().all(|&t| t)) {
                ended.push(None);
                continue;
            }
            let row = &mut out[i * per..(i + 1) * per];
            let last = Array4::from_shape_vec(shape, row.to_vec()).expect("one world's planes");
            let metrics = metrics_dict(py, &w.world)?;
            w.rewind();
            w.observe_into(row);
            ended.push(Some((last.into_pyarray(py).into_any(), metrics)));
        }
        Ok((
            obs.into_pyarray(py).into_any(),
            rewards.into_pyarray(py),
            terminated.into_pyarray(py),
            truncated,
            ended,
        ))
    }

    /// Steps every world with its row of `actions`, writing its observations, rewards
    /// and flags into its rows; each world's truncated flag.
    fn play(
        &mut self,
        actions: ArrayView2<'_, i64>,
        obs: &mut [T],
        rewards: &mut [f32],
        terminated: &mut [bool],
    ) -> PyResult<Vec<bool>> {
        let (n, per) = (self.agents, self.per_world());
        let mut truncated = Vec::with_capacity(self.worlds.len());
        let mut joint = vec![0i64; n];
        for (i, w) in self.worlds.iter_mut().enumerate() {
            for (slot, &a) in joint.iter_mut().zip(actions.row(i)) {
                *slot = a;
            }
            let rows = i * n..(i + 1) * n;
            let t = w
                .play(&joint, &mut rewards[rows.clone()], &mut terminated[rows])
                .map_err(|err| PyValueError::new_err(format!("environment {i}: {err}")))?;
            w.observe_into(&mut obs[i * per..(i + 1) * per]);
            truncated.push(t);
        }
        Ok(truncated)
    }

    fn planes(&self) -> Array5<T> {
        let f = self.side;
        Array5::from_elem(
            (self.worlds.len(), self.agents, POGEMA_PLANES, f, f),
            T::ZERO,
        )
    }

    fn per_world(&self) -> usize {
        self.agents * POGEMA_PLANES * self.side * self.side
    }

    /// That `world` has the agent count and observation side of the others.
    fn fits(&self, world: &PogemaWorld) -> PyResult<()> {
        let (n, f) = (world.world.agents(), world.side());
        if (n, f) != (self.agents, self.side) {
            return Err(PyValueError::new_err(format!(
                "grid_configs: every environment needs {} agents and obs_radius {}, one has {n} and {}",
                self.agents,
                (self.side - 1) / 2,
                (f - 1) / 2
            )));
        }
        Ok(())
    }
}
