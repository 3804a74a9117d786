//! MovingAI `.scen`: never a panic nor a blow-up.
#![no_main]

use dtzoo_mapf::format::movingai;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = movingai::parse_scen(text);
    }
});
