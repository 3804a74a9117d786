//! A trajectory store as any bytes: opening it, reading its first chunks (with the
//! paper's and the intent observation) and checking it return values or errors, never
//! a panic; every chunk read has the shape its store states.
#![no_main]

use dtzoo::env::ObsKind;
use dtzoo::store::{ReadOptions, TrajectoryStore, check};
use libfuzzer_sys::fuzz_target;
use std::path::PathBuf;

fn write(data: &[u8]) -> PathBuf {
    let path = std::env::temp_dir().join(format!("dtzoo-fuzz-store-{}.db", std::process::id()));
    for end in ["-wal", "-shm", "-journal"] {
        let _ = std::fs::remove_file(format!("{}{end}", path.display()));
    }
    std::fs::write(&path, data).expect("the store written");
    path
}

fuzz_target!(|data: &[u8]| {
    let path = write(data);
    for observation in [ObsKind::Paper, ObsKind::Intent] {
        let options = ReadOptions {
            observation,
            ..ReadOptions::default()
        };
        let Ok(store) = TrajectoryStore::open(&path, options) else {
            return;
        };
        let k = store.context();
        for i in 0..store.len().min(8) {
            if let Ok(c) = store.get(i) {
                assert_eq!(c.observations.len(), k * store.obs_len());
                assert_eq!(c.actions.len(), k);
                assert!(c.actions.iter().all(|a| (0..5).contains(a)));
                assert_eq!(c.mask.len(), k);
            }
        }
    }
    let _ = check(&path);
});
