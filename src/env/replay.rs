//! Replaying a joint-action sequence (`dtzoo env replay`): every position, the metrics,
//! and every collision.

use super::{Cancel, EpisodeMetrics, OnTarget, StepEvent, World};
use dtzoo_mapf::{Action, Instance, Pos};
use serde::Serialize;

/// One cancelled move.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct CollisionRecord {
    /// The step (1 = the first) in which it happened.
    pub step: u32,
    pub agent: usize,
    pub kind: &'static str,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Replay {
    /// `positions[t][i]`: agent i after t steps (t = 0: the starts).
    pub positions: Vec<Vec<Pos>>,
    pub metrics: EpisodeMetrics,
    /// Moves cancelled by another agent (walls are not collisions, see `blocked`).
    pub collisions: Vec<CollisionRecord>,
    /// Moves into an obstacle or off the map.
    pub blocked: usize,
    /// Actions left over when the episode ended first.
    pub unused_actions: usize,
    /// Whether the actions ran out before the episode ended (it was stopped there).
    pub stopped_early: bool,
}

/// Plays `actions` (already checked: one action per agent a step) from the starts.
pub fn replay(instance: &Instance, actions: &[Vec<Action>], on_target: OnTarget) -> Replay {
    let mut world = World::new(instance, on_target);
    let mut events = vec![StepEvent::default(); instance.agents()];
    let mut positions = Vec::with_capacity(actions.len() + 1);
    positions.push(world.positions().to_vec());
    let (mut collisions, mut blocked, mut played) = (Vec::new(), 0, 0);
    for joint in actions {
        if world.is_done() {
            break;
        }
        world
            .step(joint, &mut events)
            .expect("actions were checked against the agent count");
        played += 1;
        positions.push(world.positions().to_vec());
        for (agent, e) in events.iter().enumerate() {
            match e.cancel() {
                Some(Cancel::Blocked) => blocked += 1,
                Some(kind) => collisions.push(CollisionRecord {
                    step: world.steps(),
                    agent,
                    kind: kind.name(),
                }),
                None => {}
            }
        }
    }
    let stopped_early = !world.is_done();
    world.stop();
    Replay {
        positions,
        metrics: world.metrics(),
        collisions,
        blocked,
        unused_actions: actions.len() - played,
        stopped_early,
    }
}
