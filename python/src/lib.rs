//! `dtzoo._dtzoo`: the library's simulator, POGEMA's map generator and placement, and
//! the experts, as Python sees them. Arrays in and out are numpy's; every rule lives in the library
//! (`dtzoo::env`, `dtzoo_mapf::generate`), this layer only converts and names errors.

use dtzoo::env::{Cell, Observer, OnTarget, POGEMA_PLANES, StepEvent, World, pogema};
use dtzoo::experts::{Registry, solve_checked};
use dtzoo_mapf::generate::{pogema_placement, pogema_random_grid};
use dtzoo_mapf::{Action, Budget, Grid, Instance, Pos};
use numpy::ndarray::{Array1, Array2, Array3, Array4};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArray3, PyArray4, PyReadonlyArray2};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

mod agent;
mod batches;
mod runs;
mod vector;

pub(crate) type Cells = Vec<(u16, u16)>;

/// One POGEMA episode (soft collisions): `step` returns POGEMA's values.
#[pyclass(module = "dtzoo._dtzoo")]
#[derive(Clone)]
pub(crate) struct PogemaWorld {
    pub(crate) world: World,
    observer: Observer,
    events: Vec<StepEvent>,
    actions: Vec<Action>,
    /// The agents' cells before the last step (POGEMA's agents plane depends on them).
    before: Vec<Pos>,
}

#[pymethods]
impl PogemaWorld {
    /// `obstacles`: a `[height, width]` array, nonzero for an obstacle; `starts`,
    /// `goals`: `(row, col)` cells; `on_target`: "nothing" or "finish".
    #[new]
    fn new(
        obstacles: PyReadonlyArray2<'_, u8>,
        starts: Cells,
        goals: Cells,
        max_steps: u32,
        on_target: &str,
        obs_radius: usize,
    ) -> PyResult<PogemaWorld> {
        let grid = grid_of(&obstacles)?;
        let on_target: OnTarget = on_target
            .parse()
            .map_err(|e: String| PyValueError::new_err(format!("on_target: {e}")))?;
        let cells = |v: Cells| v.into_iter().map(|(r, c)| Pos::new(r, c)).collect();
        let instance = Instance::new("python", grid, cells(starts), cells(goals), max_steps)
            .map_err(|e| PyValueError::new_err(format!("agents_xy / targets_xy: {e}")))?;
        let observer = Observer::pogema(instance.grid(), obs_radius)
            .map_err(|e| PyValueError::new_err(format!("obs_radius: {e}")))?;
        let n = instance.agents();
        Ok(PogemaWorld {
            world: World::new(&instance, on_target),
            observer,
            events: vec![StepEvent::default(); n],
            actions: vec![Action::Wait; n],
            before: instance.starts().to_vec(),
        })
    }

    /// Back to the starts; the observations `[agents, 3, F, F]`.
    fn reset<'py>(&mut self, py: Python<'py>) -> Bound<'py, PyArray4<f32>> {
        self.rewind();
        self.observe(py)
    }

    /// Plays POGEMA's actions (0 wait, 1 up, 2 down, 3 left, 4 right); returns the
    /// observations, rewards, terminated flags, the truncated flag, which agents are
    /// still on the grid, and POGEMA's end-of-episode metrics once it is over.
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: Vec<i64>,
    ) -> PyResult<(
        Bound<'py, PyArray4<f32>>,
        Bound<'py, PyArray1<f32>>,
        Bound<'py, PyArray1<bool>>,
        bool,
        Bound<'py, PyArray1<bool>>,
        Option<Bound<'py, PyDict>>,
    )> {
        let n = self.world.agents();
        let (mut rewards, mut terminated) = (Array1::zeros(n), Array1::from_elem(n, false));
        let truncated = self.play(
            &actions,
            rewards.as_slice_mut().expect("contiguous"),
            terminated.as_slice_mut().expect("contiguous"),
        )?;
        let over = truncated || terminated.iter().all(|&t| t);
        let metrics = over.then(|| metrics_dict(py, &self.world)).transpose()?;
        let active = Array1::from_vec(self.world.active().to_vec());
        Ok((
            self.observe(py),
            rewards.into_pyarray(py),
            terminated.into_pyarray(py),
            truncated,
            active.into_pyarray(py),
            metrics,
        ))
    }

    /// The agents' cells, `(row, col)`.
    fn positions(&self) -> Cells {
        self.world
            .positions()
            .iter()
            .map(|p| (p.row, p.col))
            .collect()
    }

    #[getter]
    fn agents(&self) -> usize {
        self.world.agents()
    }
}

