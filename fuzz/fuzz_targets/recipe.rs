//! Collection recipes (TOML): never a panic; a recipe that parses has what collect needs.
#![no_main]

use dtzoo::store::Recipe;
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(recipe) = Recipe::parse(text, Path::new("fuzz/recipe.toml")) {
        assert!(recipe.context >= 1 && recipe.max_steps >= 1);
        assert!(recipe.time_limit > 0.0 && recipe.time_limit.is_finite());
        assert!(recipe.work_limit != Some(0));
        assert!(!recipe.name.trim().is_empty());
    }
});
