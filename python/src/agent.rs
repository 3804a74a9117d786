//! A zoo model's agents for a program that runs its own environment (POGEMA's,
//! pogema-toolbox's evaluator): the library's `api::Agent`, its errors as Python's.

use crate::{Cells, grid_of};
use dtzoo::api::{ActError, Workspace};
use dtzoo::train::Backend;
use dtzoo_mapf::{Instance, Pos};
use numpy::PyReadonlyArray2;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use std::path::PathBuf;

#[pyclass(module = "dtzoo._dtzoo", unsendable)]
pub struct Agent {
    agent: dtzoo::api::Agent,
}

#[pymethods]
impl Agent {
    /// `model`: a zoo model or a checkpoint folder; `preset`: one of its card's (None:
    /// the recommended one); `flags`: `dtzoo eval`'s acting flags over it, as given on
    /// the command line; `data_dir`: where models trained here are registered.
    #[new]
    fn new(
        model: &str,
        preset: Option<&str>,
        flags: Vec<String>,
        data_dir: PathBuf,
    ) -> PyResult<Self> {
        let workspace = Workspace::new(data_dir);
        let agent = dtzoo::api::Agent::load(&workspace, model, preset, &flags, Backend::Flex)
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        Ok(Agent { agent })
    }

    /// A new episode: `obstacles` (`[height, width]`, nonzero for an obstacle), the
    /// agents' starts and goals as `(row, col)`, its length in steps.
    fn begin(
        &mut self,
        obstacles: PyReadonlyArray2<'_, u8>,
        starts: Cells,
        goals: Cells,
        max_steps: u32,
    ) -> PyResult<()> {
        let grid = grid_of(&obstacles)?;
        let cells = |v: Cells| v.into_iter().map(|(r, c)| Pos::new(r, c)).collect();
        let instance = Instance::new("python", grid, cells(starts), cells(goals), max_steps)
            .map_err(|e| PyValueError::new_err(format!("observations: {e}")))?;
        self.agent.begin(instance).map_err(act_error)
    }

    /// The joint action (POGEMA's indices, a list of ints) for the agents at `positions`.
    fn act(&mut self, positions: Cells) -> PyResult<Vec<i64>> {
        let positions: Vec<Pos> = positions.into_iter().map(|(r, c)| Pos::new(r, c)).collect();
        let joint = self.agent.act(&positions).map_err(act_error)?;
        Ok(joint.iter().map(|a| i64::from(a.index())).collect())
    }

    /// The preset and the flags it plays, as `dtzoo runs` labels them.
    #[getter]
    fn label(&self) -> String {
        self.agent.options().label()
    }
}

fn act_error(e: ActError) -> PyErr {
    match e {
        ActError::Work(_) => PyRuntimeError::new_err(e.to_string()),
        _ => PyValueError::new_err(e.to_string()),
    }
}