impl PogemaWorld {
    fn observe<'py>(&mut self, py: Python<'py>) -> Bound<'py, PyArray4<f32>> {
        let f = self.observer.size();
        let mut obs = Array4::zeros((self.world.agents(), POGEMA_PLANES, f, f));
        self.observe_into(obs.as_slice_mut().expect("contiguous"));
        obs.into_pyarray(py)
    }

    /// The observations `[agents, 3, F, F]` into `out`.
    pub(crate) fn observe_into<T: Cell>(&mut self, out: &mut [T]) {
        self.observer
            .observe_all_pogema(&self.world, &self.before, out);
    }

    /// Plays POGEMA's `actions`; leaves POGEMA's rewards and terminated flags in the
    /// slices and says whether the episode is truncated.
    pub(crate) fn play(
        &mut self,
        actions: &[i64],
        rewards: &mut [f32],
        terminated: &mut [bool],
    ) -> PyResult<bool> {
        let n = self.world.agents();
        if actions.len() != n {
            return Err(PyValueError::new_err(format!(
                "actions: {} for {n} agents",
                actions.len()
            )));
        }
        for (slot, &a) in self.actions.iter_mut().zip(actions) {
            *slot = u8::try_from(a)
                .ok()
                .and_then(Action::from_index)
                .ok_or_else(|| PyValueError::new_err(format!("actions: {a} is not in 0..=4")))?;
        }
        self.before.copy_from_slice(self.world.positions());
        self.world
            .step(&self.actions, &mut self.events)
            .map_err(|e| PyRuntimeError::new_err(format!("{e}; call reset()")))?;
        Ok(pogema::step_values(
            &self.world,
            &self.events,
            rewards,
            terminated,
        ))
    }

    /// Back to the starts, before any step.
    pub(crate) fn rewind(&mut self) {
        self.world.reset();
        self.before.copy_from_slice(self.world.positions());
    }

    /// The planes' side, F.
    pub(crate) fn side(&self) -> usize {
        self.observer.size()
    }
}

/// POGEMA's end-of-episode metrics as a dict, ints and floats as POGEMA has them.
pub(crate) fn metrics_dict<'py>(py: Python<'py>, world: &World) -> PyResult<Bound<'py, PyDict>> {
    let dict = PyDict::new(py);
    for (name, value) in pogema::metrics(world) {
        match value {
            pogema::Value::Int(v) => dict.set_item(name, v)?,
            pogema::Value::Float(v) => dict.set_item(name, v)?,
        }
    }
    Ok(dict)
}

pub(crate) fn grid_of(obstacles: &PyReadonlyArray2<'_, u8>) -> PyResult<Grid> {
    let a = obstacles.as_array();
    let (h, w) = a.dim();
    let side = |x: usize| u16::try_from(x).ok().filter(|&x| x > 0);
    let (Some(height), Some(width)) = (side(h), side(w)) else {
        return Err(PyValueError::new_err(format!(
            "map: {h} x {w} cells (each side 1..=65535)"
        )));
    };
    let mut grid = Grid::open(width, height);
    for ((r, c), &v) in a.indexed_iter() {
        if v != 0 {
            grid.set_blocked(Pos::new(r as u16, c as u16), true);
        }
    }
    Ok(grid)
}

/// POGEMA 1.4's random map for `(height, width, density, seed)`: 1 for an obstacle.
#[pyfunction]
fn random_grid(
    py: Python<'_>,
    height: u16,
    width: u16,
    density: f64,
    seed: u64,
) -> PyResult<Bound<'_, PyArray2<u8>>> {
    if !(0.0..=1.0).contains(&density) {
        return Err(PyValueError::new_err(format!(
            "density: {density} is not in [0, 1]"
        )));
    }
    let grid = pogema_random_grid(height, width, density, seed);
    let cells = Array2::from_shape_fn((usize::from(height), usize::from(width)), |(r, c)| {
        u8::from(grid.is_blocked(Pos::new(r as u16, c as u16)))
    });
    Ok(cells.into_pyarray(py))
}

