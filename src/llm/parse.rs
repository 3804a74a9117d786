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

/// Every balanced `{...}` of `text` that parses as JSON, in order.
fn objects(text: &str) -> Vec<Value> {
    let bytes = text.as_bytes();
    let mut out = Vec::new();
    for start in (0..bytes.len()).filter(|&i| bytes[i] == b'{') {
        let (mut depth, mut in_str, mut escaped) = (0usize, false, false);
        for (j, &b) in bytes.iter().enumerate().skip(start) {
            if in_str {
                match (escaped, b) {
                    (true, _) => escaped = false,
                    (false, b'\\') => escaped = true,
                    (false, b'"') => in_str = false,
                    _ => {}
                }
                continue;
            }
            match b {
                b'"' => in_str = true,
                b'{' => depth += 1,
                b'}' => {
                    depth -= 1;
                    if depth == 0 {
                        if let Ok(v) = serde_json::from_str::<Value>(&text[start..=j]) {
                            out.push(v);
                        }
                        break;
                    }
                }
                _ => {}
            }
        }
    }
    out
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
    let Some(found) = objects(text)
        .into_iter()
        .rev()
        .find_map(|v| v.get("actions").cloned())
    else {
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
}
