//! What POGEMA 1.4's `pogema_v0` returns from a step besides the observations
//! ([`super::Observer::observe_all_pogema`]): rewards, the terminated and truncated
//! flags, and the metrics its wrappers report when an episode ends. dtzoo's Python
//! environment returns these, so a POGEMA script gets the same values from either.

use super::{OnTarget, StepEvent, World};

/// Writes POGEMA's rewards and terminated flags for the step that produced `events`;
/// returns its truncated flag (the same for every agent).
///
/// - `on_target = nothing`: every agent gets 1.0 and is terminated once all stand on
///   their goals;
/// - `on_target = finish`: an agent gets 1.0 in the step it reaches its goal, and is
///   terminated from then on.
pub fn step_values(
    world: &World,
    events: &[StepEvent],
    rewards: &mut [f32],
    terminated: &mut [bool],
) -> bool {
    let n = world.agents();
    assert!(events.len() == n && rewards.len() == n && terminated.len() == n);
    match world.on_target() {
        OnTarget::Nothing => {
            let solved = on_goal(world).all(|on| on);
            rewards.fill(if solved { 1.0 } else { 0.0 });
            terminated.fill(solved);
        }
        OnTarget::Finish => {
            for ((r, e), (t, on)) in rewards
                .iter_mut()
                .zip(events)
                .zip(terminated.iter_mut().zip(on_goal(world)))
            {
                *r = if e.on_goal() && !e.gone() { 1.0 } else { 0.0 };
                *t = on;
            }
        }
    }
    world.steps() >= world.max_steps()
}

fn on_goal(world: &World) -> impl Iterator<Item = bool> + '_ {
    world
        .positions()
        .iter()
        .zip(world.goals())
        .map(|(p, g)| p == g)
}

/// A metric's value, as POGEMA computes it: counts are Python ints, shares floats.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Value {
    Int(u64),
    Float(f64),
}