/// POGEMA 1.4's starts and goals for `agents` agents on `obstacles` with `seed`.
#[pyfunction]
fn placement(
    obstacles: PyReadonlyArray2<'_, u8>,
    agents: usize,
    seed: u64,
) -> PyResult<(Cells, Cells)> {
    let grid = grid_of(&obstacles)?;
    let (starts, goals) = pogema_placement(&grid, agents, seed)
        .map_err(|e| PyValueError::new_err(format!("num_agents: {e}")))?;
    let cells = |v: Vec<Pos>| v.into_iter().map(|p| (p.row, p.col)).collect();
    Ok((cells(starts), cells(goals)))
}

/// A plan from `starts` to `goals` on `obstacles` by the expert `expert` (`NAME` or
/// `NAME:key=value,...`, as `dtzoo expert solve --expert` takes it), checked by the
/// validator: `[agents, T + 1, 2]` cells (each path held at its last cell to the
/// longest), and the solver's figures.
#[pyfunction]
#[pyo3(signature = (obstacles, starts, goals, expert, time_limit, work_limit=None))]
fn solve<'py>(
    py: Python<'py>,
    obstacles: PyReadonlyArray2<'_, u8>,
    starts: Cells,
    goals: Cells,
    expert: &str,
    time_limit: f64,
    work_limit: Option<u64>,
) -> PyResult<(Bound<'py, PyArray3<i64>>, Bound<'py, PyDict>)> {
    let grid = grid_of(&obstacles)?;
    let cells = |v: Cells| v.into_iter().map(|(r, c)| Pos::new(r, c)).collect();
    let instance = Instance::new("python", grid, cells(starts), cells(goals), u32::MAX)
        .map_err(|e| PyValueError::new_err(format!("starts / goals: {e}")))?;
    if !(time_limit.is_finite() && time_limit > 0.0) {
        return Err(PyValueError::new_err(format!(
            "time_limit: {time_limit} is not a positive number of seconds"
        )));
    }
    let budget = match work_limit {
        Some(0) => return Err(PyValueError::new_err("work_limit: 0 (at least 1)")),
        Some(work) => Budget::work(work, time_limit),
        None => Budget::seconds(time_limit),
    };
    let expert = Registry::default()
        .get(expert)
        .map_err(|e| PyValueError::new_err(format!("expert: {e}")))?;
    let solution = py
        .detach(|| solve_checked(expert.as_ref(), &instance, &budget))
        .map_err(|e| PyRuntimeError::new_err(format!("{}: {e}", expert.name())))?;
    let (agents, steps) = (instance.agents(), solution.horizon() + 1);
    let paths = Array3::from_shape_fn((agents, steps, 2), |(i, t, k)| {
        let p = solution.at(i, t).unwrap_or(instance.starts()[i]);
        i64::from(if k == 0 { p.row } else { p.col })
    });
    let info = PyDict::new(py);
    info.set_item("expert", &solution.expert)?;
    info.set_item("soc", solution.soc)?;
    info.set_item("makespan", solution.makespan)?;
    info.set_item("runtime_ms", solution.runtime_ms)?;
    info.set_item("work", solution.work)?;
    info.set_item("stopped_by_time", solution.stopped_by_time)?;
    Ok((paths.into_pyarray(py), info))
}

#[pymodule]
fn _dtzoo(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PogemaWorld>()?;
    m.add_class::<batches::Batches>()?;
    m.add_class::<agent::Agent>()?;
    m.add_class::<vector::PogemaWorlds>()?;
    m.add_function(wrap_pyfunction!(solve, m)?)?;
    m.add_function(wrap_pyfunction!(runs::runs_table, m)?)?;
    m.add_function(wrap_pyfunction!(runs::episodes_table, m)?)?;
    m.add_function(wrap_pyfunction!(random_grid, m)?)?;
    m.add_function(wrap_pyfunction!(placement, m)?)?;
    Ok(())
}
