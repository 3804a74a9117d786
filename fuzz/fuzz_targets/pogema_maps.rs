//! POGEMA's maps YAML: never a panic nor a blow-up; a map that reads places agents
//! on its free cells, or says why it cannot.
#![no_main]

use dtzoo_mapf::format::pogema;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(maps) = pogema::parse_maps(text) {
        for map in maps.iter().take(4) {
            if let Ok((starts, goals)) = map.place(2, 0) {
                assert_eq!((starts.len(), goals.len()), (2, 2));
            }
        }
    }
});
