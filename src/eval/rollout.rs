//! One episode of DT agents on an instance.

use super::policy::{DtPolicy, Target, shortest_path_return};
use crate::env::{EpisodeMetrics, Observations, Observer, OnTarget, StepEvent, World};
use dtzoo_mapf::distance::DistanceField;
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
    let fields: Vec<DistanceField> = if target == Target::Replan {
        instance
            .goals()
            .iter()
            .map(|&g| DistanceField::new(instance.grid(), g))
            .collect()
    } else {
        Vec::new()
    };
    let mut returns = vec![0.0f32; n];
    while !world.is_done() {
        observer.observe_all(&world, &mut obs);
        if !fields.is_empty() {
            for ((r, f), &p) in returns.iter_mut().zip(&fields).zip(world.positions()) {
                *r = shortest_path_return(f.get(p));
            }
            policy.set_returns(&returns);
        }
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

#[cfg(test)]
mod tests {
    use super::*;
    use dtzoo_mapf::format::json::parse_instance;

    #[test]
    fn shortest_path_targets_are_what_the_path_would_earn() {
        let text = r#"{"name": "c", "grid": [".....", ".###."], "starts": [[0, 0], [1, 4]], "goals": [[0, 4], [1, 4]], "max_steps": 16}"#;
        let inst = parse_instance(text, "c").unwrap();
        // 4 moves: three at -0.3, then the arrival's +20; on its goal already: 0.
        let t = Target::ShortestPath.for_instance(&inst);
        assert!((t[0] - 19.1).abs() < 1e-5 && t[1] == 0.0, "{t:?}");
        assert_eq!(Target::Replan.for_instance(&inst), t);
        assert_eq!(Target::Fixed(7.0).for_instance(&inst), vec![7.0, 7.0]);
    }
}
