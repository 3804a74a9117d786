//! One episode of DT agents on an instance.

use super::policy::{DtPolicy, Target};
use crate::env::{EpisodeMetrics, Observations, Observer, OnTarget, StepEvent, World};
use dtzoo_mapf::{Action, Instance};
use serde::Serialize;

#[derive(Debug, Clone, Serialize)]
pub struct EpisodeReport {
    pub instance: String,
    pub agents: usize,
    #[serde(flatten)]
    pub metrics: EpisodeMetrics,
}

/// Plays `instance` to its end (all on their goals, or `max_steps`) with `policy`.
pub fn rollout(
    instance: &Instance,
    policy: &mut DtPolicy,
    target: Target,
    obs_size: usize,
) -> Result<EpisodeReport, String> {
    let n = instance.agents();
    let mut world = World::new(instance, OnTarget::Nothing);
    let mut observer = Observer::new(instance.grid(), obs_size).map_err(|e| e.to_string())?;
    let mut obs = Observations::new(n, obs_size);
    let mut events = vec![StepEvent::default(); n];
    let mut joint = vec![Action::Wait; n];
    policy.reset_with(&target.for_instance(instance));
    while !world.is_done() {
        observer.observe_all(&world, &mut obs);
        policy.act(&obs, &mut joint);
        world.step(&joint, &mut events).map_err(|e| e.to_string())?;
        policy.observe(&events);
    }
    Ok(EpisodeReport {
        instance: instance.name().to_string(),
        agents: n,
        metrics: world.metrics(),
    })
}
