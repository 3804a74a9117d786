//! Timing the simulator on one core (`dtzoo env bench`, benches/env.rs).
//!
//! The joint actions are recorded first from a noisy shortest-path policy (80 % a move
//! along a shortest path, 20 % a random action), so the timed loop sees realistic
//! congestion and does nothing but step (and observe).

use super::{Observations, Observer, OnTarget, SizeError, StepEvent, World};
use dtzoo_mapf::generate::{self, GenSpec, MapKind, PlacementError};
use dtzoo_mapf::{Action, DistanceField, Instance};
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
}

/// A bench instance: a POGEMA-style random map with the agents placed on it.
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
    generate::instance(&gen_spec, "bench")
}

/// `steps` joint actions from a noisy shortest-path policy played in `world`.
pub fn record_actions(instance: &Instance, steps: usize, seed: u64) -> Vec<Action> {
    let n = instance.agents();
    let fields: Vec<DistanceField> = instance
        .goals()
        .iter()
        .map(|&g| DistanceField::new(instance.grid(), g))
        .collect();
    let mut rng = generate::rng(seed, 7);
    let mut world = World::new(instance, OnTarget::Nothing);
    let mut events = vec![StepEvent::default(); n];
    let mut actions = Vec::with_capacity(steps * n);
    for _ in 0..steps {
        let start = actions.len();
        for (i, field) in fields.iter().enumerate() {
            let p = world.positions()[i];
            let a = if rng.random::<f64>() < 0.2 {
                Action::ALL[rng.random_range(0..5u32) as usize]
            } else {
                let best = Action::MOVES
                    .into_iter()
                    .filter_map(|a| {
                        world
                            .grid()
                            .step(p, a)
                            .and_then(|q| field.get(q))
                            .map(|d| (d, a))
                    })
                    .min();
                best.filter(|&(d, _)| Some(d) < field.get(p))
                    .map_or(Action::Wait, |(_, a)| a)
            };
            actions.push(a);
        }
        if world.step(&actions[start..], &mut events).unwrap_or(true) {
            world.reset();
        }
    }
    actions
}

/// Runs the benchmark: step only, then step and observe every agent.
pub fn run(spec: &BenchSpec) -> Result<BenchReport, BenchError> {
    let instance = instance(spec)?;
    let n = instance.agents();
    let actions = record_actions(&instance, spec.steps, spec.seed);
    let mut world = World::new(&instance, OnTarget::Nothing);
    let mut events = vec![StepEvent::default(); n];
    let mut observer = Observer::new(instance.grid(), spec.obs_size)?;
    let mut obs = Observations::new(n, spec.obs_size);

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
    })
}