/// The metrics POGEMA's wrappers put in `infos[0]["metrics"]` when an episode ends, by
/// name, in the order they are added.
pub fn metrics(world: &World) -> Vec<(&'static str, Value)> {
    use Value::{Float, Int};
    let m = world.metrics();
    let n = world.agents() as f64;
    match world.on_target() {
        OnTarget::Nothing => vec![
            ("ISR", Float(m.isr)),
            ("CSR", Float(m.csr)),
            ("ep_length", Int(u64::from(m.ep_length))),
            ("SoC", Int(m.soc)),
            ("makespan", Int(m.makespan)),
        ],
        // `EpLengthMetric`: the mean over agents of the 0-based step each left the grid
        // in (the last step for those that did not), plus 1, in POGEMA's order of
        // operations so that the float is the same.
        OnTarget::Finish => {
            let ends: u64 = (0..world.agents())
                .map(|i| world.solve_time(i).unwrap_or(u64::from(m.ep_length)) - 1)
                .sum();
            vec![
                ("ISR", Float(m.isr)),
                ("CSR", Float(m.csr)),
                ("ep_length", Float(ends as f64 / n + 1.0)),
            ]
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use dtzoo_mapf::{Action, Grid, Instance, Pos};

    fn corridor(on_target: OnTarget) -> World {
        let grid = Grid::from_rows(&["....."]).unwrap();
        let starts = vec![Pos::new(0, 0), Pos::new(0, 4)];
        let goals = vec![Pos::new(0, 1), Pos::new(0, 2)];
        World::new(
            &Instance::new("c", grid, starts, goals, 8).unwrap(),
            on_target,
        )
    }

    fn play(world: &mut World, actions: &[Action]) -> (Vec<f32>, Vec<bool>, bool) {
        let mut events = vec![StepEvent::default(); 2];
        let (mut r, mut t) = (vec![0.0; 2], vec![false; 2]);
        world.step(actions, &mut events).unwrap();
        let truncated = step_values(world, &events, &mut r, &mut t);
        (r, t, truncated)
    }

    /// Agent 1 steps right, agent 0 follows it: POGEMA's agents plane loses agent 0
    /// (lower-numbered, into the cell agent 1 left); one ring of obstacles walls the map.
    #[test]
    fn the_observation_has_pogema_s_ring_and_its_lost_follower() {
        use crate::env::{Observer, POGEMA_PLANES};
        let grid = Grid::from_rows(&["...."]).unwrap();
        let (starts, goals) = (
            vec![Pos::new(0, 0), Pos::new(0, 1)],
            vec![Pos::new(0, 3), Pos::new(0, 2)],
        );
        let inst = Instance::new("q", grid, starts.clone(), goals, 8).unwrap();
        let mut world = World::new(&inst, OnTarget::Nothing);
        let mut events = vec![StepEvent::default(); 2];
        world
            .step(&[Action::Right, Action::Right], &mut events)
            .unwrap();
        let mut observer = Observer::pogema(world.grid(), 1).unwrap();
        let mut out = vec![0.0; 2 * POGEMA_PLANES * 9];
        observer.observe_all_pogema(&world, &starts, &mut out);
        let plane = |agent: usize, k: usize| &out[(agent * 3 + k) * 9..(agent * 3 + k + 1) * 9];
        // Agent 1 at (0, 2): the ring above, (0, 3) free on the map, the ring below.
        assert_eq!(plane(1, 0), [1., 1., 1., 0., 0., 0., 1., 1., 1.]);
        // Itself at the centre; agent 0 at (0, 1), lost.
        assert_eq!(plane(1, 1), [0., 0., 0., 0., 1., 0., 0., 0., 0.]);
        // Agent 0 at (0, 1) sees itself lost too, and agent 1 to its right.
        assert_eq!(plane(0, 1), [0., 0., 0., 0., 0., 1., 0., 0., 0.]);
        // Its goal (0, 3), two cells right, drawn on the window's right border.
        assert_eq!(plane(0, 2), [0., 0., 0., 0., 0., 1., 0., 0., 0.]);
        // As bytes, the same cells.
        let mut bytes = vec![7u8; out.len()];
        observer.observe_all_pogema(&world, &starts, &mut bytes);
        let floats: Vec<f32> = bytes.iter().map(|&b| f32::from(b)).collect();
        assert_eq!(floats, out);
    }

    #[test]
    fn nothing_rewards_everyone_once_all_are_home() {
        let mut w = corridor(OnTarget::Nothing);
        let (r, t, _) = play(&mut w, &[Action::Right, Action::Left]);
        assert_eq!(
            (r, t),
            (vec![0.0, 0.0], vec![false, false]),
            "agent 1 not home"
        );
        let (r, t, truncated) = play(&mut w, &[Action::Wait, Action::Left]);
        assert_eq!((r, t, truncated), (vec![1.0, 1.0], vec![true, true], false));
        let names: Vec<_> = metrics(&w).into_iter().map(|(k, _)| k).collect();
        assert_eq!(names, ["ISR", "CSR", "ep_length", "SoC", "makespan"]);
    }

    #[test]
    fn finish_rewards_each_arrival_once_and_averages_the_leaving_steps() {
        let mut w = corridor(OnTarget::Finish);
        let (r, t, _) = play(&mut w, &[Action::Right, Action::Left]);
        assert_eq!((r, t), (vec![1.0, 0.0], vec![true, false]));
        let (r, t, _) = play(&mut w, &[Action::Wait, Action::Left]);
        assert_eq!(
            (r, t),
            (vec![0.0, 1.0], vec![true, true]),
            "agent 0 is gone"
        );
        // Left in steps 1 and 2: (1 + 2) / 2.
        assert_eq!(metrics(&w)[2], ("ep_length", Value::Float(1.5)));
        assert_eq!(metrics(&w)[1], ("CSR", Value::Float(1.0)));
    }
}
