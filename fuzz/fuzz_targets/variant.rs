//! Training variants (TOML): never a panic; a variant that parses passes its own check.
#![no_main]

use dtzoo::zoo::Variant;
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(variant) = Variant::parse(text, Path::new("fuzz/variant.toml")) {
        assert!(variant.check().is_ok());
    }
});
