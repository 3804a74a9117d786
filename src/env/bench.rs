//! Timing the simulator on one core (`dtzoo env bench`, benches/env.rs).
//!
//! The joint actions are recorded first from a noisy greedy policy (80 % a move onto a
//! free cell nearer the goal in Manhattan distance, 20 % a random action), so the timed
//! loop sees agents heading home through congestion and does nothing but step (and
//! observe). The policy keeps no per-agent distances, so the set-up stays linear in
//! agents plus cells up to a million agents.

use super::{Observations, Observer, OnTarget, SizeError, StepEvent, World};
use dtzoo_mapf::generate::{self, GenSpec, MapKind, PlacementError};
use dtzoo_mapf::{Action, Grid, Instance, Pos};
use rand::Rng;
use serde::Serialize;
use std::time::{Duration, Instant};
use thiserror::Error;

#[derive(Debug, Error)]
pub enum BenchError {
    #[error("{0}")]
    Placement(#[from] PlacementError),
    #[error("{0}")]
    Size(#[from] SizeError),
}

#[derive(Debug, Clone, PartialEq)]
pub struct BenchSpec {
    pub agents: usize,
    pub size: u16,
    pub density: f64,
    /// Joint actions recorded and replayed per pass.
    pub steps: usize,
    pub seed: u64,
    /// Each goal within this Manhattan distance of its start (else anywhere on the map).
    pub goals_within: Option<u16>,
    pub obs_size: usize,
    /// Keep timing passes until this much time was spent on each of the two loops.
    pub min_time: Duration,
}

impl Default for BenchSpec {
    fn default() -> Self {
        BenchSpec {
            agents: 64,
            size: 20,
            density: 0.2,
            steps: 10_000,
            seed: 0,
            goals_within: None,
            obs_size: super::DEFAULT_SIZE,
            min_time: Duration::from_millis(500),
        }
    }
}

#[derive(Debug, Clone, Serialize)]
pub struct BenchReport {
    pub agents: usize,
    pub size: u16,
    pub density: f64,
    pub obstacle_share: f64,
    pub obs_size: usize,
    pub steps: usize,
    pub passes: usize,
    pub agent_steps_per_s: f64,
    pub agent_steps_per_s_with_obs: f64,
    pub ns_per_step: f64,
    pub ns_per_step_with_obs: f64,
    pub collisions_per_step: f64,
    /// Making the map and placing the agents, in seconds.
    pub instance_s: f64,
    /// The simulator's set-up: the world, the observer and the observation buffers.
    pub setup_s: f64,
    /// Peak resident memory of the whole process (Linux), in MB.
    pub peak_rss_mb: Option<f64>,
}

/// A bench instance: a POGEMA-style random map with the agents placed on it, each goal
/// anywhere in the largest component or within `goals_within` of its start.
pub fn instance(spec: &BenchSpec) -> Result<Instance, PlacementError> {
    let gen_spec = GenSpec {
        kind: MapKind::Random,
        width: spec.size,
        height: spec.size,
        density: spec.density,
        agents: spec.agents,
        seed: spec.seed,
        max_steps: u32::MAX,
    };
    let Some(within) = spec.goals_within else {
        return generate::instance(&gen_spec, "bench");
    };
    let grid = generate::grid(&gen_spec);
    let mut rng = generate::rng(spec.seed, 1);
    let (starts, goals) = generate::place_agents_near(&grid, spec.agents, within, &mut rng)?;
    Instance::new("bench", grid, starts, goals, u32::MAX).map_err(PlacementError::Invalid)
}

/// `steps` joint actions from the noisy greedy policy played in `world`.
pub fn record_actions(instance: &Instance, steps: usize, seed: u64) -> Vec<Action> {
    let n = instance.agents();
    let mut rng = generate::rng(seed, 7);
    let mut world = World::new(instance, OnTarget::Nothing);
    let mut events = vec![StepEvent::default(); n];
    let mut actions = Vec::with_capacity(steps * n);
    for _ in 0..steps {
        let start = actions.len();
        for (&p, &g) in world.positions().iter().zip(world.goals()) {
            let a = if rng.random::<f64>() < 0.2 {
                Action::ALL[rng.random_range(0..5u32) as usize]
            } else {
                match nearer_moves(world.grid(), p, g) {
                    (Some(a), Some(b)) => [a, b][usize::from(rng.random::<bool>())],
                    (Some(a), None) => a,
                    _ => Action::Wait,
                }
            };
            actions.push(a);
        }
        if world.step(&actions[start..], &mut events).unwrap_or(true) {
            world.reset();
        }
    }
    actions
}

/// The (at most two) moves from `p` onto a free cell nearer `goal` in Manhattan
/// distance: the vertical one first.
fn nearer_moves(grid: &Grid, p: Pos, goal: Pos) -> (Option<Action>, Option<Action>) {
    use std::cmp::Ordering::{Greater, Less};
    let vertical = match goal.row.cmp(&p.row) {
        Less => Some(Action::Up),
        Greater => Some(Action::Down),
        _ => None,
    };
    let horizontal = match goal.col.cmp(&p.col) {
        Less => Some(Action::Left),
        Greater => Some(Action::Right),
        _ => None,
    };
    let free = |a: Option<Action>| a.filter(|&a| grid.step(p, a).is_some());
    match (free(vertical), free(horizontal)) {
        (None, h) => (h, None),
        pair => pair,
    }
}

/// Runs the benchmark: step only, then step and observe every agent.
pub fn run(spec: &BenchSpec) -> Result<BenchReport, BenchError> {
    let started = Instant::now();
    let instance = instance(spec)?;
    let instance_s = started.elapsed().as_secs_f64();
    let n = instance.agents();
    let actions = record_actions(&instance, spec.steps, spec.seed);
    let started = Instant::now();
    let mut world = World::new(&instance, OnTarget::Nothing);
    let mut events = vec![StepEvent::default(); n];
    let mut observer = Observer::new(instance.grid(), spec.obs_size)?;
    let mut obs = Observations::new(n, spec.obs_size);
    let setup_s = started.elapsed().as_secs_f64();

    let mut time = |with_obs: bool, world: &mut World| {
        let mut passes = 0;
        let mut collisions = 0;
        let started = Instant::now();
        while passes == 0 || started.elapsed() < spec.min_time {
            world.reset();
            for joint in actions.chunks_exact(n) {
                if world.step(joint, &mut events).unwrap_or(true) {
                    collisions += world.collisions();
                    world.reset();
                }
                if with_obs {
                    observer.observe_all(world, &mut obs);
                }
            }
            collisions += world.collisions();
            passes += 1;
        }
        (started.elapsed(), passes, collisions)
    };
    let (plain, passes, collisions) = time(false, &mut world);
    let (observed, passes_obs, _) = time(true, &mut world);
    let agent_steps = |passes: usize| (passes * spec.steps * n) as f64;
    let steps = |passes: usize| (passes * spec.steps) as f64;
    Ok(BenchReport {
        agents: n,
        size: spec.size,
        density: spec.density,
        obstacle_share: instance.grid().density(),
        obs_size: spec.obs_size,
        steps: spec.steps,
        passes,
        agent_steps_per_s: agent_steps(passes) / plain.as_secs_f64(),
        agent_steps_per_s_with_obs: agent_steps(passes_obs) / observed.as_secs_f64(),
        ns_per_step: plain.as_nanos() as f64 / steps(passes),
        ns_per_step_with_obs: observed.as_nanos() as f64 / steps(passes_obs),
        collisions_per_step: collisions as f64 / steps(passes),
        instance_s,
        setup_s,
        peak_rss_mb: crate::memory::peak_rss_mb(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_greedy_moves_lead_nearer_onto_free_cells() {
        let grid = Grid::from_rows(&["...", ".#.", "..."]).unwrap();
        let at = |r, c| Pos::new(r, c);
        // Goal down and to the right: both moves nearer, the vertical one first.
        assert_eq!(
            nearer_moves(&grid, at(0, 0), at(2, 2)),
            (Some(Action::Down), Some(Action::Right))
        );
        // The wall below (0, 1) leaves only the move to the right.
        assert_eq!(
            nearer_moves(&grid, at(0, 1), at(2, 2)),
            (Some(Action::Right), None)
        );
        // Straight up the column; nothing from the goal itself.
        assert_eq!(
            nearer_moves(&grid, at(2, 0), at(0, 0)),
            (Some(Action::Up), None)
        );
        assert_eq!(nearer_moves(&grid, at(1, 0), at(1, 0)), (None, None));
    }

    #[test]
    fn recording_is_reproducible_and_moves_agents() {
        let spec = BenchSpec {
            agents: 16,
            size: 12,
            ..BenchSpec::default()
        };
        let inst = instance(&spec).unwrap();
        let a = record_actions(&inst, 50, 3);
        assert_eq!(a, record_actions(&inst, 50, 3));
        assert_eq!(a.len(), 50 * 16);
        let moves = a.iter().filter(|&&x| x != Action::Wait).count();
        assert!(moves > a.len() / 2, "{moves} moves of {}", a.len());
    }
}
