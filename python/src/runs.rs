//! A run store's runs and a run's episodes as tables: a dict of equal-length columns,
//! one per field as the run store names it, which `pandas.DataFrame` takes as it is.

use dtzoo::acting::RunOptions;
use dtzoo::runs::RunStore;
use pyo3::exceptions::{PyFileNotFoundError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use serde_json::Value;
use std::path::Path;

/// Every run of the store `runs_db`: its id, model, variant, suite, the acting's label
/// (preset and flags), status, episodes, seconds and when it was made.
#[pyfunction]
pub fn runs_table<'py>(py: Python<'py>, runs_db: &str) -> PyResult<Bound<'py, PyDict>> {
    let store = open(runs_db)?;
    let runs = store
        .runs()
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    let rows = runs.into_iter().map(|r| {
        let acting =
            RunOptions::from_json(&r.options).map_or_else(|e| e.to_string(), |o| o.label());
        let mut row = serde_json::to_value(&r).unwrap_or(Value::Null);
        if let Value::Object(m) = &mut row {
            m.remove("options");
            m.insert("acting".into(), Value::String(acting));
        }
        row
    });
    let first = [
        "id", "model", "variant", "suite", "acting", "status", "episodes", "seconds",
    ];
    columns(py, rows.collect(), &first)
}

/// Run `run`'s episodes: index, instance, agents, map size and density, goal changes,
/// POGEMA's metrics and the LLM's counts.
#[pyfunction]
pub fn episodes_table<'py>(
    py: Python<'py>,
    runs_db: &str,
    run: i64,
) -> PyResult<Bound<'py, PyDict>> {
    let store = open(runs_db)?;
    store
        .run(run)
        .map_err(|e| PyValueError::new_err(format!("run: {e}")))?;
    let episodes = store
        .episodes(run)
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    let rows = episodes
        .iter()
        .map(|e| serde_json::to_value(e).unwrap_or(Value::Null));
    let first = [
        "episode", "instance", "agents", "width", "height", "density", "changed",
    ];
    columns(py, rows.collect(), &first)
}

fn open(runs_db: &str) -> PyResult<RunStore> {
    let path = Path::new(runs_db);
    if !path.is_file() {
        return Err(PyFileNotFoundError::new_err(format!(
            "data_dir: no run store at {runs_db}"
        )));
    }
    RunStore::open(path).map_err(|e| PyValueError::new_err(format!("data_dir: {e}")))
}

/// Rows of one shape as columns: the fields `first` names in that order, then the rest.
fn columns<'py>(py: Python<'py>, rows: Vec<Value>, first: &[&str]) -> PyResult<Bound<'py, PyDict>> {
    let table = PyDict::new(py);
    let mut names: Vec<String> = match rows.first() {
        Some(Value::Object(m)) => m.keys().cloned().collect(),
        _ => Vec::new(),
    };
    names.sort_by_key(|n| first.iter().position(|f| f == n).unwrap_or(first.len()));
    for name in names {
        let column = PyList::empty(py);
        for row in &rows {
            column.append(python(py, row.get(&name).unwrap_or(&Value::Null))?)?;
        }
        table.set_item(name, column)?;
    }
    Ok(table)
}

/// A JSON scalar as Python's (an integer as `int`, other numbers as `float`).
fn python<'py>(py: Python<'py>, v: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => b.into_pyobject(py)?.to_owned().into_any(),
        Value::Number(n) => match (n.as_i64(), n.as_f64()) {
            (Some(i), _) => i.into_pyobject(py)?.into_any(),
            (None, Some(f)) => f.into_pyobject(py)?.into_any(),
            (None, None) => py.None().into_bound(py),
        },
        Value::String(s) => s.into_pyobject(py)?.into_any(),
        other => other.to_string().into_pyobject(py)?.into_any(),
    })
}
