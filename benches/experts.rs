//! Experts over agent counts and map sizes: LaCAM's first plan, CBS and ODrM* (ε = 1
//! and 1.5) on POGEMA-style random maps. Instances an expert cannot solve within its
//! budget in a warm-up solve are left out of its group (the note says where each stops).

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use dtzoo::experts::Registry;
use dtzoo_mapf::generate::{self, GenSpec, MapKind};
use dtzoo_mapf::{Budget, Instance};
use std::hint::black_box;
use std::time::Duration;

fn instances(size: u16, agents: usize) -> Vec<Instance> {
    (0..8)
        .filter_map(|seed| {
            let spec = GenSpec {
                kind: MapKind::Random,
                width: size,
                height: size,
                density: 0.2,
                agents,
                seed,
                max_steps: 256,
            };
            generate::instance(&spec, format!("bench-{size}-{agents}-{seed}")).ok()
        })
        .collect()
}

fn experts(c: &mut Criterion) {
    let registry = Registry::default();
    let plans: [(&str, &[(u16, usize)]); 4] = [
        (
            "lacam-first",
            &[(20, 8), (20, 16), (20, 32), (20, 64), (32, 64), (64, 128)],
        ),
        ("cbs", &[(20, 4), (20, 8), (20, 16), (32, 16)]),
        ("odrmstar", &[(20, 4), (20, 8), (20, 16)]),
        ("odrmstar:eps=1.5", &[(20, 8), (20, 16)]),
    ];
    let budget = Budget::seconds(1.0);
    for (name, cases) in plans {
        let expert = registry.get(name).expect("a built-in expert");
        let mut group = c.benchmark_group(format!("expert/{name}"));
        group
            .sample_size(10)
            .measurement_time(Duration::from_secs(3));
        for &(size, agents) in cases {
            let solvable: Vec<Instance> = instances(size, agents)
                .into_iter()
                .filter(|i| expert.solve(i, &budget).is_ok())
                .collect();
            if solvable.is_empty() {
                continue;
            }
            group.bench_function(BenchmarkId::new(format!("{size}x{size}"), agents), |b| {
                b.iter(|| {
                    for inst in &solvable {
                        black_box(expert.solve(inst, &budget).map(|s| s.soc).ok());
                    }
                })
            });
        }
        group.finish();
    }
}

criterion_group!(benches, experts);
criterion_main!(benches);
