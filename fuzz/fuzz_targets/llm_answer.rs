//! An LLM's answer: never a panic, whatever it says; one entry per agent, each a legal
//! action or none, and every agent without one counted as a problem.
#![no_main]

use dtzoo::llm::parse::parse_answer;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Some((&agents, rest)) = data.split_first() else {
        return;
    };
    let agents = usize::from(agents);
    let text = String::from_utf8_lossy(rest);
    let parsed = parse_answer(&text, agents);
    assert_eq!(parsed.actions.len(), agents);
    let missing = parsed.actions.iter().filter(|a| a.is_none()).count();
    assert!(
        parsed.problems >= missing,
        "{} problems, {missing} missing",
        parsed.problems
    );
});
