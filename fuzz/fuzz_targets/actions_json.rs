//! Actions JSON (`env replay`): never a panic; what reads has one action per agent a step
//! and writes and reads back as itself.
#![no_main]

use dtzoo_mapf::format::json;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Some((&agents, rest)) = data.split_first() else {
        return;
    };
    let Ok(text) = std::str::from_utf8(rest) else {
        return;
    };
    let agents = usize::from(agents % 9);
    if let Ok(joint) = json::parse_actions(text, agents) {
        assert!(joint.iter().all(|step| step.len() == agents));
        let again = json::parse_actions(&json::actions_to_string(&joint), agents)
            .expect("written actions read back");
        assert_eq!(again, joint);
    }
});
