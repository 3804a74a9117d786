//! Reading the store for training: chunks per second, read from SQLite, unpacked,
//! rewards and returns-to-go computed, stacked into a `DtBatch` of 32 on the flex
//! device. Compare with the train step's samples per second (`benches/train.rs`).

use burn::data::dataloader::batcher::Batcher;
use burn::tensor::Device;
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use dtzoo::experts::Registry;
use dtzoo::store::{CollectOptions, DtBatcher, ReadOptions, Recipe, TrajectoryStore, collect};
use std::hint::black_box;
use std::path::Path;

const BATCH: usize = 32;

fn reading(c: &mut Criterion) {
    let dir = tempfile::tempdir().expect("a temporary folder");
    let db = dir.path().join("tiny.db");
    let recipe = Recipe::read(Path::new("datasets/small.toml")).expect("datasets/small.toml");
    let expert = Registry::load(Path::new("plugins"))
        .expect("registry")
        .get("lacam-first")
        .expect("lacam-first");
    let opts = CollectOptions {
        db: db.clone(),
        expert: "lacam-first".into(),
        jobs: 2,
        time_limit: None,
        work_limit: None,
        shard: None,
        force: false,
        progress: false,
    };
    collect(&recipe, expert.as_ref(), &opts).expect("collect datasets/small.toml");
    let store = TrajectoryStore::open(&db, ReadOptions::default()).expect("open the store");
    let device = Device::flex();
    let n = store.len();
    let mut group = c.benchmark_group("store");
    group.throughput(Throughput::Elements(BATCH as u64));
    let mut next = 0usize;
    group.bench_function("chunks_to_batch/32", |b| {
        b.iter(|| {
            // A stride through the file, as a shuffled loader reads it.
            let chunks: Vec<_> = (0..BATCH)
                .map(|_| {
                    next = (next + 7_919) % n;
                    store.get(next).expect("a chunk")
                })
                .collect();
            black_box(DtBatcher.batch(chunks, &device))
        })
    });
    group.finish();
}

criterion_group!(benches, reading);
criterion_main!(benches);
