//! Acting: one wave of episodes played to the end (the evaluator's inner loop), in
//! agent-steps per second, for the `base` variant (paper size, untrained: every episode
//! runs its whole budget) with the three history windows: `chunked` steps through the
//! key/value cache, `sliding` recomputes the whole context every step once it is full.

use burn::tensor::Device;
use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use dtzoo::acting::{Acting, Target, Window};
use dtzoo::env::RewardScheme;
use dtzoo::eval::{DtPolicy, play_wave};
use dtzoo::model::DecisionTransformer;
use dtzoo::zoo::Variant;
use dtzoo_mapf::Instance;
use dtzoo_mapf::generate::{GenSpec, MapKind};
use std::path::Path;
use std::time::Duration;

fn suite(agents: usize, episodes: usize, steps: u32) -> Vec<Instance> {
    (0..episodes as u64)
        .map(|seed| {
            let spec = GenSpec {
                kind: MapKind::Random,
                width: 20,
                height: 20,
                density: 0.2,
                agents,
                seed,
                max_steps: steps,
            };
            dtzoo_mapf::generate::instance(&spec, format!("b{seed}")).expect("fits")
        })
        .collect()
}

fn acting(c: &mut Criterion) {
    let device = Device::flex();
    let v = Variant::find(Path::new("zoo/variants"), "base").expect("the base variant");
    let model = DecisionTransformer::new(&v.model, &device);
    let mut group = c.benchmark_group("wave");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(20))
        .warm_up_time(Duration::from_secs(2));
    // 8 episodes of 16 agents, 64 steps: past K = 50, so the windows differ.
    let (agents, episodes, steps) = (16, 8, 64u32);
    let instances = suite(agents, episodes, steps);
    let wave: Vec<(usize, &Instance)> = instances.iter().enumerate().collect();
    group.throughput(Throughput::Elements(
        (agents * episodes) as u64 * u64::from(steps),
    ));
    for window in [Window::Chunked, Window::Half, Window::Sliding] {
        let mut policy = DtPolicy::new(
            model.clone(),
            device.clone(),
            &v.model,
            RewardScheme::Standard,
        )
        .with_window(window);
        let mut a = Acting::default();
        a.target.target = Target::Replan;
        a.history.window = window;
        group.bench_function(BenchmarkId::new("base/16x8", window.to_string()), |b| {
            b.iter(|| play_wave(&wave, &mut policy, &a, v.model.obs_size, None).expect("plays"))
        });
    }
    group.finish();
}

/// The collision shield alone: 64 agents on a 20×20 random map ranking their actions
/// by distance, 128 steps through `pibt+swap+away`, in agent-steps per second.
fn shield(c: &mut Criterion) {
    use dtzoo::acting::shield::{Pibt, distance_ranking};
    use dtzoo_mapf::{Action, DistanceField, Pos};
    let instance = suite(64, 1, 128).remove(0);
    let grid = instance.grid();
    let goals = instance.goals().to_vec();
    let fields: Vec<DistanceField> = goals.iter().map(|&g| DistanceField::new(grid, g)).collect();
    let dist = |i: usize, p: Pos| fields[i].get(p).unwrap_or(u32::MAX / 2);
    let mut group = c.benchmark_group("shield");
    group
        .sample_size(20)
        .measurement_time(Duration::from_secs(10));
    group.throughput(Throughput::Elements(64 * 128));
    group.bench_function("pibt+swap+away/64x128", |b| {
        let mut pibt = Pibt::new(grid, 64, true, true);
        let mut rankings = vec![Action::ALL; 64];
        let mut joint = vec![Action::Wait; 64];
        b.iter(|| {
            let mut at = instance.starts().to_vec();
            for _ in 0..128 {
                for (i, r) in rankings.iter_mut().enumerate() {
                    *r = distance_ranking(grid, at[i], |p| dist(i, p), [0.0; 5]);
                }
                pibt.resolve(grid, &at, &goals, &rankings, &dist, &mut joint);
                for (p, a) in at.iter_mut().zip(&joint) {
                    *p = grid.step(*p, *a).unwrap_or(*p);
                }
            }
            at
        })
    });
    group.finish();
}

criterion_group!(benches, acting, shield);
criterion_main!(benches);
