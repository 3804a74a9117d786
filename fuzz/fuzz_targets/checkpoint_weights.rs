//! A checkpoint's weights (`model.bpk`) as any bytes, beside a card of a small model:
//! loading returns the model or an error, never a panic or an allocation blow-up.
#![no_main]

use burn::tensor::Device;
use dtzoo::zoo::checkpoint;
use libfuzzer_sys::fuzz_target;
use std::path::PathBuf;
use std::sync::OnceLock;

/// A folder holding the card, made once per process; each input replaces its weights.
fn folder() -> &'static PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = std::env::temp_dir().join(format!("dtzoo-fuzz-weights-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("a temporary folder");
        let card = include_str!("../fixtures/seed-card.json");
        std::fs::write(dir.join(checkpoint::CARD_FILE), card).expect("the card written");
        dir
    })
}

fuzz_target!(|data: &[u8]| {
    let dir = folder();
    std::fs::write(dir.join(checkpoint::MODEL_FILE), data).expect("the weights written");
    let _ = checkpoint::load(dir, None, &Device::flex());
});
