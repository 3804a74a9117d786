//! Solution JSON: never a panic; what reads writes and reads back as itself.
#![no_main]

use dtzoo_mapf::format::json;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(solution) = json::parse_solution(text) {
        let written = json::solution_value(&solution).to_string();
        let again = json::parse_solution(&written).expect("a written solution reads back");
        assert_eq!(again.paths, solution.paths);
        assert_eq!(
            (again.soc, again.makespan),
            (solution.soc, solution.makespan)
        );
    }
});
