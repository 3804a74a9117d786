//! Timing a model's agents on one large generated episode (`dtzoo zoo bench`).

use super::agent::acting_setup;
use super::{ApiError, Workspace};
use crate::acting::{Acting, Llm, RunOptions};
use crate::env::bench::{self, BenchSpec};
use crate::eval::bench::{ActingTimes, time_acting};
use crate::train::Backend;
use dtzoo_mapf::Instance;
use serde::Serialize;
use std::time::Instant;

/// What was timed, and the figures.
#[derive(Debug, Clone, Serialize)]
pub struct ActingBench {
    pub model: String,
    pub preset: String,
    pub size: u16,
    pub density: f64,
    pub goals_within: Option<u16>,
    /// Making the map and placing the agents, in seconds.
    pub instance_s: f64,
    #[serde(flatten)]
    pub times: ActingTimes,
    /// Peak resident memory of the whole process (Linux), in MB.
    pub peak_rss_mb: Option<f64>,
}

/// `model` acting by `preset` changed by `edit` for `steps` steps of the bench instance
/// of `spec` (its `steps` field unused), on one core.
pub fn bench_acting(
    workspace: &Workspace,
    model: &str,
    preset: Option<&str>,
    edit: impl FnOnce(&Acting) -> Result<Acting, String>,
    spec: &BenchSpec,
    steps: usize,
) -> Result<ActingBench, ApiError> {
    let mut setup = acting_setup(workspace, model, preset, edit, Backend::Flex)?;
    if setup.options.acting.takeover.llm != Llm::None {
        return Err(ApiError::request(
            "the bench times the agents alone: no --llm",
        ));
    }
    let started = Instant::now();
    let placed = bench::instance(spec).map_err(ApiError::request)?;
    let instance = Instance::new(
        "bench",
        placed.grid().clone(),
        placed.starts().to_vec(),
        placed.goals().to_vec(),
        steps as u32,
    )
    .map_err(ApiError::request)?;
    let instance_s = started.elapsed().as_secs_f64();
    let RunOptions { preset, acting, .. } = setup.options;
    let times = time_acting(
        instance,
        setup.policy.as_mut(),
        &acting,
        setup.obs_size,
        steps,
    )
    .map_err(ApiError::work)?;
    Ok(ActingBench {
        model: model.to_string(),
        preset,
        size: spec.size,
        density: spec.density,
        goals_within: spec.goals_within,
        instance_s,
        times,
        peak_rss_mb: crate::memory::peak_rss_mb(),
    })
}
