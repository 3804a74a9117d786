//! The zoo's registry (TOML): never a panic; every entry of a registry that parses has
//! a default preset and presets that resolve, and says how it is made again.
#![no_main]

use dtzoo::zoo::parse_registry;
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(entries) = parse_registry(text, Path::new("fuzz/zoo/registry.toml")) {
        for e in &entries {
            assert!(e.preset(e.default_preset()).is_ok());
            for name in e.presets().keys() {
                assert!(e.preset(name).is_ok());
            }
            let _ = e.reproduce();
        }
    }
});
