//! MovingAI `.map`: never a panic nor a blow-up; what reads has the header's size.
#![no_main]

use dtzoo_mapf::format::movingai;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(grid) = movingai::parse_map(text) {
        let rows = grid.to_rows();
        assert_eq!(rows.len(), usize::from(grid.height()));
        assert!(
            rows.iter()
                .all(|r| r.chars().count() == usize::from(grid.width()))
        );
    }
});
