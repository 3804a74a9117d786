//! Instance JSON: never a panic; what reads is a valid instance that writes and reads
//! back as itself.
#![no_main]

use dtzoo_mapf::format::json;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(instance) = json::parse_instance(text, "fuzz") {
        let again = json::parse_instance(&json::instance_to_string(&instance), "fuzz")
            .expect("a written instance reads back");
        assert_eq!(again, instance);
    }
});
