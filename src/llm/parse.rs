//! Reading an answer: the last JSON object in the text that has `actions` (code fences
//! and prose around it are fine), one action per agent by its number.

use dtzoo_mapf::Action;
use serde_json::Value;

/// What the answer said for each agent (`None`: missing or illegal, the DT's action
/// stands), and how many agents fall back so (entries for unknown agents are ignored).
#[derive(Debug, Clone, PartialEq)]
pub struct Parsed {
    pub actions: Vec<Option<Action>>,
    pub problems: usize,
}

/// Bytes the search for the answer's object may read, whatever the answer's size: a
/// huge or deeply nested answer costs at most this much, then counts as no answer.
const SCAN_BUDGET: usize = 1 << 24;

/// The bytes the scan tells apart.
const OPEN: u8 = b'{';
const CLOSE: u8 = b'}';
const QUOTE: u8 = b'"';
const ESCAPE: u8 = b'\\';

/// The `actions` of the last balanced `{...}` of `text` (by where it starts) that parses
/// as JSON and has them. Starts are tried from the last, each scanned to its closing
/// brace with strings skipped, until one is found or the scan budget is spent.
fn last_actions(text: &str) -> Option<Value> {
    last_actions_within(text, &mut SCAN_BUDGET.clone())
}

/// [`last_actions`] reading at most `budget` bytes (what is left stays in `budget`).
fn last_actions_within(text: &str, budget: &mut usize) -> Option<Value> {
    let bytes = text.as_bytes();
    for start in (0..bytes.len()).rev().filter(|&i| bytes[i] == OPEN) {
        let end = closing_brace(&bytes[start..], budget)?;
        if let Ok(v) = serde_json::from_str::<Value>(&text[start..=start + end])
            && let Some(actions) = v.get("actions")
        {
            return Some(actions.clone());
        }
    }
    None
}

/// Where the `{` that `bytes` starts with is closed (strings skipped); `None` once
/// `budget` bytes have been read, `Some(last index)` for an unclosed one (it then fails
/// to parse).
fn closing_brace(bytes: &[u8], budget: &mut usize) -> Option<usize> {
    let (mut depth, mut in_str, mut escaped) = (0usize, false, false);
    for (j, &b) in bytes.iter().enumerate() {
        *budget = budget.checked_sub(1)?;
        if in_str {
            match (escaped, b) {
                (true, _) => escaped = false,
                (false, ESCAPE) => escaped = true,
                (false, QUOTE) => in_str = false,
                _ => {}
            }
            continue;
        }
        match b {
            QUOTE => in_str = true,
            OPEN => depth += 1,
            CLOSE => {
                depth -= 1;
                if depth == 0 {
                    return Some(j);
                }
            }
            _ => {}
        }
    }
    Some(bytes.len() - 1)
}

fn action_of(v: &Value) -> Option<Action> {
    match v {
        Value::String(s) => Action::from_name(&s.trim().to_ascii_lowercase())
            .or_else(|| s.trim().parse::<u8>().ok().and_then(Action::from_index)),
        Value::Number(n) => n
            .as_u64()
            .and_then(|i| u8::try_from(i).ok())
            .and_then(Action::from_index),
        _ => None,
    }
}

/// The actions of `agents` agents in `text`: `{"actions": {"0": "up", ...}}` or
/// `{"actions": ["up", ...]}`.
pub fn parse_answer(text: &str, agents: usize) -> Parsed {
    let mut actions = vec![None; agents];
    let Some(found) = last_actions(text) else {
        return Parsed {
            actions,
            problems: agents,
        };
    };
    let entries: Vec<(String, Value)> = match found {
        Value::Object(m) => m.into_iter().collect(),
        Value::Array(a) => a
            .into_iter()
            .enumerate()
            .map(|(i, v)| (i.to_string(), v))
            .collect(),
        _ => Vec::new(),
    };
    for (key, value) in entries {
        let id = key
            .trim()
            .trim_start_matches("robot")
            .trim_start_matches("agent")
            .trim()
            .parse::<usize>()
            .ok()
            .filter(|&i| i < agents);
        if let (Some(i), Some(a)) = (id, action_of(&value)) {
            actions[i] = Some(a);
        }
    }
    let problems = actions.iter().filter(|a| a.is_none()).count();
    Parsed { actions, problems }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn answers_in_prose_fences_and_lists_parse() {
        let text = "Robot 0 is two cells away... so:\n```json\n{\"actions\": {\"0\": \"up\", \"1\": \"Wait\"}}\n```\nDone.";
        let p = parse_answer(text, 2);
        assert_eq!(p.actions, vec![Some(Action::Up), Some(Action::Wait)]);
        assert_eq!(p.problems, 0);
        let p = parse_answer(r#"{"actions": ["left", 4]}"#, 2);
        assert_eq!(p.actions, vec![Some(Action::Left), Some(Action::Right)]);
        // The last object with actions wins; braces inside strings do not confuse it.
        let p = parse_answer(
            r#"e.g. {"actions": {"0": "down"}} but "}" then {"actions": {"0": "right", "1": "up"}}"#,
            2,
        );
        assert_eq!(p.actions, vec![Some(Action::Right), Some(Action::Up)]);
    }

    #[test]
    fn unknown_agents_illegal_actions_and_junk_are_counted() {
        let p = parse_answer(r#"{"actions": {"0": "jump", "7": "up", "1": "left"}}"#, 3);
        assert_eq!(p.actions, vec![None, Some(Action::Left), None]);
        assert_eq!(p.problems, 2);
        let p = parse_answer("I cannot help with that.", 2);
        assert_eq!(p.actions, vec![None, None]);
        assert_eq!(p.problems, 2);
    }

    /// An answer of megabytes of open braces, or of deeply nested objects, costs at
    /// most the scan budget (scanning every brace to the end was quadratic: 4 MB of
    /// braces, about 8e12 byte reads), and a good answer after junk is still found.
    #[test]
    fn huge_and_deeply_nested_answers_cost_a_bounded_scan() {
        let braces = "{".repeat(4 << 20);
        assert_eq!(parse_answer(&braces, 2).problems, 2);
        let nested = "{\"a\": ".repeat(200_000) + "1" + &"}".repeat(200_000);
        assert_eq!(parse_answer(&nested, 2).problems, 2);
        // Both stop when the budget is spent, not at the end of the quadratic scan.
        for text in [&braces, &nested] {
            let mut budget = SCAN_BUDGET;
            assert_eq!(last_actions_within(text, &mut budget), None);
            assert_eq!(budget, 0, "the scan ran to its budget and stopped");
        }
        let after = format!("{}{{\"actions\": [\"up\", \"down\"]}}", "{".repeat(100_000));
        let p = parse_answer(&after, 2);
        assert_eq!(p.actions, vec![Some(Action::Up), Some(Action::Down)]);
    }

    /// An answer nested inside another object is found, as a fenced one is.
    #[test]
    fn an_answer_inside_another_object_is_found() {
        let p = parse_answer(
            r#"{"reply": {"actions": {"robot 1": "left"}}, "note": "}"}"#,
            2,
        );
        assert_eq!(p.actions, vec![None, Some(Action::Left)]);
    }
}
