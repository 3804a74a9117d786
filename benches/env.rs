//! Simulator speed: 64 agents on a 20x20 random map with 20 % obstacles (the issue's
//! reference point), step only and step plus all observations, and a sweep over agents;
//! the way round the agents each one sees (`eval --detour-after`, penalty 8), per agent.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use dtzoo::acting::Detour;
use dtzoo::env::bench::{BenchSpec, instance, record_actions};
use dtzoo::env::{HEURISTIC_PLANES, Observations, Observer, OnTarget, StepEvent, World};
use std::hint::black_box;

fn simulator(c: &mut Criterion) {
    let mut group = c.benchmark_group("env");
    for agents in [8usize, 16, 32, 64] {
        let spec = BenchSpec {
            agents,
            steps: 2_000,
            ..BenchSpec::default()
        };
        let inst = instance(&spec).expect("the agents fit");
        let actions = record_actions(&inst, spec.steps, spec.seed);
        let mut world = World::new(&inst, OnTarget::Nothing);
        let mut events = vec![StepEvent::default(); agents];
        let mut observer = Observer::new(inst.grid(), spec.obs_size).expect("valid size");
        let mut obs = Observations::new(agents, spec.obs_size);
        group.throughput(Throughput::Elements((spec.steps * agents) as u64));
        group.bench_function(BenchmarkId::new("step", agents), |b| {
            b.iter(|| {
                world.reset();
                for joint in actions.chunks_exact(agents) {
                    if world.step(joint, &mut events).unwrap_or(true) {
                        world.reset();
                    }
                }
                black_box(world.positions()[0])
            })
        });
        group.bench_function(BenchmarkId::new("step_obs", agents), |b| {
            b.iter(|| {
                world.reset();
                for joint in actions.chunks_exact(agents) {
                    if world.step(joint, &mut events).unwrap_or(true) {
                        world.reset();
                    }
                    observer.observe_all(&world, &mut obs);
                }
                black_box(obs.agent(0).plane(dtzoo::env::Plane::Agents)[0])
            })
        });
        // POGEMA's own observation (3 float planes, r = 5), as dtzoo.pogema_v0 returns it.
        let mut pogema = Observer::pogema(inst.grid(), 5).expect("valid radius");
        let mut floats = vec![0f32; agents * dtzoo::env::POGEMA_PLANES * 11 * 11];
        let before = inst.starts().to_vec();
        group.throughput(Throughput::Elements(agents as u64));
        group.bench_function(BenchmarkId::new("observe_pogema", agents), |b| {
            b.iter(|| {
                pogema.observe_all_pogema(&world, &before, &mut floats);
                black_box(floats[0])
            })
        });
        // A step of dtzoo.VecEnv's, per agent: the step, POGEMA's values, the planes
        // (as bytes: VecEnv's dtype=uint8).
        let mut bytes = vec![0u8; floats.len()];
        let (mut rewards, mut done) = (vec![0f32; agents], vec![false; agents]);
        group.throughput(Throughput::Elements((spec.steps * agents) as u64));
        group.bench_function(BenchmarkId::new("pogema_step_bytes", agents), |b| {
            b.iter(|| {
                world.reset();
                let mut before = world.positions().to_vec();
                for joint in actions.chunks_exact(agents) {
                    before.copy_from_slice(world.positions());
                    if world.step(joint, &mut events).unwrap_or(true) {
                        world.reset();
                    }
                    dtzoo::env::pogema::step_values(&world, &events, &mut rewards, &mut done);
                    pogema.observe_all_pogema(&world, &before, &mut bytes);
                }
                black_box(bytes[0])
            })
        });
        // Every agent's way round the agents in its window, from a state 100 steps in.
        world.reset();
        for joint in actions.chunks_exact(agents).take(100) {
            if world.step(joint, &mut events).unwrap_or(true) {
                world.reset();
            }
        }
        let mut detour = Detour::new(inst.grid(), 8, Some(2));
        let mut planes = vec![0u64; HEURISTIC_PLANES * spec.obs_size];
        group.throughput(Throughput::Elements(agents as u64));
        group.bench_function(BenchmarkId::new("detour", agents), |b| {
            b.iter(|| {
                let mut total = 0u32;
                for (&p, &g) in world.positions().iter().zip(world.goals()) {
                    total += detour
                        .plan(g, p, world.positions(), &[], spec.obs_size)
                        .unwrap_or(0);
                    detour.write(p, spec.obs_size, &mut planes);
                }
                black_box((total, planes[0]))
            })
        });
    }
    group.finish();
}

criterion_group!(benches, simulator);
criterion_main!(benches);
