//! A run store as any bytes: opening it, listing its runs and replaying their first
//! episodes return values or errors, never a panic.
#![no_main]

use dtzoo::runs::{RunStore, replay_states};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let path = std::env::temp_dir().join(format!("dtzoo-fuzz-runs-{}.db", std::process::id()));
    for end in ["-wal", "-shm", "-journal"] {
        let _ = std::fs::remove_file(format!("{}{end}", path.display()));
    }
    std::fs::write(&path, data).expect("the run store written");
    let Ok(store) = RunStore::open(&path) else {
        return;
    };
    let Ok(runs) = store.runs() else {
        return;
    };
    for run in runs.iter().take(4) {
        let Ok(episodes) = store.episodes(run.id) else {
            continue;
        };
        for e in episodes.iter().take(4) {
            if let Ok((instance, actions)) = store.replay(run.id, e.episode) {
                let steps: Vec<u32> = (0..actions.len().min(64) as u32).collect();
                let _ = replay_states(&instance, &actions, &steps);
            }
            let _ = store.outcomes(run.id, e.episode);
            let _ = store.steered(run.id, e.episode);
        }
    }
});
